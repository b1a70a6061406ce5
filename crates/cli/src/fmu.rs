//! `antislip fmu`: a scenario exported as an FMI 2.0 co-simulation FMU,
//! the controller part (the car's brake control) or the car part (the
//! simulated car without it). See `docs/fmi.md`.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use antislip_fmi::{CONFIG_FILE, FmuConfig, Part, SCENARIO_FILE};
use antislip_sim::CarPlant;
use anyhow::{Context, Result, bail};

use crate::cli::{FmuArgs, FmuPart};
use crate::{commands, safety};

/// The shared library the FMU carries.
fn library(args: &FmuArgs) -> Result<PathBuf> {
    if let Some(path) = &args.library {
        return Ok(path.clone());
    }
    if let Some(path) = std::env::var_os("ANTISLIP_FMI_LIBRARY") {
        return Ok(PathBuf::from(path));
    }
    let exe = std::env::current_exe().context("cannot find this executable's directory")?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let path = dir.join("libantislip_fmi.so");
    if path.is_file() {
        return Ok(path);
    }
    Err(safety::usage(anyhow::anyhow!(
        "no FMU library at {}: build it with `cargo build -p antislip-fmi` (the same profile as this \
         executable) or name it with --library / ANTISLIP_FMI_LIBRARY",
        path.display()
    )))
}

/// Writes the FMU.
///
/// # Errors
/// An invalid scenario, one that gives the brake control the plant's
/// truth (an oracle), a missing library, or the file not written.
pub fn fmu(args: &FmuArgs) -> Result<ExitCode> {
    if !cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        bail!("antislip fmu writes binaries/linux64 only: run it on x86-64 Linux");
    }
    let overrides = args.scenario_options.overrides();
    let scenario = commands::load(&args.scenario, &overrides)?;
    // Both parts split the loop where an outside controller sits.
    if let Err(e) = CarPlant::outside(&scenario) {
        return Err(safety::usage(anyhow::anyhow!(
            "{}: {e}",
            args.scenario.display()
        )));
    }
    let text = std::fs::read_to_string(&args.scenario)
        .with_context(|| format!("cannot read {}", args.scenario.display()))?;
    let part = match args.part {
        FmuPart::Controller => Part::Controller,
        FmuPart::Car => Part::Car,
    };
    let library = library(args)?;
    let binary = std::fs::read(&library)
        .with_context(|| format!("cannot read the FMU library {}", library.display()))?;
    let guid = antislip_fmi::guid(part, &text, &overrides);
    let settings = scenario.settings();
    let n = scenario.vehicle().axles();
    let description = antislip_fmi::model_description(
        part,
        scenario.name(),
        n,
        settings.controller.period,
        settings.simulation.dt_s,
        settings.simulation.duration_s,
        &guid,
    );
    let config = toml::to_string(&FmuConfig {
        part,
        guid,
        overrides,
    })
    .context("cannot encode the FMU's configuration")?;
    let file = std::fs::File::create(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let so = format!("binaries/linux64/{}.so", part.model_identifier());
    for (name, bytes) in [
        ("modelDescription.xml", description.as_bytes()),
        (so.as_str(), binary.as_slice()),
        (&format!("resources/{SCENARIO_FILE}"), text.as_bytes()),
        (&format!("resources/{CONFIG_FILE}"), config.as_bytes()),
    ] {
        zip.start_file(name, options)
            .and_then(|()| zip.write_all(bytes).map_err(Into::into))
            .with_context(|| format!("cannot write {name} into {}", args.output.display()))?;
    }
    zip.finish()
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    crate::emit(&format!(
        "wrote {} ({} part of {}, {n} axles, control period {} s)\n",
        args.output.display(),
        part.name(),
        scenario.name(),
        settings.controller.period
    ))?;
    Ok(ExitCode::SUCCESS)
}

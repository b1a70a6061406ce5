//! `antislip ecu`: the scenario's car unit as the controller of a
//! hardware-in-the-loop bench (`antislip hil`), in its own process, over
//! UDP on 127.0.0.1 (frame map: docs/hil-frames.md).

use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};

use crate::cli::EcuArgs;
use crate::commands::load;

/// Runs `antislip ecu`: serves one bench run, until its end frame.
///
/// # Errors
/// An invalid scenario (exit 2), a port that cannot be bound, an I/O error.
pub fn ecu(args: &EcuArgs) -> Result<ExitCode> {
    let scenario = load(&args.scenario, &args.scenario_options.overrides())?;
    let idle = idle_timeout(args.idle_timeout_s)?;
    let mut unit = antislip_hil::Ecu::new(*scenario.car())
        .map_err(|e| crate::safety::usage(format!("{}: {e}", args.scenario.display())))?;
    let mut link = antislip_hil::Udp::listen(args.port)
        .with_context(|| format!("cannot listen on 127.0.0.1:{}", args.port))?;
    eprintln!(
        "ecu: {} listening on 127.0.0.1:{}",
        scenario.name(),
        args.port
    );
    let stats = antislip_hil::serve(&mut unit, &mut link, idle)?;
    if args.json {
        crate::emit(&format!("{}\n", serde_json::to_string_pretty(&stats)?))?;
    } else {
        crate::emit(&format!(
            "ecu: {} control periods, {} invalid datagrams, {}\n",
            stats.periods,
            stats.invalid,
            if stats.ended {
                "ended by the bench"
            } else {
                "idle timeout"
            }
        ))?;
    }
    Ok(if stats.ended {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// `--idle-timeout-s` as a duration (`None`: for ever).
///
/// # Errors
/// A usage error for a negative or non-finite value.
pub fn idle_timeout(seconds: f64) -> Result<Option<Duration>> {
    if !seconds.is_finite() || seconds < 0.0 {
        return Err(crate::safety::usage(format!(
            "--idle-timeout-s {seconds} is out of range: a number of seconds >= 0"
        )));
    }
    Ok((seconds > 0.0).then(|| Duration::from_secs_f64(seconds)))
}

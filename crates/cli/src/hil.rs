//! `antislip hil`: the simulated car (the simulator's plant without its
//! brake control) on a hardware-in-the-loop bench, exchanging CAN-sized
//! frames with a controller in another process (`antislip ecu`, or any
//! program that speaks docs/hil-frames.md) over UDP on 127.0.0.1.

use std::collections::BTreeMap;
use std::process::ExitCode;
use std::time::Duration;

use antislip_hil::{BenchConfig, BenchError, BenchStats, Mode, bench_scenario};
use antislip_sim::{NullRecorder, PlantError, Recorder, RunResult, Scenario, StopReason};
use anyhow::{Context, Result, anyhow};
use serde::Serialize;
use serde_json::Value;

use crate::cli::HilArgs;
use crate::commands::load;
use crate::log::{self, LogWriter, PendingFile, RunMetadata};

/// What a bench run produced, as `--json` prints it.
#[derive(Debug, Serialize)]
pub struct HilOutcome {
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub file: String,
    /// Seed.
    pub seed: u64,
    /// Why the run ended.
    pub stop_reason: StopReason,
    /// Simulated time at the end \[s\].
    pub final_time_s: f64,
    /// Warnings.
    pub warnings: Vec<String>,
    /// The metrics the controller's reports did not feed (absent: 0 in
    /// `metrics`).
    pub absent_metrics: Vec<String>,
    /// The plant's metrics (model §7.1), as `antislip run` prints them.
    pub metrics: Value,
    /// The bench's counts: replies, faults, holds, the watchdog, timing.
    pub bench: BenchStats,
}

/// Runs `antislip hil`.
///
/// # Errors
/// An invalid scenario or option (exit 2), a scenario whose brake control
/// needs the plant's truth (exit 2), no controller answering, an I/O error.
pub fn hil(args: &HilArgs) -> Result<ExitCode> {
    let scenario = load(&args.scenario, &args.scenario_options.overrides())?;
    if !args.timeout_s.is_finite() || args.timeout_s <= 0.0 {
        return Err(crate::safety::usage(format!(
            "--timeout-s {} is out of range: a number of seconds > 0",
            args.timeout_s
        )));
    }
    let config = BenchConfig {
        mode: if args.wall_clock {
            Mode::WallClock {
                window: Duration::from_micros(args.window_us),
                fifo_priority: (args.fifo_priority > 0).then_some(args.fifo_priority),
            }
        } else {
            Mode::LockStep {
                timeout: Duration::from_secs_f64(args.timeout_s),
            }
        },
        delay_periods: args.delay_periods,
        hold_periods: args.hold_periods,
        faults: args.faults.clone(),
        connect_timeout: Duration::from_secs(10),
    };
    let ran = match &args.output {
        None => bench_with(args, &scenario, &config, &mut NullRecorder)?,
        Some(path) => {
            crate::safety::refuse_clobbering(
                &[crate::safety::named("the scenario", &args.scenario)],
                &[crate::safety::named("the log", path)],
            )?;
            let _lock = crate::safety::OutputLock::acquire(path)?;
            let pending = PendingFile::create(path)?;
            let cannot = || format!("cannot write {}", path.display());
            let mut writer = LogWriter::new(pending.writer()?).with_context(cannot)?;
            let meta = RunMetadata {
                name: scenario.name().to_owned(),
                file: scenario.file().to_owned(),
                seed: scenario.seed(),
                controller: scenario.controller().kind.to_string(),
                discretisation: scenario.controller().discretisation.to_string(),
                overrides: args
                    .scenario_options
                    .overrides()
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect(),
                toml: scenario.toml_text(),
            };
            writer
                .metadata(log::META_ANTISLIP, log::antislip_record())
                .with_context(cannot)?;
            writer
                .metadata(log::META_SCENARIO, meta.scenario_record())
                .with_context(cannot)?;
            let ran = bench_with(args, &scenario, &config, &mut writer)?;
            if let Ok((result, stats)) = &ran {
                let mut record = BTreeMap::new();
                record.insert("bench".to_owned(), serde_json::to_string(stats)?);
                record.insert(
                    "absent_metrics".to_owned(),
                    serde_json::to_string(&result.absent_metrics)?,
                );
                record.insert(
                    "metrics".to_owned(),
                    serde_json::to_string(&result.metrics)?,
                );
                writer.metadata("hil", record).with_context(cannot)?;
                let file = writer.finish().with_context(cannot)?;
                pending.commit(file)?;
            }
            ran
        }
    };
    let (result, stats) = match ran {
        Ok(r) => r,
        Err(BenchError::Plant(e @ PlantError::Oracle { .. })) => {
            return Err(crate::safety::usage(format!(
                "{}: {e}",
                args.scenario.display()
            )));
        }
        Err(e) => return Err(anyhow!("{}: {e}", args.scenario.display())),
    };
    let outcome = HilOutcome {
        scenario: scenario.name().to_owned(),
        file: scenario.file().to_owned(),
        seed: scenario.seed(),
        stop_reason: result.stop_reason,
        final_time_s: result.final_time_s,
        warnings: result.warnings.clone(),
        absent_metrics: result.absent_metrics.clone(),
        metrics: serde_json::to_value(&result.metrics).context("cannot encode the metrics")?,
        bench: stats,
    };
    for w in &outcome.warnings {
        eprintln!("warning: {}: {w}", outcome.file);
    }
    if args.json {
        crate::emit(&(serde_json::to_string_pretty(&outcome)? + "\n"))?;
    } else {
        crate::emit(&report(&outcome))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The bench run, the controller in this process (`--in-process`) or
/// over UDP.
fn bench_with<R: Recorder>(
    args: &HilArgs,
    scenario: &Scenario,
    config: &BenchConfig,
    recorder: &mut R,
) -> Result<Result<(RunResult, BenchStats), BenchError>> {
    Ok(if args.in_process {
        let ecu = antislip_hil::Ecu::new(*scenario.car())
            .map_err(|e| crate::safety::usage(format!("{}: {e}", args.scenario.display())))?;
        let mut link = antislip_hil::Loopback::new(ecu);
        bench_scenario(scenario, &mut link, config, recorder)
    } else {
        let mut link = antislip_hil::Udp::connect(args.port)
            .with_context(|| format!("cannot open a UDP socket to 127.0.0.1:{}", args.port))?;
        bench_scenario(scenario, &mut link, config, recorder)
    })
}

fn report(o: &HilOutcome) -> String {
    let b = &o.bench;
    let mut rows = vec![vec!["bench".to_owned(), "value".to_owned()]];
    let mut row = |k: &str, v: String| rows.push(vec![k.to_owned(), v]);
    row("mode", b.mode.to_owned());
    row("periods", b.periods.to_string());
    row("fresh replies", b.fresh_replies.to_string());
    row(
        "missing / stale / invalid",
        format!(
            "{} / {} / {}",
            b.missing_replies, b.stale_replies, b.invalid_replies
        ),
    );
    row("held periods", b.held_periods.to_string());
    row("watchdog trips", b.watchdog_trips.to_string());
    row("safe-state periods", b.safe_state_periods.to_string());
    row("deadline misses", b.deadline_misses.to_string());
    row("wall time [s]", crate::table::number(b.wall_time_s));
    let mut out = format!(
        "scenario    {} ({}), seed {}\nstopped     {} at {} s\n\n",
        o.scenario,
        o.file,
        o.seed,
        o.stop_reason,
        crate::table::number(o.final_time_s)
    );
    out.push_str(&crate::table::render(&rows));
    out.push('\n');
    let mut rows = vec![vec!["metric".to_owned(), "value".to_owned()]];
    for (k, v) in crate::table::flatten(&o.metrics) {
        rows.push(vec![k, crate::table::cell(&v)]);
    }
    out.push_str(&crate::table::render(&rows));
    if !o.absent_metrics.is_empty() {
        out.push_str(&format!(
            "\nabsent (not reported by the controller): {}\n",
            o.absent_metrics.join(", ")
        ));
    }
    out
}

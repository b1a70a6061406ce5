//! `run`, `compare`, `check` and `curve`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use antislip_adhesion::{AdhesionCurve, DoubleExponential, Preset};
use antislip_sim::{Override, RunResult, Scenario, StopReason};
use antislip_sweep::RunColumn;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;
use serde_json::{Value, json};

use crate::cli::{CheckArgs, CompareArgs, ControllerChoice, CurveArgs, RunArgs};
use crate::log::{self, LogWriter, PendingFile, RunMetadata};
use crate::safety;
use crate::table;

/// Reads and validates a scenario with overrides.
///
/// # Errors
/// The simulator's [`antislip_sim::ScenarioError`]: file, line, field, what
/// to change, as a usage error (exit 2).
pub fn load(path: &Path, overrides: &[(String, String)]) -> Result<Scenario> {
    let overrides = overrides
        .iter()
        .map(|(key, value)| Override::from_key_value(key, value, format!("--set {key}={value}")))
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|e| safety::usage(format!("{}: --set: {e}", path.display())))?;
    Scenario::from_file_with_overrides(path, &overrides).map_err(safety::usage)
}

/// What one run produced, as `--json` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub file: String,
    /// Seed.
    pub seed: u64,
    /// Controller kind.
    pub controller: String,
    /// Controller discretisation.
    pub discretisation: String,
    /// Why the run ended (its one spelling, `"time-limit"`, in tables, JSON,
    /// Parquet and Python).
    pub stop_reason: StopReason,
    /// Simulated time at the end \[s\].
    pub final_time_s: f64,
    /// The log written, if any.
    pub log: Option<String>,
    /// Gain-check and other warnings.
    pub warnings: Vec<String>,
    /// The metrics of model §7.1.
    pub metrics: Value,
}

impl Outcome {
    /// A label for tables and legends: scenario name and controller.
    pub fn label(&self) -> String {
        format!("{} ({})", self.scenario, self.controller_label())
    }

    fn controller_label(&self) -> String {
        match self.controller.as_str() {
            "smc" | "stsmc" => format!("{}-{}", self.controller, self.discretisation),
            _ => self.controller.clone(),
        }
    }
}

/// A progress bar on stderr that appears only once a run has taken a
/// moment, and never when stderr is not a terminal.
pub struct Progress {
    bar: ProgressBar,
    started: Instant,
    shown: bool,
    total: u64,
    plain: safety::PlainProgress,
}

impl Progress {
    const RESOLUTION: u64 = 1000;
    const DELAY: Duration = Duration::from_millis(300);

    /// A bar over `runs` runs.
    pub fn new(runs: usize) -> Self {
        let total = Self::RESOLUTION * runs as u64;
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        if let Ok(style) =
            ProgressStyle::with_template("{prefix:>12} [{bar:40}] {percent:>3}% {msg} ({elapsed})")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        Self {
            bar,
            started: Instant::now(),
            shown: false,
            total,
            plain: safety::PlainProgress::new("simulating"),
        }
    }

    /// Run `index` has reached `fraction` ∈ [0, 1].
    pub fn update(&mut self, index: usize, fraction: f64) {
        if !self.shown && self.started.elapsed() > Self::DELAY {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        let done = (fraction.clamp(0.0, 1.0) * Self::RESOLUTION as f64) as u64;
        let position = (index as u64 * Self::RESOLUTION + done).min(self.total);
        self.bar.set_position(position);
        self.plain.tick(|| {
            format!(
                "{:.0} % ({})",
                100.0 * position as f64 / self.total.max(1) as f64,
                self.bar.message()
            )
        });
    }

    /// Names the current run.
    pub fn message(&self, message: String) {
        self.bar.set_prefix("simulating");
        self.bar.set_message(message);
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Runs `scenario`, writing its log to `log_path` if given.
///
/// # Errors
/// When the log cannot be written; nothing is then left under `log_path`.
pub fn execute(
    scenario: &Scenario,
    overrides: &[(String, String)],
    log_path: Option<&Path>,
    progress: &mut dyn FnMut(f64),
) -> Result<Outcome> {
    let meta = RunMetadata {
        name: scenario.name().to_owned(),
        file: scenario.file().to_owned(),
        seed: scenario.seed(),
        controller: scenario.controller().kind.to_string(),
        discretisation: scenario.controller().discretisation.to_string(),
        overrides: overrides.iter().map(|(k, v)| format!("{k}={v}")).collect(),
        toml: scenario.toml_text(),
    };
    let outcome = |result: &RunResult| -> Result<Outcome> {
        Ok(Outcome {
            scenario: meta.name.clone(),
            file: meta.file.clone(),
            seed: meta.seed,
            controller: meta.controller.clone(),
            discretisation: meta.discretisation.clone(),
            stop_reason: result.stop_reason,
            final_time_s: result.final_time_s,
            log: log_path.map(|p| p.display().to_string()),
            warnings: result.warnings.clone(),
            metrics: serde_json::to_value(&result.metrics).context("cannot encode the metrics")?,
        })
    };
    let Some(path) = log_path else {
        let result =
            antislip_sim::run_with_progress(scenario, &mut antislip_sim::NullRecorder, progress);
        return outcome(&result);
    };
    let pending = PendingFile::create(path)?;
    let cannot = || format!("cannot write {}", path.display());
    let mut writer = LogWriter::new(pending.writer()?).with_context(cannot)?;
    writer
        .metadata(log::META_ANTISLIP, log::antislip_record())
        .with_context(cannot)?;
    writer
        .metadata(log::META_SCENARIO, meta.scenario_record())
        .with_context(cannot)?;
    let result = antislip_sim::run_with_progress(scenario, &mut writer, progress);
    let outcome = outcome(&result)?;
    writer
        .metadata(log::META_SUMMARY, summary_record(&outcome)?)
        .with_context(cannot)?;
    let file = writer.finish().with_context(cannot)?;
    pending.commit(file)?;
    Ok(outcome)
}

fn summary_record(outcome: &Outcome) -> Result<BTreeMap<String, String>> {
    let mut m = BTreeMap::new();
    m.insert(
        RunColumn::StopReason.name().into(),
        serde_json::to_value(outcome.stop_reason)?
            .as_str()
            .unwrap_or_default()
            .to_owned(),
    );
    m.insert(
        RunColumn::FinalTime.name().into(),
        serde_json::to_string(&outcome.final_time_s)?,
    );
    m.insert("metrics".into(), serde_json::to_string(&outcome.metrics)?);
    m.insert("warnings".into(), serde_json::to_string(&outcome.warnings)?);
    Ok(m)
}

fn default_log_name(scenario: &Path) -> PathBuf {
    let stem = scenario
        .file_stem()
        .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from(format!("{stem}.mcap"))
}

fn print_warnings(outcome: &Outcome) {
    for w in &outcome.warnings {
        eprintln!("warning: {}: {w}", outcome.file);
    }
}

fn print_json(value: &impl Serialize) -> Result<()> {
    crate::emit(&(serde_json::to_string_pretty(value)? + "\n"))?;
    Ok(())
}

/// `antislip run`.
///
/// # Errors
/// A bad scenario, or a log that cannot be written.
pub fn run(args: &RunArgs) -> Result<ExitCode> {
    let overrides = args.scenario_options.overrides();
    let output = (!args.no_log).then(|| {
        args.output
            .clone()
            .unwrap_or_else(|| default_log_name(&args.scenario))
    });
    if let Some(log) = &output {
        safety::refuse_clobbering(
            &[safety::named("the scenario", &args.scenario)],
            &[safety::named("the log", log)],
        )?;
    }
    let scenario = load(&args.scenario, &overrides)?;
    // A signal quits at once: the hidden log being written is removed.
    safety::handle_signals(None);
    let _lock = output
        .as_deref()
        .map(safety::OutputLock::acquire)
        .transpose()?;
    let mut bar = Progress::new(1);
    bar.message(scenario.name().to_owned());
    let outcome = execute(&scenario, &overrides, output.as_deref(), &mut |f| {
        bar.update(0, f)
    });
    bar.finish();
    let outcome = outcome?;
    print_warnings(&outcome);
    if args.json {
        print_json(&outcome)?;
    } else {
        crate::emit(&run_report(&outcome))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The per-axle metrics as one table: a row per metric, a column per axle
/// (`axle 1` … `axle n`).
fn axle_table(axles: &[serde_json::Value]) -> String {
    let columns: Vec<Vec<(String, serde_json::Value)>> = axles.iter().map(table::flatten).collect();
    let mut header = vec!["per-axle metric".to_owned()];
    header.extend((1..=axles.len()).map(|i| format!("axle {i}")));
    let mut rows = vec![header];
    for (r, (name, _)) in columns[0].iter().enumerate() {
        let mut row = vec![name.clone()];
        for column in &columns {
            row.push(
                column
                    .get(r)
                    .map_or_else(|| "–".to_owned(), |(_, v)| table::cell(v)),
            );
        }
        rows.push(row);
    }
    table::render(&rows)
}

/// The human summary of one run.
pub fn run_report(outcome: &Outcome) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "scenario    {} ({}), seed {}",
        outcome.scenario, outcome.file, outcome.seed
    );
    let _ = writeln!(
        out,
        "controller  {} ({})",
        outcome.controller, outcome.discretisation
    );
    let _ = writeln!(
        out,
        "stopped     {} at {} s",
        outcome.stop_reason,
        table::number(outcome.final_time_s)
    );
    if let Some(log) = &outcome.log {
        let _ = writeln!(out, "log         {log}");
    }
    out.push('\n');
    let mut car = outcome.metrics.clone();
    let axles = car
        .as_object_mut()
        .and_then(|m| m.remove("axles"))
        .and_then(|a| a.as_array().cloned())
        .unwrap_or_default();
    let mut rows = vec![vec!["metric".to_owned(), "value".to_owned()]];
    for (k, v) in table::flatten(&car) {
        rows.push(vec![k, table::cell(&v)]);
    }
    out.push_str(&table::render(&rows));
    // A car's axles side by side, numbered from 1 as the log's topics
    // (/axle1/…) are; a single wheelset's one axle is the run itself.
    if axles.len() > 1 {
        out.push('\n');
        out.push_str(&axle_table(&axles));
    }
    if !outcome.warnings.is_empty() {
        let _ = writeln!(
            out,
            "\n{} warning(s), printed on stderr",
            outcome.warnings.len()
        );
    }
    out
}

/// `antislip compare`.
///
/// # Errors
/// A bad scenario, clashing log names, or a log that cannot be written.
pub fn compare(args: &CompareArgs) -> Result<ExitCode> {
    let base = args.scenario_options.overrides();
    let controllers: Vec<Option<ControllerChoice>> = if args.controllers.is_empty() {
        vec![None]
    } else {
        args.controllers.iter().copied().map(Some).collect()
    };
    // Validate everything before running anything.
    let mut plan = Vec::new();
    let mut names = BTreeMap::new();
    for path in &args.scenarios {
        for controller in &controllers {
            let mut overrides = base.clone();
            let mut stem = path
                .file_stem()
                .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
            if let Some(c) = controller {
                overrides.extend(c.overrides());
                stem = format!("{stem}-{}", c.name());
            }
            let scenario = load(path, &overrides)?;
            let log = (!args.no_log).then(|| args.output_dir.join(format!("{stem}.mcap")));
            if let Some(previous) = names.insert(stem.clone(), path.clone())
                && !args.no_log
            {
                return Err(safety::usage(format!(
                    "{} and {} would both write {stem}.mcap: give the files different names",
                    previous.display(),
                    path.display()
                )));
            }
            plan.push((scenario, overrides, log));
        }
    }
    let inputs: Vec<_> = args
        .scenarios
        .iter()
        .map(|p| safety::named("the scenario", p))
        .collect();
    let outputs: Vec<_> = plan
        .iter()
        .filter_map(|(_, _, log)| log.as_ref().map(|l| safety::named("the log", l)))
        .collect();
    safety::refuse_clobbering(&inputs, &outputs)?;
    safety::handle_signals(None);
    if !args.no_log && !args.output_dir.is_dir() {
        std::fs::create_dir_all(&args.output_dir)
            .with_context(|| format!("cannot create {}", args.output_dir.display()))?;
    }
    let _locks = safety::lock_all(plan.iter().filter_map(|(_, _, log)| log.as_deref()))?;
    let mut bar = Progress::new(plan.len());
    let mut outcomes = Vec::new();
    for (i, (scenario, overrides, log)) in plan.iter().enumerate() {
        bar.message(format!("{} ({}/{})", scenario.name(), i + 1, plan.len()));
        let outcome = execute(scenario, overrides, log.as_deref(), &mut |f| {
            bar.update(i, f)
        });
        match outcome {
            Ok(o) => outcomes.push(o),
            Err(e) => {
                bar.finish();
                return Err(e);
            }
        }
    }
    bar.finish();
    for o in &outcomes {
        print_warnings(o);
    }
    if args.json {
        print_json(&outcomes)?;
    } else {
        crate::emit(&compare_report(&outcomes))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The human side-by-side table of several runs.
pub fn compare_report(outcomes: &[Outcome]) -> String {
    let mut header = vec!["metric".to_owned()];
    header.extend(outcomes.iter().map(Outcome::label));
    let mut rows = vec![header];
    let mut line = |name: &str, f: &dyn Fn(&Outcome) -> String| {
        let mut row = vec![name.to_owned()];
        row.extend(outcomes.iter().map(f));
        rows.push(row);
    };
    line(RunColumn::StopReason.name(), &|o| o.stop_reason.to_string());
    line(RunColumn::FinalTime.name(), &|o| {
        table::number(o.final_time_s)
    });
    line(RunColumn::Seed.name(), &|o| o.seed.to_string());
    // The union of the metric paths, in first-seen order; the axles
    // numbered from 1 (`axle1.…`), as the log's topics are.
    let flat: Vec<Vec<(String, Value)>> = outcomes
        .iter()
        .map(|o| table::flatten_metrics(&o.metrics))
        .collect();
    let mut keys: Vec<String> = Vec::new();
    for f in &flat {
        for (k, _) in f {
            if !keys.contains(k) {
                keys.push(k.clone());
            }
        }
    }
    for key in keys {
        let mut row = vec![key.clone()];
        for f in &flat {
            row.push(
                f.iter()
                    .find(|(k, _)| *k == key)
                    .map_or_else(String::new, |(_, v)| table::cell(v)),
            );
        }
        rows.push(row);
    }
    let mut out = table::render(&rows);
    let logs: Vec<_> = outcomes.iter().filter_map(|o| o.log.as_deref()).collect();
    if !logs.is_empty() {
        let _ = writeln!(out, "\nlogs: {}", logs.join(" "));
    }
    out
}

/// `antislip check`.
///
/// # Errors
/// Only when printing fails: bad scenarios are reported and give exit 1.
pub fn check(args: &CheckArgs) -> Result<ExitCode> {
    let overrides = args.scenario_options.overrides();
    let mut reports = Vec::new();
    let mut failed = false;
    for path in &args.scenarios {
        match load(path, &overrides) {
            Ok(scenario) => {
                let warnings = scenario.warnings();
                for w in &warnings {
                    eprintln!("warning: {}: {w}", path.display());
                }
                let acknowledged = scenario.acknowledged_warnings();
                if args.resolved {
                    let text = scenario
                        .resolved_toml()
                        .map_err(|e| anyhow::anyhow!("writing {} as TOML: {e}", path.display()))?;
                    crate::emit(&format!(
                        "# {}, every default filled in (antislip check --resolved)\n{text}",
                        path.display()
                    ))?;
                } else if !args.json {
                    for w in &acknowledged {
                        crate::emit(&format!("acknowledged: {}: {w}\n", path.display()))?;
                    }
                    crate::emit(&format!(
                        "ok: {} ({}: {} surface segment(s), controller {}, {} s)\n",
                        path.display(),
                        if scenario.name().is_empty() {
                            "unnamed"
                        } else {
                            scenario.name()
                        },
                        scenario.track().surfaces.len(),
                        scenario.controller().kind,
                        table::number(scenario.settings().simulation.duration_s),
                    ))?;
                }
                reports.push(json!({
                    "file": path.display().to_string(),
                    "ok": true,
                    "name": scenario.name(),
                    "errors": [],
                    "warnings": warnings,
                    "acknowledged_warnings": acknowledged,
                }));
            }
            Err(e) => {
                failed = true;
                eprintln!("error: {}", safety::readable(&format!("{e:#}")));
                reports.push(json!({
                    "file": path.display().to_string(),
                    "ok": false,
                    "errors": [format!("{e:#}")],
                    "warnings": [],
                }));
            }
        }
    }
    if args.json {
        print_json(&reports)?;
    }
    Ok(if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}

/// A curve named on the command line.
#[derive(Debug, Clone, Serialize)]
struct NamedCurve {
    name: String,
    c1: f64,
    c2: f64,
    a: f64,
    b: f64,
    #[serde(skip)]
    curve: DoubleExponential<f64>,
}

fn parse_curve(spec: &str) -> Result<NamedCurve> {
    let curve = if let Some(p) = Preset::from_name(spec) {
        p.curve::<f64>()
    } else if spec.contains(',') {
        let parts: Vec<&str> = spec.split(',').map(str::trim).collect();
        if parts.len() != 4 {
            bail!("`{spec}`: give four parameters c1,c2,a,b (for example 1.0,1.0,0.54,1.2)");
        }
        let mut v = [0.0; 4];
        for (x, p) in v.iter_mut().zip(&parts) {
            *x = p
                .parse()
                .with_context(|| format!("`{spec}`: `{p}` is not a number"))?;
        }
        DoubleExponential::new(v[0], v[1], v[2], v[3])
            .map_err(|e| anyhow::anyhow!("`{spec}`: {e}"))?
    } else {
        let names: Vec<_> = Preset::ALL.iter().map(|p| p.name()).collect();
        bail!(
            "unknown curve `{spec}`: use a preset ({}) or parameters c1,c2,a,b",
            names.join(", ")
        );
    };
    Ok(NamedCurve {
        name: spec.to_owned(),
        c1: curve.c1(),
        c2: curve.c2(),
        a: curve.a(),
        b: curve.b(),
        curve,
    })
}

/// `antislip curve`.
///
/// # Errors
/// An unknown preset or invalid parameters.
pub fn curve(args: &CurveArgs) -> Result<ExitCode> {
    if !(args.max_slip.is_finite() && args.max_slip > 0.0) {
        bail!(
            "--max-slip must be a finite number > 0, not {}",
            args.max_slip
        );
    }
    let curves = args
        .curves
        .iter()
        .map(|s| parse_curve(s))
        .collect::<Result<Vec<_>>>()?;
    let slips: Vec<f64> = (0..args.points)
        .map(|i| args.max_slip * f64::from(i) / f64::from(args.points - 1))
        .collect();
    if args.json {
        let out: Vec<Value> = curves
            .iter()
            .map(|c| {
                let peak = c.curve.peak();
                json!({
                    "name": c.name,
                    "params": {"c1": c.c1, "c2": c.c2, "a": c.a, "b": c.b},
                    "peak": {"slip_velocity_m_s": peak.slip_velocity, "mu": peak.mu},
                    "points": slips.iter().map(|&s| json!({
                        "slip_m_s": s, "mu": c.curve.mu(s), "slope_s_m": c.curve.slope(s)
                    })).collect::<Vec<_>>(),
                })
            })
            .collect();
        print_json(&out)?;
        return Ok(ExitCode::SUCCESS);
    }
    let mut rows = vec![vec![
        "curve".to_owned(),
        "c1".into(),
        "c2".into(),
        "a [s/m]".into(),
        "b [s/m]".into(),
        "v_s* [m/s]".into(),
        "μ*".into(),
    ]];
    for c in &curves {
        let peak = c.curve.peak();
        rows.push(vec![
            c.name.clone(),
            table::number(c.c1),
            table::number(c.c2),
            table::number(c.a),
            table::number(c.b),
            table::number(peak.slip_velocity),
            table::number(peak.mu),
        ]);
    }
    let mut text = table::render(&rows);
    text.push('\n');
    let mut header = vec!["v_s [m/s]".to_owned()];
    for c in &curves {
        header.push(format!("μ {}", c.name));
        if curves.len() == 1 {
            header.push("dμ/dv_s [s/m]".into());
        }
    }
    let mut rows = vec![header];
    for &s in &slips {
        let mut row = vec![table::number(s)];
        for c in &curves {
            row.push(format!("{:.6}", c.curve.mu(s)));
            if curves.len() == 1 {
                row.push(format!("{:.6}", c.curve.slope(s)));
            }
        }
        rows.push(row);
    }
    text.push_str(&table::render(&rows));
    crate::emit(&text)?;
    Ok(ExitCode::SUCCESS)
}

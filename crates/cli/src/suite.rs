//! `antislip suite`: a WSP type-test programme (`antislip_sweep::suite`) run
//! on every core through the sweep engine, judged on the worst seed of each
//! test, printed as a table or JSON, written as a self-contained HTML
//! report; `--rerun` re-runs one row with its MCAP log, `--compare` runs
//! the programme for every strategy and prints a Markdown table.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use antislip_sim::Override;
use antislip_sweep::suite::{CriterionVerdict, Programme, ProgrammeOptions, Test};
use antislip_sweep::{Cell, Row, RunColumn};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::cli::SuiteArgs;
use crate::log::PendingFile;
use crate::outcome::{
    SuiteOutcome, TestOutcome, limit_text, rerun_command, shell_word, short, suite_command_words,
    value_text,
};
use crate::safety;
use crate::table;

/// Exit status: a criterion failed.
pub const FAILED: u8 = 1;
/// Exit status: a usage error (a bad option, an invalid programme).
pub const USAGE: u8 = 2;
/// Exit status: the runs finished but a result could not be written.
pub const NOT_WRITTEN: u8 = 3;

/// A strategy of `--compare`: a label and the changes that select it.
#[derive(Debug, Clone)]
pub struct Strategy {
    /// The control law, as the table names it.
    pub law: &'static str,
    /// `ideal` or `pneumatic`.
    pub actuation: &'static str,
    /// The `--set` changes.
    pub set: Vec<(String, String)>,
}

/// The strategies of `--compare`, in the table's order: every law of the
/// controller crate ([`LAWS`]) × {ideal, pneumatic} actuation.
pub fn strategies() -> Vec<Strategy> {
    let mut out = Vec::new();
    for &(law, changes) in LAWS {
        for actuation in ["ideal", "pneumatic"] {
            let mut set: Vec<(String, String)> = changes
                .iter()
                .map(|&(k, v)| (k.to_owned(), format!("\"{v}\"")))
                .collect();
            set.push(("actuation.kind".to_owned(), format!("\"{actuation}\"")));
            out.push(Strategy {
                law,
                actuation,
                set,
            });
        }
    }
    out
}

/// The laws of `--compare`: the table's label and the `--set` changes
/// (keys of the scenario's `[controller]` table, string values) that
/// select it. Every `controller.kind` of the controller crate is here (a
/// test of the CLI enumerates the kinds), the paper's two laws in both
/// discretisations, the threshold law with its simple and its full
/// (industry) phases.
pub const LAWS: &[(&str, &[(&str, &str)])] = &[
    (
        "STSMC, implicit (paper)",
        &[
            ("controller.kind", "stsmc"),
            ("controller.discretisation", "implicit"),
        ],
    ),
    (
        "STSMC, explicit (paper)",
        &[
            ("controller.kind", "stsmc"),
            ("controller.discretisation", "explicit"),
        ],
    ),
    (
        "SMC, implicit",
        &[
            ("controller.kind", "smc"),
            ("controller.discretisation", "implicit"),
        ],
    ),
    (
        "SMC, explicit",
        &[
            ("controller.kind", "smc"),
            ("controller.discretisation", "explicit"),
        ],
    ),
    ("rule-based WSP", &[("controller.kind", "rule-based")]),
    (
        "rule-based WSP, full phases",
        &[
            ("controller.kind", "rule-based"),
            ("controller.rule_based.phases", "full"),
        ],
    ),
    ("perturbation ES", &[("controller.kind", "perturbation-es")]),
    ("sliding-mode ES", &[("controller.kind", "sliding-mode-es")]),
    (
        "disturbance observer",
        &[("controller.kind", "disturbance-observer")],
    ),
    ("no WSP", &[("controller.kind", "none")]),
];

fn usage(message: impl std::fmt::Display) -> ExitCode {
    let _ = writeln!(
        std::io::stderr(),
        "error: {}",
        safety::readable(&message.to_string())
    );
    ExitCode::from(USAGE)
}

fn overrides(set: &[(String, String)]) -> std::result::Result<Vec<Override>, String> {
    set.iter()
        .map(|(k, v)| Override::from_key_value(k, v, format!("--set {k}={v}")))
        .collect()
}

/// Reads the programme with `set` and the seeds of the command line.
fn load(args: &SuiteArgs, set: &[(String, String)]) -> std::result::Result<Programme, String> {
    let options = ProgrammeOptions {
        seeds: args.seeds,
        set: overrides(set)?,
    };
    let programme = Programme::from_file(&args.programme, &options).map_err(|e| e.to_string())?;
    for name in &args.tests {
        if programme.test(name).is_none() {
            let names: Vec<&str> = programme.tests().iter().map(|t| t.name.as_str()).collect();
            return Err(format!(
                "{}: there is no test `{name}`: the programme has {}",
                args.programme.display(),
                names.join(", ")
            ));
        }
    }
    Ok(programme)
}

/// `antislip suite`.
///
/// # Errors
/// None: every failure is reported and turned into the exit status (see
/// [`crate::cli::SUITE_EXIT`]).
pub fn suite(args: &SuiteArgs) -> Result<ExitCode> {
    if args.compare {
        return compare(args);
    }
    let programme = match load(args, &args.set) {
        Ok(p) => p,
        Err(e) => return Ok(usage(e)),
    };
    if let Some((test, index)) = &args.rerun {
        return rerun(args, &programme, test, *index);
    }
    let outputs: Vec<_> = args
        .html
        .iter()
        .map(|h| safety::named("--html", h))
        .collect();
    if let Err(e) = safety::refuse_clobbering(&inputs(args, &programme), &outputs) {
        return Ok(usage(e));
    }
    // Fail before running when the report cannot be written.
    let _locks = match safety::lock_all(args.html.as_deref()) {
        Ok(l) => l,
        Err(e) => return Ok(usage(format!("{e:#}"))),
    };
    if let Some(html) = &args.html
        && let Err(e) = PendingFile::create(html)
    {
        return Ok(usage(format!("{e:#}")));
    }
    safety::handle_signals(Some("the runs in progress finish; nothing is written"));
    let selected = selected(&programme, &args.tests);
    let outcome = run_programme(&programme, &selected, args.jobs, "testing")?;
    if let Some(code) = interrupted(&outcome) {
        return Ok(code);
    }
    let mut status = if outcome.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(FAILED)
    };
    let mut report = None;
    if let Some(html) = &args.html {
        let written = crate::report::write(html, &outcome, args)
            .with_context(|| format!("cannot write the report {}", html.display()));
        match written {
            Ok(()) => report = Some(html),
            Err(e) => {
                let _ = writeln!(std::io::stderr(), "error: {e:#}");
                status = ExitCode::from(NOT_WRITTEN);
            }
        }
    }
    let text = if args.json {
        let mut j = to_json(&outcome, args);
        j["report"] = json!(report.map(|p| p.display().to_string()));
        serde_json::to_string_pretty(&j)? + "\n"
    } else {
        let mut t = render(&outcome);
        // Only a report that was written is named.
        if let Some(html) = report {
            let _ = writeln!(t, "report: {}", html.display());
        }
        t
    };
    crate::emit(&text)?;
    Ok(status)
}

/// The files a programme reads: the programme and every test's scenario.
fn inputs(args: &SuiteArgs, programme: &Programme) -> Vec<(String, PathBuf)> {
    let mut inputs = vec![safety::named("the programme", &args.programme)];
    for t in programme.tests() {
        inputs.push(safety::named(
            &format!("the scenario of test {}", t.name),
            t.sweep.base().file(),
        ));
    }
    inputs
}

/// After a signal: what ran, and the exit status (128 + the signal).
fn interrupted(outcome: &SuiteOutcome<'_>) -> Option<ExitCode> {
    let signal = safety::stop_requested()?;
    let done: usize = outcome.tests.iter().map(|t| t.rows.len()).sum();
    let _ = writeln!(
        std::io::stderr(),
        "interrupted ({}): {done} of {} runs done, no verdict and nothing written",
        safety::signal_name(signal),
        outcome.runs,
    );
    Some(ExitCode::from(safety::signal_exit(signal)))
}

/// The tests to run: those named, or all.
fn selected<'a>(programme: &'a Programme, names: &[String]) -> Vec<&'a Test> {
    programme
        .tests()
        .iter()
        .filter(|t| names.is_empty() || names.contains(&t.name))
        .collect()
}

fn progress_bar(len: u64, prefix: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{prefix:>8} [{bar:40}] {pos}/{len} runs, ETA {eta} ({elapsed})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(prefix.to_owned());
    bar
}

/// Runs every row of `tests` on `jobs` threads (default: every core) and
/// judges each test.
///
/// # Errors
/// When the thread pool cannot start.
pub fn run_programme<'a>(
    programme: &'a Programme,
    tests: &[&'a Test],
    jobs: Option<u32>,
    prefix: &str,
) -> Result<SuiteOutcome<'a>> {
    let jobs = jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, usize::from),
        |j| j as usize,
    );
    let runs: u64 = tests.iter().map(|t| t.sweep.len()).sum();
    let bar = progress_bar(runs, prefix);
    let plain = safety::PlainProgress::new(prefix);
    let started = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("suite-{i}"))
        .build()
        .context("cannot start the thread pool")?;
    let mut rows: Vec<(usize, Row)> = pool.install(|| {
        // Enumerated lazily: the (test, index) pairs are never held.
        (0..tests.len())
            .into_par_iter()
            .flat_map(|t| {
                // (at most MAX_RUNS: a usize on every target)
                let len = usize::try_from(tests[t].sweep.len()).unwrap_or(usize::MAX);
                (0..len)
                    .into_par_iter()
                    .with_max_len(1)
                    .map(move |i| (t, i as u64))
            })
            .filter_map(|(t, i)| {
                if safety::stop_requested().is_some() {
                    return None;
                }
                // In range: i < the test's sweep length.
                let row = tests[t].sweep.run(i).ok();
                bar.inc(1);
                plain.tick(|| format!("{} of {runs} runs", bar.position()));
                row.map(|r| (t, r))
            })
            .collect()
    });
    bar.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();
    rows.sort_by_key(|(t, r)| (*t, r.index));
    let mut outcomes: Vec<TestOutcome<'a>> = tests
        .iter()
        .map(|&test| TestOutcome {
            test,
            rows: Vec::new(),
            verdict: test.evaluate(&[]),
        })
        .collect();
    for (t, row) in rows {
        outcomes[t].rows.push(row);
    }
    for o in &mut outcomes {
        o.verdict = o.test.evaluate(&o.rows);
    }
    Ok(SuiteOutcome {
        programme,
        tests: outcomes,
        wall_s,
        jobs,
        runs,
    })
}

/// The seeds (replications) of a criterion's rows that fail it, and all
/// its seeds: a seed fails when any of its rows (grid points) fails.
pub fn seed_counts(v: &CriterionVerdict) -> (usize, usize) {
    let all: std::collections::BTreeSet<u64> = v.values.iter().map(|s| s.replication).collect();
    let failed: std::collections::BTreeSet<u64> = v.failures().map(|s| s.replication).collect();
    (failed.len(), all.len())
}

/// The terminal table: one line per test and criterion.
pub fn render(outcome: &SuiteOutcome<'_>) -> String {
    let mut rows = vec![
        [
            "test",
            "criterion",
            "limit",
            "worst",
            "worst row",
            "median",
            "min – max",
            "result",
        ]
        .map(str::to_owned)
        .to_vec(),
    ];
    let mut total = 0;
    let mut passed = 0;
    for t in &outcome.tests {
        for v in &t.verdict.criteria {
            total += 1;
            if v.passed {
                passed += 1;
            }
            let c = &v.criterion;
            let worst = v.worst_value();
            let spread = v.spread();
            let median = spread.map(|s| s.median);
            let (failed_seeds, seeds) = seed_counts(v);
            rows.push(vec![
                t.test.name.clone(),
                c.name.clone(),
                limit_text(c),
                worst.map_or_else(|| "–".into(), |w| value_text(&c.metric, w.value)),
                worst.map_or_else(|| "–".into(), |w| w.index.to_string()),
                median.map_or_else(|| "–".into(), |m| value_text(&c.metric, Some(m))),
                spread.map_or_else(
                    || "–".into(),
                    |s| {
                        format!(
                            "{} – {}",
                            value_text(&c.metric, Some(s.min)),
                            value_text(&c.metric, Some(s.max))
                        )
                    },
                ),
                if v.passed {
                    "pass".into()
                } else {
                    format!("FAIL ({failed_seeds}/{seeds} seeds)")
                },
            ]);
        }
    }
    let mut text = String::new();
    let p = outcome.programme;
    let runs: usize = outcome.tests.iter().map(|t| t.rows.len()).sum();
    let _ = writeln!(
        text,
        "{}{} — {} test(s), {runs} runs in {} s on {} thread(s)\n",
        p.file(),
        if p.name().is_empty() {
            String::new()
        } else {
            format!(" ({})", p.name())
        },
        outcome.tests.len(),
        table::number((outcome.wall_s * 10.0).round() / 10.0),
        outcome.jobs,
    );
    text.push_str(&table::render(&rows));
    let _ = writeln!(
        text,
        "\n{passed} of {total} criteria passed: {}",
        if outcome.passed() { "PASSED" } else { "FAILED" }
    );
    if outcome
        .tests
        .iter()
        .flat_map(|t| &t.test.criteria)
        .any(|c| c.basis.is_placeholder())
    {
        text.push_str(
            "* placeholder limit: not the standard's figure (not in any source this project has); set it from the standard\n",
        );
    }
    for t in &outcome.tests {
        for (name, reason) in &t.test.skipped {
            let _ = writeln!(text, "{} skips {name}: {reason}", t.test.name);
        }
    }
    for t in &outcome.tests {
        for row in t.rows.iter().filter(|r| !r.is_ok()) {
            let _ = writeln!(
                text,
                "{} row {} (seed {}) failed: {}",
                t.test.name,
                row.index,
                row.seed,
                row.status()
            );
        }
    }
    text
}

fn cell_json(cell: &Cell) -> Value {
    match cell {
        Cell::Int(i) => json!(i),
        Cell::Float(x) => serde_json::Number::from_f64(*x).map_or(Value::Null, Value::Number),
        Cell::Bool(b) => json!(b),
        Cell::Text(s) => json!(s),
    }
}

fn number_json(x: Option<f64>) -> Value {
    x.and_then(serde_json::Number::from_f64)
        .map_or(Value::Null, Value::Number)
}

fn verdict_json(v: &CriterionVerdict) -> Value {
    let c = &v.criterion;
    let spread = v.spread();
    json!({
        "name": c.name,
        "metric": c.metric,
        "bound": c.bound.key(),
        "limit": c.bound.limit(),
        "basis": c.basis.to_string(),
        "placeholder": c.basis.is_placeholder(),
        "description": c.description,
        "passed": v.passed,
        "worst": v.worst_value().map(|w| json!({
            (RunColumn::Index.name()): w.index,
            (RunColumn::Replication.name()): w.replication,
            (RunColumn::Seed.name()): w.seed,
            "value": number_json(w.value),
            "missing": w.missing,
        })),
        "failed_rows": v.failures().map(|f| f.index).collect::<Vec<_>>(),
        "distribution": spread.map(|s| json!({
            "count": s.count,
            "min": s.min,
            "median": s.median,
            "mean": s.mean,
            "max": s.max,
            "std": s.std,
        })),
        "values": v.values.iter().map(|s| number_json(s.value)).collect::<Vec<_>>(),
    })
}

fn row_json(row: &Row, criteria: &[CriterionVerdict], args: &SuiteArgs, test: &str) -> Value {
    let mut values = serde_json::Map::new();
    for (k, v) in &row.values {
        values.insert(k.clone(), cell_json(v));
    }
    let mut measured = serde_json::Map::new();
    for c in criteria {
        let v = c.criterion.value(row);
        measured.insert(c.criterion.name.clone(), number_json(v.value));
    }
    // Every metric column of the row (null: no value), for the comparisons
    // that read more than the criteria (valve switchings, torque variation).
    let mut metrics = serde_json::Map::new();
    for (k, v) in &row.metrics {
        metrics.insert(k.clone(), v.as_ref().map_or(Value::Null, cell_json));
    }
    json!({
        (RunColumn::Index.name()): row.index,
        (RunColumn::Replication.name()): row.replication,
        (RunColumn::Seed.name()): row.seed,
        (RunColumn::Status.name()): row.status(),
        "values": Value::Object(values),
        "criteria": Value::Object(measured),
        "metrics": Value::Object(metrics),
        "rerun": rerun_command(args, test, row.index),
    })
}

/// The outcome as `--json` prints it.
pub fn to_json(outcome: &SuiteOutcome<'_>, args: &SuiteArgs) -> Value {
    let p = outcome.programme;
    json!({
        "programme": {
            "file": p.file(),
            "name": p.name(),
            "description": p.description(),
            "seed": p.seed(),
            "seeds": p.seeds(),
        },
        "version": env!("CARGO_PKG_VERSION"),
        "set": args.set.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>(),
        "passed": outcome.passed(),
        "report": args.html.as_ref().map(|p| p.display().to_string()),
        "runs": outcome.tests.iter().map(|t| t.rows.len()).sum::<usize>(),
        "wall_s": outcome.wall_s,
        "jobs": outcome.jobs,
        "tests": outcome.tests.iter().map(|t| json!({
            "name": t.test.name,
            "description": t.test.description,
            "scenario": t.test.scenario_path,
            "runs": t.rows.len(),
            "passed": t.verdict.passed,
            "worst_index": t.verdict.worst_index,
            "criteria": t.verdict.criteria.iter().map(verdict_json).collect::<Vec<_>>(),
            "skipped": t.test.skipped.iter().map(|(n, r)| json!({ "name": n, "reason": r })).collect::<Vec<_>>(),
            "rows": t.rows.iter().map(|r| row_json(r, &t.verdict.criteria, args, &t.test.name)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}

/// `--rerun TEST:INDEX`: one row with its MCAP log; exit 1 when it fails a
/// criterion.
fn rerun(args: &SuiteArgs, programme: &Programme, test: &str, index: u64) -> Result<ExitCode> {
    let Some(t) = programme.test(test) else {
        let names: Vec<&str> = programme.tests().iter().map(|t| t.name.as_str()).collect();
        return Ok(usage(format!(
            "{}: there is no test `{test}`: the programme has {}",
            args.programme.display(),
            names.join(", ")
        )));
    };
    let variant = match t.sweep.variant(index) {
        Ok(v) => v,
        Err(e) => return Ok(usage(format!("--rerun {test}:{index}: {e}"))),
    };
    let log = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{test}-{index}.mcap")));
    let scenario = match &variant.scenario {
        Ok(s) => s,
        Err(e) => {
            let _ = writeln!(
                std::io::stderr(),
                "error: row {index} of {test} has no scenario: {e}"
            );
            return Ok(ExitCode::from(FAILED));
        }
    };
    let values: Vec<(String, String)> = variant
        .values
        .iter()
        .map(|(k, v)| (k.clone(), v.to_string()))
        .chain([("seed".to_owned(), variant.seed.to_string())])
        .collect();
    if let Err(e) =
        safety::refuse_clobbering(&inputs(args, programme), &[safety::named("-o", &log)])
    {
        return Ok(usage(e));
    }
    let _lock = match safety::OutputLock::acquire(&log) {
        Ok(l) => l,
        Err(e) => return Ok(usage(format!("{e:#}"))),
    };
    if let Err(e) = PendingFile::create(&log) {
        return Ok(usage(format!("{e:#}")));
    }
    // A signal quits at once: the hidden log being written is removed.
    safety::handle_signals(None);
    // The log and the row side by side (the same run, bit for bit).
    let (outcome, row) = rayon::join(
        || crate::commands::execute(scenario, &values, Some(&log), &mut |_| {}),
        || variant.run(),
    );
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "error: {e:#}");
            return Ok(ExitCode::from(NOT_WRITTEN));
        }
    };
    let verdict = t.evaluate(std::slice::from_ref(&row));
    let mut rows = vec![
        ["criterion", "limit", "value", "result"]
            .map(str::to_owned)
            .to_vec(),
    ];
    for v in &verdict.criteria {
        let c = &v.criterion;
        rows.push(vec![
            c.name.clone(),
            limit_text(c),
            value_text(&c.metric, v.values[0].value),
            if v.passed { "pass" } else { "FAIL" }.into(),
        ]);
    }
    if args.json {
        let out = json!({
            "test": test,
            "index": index,
            "seed": variant.seed,
            "log": log.display().to_string(),
            "passed": verdict.passed,
            "criteria": verdict.criteria.iter().map(verdict_json).collect::<Vec<_>>(),
            "metrics": outcome.metrics,
        });
        crate::emit(&(serde_json::to_string_pretty(&out)? + "\n"))?;
    } else {
        let mut text = format!(
            "{test} row {index} (replication {}, seed {}): log {}\n",
            variant.replication,
            variant.seed,
            log.display()
        );
        for (k, v) in &variant.values {
            let _ = writeln!(text, "  {k} = {v}");
        }
        text.push('\n');
        text.push_str(&table::render(&rows));
        let _ = writeln!(
            text,
            "\n{}: antislip plot {} -o figures",
            if verdict.passed { "passed" } else { "FAILED" },
            shell_word(&log.display().to_string())
        );
        crate::emit(&text)?;
    }
    Ok(if verdict.passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(FAILED)
    })
}

/// The row of the comparison table for one strategy.
fn compare_cells(strategy: &Strategy, outcome: &SuiteOutcome<'_>) -> Vec<String> {
    let mut cells = vec![strategy.law.to_owned(), strategy.actuation.to_owned()];
    let total: usize = outcome.tests.iter().map(|t| t.verdict.criteria.len()).sum();
    let passed: usize = outcome
        .tests
        .iter()
        .map(|t| t.verdict.criteria.iter().filter(|c| c.passed).count())
        .sum();
    cells.push(format!("{passed}/{total}"));
    // (the worst value as the cell shows it, whether it passed)
    let worst_of = |t: &TestOutcome<'_>, metric: &str| -> Option<(String, bool)> {
        t.verdict
            .criteria
            .iter()
            .find(|c| c.criterion.metric == metric)
            .map(|c| {
                let text = match c.worst_value() {
                    None => "–".to_owned(),
                    Some(w) => match w.value {
                        Some(x) => value_text(metric, Some(x)),
                        None if w
                            .missing
                            .as_deref()
                            .is_some_and(|m| m.contains("did not stop")) =>
                        {
                            "no stop".to_owned()
                        }
                        None => "failed run".to_owned(),
                    },
                };
                (text, c.passed)
            })
    };
    for t in &outcome.tests {
        let ext = worst_of(t, "stopping_distance_extension");
        let util = worst_of(t, "adhesion_utilisation");
        let part = |x: Option<(String, bool)>| match x {
            None => "–".to_owned(),
            Some((s, true)) => s,
            Some((s, false)) => format!("**{s}**"),
        };
        let failed: Vec<&str> = t
            .verdict
            .criteria
            .iter()
            .filter(|c| !c.passed)
            .filter(|c| {
                c.criterion.metric != "stopping_distance_extension"
                    && c.criterion.metric != "adhesion_utilisation"
            })
            .map(|c| c.criterion.name.as_str())
            .collect();
        let mut cell = format!("{} / {}", part(ext), part(util));
        if !failed.is_empty() {
            let _ = write!(cell, " ✗ {}", failed.join(", "));
        }
        cells.push(cell);
    }
    let max_of = |metric: &str| -> String {
        let x = outcome
            .tests
            .iter()
            .flat_map(|t| &t.rows)
            .filter_map(|r| r.cell(metric).as_ref().and_then(Cell::as_f64))
            .fold(f64::NEG_INFINITY, f64::max);
        if x.is_finite() {
            short(x)
        } else {
            "–".into()
        }
    };
    cells.push(max_of("vented_air_normal_litres"));
    cells.push(max_of("wheel_lock_time_above_cut_out_s"));
    cells
}

/// The command that reproduces a `--compare` table.
pub fn compare_command(args: &SuiteArgs) -> String {
    let mut words = suite_command_words(args);
    words.push("--compare".to_owned());
    words.join(" ")
}

/// `--compare`: the programme for every strategy; a Markdown table.
fn compare(args: &SuiteArgs) -> Result<ExitCode> {
    if let Some(md) = &args.markdown
        && let Err(e) = PendingFile::create(md)
    {
        return Ok(usage(format!("{e:#}")));
    }
    let strategies = strategies();
    // Validate every strategy's programme before the first run.
    let mut programmes = Vec::new();
    for s in &strategies {
        let mut set = args.set.clone();
        set.extend(s.set.iter().cloned());
        match load(args, &set) {
            Ok(p) => programmes.push(p),
            Err(e) => return Ok(usage(format!("strategy {} / {}: {e}", s.law, s.actuation))),
        }
    }
    if let Some(p) = programmes.first() {
        let outputs: Vec<_> = args
            .markdown
            .iter()
            .map(|m| safety::named("--markdown", m))
            .collect();
        if let Err(e) = safety::refuse_clobbering(&inputs(args, p), &outputs) {
            return Ok(usage(e));
        }
    }
    let _locks = match safety::lock_all(args.markdown.as_deref()) {
        Ok(l) => l,
        Err(e) => return Ok(usage(format!("{e:#}"))),
    };
    safety::handle_signals(Some("the runs in progress finish; nothing is written"));
    let started = Instant::now();
    let mut lines: Vec<Vec<String>> = Vec::new();
    let mut json_out = Vec::new();
    let mut header: Vec<String> = ["law", "actuation", "criteria passed"]
        .map(str::to_owned)
        .to_vec();
    for (s, programme) in strategies.iter().zip(&programmes) {
        let tests = selected(programme, &args.tests);
        let outcome = run_programme(
            programme,
            &tests,
            args.jobs,
            &format!("{} {}", s.kind_short(), s.actuation),
        )?;
        if let Some(code) = interrupted(&outcome) {
            return Ok(code);
        }
        if lines.is_empty() {
            for t in &outcome.tests {
                header.push(format!("{}: extension / utilisation", t.test.name));
            }
            header.push("max vented air [NL]".into());
            header.push("max lock above cut-out [s]".into());
        }
        lines.push(compare_cells(s, &outcome));
        // Its rows re-run with the strategy's changes.
        let mut with_strategy = args.clone();
        with_strategy.compare = false;
        with_strategy.markdown = None;
        with_strategy.set.extend(s.set.iter().cloned());
        let mut j = to_json(&outcome, &with_strategy);
        j["strategy"] = json!({ "law": s.law, "actuation": s.actuation, "set": s.set.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>() });
        json_out.push(j);
        let _ = writeln!(
            std::io::stderr(),
            "{} / {}: {} s",
            s.law,
            s.actuation,
            table::number((outcome.wall_s * 10.0).round() / 10.0)
        );
    }
    let wall = started.elapsed().as_secs_f64();
    let seeds = programmes.first().map_or(0, |p| p.seeds());
    let mut md = String::new();
    let _ = writeln!(md, "| {} |", header.join(" | "));
    let _ = writeln!(md, "|{}", "---|".repeat(header.len()));
    for l in &lines {
        let _ = writeln!(md, "| {} |", l.join(" | "));
    }
    let _ = writeln!(
        md,
        "\nEach cell: the worst seed's stopping-distance extension / the worst seed's adhesion utilisation over {seeds} seed(s); **bold**: fails its limit; ✗: the other criteria that fail. Generated by `{}` (antislip {}), {} s on {} thread(s).",
        compare_command(args),
        env!("CARGO_PKG_VERSION"),
        table::number(wall.round()),
        args.jobs.map_or_else(
            || std::thread::available_parallelism().map_or(1, usize::from),
            |j| j as usize
        ),
    );
    if let Some(path) = &args.markdown {
        let pending = PendingFile::create(path)?;
        let mut w = pending.writer()?;
        w.write_all(md.as_bytes())?;
        pending.commit(w)?;
    }
    if args.json {
        crate::emit(&(serde_json::to_string_pretty(&Value::Array(json_out))? + "\n"))?;
    } else {
        crate::emit(&md)?;
    }
    Ok(ExitCode::SUCCESS)
}

impl Strategy {
    fn kind_short(&self) -> String {
        self.set
            .iter()
            .filter(|(k, _)| k.starts_with("controller"))
            .map(|(_, v)| v.trim_matches('"'))
            .collect::<Vec<_>>()
            .join("-")
    }
}

//! `antislip sweep` and `antislip summarise`: every variant of a sweep
//! file on all cores (rayon), one row per run into a Parquet table written
//! atomically, `--resume`, `--only`, `--fail-fast`, Ctrl-C keeping the
//! rows done, and per-group summaries.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use antislip_sim::Override;
use antislip_sweep::{Cell, Row, RunColumn, Sweep};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::cli::{SummariseArgs, SummaryOptions, SweepArgs};
use crate::results::{
    self, META_BASE, META_COMPLETE, META_DIGEST, META_RUNS, META_SWEEP, META_VERSION, Table,
};
use crate::safety;
use crate::summary;
use crate::table;

/// How often a running sweep rewrites its table (atomically), so a sweep
/// that is killed keeps its rows for `--resume`.
pub const CHECKPOINT: Duration = Duration::from_secs(30);

/// [`CHECKPOINT`], or `ANTISLIP_CHECKPOINT_INTERVAL_S` seconds when that
/// is set to a number > 0 (the tests' short interval).
fn checkpoint_interval() -> Duration {
    std::env::var("ANTISLIP_CHECKPOINT_INTERVAL_S")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0)
        .map_or(CHECKPOINT, Duration::from_secs_f64)
}

/// Exit code of a sweep stopped by Ctrl-C (128 + SIGINT, as shells report;
/// SIGTERM gives 143, SIGHUP 129: [`safety::signal_exit`]).
pub const INTERRUPTED: u8 = 130;

/// `antislip sweep`.
///
/// # Errors
/// A bad sweep file (before anything runs), an output that cannot be
/// written, or a `--resume` table from another sweep.
pub fn sweep(args: &SweepArgs) -> Result<ExitCode> {
    let mut outputs = Vec::new();
    if let Some(o) = &args.output {
        outputs.push(safety::named("-o", o));
    }
    if let Some(c) = &args.csv {
        outputs.push(safety::named("--csv", c));
    }
    if let Some(log) = &args.log {
        outputs.push(safety::named("--log", log));
    }
    if let Some(o) = args
        .output
        .as_ref()
        .filter(|o| o.extension().is_some_and(|e| e == "mcap"))
    {
        return Err(safety::usage(format!(
            "-o {} is the Parquet table: the run's MCAP log is --log {} (with --only N)",
            o.display(),
            o.display()
        )));
    }
    let options = &args.summary_options;
    if let Some(p) = &options.plot {
        outputs.push(safety::named("--plot", p));
    }
    // Every option is read or refused: --by and --metrics shape the summary
    // and the figure, and without either they would do nothing.
    if !args.summary
        && options.plot.is_none()
        && !(options.by.is_empty() && options.metrics.is_empty())
    {
        return Err(safety::usage(
            "--by and --metrics shape the summary: give --summary (print it) or --plot FILE (draw it), or leave them out",
        ));
    }
    if args.only.is_some() && (args.summary || options.plot.is_some()) {
        return Err(safety::usage(
            "--only re-runs one row: --summary and --plot summarise a whole table (use `antislip summarise TABLE`)",
        ));
    }
    let mut inputs = vec![safety::named("the sweep file", &args.sweep)];
    safety::refuse_clobbering(&inputs, &outputs)?;
    let sweep = {
        let mut validating = Validating::new();
        Sweep::from_file_with_progress(&args.sweep, &mut |done, points| {
            validating.tick(done, points);
        })
        .map_err(safety::usage)?
    };
    let text = std::fs::read_to_string(&args.sweep)
        .with_context(|| format!("cannot read {}", args.sweep.display()))?;
    let (sweep, text) = with_command_line_changes(sweep, text, args)?;
    inputs.push(safety::named("the base scenario", sweep.base().file()));
    safety::refuse_clobbering(&inputs, &outputs)?;
    let version = env!("CARGO_PKG_VERSION");
    let base = sweep.base().toml_text();
    let digest = results::digest(&[&resolved_sweep(&text), &base, version]);
    let runs = sweep.len().to_string();
    let metadata_of = |complete: bool| {
        [
            (META_SWEEP, text.clone()),
            (META_VERSION, version.to_owned()),
            (META_BASE, base.clone()),
            (META_DIGEST, digest.clone()),
            (META_RUNS, runs.clone()),
            (META_COMPLETE, complete.to_string()),
        ]
    };
    let metadata = metadata_of(true);
    if let Some(index) = args.only {
        return only(&sweep, index, args, &metadata_of(sweep.len() == 1));
    }
    let Some(output) = args.output.as_deref() else {
        bail!("give the output table with -o FILE.parquet");
    };
    // Held to the end: a second writer of these files is refused.
    let _locks = safety::lock_all(outputs.iter().map(|(_, p)| p.as_path()))?;
    let mut table = Table::new(sweep.columns().to_vec());
    let mut done: HashSet<u64> = HashSet::new();
    if args.resume {
        if output.exists() {
            table = resume_from(&sweep, output, &metadata)?;
            done = table.indices().into_iter().collect();
        } else {
            eprintln!(
                "note: {} does not exist yet: running every variant",
                output.display()
            );
        }
    }
    // Enumerated lazily: the indices are never held in memory.
    let todo_len = sweep.len() - done.len() as u64;
    let todo = || (0..sweep.len()).filter(|i| !done.contains(i));
    let jobs = args.jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, usize::from),
        |j| j as usize,
    );
    // Fail before running when the output cannot be written (a temporary
    // file in its directory, removed at once: nothing is replaced yet).
    drop(crate::log::PendingFile::create(output).map_err(|e| safety::usage(format!("{e:#}")))?);

    let stop = AtomicBool::new(false);
    safety::handle_signals(Some(
        "the runs in progress finish, then the rows done are written",
    ));
    let bar = progress_bar(todo_len);
    let started = Instant::now();
    let first_failure: std::sync::Mutex<Option<Row>> = std::sync::Mutex::new(None);
    let failed = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<Row>();
    let mut new_rows = 0usize;
    let mut last_checkpoint = Instant::now();
    let result: Result<()> = std::thread::scope(|scope| {
        let worker = scope.spawn(|| -> Result<()> {
            let run = |index: u64| -> Option<Row> {
                if stop.load(Ordering::SeqCst) || safety::stop_requested().is_some() {
                    return None;
                }
                // In range: `todo` holds indices below the sweep's length.
                let row = sweep.run(index).ok()?;
                if !row.is_ok() {
                    failed.fetch_add(1, Ordering::SeqCst);
                    if args.fail_fast {
                        stop.store(true, Ordering::SeqCst);
                        if let Ok(mut f) = first_failure.lock()
                            && f.is_none()
                        {
                            *f = Some(row.clone());
                        }
                    }
                }
                Some(row)
            };
            // With one thread the plain loop (the single-threaded baseline),
            // in the pool too, so that a car's units also run one after the
            // other (`antislip_sim::UNIT_THREADS_VAR`).
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(jobs)
                .thread_name(|i| format!("sweep-{i}"))
                .build()
                .context("cannot start the thread pool")?;
            pool.install(|| {
                if jobs == 1 {
                    for index in todo() {
                        match run(index) {
                            Some(row) => {
                                if tx.send(row).is_err() {
                                    break;
                                }
                            }
                            None => break,
                        }
                    }
                    drop(tx);
                } else {
                    // (at most MAX_RUNS: a usize on every target)
                    let len = usize::try_from(sweep.len()).unwrap_or(usize::MAX);
                    (0..len)
                        .into_par_iter()
                        .with_max_len(1)
                        .map(|i| i as u64)
                        .filter(|i| !done.contains(i))
                        .for_each_with(tx, |tx, index| {
                            if let Some(row) = run(index) {
                                let _ = tx.send(row);
                            }
                        });
                }
            });
            Ok(())
        });
        let mut checkpoint: Result<()> = Ok(());
        let plain = safety::PlainProgress::new("sweeping");
        let interval = checkpoint_interval();
        for row in rx {
            table.push(&row);
            new_rows += 1;
            bar.inc(1);
            plain.tick(|| format!("{new_rows} of {todo_len} runs"));
            if checkpoint.is_ok() && last_checkpoint.elapsed() >= interval {
                let mut snapshot = table.clone();
                snapshot.sort_by_index();
                checkpoint = snapshot.save_parquet(output, &metadata_of(false));
                if checkpoint.is_err() {
                    // Stop at the first failed write: the runs still to
                    // come could not be kept either.
                    stop.store(true, Ordering::SeqCst);
                }
                last_checkpoint = Instant::now();
            }
        }
        let joined = worker
            .join()
            .map_err(|_| anyhow::anyhow!("the sweep's worker thread panicked"))?;
        checkpoint.context("a checkpoint could not be written: the sweep stopped")?;
        joined
    });
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    table.sort_by_index();
    // The rows done are written whatever happened to the runs.
    let complete = table.rows.len() as u64 == sweep.len();
    table.save_parquet(output, &metadata_of(complete))?;
    if let Some(csv) = &args.csv {
        let note = (!complete).then(|| {
            format!(
                "partial: {} of {} runs of {} (interrupted or stopped): finish it with antislip sweep --resume",
                table.rows.len(),
                sweep.len(),
                args.sweep.display()
            )
        });
        table.save_csv_noting(csv, note.as_deref())?;
    }
    result?;
    let failed = failed.load(Ordering::SeqCst);
    let signal = safety::stop_requested();
    let interrupted = signal.is_some();
    let rate = if wall > 0.0 {
        new_rows as f64 / wall
    } else {
        0.0
    };
    let groups = if args.summary || options.plot.is_some() {
        let groups = summary::summarise(&table, &options.by, &options.metrics)?;
        if let Some(path) = &options.plot {
            crate::distribution::write(&groups, path, DISTRIBUTION_SIZE)?;
        }
        Some(groups).filter(|_| args.summary)
    } else {
        None
    };
    if args.json {
        let out = json!({
            "sweep": args.sweep.display().to_string(),
            "output": output.display().to_string(),
            "runs": sweep.len(),
            "rows": table.rows.len(),
            "new": new_rows,
            "resumed": done.len(),
            "failed_new": failed,
            "jobs": jobs,
            "wall_s": wall,
            "runs_per_s": rate,
            "interrupted": interrupted,
            "summary": groups,
        });
        crate::emit(&(serde_json::to_string_pretty(&out)? + "\n"))?;
    } else {
        let mut text = format!(
            "{} of {} runs in {}: {new_rows} run now in {} s ({} runs/s on {jobs} thread(s)), {} resumed; {failed} failed\n",
            table.rows.len(),
            sweep.len(),
            output.display(),
            table::number(wall),
            table::number(rate),
            done.len(),
        );
        if let Some(csv) = &args.csv {
            text.push_str(&format!("csv: {}\n", csv.display()));
        }
        if let Some(groups) = &groups {
            text.push('\n');
            text.push_str(&summary::render(groups, &args.summary_options.by));
        }
        crate::emit(&text)?;
    }
    if interrupted {
        eprintln!(
            "interrupted: {} of {} rows written; run again with --resume to finish",
            table.rows.len(),
            sweep.len()
        );
        return Ok(ExitCode::from(
            signal.map_or(INTERRUPTED, safety::signal_exit),
        ));
    }
    if args.fail_fast
        && let Some(row) = first_failure.lock().ok().and_then(|f| f.clone())
    {
        eprintln!(
            "error: variant {} failed (--fail-fast): {}",
            row.index,
            row.status()
        );
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

/// The progress of a grid's validation (≈ 0.15 ms per point in a release
/// build: over two minutes for a million points) on stderr: a bar on a
/// terminal, else a plain line at the runs' interval (`validating: 5120 of
/// 100000 grid points after 10 s`). Nothing for a grid validated within
/// one reporting step.
struct Validating {
    bar: Option<ProgressBar>,
    plain: safety::PlainProgress,
}

impl Validating {
    fn new() -> Self {
        Self {
            bar: None,
            plain: safety::PlainProgress::new("validating"),
        }
    }

    fn tick(&mut self, done: u64, points: u64) {
        if done >= points {
            if let Some(bar) = self.bar.take() {
                bar.finish_and_clear();
            }
            return;
        }
        let bar = self.bar.get_or_insert_with(|| {
            let bar = ProgressBar::with_draw_target(Some(points), ProgressDrawTarget::stderr());
            if let Ok(style) = ProgressStyle::with_template(
                "{prefix:>10} [{bar:40}] {pos}/{len} grid points, ETA {eta} ({elapsed})",
            ) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar.set_prefix("validating");
            bar
        });
        bar.set_position(done);
        self.plain
            .tick(|| format!("{done} of {points} grid points"));
    }
}

impl Drop for Validating {
    fn drop(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

fn progress_bar(len: u64) -> ProgressBar {
    // indicatif draws nothing when stderr is not a terminal.
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{prefix:>8} [{bar:40}] {pos}/{len} runs, {per_sec}, ETA {eta} ({elapsed})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix("sweeping");
    bar
}

/// The rows of an existing table, after checking that `sweep` would give
/// the same columns, and the same values and seeds at those indices.
fn resume_from(sweep: &Sweep, path: &Path, metadata: &[(&str, String)]) -> Result<Table> {
    let (old, old_meta) = Table::load_parquet(path)?;
    let ours = |key: &str| {
        metadata
            .iter()
            .find(|(k, _)| *k == key)
            .map_or("", |(_, v)| v.as_str())
    };
    match old_meta.get(META_DIGEST) {
        None => eprintln!(
            "warning: {} has no digest of its sweep (written by an older antislip): only its columns, values and seeds are checked",
            path.display()
        ),
        Some(d) if d == ours(META_DIGEST) => {}
        Some(_) => {
            let theirs = |key: &str| old_meta.get(key).map_or("", String::as_str);
            let what = if theirs(META_VERSION) != ours(META_VERSION) {
                format!(
                    "it was written by antislip {}, this is {}",
                    theirs(META_VERSION),
                    ours(META_VERSION)
                )
            } else if resolved_sweep(theirs(META_SWEEP)) != resolved_sweep(ours(META_SWEEP)) {
                format!(
                    "the sweep file changed since: {}",
                    first_difference(
                        &resolved_sweep(theirs(META_SWEEP)),
                        &resolved_sweep(ours(META_SWEEP))
                    )
                )
            } else {
                format!(
                    "the base scenario changed since: {}",
                    first_difference(theirs(META_BASE), ours(META_BASE))
                )
            };
            return Err(safety::usage(format!(
                "cannot resume {}: {what}; its rows would mix two configurations (run without --resume to start again, or write elsewhere with -o)",
                path.display()
            )));
        }
    }
    let expected: Vec<(&str, &str)> = sweep
        .columns()
        .iter()
        .map(|c| (c.name.as_str(), c.kind.name()))
        .collect();
    let found: Vec<(&str, &str)> = old
        .columns
        .iter()
        .map(|c| (c.name.as_str(), c.kind.name()))
        .collect();
    if expected != found {
        bail!(
            "{} has other columns than this sweep gives: it was written by another sweep (remove it, or write elsewhere with -o)",
            path.display()
        );
    }
    let mut table = Table::new(sweep.columns().to_vec());
    for row in &old.rows {
        let index = match table
            .column(RunColumn::Index.name())
            .and_then(|i| row[i].as_ref())
        {
            Some(Cell::Int(i)) => u64::try_from(*i).ok(),
            _ => None,
        };
        let Some(index) = index.filter(|&i| i < sweep.len()) else {
            bail!(
                "{} has a row whose index is not one of this sweep's (0..{})",
                path.display(),
                sweep.len()
            );
        };
        let variant = sweep.variant(index)?;
        for (name, value) in variant
            .values
            .iter()
            .map(|(k, v)| (k.as_str(), Some(v.clone())))
            .chain([("seed", Some(Cell::Int(variant.seed as i64)))])
        {
            let j = table.column(name).unwrap_or_default();
            if !same(&row[j], &value) {
                bail!(
                    "row {index} of {} has {name} = {}, but this sweep gives {}: it was written by another sweep",
                    path.display(),
                    show(&row[j]),
                    show(&value)
                );
            }
        }
        table.rows.push(row.clone());
    }
    Ok(table)
}

/// The sweep file as the digest sees it: its TOML, comments and layout
/// aside (written again by the toml crate), without `replications`
/// (raising it keeps every row's index: `--resume` then runs the new
/// seeds; a change from derived seeds to none is caught by the seeds).
fn resolved_sweep(text: &str) -> String {
    match toml::from_str::<toml::Table>(text) {
        Ok(mut t) => {
            t.remove("replications");
            toml::to_string(&t).unwrap_or_else(|_| text.to_owned())
        }
        Err(_) => text.to_owned(),
    }
}

/// Where two texts first differ: `line N: `old` → `new``.
fn first_difference(old: &str, new: &str) -> String {
    let (a, b): (Vec<&str>, Vec<&str>) = (old.lines().collect(), new.lines().collect());
    let n = a.len().max(b.len());
    for i in 0..n {
        let (x, y) = (a.get(i).copied(), b.get(i).copied());
        if x != y {
            let show = |l: Option<&str>| {
                l.map_or_else(
                    || "(nothing)".to_owned(),
                    |l| format!("`{}`", safety::cut(l.trim(), 80)),
                )
            };
            return format!("line {}: {} → {}", i + 1, show(x), show(y));
        }
    }
    "the same lines, other bytes".to_owned()
}

/// Cells equal bit for bit (floats by their bits, so NaN equals NaN).
fn same(a: &Option<Cell>, b: &Option<Cell>) -> bool {
    match (a, b) {
        (Some(Cell::Float(x)), Some(Cell::Float(y))) => x.to_bits() == y.to_bits(),
        _ => a == b,
    }
}

fn show(cell: &Option<Cell>) -> String {
    cell.as_ref()
        .map_or_else(|| "null".into(), ToString::to_string)
}

fn json_cell(cell: &Option<Cell>) -> Value {
    match cell {
        None => Value::Null,
        Some(Cell::Int(i)) => json!(i),
        Some(Cell::Float(x)) => serde_json::Number::from_f64(*x).map_or(Value::Null, Value::Number),
        Some(Cell::Bool(b)) => json!(b),
        Some(Cell::Text(s)) => json!(s),
    }
}

/// `--only INDEX`: re-runs one variant and prints its row; compares it
/// with the row of an existing output table, or writes a table of it.
fn only(
    sweep: &Sweep,
    index: u64,
    args: &SweepArgs,
    metadata: &[(&str, String)],
) -> Result<ExitCode> {
    // Held to the end, as a whole sweep holds its outputs' (the log's is
    // taken where it is written): a second writer of these is refused.
    let _locks = safety::lock_all(args.output.iter().chain(&args.csv).map(PathBuf::as_path))?;
    let row = match &args.log {
        None => sweep.run(index).map_err(anyhow::Error::new)?,
        Some(log) => run_with_log(sweep, index, log)?,
    };
    let columns = sweep.columns();
    let cells = row.cells(columns);
    let mut compared: Option<(String, Vec<String>)> = None;
    if let Some(output) = &args.output {
        if output.exists() {
            let (old, _) = Table::load_parquet(output)?;
            let i = old
                .column(RunColumn::Index.name())
                .context("the table has no index column")?;
            let Some(old_row) = old
                .rows
                .iter()
                .find(|r| matches!(&r[i], Some(Cell::Int(n)) if *n == index as i64))
            else {
                bail!("{} has no row {index}", output.display());
            };
            let mut differ = Vec::new();
            for (c, cell) in columns.iter().zip(&cells) {
                match old.column(&c.name) {
                    Some(j) if same(&old_row[j], cell) => {}
                    Some(j) => differ.push(format!(
                        "{}: {} there, {} now",
                        c.name,
                        show(&old_row[j]),
                        show(cell)
                    )),
                    None => differ.push(format!("{}: not in the table", c.name)),
                }
            }
            compared = Some((output.display().to_string(), differ));
        } else {
            let mut table = Table::new(columns.to_vec());
            table.push(&row);
            table.save_parquet(output, metadata)?;
        }
    }
    if let Some(csv) = &args.csv {
        let mut table = Table::new(columns.to_vec());
        table.push(&row);
        table.save_csv(csv)?;
    }
    if args.json {
        let mut object = serde_json::Map::new();
        for (c, cell) in columns.iter().zip(&cells) {
            object.insert(c.name.clone(), json_cell(cell));
        }
        let mut out = json!({ "row": Value::Object(object) });
        if let Some((file, differ)) = &compared {
            out["compared_with"] = json!(file);
            out["identical"] = json!(differ.is_empty());
            out["differences"] = json!(differ);
        }
        crate::emit(&(serde_json::to_string_pretty(&out)? + "\n"))?;
    } else {
        let mut rows = vec![vec!["column".to_owned(), "value".to_owned()]];
        for (c, cell) in columns.iter().zip(&cells) {
            rows.push(vec![
                c.name.clone(),
                match cell {
                    None => "–".to_owned(),
                    Some(Cell::Float(x)) => format!("{x:?}"),
                    Some(other) => other.to_string(),
                },
            ]);
        }
        let mut text = table::render(&rows);
        if let Some((file, differ)) = &compared {
            if differ.is_empty() {
                text.push_str(&format!(
                    "\nrow {index} is identical, bit for bit, to row {index} of {file}\n"
                ));
            } else {
                text.push_str(&format!(
                    "\nrow {index} differs from row {index} of {file}:\n  {}\n",
                    differ.join("\n  ")
                ));
            }
        }
        crate::emit(&text)?;
    }
    let differs = compared.is_some_and(|(_, d)| !d.is_empty());
    Ok(if differs || (args.fail_fast && !row.is_ok()) {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}

/// The sweep with `--set` and `--replications` applied, and the text that
/// stands for it in the table's metadata and digest: the file itself
/// without them; with them, the changed document after a comment naming
/// the changes (so `--resume` with other changes is refused, as a changed
/// file is).
fn with_command_line_changes(
    sweep: Sweep,
    text: String,
    args: &SweepArgs,
) -> Result<(Sweep, String)> {
    if args.set.is_empty() && args.replications.is_none() {
        return Ok((sweep, text));
    }
    let file = args.sweep.display().to_string();
    let mut document: toml::Table = text
        .parse()
        .with_context(|| format!("reading {file} as TOML"))?;
    let mut changes = Vec::new();
    if !args.set.is_empty() {
        let set = document
            .entry("set")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let Some(set) = set.as_table_mut() else {
            return Err(safety::usage(format!("{file}: `set` is not a table")));
        };
        for (key, value) in &args.set {
            let change = Override::from_key_value(key, value, format!("--set {key}={value}"))
                .map_err(safety::usage)?;
            if let Some(value) = change.value {
                set.insert(key.clone(), value);
            }
            changes.push(change.label);
        }
    }
    if let Some(n) = args.replications {
        let n = i64::try_from(n).map_err(|_| safety::usage("--replications is too large"))?;
        document.insert("replications".into(), toml::Value::Integer(n));
        changes.push(format!("--replications {n}"));
    }
    let dir = args.sweep.parent().unwrap_or_else(|| Path::new("."));
    let mut validating = Validating::new();
    let changed = Sweep::from_document_with_progress(document.clone(), &file, dir, &mut |d, n| {
        validating.tick(d, n);
    })
    .map_err(|e| safety::usage(format!("{e} (with {})", changes.join(" "))))?;
    drop(validating);
    let text = format!(
        "# {file} with {}\n{}",
        changes.join(" "),
        toml::to_string(&document).context("writing the changed sweep as TOML")?
    );
    drop(sweep);
    Ok((changed, text))
}

/// Row `index` of `sweep`, with its run's MCAP log written to `log` (the
/// log's run and the row's side by side: the same run, bit for bit).
fn run_with_log(sweep: &Sweep, index: u64, log: &Path) -> Result<Row> {
    let variant = sweep.variant(index).map_err(safety::usage)?;
    let scenario = variant
        .scenario
        .as_ref()
        .map_err(|e| anyhow::anyhow!("row {index} has no scenario to log: {e}"))?;
    let values: Vec<(String, String)> = variant
        .values
        .iter()
        .map(|(k, v)| (k.clone(), v.to_string()))
        .chain([("seed".to_owned(), variant.seed.to_string())])
        .collect();
    let _lock = safety::OutputLock::acquire(log).map_err(|e| safety::usage(format!("{e:#}")))?;
    drop(crate::log::PendingFile::create(log).map_err(|e| safety::usage(format!("{e:#}")))?);
    // A signal quits at once: the hidden log being written is removed.
    safety::handle_signals(None);
    let (outcome, row) = rayon::join(
        || crate::commands::execute(scenario, &values, Some(log), &mut |_| {}),
        || variant.run(),
    );
    outcome.map_err(|e| {
        anyhow::Error::new(safety::Coded {
            code: safety::NOT_WRITTEN,
            message: format!("{e:#}"),
        })
    })?;
    Ok(row)
}

/// The distribution figure's size [px].
const DISTRIBUTION_SIZE: (u32, u32) = (1200, 420);

/// `antislip summarise`.
///
/// # Errors
/// A table that cannot be read, or a group or metric it does not have.
pub fn summarise(args: &SummariseArgs) -> Result<ExitCode> {
    // The figure, the one output: not the table, locked against a second
    // writer (which also removes its stale hidden files), and its hidden
    // file removed by a signal.
    let _lock = match &args.summary_options.plot {
        Some(plot) => {
            safety::refuse_clobbering(
                &[safety::named("the table", &args.table)],
                &[safety::named("--plot", plot)],
            )?;
            safety::handle_signals(None);
            Some(safety::OutputLock::acquire(plot)?)
        }
        None => None,
    };
    let (table, metadata) = Table::load_parquet(&args.table)?;
    if let Some(w) = results::partial_warning(&args.table, &metadata, table.rows.len()) {
        eprintln!("warning: {w}");
    }
    print_summary(&table, &args.summary_options, args.json)?;
    Ok(ExitCode::SUCCESS)
}

fn print_summary(table: &Table, options: &SummaryOptions, as_json: bool) -> Result<()> {
    let groups = summary::summarise(table, &options.by, &options.metrics)?;
    if let Some(path) = &options.plot {
        crate::distribution::write(&groups, path, DISTRIBUTION_SIZE)?;
    }
    if as_json {
        crate::emit(&(serde_json::to_string_pretty(&groups)? + "\n"))?;
    } else {
        crate::emit(&summary::render(&groups, &options.by))?;
    }
    Ok(())
}

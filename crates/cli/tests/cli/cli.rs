//! The `antislip` binary end to end (assert_cmd): every subcommand on the
//! shipped scenarios, the log read back with the Rust MCAP reader,
//! reproducibility, usage errors and the broken-scenario corpus.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use predicates::prelude::*;
use serde_json::Value;

use crate::common::{antislip, entries, manifest_dir, paper_straight, write};

/// The per-axle streams: `/axle{i}/{stream}`.
const AXLE_STREAMS: [&str; 4] = ["plant", "sensors", "estimator", "controller"];

/// The topics of a run of `axles` axles, with `/speed` if `speed`.
fn topics(axles: usize, speed: bool) -> Vec<String> {
    let mut t = vec!["/vehicle".to_owned(), "/track".to_owned()];
    for i in 1..=axles {
        t.extend(AXLE_STREAMS.iter().map(|s| format!("/axle{i}/{s}")));
    }
    if speed {
        t.push("/speed".to_owned());
    }
    t.sort();
    t
}

/// The topics of a one-axle run without a reference-speed estimator.
fn single_wheelset() -> Vec<String> {
    topics(1, false)
}

fn fixture() -> PathBuf {
    manifest_dir().join("tests/fixtures/small.toml")
}

/// The shipped scenarios (`scenarios/*.toml` at the repository root).
fn shipped() -> Vec<PathBuf> {
    let dir = manifest_dir().join("../../scenarios");
    let mut files: Vec<PathBuf> = fs::read_dir(&dir)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "toml"))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    assert!(!files.is_empty(), "no scenarios in {}", dir.display());
    files
}

/// What a log holds, checked against the layout the CLI promises.
struct CheckedLog {
    counts: BTreeMap<String, u64>,
    /// Log times [ns] of each topic's messages.
    times: BTreeMap<String, Vec<u64>>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    end_ns: u64,
}

/// The schema each topic must have.
fn schema_name(topic: &str) -> &'static str {
    match topic.rsplit('/').next().unwrap_or_default() {
        "vehicle" => "antislip.VehicleSample",
        "track" => "antislip.TrackSample",
        "speed" => "antislip.SpeedSample",
        "plant" => "antislip.PlantSample",
        "sensors" => "antislip.SensorSample",
        "estimator" => "antislip.EstimatorSample",
        "controller" => "antislip.ControllerSample",
        other => panic!("unexpected topic {other}"),
    }
}

/// Reads a log with the Rust reader and checks: exactly the topics of a
/// run with `axles` axles (and `/speed` if `speed`), each with its JSON
/// schema, every message valid JSON with exactly the schema's fields and
/// types, times non-decreasing, per-channel sequences, one message per
/// control period on every control-period topic (all at the same times),
/// the estimators of all axles at the same times, summary statistics
/// agreeing with the messages, and the metadata records.
fn check_axle_log(path: &Path, axles: usize, speed: bool) -> CheckedLog {
    let bytes = fs::read(path).expect("the log exists");
    let summary = mcap::Summary::read(&bytes)
        .expect("a readable summary")
        .expect("a summary section");
    let mut schemas: BTreeMap<String, Value> = BTreeMap::new();
    for channel in summary.channels.values() {
        assert_eq!(channel.message_encoding, "json");
        let schema = channel.schema.as_ref().expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(
            schema.name,
            schema_name(&channel.topic),
            "{}",
            channel.topic
        );
        let schema: Value = serde_json::from_slice(&schema.data).expect("a JSON schema");
        assert_eq!(schema["type"], "object");
        schemas.insert(channel.topic.clone(), schema);
    }
    assert_eq!(
        schemas.keys().cloned().collect::<Vec<_>>(),
        topics(axles, speed)
    );
    // One schema per sample type, shared by the axles' channels.
    assert_eq!(summary.schemas.len(), 6 + usize::from(speed));

    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut times: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    let mut sequences: BTreeMap<String, u32> = BTreeMap::new();
    let mut last = 0;
    for message in mcap::MessageStream::new(&bytes).expect("readable messages") {
        let message = message.expect("a readable message");
        let topic = message.channel.topic.clone();
        assert!(
            message.log_time >= last,
            "{topic}: time goes back at {}",
            message.log_time
        );
        assert_eq!(message.log_time, message.publish_time);
        last = message.log_time;
        let expected_sequence = sequences.entry(topic.clone()).or_insert(0);
        assert_eq!(message.sequence, *expected_sequence);
        *expected_sequence += 1;
        let value: Value = serde_json::from_slice(&message.data).expect("a JSON message");
        let fields = value.as_object().expect("a JSON object");
        let properties = schemas[&topic]["properties"]
            .as_object()
            .expect("schema properties");
        assert_eq!(
            fields.keys().collect::<Vec<_>>(),
            properties.keys().collect::<Vec<_>>(),
            "{topic}: fields differ from the schema"
        );
        for (name, v) in fields {
            let ok = match properties[name]["type"].as_str().expect("a field type") {
                "number" => v.is_number(),
                "boolean" => v.is_boolean(),
                other => panic!("unexpected schema type {other}"),
            };
            assert!(ok, "{topic}.{name} = {v} does not match its schema");
        }
        times
            .entry(topic.clone())
            .or_default()
            .push(message.log_time);
        *counts.entry(topic).or_insert(0) += 1;
    }
    let stats = summary.stats.expect("statistics");
    assert_eq!(stats.message_count, counts.values().sum::<u64>());
    assert_eq!(stats.message_end_time, last);
    for topic in topics(axles, speed) {
        assert!(
            counts.get(&topic).copied().unwrap_or(0) > 0,
            "{topic} has no messages"
        );
    }
    // Control-period streams: one message per period, all at the same
    // times (one each control period); the estimators of all axles at the
    // same times, no more often.
    let control = &times["/vehicle"];
    let period = control[1] - control[0];
    assert!(
        control.windows(2).all(|w| w[1] - w[0] == period),
        "the control periods are not equally spaced"
    );
    for topic in topics(axles, speed) {
        if topic.ends_with("/estimator") {
            assert_eq!(times[&topic], times["/axle1/estimator"], "{topic}");
        } else {
            assert_eq!(
                &times[&topic], control,
                "{topic}: not one per control period"
            );
        }
    }
    // The estimators: every estimation period, a whole number of control
    // periods, from the first control period on.
    let estimator = &times["/axle1/estimator"];
    assert_eq!(estimator[0], control[0]);
    if estimator.len() > 1 {
        let every = estimator[1] - estimator[0];
        assert_eq!(
            every % period,
            0,
            "{every} ns is not a whole number of periods"
        );
        assert!(estimator.windows(2).all(|w| w[1] - w[0] == every));
        let per = (every / period) as usize;
        assert_eq!(estimator.len(), control.len().div_ceil(per));
    }

    let mut metadata: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for index in &summary.metadata_indexes {
        let record = mcap::read::metadata(&bytes, index).expect("a metadata record");
        metadata.insert(record.name, record.metadata);
    }
    assert_eq!(metadata["antislip"]["version"], env!("CARGO_PKG_VERSION"));
    let scenario = &metadata["scenario"];
    for key in [
        "name",
        "file",
        "seed",
        "controller",
        "discretisation",
        "overrides",
        "toml",
    ] {
        assert!(scenario.contains_key(key), "scenario metadata lacks {key}");
    }
    scenario["seed"].parse::<u64>().expect("a numeric seed");
    let summary_meta = &metadata["summary"];
    let metrics: Value = serde_json::from_str(&summary_meta["metrics"]).expect("metrics as JSON");
    assert!(metrics["rms_error_to_optimum_m_s"].is_number());
    let _: Vec<String> = serde_json::from_str(&summary_meta["warnings"]).expect("warnings as JSON");
    assert!(summary_meta.contains_key("stop_reason"));
    CheckedLog {
        counts,
        times,
        metadata,
        end_ns: last,
    }
}

/// [`check_axle_log`] for a run of the paper's single wheelset.
fn check_log(path: &Path) -> CheckedLog {
    check_axle_log(path, 1, false)
}

// ------------------------------------------------------------- usage errors

#[test]
fn help_and_version_succeed() {
    antislip()
        .arg("--help")
        .assert()
        .success()
        .stdout(predicate::str::contains("compare"));
    antislip()
        .arg("--version")
        .assert()
        .success()
        .stdout(predicate::str::contains(env!("CARGO_PKG_VERSION")));
    for sub in ["run", "compare", "check", "curve", "plot", "inspect"] {
        antislip().args([sub, "--help"]).assert().success();
    }
}

#[test]
fn usage_errors_exit_2() {
    antislip().assert().code(2);
    antislip().arg("frobnicate").assert().code(2);
    antislip().arg("run").assert().code(2);
    antislip()
        .args(["run", "x.toml", "--seed", "minus-one"])
        .assert()
        .code(2);
    antislip()
        .args(["run", "x.toml", "--set", "novalue"])
        .assert()
        .code(2);
    antislip()
        .args(["compare", "x.toml", "--controller", "pid"])
        .assert()
        .code(2);
    antislip()
        .args(["plot", "x.mcap", "--format", "gif"])
        .assert()
        .code(2);
    antislip().args(["curve"]).assert().code(2);
}

// -------------------------------------------------------------------- check

#[test]
fn check_accepts_every_shipped_scenario() {
    for file in shipped() {
        antislip()
            .arg("check")
            .arg(&file)
            .assert()
            .success()
            .stdout(predicate::str::contains("ok:"))
            .stderr(predicate::str::contains("panicked").not());
    }
    let out = antislip()
        .arg("check")
        .arg("--json")
        .args(shipped())
        .assert()
        .success();
    let reports: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(reports.as_array().unwrap().len(), shipped().len());
    assert!(reports.as_array().unwrap().iter().all(|r| r["ok"] == true));
}

#[test]
fn check_resolved_prints_a_scenario_that_runs_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let out = antislip()
        .args(["check", "--resolved"])
        .arg(paper_straight())
        .assert()
        .success();
    let text = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert!(
        text.starts_with("# "),
        "a header comment names the file: {text}"
    );
    for key in ["k1_sqrt_m_per_s", "dt_s", "[estimator.rls]"] {
        assert!(text.contains(key), "every default is written: {key}");
    }
    let resolved = write(dir.path(), "resolved.toml", &text);
    let metrics = |file: &Path| -> Value {
        let out = antislip()
            .arg("run")
            .arg(file)
            .arg("--json")
            .arg("-o")
            .arg(dir.path().join(format!(
                "{}.mcap",
                file.file_stem().unwrap().to_string_lossy()
            )))
            .assert()
            .success();
        let result: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
        result["metrics"].clone()
    };
    assert_eq!(metrics(&resolved), metrics(&paper_straight()));
}

#[test]
fn an_acknowledged_warning_is_listed_by_check_and_not_warned() {
    antislip()
        .arg("check")
        .arg(paper_straight())
        .assert()
        .success()
        .stdout(predicate::str::contains("acknowledged: "))
        .stdout(predicate::str::contains(
            "Δ = 0.01189 m/s³ it must exceed 500.5 ",
        ))
        .stderr(predicate::str::contains("warning").not());
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(paper_straight())
        .unwrap()
        .replace("acknowledged_warnings = [\"condition-48\"]", "");
    let plain = write(dir.path(), "plain.toml", &text);
    antislip()
        .arg("check")
        .arg(&plain)
        .assert()
        .success()
        .stderr(
            predicate::str::contains("warning: ").and(predicate::str::contains("condition (48)")),
        )
        .stdout(predicate::str::contains("acknowledged").not());
}

#[test]
fn list_names_every_shipped_file_with_its_description() {
    let root = manifest_dir().join("../..");
    let out = antislip()
        .arg("list")
        .arg(&root)
        .arg("--json")
        .assert()
        .success();
    let entries: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let entries = entries.as_array().unwrap();
    let of = |kind: &str| entries.iter().filter(|e| e["kind"] == kind).count();
    assert_eq!(of("scenario"), shipped().len());
    assert_eq!(
        of("sweep"),
        std::fs::read_dir(root.join("sweeps")).unwrap().count()
    );
    assert_eq!(
        of("programme"),
        std::fs::read_dir(root.join("suites")).unwrap().count()
    );
    for e in entries {
        assert!(!e["description"].as_str().unwrap().is_empty(), "{e}");
    }
    let paper = entries
        .iter()
        .find(|e| {
            e["file"]
                .as_str()
                .unwrap()
                .ends_with("scenarios/paper-straight.toml")
        })
        .expect("the paper's scenario");
    assert_eq!(paper["name"], "paper-straight");
    assert_eq!(paper["runs_with"], "antislip run");
    // The table, from the repository's root, says how to run each kind.
    antislip()
        .arg("list")
        .current_dir(&root)
        .assert()
        .success()
        .stdout(predicate::str::contains("scenarios (antislip run FILE):"))
        .stdout(predicate::str::contains("\nscenarios/paper-straight.toml "));
    // Somewhere without them: a clear error, exit 2 (a usage error).
    let empty = tempfile::tempdir().unwrap();
    antislip()
        .arg("list")
        .arg(empty.path())
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "has no scenarios/, sweeps/ or suites/ directory",
        ));
}

#[test]
fn check_reports_a_missing_file() {
    antislip()
        .args(["check", "does-not-exist.toml"])
        .assert()
        .code(1)
        .stderr(predicate::str::contains("does-not-exist.toml"));
}

// ---------------------------------------------------------------------- run

#[test]
fn run_writes_a_valid_log_for_every_shipped_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let files = shipped();
    for name in ["paper-straight.toml", "metro-4-low-adhesion-kalman.toml"] {
        assert!(files.iter().any(|f| f.ends_with(name)), "{name} is gone");
    }
    // Each file on its own: the scenarios are spread over the cores (the
    // four-axle stops are long), round robin.
    let check = |file: &PathBuf| {
        let log = dir.path().join(format!(
            "{}.mcap",
            file.file_stem().unwrap().to_string_lossy()
        ));
        let out = antislip()
            .arg("run")
            .arg(file)
            .arg("-o")
            .arg(&log)
            .arg("--json")
            .assert()
            .success()
            .stderr(predicate::str::contains("panicked").not());
        let summary: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
        assert_eq!(summary["log"], log.display().to_string());
        assert!(summary["metrics"]["rms_error_to_optimum_m_s"].is_number());
        // Machine-readable names, as the simulator's serde and Python spell them.
        let reason = summary["stop_reason"].as_str().unwrap();
        assert!(matches!(reason, "time-limit" | "standstill"), "{reason}");
        // The axles and the reference-speed estimator, as the simulator
        // reads the file: the paper's scenarios one axle without, the
        // metro-4 car four with.
        let scenario = antislip_sim::Scenario::from_file(file).unwrap();
        let axles = scenario.vehicle().axles();
        let speed = scenario.settings().speed_estimator.is_some();
        let stem = file.file_stem().unwrap().to_string_lossy();
        if stem == "paper-straight" {
            assert_eq!((axles, speed), (1, false));
        } else if stem.starts_with("metro-4") {
            assert_eq!((axles, speed), (4, true), "{stem}");
        }
        let checked = check_axle_log(&log, axles, speed);
        assert_eq!(
            summary["metrics"]["axles"].as_array().unwrap().len(),
            axles,
            "{stem}: one metrics entry per axle"
        );
        assert_eq!(checked.metadata["summary"]["stop_reason"], reason);
        let scenario_text = fs::read_to_string(file).unwrap();
        assert_eq!(checked.metadata["scenario"]["toml"], scenario_text);
        // The summary in the log is the one printed.
        let logged: Value = serde_json::from_str(&checked.metadata["summary"]["metrics"]).unwrap();
        assert_eq!(logged, summary["metrics"]);
        let final_ns = (summary["final_time_s"].as_f64().unwrap() * 1e9).round() as u64;
        assert!(
            checked.end_ns <= final_ns + 1_000_000,
            "{} > {final_ns}",
            checked.end_ns
        );
    };
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for w in 0..workers {
            let (files, check) = (&files, &check);
            s.spawn(move || files.iter().skip(w).step_by(workers).for_each(check));
        }
    });
    // Nothing but the logs: no temporary files left behind.
    let logs = entries(dir.path());
    assert!(logs.iter().all(|n| n.ends_with(".mcap")));
    assert_eq!(logs.len(), shipped().len());
    // inspect and plot every one of them (plot: all overlaid, as SVG).
    for name in &logs {
        antislip()
            .arg("inspect")
            .arg(dir.path().join(name))
            .assert()
            .success()
            .stdout(predicate::str::contains("/axle1/estimator"));
    }
    let figures = dir.path().join("figures");
    antislip()
        .arg("plot")
        .args(logs.iter().map(|n| dir.path().join(n)))
        .args(["--format", "svg", "-o"])
        .arg(&figures)
        .assert()
        .success()
        .stderr(predicate::str::contains("panicked").not());
    assert_eq!(entries(&figures).len(), 7);
}

#[test]
fn run_prints_a_table_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    antislip()
        .arg("run")
        .arg(fixture())
        .arg("-o")
        .arg(&log)
        .assert()
        .success()
        .stdout(predicate::str::contains("metric"))
        .stdout(predicate::str::contains("rms_error_to_optimum_m_s"))
        .stdout(predicate::str::contains("stopped"));
    check_log(&log);
}

#[test]
fn run_without_output_writes_next_to_the_current_directory() {
    let dir = tempfile::tempdir().unwrap();
    antislip()
        .current_dir(dir.path())
        .arg("run")
        .arg(fixture())
        .assert()
        .success();
    assert_eq!(entries(dir.path()), ["small.mcap"]);
}

#[test]
fn run_without_a_log() {
    let dir = tempfile::tempdir().unwrap();
    let out = antislip()
        .current_dir(dir.path())
        .arg("run")
        .arg(fixture())
        .args(["--no-log", "--json"])
        .assert()
        .success();
    let summary: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert!(summary["log"].is_null());
    assert!(entries(dir.path()).is_empty());
    antislip()
        .arg("run")
        .arg(fixture())
        .args(["--no-log", "-o", "x.mcap"])
        .assert()
        .code(2);
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, seed: &str| {
        let log = dir.path().join(name);
        antislip()
            .arg("run")
            .arg(paper_straight())
            .args(["--seed", seed, "--json", "-o"])
            .arg(&log)
            .assert()
            .success();
        fs::read(log).unwrap()
    };
    let a = run("a.mcap", "7");
    let b = run("b.mcap", "7");
    assert!(a == b, "two runs with seed 7 differ");
    let c = run("c.mcap", "8");
    assert!(a != c, "the seed is not in the log");
}

#[test]
fn overrides_reach_the_run_and_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("smc.mcap");
    let out = antislip()
        .arg("run")
        .arg(fixture())
        .args([
            "--set",
            "controller.kind=smc",
            "--set",
            "simulation.duration_s=0.5",
            "--seed",
            "3",
            "--json",
            "-o",
        ])
        .arg(&log)
        .assert()
        .success();
    let summary: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(summary["controller"], "smc");
    assert_eq!(summary["seed"], 3);
    let checked = check_log(&log);
    let overrides: Vec<String> =
        serde_json::from_str(&checked.metadata["scenario"]["overrides"]).unwrap();
    assert_eq!(
        overrides,
        ["controller.kind=smc", "simulation.duration_s=0.5", "seed=3"]
    );
    assert!(checked.end_ns <= 500_000_000);
    assert_eq!(checked.metadata["scenario"]["seed"], "3");
}

#[test]
fn a_bad_override_names_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("x.mcap");
    antislip()
        .arg("run")
        .arg(fixture())
        .args(["--set", "simulation.dt_s=-1", "-o"])
        .arg(&log)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("simulation.dt_s"))
        .stderr(predicate::str::contains("panicked").not());
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn a_failed_run_leaves_nothing_under_the_output_name() {
    let dir = tempfile::tempdir().unwrap();
    // The output directory does not exist.
    antislip()
        .arg("run")
        .arg(fixture())
        .arg("-o")
        .arg(dir.path().join("missing/run.mcap"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("does not exist"));
    // The output name is a directory: refused before the run.
    let target = dir.path().join("taken.mcap");
    fs::create_dir(&target).unwrap();
    fs::write(target.join("keep"), b"x").unwrap();
    antislip()
        .arg("run")
        .arg(fixture())
        .arg("-o")
        .arg(&target)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("taken.mcap"))
        .stderr(predicate::str::contains("not a regular file"))
        .stderr(predicate::str::contains("panicked").not());
    assert!(target.is_dir());
    assert_eq!(
        entries(dir.path()),
        ["taken.mcap"],
        "a temporary file was left behind"
    );
}

// ------------------------------------------------------------------ compare

#[test]
fn compare_runs_controllers_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    let out = antislip()
        .arg("compare")
        .arg(paper_straight())
        .args([
            "--controller",
            "none",
            "--controller",
            "stsmc",
            "--controller",
            "smc-explicit",
            "--json",
            "-o",
        ])
        .arg(dir.path())
        .assert()
        .success();
    let outcomes: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let outcomes = outcomes.as_array().unwrap();
    assert_eq!(outcomes.len(), 3);
    assert_eq!(outcomes[0]["controller"], "none");
    assert_eq!(outcomes[1]["controller"], "stsmc");
    assert_eq!(outcomes[2]["controller"], "smc");
    assert_eq!(outcomes[2]["discretisation"], "explicit");
    assert_eq!(
        entries(dir.path()),
        [
            "paper-straight-none.mcap",
            "paper-straight-smc-explicit.mcap",
            "paper-straight-stsmc.mcap"
        ]
    );
    for name in entries(dir.path()) {
        check_log(&dir.path().join(name));
    }
    // The table: one column per run.
    antislip()
        .arg("compare")
        .arg(paper_straight())
        .args(["-c", "none", "-c", "stsmc", "--no-log"])
        .assert()
        .success()
        .stdout(predicate::str::contains("paper-straight (none)"))
        .stdout(predicate::str::contains("paper-straight (stsmc-implicit)"));
}

#[test]
fn compare_runs_several_scenarios() {
    let dir = tempfile::tempdir().unwrap();
    let files: Vec<PathBuf> = shipped().into_iter().take(3).collect();
    let out = antislip()
        .arg("compare")
        .args(&files)
        .arg("--json")
        .arg("-o")
        .arg(dir.path())
        .assert()
        .success();
    let outcomes: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(outcomes.as_array().unwrap().len(), files.len());
    assert_eq!(entries(dir.path()).len(), files.len());
}

#[test]
fn compare_checks_every_scenario_before_running() {
    let dir = tempfile::tempdir().unwrap();
    antislip()
        .arg("compare")
        .arg(fixture())
        .arg(manifest_dir().join("tests/broken/unknown-preset.toml"))
        .arg("-o")
        .arg(dir.path())
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown-preset.toml"));
    assert!(entries(dir.path()).is_empty());
}

// -------------------------------------------------------------------- curve

#[test]
fn curve_prints_the_peak_and_a_table() {
    antislip()
        .args(["curve", "dry"])
        .assert()
        .success()
        .stdout(predicate::str::contains("1.20986"))
        .stdout(predicate::str::contains("0.286"));
    let out = antislip()
        .args([
            "curve",
            "wet",
            "1,1,0.54,1.2",
            "--json",
            "--points",
            "3",
            "--max-slip",
            "2",
        ])
        .assert()
        .success();
    let curves: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let curves = curves.as_array().unwrap();
    assert_eq!(curves.len(), 2);
    assert_eq!(curves[0]["points"].as_array().unwrap().len(), 3);
    assert_eq!(curves[0]["points"][2]["slip_m_s"], 2.0);
    let peak = curves[1]["peak"]["slip_velocity_m_s"].as_f64().unwrap();
    assert!((peak - 1.2099).abs() < 1e-3, "{peak}");
    for bad in ["sand", "1,2", "1,1,x,1", "-1,1,0.54,1.2"] {
        antislip()
            .args(["curve", "--", bad])
            .assert()
            .code(1)
            .stderr(predicate::str::contains("error:"))
            .stderr(predicate::str::contains("panicked").not());
    }
}

// --------------------------------------------------------- plot and inspect

fn write_fixture_log(dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let log = dir.join(name);
    antislip()
        .arg("run")
        .arg(fixture())
        .args(extra)
        .arg("-o")
        .arg(&log)
        .assert()
        .success();
    log
}

#[test]
fn plot_draws_the_seven_figures() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("paper.mcap");
    antislip()
        .arg("run")
        .arg(paper_straight())
        .arg("-o")
        .arg(&log)
        .assert()
        .success();
    let figures = dir.path().join("figures");
    antislip()
        .arg("plot")
        .arg(&log)
        .arg("-o")
        .arg(&figures)
        .assert()
        .success()
        .stdout(predicate::str::contains("fig5-adhesion-curves.png"));
    let names = entries(&figures);
    assert_eq!(
        names,
        [
            "axles-slip-torque.png",
            "fig5-adhesion-curves.png",
            "fig6-optimal-slip.png",
            "fig7-slip-tracking.png",
            "fig8-brake-torque.png",
            "fig9-tracking-error.png",
            "speed-estimate.png"
        ]
    );
    for n in names {
        let bytes = fs::read(figures.join(n)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
        assert!(bytes.len() > 10_000, "an empty-looking figure");
    }
}

#[test]
fn plot_overlays_several_logs_as_svg() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_fixture_log(dir.path(), "a.mcap", &["--set", "controller.kind=stsmc"]);
    let b = write_fixture_log(dir.path(), "b.mcap", &["--set", "controller.kind=none"]);
    let figures = dir.path().join("svg");
    antislip()
        .arg("plot")
        .args([&a, &b])
        .args(["--format", "svg", "-o"])
        .arg(&figures)
        .assert()
        .success();
    let svg = fs::read_to_string(figures.join("fig6-optimal-slip.svg")).unwrap();
    assert!(svg.contains("<svg"));
    assert!(
        svg.contains("fixture-small (none)"),
        "the legend names each log"
    );
    assert!(svg.contains("fixture-small (stsmc-implicit)"));
    assert_eq!(entries(&figures).len(), 7);
}

#[test]
fn plot_rejects_a_file_that_is_not_a_log() {
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("fake.mcap");
    fs::write(&fake, b"not mcap at all").unwrap();
    antislip()
        .arg("plot")
        .arg(&fake)
        .arg("-o")
        .arg(dir.path())
        .assert()
        .code(1)
        .stderr(predicate::str::contains("not an MCAP file"));
    antislip()
        .arg("inspect")
        .arg(&fake)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("fake.mcap"));
}

#[test]
fn inspect_shows_channels_counts_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let log = write_fixture_log(dir.path(), "a.mcap", &[]);
    let checked = check_log(&log);
    let mut assert = antislip().arg("inspect").arg(&log).assert().success();
    for topic in single_wheelset() {
        assert = assert.stdout(predicate::str::contains(topic));
    }
    assert
        .stdout(predicate::str::contains("antislip.PlantSample"))
        .stdout(predicate::str::contains(
            checked.counts["/axle1/plant"].to_string(),
        ))
        .stdout(predicate::str::contains("fixture-small"))
        .stdout(predicate::str::contains("rms_error_to_optimum_m_s"));
    antislip()
        .args(["inspect", "--full"])
        .arg(&log)
        .assert()
        .success()
        .stdout(predicate::str::contains("preset = \"wet\""));
    let out = antislip()
        .args(["inspect", "--json"])
        .arg(&log)
        .assert()
        .success();
    let v: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(v["channels"].as_array().unwrap().len(), 6);
    assert_eq!(v["axles"], 1);
    assert_eq!(v["speed_estimator"], false);
    assert_eq!(v["metadata"]["scenario"]["name"], "fixture-small");
    assert_eq!(v["end_time_ns"], checked.end_ns);
    let total: u64 = checked.counts.values().sum();
    assert_eq!(v["message_count"], total);
}

// ------------------------------------------------------- a four-axle car

/// The shipped four-axle metro car: the `metro-4` preset (axles 0, 2.5,
/// 15 and 17.5 m behind the first, 62 t), a Kalman reference speed from
/// the tachos and an accelerometer, low adhesion (μ* = 0.06).
fn metro_4() -> PathBuf {
    manifest_dir().join("../../scenarios/metro-4-low-adhesion-kalman.toml")
}

/// Its first 7 s: 5 s coasting, then 2 s of braking (the whole stop is
/// run by `run_writes_a_valid_log_for_every_shipped_scenario`).
const METRO_4_SHORT: [&str; 2] = ["--set", "simulation.duration_s=7"];

fn run_to(scenario: &Path, log: &Path, extra: &[&str]) {
    antislip()
        .arg("run")
        .arg(scenario)
        .args(extra)
        .args(["--json", "-o"])
        .arg(log)
        .assert()
        .success()
        .stderr(predicate::str::contains("panicked").not());
}

/// The values of `field` in every message on `topic`, in file order.
fn column(path: &Path, topic: &str, field: &str) -> Vec<f64> {
    let bytes = fs::read(path).expect("a readable log");
    mcap::MessageStream::new(&bytes)
        .expect("a readable log")
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == topic)
        .map(|m| {
            let v: Value = serde_json::from_slice(&m.data).expect("a readable log");
            v[field]
                .as_f64()
                .unwrap_or_else(|| panic!("{topic}.{field} is not a number"))
        })
        .collect()
}

#[test]
fn a_four_axle_run_logs_every_axle_the_vehicle_and_the_speed_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = metro_4();
    let log = dir.path().join("metro-4.mcap");
    run_to(&scenario, &log, &METRO_4_SHORT);
    let checked = check_axle_log(&log, 4, true);
    assert_eq!(checked.counts.len(), 4 * 4 + 3);
    // 7 s of 1 ms control periods, t = 0 … 7 s, on every control-period
    // topic of every axle; the estimators every 16 ms (the scenario's
    // periods).
    let control = &checked.times["/vehicle"];
    assert_eq!(control.len(), 7001);
    assert_eq!(control[1] - control[0], 1_000_000);
    for i in 1..=4 {
        for stream in ["plant", "sensors", "controller"] {
            assert_eq!(checked.counts[&format!("/axle{i}/{stream}")], 7001);
        }
        assert_eq!(
            checked.counts[&format!("/axle{i}/estimator")],
            7001_u64.div_ceil(16)
        );
    }
    assert_eq!(checked.counts["/speed"], 7001);
    assert_eq!(checked.counts["/track"], 7001);
    let estimator = &checked.times["/axle3/estimator"];
    assert_eq!(estimator[1] - estimator[0], 16_000_000);

    // Each axle's own samples: positions 0, 2.5, 15 and 17.5 m behind the
    // first axle; the normal loads share the car's weight M g (level
    // track), front bogie above rear while braking; the car's adhesion
    // force is the sum of the axles'.
    let position: Vec<Vec<f64>> = (1..=4)
        .map(|i| column(&log, &format!("/axle{i}/plant"), "position_m"))
        .collect();
    for (axle, offset) in [(1, 2.5), (2, 15.0), (3, 17.5)] {
        for (lead, x) in position[0].iter().zip(&position[axle]) {
            assert!((lead - x - offset).abs() < 1e-9, "axle {}", axle + 1);
        }
    }
    let load: Vec<Vec<f64>> = (1..=4)
        .map(|i| column(&log, &format!("/axle{i}/plant"), "normal_load_n"))
        .collect();
    let force: Vec<Vec<f64>> = (1..=4)
        .map(|i| column(&log, &format!("/axle{i}/plant"), "adhesion_force_n"))
        .collect();
    let car_force = column(&log, "/vehicle", "adhesion_force_n");
    let weight = 62_000.0 * 9.81;
    for k in 0..control.len() {
        let total: f64 = load.iter().map(|l| l[k]).sum();
        assert!(
            (total - weight).abs() < 1e-6 * weight,
            "ΣN = {total} at {k}"
        );
        let sum: f64 = force.iter().map(|f| f[k]).sum();
        assert!((sum - car_force[k]).abs() <= 1e-9 * car_force[k].abs().max(1.0));
    }
    let last = control.len() - 1;
    assert!(
        load[0][last] > load[3][last],
        "no load transfer while braking"
    );

    // v̂ against v: the Kalman estimate is logged on /speed and given to
    // the units (/vehicle), close to the true speed.
    let v = column(&log, "/vehicle", "speed_m_s");
    let v_hat = column(&log, "/vehicle", "speed_estimate_m_s");
    let speed = column(&log, "/speed", "speed_m_s");
    assert_eq!(v_hat, speed);
    let worst = v
        .iter()
        .zip(&v_hat)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1.0, "|v̂ − v| up to {worst} m/s");
    for i in 1..=4 {
        assert_eq!(
            column(&log, &format!("/axle{i}/sensors"), "speed_m_s"),
            v_hat
        );
    }
    // Each axle's tacho on its own topic: without tacho noise in this
    // scenario it reads its own axle's ω exactly; the bogies' axles differ,
    // so a sample on another axle's topic would show.
    let omega =
        |i: usize, topic: &str| column(&log, &format!("/axle{i}/{topic}"), "wheel_speed_rad_s");
    for i in 1..=4 {
        assert!(omega(i, "sensors") == omega(i, "plant"), "axle {i}");
    }
    let (front, rear) = (omega(1, "plant"), omega(4, "plant"));
    assert!(front.iter().zip(&rear).any(|(a, b)| a != b));

    // The same run, the same bytes.
    let again = dir.path().join("again.mcap");
    run_to(&scenario, &again, &METRO_4_SHORT);
    assert!(
        fs::read(&log).unwrap() == fs::read(&again).unwrap(),
        "two runs differ"
    );

    // inspect names the axles and the estimator.
    antislip()
        .arg("inspect")
        .arg(&log)
        .assert()
        .success()
        .stdout(predicate::str::contains("/axle4/controller"))
        .stdout(predicate::str::contains("/speed"))
        .stdout(predicate::str::contains("antislip.SpeedSample"))
        .stdout(predicate::str::contains(
            "axles     4, reference-speed estimator",
        ));
    let out = antislip()
        .args(["inspect", "--json"])
        .arg(&log)
        .assert()
        .success();
    let v: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(v["channels"].as_array().unwrap().len(), 19);
    assert_eq!(v["axles"], 4);
    assert_eq!(v["speed_estimator"], true);
}

/// Whether an SVG figure of plotters has a text element of exactly `text`.
fn has_text(svg: &str, text: &str) -> bool {
    svg.contains(&format!(">\n{text}\n</text>"))
}

#[test]
fn plot_shows_every_axle_and_the_speed_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = metro_4();
    let log = dir.path().join("metro-4.mcap");
    run_to(&scenario, &log, &METRO_4_SHORT);
    let figures = dir.path().join("svg");
    antislip()
        .arg("plot")
        .arg(&log)
        .args(["--format", "svg", "-o"])
        .arg(&figures)
        .assert()
        .success()
        .stdout(predicate::str::contains("axles-slip-torque.svg"))
        .stdout(predicate::str::contains("speed-estimate.svg"));
    assert_eq!(entries(&figures).len(), 7);
    let axles = fs::read_to_string(figures.join("axles-slip-torque.svg")).unwrap();
    for i in 1..=4 {
        assert!(
            has_text(&axles, &format!("axle {i}")),
            "no legend entry axle {i}"
        );
    }
    assert!(!has_text(&axles, "axle 5"));
    assert!(axles.contains("4 axle(s)"));
    let speed = fs::read_to_string(figures.join("speed-estimate.svg")).unwrap();
    assert!(has_text(&speed, "estimate v_est") && has_text(&speed, "true v"));
    // No combining circumflex: the figures' font draws it beside its letter ("vˆ").
    assert!(
        !speed.contains('\u{302}'),
        "a combining circumflex in the figure"
    );
    // The paper's figures are of the leading axle.
    let fig7 = fs::read_to_string(figures.join("fig7-slip-tracking.svg")).unwrap();
    assert!(fig7.contains("(axle 1)"));

    // A one-axle log (the paper's scenario A) draws the same figures, with
    // one axle.
    let single = dir.path().join("paper-straight.mcap");
    run_to(&paper_straight(), &single, &[]);
    let one = dir.path().join("one");
    antislip()
        .arg("plot")
        .arg(&single)
        .args(["--format", "svg", "-o"])
        .arg(&one)
        .assert()
        .success();
    let axles = fs::read_to_string(one.join("axles-slip-torque.svg")).unwrap();
    assert!(has_text(&axles, "axle 1") && !has_text(&axles, "axle 2"));
    let fig7 = fs::read_to_string(one.join("fig7-slip-tracking.svg")).unwrap();
    assert!(!fig7.contains("(axle 1)"));
    let speed = fs::read_to_string(one.join("speed-estimate.svg")).unwrap();
    assert!(has_text(&speed, "estimate v_est") && has_text(&speed, "true v"));
}

/// What a Foxglove layout refers to: every message path a panel plots
/// (`/topic.field`) and every topic a raw-messages panel shows.
fn layout_references(name: &str) -> Vec<String> {
    fn walk(v: &Value, out: &mut Vec<String>) {
        match v {
            Value::Object(map) => {
                for (key, value) in map {
                    match (key.as_str(), value) {
                        ("value" | "topicPath", Value::String(path)) if path.starts_with('/') => {
                            out.push(path.clone());
                        }
                        _ => walk(value, out),
                    }
                }
            }
            Value::Array(items) => items.iter().for_each(|i| walk(i, out)),
            _ => {}
        }
    }
    let path = manifest_dir().join("../../layouts").join(name);
    let layout: Value =
        serde_json::from_str(&fs::read_to_string(path).expect("a layout of JSON objects"))
            .expect("a layout of JSON objects");
    let mut out = Vec::new();
    walk(&layout["configById"], &mut out);
    out
}

/// The references of `layout` that `log` lacks (a topic it has no channel
/// for, or a field its topic's schema does not have).
fn missing_in(layout: &str, log: &Path) -> Vec<String> {
    let bytes = fs::read(log).expect("a log with JSON schemas");
    let summary = mcap::Summary::read(&bytes)
        .expect("a log with JSON schemas")
        .expect("a log with JSON schemas");
    let mut known = std::collections::BTreeSet::new();
    for channel in summary.channels.values() {
        known.insert(channel.topic.clone());
        let schema: Value = serde_json::from_slice(
            &channel
                .schema
                .as_ref()
                .expect("a log with JSON schemas")
                .data,
        )
        .expect("a log with JSON schemas");
        for field in schema["properties"]
            .as_object()
            .expect("a log with JSON schemas")
            .keys()
        {
            known.insert(format!("{}.{field}", channel.topic));
        }
    }
    layout_references(layout)
        .into_iter()
        .filter(|r| !known.contains(r))
        .collect()
}

#[test]
fn the_layouts_refer_only_to_what_the_logs_have() {
    let dir = tempfile::tempdir().unwrap();
    let single = dir.path().join("paper-straight.mcap");
    run_to(&paper_straight(), &single, &[]);
    let car = dir.path().join("metro-4.mcap");
    run_to(&metro_4(), &car, &METRO_4_SHORT);
    let paper = layout_references("antislip-paper.json");
    let vehicle = layout_references("antislip-vehicle.json");
    assert!(
        paper.len() > 20 && vehicle.len() > 30,
        "the walk found the paths"
    );
    // The paper's layout (the leading axle) on both logs; the vehicle's on
    // the four-axle car.
    assert_eq!(
        missing_in("antislip-paper.json", &single),
        Vec::<String>::new()
    );
    assert_eq!(
        missing_in("antislip-paper.json", &car),
        Vec::<String>::new()
    );
    assert_eq!(
        missing_in("antislip-vehicle.json", &car),
        Vec::<String>::new()
    );
    // The vehicle layout shows every axle and /speed: a one-axle log
    // without an estimator lacks axles 2–4 and /speed (the check can fail).
    let lacking = missing_in("antislip-vehicle.json", &single);
    for topic in ["/axle2/", "/axle4/", "/speed"] {
        assert!(lacking.iter().any(|r| r.starts_with(topic)), "{topic}");
    }
    assert!(
        !lacking
            .iter()
            .any(|r| r.starts_with("/axle1/") || r.starts_with("/vehicle"))
    );
}

#[test]
fn plot_names_a_log_of_the_old_topics() {
    // A log with the topics before issue 14 (/plant, /controller, …).
    use std::io::Cursor;
    let mut w = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
    let schema = w
        .add_schema("antislip.PlantSample", "jsonschema", b"{}")
        .unwrap();
    let channel = w
        .add_channel(schema, "/plant", "json", &BTreeMap::new())
        .unwrap();
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: channel,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        },
        b"{\"slip_m_s\": 0.1}",
    )
    .unwrap();
    w.finish().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let old = dir.path().join("old.mcap");
    fs::write(&old, w.into_inner().into_inner()).unwrap();
    antislip()
        .arg("plot")
        .arg(&old)
        .arg("-o")
        .arg(dir.path())
        .assert()
        .code(1)
        .stderr(predicate::str::contains("older antislip"))
        .stderr(predicate::str::contains("/axle1/plant"));
}

// ------------------------------------------------------- broken scenarios

/// The substring each broken file's message must contain: a `# expect:`
/// line in the file, or for files that cannot hold one, this table.
fn expectation(path: &Path) -> String {
    let name = path.file_name().expect("a file name").to_string_lossy();
    match name.as_ref() {
        "empty.toml" => "empty".into(),
        "binary-garbage.toml" => "UTF-8".into(),
        _ => {
            let text = fs::read_to_string(path).expect("a text file");
            text.lines()
                .find_map(|l| l.strip_prefix("# expect: "))
                .unwrap_or_else(|| panic!("{name} has no `# expect:` line"))
                .trim()
                .to_owned()
        }
    }
}

#[test]
fn every_broken_scenario_gives_a_clear_message() {
    let dir = manifest_dir().join("tests/broken");
    let mut files: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 20, "the corpus has {} files", files.len());
    let out_dir = tempfile::tempdir().unwrap();
    for file in &files {
        let name = file.file_name().unwrap().to_string_lossy().into_owned();
        let expected = expectation(file);
        for sub in ["check", "run"] {
            let mut cmd = antislip();
            cmd.arg(sub).arg(file);
            if sub == "run" {
                cmd.arg("-o").arg(out_dir.path().join("x.mcap"));
            }
            let output = cmd.output().unwrap();
            let stderr = String::from_utf8_lossy(&output.stderr);
            // `check` reports a bad file (1); `run` refuses it as an
            // invalid input before running (2, the exit-code table's).
            let code = if sub == "check" { 1 } else { 2 };
            assert_eq!(output.status.code(), Some(code), "{sub} {name}: {stderr}");
            assert!(
                !stderr.contains("panicked"),
                "{sub} {name} panicked: {stderr}"
            );
            assert!(
                stderr.contains(&name),
                "{sub} {name}: the message does not name the file: {stderr}"
            );
            assert!(
                stderr.contains(&expected),
                "{sub} {name}: expected `{expected}` in: {stderr}"
            );
            assert!(
                stderr.trim_end().lines().count() <= 3,
                "{sub} {name}: too long: {stderr}"
            );
        }
    }
    assert!(
        entries(out_dir.path()).is_empty(),
        "a failed run left a file"
    );
}

#[test]
fn a_car_run_prints_its_metrics_then_one_table_with_a_column_per_axle() {
    let file = manifest_dir().join("../../scenarios/metro-4-low-adhesion-kalman.toml");
    let args = [
        "--no-log",
        "--set",
        "simulation.duration_s=1",
        "--set",
        "demand.start_s=0.5",
    ];
    let text = antislip()
        .arg("run")
        .arg(&file)
        .args(args)
        .assert()
        .success();
    let text = String::from_utf8(text.get_output().stdout.clone()).unwrap();
    assert!(
        !text.contains("axles["),
        "no per-axle repeats in the car's table: {text}"
    );
    let header = text
        .lines()
        .find(|l| l.starts_with("per-axle metric"))
        .unwrap_or_else(|| panic!("a per-axle table: {text}"));
    let columns: Vec<&str> = header.split_whitespace().collect();
    assert_eq!(
        columns[2..],
        ["axle", "1", "axle", "2", "axle", "3", "axle", "4"]
    );
    // Each cell is the JSON's value for that axle.
    let json = antislip()
        .arg("run")
        .arg(&file)
        .args(args)
        .arg("--json")
        .assert()
        .success();
    let json: Value = serde_json::from_slice(&json.get_output().stdout).unwrap();
    let row = text
        .lines()
        .find(|l| l.starts_with("max_slip_m_s ") && l.split_whitespace().count() == 5)
        .expect("the per-axle max slip row");
    for (i, cell) in row.split_whitespace().skip(1).enumerate() {
        let value = json["metrics"]["axles"][i]["max_slip_m_s"]
            .as_f64()
            .unwrap();
        let shown: f64 = cell.parse().unwrap();
        assert!(
            (shown - value).abs() <= 1e-5 * value.abs(),
            "axle {}: {cell} vs {value}",
            i + 1
        );
    }
}

/// The text of every `<text>` element of an SVG.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>').map(|(_, rest)| rest))
        .filter_map(|rest| {
            rest.split_once("</text>")
                .map(|(text, _)| text.trim().to_owned())
        })
        .collect()
}

#[test]
fn plot_draws_a_time_window_and_refuses_an_empty_one() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("a.mcap");
    run_to(
        &paper_straight(),
        &log,
        &["--set", "simulation.duration_s=1"],
    );
    let figures = dir.path().join("w");
    antislip()
        .arg("plot")
        .arg(&log)
        .args(["--format", "svg", "--from", "0.2", "--to", "0.4", "-o"])
        .arg(&figures)
        .assert()
        .success();
    let fig7 = fs::read_to_string(figures.join("fig7-slip-tracking.svg")).unwrap();
    let texts = svg_texts(&fig7);
    // The time axis ticks (numbers after the "time t [s]" label) lie in the window.
    let ticks: Vec<f64> = texts
        .iter()
        .skip_while(|t| t.as_str() != "time t [s]")
        .take_while(|t| !t.starts_with("slip"))
        .filter_map(|t| t.parse().ok())
        .filter(|&v: &f64| v < 1.0)
        .collect();
    assert!(ticks.contains(&0.2) && ticks.contains(&0.4), "{texts:?}");
    assert!(
        ticks.iter().all(|&t| (0.2..=0.4).contains(&t) || t > 1.0),
        "{ticks:?}"
    );
    assert!(
        texts.iter().any(|t| t.starts_with("zoom 0.2")),
        "the zoom starts in the window: {texts:?}"
    );
    for (extra, message) in [
        (
            ["--from", "3", "--to", "4"],
            "no sample between 3 s and 4 s: the logs run from 0 to 1 s",
        ),
        (["--from", "0.5", "--to", "0.5"], "is not before --to"),
        (["--from", "nan", "--to", "0.5"], "not a time in seconds"),
    ] {
        antislip()
            .arg("plot")
            .arg(&log)
            .args(extra)
            .arg("-o")
            .arg(dir.path().join("x"))
            .assert()
            .code(2)
            .stderr(predicate::str::contains(message));
    }
    assert!(!dir.path().join("x").exists() || entries(&dir.path().join("x")).is_empty());
}

/// Issue 25: one axle numbering for users, 1-based as the log's topics
/// (`/axle1/…`) are. Enumerates every user-facing place an axle's number
/// appears for a four-axle car — `compare`'s rows, `run`'s per-axle
/// columns, the log's topics, the sweep table's columns and the JSON (whose
/// per-axle values are an array: no number in a name) — and asserts that
/// each names axles 1 to 4 and none is 0-based.
#[test]
fn every_user_facing_axle_name_is_numbered_from_one() {
    let file = manifest_dir().join("../../scenarios/metro-4-low-adhesion-kalman.toml");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let set = [
        "--set",
        "simulation.duration_s=0.6",
        "--set",
        "demand.start_s=0.5",
    ];
    let numbers = |names: &[String], prefix: &str| -> Vec<usize> {
        let mut n: Vec<usize> = names
            .iter()
            .filter_map(|name| name.strip_prefix(prefix))
            .filter_map(|rest| {
                let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
                digits.parse().ok()
            })
            .collect();
        n.sort_unstable();
        n.dedup();
        n
    };
    // compare: the metric rows.
    let out = antislip()
        .current_dir(d)
        .arg("compare")
        .arg(&file)
        .args(["--no-log"])
        .args(set)
        .assert()
        .success();
    let text = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    let rows: Vec<String> = text
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_owned)
        .collect();
    assert!(!text.contains("axles["), "0-based array paths: {text}");
    assert_eq!(numbers(&rows, "axle"), [1, 2, 3, 4], "{text}");
    // The same per-axle names as the sweep table's columns.
    assert!(rows.contains(&"axle1.max_slip_m_s".to_owned()), "{text}");
    // run: the per-axle table's columns, and the log's topics.
    let out = antislip()
        .current_dir(d)
        .arg("run")
        .arg(&file)
        .args(["-o", "car.mcap"])
        .args(set)
        .assert()
        .success();
    let text = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    let header = text
        .lines()
        .find(|l| l.starts_with("per-axle metric"))
        .unwrap_or_else(|| panic!("{text}"));
    let words: Vec<&str> = header.split_whitespace().collect();
    let cols: Vec<usize> = words
        .windows(2)
        .filter(|w| w[0] == "axle")
        .map(|w| w[1].parse().unwrap())
        .collect();
    assert_eq!(cols, [1, 2, 3, 4], "{header}");
    let out = antislip()
        .current_dir(d)
        .args(["inspect", "car.mcap", "--json"])
        .assert()
        .success();
    let json: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    let topics: Vec<String> = json["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["topic"].as_str().unwrap().to_owned())
        .collect();
    assert_eq!(numbers(&topics, "/axle"), [1, 2, 3, 4], "{topics:?}");
    assert_eq!(json["axles"], 4);
    // sweep: the Parquet table's columns.
    fs::copy(&file, d.join("car.toml")).unwrap();
    write(
        d,
        "sw.toml",
        "base = \"car.toml\"\n[set]\n\"simulation.duration_s\" = 0.6\n\"demand.start_s\" = 0.5\n[axes]\nseed = [1]\n",
    );
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "-o", "t.parquet"])
        .assert()
        .success();
    let (table, _) = antislip_cli::results::Table::load_parquet(&d.join("t.parquet")).unwrap();
    let columns: Vec<String> = table.columns.iter().map(|c| c.name.clone()).collect();
    assert_eq!(numbers(&columns, "axle"), [1, 2, 3, 4], "{columns:?}");
    // JSON: per-axle values are arrays of four, and no field name anywhere
    // carries an axle number.
    let out = antislip()
        .current_dir(d)
        .arg("run")
        .arg(&file)
        .args(["--no-log", "--json"])
        .args(set)
        .assert()
        .success();
    let json: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    assert_eq!(json["metrics"]["axles"].as_array().unwrap().len(), 4);
    fn keys(v: &Value, out: &mut Vec<String>) {
        match v {
            Value::Object(m) => {
                for (k, v) in m {
                    out.push(k.clone());
                    keys(v, out);
                }
            }
            Value::Array(a) => a.iter().for_each(|v| keys(v, out)),
            _ => {}
        }
    }
    let mut names = Vec::new();
    keys(&json, &mut names);
    assert!(
        names
            .iter()
            .all(|k| !(k.starts_with("axle") && k[4..].starts_with(|c: char| c.is_ascii_digit()))),
        "a JSON name with an axle number: {names:?}"
    );
}

//! `antislip suite` end to end: criteria judged against hand-computed rows
//! and against values the runs print (a limit exactly met passes, one just
//! below fails), the JSON's shape, errors that name the file, line and key,
//! the exit codes, `--rerun` reproducing a row bit for bit, `--compare`,
//! and the HTML report written atomically. The browser check of the report
//! is `scripts/test-report.sh`.

use std::fs;
use std::path::Path;

use antislip_sweep::suite::{Basis, Bound, Programme, ProgrammeOptions};
use antislip_sweep::{Cell, Row};
use serde_json::Value;

use crate::common::{antislip, entries, paper_straight, write};

/// A fast programme: paper scenario A cut to 0.3 s, with noise so the seeds
/// differ; two tests, the second with an axis; `slip_max` the limit of the
/// `slip` criterion.
fn programme(slip_max: &str) -> String {
    format!(
        r#"name = "tiny"
description = "a fast programme for the tests"
seed = 3
seeds = 2
scenario = "{}"

[set]
"simulation.duration_s" = 0.3
"sensors.speed_noise_m_s" = 0.01

[criteria.slip]
metric = "max_slip_m_s"
max = {slip_max}
basis = "placeholder"
description = "the largest slip"

[criteria.utilisation]
metric = "adhesion_utilisation"
min = 0.0
basis = "a test's own figure"

[[tests]]
name = "dry"

[[tests]]
name = "laws"
[tests.axes]
"controller.kind" = ["stsmc", "smc"]
"#,
        paper_straight().display()
    )
}

fn json_of(output: &[u8]) -> Value {
    serde_json::from_slice(output).expect("JSON on stdout")
}

/// A row with the given metric cells.
fn row(index: u64, cells: &[(&str, Option<f64>)]) -> Row {
    Row {
        index,
        replication: index,
        values: Vec::new(),
        seed: 1000 + index,
        error: None,
        stop_reason: None,
        final_time_s: Some(1.0),
        metrics: cells
            .iter()
            .map(|(k, v)| ((*k).to_owned(), v.map(Cell::Float)))
            .collect(),
    }
}

#[test]
fn criteria_are_judged_on_the_worst_of_hand_computed_rows() {
    let p = Programme::from_toml(
        &programme("0.5"),
        "tiny.toml",
        Path::new("."),
        &ProgrammeOptions::default(),
    )
    .expect("valid");
    let test = p.test("dry").expect("a test");
    assert_eq!(test.criteria[0].bound, Bound::AtMost(0.5));
    assert_eq!(test.criteria[0].basis, Basis::Placeholder);
    // Worst slip 0.5 exactly: passes; worst utilisation 0.2.
    let rows = [
        row(
            0,
            &[
                ("max_slip_m_s", Some(0.25)),
                ("adhesion_utilisation", Some(0.9)),
            ],
        ),
        row(
            1,
            &[
                ("max_slip_m_s", Some(0.5)),
                ("adhesion_utilisation", Some(0.2)),
            ],
        ),
        row(
            2,
            &[
                ("max_slip_m_s", Some(0.125)),
                ("adhesion_utilisation", Some(0.5)),
            ],
        ),
    ];
    let v = test.evaluate(&rows);
    assert!(v.passed);
    assert_eq!(v.criteria[0].worst_value().map(|w| w.index), Some(1));
    assert_eq!(v.criteria[1].worst_value().map(|w| w.index), Some(1));
    let s = v.criteria[0].spread().expect("values");
    assert_eq!((s.min, s.median, s.max), (0.125, 0.25, 0.5));
    assert_eq!(v.worst_index, Some(1));
    // Just above the limit: fails, on that row alone.
    let mut over = rows.clone();
    over[2].metrics[0].1 = Some(Cell::Float(0.5f64.next_up()));
    let v = test.evaluate(&over);
    assert!(!v.passed);
    assert_eq!(
        v.criteria[0]
            .failures()
            .map(|f| f.index)
            .collect::<Vec<_>>(),
        [2]
    );
    assert_eq!(v.worst_index, Some(2));
    // A utilisation just below its minimum 0.0 fails too.
    let mut under = rows.clone();
    under[0].metrics[1].1 = Some(Cell::Float(-f64::MIN_POSITIVE));
    let v = test.evaluate(&under);
    assert!(v.criteria[0].passed && !v.criteria[1].passed);
    assert_eq!(v.worst_index, Some(0));
    // A row whose run failed has no value and fails every criterion.
    let mut failed = rows.clone();
    failed[0].error = Some("the run panicked: boom".into());
    let v = test.evaluate(&failed);
    assert!(v.criteria.iter().all(|c| !c.passed));
}

#[test]
fn a_limit_exactly_at_the_measured_worst_passes_and_just_below_fails() {
    let dir = tempfile::tempdir().expect("a directory");
    let loose = write(dir.path(), "loose.toml", &programme("100.0"));
    let out = antislip()
        .args(["suite", loose.to_str().expect("utf-8"), "--json"])
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j = json_of(&out.stdout);
    let worst = |j: &Value| -> f64 {
        j["tests"]
            .as_array()
            .expect("tests")
            .iter()
            .map(|t| {
                t["criteria"][0]["worst"]["value"]
                    .as_f64()
                    .expect("a value")
            })
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let w = worst(&j);
    assert!(w > 0.0 && w < 100.0, "{w}");
    // The worst value, computed by hand from every row's value.
    let by_hand = j["tests"]
        .as_array()
        .expect("tests")
        .iter()
        .flat_map(|t| {
            t["criteria"][0]["values"]
                .as_array()
                .expect("values")
                .clone()
        })
        .map(|v| v.as_f64().expect("a number"))
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(w, by_hand);

    let exact = write(dir.path(), "exact.toml", &programme(&format!("{w:?}")));
    let out = antislip()
        .args(["suite", exact.to_str().expect("utf-8")])
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("4 of 4 criteria passed: PASSED"));

    let below = write(
        dir.path(),
        "below.toml",
        &programme(&format!("{:?}", w.next_down())),
    );
    let out = antislip()
        .args(["suite", below.to_str().expect("utf-8")])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("FAILED"), "{text}");
    assert!(text.contains("FAIL ("), "{text}");
    assert!(text.contains("* placeholder limit"), "{text}");
}

#[test]
fn the_json_has_every_test_criterion_and_row() {
    let dir = tempfile::tempdir().expect("a directory");
    let p = write(dir.path(), "p.toml", &programme("100.0"));
    let out = antislip()
        .args([
            "suite",
            p.to_str().expect("utf-8"),
            "--json",
            "--seeds",
            "3",
            "-j",
            "1",
        ])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let j = json_of(&out.stdout);
    assert_eq!(j["programme"]["name"], "tiny");
    assert_eq!(j["programme"]["seeds"], 3);
    assert_eq!(j["programme"]["seed"], 3);
    assert_eq!(j["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(j["passed"], true);
    assert_eq!(j["jobs"], 1);
    assert_eq!(j["report"], Value::Null);
    assert!(j["wall_s"].as_f64().is_some_and(|w| w > 0.0));
    assert_eq!(j["runs"], 3 + 6);
    let tests = j["tests"].as_array().expect("tests");
    assert_eq!(tests.len(), 2);
    for (t, runs) in tests.iter().zip([3u64, 6]) {
        for k in [
            "name",
            "description",
            "scenario",
            "runs",
            "passed",
            "worst_index",
            "criteria",
            "skipped",
            "rows",
        ] {
            assert!(t.get(k).is_some(), "test key {k}");
        }
        assert_eq!(t["runs"], runs);
        let rows = t["rows"].as_array().expect("rows");
        assert_eq!(rows.len() as u64, runs);
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(r["index"], i as u64);
            assert_eq!(r["status"], "ok");
            assert!(r["seed"].as_u64().is_some());
            let rerun = r["rerun"].as_str().expect("a command");
            assert!(
                rerun.contains(&format!(
                    "--seeds 3 --rerun {}:{i}",
                    t["name"].as_str().expect("a name")
                )),
                "{rerun}"
            );
            assert!(r["criteria"]["slip"].as_f64().is_some());
        }
        for c in t["criteria"].as_array().expect("criteria") {
            for k in [
                "name",
                "metric",
                "bound",
                "limit",
                "basis",
                "placeholder",
                "description",
                "passed",
                "worst",
                "failed_rows",
                "distribution",
                "values",
            ] {
                assert!(c.get(k).is_some(), "criterion key {k}");
            }
            assert_eq!(c["values"].as_array().map(Vec::len), Some(runs as usize));
            let d = &c["distribution"];
            assert!(d["min"].as_f64() <= d["median"].as_f64());
            assert!(d["median"].as_f64() <= d["max"].as_f64());
            assert_eq!(d["count"], runs);
        }
        assert_eq!(t["criteria"][0]["bound"], "max");
        assert_eq!(t["criteria"][0]["placeholder"], true);
        assert_eq!(t["criteria"][1]["bound"], "min");
        assert_eq!(t["criteria"][1]["basis"], "a test's own figure");
    }
    // Row r of both tests shares its seed; the laws' axis is a value column.
    let seed = |t: usize, r: usize| tests[t]["rows"][r]["seed"].as_u64();
    assert_eq!(seed(0, 1), seed(1, 2));
    assert_eq!(tests[1]["rows"][3]["values"]["controller.kind"], "smc");
}

#[test]
fn a_bad_programme_names_its_file_line_and_key_and_exits_2() {
    let dir = tempfile::tempdir().expect("a directory");
    let text = programme("1.0").replace(
        "[[tests]]\nname = \"laws\"",
        "[[tests]]\nname = \"laws\"\nbogus = 1",
    );
    let p = write(dir.path(), "bad.toml", &text);
    let line = text
        .lines()
        .position(|l| l.starts_with("bogus"))
        .expect("there")
        + 1;
    let report = dir.path().join("report.html");
    let out = antislip()
        .args(["suite", p.to_str().expect("utf-8"), "--html"])
        .arg(&report)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("bad.toml:{line}:1: `tests[1].bogus`: unknown key")),
        "{err}"
    );
    assert!(out.stdout.is_empty());
    assert_eq!(entries(dir.path()), ["bad.toml"]);

    // A value a scenario refuses is named where the programme holds it.
    let text = programme("1.0").replace(
        "\"simulation.duration_s\" = 0.3",
        "\"simulation.duration_s\" = -0.3",
    );
    let line = text
        .lines()
        .position(|l| l.contains("-0.3"))
        .expect("there")
        + 1;
    let p = write(dir.path(), "bad.toml", &text);
    let out = antislip()
        .args(["suite", p.to_str().expect("utf-8")])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!(
            "bad.toml:{line}:1: `set.\"simulation.duration_s\"`: this value makes the scenario invalid"
        )),
        "{err}"
    );
}

#[test]
fn exit_codes_tell_pass_fail_and_usage_apart() {
    let dir = tempfile::tempdir().expect("a directory");
    let pass = write(dir.path(), "pass.toml", &programme("100.0"));
    let fail = write(dir.path(), "fail.toml", &programme("0.0"));
    let code = |args: &[&str]| antislip().args(args).output().expect("runs").status.code();
    let pass = pass.to_str().expect("utf-8");
    let fail = fail.to_str().expect("utf-8");
    assert_eq!(code(&["suite", pass, "--seeds", "1"]), Some(0));
    assert_eq!(code(&["suite", fail, "--seeds", "1"]), Some(1));
    assert_eq!(
        code(&["suite", fail, "--seeds", "1", "--test", "dry"]),
        Some(1)
    );
    assert_eq!(code(&["suite", pass, "--seeds", "0"]), Some(2));
    assert_eq!(code(&["suite", pass, "--bogus"]), Some(2));
    assert_eq!(code(&["suite", pass, "--test", "nope"]), Some(2));
    assert_eq!(code(&["suite", "no-such-programme.toml"]), Some(2));
    assert_eq!(
        code(&["suite", pass, "--set", "controller.kind=fuzzy"]),
        Some(2)
    );
    assert_eq!(code(&["suite", pass, "--rerun", "dry"]), Some(2));
    assert_eq!(code(&["suite", pass, "--rerun", "dry:9"]), Some(2));
    let help = antislip().args(["suite", "--help"]).output().expect("runs");
    let help = String::from_utf8_lossy(&help.stdout)
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(help.contains("1 a criterion failed"), "{help}");
    assert!(help.contains("2 a usage error"), "{help}");
}

#[test]
fn a_rerun_reproduces_its_row_bit_for_bit_and_writes_its_log() {
    let dir = tempfile::tempdir().expect("a directory");
    let p = write(dir.path(), "p.toml", &programme("100.0"));
    let p = p.to_str().expect("utf-8");
    let out = antislip()
        .args(["suite", p, "--json"])
        .output()
        .expect("runs");
    let j = json_of(&out.stdout);
    let row = &j["tests"][1]["rows"][3];
    let log = dir.path().join("laws-3.mcap");
    let out = antislip()
        .args(["suite", p, "--rerun", "laws:3", "--json", "-o"])
        .arg(&log)
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = json_of(&out.stdout);
    assert_eq!(r["seed"], row["seed"]);
    assert_eq!(r["criteria"][0]["values"][0], row["criteria"]["slip"]);
    assert_eq!(
        r["criteria"][1]["values"][0],
        row["criteria"]["utilisation"]
    );
    assert_eq!(r["metrics"]["max_slip_m_s"], row["criteria"]["slip"]);
    assert!(fs::metadata(&log).is_ok_and(|m| m.len() > 0));
    let inspect = antislip().arg("inspect").arg(&log).output().expect("runs");
    assert!(inspect.status.success());
    assert!(String::from_utf8_lossy(&inspect.stdout).contains("smc"));
}

#[test]
fn the_report_is_written_whole_with_every_figure_and_seed() {
    let dir = tempfile::tempdir().expect("a directory");
    let p = write(dir.path(), "p.toml", &programme("100.0"));
    let report = dir.path().join("report.html");
    let out = antislip()
        .args(["suite", p.to_str().expect("utf-8"), "--json", "--html"])
        .arg(&report)
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(entries(dir.path()), ["p.toml", "report.html"]);
    let html = fs::read_to_string(&report).expect("the report");
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.trim_end().ends_with("</html>"));
    // Two figures per test, each an inline SVG; nothing loaded from outside.
    assert_eq!(html.matches("<figure class=\"plot\"").count(), 4);
    assert_eq!(html.matches("<svg").count(), 4);
    assert!(!html.contains("src=\"http") && !html.contains("href=\"http"));
    assert!(html.contains(&format!("antislip {}", env!("CARGO_PKG_VERSION"))));
    assert!(html.contains("a fast programme for the tests"));
    assert!(html.contains("its metrics equal the row's bit for bit"));
    let j = json_of(&out.stdout);
    for t in j["tests"].as_array().expect("tests") {
        for r in t["rows"].as_array().expect("rows") {
            let seed = r["seed"].as_u64().expect("a seed").to_string();
            assert!(
                html.contains(&format!("<td class=\"num\">{seed}</td>")),
                "seed {seed}"
            );
            let cmd = r["rerun"].as_str().expect("a command");
            assert!(html.contains(cmd), "{cmd}");
        }
    }
    // A report over an existing file replaces it only when complete: an
    // invalid programme leaves the old one as it was, and no temporary file.
    fs::write(&report, "old").expect("write");
    let bad = write(dir.path(), "bad.toml", "seeds = 1\n");
    let out = antislip()
        .args(["suite", bad.to_str().expect("utf-8"), "--html"])
        .arg(&report)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(fs::read_to_string(&report).expect("kept"), "old");
    assert_eq!(entries(dir.path()), ["bad.toml", "p.toml", "report.html"]);
    // A report into a missing directory, or onto a directory, is refused
    // before anything runs.
    let out = antislip()
        .args(["suite", p.to_str().expect("utf-8"), "--html"])
        .arg(dir.path().join("missing/report.html"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("does not exist"));
    let out = antislip()
        .args(["suite", p.to_str().expect("utf-8"), "--html"])
        .arg(dir.path())
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(entries(dir.path()), ["bad.toml", "p.toml", "report.html"]);
}

/// The `controller.*` settings that select every law of the controller
/// crate: each kind, the paper's two sliding laws in both discretisations,
/// the threshold law with its simple and its full phases. The matches are
/// exhaustive: a new kind, discretisation or phase set does not compile
/// until it is placed here, and then the test fails until `--compare` runs it.
fn every_law() -> Vec<Vec<String>> {
    use antislip_controller::{ControllerKind, Discretisation, RulePhases};
    let set = |k: &str, v: &str| format!("{k}=\"{v}\"");
    let mut out = Vec::new();
    for kind in ControllerKind::ALL {
        let k = set("controller.kind", kind.name());
        match kind {
            ControllerKind::Smc | ControllerKind::SuperTwisting => {
                for d in [Discretisation::Explicit, Discretisation::Implicit] {
                    let d = match d {
                        Discretisation::Explicit => "explicit",
                        Discretisation::Implicit => "implicit",
                    };
                    out.push(vec![k.clone(), set("controller.discretisation", d)]);
                }
            }
            ControllerKind::RuleBased => {
                for p in [RulePhases::Simple, RulePhases::Full] {
                    match p {
                        RulePhases::Simple => out.push(vec![k.clone()]),
                        RulePhases::Full => {
                            out.push(vec![k.clone(), set("controller.rule_based.phases", "full")])
                        }
                    }
                }
            }
            ControllerKind::None
            | ControllerKind::PerturbationEs
            | ControllerKind::SlidingModeEs
            | ControllerKind::DisturbanceObserver => out.push(vec![k]),
        }
    }
    out
}

#[test]
fn compare_runs_every_law_of_the_controller_crate_with_both_actuations() {
    let dir = tempfile::tempdir().expect("a directory");
    let p = write(dir.path(), "p.toml", &programme("100.0"));
    let md = dir.path().join("table.md");
    let out = antislip()
        .args([
            "suite",
            p.to_str().expect("utf-8"),
            "--compare",
            "--seeds",
            "1",
            "--test",
            "dry",
            "--json",
            "--markdown",
        ])
        .arg(&md)
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = fs::read_to_string(&md).expect("the table");
    let rows: Vec<&str> = text.lines().filter(|l| l.starts_with("| ")).collect();
    assert!(
        rows[0].contains("dry: extension / utilisation"),
        "{}",
        rows[0]
    );
    let json: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let strategies = json.as_array().expect("one entry per strategy");
    let laws = every_law();
    // 10 laws (4 sliding, 2 threshold, 2 extremum seeking, the observer,
    // none) × 2 actuations, one table row each
    assert_eq!(laws.len(), 10);
    assert_eq!(strategies.len(), 2 * laws.len());
    assert_eq!(rows.len(), 1 + 2 * laws.len(), "{text}");
    for law in &laws {
        for actuation in ["ideal", "pneumatic"] {
            let mut want = law.clone();
            want.push(format!("actuation.kind=\"{actuation}\""));
            let found: Vec<&Value> = strategies
                .iter()
                .filter(|s| {
                    let set: Vec<&str> = s["strategy"]["set"]
                        .as_array()
                        .expect("set")
                        .iter()
                        .map(|x| x.as_str().expect("text"))
                        .collect();
                    set == want
                })
                .collect();
            assert_eq!(found.len(), 1, "{want:?}");
            let s = found[0];
            // its runs were made with those settings, and its row is in the table
            assert_eq!(s["set"], s["strategy"]["set"], "{want:?}");
            assert_eq!(s["runs"], 1, "{want:?}");
            // each row carries every metric: the criteria's values, and the
            // valve columns the comparison tables read (0 without valves)
            let r = &s["tests"][0]["rows"][0];
            assert_eq!(
                r["metrics"]["max_slip_m_s"], r["criteria"]["slip"],
                "{want:?}"
            );
            assert_eq!(
                r["metrics"]["adhesion_utilisation"], r["criteria"]["utilisation"],
                "{want:?}"
            );
            let switchings = r["metrics"]["valve_switchings"].as_u64().expect("a count");
            if actuation == "ideal" {
                assert_eq!(switchings, 0, "{want:?}");
            }
            assert!(
                r["metrics"]["torque_total_variation_per_s"].is_number(),
                "{want:?}"
            );
            let label = s["strategy"]["law"].as_str().expect("label");
            assert!(
                rows.iter()
                    .any(|r| r.starts_with(&format!("| {label} | {actuation} |"))),
                "{label} {actuation}"
            );
        }
    }
    // the labels are distinct
    let mut labels: Vec<&str> = strategies
        .iter()
        .map(|s| s["strategy"]["law"].as_str().expect("label"))
        .collect();
    labels.sort_unstable();
    labels.dedup();
    assert_eq!(labels.len(), laws.len());
}

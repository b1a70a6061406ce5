//! The suite report's header and progress, the table's seed counts, the
//! `--compare` footer's command (run again, it prints the same table), and
//! `inspect` / `plot` of a log that is decimated as it is read.

use std::fs;
use std::process::Command;

use crate::common::{antislip, paper_straight, write};

/// Paper scenario A cut to 0.3 s with speed noise; test `laws` has two
/// grid points (its two laws) per seed; `slip_max` the slip limit.
fn programme(slip_max: &str) -> String {
    format!(
        r#"name = "tiny"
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

#[test]
fn a_failure_counts_seeds_not_rows() {
    let dir = tempfile::tempdir().expect("a directory");
    // Every row fails a limit of 0 m/s.
    let p = write(dir.path(), "p.toml", &programme("0.0"));
    let out = antislip()
        .args(["suite", p.to_str().expect("utf-8"), "--seeds", "1"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    let laws = text
        .lines()
        .find(|l| l.starts_with("laws"))
        .expect("the laws line");
    // Two rows (two laws), one seed: one seed of one fails.
    assert!(laws.contains("FAIL (1/1 seeds)"), "{laws}");
    let out = antislip()
        .args(["suite", p.to_str().expect("utf-8")])
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&out.stdout);
    let laws = text.lines().find(|l| l.starts_with("laws")).expect("laws");
    assert!(laws.contains("FAIL (2/2 seeds)"), "{laws}");
}

#[test]
fn the_report_names_what_it_tests_and_says_what_it_does() {
    let dir = tempfile::tempdir().expect("a directory");
    let p = write(dir.path(), "p.toml", &programme("100.0"));
    let report = dir.path().join("report.html");
    let out = antislip()
        .args(["suite", p.to_str().expect("utf-8"), "--html"])
        .arg(&report)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let html = fs::read_to_string(&report).expect("the report");
    let resolved = antislip()
        .args(["check", "--resolved"])
        .arg(paper_straight())
        .output()
        .expect("runs");
    let resolved = String::from_utf8_lossy(&resolved.stdout);
    // The fields come from the resolved scenario.
    let kind = |section: &str| {
        let start = resolved.find(&format!("\n[{section}]\n")).expect(section);
        resolved[start..]
            .lines()
            .find_map(|l| l.strip_prefix("kind = "))
            .expect("a kind")
            .trim_matches('"')
            .to_owned()
    };
    assert!(html.contains("<table class=\"under-test\">"));
    assert!(html.contains(&format!(
        "<td data-field=\"law\">{}, implicit discretisation</td>",
        kind("controller")
    )));
    // Paper scenario A has no reference-speed estimator.
    assert!(!resolved.contains("[speed_estimator]"));
    assert!(html.contains(
        "<td data-field=\"speed-estimator\">none: the units get the measured vehicle speed</td>"
    ));
    assert!(html.contains("<td data-field=\"actuation\">ideal (no valves)</td>"));
    assert!(html.contains("<td data-field=\"estimator\">RLS ("));
    assert!(html.contains("<td data-field=\"car\">"));
    assert!(html.contains("<th>seeds</th><td><code>2 per test"));
    assert!(html.contains(&format!("antislip {} (git ", env!("CARGO_PKG_VERSION"))));
    // Per criterion a chart over the tests, naming the worst by test and seed.
    assert!(html.contains("data-figure=\"criterion\""));
    assert!(html.contains("worst: dry, seed ") || html.contains("worst: laws, seed "));
    // After the runs, stderr says what the report does.
    let err = String::from_utf8_lossy(&out.stderr);
    for what in [
        "report: re-running the worst row of dry",
        "report: re-running the worst row of laws",
        "report: drawing the chart of slip",
        "report: drawing the figure of laws",
    ] {
        assert!(err.contains(what), "{what}: {err}");
    }
}

/// The table without its footer's wall-clock time and thread count.
fn without_timing(table: &str) -> String {
    table
        .lines()
        .map(|l| match l.find("), ") {
            Some(i) if l.starts_with("\nEach cell") || l.starts_with("Each cell") => {
                l[..i].to_owned()
            }
            _ => l.to_owned(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_compare_footer_command_reproduces_the_table() {
    let dir = tempfile::tempdir().expect("a directory");
    let p = write(dir.path(), "p.toml", &programme("100.0"));
    let first = antislip()
        .args([
            "suite",
            p.to_str().expect("utf-8"),
            "--compare",
            "--seeds",
            "1",
        ])
        .args(["--test", "dry", "--set", "sensors.speed_noise_m_s=0.02"])
        .output()
        .expect("runs");
    assert_eq!(first.status.code(), Some(0));
    let table = String::from_utf8_lossy(&first.stdout).into_owned();
    let start = table.find("Generated by `").expect("a footer") + "Generated by `".len();
    let command = &table[start..start + table[start..].find('`').expect("closed")];
    for word in [
        "--test dry",
        "--seeds 1",
        "--set sensors.speed_noise_m_s=0.02",
        "--compare",
    ] {
        assert!(command.contains(word), "{command}");
    }
    let bin = env!("CARGO_BIN_EXE_antislip");
    let rest = command.strip_prefix("antislip ").expect("antislip …");
    let again = Command::new("sh")
        .arg("-c")
        .arg(format!("'{bin}' {rest}"))
        .output()
        .expect("runs");
    assert_eq!(again.status.code(), Some(0));
    assert_eq!(
        without_timing(&String::from_utf8_lossy(&again.stdout)),
        without_timing(&table)
    );
}

#[test]
fn inspect_and_plot_read_a_log_longer_than_the_buckets() {
    let dir = tempfile::tempdir().expect("a directory");
    let log = dir.path().join("run.mcap");
    // 3 s at 1 ms: 3001 rows per topic (t = 0 to 3 s), more than plot's
    // 2000 buckets.
    let out = antislip()
        .args(["run"])
        .arg(paper_straight())
        .args(["--set", "simulation.duration_s=3.0", "-o"])
        .arg(&log)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let out = antislip()
        .args(["inspect", "--json"])
        .arg(&log)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(
        j["bytes"].as_u64(),
        Some(fs::metadata(&log).expect("a log").len())
    );
    let plant = j["channels"]
        .as_array()
        .expect("channels")
        .iter()
        .find(|c| c["topic"] == "/axle1/plant")
        .expect("/axle1/plant");
    assert_eq!(plant["message_count"].as_u64(), Some(3001));
    assert!(j["metadata"]["scenario"]["toml"].is_string());
    let figures = dir.path().join("fig");
    let out = antislip()
        .args(["plot", "--format", "svg", "-o"])
        .arg(&figures)
        .arg(&log)
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(fs::read_dir(&figures).expect("figures").count(), 7);
}

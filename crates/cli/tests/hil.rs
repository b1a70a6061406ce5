//! `antislip hil` against `antislip ecu`, two real processes talking UDP on
//! 127.0.0.1: lock-step equals `antislip run` of the same scenario (every
//! metric, bit for bit as JSON prints them); with a d-period delay it
//! equals the in-process run with the same delay (and differs from d = 0);
//! the injected faults reach the hold and the watchdog's safe state,
//! counted; wall-clock mode runs and records its lateness; a scenario whose
//! brake control needs the plant's truth is refused.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};

use serde_json::Value;

#[path = "../../capi/tests/support/compile_c.rs"]
mod compile_c;

fn bin() -> PathBuf {
    assert_cmd::cargo::cargo_bin("antislip")
}

fn scenario(file: &str) -> String {
    format!("{}/../../scenarios/{file}", env!("CARGO_MANIFEST_DIR"))
}

/// The four-axle metro car braking on low adhesion from 5 s, cut at 7 s
/// (2 s of braking: the estimators, the speed estimate and the sliding
/// all active), with the wheel-side measurement (the ideal side needs the
/// plant's truth).
const METRO: &str = "metro-4-low-adhesion-kalman.toml";
const PNEUMATIC: &str = "metro-4-low-adhesion-pneumatic.toml";
const SETS: [&str; 4] = [
    "--set",
    "estimator.measurement.side=wheel",
    "--set",
    "simulation.duration_s=7",
];

/// Kills the controller if a test fails before it ends.
struct Ecu(Child);

impl Drop for Ecu {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn ecu(file: &str, port: u16) -> Ecu {
    let child = Command::new(bin())
        .args([
            "ecu",
            &scenario(file),
            "--port",
            &port.to_string(),
            "--idle-timeout-s",
            "120",
        ])
        .args(SETS)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("antislip ecu starts");
    Ecu(child)
}

/// `antislip ARGS` (the scenario's settings from [`SETS`], then `extra`).
fn json_with(args: &[&str], extra: &[&str]) -> Value {
    let out = Command::new(bin())
        .args(args)
        .args(SETS)
        .args(extra)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

fn json(args: &[&str]) -> Value {
    json_with(args, &[])
}

fn hil(file: &str, port: u16, extra: &[&str]) -> Value {
    let path = scenario(file);
    let port = port.to_string();
    // --port is refused with --in-process (no UDP there).
    if extra.contains(&"--in-process") {
        json_with(&["hil", path.as_str(), "--json"], extra)
    } else {
        json_with(
            &["hil", path.as_str(), "--port", port.as_str(), "--json"],
            extra,
        )
    }
}

fn over_udp(file: &str, port: u16, extra: &[&str]) -> Value {
    let mut controller = ecu(file, port);
    let out = hil(file, port, extra);
    let status = controller.0.wait().expect("the controller ends");
    assert!(
        status.success(),
        "antislip ecu ended by the bench's end frame"
    );
    out
}

#[test]
fn lock_step_over_udp_equals_antislip_run() {
    for (file, port) in [(METRO, 47_201), (PNEUMATIC, 47_202)] {
        let path = scenario(file);
        let run = json(&["run", &path, "--no-log", "--json"]);
        let bench = over_udp(file, port, &["--lock-step"]);
        assert_eq!(bench["metrics"], run["metrics"], "{file}");
        assert_eq!(bench["stop_reason"], run["stop_reason"]);
        assert_eq!(bench["final_time_s"], run["final_time_s"]);
        assert_eq!(bench["warnings"], run["warnings"]);
        assert_eq!(bench["absent_metrics"], Value::Array(vec![]));
        let b = &bench["bench"];
        let periods = b["periods"].as_u64().expect("a count");
        assert_eq!(periods, 7001, "7 s at 1 ms, both ends");
        assert_eq!(b["fresh_replies"], periods);
        assert_eq!(b["datagrams_received"], periods);
        assert_eq!(b["watchdog_trips"], 0);
        // The brake did something worth comparing.
        assert!(run["metrics"]["distance_m"].as_f64().expect("a number") > 100.0);
    }
}

#[test]
fn a_delay_over_udp_equals_the_in_process_delayed_run() {
    let delayed = over_udp(METRO, 47_203, &["--delay-periods", "3"]);
    let local = hil(METRO, 0, &["--in-process", "--delay-periods", "3"]);
    assert_eq!(delayed["metrics"], local["metrics"]);
    assert_eq!(delayed["bench"]["fresh_replies"], 7001 - 3);
    let undelayed = hil(METRO, 0, &["--in-process"]);
    assert_ne!(
        undelayed["metrics"], delayed["metrics"],
        "the delay changes the run"
    );
    let run = json(&["run", &scenario(METRO), "--no-log", "--json"]);
    assert_eq!(
        undelayed["metrics"], run["metrics"],
        "in-process d = 0 is antislip run"
    );
}

#[test]
fn faults_over_udp_reach_the_watchdog_and_are_counted() {
    // Lost replies for 3 periods from 6 s: held, no trip, and the run
    // still ends like a normal one.
    let out = over_udp(METRO, 47_204, &["--fault", "lost-reply@6+3"]);
    let b = &out["bench"];
    assert_eq!(
        (b["lost_replies"].as_u64(), b["held_periods"].as_u64()),
        (Some(3), Some(3))
    );
    assert_eq!(b["watchdog_trips"], 0);
    let kinds: Vec<&str> = b["events"]
        .as_array()
        .expect("events")
        .iter()
        .map(|e| e["kind"].as_str().expect("a kind"))
        .collect();
    assert_eq!(
        kinds,
        [
            "lost-reply",
            "hold",
            "lost-reply",
            "hold",
            "lost-reply",
            "hold"
        ]
    );
    // A silent controller from 6 s: 5 held periods, then the safe state to
    // the end (7 s: periods 6006..=7000), the controller's metrics absent.
    let out = over_udp(METRO, 47_205, &["--fault", "silent@6"]);
    let b = &out["bench"];
    assert_eq!(b["silent_periods"], 1001);
    assert_eq!(b["held_periods"], 5);
    assert_eq!(b["watchdog_trips"], 1);
    assert_eq!(b["safe_state_periods"], 996);
    let trip = b["watchdog_trip_time_s"].as_f64().expect("a time");
    assert!((trip - 6.005).abs() < 1e-9, "{trip}");
    assert!(
        !out["absent_metrics"].as_array().expect("a list").is_empty(),
        "the safe state reports nothing: those metrics are absent"
    );
}

#[test]
fn every_fault_kind_in_process() {
    for (fault, held, trips) in [
        ("lost-sense@6+2", 2, 0),
        ("late-reply@6+2", 2, 0),
        ("frozen-seq@6", 5, 1),
        ("silent@6.5", 5, 1),
    ] {
        let out = hil(METRO, 0, &["--in-process", "--fault", fault]);
        let b = &out["bench"];
        assert_eq!(b["held_periods"], held, "{fault}");
        assert_eq!(b["watchdog_trips"], trips, "{fault}");
    }
}

#[test]
fn wall_clock_runs_and_records_its_lateness() {
    // 1.5 s at 1 kHz; no timing assertion (a shared machine).
    let mut controller = ecu(METRO, 47_206);
    let out = hil(
        METRO,
        47_206,
        &[
            "--wall-clock",
            "--set",
            "simulation.duration_s=1.5",
            "--set",
            "demand.start_s=0.5",
        ],
    );
    let _ = controller.0.wait();
    let b = &out["bench"];
    assert_eq!(b["mode"], "wall-clock");
    let l = &b["lateness"];
    assert_eq!(l["wakeups"], b["periods"]);
    assert_eq!(b["periods"], 1501);
    let counted: u64 = l["counts"]
        .as_array()
        .expect("counts")
        .iter()
        .map(|c| c.as_u64().expect("a count"))
        .sum();
    assert_eq!(counted, 1501);
    assert!(b["deadline_misses"].is_u64());
}

#[test]
fn a_scenario_that_needs_the_plants_truth_is_refused() {
    let out = Command::new(bin())
        .args(["hil", &scenario(METRO), "--in-process"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("estimator.measurement.side"), "{err}");
}

#[test]
fn the_bench_writes_its_mcap_log_with_the_counts() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let log = dir.path().join("bench.mcap");
    let log_arg = log.display().to_string();
    let out = hil(
        METRO,
        0,
        &["--in-process", "--fault", "silent@6", "-o", &log_arg],
    );
    assert_eq!(out["bench"]["watchdog_trips"], 1);
    let bytes = std::fs::read(&log).expect("the log is written");
    assert!(bytes.starts_with(b"\x89MCAP0\r\n"), "an MCAP file");
    let inspect = Command::new(bin())
        .args(["inspect", &log_arg])
        .output()
        .expect("runs");
    assert!(inspect.status.success());
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(text.contains("hil"), "the hil metadata record: {text}");
    assert!(text.contains("plant"), "the plant's channels: {text}");
}

/// `examples/c/hil_ecu.c`, the C ABI's car unit speaking the frame map
/// over POSIX sockets: the test script's build (`ANTISLIP_HIL_ECU_BIN`), or
/// compiled here against the host staticlib (`compile_c`).
fn c_controller(dir: &std::path::Path) -> PathBuf {
    if let Some(bin) = std::env::var_os("ANTISLIP_HIL_ECU_BIN") {
        return PathBuf::from(bin);
    }
    compile_c::compile_example("hil_ecu", dir)
}

#[test]
fn lock_step_against_the_c_controller_equals_antislip_run() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let program = c_controller(dir.path());
    for (file, port) in [(METRO, 47_207), (PNEUMATIC, 47_208)] {
        // The C program reads a scenario file: the shipped one with what
        // SETS sets written in (the wheel side, 7 s).
        let text = std::fs::read_to_string(scenario(file)).expect("the scenario reads");
        assert!(text.contains("side = \"ideal\"") && text.contains("duration_s = 90.0"));
        let text = text
            .replace("side = \"ideal\"", "side = \"wheel\"")
            .replace("duration_s = 90.0", "duration_s = 7.0");
        let path = dir.path().join(file);
        std::fs::write(&path, text).expect("writes");
        let path = path.display().to_string();
        let controller = Command::new(&program)
            .args([path.as_str(), &port.to_string(), "120"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the C controller starts");
        let mut controller = Ecu(controller);
        let bench = json_with(&["hil", &path, "--port", &port.to_string(), "--json"], &[]);
        let status = controller.0.wait().expect("the C controller ends");
        assert!(status.success(), "hil_ecu ended by the bench's end frame");
        // The reference: `antislip run` of the shipped file with SETS.
        let run = json(&["run", &scenario(file), "--no-log", "--json"]);
        assert_eq!(bench["metrics"], run["metrics"], "{file}");
        assert_eq!(bench["stop_reason"], run["stop_reason"]);
        assert_eq!(bench["final_time_s"], run["final_time_s"]);
        assert_eq!(bench["absent_metrics"], Value::Array(vec![]));
        let b = &bench["bench"];
        assert_eq!(b["periods"], 7001, "{file}");
        assert_eq!(b["fresh_replies"], 7001);
        assert_eq!(b["invalid_replies"], 0);
        assert_eq!(b["stale_replies"], 0);
        assert_eq!(b["watchdog_trips"], 0);
        // The brake did something worth comparing.
        assert!(run["metrics"]["distance_m"].as_f64().expect("a number") > 100.0);
    }
}

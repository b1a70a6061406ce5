//! Issue 26, "nothing a user has is ever lost", end to end: outputs that
//! are one of the run's inputs refused before any work (paths compared by
//! canonical form and file identity), SIGTERM and SIGHUP handled as
//! SIGINT (exit 143, 129), the suite's graceful stop, one limit of runs in
//! files and flags, random variables on unknown keys refused (exit 2), a
//! second writer of one output refused with the first one's PID, and the
//! exit-code table in every command's `--help`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use antislip_cli::results::Table;
use predicates::prelude::*;

use crate::common::{antislip, entries, paper_straight, write};

/// A sweep on a copy of scenario A in `dir` (`scen.toml`), `base` relative.
fn sweep_text(replications: u64, duration_s: f64) -> String {
    format!(
        r#"base = "scen.toml"
replications = {replications}
[set]
"simulation.duration_s" = {duration_s}
[axes]
"controller.kind" = ["stsmc", "smc"]
"#
    )
}

/// `dir/scen.toml`, a copy of scenario A.
fn scenario_copy(dir: &Path) -> PathBuf {
    let p = dir.join("scen.toml");
    fs::copy(paper_straight(), &p).expect("copy scenario A");
    p
}

fn programme_text(seeds: u64, duration_s: f64) -> String {
    format!(
        r#"seed = 3
seeds = {seeds}
scenario = "scen.toml"
[set]
"simulation.duration_s" = {duration_s}
[criteria.slip]
metric = "max_slip_m_s"
max = 10.0
basis = "placeholder"
[[tests]]
name = "dry"
"#
    )
}

/// Runs `args` and asserts exit 2, the message, that every file in `dir`
/// is byte for byte as before, and that nothing new appeared.
fn assert_refused(dir: &Path, args: &[&str], message: &str) {
    let before: Vec<(String, Vec<u8>)> = entries(dir)
        .into_iter()
        .map(|n| {
            let bytes = fs::read(dir.join(&n)).unwrap_or_default();
            (n, bytes)
        })
        .collect();
    antislip()
        .current_dir(dir)
        .args(args)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(message))
        .stderr(predicate::str::contains("panicked").not());
    let after: Vec<(String, Vec<u8>)> = entries(dir)
        .into_iter()
        .map(|n| {
            let bytes = fs::read(dir.join(&n)).unwrap_or_default();
            (n, bytes)
        })
        .collect();
    assert_eq!(before, after, "{args:?} changed the directory");
}

#[test]
fn an_output_that_is_an_input_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    write(d, "sw.toml", &sweep_text(2, 0.05));
    write(d, "prog.toml", &programme_text(1, 0.05));
    fs::hard_link(d.join("sw.toml"), d.join("linked.parquet")).unwrap();
    let destroy = "would destroy an input";
    for args in [
        &["run", "scen.toml", "-o", "scen.toml"][..],
        &["run", "scen.toml", "-o", "./scen.toml"],
        &["sweep", "sw.toml", "-o", "sw.toml"],
        &["sweep", "sw.toml", "-o", "scen.toml"],
        &["sweep", "sw.toml", "-o", "r.parquet", "--csv", "sw.toml"],
        &["sweep", "sw.toml", "-o", "linked.parquet"],
        &["sweep", "sw.toml", "--resume", "-o", "sw.toml"],
        &["suite", "prog.toml", "--html", "prog.toml"],
        &["suite", "prog.toml", "--html", "scen.toml"],
        &["suite", "prog.toml", "--rerun", "dry:0", "-o", "prog.toml"],
        &["suite", "prog.toml", "--compare", "--markdown", "prog.toml"],
    ] {
        assert_refused(d, args, destroy);
    }
    assert_refused(
        d,
        &[
            "sweep",
            "sw.toml",
            "-o",
            "r.parquet",
            "--csv",
            "./r.parquet",
        ],
        "are one file",
    );
    // The --csv path is checked before running, as -o is.
    assert_refused(
        d,
        &[
            "sweep",
            "sw.toml",
            "-o",
            "r.parquet",
            "--csv",
            "missing/r.csv",
        ],
        "the directory missing does not exist",
    );
    // `compare` with a scenario whose log name is the other scenario.
    fs::copy(d.join("scen.toml"), d.join("b.mcap")).unwrap();
    assert_refused(d, &["compare", "scen.toml", "b.mcap", "-o", "."], destroy);
}

/// Starts `args` in `dir`, waits `after`, sends `signal`, returns the child.
fn signalled(dir: &Path, args: &[&str], after: Duration, signal: &str) -> (Child, Instant) {
    let bin = assert_cmd::cargo::cargo_bin("antislip");
    let child = std::process::Command::new(bin)
        .current_dir(dir)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start antislip");
    std::thread::sleep(after);
    let killed = std::process::Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(killed.success());
    (child, Instant::now())
}

#[test]
fn sigterm_and_sighup_stop_a_sweep_as_ctrl_c_does() {
    for (signal, code, name) in [("-TERM", 143, "SIGTERM"), ("-HUP", 129, "SIGHUP")] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        scenario_copy(d);
        // 2 × 400 runs of 1 s simulated: minutes; stopped after 2 s.
        write(d, "sw.toml", &sweep_text(400, 1.0));
        let (child, sent) = signalled(
            d,
            &[
                "sweep",
                "sw.toml",
                "--jobs",
                "2",
                "-o",
                "r.parquet",
                "--csv",
                "r.csv",
            ],
            Duration::from_millis(2500),
            signal,
        );
        let out = child.wait_with_output().unwrap();
        assert!(sent.elapsed() < Duration::from_secs(60));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{stderr}");
        assert!(stderr.contains(&format!("{name}: stopping")), "{stderr}");
        assert!(stderr.contains("run again with --resume"), "{stderr}");
        let (table, meta) = Table::load_parquet(&d.join("r.parquet")).unwrap();
        let rows = table.rows.len();
        assert!(rows > 0 && rows < 800);
        assert_eq!(entries(d), ["r.csv", "r.parquet", "scen.toml", "sw.toml"]);
        // Partial, and it says so: the metadata, the CSV, summarise.
        assert_eq!(meta["antislip.complete"], "false");
        assert_eq!(meta["antislip.runs"], "800");
        let csv = fs::read_to_string(d.join("r.csv")).unwrap();
        let first = csv.lines().next().unwrap();
        assert!(
            first.starts_with(&format!("# partial: {rows} of 800 runs")),
            "{first}"
        );
        assert_eq!(csv.lines().count(), rows + 2);
        antislip()
            .current_dir(d)
            .args(["summarise", "r.parquet"])
            .assert()
            .success()
            .stderr(predicate::str::contains(format!(
                "r.parquet is a partial table: {rows} of 800 runs"
            )));
    }
}

#[test]
fn a_complete_table_says_so_and_summarise_does_not_warn() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    write(d, "sw.toml", &sweep_text(2, 0.05));
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "-o", "r.parquet", "--csv", "r.csv"])
        .assert()
        .success();
    let (table, meta) = Table::load_parquet(&d.join("r.parquet")).unwrap();
    assert_eq!(table.rows.len(), 4);
    assert_eq!(meta["antislip.complete"], "true");
    assert_eq!(meta["antislip.runs"], "4");
    let csv = fs::read_to_string(d.join("r.csv")).unwrap();
    assert!(csv.starts_with("index,"), "{csv}");
    antislip()
        .current_dir(d)
        .args(["summarise", "r.parquet"])
        .assert()
        .success()
        .stderr(predicate::str::contains("partial").not());
    // `--only` writes a table of one row of four: partial.
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "--only", "1", "-o", "one.parquet"])
        .assert()
        .success();
    let (_, meta) = Table::load_parquet(&d.join("one.parquet")).unwrap();
    assert_eq!(meta["antislip.complete"], "false");
}

#[test]
fn resume_refuses_a_table_of_another_configuration_and_says_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scen = scenario_copy(d);
    write(d, "sw.toml", &sweep_text(2, 0.05));
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "--only", "0", "-o", "r.parquet"])
        .assert()
        .success();
    let before = fs::read(d.join("r.parquet")).unwrap();
    // The sweep's [set] changes: same columns, same seeds, other runs.
    write(d, "sw.toml", &sweep_text(2, 0.06));
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "--resume", "-o", "r.parquet"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot resume r.parquet"))
        .stderr(predicate::str::contains(
            "the sweep file changed since: line",
        ))
        .stderr(predicate::str::contains("= 0.05` → `"));
    assert_eq!(fs::read(d.join("r.parquet")).unwrap(), before);
    // The sweep as it was, but its base scenario file changes.
    write(d, "sw.toml", &sweep_text(2, 0.05));
    let text = fs::read_to_string(&scen).unwrap();
    let changed = text.replacen("seed = ", "seed = 1", 1);
    assert_ne!(changed, text);
    fs::write(&scen, changed).unwrap();
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "--resume", "-o", "r.parquet"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "the base scenario changed since: line",
        ));
    assert_eq!(fs::read(d.join("r.parquet")).unwrap(), before);
    // Back as it was: the resume runs the three rows left.
    fs::write(&scen, text).unwrap();
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "--resume", "-o", "r.parquet"])
        .assert()
        .success()
        .stdout(predicate::str::contains("4 of 4 runs"))
        .stdout(predicate::str::contains("1 resumed"));
}

#[test]
fn a_signal_stops_a_suite_with_its_code_and_writes_no_report() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    write(d, "prog.toml", &programme_text(400, 1.0));
    let (child, _) = signalled(
        d,
        &["suite", "prog.toml", "--jobs", "2", "--html", "report.html"],
        Duration::from_millis(2500),
        "-TERM",
    );
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{stderr}");
    assert!(stderr.contains("SIGTERM: stopping"), "{stderr}");
    assert!(stderr.contains("of 400 runs done"), "{stderr}");
    assert!(out.stdout.is_empty(), "no verdict is printed");
    assert_eq!(
        entries(d),
        ["prog.toml", "scen.toml"],
        "no report, no part file"
    );
}

#[test]
fn a_signal_during_run_removes_the_hidden_log() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    let (child, _) = signalled(
        d,
        &[
            "run",
            "scen.toml",
            "--set",
            "simulation.duration_s=600",
            "-o",
            "r.mcap",
        ],
        Duration::from_millis(1500),
        "-TERM",
    );
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(143));
    assert_eq!(entries(d), ["scen.toml"], "no log, no part file, no lock");
}

#[test]
fn run_counts_beyond_the_limit_are_refused_in_files_and_flags() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    for replications in ["1000000000", "9223372036854775807", "1000001"] {
        write(
            d,
            "sw.toml",
            &sweep_text(1, 0.05).replace(
                "replications = 1",
                &format!("replications = {replications}"),
            ),
        );
        let started = Instant::now();
        antislip()
            .current_dir(d)
            .args(["sweep", "sw.toml", "-o", "r.parquet"])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("sw.toml:2:1"))
            .stderr(predicate::str::contains("replications"))
            .stderr(predicate::str::contains("at most 1000000 runs"));
        assert!(started.elapsed() < Duration::from_secs(20));
    }
    // 2 laws × 500001 replications: each count under the limit, the runs not.
    write(
        d,
        "sw.toml",
        &sweep_text(1, 0.05).replace("replications = 1", "replications = 500001"),
    );
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "-o", "r.parquet"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "= 1000002 runs, more than the limit of 1000000",
        ));
    // A programme's seeds, in the file and on the command line.
    write(d, "prog.toml", &programme_text(100_000_000_000, 0.05));
    antislip()
        .current_dir(d)
        .args(["suite", "prog.toml"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("prog.toml:2:1"))
        .stderr(predicate::str::contains("seeds"));
    write(d, "prog.toml", &programme_text(1, 0.05));
    antislip()
        .current_dir(d)
        .args(["suite", "prog.toml", "--seeds", "1000001"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("1..=1000000"));
    assert_eq!(entries(d), ["prog.toml", "scen.toml", "sw.toml"]);
}

#[test]
fn a_random_variable_on_an_unknown_key_is_an_invalid_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    let random =
        "\n[random.\"initial.sped_m_s\"]\ndistribution = \"uniform\"\nlow = 10.0\nhigh = 20.0\n";
    write(d, "sw.toml", &(sweep_text(2, 0.05) + random));
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "-o", "r.parquet"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("sw.toml:8:9"))
        .stderr(predicate::str::contains("random.\"initial.sped_m_s\""))
        .stderr(predicate::str::contains("unknown field `sped_m_s`"));
    write(d, "prog.toml", &(programme_text(2, 0.05) + random));
    antislip()
        .current_dir(d)
        .args(["suite", "prog.toml"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("prog.toml:"))
        .stderr(predicate::str::contains("sped_m_s"));
    // A choice whose second value is of the wrong type for the key.
    let choice = "\n[random.\"controller.kind\"]\ndistribution = \"choice\"\nvalues = [\"smc\", \"nonsense\"]\n";
    write(
        d,
        "sw.toml",
        &(sweep_text(2, 0.05).replace("[axes]\n\"controller.kind\" = [\"stsmc\", \"smc\"]\n", "")
            + choice),
    );
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "-o", "r.parquet"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("controller.kind"))
        .stderr(predicate::str::contains("nonsense"));
    // The same key spelt right runs.
    write(
        d,
        "sw.toml",
        &(sweep_text(2, 0.05) + &random.replace("sped", "speed")),
    );
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "-o", "r.parquet"])
        .assert()
        .success();
}

#[test]
fn a_second_writer_of_one_output_is_refused_with_the_first_ones_pid() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    write(d, "long.toml", &sweep_text(400, 1.0));
    write(d, "short.toml", &sweep_text(1, 0.05));
    let bin = assert_cmd::cargo::cargo_bin("antislip");
    let first = std::process::Command::new(bin)
        .current_dir(d)
        .args(["sweep", "long.toml", "--jobs", "1", "-o", "r.parquet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = first.id();
    // Wait for its lock.
    let lock = d.join(".r.parquet.lock");
    let started = Instant::now();
    while !lock.exists() && started.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(50));
    }
    antislip()
        .current_dir(d)
        .args(["sweep", "short.toml", "-o", "r.parquet"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(format!("process {pid}")))
        .stderr(predicate::str::contains(
            "being written by another antislip",
        ));
    let _ = std::process::Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status();
    let out = first.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130));
    assert!(!lock.exists(), "the lock goes with its writer");
    // Now the second writer may write.
    antislip()
        .current_dir(d)
        .args(["sweep", "short.toml", "-o", "r.parquet"])
        .assert()
        .success();
}

#[test]
fn every_command_documents_one_exit_code_table() {
    for command in [
        "run",
        "compare",
        "check",
        "curve",
        "plot",
        "inspect",
        "sweep",
        "summarise",
        "suite",
    ] {
        antislip()
            .args([command, "--help"])
            .assert()
            .success()
            .stdout(predicate::str::contains("Exit status"))
            .stdout(predicate::str::contains("2 a usage error"))
            .stdout(predicate::str::contains("143"));
    }
}

#[test]
fn a_replaced_output_keeps_its_mode() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    let log = d.join("r.mcap");
    fs::write(&log, "old").unwrap();
    fs::set_permissions(&log, fs::Permissions::from_mode(0o600)).unwrap();
    antislip()
        .current_dir(d)
        .args([
            "run",
            "scen.toml",
            "--set",
            "simulation.duration_s=0.05",
            "-o",
            "r.mcap",
        ])
        .assert()
        .success();
    let mode = fs::metadata(&log).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o600);
    assert_ne!(fs::read(&log).unwrap(), b"old");
}

/// A 64 KiB tmpfs mounted in a temporary directory (unmounted when
/// dropped), or `None` where mounting is not permitted (not root).
struct TinyDisk {
    dir: tempfile::TempDir,
}

impl TinyDisk {
    fn mount() -> Option<Self> {
        let dir = tempfile::tempdir().ok()?;
        let ok = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
            .arg(dir.path())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if ok {
            Some(Self { dir })
        } else {
            eprintln!(
                "note: cannot mount a tmpfs here (not root?): the full-disk cases are skipped"
            );
            None
        }
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for TinyDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount")
            .arg(self.dir.path())
            .status();
    }
}

#[test]
fn a_full_disk_is_named_and_leaves_nothing_behind() {
    let Some(disk) = TinyDisk::mount() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    let full = disk.path();
    // `run`: the cause (ENOSPC) and the file, not a later write's error.
    let log = full.join("r.mcap");
    antislip()
        .current_dir(d)
        .args([
            "run",
            "scen.toml",
            "--set",
            "simulation.duration_s=20",
            "-o",
        ])
        .arg(&log)
        .assert()
        .code(1)
        .stderr(predicate::str::contains(format!(
            "cannot write {}",
            log.display()
        )))
        .stderr(predicate::str::contains("No space left on device"))
        .stderr(predicate::str::contains("no space left on the device"))
        .stderr(predicate::str::contains("attempted another write").not());
    assert!(entries(full).is_empty(), "{:?}", entries(full));
    // `suite --html`: exit 3 and no "report:" line.
    write(d, "prog.toml", &programme_text(1, 2.0));
    let report = full.join("report.html");
    antislip()
        .current_dir(d)
        .args(["suite", "prog.toml", "--html"])
        .arg(&report)
        .assert()
        .code(3)
        .stdout(predicate::str::contains("report:").not())
        .stderr(predicate::str::contains("cannot write the report"));
    assert!(entries(full).is_empty(), "{:?}", entries(full));
    // `suite --rerun`: exit 3, as documented.
    write(d, "prog.toml", &programme_text(1, 20.0));
    antislip()
        .current_dir(d)
        .args(["suite", "prog.toml", "--rerun", "dry:0", "-o"])
        .arg(full.join("dry-0.mcap"))
        .assert()
        .code(3)
        .stderr(predicate::str::contains("No space left on device"));
    assert!(entries(full).is_empty(), "{:?}", entries(full));
}

/// The broken sweep and programme files of `tests/corpus`: each file
/// `sweep-*.toml` through `antislip sweep`, each `programme-*.toml`
/// through `antislip suite --html` (both with outputs in a scratch
/// directory). Every one must exit 2 (an invalid file: nothing ran), name
/// the file, and the line and key where the file has them (the
/// expectation table below), never panic, never echo a value whole (the
/// corpus has 100000-character strings), and leave no file behind.
#[test]
fn every_broken_sweep_and_programme_file_is_refused_clearly() {
    let dir = crate::common::manifest_dir().join("tests/corpus");
    let mut files: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 126, "the corpus has {} files", files.len());
    let expected: std::collections::HashMap<&str, &[&str]> = EXPECTED.iter().copied().collect();
    let out = tempfile::tempdir().unwrap();
    let mut seen = 0;
    for file in &files {
        let name = file.file_name().unwrap().to_string_lossy().into_owned();
        let mut cmd = antislip();
        if name.starts_with("sweep-") {
            cmd.args(["sweep"])
                .arg(file)
                .arg("-o")
                .arg(out.path().join("r.parquet"));
            cmd.arg("--csv").arg(out.path().join("r.csv"));
        } else {
            cmd.args(["suite"])
                .arg(file)
                .arg("--html")
                .arg(out.path().join("r.html"));
        }
        let started = Instant::now();
        let output = cmd.timeout(Duration::from_secs(120)).output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name} panicked: {stderr}");
        assert!(
            stderr.contains(&name),
            "{name}: the file is not named: {stderr}"
        );
        assert!(
            stderr.len() < 2000,
            "{name}: {} bytes of message",
            stderr.len()
        );
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "{name}: {:?} to refuse",
            started.elapsed()
        );
        let Some(wanted) = expected.get(name.trim_end_matches(".toml")) else {
            panic!("{name}: no expectation in the table: {stderr}");
        };
        for w in *wanted {
            assert!(stderr.contains(w), "{name}: expected `{w}` in: {stderr}");
        }
        assert!(
            entries(out.path()).is_empty(),
            "{name} left {:?}",
            entries(out.path())
        );
        seen += 1;
    }
    assert_eq!(seen, EXPECTED.len(), "every expectation has its file");
}

/// Per corpus file: what its message must hold (the line:column and the
/// key where the file has them).
const EXPECTED: &[(&str, &[&str])] = &[
    (
        "programme-duplicate-test-name",
        &[
            "programme-duplicate-test-name.toml:9:1: ",
            "`tests[1].name`",
        ],
    ),
    ("programme-empty", &["the programme has no test"]),
    (
        "programme-enormous-seeds",
        &[
            "programme-enormous-seeds.toml:2:1: ",
            "`seeds`",
            "at most 1000000 runs",
        ],
    ),
    (
        "programme-enormous-test-seeds",
        &[
            "programme-enormous-test-seeds.toml:4:1: ",
            "`tests[0].seeds`",
        ],
    ),
    (
        "programme-inf-limit",
        &["programme-inf-limit.toml:4:1: ", "`criteria.slip.max`"],
    ),
    (
        "programme-missing-scenario-file",
        &["programme-missing-scenario-file.toml:1:1: ", "`scenario`"],
    ),
    (
        "programme-missing-scenario",
        &["programme-missing-scenario.toml:1:1: ", "`tests[0]`"],
    ),
    (
        "programme-misspelt-random-key",
        &[
            "programme-misspelt-random-key.toml:2:9: ",
            "`random.\"initial.sped_m_s\"`",
            "unknown field `sped_m_s`",
        ],
    ),
    (
        "programme-misspelt-set-key",
        &[
            "programme-misspelt-set-key.toml:3:1: ",
            "`set.\"sensors.speed_noise\"`",
        ],
    ),
    (
        "programme-misspelt-test-axis-key",
        &[
            "programme-misspelt-test-axis-key.toml:5:21: ",
            "`tests[0].axes.\"controller.knd\"[0]`",
        ],
    ),
    (
        "programme-nan-limit",
        &["programme-nan-limit.toml:4:1: ", "`criteria.slip.max`"],
    ),
    (
        "programme-negative-seed",
        &["programme-negative-seed.toml:2:1: ", "`seed`"],
    ),
    (
        "programme-negative-seeds",
        &["programme-negative-seeds.toml:2:1: ", "`seeds`"],
    ),
    ("programme-no-tests", &["the programme has no test"]),
    ("programme-non-utf8", &["valid UTF-8"]),
    (
        "programme-scenario-is-this-file",
        &["programme-scenario-is-this-file.toml:1:1: ", "`scenario`"],
    ),
    (
        "programme-syntax-error",
        &["programme-syntax-error.toml:2:9: ", "unclosed array table"],
    ),
    (
        "programme-unknown-criterion-key",
        &[
            "programme-unknown-criterion-key.toml:6:1: ",
            "`criteria.slip.maximum`",
        ],
    ),
    (
        "programme-unknown-metric",
        &[
            "programme-unknown-metric.toml:3:1: ",
            "`criteria.slip.metric`",
        ],
    ),
    (
        "programme-unknown-test-key",
        &[
            "programme-unknown-test-key.toml:4:1: ",
            "`tests[0].scenaryo`",
        ],
    ),
    (
        "programme-unknown-top-level-key",
        &["programme-unknown-top-level-key.toml:2:1: ", "`seedz`"],
    ),
    (
        "programme-very-long-string",
        &[
            "programme-very-long-string.toml:3:1: ",
            "`set.\"controller.kind\"`",
            "(100000 characters)",
        ],
    ),
    (
        "programme-wrong-type-seeds",
        &["programme-wrong-type-seeds.toml:2:1: ", "`seeds`"],
    ),
    (
        "programme-wrong-type-tests",
        &["programme-wrong-type-tests.toml:2:1: ", "`tests`"],
    ),
    (
        "programme-zero-seeds",
        &["programme-zero-seeds.toml:2:1: ", "`seeds`"],
    ),
    (
        "sweep-base-is-a-sweep",
        &["sweep-base-is-a-sweep.toml:1:1: ", "`base`"],
    ),
    (
        "sweep-circular-base",
        &[
            "sweep-circular-base.toml:1:1: ",
            "`base`",
            "unknown field `base`",
        ],
    ),
    (
        "sweep-duplicate-axis-value",
        &[
            "sweep-duplicate-axis-value.toml:3:29: ",
            "`axes.\"controller.kind\"[1]`",
        ],
    ),
    (
        "sweep-duplicate-key",
        &["sweep-duplicate-key.toml:3:1: ", "duplicate key"],
    ),
    (
        "sweep-empty-axis",
        &["sweep-empty-axis.toml:3:1: ", "`axes.\"controller.kind\"`"],
    ),
    ("sweep-empty", &["the sweep has no `base`"]),
    (
        "sweep-enormous-replications",
        &["sweep-enormous-replications.toml:2:1: ", "`replications`"],
    ),
    (
        "sweep-huge-axis-grid",
        &[
            "sweep-huge-axis-grid.toml:2:1: ",
            "`replications`",
            "more than the limit of 1000000",
        ],
    ),
    (
        "sweep-inf-distribution",
        &[
            "sweep-inf-distribution.toml:2:9: ",
            "`random.\"initial.speed_m_s\"`",
        ],
    ),
    (
        "sweep-inf-value",
        &[
            "sweep-inf-value.toml:3:1: ",
            "`set.\"simulation.duration_s\"`",
        ],
    ),
    (
        "sweep-missing-base-file",
        &["sweep-missing-base-file.toml:1:1: ", "`base`"],
    ),
    ("sweep-missing-base", &["the sweep has no `base`"]),
    (
        "sweep-misspelt-axis-key",
        &[
            "sweep-misspelt-axis-key.toml:3:21: ",
            "`axes.\"controller.knd\"[0]`",
        ],
    ),
    (
        "sweep-misspelt-case-key",
        &[
            "sweep-misspelt-case-key.toml:3:30: ",
            "`cases.law[0].set.\"controller.kindd\"`",
        ],
    ),
    (
        "sweep-misspelt-random-key",
        &[
            "sweep-misspelt-random-key.toml:2:9: ",
            "`random.\"initial.sped_m_s\"`",
            "unknown field `sped_m_s`",
        ],
    ),
    (
        "sweep-misspelt-set-key",
        &[
            "sweep-misspelt-set-key.toml:3:1: ",
            "`set.\"simulation.duraton_s\"`",
        ],
    ),
    (
        "sweep-mixed-axis-types",
        &[
            "sweep-mixed-axis-types.toml:3:33: ",
            "`axes.\"simulation.duration_s\"[1]`",
        ],
    ),
    (
        "sweep-nan-distribution",
        &[
            "sweep-nan-distribution.toml:2:9: ",
            "`random.\"initial.speed_m_s\"`",
        ],
    ),
    (
        "sweep-nan-value",
        &[
            "sweep-nan-value.toml:3:1: ",
            "`set.\"simulation.duration_s\"`",
        ],
    ),
    (
        "sweep-negative-duration",
        &[
            "sweep-negative-duration.toml:3:1: ",
            "`set.\"simulation.duration_s\"`",
        ],
    ),
    (
        "sweep-negative-replications",
        &["sweep-negative-replications.toml:2:1: ", "`replications`"],
    ),
    (
        "sweep-negative-seed",
        &["sweep-negative-seed.toml:2:1: ", "`seed`"],
    ),
    ("sweep-non-utf8", &["valid UTF-8"]),
    (
        "sweep-syntax-error",
        &["sweep-syntax-error.toml:2:6: ", "unclosed table"],
    ),
    (
        "sweep-unitless-key",
        &[
            "sweep-unitless-key.toml:3:1: ",
            "`set.\"simulation.duration\"`",
        ],
    ),
    (
        "sweep-unknown-case-field",
        &[
            "sweep-unknown-case-field.toml:3:22: ",
            "`cases.law[0].sett`",
        ],
    ),
    (
        "sweep-unknown-distribution-key",
        &[
            "sweep-unknown-distribution-key.toml:5:1: ",
            "`random.\"initial.speed_m_s\".hi`",
        ],
    ),
    (
        "sweep-unknown-distribution",
        &[
            "sweep-unknown-distribution.toml:3:1: ",
            "`random.\"initial.speed_m_s\".distribution`",
        ],
    ),
    (
        "sweep-unknown-stream",
        &["sweep-unknown-stream.toml:2:21: ", "`streams[1]`"],
    ),
    (
        "sweep-unknown-top-level-key",
        &["sweep-unknown-top-level-key.toml:2:1: ", "`replication`"],
    ),
    (
        "sweep-very-long-string",
        &[
            "sweep-very-long-string.toml:4:1: ",
            "`set.\"controller.kind\"`",
            "(100000 characters)",
        ],
    ),
    (
        "sweep-wrong-type-axis-value",
        &[
            "sweep-wrong-type-axis-value.toml:3:28: ",
            "`axes.\"simulation.duration_s\"[0]`",
        ],
    ),
    (
        "sweep-wrong-type-axis",
        &[
            "sweep-wrong-type-axis.toml:3:1: ",
            "`axes.\"controller.kind\"`",
        ],
    ),
    (
        "sweep-wrong-type-replications",
        &["sweep-wrong-type-replications.toml:2:1: ", "`replications`"],
    ),
    (
        "sweep-wrong-type-seed",
        &["sweep-wrong-type-seed.toml:2:1: ", "`seed`"],
    ),
    (
        "sweep-wrong-type-set",
        &["sweep-wrong-type-set.toml:2:1: ", "`set`"],
    ),
    (
        "sweep-wrong-type-streams",
        &["sweep-wrong-type-streams.toml:2:1: ", "`streams`"],
    ),
    (
        "sweep-zero-replications",
        &["sweep-zero-replications.toml:2:1: ", "`replications`"],
    ), // Session 10's additions (issue 26's categories, every section).
    (
        "programme-criterion-min-above-max",
        &[
            "programme-criterion-min-above-max.toml:4:1: ",
            "`criteria.slip.min`",
        ],
    ),
    (
        "programme-criterion-without-bound",
        &[
            "programme-criterion-without-bound.toml:2:11: ",
            "`criteria.slip`",
        ],
    ),
    (
        "programme-criterion-without-metric",
        &[
            "programme-criterion-without-metric.toml:2:11: ",
            "`criteria.slip`",
        ],
    ),
    (
        "programme-empty-axis",
        &[
            "programme-empty-axis.toml:5:1: ",
            "`tests[0].axes.\"controller.kind\"`",
        ],
    ),
    (
        "programme-enormous-seed",
        &["programme-enormous-seed.toml:2:8: ", "`seed`"],
    ),
    (
        "programme-float-seeds",
        &["programme-float-seeds.toml:2:1: ", "`seeds`"],
    ),
    (
        "programme-huge-axis",
        &["programme-huge-axis.toml:2:1: ", "`seeds`"],
    ),
    (
        "programme-i64-max-seeds",
        &["programme-i64-max-seeds.toml:2:1: ", "`seeds`"],
    ),
    (
        "programme-inf-test-axis",
        &[
            "programme-inf-test-axis.toml:5:28: ",
            "`tests[0].axes.\"simulation.duration_s\"[0]`",
        ],
    ),
    (
        "programme-misspelt-case-key",
        &[
            "programme-misspelt-case-key.toml:5:30: ",
            "`tests[0].cases.law[0].set.\"controller.kindd\"`",
        ],
    ),
    (
        "programme-misspelt-test-set-key",
        &[
            "programme-misspelt-test-set-key.toml:5:1: ",
            "`tests[0].set.\"controller.kindd\"`",
        ],
    ),
    (
        "programme-misspelt-top-axis-key",
        &[
            "programme-misspelt-top-axis-key.toml:3:23: ",
            "`axes.\"controller.kindd\"[0]`",
        ],
    ),
    (
        "programme-misspelt-top-level-key",
        &["programme-misspelt-top-level-key.toml:2:1: ", "`seeeds`"],
    ),
    (
        "programme-nan-set",
        &[
            "programme-nan-set.toml:3:1: ",
            "`set.\"simulation.duration_s\"`",
        ],
    ),
    (
        "programme-neg-inf-min",
        &["programme-neg-inf-min.toml:4:1: ", "`criteria.slip.min`"],
    ),
    (
        "programme-negative-test-seed",
        &["programme-negative-test-seed.toml:4:1: ", "`tests[0].seed`"],
    ),
    (
        "programme-non-utf8-key",
        &[
            "programme-non-utf8-key.toml:5:14: ",
            "not a text file: invalid UTF-8 at byte 101 (byte 0xe9): a",
        ],
    ),
    (
        "programme-scenario-is-a-directory",
        &["programme-scenario-is-a-directory.toml:1:1: ", "`scenario`"],
    ),
    (
        "programme-scenario-is-a-sweep",
        &["programme-scenario-is-a-sweep.toml:1:1: ", "`scenario`"],
    ),
    (
        "programme-test-scenario-is-this-file",
        &[
            "programme-test-scenario-is-this-file.toml:4:1: ",
            "`tests[0].scenario`",
        ],
    ),
    (
        "programme-test-scenario-missing",
        &[
            "programme-test-scenario-missing.toml:4:1: ",
            "`tests[0].scenario`",
        ],
    ),
    (
        "programme-unitless-set-key",
        &[
            "programme-unitless-set-key.toml:3:1: ",
            "`set.\"simulation.duration\"`",
        ],
    ),
    (
        "programme-unitless-test-axis-key",
        &[
            "programme-unitless-test-axis-key.toml:5:20: ",
            "`tests[0].axes.\"initial.speed\"[0]`",
        ],
    ),
    (
        "programme-unknown-criterion-field",
        &[
            "programme-unknown-criterion-field.toml:6:1: ",
            "`criteria.slip.maxx`",
        ],
    ),
    (
        "programme-unknown-test-random-field",
        &[
            "programme-unknown-test-random-field.toml:8:1: ",
            "`tests[0].random.\"sensors.speed_noise_m_s\".mean`",
        ],
    ),
    (
        "programme-very-long-metric",
        &[
            "programme-very-long-metric.toml:3:1: ",
            "`criteria.slip.metric`",
        ],
    ),
    (
        "programme-very-long-set-value",
        &[
            "programme-very-long-set-value.toml:3:1: ",
            "`set.\"controller.kind\"`",
        ],
    ),
    (
        "programme-very-long-test-name",
        &[
            "programme-very-long-test-name.toml:9:1: ",
            "`tests[1].name`",
        ],
    ),
    (
        "programme-wrong-type-criteria",
        &["programme-wrong-type-criteria.toml:2:1: ", "`criteria`"],
    ),
    (
        "programme-wrong-type-criterion-max",
        &[
            "programme-wrong-type-criterion-max.toml:4:1: ",
            "`criteria.slip.max`",
        ],
    ),
    (
        "programme-wrong-type-scenario",
        &["programme-wrong-type-scenario.toml:1:1: ", "`scenario`"],
    ),
    (
        "programme-wrong-type-skip",
        &[
            "programme-wrong-type-skip.toml:6:1: ",
            "`criteria.slip.skip`",
        ],
    ),
    (
        "programme-wrong-type-test-name",
        &[
            "programme-wrong-type-test-name.toml:3:1: ",
            "`tests[0].name`",
        ],
    ),
    (
        "programme-wrong-type-test-seeds",
        &[
            "programme-wrong-type-test-seeds.toml:4:1: ",
            "`tests[0].seeds`",
        ],
    ),
    (
        "sweep-axes-not-a-table",
        &["sweep-axes-not-a-table.toml:2:1: ", "`axes`"],
    ),
    (
        "sweep-base-empty-string",
        &["sweep-base-empty-string.toml:1:1: ", "`base`"],
    ),
    (
        "sweep-base-is-a-directory",
        &["sweep-base-is-a-directory.toml:1:1: ", "`base`"],
    ),
    (
        "sweep-base-is-a-programme",
        &["sweep-base-is-a-programme.toml:1:1: ", "`base`"],
    ),
    (
        "sweep-base-is-binary",
        &["sweep-base-is-binary.toml:1:1: ", "`base`"],
    ),
    (
        "sweep-bom-and-garbage",
        &[
            "sweep-bom-and-garbage.toml:1:2: ",
            "not a text file: invalid UTF-8 at byte 3 (byte 0xfe): a",
        ],
    ),
    (
        "sweep-case-set-not-a-table",
        &["sweep-case-set-not-a-table.toml:3:8: ", "`cases.law[0]`"],
    ),
    (
        "sweep-case-without-name",
        &["sweep-case-without-name.toml:3:8: ", "`cases.law[0]`"],
    ),
    (
        "sweep-cases-not-a-table",
        &["sweep-cases-not-a-table.toml:2:1: ", "`cases`"],
    ),
    (
        "sweep-empty-case-list",
        &["sweep-empty-case-list.toml:3:1: ", "`cases.law`"],
    ),
    (
        "sweep-enormous-axis-seed",
        &["sweep-enormous-axis-seed.toml:3:12: ", "`seed`"],
    ),
    (
        "sweep-enormous-replications-i64-max",
        &[
            "sweep-enormous-replications-i64-max.toml:2:1: ",
            "`replications`",
        ],
    ),
    (
        "sweep-enormous-seed",
        &["sweep-enormous-seed.toml:2:8: ", "`seed`"],
    ),
    (
        "sweep-huge-grid-product",
        &["sweep-huge-grid-product.toml:2:2: ", "`axes`"],
    ),
    (
        "sweep-inverted-uniform",
        &[
            "sweep-inverted-uniform.toml:2:9: ",
            "`random.\"sensors.speed_noise_m_s\"`",
        ],
    ),
    (
        "sweep-misspelt-stream",
        &["sweep-misspelt-stream.toml:2:12: ", "`streams[0]`"],
    ),
    (
        "sweep-misspelt-top-level-key",
        &["sweep-misspelt-top-level-key.toml:2:1: ", "`replicatons`"],
    ),
    (
        "sweep-nan-set",
        &[
            "sweep-nan-set.toml:3:1: ",
            "`set.\"simulation.duration_s\"`",
        ],
    ),
    (
        "sweep-nan-std",
        &[
            "sweep-nan-std.toml:2:9: ",
            "`random.\"sensors.speed_noise_m_s\"`",
        ],
    ),
    (
        "sweep-neg-inf-axis",
        &[
            "sweep-neg-inf-axis.toml:3:33: ",
            "`axes.\"simulation.duration_s\"[1]`",
        ],
    ),
    (
        "sweep-negative-axis-seed",
        &["sweep-negative-axis-seed.toml:3:9: ", "`axes.seed[0]`"],
    ),
    (
        "sweep-negative-std",
        &[
            "sweep-negative-std.toml:2:9: ",
            "`random.\"sensors.speed_noise_m_s\"`",
        ],
    ),
    (
        "sweep-non-utf8-comment",
        &[
            "sweep-non-utf8-comment.toml:4:3: ",
            "not a text file: invalid UTF-8 at byte 89 (byte 0xc3): a",
        ],
    ),
    (
        "sweep-non-utf8-value",
        &[
            "sweep-non-utf8-value.toml:3:25: ",
            "not a text file: invalid UTF-8 at byte 82 (byte 0xff): a",
        ],
    ),
    (
        "sweep-random-not-a-table",
        &["sweep-random-not-a-table.toml:2:1: ", "`random`"],
    ),
    (
        "sweep-replications-times-grid",
        &["sweep-replications-times-grid.toml:2:1: ", "`replications`"],
    ),
    (
        "sweep-string-for-bool",
        &[
            "sweep-string-for-bool.toml:3:20: ",
            "`axes.\"sensors.ideal\"[0]`",
        ],
    ),
    (
        "sweep-unitless-axis-key",
        &[
            "sweep-unitless-axis-key.toml:3:20: ",
            "`axes.\"initial.speed\"[0]`",
        ],
    ),
    (
        "sweep-unitless-case-key",
        &[
            "sweep-unitless-case-key.toml:3:30: ",
            "`cases.law[0].set.\"simulation.duration\"`",
        ],
    ),
    (
        "sweep-unitless-random-key",
        &[
            "sweep-unitless-random-key.toml:2:9: ",
            "`random.\"sensors.speed_noise\"`",
        ],
    ),
    (
        "sweep-unknown-axis-section-key",
        &[
            "sweep-unknown-axis-section-key.toml:3:19: ",
            "`axes.\"vehicle.mass\"[0]`",
        ],
    ),
    (
        "sweep-unknown-nested-set-key",
        &[
            "sweep-unknown-nested-set-key.toml:3:1: ",
            "`set.controller.kindd`",
        ],
    ),
    (
        "sweep-unknown-random-field",
        &[
            "sweep-unknown-random-field.toml:6:1: ",
            "`random.\"sensors.speed_noise_m_s\".hgih`",
        ],
    ),
    (
        "sweep-very-long-base",
        &["sweep-very-long-base.toml:1:1: ", "`base`"],
    ),
    (
        "sweep-very-long-case-name",
        &[
            "sweep-very-long-case-name.toml:3:20062: ",
            "`cases.law[1].name`",
        ],
    ),
    (
        "sweep-very-long-key",
        &[
            "sweep-very-long-key.toml:3:1: ",
            "`set.kkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkkk… (20004 characters)`",
        ],
    ),
    (
        "sweep-wrong-type-base",
        &["sweep-wrong-type-base.toml:1:1: ", "`base`"],
    ),
    (
        "sweep-wrong-type-choice-values",
        &[
            "sweep-wrong-type-choice-values.toml:2:9: ",
            "`random.\"controller.kind\"`",
        ],
    ),
    (
        "sweep-wrong-type-description",
        &["sweep-wrong-type-description.toml:2:1: ", "`description`"],
    ),
    (
        "sweep-wrong-type-distribution-low",
        &[
            "sweep-wrong-type-distribution-low.toml:4:1: ",
            "`random.\"sensors.speed_noise_m_s\".low`",
        ],
    ),
    (
        "sweep-wrong-type-name",
        &["sweep-wrong-type-name.toml:2:1: ", "`name`"],
    ),
    (
        "sweep-wrong-type-seed-float",
        &["sweep-wrong-type-seed-float.toml:2:1: ", "`seed`"],
    ),
    (
        "sweep-wrong-type-set-value",
        &[
            "sweep-wrong-type-set-value.toml:3:1: ",
            "`set.\"simulation.duration_s\"`",
        ],
    ),
];

#[test]
fn a_sweep_prints_a_plain_progress_line_when_stderr_is_not_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    // Ten runs to standstill (≈ 1 s each here) on one thread, a line every
    // 0.5 s (10 s without the variable).
    write(d, "sw.toml", &sweep_text(5, 600.0));
    let out = antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "--jobs", "1", "-o", "r.parquet"])
        .env("ANTISLIP_PROGRESS_INTERVAL_S", "0.5")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("sweeping: "))
        .collect();
    assert!(!lines.is_empty(), "no progress line: {stderr}");
    for l in &lines {
        assert!(l.contains(" of 10 runs after "), "{l}");
    }
}

/// A sweep of `points` grid points of scenario A (`scen.toml` in its
/// directory), each run 0.05 s: `points / 10` values of one gain × 10
/// seeds.
fn grid_text(points: u64) -> String {
    let gains: Vec<String> = (0..points / 10)
        .map(|i| format!("{}.0", 1000 + i))
        .collect();
    format!(
        "base = \"scen.toml\"\n[set]\n\"simulation.duration_s\" = 0.05\n[axes]\nseed = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]\n\"controller.stsmc.k1_sqrt_m_per_s\" = [{}]\n",
        gains.join(", ")
    )
}

/// Issue 26 item 3: validating a big grid (≈ 0.1 ms a point, a minute for
/// a million) shows its progress, in the runs' plain style when stderr is
/// not a terminal.
#[test]
fn a_big_grids_validation_shows_its_progress() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    write(d, "grid.toml", &grid_text(4000));
    let out = antislip()
        .current_dir(d)
        .args(["sweep", "grid.toml", "--only", "0", "--json"])
        .env("ANTISLIP_PROGRESS_INTERVAL_S", "0.000001")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("validating: "))
        .collect();
    // One every 1024 points (antislip_sweep::sweep::VALIDATION_PROGRESS_STEP).
    assert_eq!(
        lines.len(),
        3,
        "a line at 1024, 2048, 3072 of 4000 points: {stderr}"
    );
    for (l, done) in lines.iter().zip([1024, 2048, 3072]) {
        assert!(
            l.starts_with(&format!("validating: {done} of 4000 grid points after ")),
            "{l}"
        );
    }
    // A small grid says nothing.
    write(d, "small.toml", &grid_text(1000));
    let out = antislip()
        .current_dir(d)
        .args(["sweep", "small.toml", "--only", "0", "--json"])
        .env("ANTISLIP_PROGRESS_INTERVAL_S", "0.000001")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(
        !String::from_utf8_lossy(&out.stderr).contains("validating"),
        "{out:?}"
    );
}

/// `sweep --only N` writes `-o` (when absent), `--csv` and `--log`: none
/// may be an input, and each is locked against a second writer.
#[test]
fn sweep_only_refuses_clobbering_and_a_second_writer() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    write(d, "sw.toml", &sweep_text(2, 0.05));
    for (flag, target) in [
        ("-o", "sw.toml"),
        ("--csv", "sw.toml"),
        ("--log", "sw.toml"),
        ("-o", "scen.toml"),
        ("--csv", "scen.toml"),
        ("--log", "scen.toml"),
    ] {
        assert_refused(
            d,
            &["sweep", "sw.toml", "--only", "1", flag, target],
            "destroy an input",
        );
    }
    for (flag, target) in [
        ("-o", "one.parquet"),
        ("--csv", "one.csv"),
        ("--log", "one.mcap"),
    ] {
        let lock = antislip_cli::safety::OutputLock::acquire(&d.join(target)).unwrap();
        antislip()
            .current_dir(d)
            .args(["sweep", "sw.toml", "--only", "1", flag, target])
            .assert()
            .code(2)
            .stderr(predicate::str::contains(format!(
                "process {}",
                std::process::id()
            )))
            .stderr(predicate::str::contains(
                "being written by another antislip",
            ));
        assert!(!d.join(target).exists(), "{flag} {target} was written");
        drop(lock);
        antislip()
            .current_dir(d)
            .args(["sweep", "sw.toml", "--only", "1", flag, target])
            .assert()
            .success();
        assert!(d.join(target).exists(), "{flag} {target}");
        assert!(
            !d.join(format!(".{target}.lock")).exists(),
            "the lock goes with its writer"
        );
    }
}

/// A sweep stops at its first failed checkpoint (a full disk): the runs
/// still to come could not be kept either. 2000 runs would take minutes
/// here; stopping at the first checkpoint (0.2 s in) takes seconds.
#[test]
fn a_sweep_stops_at_its_first_failed_checkpoint() {
    let Some(disk) = TinyDisk::mount() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    write(d, "sw.toml", &sweep_text(1000, 0.2));
    // Fill the disk: a checkpoint cannot be written.
    let filler = disk.path().join("filler");
    {
        use std::io::Write as _;
        let mut f = fs::File::create(&filler).unwrap();
        let block = vec![0_u8; 4096];
        while f.write_all(&block).and_then(|()| f.flush()).is_ok() {}
    }
    let output = disk.path().join("r.parquet");
    let started = Instant::now();
    let out = antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "--jobs", "2", "-o"])
        .arg(&output)
        .env("ANTISLIP_CHECKPOINT_INTERVAL_S", "0.2")
        .timeout(Duration::from_secs(600))
        .output()
        .unwrap();
    let took = started.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("no space left on the device"), "{stderr}");
    fs::remove_file(&filler).unwrap();
    assert!(
        entries(disk.path()).is_empty(),
        "left {:?}",
        entries(disk.path())
    );
    // The same sweep on a disk with room, for scale: its first 2 s.
    let (child, _) = signalled(
        d,
        &["sweep", "sw.toml", "--jobs", "2", "-o", "ok.parquet"],
        Duration::from_secs(2),
        "-INT",
    );
    let _ = child.wait_with_output().unwrap();
    let (done, _) = Table::load_parquet(&d.join("ok.parquet")).unwrap();
    let per_run = 2.0 / done.rows.len().max(1) as f64;
    assert!(
        took.as_secs_f64() < 0.25 * 2000.0 * per_run,
        "{took:?}: the whole sweep would take ≈ {} s: it did not stop at the first failed checkpoint",
        2000.0 * per_run
    );
}

/// `summarise --plot FILE`, an output too: never the table, locked against
/// a second writer, and the stale hidden files a killed writer left beside
/// it are removed (issue 26 item 9: every output a command writes, not
/// only the sweep's).
#[test]
fn summarise_plot_is_guarded_and_cleans_stale_part_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scenario_copy(d);
    write(d, "sw.toml", &sweep_text(1, 0.05));
    antislip()
        .current_dir(d)
        .args(["sweep", "sw.toml", "-o", "t.parquet"])
        .assert()
        .success();
    assert_refused(
        d,
        &["summarise", "t.parquet", "--plot", "t.parquet"],
        "destroy an input",
    );
    let lock = antislip_cli::safety::OutputLock::acquire(&d.join("d.png")).unwrap();
    antislip()
        .current_dir(d)
        .args(["summarise", "t.parquet", "--plot", "d.png"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(format!(
            "process {}",
            std::process::id()
        )));
    assert!(!d.join("d.png").exists());
    drop(lock);
    let stale = d.join(".d.png.4242.part");
    fs::write(&stale, "left by a killed writer").unwrap();
    let other = d.join(".e.png.4242.part");
    fs::write(&other, "another output's").unwrap();
    antislip()
        .current_dir(d)
        .args(["summarise", "t.parquet", "--plot", "d.png"])
        .assert()
        .success();
    assert!(d.join("d.png").exists());
    assert!(!stale.exists(), "the stale hidden file of d.png is removed");
    assert!(other.exists(), "another output's hidden file is left alone");
    assert!(!d.join(".d.png.lock").exists());
}

/// `plot` handles SIGTERM as every command does (exit 143, after removing
/// its hidden files); before, it died by the signal with nothing cleaned.
/// The signal is sent once the first figure is written, while the next is
/// drawn.
#[test]
fn a_signal_during_plot_exits_with_its_code_and_leaves_no_hidden_file() {
    use std::io::BufRead as _;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let car =
        crate::common::manifest_dir().join("../../scenarios/metro-4-low-adhesion-kalman.toml");
    antislip()
        .current_dir(d)
        .arg("run")
        .arg(&car)
        .args(["--set", "simulation.duration_s=12", "-o", "car.mcap"])
        .assert()
        .success();
    let bin = assert_cmd::cargo::cargo_bin("antislip");
    let mut child = std::process::Command::new(bin)
        .current_dir(d)
        .args(["plot", "car.mcap", "car.mcap", "car.mcap", "-o", "figs"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    // Kept open to the end: a closed pipe would stop plot by itself.
    let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    stdout.read_line(&mut first).unwrap();
    assert!(first.trim_end().ends_with(".png"), "{first}");
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    drop(stdout);
    assert_eq!(
        out.status.code(),
        Some(143),
        "plot must handle SIGTERM: {:?}",
        out.status
    );
    let hidden: Vec<String> = entries(&d.join("figs"))
        .into_iter()
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "hidden files left: {hidden:?}");
}

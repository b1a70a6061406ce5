//! `antislip sweep` and `antislip summarise` end to end: the binary, its
//! Parquet table read back (with the parquet crate's own reader for the
//! types), threads, `--only`, `--resume`, `--fail-fast`, Ctrl-C and atomic
//! output.

use std::fs;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use antislip_cli::results::Table;
use antislip_sweep::Cell;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use predicates::prelude::*;
use serde_json::Value;

use crate::common::{antislip, entries, paper_straight, write};

/// A short sweep: 2 laws × `replications`, noise on, a random gain.
fn short_sweep(replications: u32, duration_s: f64) -> String {
    format!(
        r#"seed = 5
base = "{}"
replications = {replications}

[set]
"simulation.duration_s" = {duration_s}
"sensors.speed_noise_m_s" = 0.01

[axes]
"controller.kind" = ["stsmc", "smc"]

[random."controller.stsmc.k1_sqrt_m_per_s"]
distribution = "uniform"
low = 1500.0
high = 2500.0
"#,
        paper_straight().display()
    )
}

fn load(path: &Path) -> Table {
    Table::load_parquet(path).expect("a readable table").0
}

/// Rows equal bit for bit (floats compared by their bits).
fn assert_same_rows(a: &[Vec<Option<Cell>>], b: &[Vec<Option<Cell>>]) {
    assert_eq!(a.len(), b.len());
    for (ra, rb) in a.iter().zip(b) {
        for (x, y) in ra.iter().zip(rb) {
            match (x, y) {
                (Some(Cell::Float(p)), Some(Cell::Float(q))) => {
                    assert_eq!(p.to_bits(), q.to_bits(), "{p} vs {q}")
                }
                _ => assert_eq!(x, y),
            }
        }
    }
}

fn get(table: &Table, row: usize, name: &str) -> Option<Cell> {
    let j = table.column(name).expect("the column");
    table.rows[row][j].clone()
}

#[test]
fn a_sweep_writes_a_typed_parquet_table_and_csv() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(3, 0.05));
    let out = dir.path().join("r.parquet");
    let csv = dir.path().join("r.csv");
    antislip()
        .arg("sweep")
        .arg(&file)
        .arg("-o")
        .arg(&out)
        .arg("--csv")
        .arg(&csv)
        .arg("--jobs")
        .arg("2")
        .assert()
        .success()
        .stdout(predicate::str::contains("6 of 6 runs"));
    assert_eq!(entries(dir.path()), ["r.csv", "r.parquet", "s.toml"]);
    // The parquet crate's own reader: the columns' physical types.
    let reader = ParquetRecordBatchReaderBuilder::try_new(fs::File::open(&out).unwrap()).unwrap();
    let schema = reader.schema().clone();
    let ty = |name: &str| {
        schema
            .field_with_name(name)
            .unwrap()
            .data_type()
            .to_string()
    };
    assert_eq!(ty("index"), "Int64");
    assert_eq!(ty("seed"), "Int64");
    assert_eq!(ty("controller.kind"), "Utf8");
    assert_eq!(ty("controller.stsmc.k1_sqrt_m_per_s"), "Float64");
    assert_eq!(ty("status"), "Utf8");
    assert_eq!(ty("adhesion_utilisation"), "Float64");
    assert_eq!(ty("torque_increment_sign_changes"), "Int64");
    assert_eq!(ty("axle1.adhesion_utilisation"), "Float64");
    let rows: usize = reader.build().unwrap().map(|b| b.unwrap().num_rows()).sum();
    assert_eq!(rows, 6);
    let table = load(&out);
    for r in 0..6 {
        assert_eq!(get(&table, r, "index"), Some(Cell::Int(r as i64)));
        assert_eq!(get(&table, r, "status"), Some(Cell::Text("ok".into())));
        assert_eq!(
            get(&table, r, "controller.kind"),
            Some(Cell::Text(["stsmc", "smc"][r % 2].into()))
        );
    }
    let text = fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 7);
    assert!(text.starts_with("index,replication,controller.kind,"));
}

#[test]
fn one_and_two_threads_give_the_same_rows_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(4, 0.05));
    let mut tables = Vec::new();
    for jobs in ["1", "2"] {
        let out = dir.path().join(format!("r{jobs}.parquet"));
        antislip()
            .args(["sweep", file.to_str().unwrap(), "-o"])
            .arg(&out)
            .args(["--jobs", jobs])
            .assert()
            .success();
        tables.push(load(&out));
    }
    assert_eq!(tables[0].rows.len(), 8);
    assert_same_rows(&tables[0].rows, &tables[1].rows);
    // Other seeds and gains: the replications' metrics differ.
    let metrics = |r: usize| -> Vec<Option<Cell>> {
        let t = &tables[0];
        let from = t.column("duration_s").unwrap();
        t.rows[r][from..].to_vec()
    };
    assert_ne!(metrics(0), metrics(2));
}

#[test]
fn only_reruns_one_row_bit_identically() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(3, 0.05));
    let out = dir.path().join("r.parquet");
    antislip()
        .args(["sweep", file.to_str().unwrap(), "-o"])
        .arg(&out)
        .assert()
        .success();
    let full = load(&out);
    // Compared with the table: identical, exit 0.
    let assert = antislip()
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--only",
            "5",
            "--json",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success();
    let json: Value = serde_json::from_slice(&assert.get_output().stdout).unwrap();
    assert_eq!(json["identical"], Value::Bool(true), "{json}");
    assert_eq!(json["row"]["index"], 5);
    // Written alone, and checked here cell by cell.
    let one = dir.path().join("one.parquet");
    antislip()
        .args(["sweep", file.to_str().unwrap(), "--only", "5", "-o"])
        .arg(&one)
        .assert()
        .success()
        .stdout(predicate::str::contains("adhesion_utilisation"));
    let one = load(&one);
    assert_eq!(one.rows.len(), 1);
    assert_same_rows(&one.rows, &full.rows[5..6]);
    // A tampered table is caught.
    let mut tampered = full.clone();
    let j = tampered.column("adhesion_utilisation").unwrap();
    if let Some(Cell::Float(x)) = &mut tampered.rows[5][j] {
        *x = f64::from_bits(x.to_bits() + 1);
    }
    let bad = dir.path().join("bad.parquet");
    tampered.save_parquet(&bad, &[]).unwrap();
    antislip()
        .args(["sweep", file.to_str().unwrap(), "--only", "5", "-o"])
        .arg(&bad)
        .assert()
        .code(1)
        .stdout(predicate::str::contains("differs"));
    antislip()
        .args(["sweep", file.to_str().unwrap(), "--only", "6"])
        .assert()
        .code(1)
        .stderr(predicate::str::contains("out of range"));
}

#[test]
fn resume_skips_the_rows_done_and_refuses_another_sweeps_table() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(2, 0.05));
    let out = dir.path().join("r.parquet");
    antislip()
        .args(["sweep", file.to_str().unwrap(), "-o"])
        .arg(&out)
        .assert()
        .success();
    let first = load(&out);
    assert_eq!(first.rows.len(), 4);
    // Twice the replications: the first four rows keep their indices.
    fs::write(&file, short_sweep(4, 0.05)).unwrap();
    let assert = antislip()
        .args(["sweep", file.to_str().unwrap(), "--resume", "--json", "-o"])
        .arg(&out)
        .assert()
        .success();
    let json: Value = serde_json::from_slice(&assert.get_output().stdout).unwrap();
    assert_eq!(
        (json["new"].as_u64(), json["resumed"].as_u64()),
        (Some(4), Some(4))
    );
    let second = load(&out);
    assert_eq!(second.rows.len(), 8);
    assert_same_rows(&second.rows[..4], &first.rows);
    // Nothing left to do.
    let assert = antislip()
        .args(["sweep", file.to_str().unwrap(), "--resume", "--json", "-o"])
        .arg(&out)
        .assert()
        .success();
    let json: Value = serde_json::from_slice(&assert.get_output().stdout).unwrap();
    assert_eq!(json["new"].as_u64(), Some(0));
    // Another sweep (other random bounds): refused, the table untouched.
    fs::write(
        &file,
        short_sweep(4, 0.05).replace("low = 1500.0", "low = 1600.0"),
    )
    .unwrap();
    antislip()
        .args(["sweep", file.to_str().unwrap(), "--resume", "-o"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot resume"))
        .stderr(predicate::str::contains("low = 1600.0"));
    assert_same_rows(&load(&out).rows, &second.rows);
}

#[test]
fn a_bad_axis_value_is_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let text = short_sweep(2, 0.05).replace("[\"stsmc\", \"smc\"]", "[\"stsmc\", \"smcx\"]");
    let file = write(dir.path(), "s.toml", &text);
    let out = dir.path().join("r.parquet");
    antislip()
        .args(["sweep", file.to_str().unwrap(), "-o"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(format!(
            "{}:10:31",
            file.display()
        )))
        .stderr(predicate::str::contains("axes.\"controller.kind\"[1]"))
        .stderr(predicate::str::contains("smcx"));
    assert_eq!(entries(dir.path()), ["s.toml"]);
}

/// Masses drawn on both sides of zero: the negative ones are failed rows.
fn failing_sweep() -> String {
    format!(
        r#"base = "{}"
replications = 12
[set]
"simulation.duration_s" = 0.05
[random."wheelset.mass_kg"]
distribution = "uniform"
low = -8000.0
high = 8000.0
"#,
        paper_straight().display()
    )
}

#[test]
fn a_failing_variant_is_a_row_and_fail_fast_exits_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &failing_sweep());
    let out = dir.path().join("r.parquet");
    antislip()
        .args(["sweep", file.to_str().unwrap(), "-o"])
        .arg(&out)
        .assert()
        .success();
    let table = load(&out);
    assert_eq!(table.rows.len(), 12);
    let mut failed = 0;
    for r in 0..12 {
        let Some(Cell::Float(mass)) = get(&table, r, "wheelset.mass_kg") else {
            panic!("a mass")
        };
        let Some(Cell::Text(status)) = get(&table, r, "status") else {
            panic!("a status")
        };
        if mass > 0.0 {
            assert_eq!(status, "ok");
        } else {
            failed += 1;
            assert!(status.contains("wheelset.mass_kg"), "{status}");
            assert_eq!(get(&table, r, "adhesion_utilisation"), None);
        }
    }
    assert!(failed > 0 && failed < 12, "{failed}");
    let out2 = dir.path().join("ff.parquet");
    antislip()
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--fail-fast",
            "--jobs",
            "1",
            "-o",
        ])
        .arg(&out2)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("failed (--fail-fast)"));
    // The rows done are written, whole, up to the first failure.
    let ff = load(&out2);
    let first_failed = (0..12)
        .find(|&r| get(&table, r, "status") != Some(Cell::Text("ok".into())))
        .unwrap();
    assert_eq!(ff.rows.len(), first_failed + 1);
    assert_same_rows(&ff.rows, &table.rows[..=first_failed]);
}

#[test]
fn the_output_is_complete_or_absent() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(1, 0.05));
    // A missing directory: refused before running.
    antislip()
        .args(["sweep", file.to_str().unwrap(), "-o"])
        .arg(dir.path().join("missing/r.parquet"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("does not exist"));
    // A directory in the way: refused, nothing left beside it.
    let taken = dir.path().join("taken.parquet");
    fs::create_dir(&taken).unwrap();
    antislip()
        .args(["sweep", file.to_str().unwrap(), "-o"])
        .arg(&taken)
        .assert()
        .code(2);
    assert_eq!(entries(dir.path()), ["s.toml", "taken.parquet"]);
    assert!(entries(&taken).is_empty());
}

#[test]
fn ctrl_c_keeps_the_rows_done_and_resume_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(40, 0.3));
    let out = dir.path().join("r.parquet");
    let bin = assert_cmd::cargo::cargo_bin("antislip");
    let mut child = std::process::Command::new(&bin)
        .args(["sweep", file.to_str().unwrap(), "--jobs", "2", "-o"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let killed = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let started = Instant::now();
    let status = child.wait().unwrap();
    assert!(started.elapsed() < Duration::from_secs(60));
    let table = load(&out);
    let done = table.rows.len();
    if status.code() == Some(130) {
        assert!(done < 80, "interrupted, yet {done} rows");
    } else {
        // The machine was fast enough to finish first.
        assert_eq!(status.code(), Some(0));
        assert_eq!(done, 80);
    }
    assert_eq!(
        entries(dir.path()),
        ["r.parquet", "s.toml"],
        "no temporary file left"
    );
    let assert = antislip()
        .args(["sweep", file.to_str().unwrap(), "--resume", "--json", "-o"])
        .arg(&out)
        .assert()
        .success();
    let json: Value = serde_json::from_slice(&assert.get_output().stdout).unwrap();
    assert_eq!(json["new"].as_u64(), Some(80 - done as u64));
    assert_eq!(load(&out).rows.len(), 80);
}

#[test]
fn summarise_prints_groups_counts_and_quantiles() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(3, 0.05));
    let out = dir.path().join("r.parquet");
    antislip()
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--summary",
            "--by",
            "controller.kind",
            "-o",
        ])
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("median"))
        .stdout(predicate::str::contains("stsmc"));
    let assert = antislip()
        .args(["summarise"])
        .arg(&out)
        .args([
            "--by",
            "controller.kind",
            "--metrics",
            "adhesion_utilisation,max_slip_m_s",
            "--json",
        ])
        .assert()
        .success();
    let groups: Value = serde_json::from_slice(&assert.get_output().stdout).unwrap();
    let groups = groups.as_array().unwrap();
    assert_eq!(groups.len(), 2);
    let table = load(&out);
    for g in groups {
        assert_eq!(g["runs"], 3);
        assert_eq!(g["failed"], 0);
        let kind = g["key"][0][1].as_str().unwrap();
        // The median of three is the middle value, checked from the table.
        let mut values: Vec<f64> = (0..6)
            .filter(|&r| get(&table, r, "controller.kind") == Some(Cell::Text(kind.into())))
            .filter_map(|r| get(&table, r, "adhesion_utilisation").and_then(|c| c.as_f64()))
            .collect();
        values.sort_by(f64::total_cmp);
        assert_eq!(g["quantiles"][0]["median"].as_f64(), Some(values[1]));
        assert_eq!(g["quantiles"][0]["min"].as_f64(), Some(values[0]));
        assert_eq!(g["quantiles"][1]["metric"], "max_slip_m_s");
    }
    antislip()
        .args(["summarise"])
        .arg(&out)
        .args(["--by", "law"])
        .assert()
        .code(1)
        .stderr(predicate::str::contains("no column `law`"));
}

#[test]
fn summarise_plots_each_metrics_distribution_per_group() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(2, 0.05));
    let out = dir.path().join("r.parquet");
    antislip()
        .args(["sweep", file.to_str().unwrap(), "-o"])
        .arg(&out)
        .assert()
        .success();
    let svg = dir.path().join("u.svg");
    antislip()
        .arg("summarise")
        .arg(&out)
        .args([
            "--by",
            "controller.kind",
            "--metrics",
            "adhesion_utilisation,max_slip_m_s",
            "--plot",
        ])
        .arg(&svg)
        .assert()
        .success()
        .stdout(predicate::str::contains("median"));
    let text = fs::read_to_string(&svg).unwrap();
    // one legend entry per group and panel, each counting the group's runs
    assert_eq!(
        text.matches("controller.kind=stsmc (n = 2)").count(),
        2,
        "{text}"
    );
    assert_eq!(text.matches("controller.kind=smc (n = 2)").count(), 2);
    assert!(text.contains("max_slip_m_s: distribution over the runs"));
    let png = dir.path().join("u.png");
    antislip()
        .arg("summarise")
        .arg(&out)
        .arg("--plot")
        .arg(&png)
        .assert()
        .success();
    assert_eq!(&fs::read(&png).unwrap()[..4], b"\x89PNG");
    // an unknown format: an error, and no file
    let bad = dir.path().join("u.jpg");
    antislip()
        .arg("summarise")
        .arg(&out)
        .arg("--plot")
        .arg(&bad)
        .assert()
        .code(1)
        .stderr(predicate::str::contains(".png or .svg"));
    assert!(!bad.exists());
    assert_eq!(entries(dir.path()).len(), 4, "{:?}", entries(dir.path()));
}

#[test]
fn sweep_plot_draws_the_same_figure_as_summarise_and_unread_options_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(2, 0.05));
    let out = dir.path().join("r.parquet");
    let swept = dir.path().join("sweep.svg");
    antislip()
        .args(["sweep", file.to_str().unwrap(), "-o"])
        .arg(&out)
        .args(["--by", "controller.kind", "--plot"])
        .arg(&swept)
        .assert()
        .success()
        // --plot alone draws; the summary prints only with --summary.
        .stdout(predicate::str::contains("median").not());
    let summarised = dir.path().join("summarise.svg");
    antislip()
        .arg("summarise")
        .arg(&out)
        .args(["--by", "controller.kind", "--plot"])
        .arg(&summarised)
        .assert()
        .success();
    assert_eq!(fs::read(&swept).unwrap(), fs::read(&summarised).unwrap());
    // --by without --summary or --plot would do nothing: refused, nothing run.
    let other = dir.path().join("other.parquet");
    antislip()
        .args(["sweep", file.to_str().unwrap(), "-o"])
        .arg(&other)
        .args(["--by", "controller.kind"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "give --summary (print it) or --plot FILE",
        ));
    assert!(!other.exists());
    antislip()
        .args(["sweep", file.to_str().unwrap(), "--only", "0", "--summary"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--only re-runs one row"));
    // The figure may not replace an input.
    let before = fs::read(&file).unwrap();
    antislip()
        .args(["sweep", file.to_str().unwrap(), "-o"])
        .arg(&other)
        .arg("--plot")
        .arg(&file)
        .assert()
        .code(2);
    assert_eq!(
        fs::read(&file).unwrap(),
        before,
        "the sweep file is untouched"
    );
    assert!(!other.exists());
}

#[test]
fn sweep_set_and_replications_equal_the_file_that_says_them_and_resume_checks_them() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(2, 0.05));
    let said = write(dir.path(), "said.toml", &short_sweep(3, 0.03));
    let run = |file: &Path, name: &str, extra: &[&str]| {
        let out = dir.path().join(format!("{name}.parquet"));
        let csv = dir.path().join(format!("{name}.csv"));
        antislip()
            .arg("sweep")
            .arg(file)
            .arg("-o")
            .arg(&out)
            .arg("--csv")
            .arg(&csv)
            .args(extra)
            .assert()
            .success();
        (out, fs::read_to_string(&csv).unwrap())
    };
    let (_, from_file) = run(&said, "said", &[]);
    let (changed, from_options) = run(
        &file,
        "options",
        &["--replications", "3", "--set", "simulation.duration_s=0.03"],
    );
    assert_eq!(from_options, from_file, "the same 6 runs, the same rows");
    assert_eq!(load(&changed).rows.len(), 6);
    // --resume with other changes than the table's: refused, as a changed file is.
    antislip()
        .arg("sweep")
        .arg(&file)
        .arg("-o")
        .arg(&changed)
        .args([
            "--resume",
            "--replications",
            "3",
            "--set",
            "simulation.duration_s=0.04",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "\"simulation.duration_s\" = 0.03` → `\"simulation.duration_s\" = 0.04`",
        ));
    // A bad value names the option.
    antislip()
        .arg("sweep")
        .arg(&file)
        .arg("-o")
        .arg(dir.path().join("bad.parquet"))
        .args(["--set", "simulation.duration_s=-1"])
        .assert()
        .code(2)
        .stderr(
            predicate::str::contains("duration_s")
                .and(predicate::str::contains("--set simulation.duration_s=-1")),
        );
    assert!(!dir.path().join("bad.parquet").exists());
}

#[test]
fn sweep_only_writes_the_rows_full_log_and_it_is_the_rows_run() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "s.toml", &short_sweep(2, 0.05));
    let log = dir.path().join("row3.mcap");
    let out = antislip()
        .arg("sweep")
        .arg(&file)
        .args(["--only", "3", "--json", "--log"])
        .arg(&log)
        .assert()
        .success();
    let row: Value = serde_json::from_slice(&out.get_output().stdout).unwrap();
    // The log's metrics (its summary metadata, as `inspect --json` shows)
    // are the row's, bit for bit.
    let inspected = antislip()
        .args(["inspect", "--json"])
        .arg(&log)
        .assert()
        .success();
    let inspected: Value = serde_json::from_slice(&inspected.get_output().stdout).unwrap();
    let metrics: Value = serde_json::from_str(
        inspected["metadata"]["summary"]["metrics"]
            .as_str()
            .unwrap(),
    )
    .unwrap();
    for key in [
        "adhesion_utilisation",
        "max_slip_m_s",
        "rms_error_to_optimum_m_s",
        "distance_m",
    ] {
        let value = row["row"][key]
            .as_f64()
            .unwrap_or_else(|| panic!("the row's {key}: {row}"));
        assert_eq!(metrics[key].as_f64(), Some(value), "{key}");
    }
    assert_eq!(
        inspected["metadata"]["scenario"]["seed"].as_str(),
        Some(row["row"]["seed"].to_string().as_str()),
        "the row's seed"
    );
    // -o X.mcap is the table's option: refused with the right one named.
    antislip()
        .arg("sweep")
        .arg(&file)
        .args(["--only", "3", "-o"])
        .arg(dir.path().join("row.mcap"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--log"));
    // --log may not replace an input.
    let before = fs::read(&file).unwrap();
    antislip()
        .arg("sweep")
        .arg(&file)
        .args(["--only", "3", "--log"])
        .arg(&file)
        .assert()
        .code(2);
    assert_eq!(fs::read(&file).unwrap(), before);
}

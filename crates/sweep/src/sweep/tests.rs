use std::path::{Path, PathBuf};

use super::*;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn sweep(text: &str) -> Result<Sweep, SweepError> {
    Sweep::from_toml(text, "test.toml", &root())
}

const SHORT: &str = r#"
base = "scenarios/paper-straight.toml"
set = { "simulation.duration_s" = 0.05 }
"#;

#[test]
fn the_grid_is_the_product_in_key_order_last_fastest_replications_slowest() {
    let s = sweep(&format!(
        r#"{SHORT}
replications = 2
[axes]
"controller.kind" = ["stsmc", "smc", "rule-based"]
"track.surface[1].preset" = ["wet", "ice"]
[cases]
a-law = [{{ name = "x", set = {{ "controller.period_s" = 0.001 }} }}, {{ name = "y", set = {{ controller.period_s = 0.002 }} }}]
"#
    ))
    .expect("valid");
    assert_eq!(s.grid_len(), 12);
    assert_eq!(s.len(), 24);
    let names: Vec<&str> = s.axes().iter().map(|a| a.name.as_str()).collect();
    assert_eq!(
        names,
        ["a-law", "controller.kind", "track.surface[1].preset"]
    );
    let text = |c: &Cell| c.to_string();
    let mut seen = Vec::new();
    for i in 0..s.len() {
        let v = s.variant(i).expect("in range");
        assert_eq!(v.replication, i / 12);
        let p = i % 12;
        let expect = [
            ["x", "y"][(p / 6) as usize],
            ["stsmc", "smc", "rule-based"][((p / 2) % 3) as usize],
            ["wet", "ice"][(p % 2) as usize],
        ];
        let got: Vec<String> = v.values.iter().map(|(_, c)| text(c)).collect();
        assert_eq!(got, expect, "index {i}");
        let sc = v.scenario.expect("valid scenario");
        assert_eq!(sc.controller().kind.to_string(), expect[1]);
        seen.push((got, v.replication));
    }
    seen.sort();
    seen.dedup();
    assert_eq!(seen.len(), 24);
    assert!(s.variant(24).is_err());
    // Replications share seeds (common random numbers) and differ between.
    assert_eq!(
        s.variant(0).unwrap().seed,
        s.variant(11).unwrap().seed,
        "one replication, one seed"
    );
    assert_ne!(s.variant(0).unwrap().seed, s.variant(12).unwrap().seed);
}

#[test]
fn without_replications_the_base_seed_is_kept_and_seed_may_be_an_axis() {
    let s = sweep(&format!("{SHORT}\n[axes]\nseed = [3, 4]\n")).expect("valid");
    assert!(!s.derives_seeds());
    assert_eq!(s.variant(1).unwrap().seed, 4);
    let s = sweep(SHORT).expect("valid");
    assert_eq!(s.variant(0).unwrap().seed, 1, "paper-straight's own seed");
    let e = sweep(&format!(
        "{SHORT}\nreplications = 3\n[axes]\nseed = [3, 4]\n"
    ))
    .unwrap_err();
    assert!(e.message.contains("replications"), "{e}");
}

const RANDOM: &str = r#"
seed = 9
replications = 400
[random."sensors.speed_noise_m_s"]
distribution = "uniform"
low = 0.01
high = 0.02
[random."controller.stsmc.k1_sqrt_m_per_s"]
distribution = "normal"
mean = 100.0
std = 5.0
[random."estimator.rls.forgetting"]
distribution = "log-uniform"
low = 0.95
high = 0.999
[random."track.surface[1].preset"]
distribution = "choice"
values = ["wet", "ice", "dry"]
"#;

#[test]
fn random_draws_come_from_seed_and_index_alone_and_stay_in_range() {
    let s = sweep(&format!("{SHORT}{RANDOM}")).expect("valid");
    let col = |v: &Variant, k: &str| v.values.iter().find(|(n, _)| n == k).unwrap().1.clone();
    let mut sum = 0.0;
    let mut sq = 0.0;
    let mut choices = [0u32; 3];
    for i in 0..s.len() {
        let v = s.variant(i).unwrap();
        let Cell::Float(u) = col(&v, "sensors.speed_noise_m_s") else {
            panic!()
        };
        assert!((0.01..0.02).contains(&u), "{u}");
        let Cell::Float(l) = col(&v, "estimator.rls.forgetting") else {
            panic!()
        };
        assert!((0.95..=0.999).contains(&l), "{l}");
        let Cell::Float(n) = col(&v, "controller.stsmc.k1_sqrt_m_per_s") else {
            panic!()
        };
        sum += n;
        sq += n * n;
        let Cell::Text(c) = col(&v, "track.surface[1].preset") else {
            panic!()
        };
        choices[["wet", "ice", "dry"].iter().position(|x| *x == c).unwrap()] += 1;
        // The scenario holds the drawn values.
        let sc = v.scenario.as_ref().expect("valid");
        assert_eq!(sc.settings().sensors.speed_noise_m_s, u);
    }
    let n = s.len() as f64;
    let mean = sum / n;
    let std = (sq / n - mean * mean).sqrt();
    // 400 draws: the mean within 4 standard errors, std within 15 %.
    assert!((mean - 100.0).abs() < 4.0 * 5.0 / n.sqrt(), "{mean}");
    assert!((std - 5.0).abs() < 0.75, "{std}");
    assert!(choices.iter().all(|&c| c > 100), "{choices:?}");
    // Reproducible: a second sweep from the same text, asked in reverse.
    let again = sweep(&format!("{SHORT}{RANDOM}")).expect("valid");
    for i in (0..s.len()).rev().step_by(37) {
        assert_eq!(
            s.variant(i).unwrap().values,
            again.variant(i).unwrap().values
        );
    }
    // A variable's draws do not depend on the other variables: drop three.
    let one = sweep(&format!(
        "{SHORT}seed = 9\nreplications = 400\n[random.\"estimator.rls.forgetting\"]\ndistribution = \"log-uniform\"\nlow = 0.95\nhigh = 0.999\n"
    ))
    .expect("valid");
    for i in [0, 1, 250, 399] {
        assert_eq!(
            col(&one.variant(i).unwrap(), "estimator.rls.forgetting"),
            col(&s.variant(i).unwrap(), "estimator.rls.forgetting")
        );
    }
    // Another sweep seed gives other draws.
    let other = sweep(&format!(
        "{SHORT}{}",
        RANDOM.replace("seed = 9", "seed = 10")
    ))
    .unwrap();
    assert_ne!(
        other.variant(0).unwrap().values,
        s.variant(0).unwrap().values
    );
}

#[test]
fn a_bad_axis_value_is_refused_naming_file_line_and_key() {
    let text = format!(
        "{SHORT}\n[axes]\n\"controller.kind\" = [\"stsmc\", \"smcx\"]\n\"wheelset.mass_kg\" = [8000.0, -1.0]\n"
    );
    let e = sweep(&text).unwrap_err();
    assert_eq!(e.file, "test.toml");
    assert_eq!(e.key, "axes.\"controller.kind\"[1]", "{e}");
    assert_eq!(e.location, Some((6, 31)), "{e}");
    assert!(e.message.contains("smcx"), "{e}");
    let text = format!("{SHORT}\n[axes]\n\"wheelset.mass_kg\" = [8000.0, -1.0]\n");
    let e = sweep(&text).unwrap_err();
    assert_eq!(e.key, "axes.\"wheelset.mass_kg\"[1]", "{e}");
    assert_eq!(e.location.map(|l| l.0), Some(6));
    assert!(e.message.contains("wheelset.mass_kg"), "{e}");
    assert!(e.to_string().starts_with("test.toml:6:"), "{e}");
    // Bare dotted keys are the same key.
    let e = sweep(&format!("{SHORT}\n[axes]\nwheelset.mass_kg = [-1.0]\n")).unwrap_err();
    assert_eq!(e.key, "axes.wheelset.mass_kg[0]", "{e}");
}

#[test]
fn file_errors_name_the_key_and_what_to_write() {
    for (extra, key, words) in [
        ("bogus = 1\n", "bogus", "unknown key"),
        (
            "[axes]\n\"controller.kind\" = \"smc\"\n",
            "axes.\"controller.kind\"",
            "list",
        ),
        (
            "[axes]\n\"controller.kind\" = [\"smc\", 1]\n",
            "axes.\"controller.kind\"[1]",
            "one type",
        ),
        ("replications = 0\n", "replications", ">= 1"),
        ("streams = [\"plants\"]\n", "streams[0]", "vehicle"),
        (
            "[random.\"a.b\"]\ndistribution = \"uniform\"\nlow = 2.0\nhigh = 1.0\n",
            "random.\"a.b\"",
            "< `high`",
        ),
        (
            "[random.\"a.b\"]\ndistribution = \"gauss\"\n",
            "random.\"a.b\".distribution",
            "normal",
        ),
        ("[cases]\nlaw = [{ set = {} }]\n", "cases.law[0]", "name"),
    ] {
        let e = sweep(&format!("{SHORT}{extra}")).unwrap_err();
        assert_eq!(e.key, key, "{extra}: {e}");
        assert!(e.message.contains(words), "{extra}: {e}");
        assert!(e.location.is_some(), "{extra}: {e}");
    }
    let e = sweep("replications = 2\n").unwrap_err();
    assert!(e.message.contains("base"), "{e}");
    let e = sweep(&format!(
        "{SHORT}[axes]\n\"track.surface\" = [[{{ start_s = 0.0, preset = \"dry\" }}]]\n\"track.surface[0].preset\" = [\"ice\"]\n"
    ))
    .unwrap_err();
    assert!(e.message.contains("same key"), "{e}");
}

#[test]
fn an_inline_base_points_into_the_sweep_file() {
    let e = sweep("[base]\nseed = 1\n[[base.track.surface]]\nstart_s = 0.0\npreset = \"sand\"\n")
        .unwrap_err();
    assert_eq!(e.location.map(|l| l.0), Some(5), "{e}");
    assert!(e.key.starts_with("base.track.surface[0]"), "{e}");
    let ok = sweep(
        "[base]\n[base.simulation]\nduration_s = 0.02\n[[base.track.surface]]\nstart_s = 0.0\npreset = \"ice\"\n",
    )
    .expect("valid");
    assert!(ok.run(0).unwrap().is_ok());
}

#[test]
fn a_draw_that_makes_the_scenario_invalid_is_a_failed_row() {
    let s = sweep(&format!(
        "{SHORT}replications = 40\n[random.\"wheelset.mass_kg\"]\ndistribution = \"uniform\"\nlow = -8000.0\nhigh = 8000.0\n"
    ))
    .expect("the sweep itself is valid");
    let rows: Vec<Row> = (0..s.len()).map(|i| s.run(i).unwrap()).collect();
    let failed: Vec<&Row> = rows.iter().filter(|r| !r.is_ok()).collect();
    assert!(!failed.is_empty() && failed.len() < rows.len());
    for r in &rows {
        let Some(Cell::Float(m)) = r.cell("wheelset.mass_kg") else {
            panic!()
        };
        assert_eq!(r.is_ok(), m > 0.0, "mass {m}: {}", r.status());
        if !r.is_ok() {
            assert!(r.status().contains("wheelset.mass_kg"), "{}", r.status());
            assert!(r.metrics.is_empty());
            assert_eq!(r.cell("adhesion_utilisation"), None);
            assert_eq!(r.cell("stop_reason"), None);
        } else {
            assert_eq!(r.status(), "ok");
            assert!(matches!(
                r.cell("adhesion_utilisation"),
                Some(Cell::Float(_))
            ));
        }
    }
}

#[test]
fn rows_have_every_column_typed() {
    let s = sweep(&format!(
        "{SHORT}[axes]\n\"controller.kind\" = [\"stsmc\"]\n\"wheelset.mass_kg\" = [8000, 7000.5]\n"
    ))
    .unwrap();
    let row = s.run(1).unwrap();
    let cells = row.cells(s.columns());
    for (c, v) in s.columns().iter().zip(&cells) {
        match v {
            Some(v) => assert_eq!(v.column_type(), c.kind, "{}", c.name),
            None => assert!(c.nullable, "{} is null", c.name),
        }
    }
    assert_eq!(row.cell("wheelset.mass_kg"), Some(Cell::Float(7000.5)));
    assert_eq!(
        s.run(0).unwrap().cell("wheelset.mass_kg"),
        Some(Cell::Float(8000.0))
    );
    assert!(
        s.columns()
            .iter()
            .any(|c| c.name == "axle1.adhesion_utilisation")
    );
    assert!(!s.columns().iter().any(|c| c.name.starts_with("axle2.")));
    assert_eq!(
        row.cell("stop_reason"),
        Some(Cell::Text("time-limit".into()))
    );
}

#[test]
fn a_tables_run_columns_are_the_run_column_list_around_the_parameters() {
    let s = sweep(&format!(
        "{SHORT}replications = 2\n[axes]\n\"controller.kind\" = [\"stsmc\", \"smc\"]\n"
    ))
    .unwrap();
    let names: Vec<&str> = s.columns().iter().map(|c| c.name.as_str()).collect();
    // Independently written: what every sweep's Parquet table starts with.
    assert_eq!(
        names[..7],
        [
            "index",
            "replication",
            "controller.kind",
            "seed",
            "status",
            "stop_reason",
            "final_time_s"
        ]
    );
    let run: Vec<&Column> = s
        .columns()
        .iter()
        .filter(|c| c.role == ColumnRole::Run)
        .collect();
    assert_eq!(run.len(), RunColumn::ALL.len());
    for (c, r) in run.into_iter().zip(RunColumn::ALL) {
        assert_eq!(*c, r.column());
        assert_eq!(RunColumn::from_name(&c.name), Some(r));
    }
    // Every column not in the list is a parameter or a metric.
    for c in s.columns() {
        assert_eq!(
            RunColumn::from_name(&c.name).is_some(),
            c.role == ColumnRole::Run,
            "{}",
            c.name
        );
    }
    let row = s.run(3).unwrap();
    assert_eq!(row.run_cell(RunColumn::Index), Some(Cell::Int(3)));
    assert_eq!(row.run_cell(RunColumn::Replication), Some(Cell::Int(1)));
    assert_eq!(row.cell("status"), row.run_cell(RunColumn::Status));
    assert_eq!(row.cell("status"), Some(Cell::Text("ok".into())));
    // A named axis may not take a run column's name.
    for r in RunColumn::ALL {
        let err = sweep(&format!(
            "{SHORT}[cases]\n{} = [{{ name = \"a\", set = {{ \"seed\" = 1 }} }}]\n",
            r.name()
        ))
        .unwrap_err();
        assert!(
            err.message.contains("taken by a column"),
            "{}: {err}",
            r.name()
        );
    }
}

#[test]
fn a_run_is_the_same_bit_for_bit_whichever_thread_runs_it() {
    let s = sweep(
        "base = \"scenarios/paper-straight.toml\"\nreplications = 4\n[set]\nsimulation.duration_s = 0.05\n[set.sensors]\nspeed_noise_m_s = 0.01\n",
    )
    .unwrap();
    let here: Vec<Row> = (0..4).map(|i| s.run(i).unwrap()).collect();
    let there: Vec<Row> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..4)
            .rev()
            .map(|i| {
                scope.spawn({
                    let s = &s;
                    move || s.run(i).unwrap()
                })
            })
            .collect();
        let mut rows: Vec<Row> = handles.into_iter().map(|h| h.join().unwrap()).collect();
        rows.reverse();
        rows
    });
    for (a, b) in here.iter().zip(&there) {
        assert_eq!(a.index, b.index);
        for ((ka, va), (kb, vb)) in a.metrics.iter().zip(&b.metrics) {
            assert_eq!(ka, kb);
            match (va, vb) {
                (Some(Cell::Float(x)), Some(Cell::Float(y))) => {
                    assert_eq!(x.to_bits(), y.to_bits(), "{ka}")
                }
                _ => assert_eq!(va, vb),
            }
        }
    }
    // Noise on, different seeds: the replications differ.
    assert_ne!(here[0].metrics, here[1].metrics);
}

#[test]
fn streams_are_filtered() {
    let s = sweep(&format!("{SHORT}streams = [\"plant\", \"vehicle\"]\n")).unwrap();
    assert_eq!(
        s.streams(),
        [Stream::Vehicle, Stream::Axle(AxleStream::Plant)]
    );
    let mut memory = antislip_sim::MemoryRecorder::default();
    let row = s
        .variant(0)
        .unwrap()
        .run_with(&mut StreamFilter::new(&mut memory, s.streams()));
    assert!(row.is_ok());
    assert!(!memory.vehicle.is_empty());
    assert!(!memory.axles[0].plant.is_empty());
    assert!(memory.axles[0].controller.is_empty());
    assert!(memory.track.is_empty());
}

#[test]
fn the_shipped_monte_carlo_sweep_reads() {
    let s = Sweep::from_file(root().join("sweeps/monte-carlo-lock.toml")).expect("valid");
    assert_eq!((s.grid_len(), s.replications(), s.len()), (21, 200, 4200));
    let names: Vec<&str> = s.axes().iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["law", "track"]);
    let v = s.variant(2 * 21 + 4).unwrap();
    assert_eq!(v.replication, 2);
    assert_eq!(
        v.values,
        [
            ("law".to_owned(), Cell::Text("stsmc-implicit".into())),
            ("track".to_owned(), Cell::Text("ice".into()))
        ]
    );
    let sc = v.scenario.expect("valid");
    assert_eq!(sc.track().surfaces.len(), 1);
    assert_eq!(sc.settings().sensors.speed_noise_m_s, 0.01);
    assert_eq!(sc.controller().kind.to_string(), "stsmc");
}

#[test]
fn a_rows_stop_reason_is_spelt_as_the_stop_reason_names_itself() {
    for reason in antislip_sim::StopReason::ALL {
        assert_eq!(stop_reason_name(reason), reason.name(), "the sweep table");
    }
    // And a sweep row's cell, from a real run.
    let base = root().join("scenarios/paper-straight.toml");
    let text = format!(
        "base = {:?}\n[set]\n\"simulation.duration_s\" = 0.01\n",
        base.display().to_string()
    );
    let sweep = Sweep::from_toml(&text, "s.toml", Path::new(".")).expect("valid");
    let row = sweep.run(0).expect("runs");
    assert_eq!(
        row.cell("stop_reason"),
        Some(Cell::Text(
            antislip_sim::StopReason::TimeLimit.name().into()
        ))
    );
}

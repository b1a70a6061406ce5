use std::path::{Path, PathBuf};

use super::*;
use crate::sweep::Cell;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn programme(text: &str) -> Result<Programme, SweepError> {
    Programme::from_toml(text, "p.toml", &root(), &ProgrammeOptions::default())
}

fn with(text: &str, options: &ProgrammeOptions) -> Result<Programme, SweepError> {
    Programme::from_toml(text, "p.toml", &root(), options)
}

const HEAD: &str = r#"
seed = 5
seeds = 3
scenario = "scenarios/paper-straight.toml"
[criteria.slip]
metric = "max_slip_m_s"
max = 10.0
basis = "placeholder"
[set]
"simulation.duration_s" = 0.05
"#;

fn duration(t: &Test) -> f64 {
    t.sweep.base().settings().simulation.duration_s
}

#[test]
fn the_programmes_changes_apply_to_every_test_and_a_tests_own_replace_them() {
    let p = programme(&format!(
        r#"{HEAD}
[[tests]]
name = "a"
[[tests]]
name = "b"
[tests.set]
simulation.duration_s = 0.02
"controller.kind" = "smc"
"#
    ))
    .expect("valid");
    assert_eq!(p.tests().len(), 2);
    assert_eq!(duration(&p.tests()[0]), 0.05);
    assert_eq!(duration(&p.tests()[1]), 0.02);
    assert_eq!(
        p.tests()[0].sweep.base().controller().kind.to_string(),
        "stsmc"
    );
    assert_eq!(
        p.tests()[1].sweep.base().controller().kind.to_string(),
        "smc"
    );
    assert_eq!(p.seeds(), 3);
    assert_eq!(p.runs(), 6);
    // Row r of every test runs with the same seed (common random numbers),
    // and the seeds of the rows differ.
    let seeds = |t: &Test| -> Vec<u64> {
        (0..t.sweep.len())
            .map(|i| t.sweep.variant(i).expect("in range").seed)
            .collect()
    };
    assert_eq!(seeds(&p.tests()[0]), seeds(&p.tests()[1]));
    let s = seeds(&p.tests()[0]);
    assert!(s[0] != s[1] && s[1] != s[2]);
}

#[test]
fn a_key_set_whole_replaces_the_keys_inside_it() {
    let p = programme(&format!(
        r#"{HEAD}
"track.surface[1].preset" = "dry"
[[tests]]
name = "a"
[tests.set]
"track.surface" = [{{ start_s = 0.0, preset = "ice" }}]
"#
    ))
    .expect("valid");
    // The programme's `track.surface[1]` is gone with the array the test set.
    assert_eq!(p.tests()[0].sweep.base().track().surfaces.len(), 1);
    assert_eq!(p.tests()[0].sweep.base().track().surfaces[0].name, "ice");
}

#[test]
fn options_apply_last_and_set_the_seeds_of_every_test() {
    let text = format!(
        r#"{HEAD}
[[tests]]
name = "a"
seeds = 7
[tests.set]
"controller.kind" = "smc"
[[tests]]
name = "b"
"#
    );
    let p = programme(&text).expect("valid");
    assert_eq!(
        p.tests().iter().map(|t| t.sweep.len()).collect::<Vec<_>>(),
        [7, 3]
    );
    let options = ProgrammeOptions {
        seeds: Some(2),
        set: vec![Override::from_cli("controller.kind=rule-based").expect("valid")],
    };
    let p = with(&text, &options).expect("valid");
    assert_eq!(
        p.tests().iter().map(|t| t.sweep.len()).collect::<Vec<_>>(),
        [2, 2]
    );
    for t in p.tests() {
        assert_eq!(t.sweep.base().controller().kind.to_string(), "rule-based");
    }
    // A bad value from the options names the option.
    let options = ProgrammeOptions {
        seeds: None,
        set: vec![Override::from_cli("simulation.duration_s=-1").expect("valid")],
    };
    let e = with(&text, &options).expect_err("invalid");
    assert!(
        e.to_string().contains("--set simulation.duration_s=-1"),
        "{e}"
    );
}

#[test]
fn axes_random_variables_and_cases_merge_and_make_the_grid() {
    let p = programme(&format!(
        r#"{HEAD}
[axes]
"controller.kind" = ["stsmc", "smc"]
[random."sensors.speed_noise_m_s"]
distribution = "uniform"
low = 0.0
high = 0.01
[[tests]]
name = "a"
[[tests]]
name = "b"
[tests.axes]
"controller.kind" = ["rule-based", "smc", "none"]
"#
    ))
    .expect("valid");
    let (a, b) = (&p.tests()[0], &p.tests()[1]);
    assert_eq!((a.sweep.grid_len(), a.sweep.len()), (2, 6));
    assert_eq!((b.sweep.grid_len(), b.sweep.len()), (3, 9));
    assert_eq!(b.sweep.random().len(), 1);
    let v = b.sweep.variant(4).expect("in range");
    assert_eq!(v.replication, 1);
    assert_eq!(
        v.values[0],
        ("controller.kind".into(), Cell::Text("smc".into()))
    );
}

#[test]
fn criteria_keep_the_files_order_and_tests_change_add_or_skip_them() {
    let p = programme(&format!(
        r#"{HEAD}
[criteria.lock]
metric = "wheel_lock_time_s"
max = 0.0
basis = "requirement"
[criteria.a-utilisation]
metric = "adhesion_utilisation"
min = 0.5
basis = "a source"
[[tests]]
name = "a"
[[tests]]
name = "b"
[tests.criteria.slip]
max = 2.0
basis = "another placeholder reason"
[tests.criteria.lock]
skip = "locks are the point of this test"
[tests.criteria.axle]
metric = "axle1.max_slip_m_s"
max = 3
basis = "placeholder"
"#
    ))
    .expect("valid");
    let names = |t: &Test| {
        t.criteria
            .iter()
            .map(|c| c.name.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(names(&p.tests()[0]), ["slip", "lock", "a-utilisation"]);
    assert_eq!(names(&p.tests()[1]), ["slip", "a-utilisation", "axle"]);
    let b = &p.tests()[1];
    assert_eq!(b.criteria[0].bound, Bound::AtMost(2.0));
    assert_eq!(
        b.criteria[0].basis,
        Basis::Source("another placeholder reason".into())
    );
    assert_eq!(b.criteria[1].bound, Bound::AtLeast(0.5));
    assert_eq!(b.criteria[2].bound, Bound::AtMost(3.0));
    assert!(b.criteria[2].basis.is_placeholder());
    assert_eq!(
        b.skipped,
        [(
            "lock".to_owned(),
            "locks are the point of this test".to_owned()
        )]
    );
    assert_eq!(p.tests()[0].criteria[0].basis, Basis::Placeholder);
}

/// The error's `file:line:column: key` and message.
fn error(text: &str) -> (Option<(usize, usize)>, String, String) {
    let e = programme(text).expect_err("invalid");
    (e.location, e.key, e.message)
}

#[test]
fn errors_name_the_line_and_the_key_of_the_programme() {
    let text = format!(
        r#"{HEAD}
[[tests]]
name = "a"
[[tests]]
name = "b"
[tests.set]
"controller.kind" = "fuzzy"
"#
    );
    let line = text
        .lines()
        .position(|l| l.contains("fuzzy"))
        .expect("there")
        + 1;
    let (location, key, message) = error(&text);
    assert_eq!(location, Some((line, 1)));
    assert_eq!(key, "tests[1].set.\"controller.kind\"");
    assert!(message.contains("controller.kind"), "{message}");

    let (location, key, message) = error(&format!("bogus = 1\n{HEAD}\n[[tests]]\nname = \"a\"\n"));
    assert_eq!(key, "bogus");
    assert_eq!(location, Some((1, 1)));
    assert!(message.contains("unknown key"), "{message}");

    // A programme-wide value is named where the programme gives it.
    let text = format!(
        "{}\n[[tests]]\nname = \"a\"\n",
        HEAD.replace("0.05", "-0.05")
    );
    let line = text
        .lines()
        .position(|l| l.contains("-0.05"))
        .expect("there")
        + 1;
    let (location, key, message) = error(&text);
    assert_eq!(location, Some((line, 1)));
    assert_eq!(key, "set.\"simulation.duration_s\"");
    assert!(message.contains("out of range"), "{message}");
}

#[test]
fn bad_criteria_are_refused_with_what_to_change() {
    let test = "\n[[tests]]\nname = \"a\"\n";
    let cases: &[(&str, &str, &str)] = &[
        (
            "metric = \"max_slip_m_s\"",
            "metric = \"max_slip\"",
            "not a metric",
        ),
        (
            "metric = \"max_slip_m_s\"",
            "metric = \"axle3.max_slip_m_s\"",
            "1 axle(s)",
        ),
        ("basis = \"placeholder\"", "", "needs `basis`"),
        ("basis = \"placeholder\"", "basis = \"\"", "not a basis"),
        ("max = 10.0", "", "needs a limit"),
        ("max = 10.0", "max = 10.0\nmin = 1.0", "not both"),
        ("max = 10.0", "max = nan", "finite"),
        ("max = 10.0", "max = \"ten\"", "finite"),
        ("max = 10.0", "max = 10.0\nlimit = 3", "unknown key"),
    ];
    for (from, to, expect) in cases {
        let (_, key, message) = error(&(HEAD.replace(from, to) + test));
        assert!(key.starts_with("criteria.slip"), "{key}");
        assert!(message.contains(expect), "{to}: {message}");
    }
    let (_, key, message) = error(&format!("{HEAD}{test}[tests.criteria.slip]\nmax = 1.0\n"));
    assert_eq!(key, "tests[0].criteria.slip");
    assert!(message.contains("basis"), "{message}");
    let (_, _, message) = error(&format!(
        "{HEAD}{test}[tests.criteria.nothing]\nskip = \"why\"\n"
    ));
    assert!(message.contains("no criterion `nothing`"), "{message}");
    let (_, _, message) = error(&format!(
        "{HEAD}{test}[tests.criteria.slip]\nskip = \"why\"\nmax = 1.0\n"
    ));
    assert!(message.contains("only `skip"), "{message}");
    let (_, _, message) = error(&HEAD.replace("basis = \"placeholder\"", "skip = \"x\""));
    assert!(message.contains("only a test skips"), "{message}");
}

#[test]
fn bad_tests_are_refused() {
    let (_, _, message) = error(HEAD);
    assert!(message.contains("no test"), "{message}");
    let (_, key, message) = error(&format!(
        "{HEAD}\n[[tests]]\nname = \"a\"\n[[tests]]\nname = \"a\"\n"
    ));
    assert_eq!(key, "tests[1].name");
    assert!(message.contains("two tests"), "{message}");
    let (_, _, message) = error(&format!("{HEAD}\n[[tests]]\nname = \"a b\"\n"));
    assert!(message.contains("not a test name"), "{message}");
    let (_, _, message) = error(&format!(
        "{}\n[[tests]]\nname = \"a\"\n",
        HEAD.replace("scenario = \"scenarios/paper-straight.toml\"", "")
    ));
    assert!(message.contains("no scenario"), "{message}");
    let (_, key, message) = error(&format!(
        "{HEAD}\n[[tests]]\nname = \"a\"\nscenario = \"scenarios/none.toml\"\n"
    ));
    assert_eq!(key, "tests[0].scenario");
    assert!(message.contains("invalid"), "{message}");
    let (_, key, _) = error(&HEAD.replace("seeds = 3", "seeds = 0"));
    assert_eq!(key, "seeds");
}

fn row(index: u64, value: Option<f64>) -> Row {
    Row {
        index,
        replication: index,
        values: Vec::new(),
        seed: 100 + index,
        error: None,
        stop_reason: None,
        final_time_s: Some(1.0),
        metrics: vec![("m".into(), value.map(Cell::Float))],
    }
}

fn criterion(bound: Bound) -> Criterion {
    Criterion {
        name: "c".into(),
        metric: "m".into(),
        bound,
        basis: Basis::Placeholder,
        description: String::new(),
    }
}

#[test]
fn the_worst_seed_decides_and_the_limit_itself_passes() {
    let rows = [row(0, Some(0.1)), row(1, Some(0.3)), row(2, Some(0.2))];
    let v = criterion(Bound::AtMost(0.3)).evaluate(&rows);
    assert!(v.passed);
    assert_eq!(v.worst_value().map(|w| w.index), Some(1));
    let v = criterion(Bound::AtMost(0.3f64.next_down())).evaluate(&rows);
    assert!(!v.passed);
    assert_eq!(v.failures().map(|f| f.index).collect::<Vec<_>>(), [1]);
    let v = criterion(Bound::AtLeast(0.1)).evaluate(&rows);
    assert!(v.passed);
    assert_eq!(v.worst_value().map(|w| w.index), Some(0));
    let v = criterion(Bound::AtLeast(0.1f64.next_up())).evaluate(&rows);
    assert!(!v.passed);
    // Ties: the first row.
    let tied = [row(0, Some(0.3)), row(1, Some(0.3))];
    assert_eq!(criterion(Bound::AtMost(1.0)).evaluate(&tied).worst, Some(0));
    let s = v.spread().expect("values");
    assert_eq!((s.count, s.min, s.median, s.max), (3, 0.1, 0.2, 0.3));
    assert!((s.mean - 0.2).abs() < 1e-15);
    assert!((s.std - 0.1).abs() < 1e-15);
}

#[test]
fn a_row_without_a_value_is_the_worst_and_fails() {
    let mut failed = row(2, Some(0.0));
    failed.error = Some("the run panicked: x".into());
    let nan = row(3, Some(f64::NAN));
    for (bad, why) in [
        (row(1, None), "no value"),
        (failed, "the run failed"),
        (nan, "is NaN"),
    ] {
        let index = bad.index;
        let rows = [row(0, Some(0.1)), bad, row(4, Some(0.9))];
        for bound in [Bound::AtMost(1.0), Bound::AtLeast(0.0)] {
            let v = criterion(bound).evaluate(&rows);
            assert!(!v.passed);
            let w = v.worst_value().expect("a worst row");
            assert_eq!(w.index, index);
            assert!(
                w.missing.as_deref().is_some_and(|m| m.contains(why)),
                "{w:?}"
            );
        }
    }
    assert!(!criterion(Bound::AtMost(1.0)).evaluate(&[]).passed);
}

#[test]
fn a_tests_worst_row_is_that_of_its_first_failed_criterion() {
    let p = programme(&format!(
        r#"{HEAD}
[criteria.second]
metric = "adhesion_utilisation"
min = 0.5
basis = "x"
[[tests]]
name = "a"
"#
    ))
    .expect("valid");
    let t = &p.tests()[0];
    let mut rows: Vec<Row> = (0..3)
        .map(|i| {
            let mut r = row(i, None);
            r.metrics = vec![
                (
                    "max_slip_m_s".into(),
                    Some(Cell::Float([1.0, 3.0, 2.0][i as usize])),
                ),
                (
                    "adhesion_utilisation".into(),
                    Some(Cell::Float([0.9, 0.8, 0.7][i as usize])),
                ),
            ];
            r
        })
        .collect();
    let v = t.evaluate(&rows);
    assert!(v.passed);
    assert_eq!(v.worst_index, Some(1));
    rows[2].metrics[1].1 = Some(Cell::Float(0.4));
    let v = t.evaluate(&rows);
    assert!(!v.passed);
    assert_eq!(v.worst_index, Some(2));
}

#[test]
fn the_default_programme_is_valid_and_says_which_limits_are_placeholders() {
    let p = Programme::from_file(
        root().join("suites/en15595-style.toml"),
        &ProgrammeOptions::default(),
    )
    .expect("valid");
    let names: Vec<&str> = p.tests().iter().map(|t| t.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "low-adhesion",
            "extremely-low-adhesion",
            "sudden-change",
            "tacho-dropout",
            "wheel-radius-error"
        ]
    );
    for t in p.tests() {
        assert_eq!(t.sweep.base().vehicle().axles(), 4, "{}", t.name);
        for c in &t.criteria {
            // A limit is a placeholder or names its basis; none that is a
            // placeholder pretends otherwise.
            match &c.basis {
                Basis::Placeholder => {}
                Basis::Source(s) => {
                    assert!(
                        s.contains("requirement") || s.contains("unchecked"),
                        "{}: {s}",
                        c.name
                    );
                }
            }
        }
    }
    assert!(
        p.test("sudden-change")
            .is_some_and(|t| t.skipped.len() == 1)
    );
    assert_eq!(
        p.test("wheel-radius-error").map(|t| t.sweep.grid_len()),
        Some(2)
    );
}

//! Scenario files that parse but make no sense, or do not parse, give an
//! error naming the file, the line and the field, and what to change.

use antislip_sim::Scenario;

const GOOD: &str = r#"
name = "t"
[simulation]
dt_s = 1e-4
duration_s = 1.0
[[track.surface]]
start_s = 0.0
preset = "dry"
[controller]
period = 0.001
"#;

fn error(text: &str) -> String {
    Scenario::from_toml(text, "bad.toml")
        .expect_err("must be refused")
        .to_string()
}

#[test]
fn the_good_file_is_accepted() {
    Scenario::from_toml(GOOD, "good.toml").unwrap();
}

#[test]
fn unknown_fields_name_the_line_and_the_field() {
    let text = GOOD.replace("dt_s = 1e-4", "dt_s = 1e-4\ndt = 1e-3");
    let e = error(&text);
    assert!(e.starts_with("bad.toml:5:"), "{e}");
    assert!(e.contains("simulation"), "{e}");
    assert!(e.contains("unknown field `dt`"), "{e}");
}

#[test]
fn wrong_types_name_the_field() {
    let e = error(&GOOD.replace("duration_s = 1.0", "duration_s = \"long\""));
    assert!(e.contains("bad.toml:5:"), "{e}");
    assert!(e.contains("simulation.duration_s"), "{e}");
}

#[test]
fn a_negative_mass_is_refused_with_its_range() {
    let e = error(&format!("{GOOD}\n[wheelset]\nmass_kg = -8000.0\n"));
    assert!(e.contains("wheelset.mass_kg"), "{e}");
    assert!(e.contains("> 0"), "{e}");
    assert!(e.contains("bad.toml:13:"), "{e}");
}

#[test]
fn a_control_period_not_a_multiple_of_dt_is_refused() {
    let e = error(&GOOD.replace("period = 0.001", "period = 0.00125"));
    assert!(e.contains("controller.period"), "{e}");
    assert!(e.contains("whole multiple"), "{e}");
    assert!(e.contains("bad.toml:10:"), "{e}");
}

#[test]
fn an_estimation_period_shorter_than_the_control_period_is_refused() {
    let e = error(&format!("{GOOD}\n[estimator]\nperiod = 0.0005\n"));
    assert!(e.contains("estimator.period"), "{e}");
    assert!(e.contains("shorter than the control period"), "{e}");
}

#[test]
fn a_curve_radius_of_zero_is_refused() {
    let e = error(&format!(
        "{GOOD}\n[[track.curve]]\nstart_s = 1.0\nradius_m = 0.0\nlength_m = 100.0\n"
    ));
    assert!(e.contains("track.curve[0].radius_m"), "{e}");
    assert!(e.contains("> 0"), "{e}");
}

#[test]
fn overlapping_segments_are_refused() {
    let e = error(&format!(
        "{GOOD}\n[[track.surface]]\nstart_s = 2.0\npreset = \"wet\"\n[[track.surface]]\nstart_s = 1.5\npreset = \"ice\"\n"
    ));
    assert!(e.contains("track.surface[2]"), "{e}");
    assert!(e.contains("overlap"), "{e}");
}

#[test]
fn an_unknown_preset_lists_the_known_ones() {
    let e = error(&GOOD.replace("preset = \"dry\"", "preset = \"snow\""));
    assert!(e.contains("track.surface[0].preset"), "{e}");
    assert!(e.contains("dry, wet, ice"), "{e}");
}

#[test]
fn invalid_curve_parameters_name_the_parameter() {
    let e = error(&GOOD.replace(
        "preset = \"dry\"",
        "double_exponential = { c1 = 1.0, c2 = 1.0, a = 1.2, b = 0.54 }",
    ));
    assert!(e.contains("double_exponential"), "{e}");
    assert!(e.contains("a < b"), "{e}");
}

#[test]
fn syntax_errors_and_empty_files_are_reported() {
    assert!(error("[simulation\n").contains("bad.toml:1:"));
    assert!(error("").contains("empty"));
    assert!(
        error("   \n# only a comment\n").contains("empty")
            || error("   \n# only a comment\n").contains("surface")
    );
}

#[test]
fn overrides_apply_and_bad_overrides_are_named() {
    let overrides = vec![("controller.kind".to_owned(), "smc".to_owned())];
    let s = Scenario::from_toml_with_overrides(GOOD, "good.toml", &overrides).unwrap();
    assert_eq!(format!("{:?}", s.raw.controller.kind), "Smc");
    let bad = vec![("simulation.dt_s".to_owned(), "-1".to_owned())];
    let e = Scenario::from_toml_with_overrides(GOOD, "good.toml", &bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("simulation.dt_s"), "{e}");
}

#[test]
fn a_table_written_as_an_array_is_refused_even_when_its_values_fit() {
    // serde would read [1e-4, 2.0] as dt_s = 1e-4, duration_s = 2.
    let text = GOOD.replace(
        "[simulation]\ndt_s = 1e-4\nduration_s = 1.0",
        "simulation = [1e-4, 2.0]",
    );
    let e = error(&text);
    assert!(e.starts_with("bad.toml:3:"), "{e}");
    assert!(e.contains("`simulation` must be a table"), "{e}");
    assert!(e.contains("not an array"), "{e}");
    // Nested tables too.
    let e = error(&format!("{GOOD}\n[estimator]\nrls = \"bank\"\n"));
    assert!(e.contains("`estimator.rls` must be a table"), "{e}");
    assert!(e.contains("not a string"), "{e}");
}

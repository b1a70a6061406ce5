//! Scenario files that parse but make no sense, or do not parse, give an
//! error naming the file, the line and the field, and what to change.

use antislip_sim::{Override, Scenario};

const GOOD: &str = r#"
name = "t"
[simulation]
dt_s = 1e-4
duration_s = 1.0
[[track.surface]]
start_s = 0.0
preset = "dry"
[controller]
period_s = 0.001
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
    let e = error(&GOOD.replace("period_s = 0.001", "period_s = 0.00125"));
    assert!(e.contains("controller.period"), "{e}");
    assert!(e.contains("whole multiple"), "{e}");
    assert!(e.contains("bad.toml:10:"), "{e}");
}

#[test]
fn an_estimation_period_shorter_than_the_control_period_is_refused() {
    let e = error(&format!("{GOOD}\n[estimator]\nperiod_s = 0.0005\n"));
    assert!(e.contains("estimator.period_s"), "{e}");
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
        "double_exponential = { c1 = 1.0, c2 = 1.0, a_s_per_m = 1.2, b_s_per_m = 0.54 }",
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
    let set = |argument: &str| vec![Override::from_cli(argument).expect("KEY=VALUE")];
    let s =
        Scenario::from_toml_with_overrides(GOOD, "good.toml", &set("controller.kind=smc")).unwrap();
    assert_eq!(format!("{:?}", s.controller().kind), "Smc");
    let e = Scenario::from_toml_with_overrides(GOOD, "good.toml", &set("simulation.dt_s=-1"))
        .unwrap_err();
    // The error names the override, not a line of the file.
    assert_eq!(e.location, None);
    assert_eq!(e.via.as_deref(), Some("--set simulation.dt_s=-1"));
    assert_eq!(
        e.to_string(),
        "good.toml: --set simulation.dt_s=-1: field `simulation.dt_s`: -1 is out of range: it must be a finite number > 0"
    );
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

#[test]
fn an_old_key_name_is_refused_with_the_new_one() {
    let e = error(&GOOD.replace("period_s = 0.001", "period = 0.001"));
    assert!(
        e.starts_with("bad.toml:10:1: field `controller.period`"),
        "{e}"
    );
    assert!(e.contains("now `controller.period_s`"), "{e}");
    let e = error(&GOOD.replace(
        "preset = \"dry\"",
        "double_exponential = { c1 = 1.0, c2 = 1.0, a = 0.54, b_s_per_m = 1.2 }",
    ));
    assert!(e.contains("track.surface[0].double_exponential.a`"), "{e}");
    assert!(e.contains("a_s_per_m"), "{e}");
    let e = error(&format!(
        "{GOOD}\n[controller.rule_based]\nmin_speed = 1.0\n"
    ));
    assert!(e.contains("controller.low_speed.cut_out_speed_m_s"), "{e}");
}

#[test]
fn an_error_in_a_nested_table_points_at_its_key() {
    // The controller validates its own config; the error names the key's line.
    let text = format!("{GOOD}[controller.stsmc]\nk1_sqrt_m_per_s = 10.0\nk2_m_s3 = -1.0\n");
    let e = error(&text);
    assert!(
        e.starts_with("bad.toml:13:1: field `controller.stsmc.k2_m_s3`"),
        "{e}"
    );
    assert!(e.contains(">= 0"), "{e}");
}

#[test]
fn an_override_error_names_the_override_never_a_line_of_the_file() {
    let e = Scenario::from_toml_with_overrides(
        GOOD,
        "good.toml",
        &[Override::from_cli("controller.kind=pid").expect("KEY=VALUE")],
    )
    .unwrap_err();
    assert_eq!(e.location, None, "{e}");
    let text = e.to_string();
    assert!(
        text.starts_with("good.toml: --set controller.kind=pid: field `controller.kind`"),
        "{text}"
    );
    assert!(text.contains("unknown variant `pid`"), "{text}");
    let e = Scenario::from_toml_with_overrides(
        GOOD,
        "good.toml",
        &[Override::from_cli("wheelset.mass_kg=-1").expect("KEY=VALUE")],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with(
            "good.toml: --set wheelset.mass_kg=-1: field `wheelset.mass_kg`: -1 is out of range"
        ),
        "{e}"
    );
    // A later error in the file itself still points at its line.
    let e = Scenario::from_toml_with_overrides(
        &GOOD.replace("duration_s = 1.0", "duration_s = -1.0"),
        "bad.toml",
        &[Override::from_cli("controller.kind=smc").expect("KEY=VALUE")],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.starts_with("bad.toml:5:1: field `simulation.duration_s`"),
        "{e}"
    );
}

#[test]
fn overrides_reach_into_arrays_of_tables() {
    let text = format!("{GOOD}[[track.surface]]\nstart_s = 0.5\npreset = \"wet\"\n");
    let s = Scenario::from_toml_with_overrides(
        &text,
        "t.toml",
        &[Override::from_cli("track.surface[1].preset=\"ice\"").expect("KEY=VALUE")],
    )
    .unwrap();
    assert_eq!(s.track().surfaces[1].name, "ice");
    // One past the end appends a surface; beyond that is an error naming the override.
    let e = Scenario::from_toml_with_overrides(
        &text,
        "t.toml",
        &[Override::from_cli("track.surface[5].preset=ice").expect("KEY=VALUE")],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--set track.surface[5].preset=ice"), "{e}");
    assert!(e.contains("2 entries"), "{e}");
    // with_overrides on a built scenario gives the same as overriding the file.
    let base = Scenario::from_toml(&text, "t.toml").unwrap();
    let changed = base
        .with_overrides(&[Override::from_cli("track.surface[1].preset=ice").expect("KEY=VALUE")])
        .unwrap();
    assert_eq!(changed.track(), s.track());
    assert_eq!(changed.toml_text(), s.toml_text());
    // The text re-creates the scenario.
    let again = Scenario::from_toml(&changed.toml_text(), "again.toml").unwrap();
    assert_eq!(again.track(), s.track());
}

#[test]
fn a_document_built_in_code_has_errors_without_lines() {
    let mut doc: toml::Table = toml::from_str(GOOD).unwrap();
    doc["simulation"]["dt_s"] = toml::Value::Float(-1.0);
    let e = Scenario::from_document(doc, "<dict>").unwrap_err();
    assert_eq!(e.location, None);
    assert_eq!(e.path, "simulation.dt_s");
    assert!(
        e.to_string().starts_with("<dict>: field `simulation.dt_s`"),
        "{e}"
    );
}

#[test]
fn the_nominal_models_follow_the_wheelset_unless_set() {
    let s =
        Scenario::from_toml(&format!("{GOOD}[wheelset]\nmass_kg = 9000.0\n"), "t.toml").unwrap();
    assert_eq!(s.controller().plant.mass, 9000.0);
    assert_eq!(s.estimator().measurement.mass, 9000.0);
    let s = Scenario::from_toml(
        &format!("{GOOD}[controller.plant]\nmass_kg = 7000.0\n[wheelset]\nmass_kg = 9000.0\n"),
        "t.toml",
    )
    .unwrap();
    assert_eq!(s.controller().plant.mass, 7000.0);
    assert_eq!(s.estimator().measurement.mass, 9000.0);
}

#[test]
fn the_nominal_gravity_follows_the_wheelset_unless_set() {
    // The controller's g (its seekers' J = F̂_a/(m·g)) is the wheelset's, as
    // the measurement's is, unless `controller.plant.gravity_m_s2` is set.
    let s = Scenario::from_toml(
        &format!("{GOOD}[wheelset]\ngravity_m_s2 = 9.80665\n"),
        "t.toml",
    )
    .unwrap();
    assert_eq!(s.controller().plant.gravity, 9.80665);
    assert_eq!(s.estimator().measurement.gravity, 9.80665);
    let s = Scenario::from_toml(
        &format!(
            "{GOOD}[controller.plant]\ngravity_m_s2 = 9.8\n[wheelset]\ngravity_m_s2 = 9.80665\n"
        ),
        "t.toml",
    )
    .unwrap();
    assert_eq!(s.controller().plant.gravity, 9.8);
    assert_eq!(s.estimator().measurement.gravity, 9.80665);
    let e = Scenario::from_toml(
        &format!("{GOOD}[controller.plant]\ngravity_m_s2 = -1.0\n"),
        "t.toml",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("controller.plant.gravity_m_s2"),
        "{e}"
    );
}

/// `[reference]` holds the controller's `ReferenceShaperConfig` beside the
/// oracle switches: its defaults are the controller's, its range checks
/// are the controller's, and every error still names the file, the line
/// and the key (what a `#[serde(flatten)]` would lose).
#[test]
fn the_reference_table_is_the_controllers_shaper_and_its_errors_point_at_the_key() {
    let shaper = antislip_controller::ReferenceShaperConfig::<f64>::default();
    let resolved = Scenario::from_toml(GOOD, "good.toml").unwrap();
    let unit = &resolved.car().units[0].reference;
    assert_eq!(
        (unit.rate_limit, unit.time_constant, unit.period),
        (shaper.rate_limit, shaper.time_constant, 0.001),
        "the controller's defaults, at the control period"
    );
    let set = format!("{GOOD}\n[reference]\nrate_limit_m_s2 = 2.5\ntime_constant_s = 0.02\n");
    let unit = Scenario::from_toml(&set, "good.toml").unwrap().car().units[0].reference;
    assert_eq!((unit.rate_limit, unit.time_constant), (2.5, 0.02));
    for (line, range) in [
        (
            "rate_limit_m_s2 = -2.0",
            "reference.rate_limit_m_s2` = -2 is out of range: it must be >= 0",
        ),
        (
            "time_constant_s = -0.5",
            "reference.time_constant_s` = -0.5 is out of range: it must be >= 0",
        ),
    ] {
        let e = error(&format!("{GOOD}\n[reference]\n{line}\n"));
        assert!(e.starts_with("bad.toml:13:1: field `reference."), "{e}");
        assert!(e.contains(range), "{e}");
    }
    let e = error(&format!(
        "{GOOD}\n[reference]\nrate_limit_m_s2 = \"fast\"\n"
    ));
    assert!(e.starts_with("bad.toml:13:"), "{e}");
    assert!(e.contains("reference.rate_limit_m_s2"), "{e}");
    let e = error(&format!("{GOOD}\n[reference]\nperiod_s = 0.002\n"));
    assert!(e.starts_with("bad.toml:13:"), "{e}");
    assert!(
        e.contains("unknown field `period_s`, expected one of `source`, `adhesion_feedforward`, `rate_limit_m_s2`, `time_constant_s`"),
        "{e}"
    );
}

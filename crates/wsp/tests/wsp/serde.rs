//! A TOML table fills the unit's configuration (feature `serde`): the
//! three parts' own keys, their defaults where a key is left out, unknown
//! keys refused; the output serialises for logs.

use antislip_wsp::{
    AntiSlipUnit, ControllerKind, MeasurementSide, UnitConfig, UnitInput, UnitOutput,
};

#[derive(Debug, serde::Deserialize)]
struct File {
    unit: UnitConfig<f64>,
}

#[test]
fn a_partial_table_keeps_the_defaults() {
    let file: File = toml::from_str(
        r#"
        [unit.estimator]
        period_s = 0.008
        [unit.estimator.measurement]
        side = "body"
        period_s = 0.008
        [unit.reference]
        rate_limit_m_s2 = 3.0
        [unit.controller]
        kind = "smc"
        [unit.controller.low_speed]
        cut_out_speed_m_s = 0.5
        "#,
    )
    .unwrap();
    let c = file.unit;
    let d = UnitConfig::<f64>::default();
    assert_eq!(c.estimator.period, 0.008);
    assert_eq!(c.estimator.measurement.side, MeasurementSide::Body);
    assert_eq!(c.estimator.rls, d.estimator.rls);
    assert_eq!(c.reference.rate_limit, 3.0);
    assert_eq!(c.reference.time_constant, d.reference.time_constant);
    assert_eq!(c.controller.kind, ControllerKind::Smc);
    assert_eq!(c.controller.low_speed.cut_out_speed, 0.5);
    assert_eq!(c.controller.stsmc, d.controller.stsmc);
    let unit = AntiSlipUnit::new(c).unwrap();
    assert_eq!(unit.estimation_every(), 8);
}

#[test]
fn unknown_keys_are_refused() {
    for (text, key) in [
        ("[unit]\nestimation_period = 0.016\n", "estimation_period"),
        ("[unit.reference]\nrate_limit = 3.0\n", "rate_limit"),
        ("[unit.controller]\ngain = 3.0\n", "gain"),
    ] {
        let err = toml::from_str::<File>(text).unwrap_err();
        assert!(err.to_string().contains(key), "{err}");
    }
}

#[test]
fn the_output_serialises() {
    let mut unit = AntiSlipUnit::new(UnitConfig::<f64>::default()).unwrap();
    let out: UnitOutput<f64> = unit.update(&UnitInput {
        wheel_speed_rad_s: 39.0,
        vehicle_speed_m_s: 20.0,
        vehicle_speed_bound_m_s: None,
        demand_torque_n_m: 10_000.0,
        applied_torque_n_m: None,
        resistance_force_n: 0.0,
    });
    let text = toml::to_string(&out).unwrap();
    assert!(text.contains("torque_n_m"), "{text}");
    assert!(text.contains("slip_velocity_m_s = 0.5"), "{text}");
}

//! A TOML `[controller]` table fills the configuration (feature `serde`).

use antislip_controller::{
    ControllerConfig, ControllerInput, ControllerKind, ControllerOutput, Discretisation,
};

#[derive(Debug, serde::Deserialize)]
struct File {
    controller: ControllerConfig<f64>,
}

#[test]
fn a_partial_table_keeps_the_defaults() {
    let file: File = toml::from_str(
        r#"
        [controller]
        kind = "smc"
        discretisation = "explicit"
        period_s = 5e-4
        failsafe_release_time_s = inf
        [controller.smc]
        gamma2_m_s2 = 20.0
        [controller.feedforward]
        adhesion = false
        [controller.rule_based]
        release_slip_velocity_m_s = 2.0
        [controller.low_speed]
        cut_out_speed_m_s = 0.5
        "#,
    )
    .unwrap();
    let c = file.controller;
    assert_eq!(c.kind, ControllerKind::Smc);
    assert_eq!(c.discretisation, Discretisation::Explicit);
    assert_eq!(c.period, 5e-4);
    assert_eq!(c.failsafe_release_time, f64::INFINITY);
    assert_eq!((c.smc.gamma1, c.smc.gamma2), (36.0, 20.0));
    assert!(!c.feedforward.adhesion && c.feedforward.resistance);
    assert_eq!(c.rule_based.release_slip_velocity, 2.0);
    assert_eq!(c.rule_based.reapply_slip_velocity, 0.8);
    assert_eq!(c.stsmc, ControllerConfig::<f64>::default().stsmc);
    assert_eq!(c.low_speed.cut_out_speed, 0.5);
    assert_eq!(c.low_speed.max_slip_ratio, 0.2);
    assert!(c.validate().is_ok());
}

#[test]
fn kind_names_and_unknown_fields() {
    for (name, kind) in [
        ("none", ControllerKind::None),
        ("smc", ControllerKind::Smc),
        ("stsmc", ControllerKind::SuperTwisting),
        ("super-twisting", ControllerKind::SuperTwisting),
        ("rule-based", ControllerKind::RuleBased),
    ] {
        let file: File = toml::from_str(&format!("[controller]\nkind = \"{name}\"\n")).unwrap();
        assert_eq!(file.controller.kind, kind);
    }
    assert!(toml::from_str::<File>("[controller]\nkind = \"pid\"\n").is_err());
    let err = toml::from_str::<File>("[controller]\ngamma1 = 3.0\n").unwrap_err();
    assert!(err.to_string().contains("gamma1"), "{err}");
    let err = toml::from_str::<File>("[controller.stsmc]\nk3 = 3.0\n").unwrap_err();
    assert!(err.to_string().contains("k3"), "{err}");
    // Every key that carries a quantity names its unit: the old names are unknown.
    for old in ["period = 1e-3", "torque_max = 1e4"] {
        let err = toml::from_str::<File>(&format!("[controller]\n{old}\n")).unwrap_err();
        assert!(err.to_string().contains("unknown field"), "{old}: {err}");
    }
}

#[test]
fn the_default_round_trips_and_outputs_serialise() {
    let c = ControllerConfig::<f64>::default();
    let text = toml::to_string(&File2 { controller: c }).unwrap();
    assert!(text.contains("kind = \"stsmc\""), "{text}");
    let back: File = toml::from_str(&text).unwrap();
    assert_eq!(back.controller, c);
    let mut controller = antislip_controller::Controller::new(c).expect("valid config");
    let out: ControllerOutput<f64> = controller.update(&ControllerInput {
        demand_torque: 100.0,
        ..Default::default()
    });
    let text = toml::to_string(&out).unwrap();
    assert!(text.contains("commanded_torque"), "{text}");
}

#[derive(serde::Serialize)]
struct File2 {
    controller: ControllerConfig<f64>,
}

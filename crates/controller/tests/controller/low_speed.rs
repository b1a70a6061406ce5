//! The low-speed rule ([`LowSpeed`]): the slip-ratio limit of the
//! reference, the cut-out speed, the paper-faithful `off()` and validation.

use antislip_controller::{
    ConfigError, Controller, ControllerConfig, ControllerInput, ControllerKind, Discretisation,
    LowSpeed,
};

fn input(speed: f64, slip: f64) -> ControllerInput<f64> {
    ControllerInput {
        slip_velocity: slip,
        reference: 1.2099,
        reference_rate: 3.0,
        adhesion_force: 0.028 * 8000.0 * 9.81,
        resistance_force: 100.0,
        demand_torque: f64::INFINITY,
        vehicle_speed: speed,
        vehicle_speed_bound: None,
        wheel_speed: (speed - slip) / 0.5,
    }
}

const LAWS: [(ControllerKind, Discretisation); 4] = [
    (ControllerKind::Smc, Discretisation::Implicit),
    (ControllerKind::Smc, Discretisation::Explicit),
    (ControllerKind::SuperTwisting, Discretisation::Implicit),
    (ControllerKind::SuperTwisting, Discretisation::Explicit),
];

#[test]
fn the_reference_is_limited_to_the_slip_ratio_and_its_rate_is_not_fed_forward() {
    for (kind, discretisation) in LAWS {
        let mut c = Controller::new(ControllerConfig::with_kind(kind, discretisation)).unwrap();
        // 3 m/s: 0.2·3 = 0.6 m/s < 1.2099 m/s.
        let out = c.update(&input(3.0, 0.5));
        let d = out.diagnostics;
        assert!(d.reference_limited, "{kind}");
        assert_eq!(d.reference, 0.2 * 3.0);
        assert_eq!(d.sliding_variable, 0.5 - 0.2 * 3.0);
        assert!(!d.cut_out);
        // The same period with the rate switched off gives the same torque:
        // the limited reference's rate is not fed forward.
        let mut without_rate =
            Controller::new(ControllerConfig::with_kind(kind, discretisation)).unwrap();
        let quiet = without_rate.update(&ControllerInput {
            reference_rate: 0.0,
            ..input(3.0, 0.5)
        });
        assert_eq!(out.torque, quiet.torque, "{kind}");
        // At 20 m/s the optimum is far below 0.2·v: unchanged, rate fed forward.
        let mut fast = Controller::new(ControllerConfig::with_kind(kind, discretisation)).unwrap();
        let d = fast.update(&input(20.0, 1.0)).diagnostics;
        assert!(!d.reference_limited);
        assert_eq!(d.reference, 1.2099);
    }
}

#[test]
fn below_the_cut_out_every_law_commands_the_demand() {
    for (kind, discretisation) in LAWS {
        let mut c = Controller::new(ControllerConfig::with_kind(kind, discretisation)).unwrap();
        // A large slip that every law would answer with a release above the
        // cut-out…
        let above = c.update(&ControllerInput {
            demand_torque: 10_000.0,
            ..input(1.2, 1.1)
        });
        assert!(above.torque < 10_000.0, "{kind}: {}", above.torque);
        assert!(!above.diagnostics.cut_out);
        // …and the demand just below it.
        let below = c.update(&ControllerInput {
            demand_torque: 10_000.0,
            ..input(0.99, 0.98)
        });
        assert!(below.diagnostics.cut_out, "{kind}");
        assert_eq!(below.torque, 10_000.0, "{kind}");
    }
    // The pass-through never reports a cut-out.
    let mut none = Controller::new(ControllerConfig::<f64>::with_kind(
        ControllerKind::None,
        Discretisation::Implicit,
    ))
    .unwrap();
    assert!(!none.update(&input(0.5, 0.5)).diagnostics.cut_out);
}

#[test]
fn the_cut_out_is_decided_on_the_upper_bound_of_the_speed() {
    let laws = LAWS
        .iter()
        .copied()
        .chain([(ControllerKind::RuleBased, Discretisation::Implicit)]);
    for (kind, discretisation) in laws {
        let config = ControllerConfig::with_kind(kind, discretisation);
        // v̂ = 0.9 m/s is below the 1 m/s cut-out, but the car may run at
        // up to 1.1 m/s: control stays on; the slip and the low-speed
        // limit still use v̂ (0.2·0.9 m/s), not the bound.
        let mut c = Controller::new(config).unwrap();
        let d = c
            .update(&ControllerInput {
                vehicle_speed_bound: Some(1.1),
                demand_torque: 10_000.0,
                ..input(0.9, 0.8)
            })
            .diagnostics;
        assert!(!d.cut_out, "{kind}");
        assert_eq!(d.reference, 0.2 * 0.9, "{kind}");
        // A bound below the cut-out, or none, or one that is not finite:
        // the decision is v̂'s.
        for bound in [Some(0.95), None, Some(f64::NAN), Some(f64::INFINITY)] {
            let mut c = Controller::new(config).unwrap();
            let out = c.update(&ControllerInput {
                vehicle_speed_bound: bound,
                demand_torque: 10_000.0,
                ..input(0.9, 0.8)
            });
            assert!(out.diagnostics.cut_out, "{kind} {bound:?}");
            if kind != ControllerKind::RuleBased {
                assert_eq!(out.torque, 10_000.0, "{kind} {bound:?}");
            }
        }
        // A bound below v̂ never cuts out a unit that v̂ keeps on.
        let mut c = Controller::new(config).unwrap();
        let d = c
            .update(&ControllerInput {
                vehicle_speed_bound: Some(0.5),
                ..input(1.2, 1.1)
            })
            .diagnostics;
        assert!(!d.cut_out, "{kind}");
    }
}

#[test]
fn off_is_the_paper_faithful_setting() {
    let config = ControllerConfig {
        low_speed: LowSpeed::off(),
        ..ControllerConfig::default()
    };
    let mut c = Controller::new(config).unwrap();
    let d = c.update(&input(3.0, 0.5)).diagnostics;
    assert!(!d.reference_limited);
    assert_eq!(d.reference, 1.2099);
    let d = c.update(&input(0.5, 0.4)).diagnostics;
    assert!(!d.cut_out);
    // η_max = 1 still limits the reference to v itself (a slip cannot
    // exceed the vehicle speed).
    assert_eq!(d.reference, 0.5);
}

#[test]
fn invalid_low_speed_settings_name_the_key_and_range() {
    for (cut_out, ratio, key) in [
        (-1.0, 0.2, "low_speed.cut_out_speed_m_s"),
        (f64::NAN, 0.2, "low_speed.cut_out_speed_m_s"),
        (1.0, 0.0, "low_speed.max_slip_ratio"),
        (1.0, 1.5, "low_speed.max_slip_ratio"),
        (1.0, f64::NAN, "low_speed.max_slip_ratio"),
    ] {
        let config = ControllerConfig {
            low_speed: LowSpeed {
                cut_out_speed: cut_out,
                max_slip_ratio: ratio,
            },
            ..ControllerConfig::<f64>::default()
        };
        let e = Controller::new(config).expect_err("invalid");
        let parameter = match e {
            ConfigError::NotFinite { parameter } | ConfigError::OutOfRange { parameter, .. } => {
                parameter
            }
            other => panic!("{other}"),
        };
        assert_eq!(parameter, key, "{e}");
    }
}

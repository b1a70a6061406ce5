//! What every law shares: demand, saturation, anti-windup, fallback and
//! fail-safe.

use antislip_controller::{
    ActiveLimit, BrakeController, Controller, ControllerConfig, ControllerInput, ControllerKind,
    Discretisation, FallbackCause, Feedforward,
};

fn input(slip: f64, reference: f64, adhesion_force: f64, demand: f64) -> ControllerInput<f64> {
    ControllerInput {
        slip_velocity: slip,
        reference,
        reference_rate: 0.0,
        adhesion_force,
        resistance_force: 0.0,
        demand_torque: demand,
        vehicle_speed: 20.0,
        vehicle_speed_bound: None,
        wheel_speed: (20.0 - slip) / 0.5,
    }
}

fn controller(kind: ControllerKind, discretisation: Discretisation) -> Controller<f64> {
    Controller::new(ControllerConfig::with_kind(kind, discretisation)).expect("valid config")
}

#[test]
fn torque_law_is_j_over_r_times_phi_hat_plus_reference_rate_plus_u() {
    // explicit SMC at s = 0 asks for u = 0, so T_ctrl = (J/r)(Φ̂ + v̇_ref)
    let fa = 20_000.0;
    let resistance = 300.0;
    let rate = 0.7;
    let cases = [
        (
            Feedforward::default(),
            (fa + resistance) / 8000.0 + fa * 0.25 / 240.0 + rate,
        ),
        (
            Feedforward {
                adhesion: false,
                ..Feedforward::default()
            },
            resistance / 8000.0 + rate,
        ),
        (
            Feedforward {
                resistance: false,
                reference_rate: false,
                ..Feedforward::default()
            },
            fa / 8000.0 + fa * 0.25 / 240.0,
        ),
    ];
    for (feedforward, rate_total) in cases {
        let config = ControllerConfig {
            feedforward,
            ..ControllerConfig::with_kind(ControllerKind::Smc, Discretisation::Explicit)
        };
        let mut c = Controller::new(config).expect("valid config");
        let out = c.update(&ControllerInput {
            reference_rate: rate,
            resistance_force: resistance,
            ..input(1.2, 1.2, fa, f64::INFINITY)
        });
        let expected = 240.0 / 0.5 * rate_total;
        assert!((out.diagnostics.controller_torque - expected).abs() < 1e-9 * expected);
        assert_eq!(out.torque, out.diagnostics.controller_torque);
        assert_eq!(out.diagnostics.limit, ActiveLimit::None);
    }
}

#[test]
fn demand_upper_and_lower_limits_are_reported() {
    let mut c = controller(ControllerKind::Smc, Discretisation::Implicit);
    // the law wants ~12 kN·m, the demand is 5 kN·m
    let out = c.update(&input(1.2, 1.2, 25_000.0, 5000.0));
    assert_eq!(out.torque, 5000.0);
    assert_eq!(out.diagnostics.limit, ActiveLimit::Demand);
    assert!(out.diagnostics.controller_torque > 5000.0);
    // +inf demand means "maximum": bounded by T_max, not a fault
    let out = c.update(&input(0.2, 1.2, 25_000.0, f64::INFINITY));
    assert_eq!(out.torque, 17_000.0);
    assert_eq!(out.diagnostics.limit, ActiveLimit::Upper);
    assert!(!out.diagnostics.fallback);
    // a demand above T_max is capped at T_max
    let out = c.update(&input(0.2, 1.2, 25_000.0, 1e6));
    assert_eq!(
        (out.torque, out.diagnostics.limit),
        (17_000.0, ActiveLimit::Upper)
    );
    // far too much slip and no adhesion: the law wants a negative torque
    let out = c.update(&input(5.0, 1.2, 0.0, 5000.0));
    assert_eq!(
        (out.torque, out.diagnostics.limit),
        (0.0, ActiveLimit::Lower)
    );
    // a negative demand is no brake
    let out = c.update(&input(1.2, 1.2, 25_000.0, -100.0));
    assert_eq!(out.torque, 0.0);
    assert_eq!(out.diagnostics.demand_torque, 0.0);
}

#[test]
fn pass_through_gives_the_demand() {
    let mut c = controller(ControllerKind::None, Discretisation::Implicit);
    for demand in [0.0, 1234.5, 16_999.0] {
        let out = c.update(&input(3.0, 1.2, 0.0, demand));
        assert_eq!(out.torque, demand);
        assert_eq!(out.diagnostics.limit, ActiveLimit::None);
    }
    assert_eq!(c.update(&input(3.0, 1.2, 0.0, 1e9)).torque, 17_000.0);
}

#[test]
fn anti_windup_freezes_the_integral_while_the_demand_or_saturation_limits() {
    for discretisation in [Discretisation::Explicit, Discretisation::Implicit] {
        let mut c = controller(ControllerKind::SuperTwisting, discretisation);
        // slip below the reference: the law wants more torque than the demand
        for _ in 0..2000 {
            let out = c.update(&input(0.5, 1.2, 25_000.0, 1000.0));
            assert_eq!(out.diagnostics.limit, ActiveLimit::Demand);
            assert_eq!(out.torque, 1000.0);
            // without anti-windup u_sw would grow by h·k2 per period, to 3 m/s²
            assert_eq!(out.diagnostics.switching_term, 0.0, "{discretisation}");
        }
        // slip far above the reference with no adhesion: the lower limit
        for _ in 0..2000 {
            let out = c.update(&input(4.0, 1.2, 0.0, 10_000.0));
            assert_eq!(out.diagnostics.limit, ActiveLimit::Lower);
            assert_eq!(out.diagnostics.switching_term, 0.0);
        }
        // away from the limits the integral moves again
        let out = c.update(&input(1.2 + 1e-6, 1.2, 25_000.0, f64::INFINITY));
        assert_eq!(out.diagnostics.limit, ActiveLimit::None);
        if discretisation == Discretisation::Explicit {
            assert_eq!(out.diagnostics.switching_term, -1e-3 * 1.5);
        }
    }
}

#[test]
fn anti_windup_lets_the_integral_unwind_out_of_a_limit() {
    let mut c = controller(ControllerKind::SuperTwisting, Discretisation::Explicit);
    // build up a negative u_sw while unconstrained (slip above the reference)
    let above = input(1.2 + 1e-6, 1.2, 25_000.0, f64::INFINITY);
    for _ in 0..100 {
        assert_eq!(c.update(&above).diagnostics.limit, ActiveLimit::None);
    }
    let w0 = c.update(&above).diagnostics.switching_term;
    assert!(w0 < 0.0);
    // the demand limits while the slip is below the reference: u_sw must not
    // rise (further into the limit)
    let out = c.update(&input(1.0, 1.2, 25_000.0, 1000.0));
    assert_eq!(out.diagnostics.limit, ActiveLimit::Demand);
    assert_eq!(out.diagnostics.switching_term, w0);
    // but at the lower limit a rising u_sw (away from it) is accepted
    let out = c.update(&input(1.0, 1.2, -1e6, 10_000.0));
    assert_eq!(out.diagnostics.limit, ActiveLimit::Lower);
    assert!(out.diagnostics.switching_term > w0);
}

#[test]
fn failsafe_restores_the_demand_after_seven_seconds_of_release_and_latches() {
    let mut c = controller(ControllerKind::SuperTwisting, Discretisation::Implicit);
    // a stuck slip reading far above the reference: the law releases fully
    let stuck = input(3.0, 1.2, 0.0, 8000.0);
    for k in 1..=7000 {
        let out = c.update(&stuck);
        assert_eq!(out.torque, 0.0, "period {k}");
        assert!(!out.diagnostics.failsafe);
        assert!((out.diagnostics.release_time - k as f64 * 1e-3).abs() < 1e-9);
    }
    let out = c.update(&stuck);
    assert!(out.diagnostics.failsafe, "trips after more than 7 s");
    assert_eq!(out.torque, 8000.0);
    // latched: the demand applies whatever the law would say
    for _ in 0..100 {
        let out = c.update(&stuck);
        assert!(out.diagnostics.failsafe);
        assert_eq!(out.torque, 8000.0);
    }
    let out = c.update(&input(3.0, 1.2, 0.0, 6000.0));
    assert_eq!(out.torque, 6000.0);
    // re-armed when the demand drops to zero
    let out = c.update(&input(0.0, 1.2, 0.0, 0.0));
    assert!(!out.diagnostics.failsafe);
    assert_eq!(out.torque, 0.0);
    let out = c.update(&stuck);
    assert!(!out.diagnostics.failsafe);
    assert_eq!(out.torque, 0.0);
}

#[test]
fn failsafe_can_be_disabled_and_ignores_partial_reduction() {
    let config = ControllerConfig {
        failsafe_release_time: f64::INFINITY,
        ..ControllerConfig::default()
    };
    let mut c = Controller::new(config).expect("valid config");
    for _ in 0..20_000 {
        assert!(!c.update(&input(3.0, 1.2, 0.0, 8000.0)).diagnostics.failsafe);
    }
    // partial reduction (tracking at ~40 % of the demand) is not a release
    let mut c = controller(ControllerKind::SuperTwisting, Discretisation::Implicit);
    for _ in 0..10_000 {
        let out = c.update(&input(1.2, 1.2, 0.028 * 8000.0 * 9.81, 1000.0 / 0.4 * 1.12));
        assert!(!out.diagnostics.failsafe);
        assert_eq!(out.diagnostics.release_time, 0.0);
    }
}

#[test]
fn fallback_holds_the_last_good_torque_then_gives_the_demand() {
    let mut c = controller(ControllerKind::SuperTwisting, Discretisation::Implicit);
    let good = input(1.2, 1.2, 8000.0, 8000.0);
    let before = c.update(&good);
    assert!(!before.diagnostics.fallback);
    let t_good = before.torque;
    assert!(t_good > 0.0 && t_good < 8000.0);
    let bad = ControllerInput {
        slip_velocity: f64::NAN,
        ..good
    };
    for k in 0..100 {
        let out = c.update(&bad);
        assert!(out.diagnostics.fallback);
        assert_eq!(
            out.diagnostics.fallback_cause,
            Some(FallbackCause::SlipVelocity)
        );
        assert_eq!(out.torque, t_good, "held at period {k}");
    }
    // bounded by the demand while holding: (new controller, lower demand)
    // after the hold time: the demand
    let out = c.update(&bad);
    assert_eq!(out.torque, 8000.0);
    assert!(out.diagnostics.fallback);
    // the law resumes when the inputs are good, with its state intact
    let out = c.update(&good);
    assert!(!out.diagnostics.fallback);
    assert_eq!(out.diagnostics.fallback_cause, None);
    assert!(out.torque < 8000.0);

    let mut c = controller(ControllerKind::Smc, Discretisation::Implicit);
    let _ = c.update(&good);
    let out = c.update(&ControllerInput {
        adhesion_force: f64::INFINITY,
        demand_torque: 100.0,
        ..good
    });
    assert_eq!(
        out.diagnostics.fallback_cause,
        Some(FallbackCause::AdhesionForce)
    );
    assert_eq!(out.torque, 100.0, "hold is bounded by the demand");
}

#[test]
fn demand_faults_are_defined() {
    let mut c = controller(ControllerKind::None, Discretisation::Implicit);
    let _ = c.update(&input(1.2, 1.2, 0.0, 3000.0));
    // NaN demand: flagged, the last finite demand is used
    let out = c.update(&input(1.2, 1.2, 0.0, f64::NAN));
    assert_eq!(
        out.diagnostics.fallback_cause,
        Some(FallbackCause::DemandTorque)
    );
    assert_eq!(out.diagnostics.demand_torque, 3000.0);
    assert!(out.torque <= 3000.0);
    // -inf demand: flagged, no brake
    let out = c.update(&input(1.2, 1.2, 0.0, f64::NEG_INFINITY));
    assert!(out.diagnostics.fallback);
    assert_eq!(out.torque, 0.0);
}

#[test]
fn overflow_in_the_law_falls_back() {
    let mut c = controller(ControllerKind::SuperTwisting, Discretisation::Explicit);
    let out = c.update(&ControllerInput {
        resistance_force: f64::MAX,
        ..input(1.2, 1.2, f64::MAX, 5000.0)
    });
    assert_eq!(
        out.diagnostics.fallback_cause,
        Some(FallbackCause::Overflow)
    );
    assert!(out.torque.is_finite() && out.torque <= 5000.0);
}

#[test]
fn reset_gives_the_fresh_controllers_outputs() {
    let mut fresh = controller(ControllerKind::SuperTwisting, Discretisation::Explicit);
    let mut used = fresh;
    for k in 0..500 {
        let _ = used.update(&input(1.0 + 1e-3 * k as f64, 1.2, 20_000.0, 9000.0));
    }
    BrakeController::reset(&mut used);
    for k in 0..500 {
        let i = input(1.5 - 1e-3 * k as f64, 1.2, 20_000.0, 9000.0);
        assert_eq!(fresh.update(&i), used.update(&i));
    }
}

#[test]
fn wheel_deceleration_is_differenced_and_filtered() {
    let config = ControllerConfig {
        rule_based: antislip_controller::RuleBasedConfig {
            deceleration_filter_time: 0.0,
            ..Default::default()
        },
        ..ControllerConfig::default()
    };
    let mut c = Controller::new(config).expect("valid config");
    let mut i = input(1.2, 1.2, 20_000.0, 5000.0);
    let first = c.update(&i);
    assert_eq!(first.diagnostics.wheel_deceleration, 0.0);
    i.wheel_speed -= 0.01; // −r·Δω/h = 0.5 · 0.01 / 1e-3 = 5 m/s²
    let out = c.update(&i);
    assert!((out.diagnostics.wheel_deceleration - 5.0).abs() < 1e-9);
    // a missing sample: the next difference spans two periods
    let out = c.update(&ControllerInput {
        wheel_speed: f64::NAN,
        ..i
    });
    assert!(out.diagnostics.fallback);
    i.wheel_speed -= 0.01;
    let out = c.update(&i);
    assert!((out.diagnostics.wheel_deceleration - 2.5).abs() < 1e-9);
}

#[test]
fn every_input_that_is_not_finite_is_named_and_large_finite_inputs_are_not() {
    type Edit = fn(&mut ControllerInput<f64>, f64);
    let fields: [(Edit, FallbackCause); 7] = [
        (|i, x| i.slip_velocity = x, FallbackCause::SlipVelocity),
        (|i, x| i.reference = x, FallbackCause::Reference),
        (|i, x| i.reference_rate = x, FallbackCause::ReferenceRate),
        (|i, x| i.adhesion_force = x, FallbackCause::AdhesionForce),
        (
            |i, x| i.resistance_force = x,
            FallbackCause::ResistanceForce,
        ),
        (|i, x| i.vehicle_speed = x, FallbackCause::VehicleSpeed),
        (|i, x| i.wheel_speed = x, FallbackCause::WheelSpeed),
    ];
    let good = input(1.2, 1.2, 8000.0, 8000.0);
    for kind in [ControllerKind::SuperTwisting, ControllerKind::RuleBased] {
        for (k, (edit, cause)) in fields.iter().enumerate() {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut c = controller(kind, Discretisation::Implicit);
                let mut i = good;
                edit(&mut i, bad);
                // a later input bad too: the first one in the order is named
                if let Some((later, _)) = fields.get(k + 1) {
                    later(&mut i, f64::NAN);
                }
                let out = c.update(&i);
                assert!(out.diagnostics.fallback, "{kind:?} {cause:?} = {bad}");
                assert_eq!(out.diagnostics.fallback_cause, Some(*cause), "= {bad}");
                assert!(out.torque.is_finite() && (0.0..=8000.0).contains(&out.torque));
            }
            // Finite however large (their products with 0 are 0, their sum
            // with the others may overflow but is never looked at): no fault.
            for big in [f64::MAX, -f64::MAX, f64::MIN_POSITIVE, 1e300] {
                let mut c = controller(kind, Discretisation::Implicit);
                let mut i = good;
                edit(&mut i, big);
                let out = c.update(&i);
                assert_ne!(
                    out.diagnostics.fallback_cause,
                    Some(*cause),
                    "{cause:?} = {big}"
                );
            }
        }
    }
}

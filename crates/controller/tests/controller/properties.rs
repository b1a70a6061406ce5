//! Invariants for any input, finite or not: T_cmd is finite, inside
//! [0, T_max] and never above the demand.

use antislip_controller::{
    Controller, ControllerConfig, ControllerInput, ControllerKind, Discretisation,
};
use proptest::prelude::*;

fn value_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -50.0..50.0_f64,
        2 => -3e4..3e4_f64,
        1 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => Just(f64::MAX),
        1 => Just(-f64::MAX),
    ]
}

fn value_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -50.0..50.0_f32,
        2 => -3e4..3e4_f32,
        1 => any::<f32>(),
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(f32::MAX),
    ]
}

fn kind() -> impl Strategy<Value = (ControllerKind, Discretisation)> {
    (
        prop::sample::select(ControllerKind::ALL.to_vec()),
        prop::sample::select(vec![Discretisation::Explicit, Discretisation::Implicit]),
    )
}

macro_rules! input_strategy {
    ($v:expr) => {
        ($v, $v, $v, $v, $v, $v, $v, $v).prop_map(|(a, b, c, d, e, f, g, h)| ControllerInput {
            slip_velocity: a,
            reference: b,
            reference_rate: c,
            adhesion_force: d,
            resistance_force: e,
            demand_torque: f,
            vehicle_speed: g,
            vehicle_speed_bound: None,
            wheel_speed: h,
        })
    };
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn torque_is_finite_bounded_and_below_the_demand_f64(
        (kind, disc) in kind(),
        torque_max in 1.0..1e5_f64,
        hold in prop_oneof![Just(0.0), Just(0.002), Just(0.1)],
        release in prop_oneof![Just(0.003), Just(7.0)],
        inputs in prop::collection::vec(input_strategy!(value_f64()), 1..60),
    ) {
        let config = ControllerConfig {
            torque_max,
            fallback_hold_time: hold,
            failsafe_release_time: release,
            ..ControllerConfig::with_kind(kind, disc)
        };
        let mut c = Controller::new(config).expect("valid config");
        for input in &inputs {
            let out = c.update(input);
            let t = out.torque;
            prop_assert!(t.is_finite(), "{t}");
            prop_assert!((0.0..=torque_max).contains(&t), "{t} outside [0, {torque_max}]");
            let d = input.demand_torque;
            if !d.is_nan() {
                prop_assert!(t <= d.max(0.0), "{t} above demand {d}");
            }
            prop_assert!(t <= out.diagnostics.demand_torque);
            prop_assert_eq!(t, out.diagnostics.commanded_torque);
            prop_assert!(out.diagnostics.switching_term.is_finite());
            let any_bad = [
                input.slip_velocity, input.reference, input.reference_rate,
                input.adhesion_force, input.resistance_force, input.vehicle_speed,
                input.wheel_speed,
            ].iter().any(|x| !x.is_finite()) || d.is_nan() || d == f64::NEG_INFINITY;
            if any_bad {
                prop_assert!(out.diagnostics.fallback);
            }
        }
    }

    #[test]
    fn torque_is_finite_bounded_and_below_the_demand_f32(
        (kind, disc) in kind(),
        inputs in prop::collection::vec(input_strategy!(value_f32()), 1..60),
    ) {
        let mut c = Controller::new(ControllerConfig::<f32>::with_kind(kind, disc)).expect("valid config");
        for input in &inputs {
            let t = c.update(input).torque;
            prop_assert!(t.is_finite() && (0.0..=17_000.0).contains(&t), "{t}");
            let d = input.demand_torque;
            if !d.is_nan() {
                prop_assert!(t <= d.max(0.0));
            }
        }
    }

}

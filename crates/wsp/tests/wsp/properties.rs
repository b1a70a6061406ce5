//! Whatever the unit is fed — NaN, infinities, huge values, an oracle that
//! lies — its torque is finite, inside [0, T_max] and never above the
//! demand, in f32 and f64, for every law and measurement side.

use antislip_estimator::SearcherConfig;
use antislip_wsp::{
    AntiSlipUnit, ControllerKind, MeasurementSide, Oracle, Sample, Scalar, UnitConfig, UnitInput,
};
use proptest::prelude::*;

/// A value from the edges of the float line as often as from the middle.
fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -50.0..50.0_f64,
        1 => -1e6..1e6_f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => Just(-0.0),
        1 => Just(f64::MAX),
        1 => Just(f64::MIN_POSITIVE),
    ]
}

#[derive(Debug, Clone, Copy)]
struct Period {
    wheel_speed: f64,
    vehicle_speed: f64,
    demand: f64,
    applied: Option<f64>,
    resistance: f64,
    sample: (f64, f64),
    optimum: Option<f64>,
    mu: Option<f64>,
}

fn period() -> impl Strategy<Value = Period> {
    (
        (any_value(), any_value(), any_value()),
        (proptest::option::of(any_value()), any_value()),
        (any_value(), any_value()),
        (
            proptest::option::of(any_value()),
            proptest::option::of(any_value()),
        ),
    )
        .prop_map(
            |(
                (wheel_speed, vehicle_speed, demand),
                (applied, resistance),
                sample,
                (optimum, mu),
            )| Period {
                wheel_speed,
                vehicle_speed,
                demand,
                applied,
                resistance,
                sample,
                optimum,
                mu,
            },
        )
}

/// An oracle that says whatever the strategy drew.
struct Liar<T> {
    sample: Sample<T>,
    optimum: Option<T>,
    mu: Option<T>,
}

impl<T: Copy> Oracle<T> for Liar<T> {
    fn ideal_sample(&mut self) -> Option<Sample<T>> {
        Some(self.sample)
    }
    fn true_optimum(&mut self) -> Option<T> {
        self.optimum
    }
    fn true_mu(&mut self, _: T, _: T) -> Option<T> {
        self.mu
    }
}

fn run<T: Scalar>(config: UnitConfig<T>, periods: &[Period], oracle: bool) {
    let c = |x: f64| <T as antislip_estimator::Real>::from_f64(x);
    let wide = |x: T| antislip_estimator::Real::to_f64(x);
    let t_max = wide(config.controller.torque_max);
    let mut unit = AntiSlipUnit::new(config).expect("valid config");
    let mut last_demand = 0.0_f64;
    for (k, p) in periods.iter().enumerate() {
        let input = UnitInput {
            wheel_speed_rad_s: c(p.wheel_speed),
            vehicle_speed_m_s: c(p.vehicle_speed),
            vehicle_speed_bound_m_s: None,
            demand_torque_n_m: c(p.demand),
            applied_torque_n_m: p.applied.map(c),
            resistance_force_n: c(p.resistance),
        };
        let out = if oracle {
            unit.update_with(
                &input,
                &mut Liar {
                    sample: Sample::new(c(p.sample.0), c(p.sample.1)),
                    optimum: p.optimum.map(c),
                    mu: p.mu.map(c),
                },
            )
        } else {
            unit.update(&input)
        };
        let torque = wide(out.torque_n_m);
        // The demand the controller may use: the input clamped to
        // [0, T_max], a NaN demand replaced by the last usable one.
        let demand = wide(input.demand_torque_n_m);
        let bound = if demand.is_nan() {
            last_demand
        } else {
            demand.clamp(0.0, t_max)
        };
        last_demand = bound;
        assert!(torque.is_finite(), "period {k}: torque {torque}");
        assert!(
            (0.0..=t_max).contains(&torque),
            "period {k}: torque {torque} outside [0, {t_max}]"
        );
        assert!(
            torque <= bound,
            "period {k}: torque {torque} above the demand {bound}"
        );
        assert_eq!(out.torque_n_m, out.controller.commanded_torque);
        assert_eq!(wide(out.controller.demand_torque), bound);
    }
}

fn configs<T: Scalar>() -> Vec<UnitConfig<T>> {
    let mut out = Vec::new();
    for side in [
        MeasurementSide::Ideal,
        MeasurementSide::Wheel,
        MeasurementSide::Body,
    ] {
        for kind in ControllerKind::ALL {
            let mut c = UnitConfig::<T>::default();
            c.estimator.measurement.side = side;
            // The closed form keeps the property runs fast; the searchers
            // only ever see projected curves.
            c.estimator.searcher = SearcherConfig::ClosedForm(Default::default());
            c.controller.kind = kind;
            out.push(c);
        }
    }
    // A short estimation period, so that most periods run the estimator.
    let mut c = UnitConfig::<T>::default().with_periods(
        <T as antislip_estimator::Real>::from_f64(1e-3),
        <T as antislip_estimator::Real>::from_f64(2e-3),
    );
    c.estimator.excitation_window = <T as antislip_estimator::Real>::from_f64(0.05);
    c.estimator.measurement.cutoff_frequency = <T as antislip_estimator::Real>::from_f64(100.0);
    out.push(c);
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn the_torque_is_finite_in_range_and_below_the_demand(
        periods in proptest::collection::vec(period(), 1..80),
        oracle in any::<bool>(),
    ) {
        for config in configs::<f64>() {
            run(config, &periods, oracle);
        }
        for config in configs::<f32>() {
            run(config, &periods, oracle);
        }
    }
}

/// The default unit (paper DE) under the same abuse, fewer cases.
#[test]
fn the_default_unit_survives_garbage() {
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig {
        cases: 8,
        ..ProptestConfig::default()
    });
    runner
        .run(&proptest::collection::vec(period(), 1..40), |periods| {
            run(UnitConfig::<f64>::default(), &periods, true);
            run(UnitConfig::<f32>::default(), &periods, false);
            Ok(())
        })
        .unwrap();
}

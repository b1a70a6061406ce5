//! Whatever the inputs (NaN, ±∞, negative, huge, missing), every output of
//! both estimators, in both precisions, is finite and within its limits.

use antislip_reference_speed::{
    AxleFlags, EstimatorKind, Health, MAX_AXLES, ReferenceSpeed, ReferenceSpeedConfig,
    ReferenceSpeedInput, ReferenceSpeedOutput,
};
use num_traits::Float;
use proptest::prelude::*;

/// A value that is sometimes plausible and sometimes anything but.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => 0.0..40.0_f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => -1e3..0.0_f64,
        1 => prop_oneof![Just(1e30), Just(-1e30), Just(f64::MAX), Just(3.4e38), Just(1e-300)],
        1 => 40.0..1e4_f64,
    ]
}

fn period() -> impl Strategy<Value = ReferenceSpeedInput<f64>> {
    (
        proptest::array::uniform8(wild()),
        proptest::option::of(wild().prop_map(|a| a - 20.0)),
        proptest::option::of(wild()),
        proptest::option::of(wild().prop_map(|g| g / 100.0 - 0.2)),
        proptest::num::u8::ANY,
    )
        .prop_map(
            |(axles, accel, ground, gradient, held_axles)| ReferenceSpeedInput {
                axle_speeds_m_s: axles,
                acceleration_m_s2: accel,
                ground_speed_m_s: ground,
                gradient,
                held_axles,
            },
        )
}

/// A run: a plausible stretch (so the state is initialised and moving),
/// then arbitrary periods.
fn runs() -> impl Strategy<Value = (usize, Vec<ReferenceSpeedInput<f64>>)> {
    (1..=MAX_AXLES, proptest::collection::vec(period(), 1..200))
}

fn check<T: Float + core::fmt::Debug>(
    config: &ReferenceSpeedConfig<T>,
    out: &ReferenceSpeedOutput<T>,
) -> Result<(), TestCaseError> {
    let n = config.axle_count;
    let max = config.max_speed_m_s;
    let range = config.kalman.accelerometer_range_m_s2;
    prop_assert!(
        out.speed_m_s.is_finite() && out.speed_m_s >= T::zero() && out.speed_m_s <= max,
        "{out:?}"
    );
    prop_assert!(
        out.variance_m2_s2.is_finite() && out.variance_m2_s2 >= T::zero(),
        "{out:?}"
    );
    prop_assert!(out.variance_m2_s2 <= max * max, "{out:?}");
    // the upper bound of v lies in [v̂, max speed]
    prop_assert!(
        out.speed_upper_bound_m_s >= out.speed_m_s && out.speed_upper_bound_m_s <= max,
        "{out:?}"
    );
    prop_assert!(
        out.bias_m_s2.is_finite() && out.bias_m_s2.abs() <= range,
        "{out:?}"
    );
    prop_assert!(out.bias_variance_m2_s4.is_finite() && out.bias_variance_m2_s4 >= T::zero());
    prop_assert!(out.speed_bias_covariance_m2_s3.is_finite());
    // Cauchy–Schwarz: P is positive semi-definite
    let c = out.speed_bias_covariance_m2_s3;
    prop_assert!(
        c * c <= out.variance_m2_s2 * out.bias_variance_m2_s4 * (T::one() + T::epsilon().sqrt())
    );
    prop_assert!(out.innovations_m_s.iter().all(|v| v.is_finite()), "{out:?}");
    prop_assert_eq!(u32::from(out.axles_used) >> n, 0);
    for (i, f) in out.axle_flags.iter().enumerate() {
        prop_assert_eq!(*f, AxleFlags::from_bits_truncate(f.bits()));
        if i >= n {
            prop_assert!(f.is_empty());
        }
        if out.axle_used(i) {
            prop_assert!(
                !f.intersects(AxleFlags::NO_READING | AxleFlags::FAILED | AxleFlags::SLIDING)
            );
        }
    }
    prop_assert_eq!(out.health, Health::from_bits_truncate(out.health.bits()));
    if config.kind == EstimatorKind::Kalman && !out.health.contains(Health::UNINITIALISED) {
        prop_assert!(out.variance_m2_s2 > T::zero(), "{out:?}");
    }
    Ok(())
}

fn to_f32(i: &ReferenceSpeedInput<f64>) -> ReferenceSpeedInput<f32> {
    ReferenceSpeedInput {
        axle_speeds_m_s: i.axle_speeds_m_s.map(|v| v as f32),
        acceleration_m_s2: i.acceleration_m_s2.map(|v| v as f32),
        ground_speed_m_s: i.ground_speed_m_s.map(|v| v as f32),
        gradient: i.gradient.map(|v| v as f32),
        held_axles: i.held_axles,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn outputs_are_finite_and_in_range_whatever_the_inputs((n, periods) in runs()) {
        for kind in EstimatorKind::ALL {
            let c64 = ReferenceSpeedConfig::<f64>::with_kind(kind, n);
            let c32 = ReferenceSpeedConfig::<f32>::with_kind(kind, n);
            let mut e64 = ReferenceSpeed::new(c64).expect("valid");
            let mut e32 = ReferenceSpeed::new(c32).expect("valid");
            // start from a plausible state, rolling at 20 m/s
            for _ in 0..50 {
                let i = ReferenceSpeedInput { acceleration_m_s2: Some(-0.5), ..ReferenceSpeedInput::axles(&[20.0; 8]) };
                check(&c64, &e64.update(&i))?;
                check(&c32, &e32.update(&to_f32(&i)))?;
            }
            for i in &periods {
                check(&c64, &e64.update(i))?;
                check(&c32, &e32.update(&to_f32(i)))?;
            }
        }
    }

}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Long stretches of nothing but extremes: the covariance stays bounded
    /// and the state in range (the caps), and a plausible reading is taken
    /// again afterwards.
    #[test]
    fn the_estimate_recovers_after_garbage(periods in proptest::collection::vec(period(), 1..100), v in 5.0..30.0_f64) {
        for kind in EstimatorKind::ALL {
            let mut config = ReferenceSpeedConfig::<f32>::with_kind(kind, 4);
            // The d_max ramp throughout: with the default least rate, an
            // estimate left too high once the accelerometer is lost (the
            // constant reading below is flagged stuck) falls at 0.1 m/s²,
            // the safe side, and takes 1000 s from 100 m/s.
            config.kalman.fallback_min_deceleration_m_s2 = config.d_max_m_s2;
            let mut e = ReferenceSpeed::new(config).expect("valid");
            for i in &periods {
                for _ in 0..20 {
                    check(&config, &e.update(&to_f32(i)))?;
                }
            }
            let mut out = ReferenceSpeedOutput::default();
            let y = v as f32;
            // from up to 100 m/s at d_max = 2 m/s² (the ramp) takes 47.5 s
            for _ in 0..60_000 {
                out = e.update(&ReferenceSpeedInput { acceleration_m_s2: Some(1e-3), ..ReferenceSpeedInput::axles(&[y; 4]) });
                check(&config, &out)?;
            }
            prop_assert!((out.speed_m_s - y).abs() < 0.05, "{kind}: {} vs {y}", out.speed_m_s);
        }
    }
}

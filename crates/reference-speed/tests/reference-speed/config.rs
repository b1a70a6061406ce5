//! A bad configuration gets an error that names the parameter and its
//! range; every parameter is checked, whichever estimator is selected.

use antislip_reference_speed::{ConfigError, EstimatorKind, ReferenceSpeed, ReferenceSpeedConfig};

type Edit = fn(&mut ReferenceSpeedConfig<f64>, f64);

/// Every float parameter, its field path, and a value outside its range.
const CASES: &[(&str, Edit, f64, &str)] = &[
    ("period_s", |c, v| c.period_s = v, 0.0, "> 0"),
    ("gravity_m_s2", |c, v| c.gravity_m_s2 = v, 0.0, "> 0"),
    ("max_speed_m_s", |c, v| c.max_speed_m_s = v, -1.0, "> 0"),
    ("d_max_m_s2", |c, v| c.d_max_m_s2 = v, 0.0, "> 0"),
    ("a_max_m_s2", |c, v| c.a_max_m_s2 = v, -2.0, "> 0"),
    ("slide_gate_m_s", |c, v| c.slide_gate_m_s = v, -0.1, ">= 0"),
    ("fast_gate_m_s", |c, v| c.fast_gate_m_s = v, -0.1, ">= 0"),
    (
        "rejoin_gate_m_s",
        |c, v| c.rejoin_gate_m_s = v,
        0.6,
        "in [0, slide_gate_m_s]",
    ),
    (
        "gate_fraction",
        |c, v| c.gate_fraction = v,
        1.0,
        "in [0, 1)",
    ),
    (
        "rejoin_fraction",
        |c, v| c.rejoin_fraction = v,
        -0.1,
        "in [0, 1)",
    ),
    (
        "kalman.creep_per_acceleration_s",
        |c, v| c.kalman.creep_per_acceleration_s = v,
        -0.2,
        ">= 0",
    ),
    (
        "kalman.creep_time_s",
        |c, v| c.kalman.creep_time_s = v,
        -0.1,
        ">= 0",
    ),
    (
        "kalman.grade_walk_m_s2_per_sqrt_m",
        |c, v| c.kalman.grade_walk_m_s2_per_sqrt_m = v,
        -1e-4,
        ">= 0",
    ),
    (
        "kalman.standstill_speed_m_s",
        |c, v| c.kalman.standstill_speed_m_s = v,
        -0.05,
        ">= 0",
    ),
    (
        "kalman.standstill_deceleration_m_s2",
        |c, v| c.kalman.standstill_deceleration_m_s2 = v,
        -0.1,
        ">= 0",
    ),
    (
        "kalman.standstill_time_s",
        |c, v| c.kalman.standstill_time_s = v,
        -1.0,
        ">= 0",
    ),
    (
        "tacho.low_reading_m_s",
        |c, v| c.tacho.low_reading_m_s = v,
        -3.0,
        ">= 0",
    ),
    (
        "tacho.low_reading_time_s",
        |c, v| c.tacho.low_reading_time_s = v,
        -1.0,
        ">= 0 (or inf to disable)",
    ),
    (
        "tacho.frozen_time_s",
        |c, v| c.tacho.frozen_time_s = v,
        -1.0,
        ">= 0 (or inf to disable)",
    ),
    (
        "tacho.frozen_change_m_s",
        |c, v| c.tacho.frozen_change_m_s = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.axle_noise_m_s",
        |c, v| c.kalman.axle_noise_m_s = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.ground_speed_noise_m_s",
        |c, v| c.kalman.ground_speed_noise_m_s = v,
        -1.0,
        "> 0",
    ),
    (
        "kalman.accelerometer_noise_m_s2",
        |c, v| c.kalman.accelerometer_noise_m_s2 = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.bias_walk_m_s2_per_sqrt_s",
        |c, v| c.kalman.bias_walk_m_s2_per_sqrt_s = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.unmodelled_acceleration_m2_s3",
        |c, v| c.kalman.unmodelled_acceleration_m2_s3 = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.initial_speed_sd_m_s",
        |c, v| c.kalman.initial_speed_sd_m_s = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.initial_bias_sd_m_s2",
        |c, v| c.kalman.initial_bias_sd_m_s2 = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.gate_sigma",
        |c, v| c.kalman.gate_sigma = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.cusum_slack_sigma",
        |c, v| c.kalman.cusum_slack_sigma = v,
        -1.0,
        ">= 0",
    ),
    (
        "kalman.cusum_threshold_sigma",
        |c, v| c.kalman.cusum_threshold_sigma = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.offset_time_s",
        |c, v| c.kalman.offset_time_s = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.bias_limit_m_s2",
        |c, v| c.kalman.bias_limit_m_s2 = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.accelerometer_range_m_s2",
        |c, v| c.kalman.accelerometer_range_m_s2 = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.accelerometer_frozen_time_s",
        |c, v| c.kalman.accelerometer_frozen_time_s = v,
        -0.5,
        ">= 0 (or inf to disable)",
    ),
    (
        "kalman.speed_bound_sigma",
        |c, v| c.kalman.speed_bound_sigma = v,
        -1.0,
        ">= 0",
    ),
    (
        "kalman.fallback_deceleration_ratio",
        |c, v| c.kalman.fallback_deceleration_ratio = v,
        0.0,
        "in (0, 1]",
    ),
    (
        "kalman.fallback_deceleration_ratio",
        |c, v| c.kalman.fallback_deceleration_ratio = v,
        1.5,
        "in (0, 1]",
    ),
    (
        "kalman.fallback_min_deceleration_m_s2",
        |c, v| c.kalman.fallback_min_deceleration_m_s2 = v,
        0.0,
        "> 0",
    ),
    (
        "kalman.fallback_min_deceleration_m_s2",
        |c, v| c.kalman.fallback_min_deceleration_m_s2 = v,
        2.5,
        "in (0, d_max_m_s2]",
    ),
];

#[test]
fn each_parameter_out_of_range_is_named_with_its_range() {
    for kind in EstimatorKind::ALL {
        for &(name, edit, bad, range) in CASES {
            let mut c = ReferenceSpeedConfig::<f64>::with_kind(kind, 4);
            edit(&mut c, bad);
            let err = ReferenceSpeed::new(c).expect_err(name);
            assert_eq!(
                err,
                ConfigError::OutOfRange {
                    parameter: name,
                    value: bad,
                    range
                },
                "{name}"
            );
            let text = err.to_string();
            assert!(
                text.contains(&format!("`{name}`")) && text.contains(range),
                "{text}"
            );
            // NaN is never a value
            let mut c = ReferenceSpeedConfig::<f64>::with_kind(kind, 4);
            edit(&mut c, f64::NAN);
            assert_eq!(
                ReferenceSpeed::new(c).expect_err(name),
                ConfigError::NotFinite { parameter: name },
                "{name}"
            );
        }
    }
}

#[test]
fn times_may_be_infinite_other_values_not() {
    for &(name, edit, _, range) in CASES {
        let mut c = ReferenceSpeedConfig::<f64>::default();
        edit(&mut c, f64::INFINITY);
        let result = ReferenceSpeed::new(c);
        if range.contains("inf") {
            assert!(result.is_ok(), "{name}");
        } else {
            assert_eq!(
                result.expect_err(name),
                ConfigError::NotFinite { parameter: name }
            );
        }
    }
}

#[test]
fn the_axle_count_is_one_to_eight() {
    for n in 1..=8 {
        assert!(
            ReferenceSpeed::new(ReferenceSpeedConfig::<f32>::with_kind(
                EstimatorKind::Kalman,
                n
            ))
            .is_ok()
        );
    }
    for n in [0, 9, 100] {
        let err = ReferenceSpeed::new(ReferenceSpeedConfig::<f32>::with_kind(
            EstimatorKind::FastestAxle,
            n,
        ))
        .expect_err("out of range");
        assert!(
            matches!(
                err,
                ConfigError::OutOfRange {
                    parameter: "axle_count",
                    range: "in 1..=8",
                    ..
                }
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("axle_count"), "{err}");
    }
}

/// A noise that, scaled to one period, underflows in f32 is refused (it
/// would stall the filter), though valid in f64.
#[test]
fn a_noise_that_vanishes_in_f32_is_refused() {
    let mut c = ReferenceSpeedConfig::<f32>::default();
    c.kalman.accelerometer_noise_m_s2 = 1e-18;
    let err = ReferenceSpeed::new(c).expect_err("underflows");
    assert!(matches!(err, ConfigError::Relation { .. }), "{err:?}");
    assert!(err.to_string().contains("kalman"), "{err}");
    let mut c = ReferenceSpeedConfig::<f64>::default();
    c.kalman.accelerometer_noise_m_s2 = 1e-18;
    assert!(ReferenceSpeed::new(c).is_ok());
}

#[test]
fn the_validated_configuration_is_kept() {
    let mut c = ReferenceSpeedConfig::<f64>::with_kind(EstimatorKind::FastestAxle, 6);
    c.d_max_m_s2 = 2.5;
    let e = ReferenceSpeed::new(c).expect("valid");
    assert_eq!(e.config(), &c);
    assert_eq!(e.kind(), EstimatorKind::FastestAxle);
    let err: Box<dyn std::error::Error> = Box::new(ConfigError::NotFinite {
        parameter: "period_s",
    });
    assert!(err.to_string().contains("period_s"));
}

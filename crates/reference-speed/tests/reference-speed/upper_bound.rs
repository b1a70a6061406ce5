//! The upper bound of v (issue 14: the anti-slip cut-out is decided on it,
//! not on v̂): its closed form for each estimator, checked on the outputs.

use antislip_reference_speed::{
    EstimatorKind, ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedInput,
};

/// A braking car at 1 m/s² whose axle 2 slides ever deeper, with a noisy
/// accelerometer-free or accelerometer-fed input; returns every output with
/// the true speed.
fn braking(
    config: ReferenceSpeedConfig<f64>,
    accelerometer: bool,
) -> Vec<(f64, antislip_reference_speed::ReferenceSpeedOutput<f64>)> {
    let mut e = ReferenceSpeed::new(config).expect("valid");
    let mut v = 20.0;
    let mut outs = Vec::new();
    for k in 0..3000 {
        v -= 1e-3;
        let slip = if k > 500 {
            1e-3 * f64::from(k - 500)
        } else {
            0.0
        };
        let input = ReferenceSpeedInput {
            acceleration_m_s2: accelerometer.then_some(-1.0),
            ..ReferenceSpeedInput::axles(&[v, v, v - slip, v])
        };
        outs.push((v, e.update(&input)));
    }
    outs
}

#[test]
fn the_kalman_bound_is_the_estimate_plus_k_sigma() {
    for k in [0.0, 1.0, 3.0, 4.5] {
        let mut c = ReferenceSpeedConfig::<f64>::with_kind(EstimatorKind::Kalman, 4);
        c.kalman.speed_bound_sigma = k;
        c.kalman.accelerometer_frozen_time_s = f64::INFINITY;
        for (_, out) in braking(c, true) {
            let expected = (out.speed_m_s + k * out.variance_m2_s2.sqrt()).min(c.max_speed_m_s);
            assert_eq!(out.speed_upper_bound_m_s, expected, "k = {k}");
            assert!(out.variance_m2_s2 > 0.0);
        }
    }
    // k = 0: the bound is v̂ itself
    let mut c = ReferenceSpeedConfig::<f64>::with_kind(EstimatorKind::Kalman, 4);
    c.kalman.speed_bound_sigma = 0.0;
    assert!(
        braking(c, true)
            .iter()
            .all(|(_, o)| o.speed_upper_bound_m_s == o.speed_m_s)
    );
}

#[test]
fn the_fastest_axle_bound_is_the_larger_of_the_estimate_and_the_fastest_axle() {
    let c = ReferenceSpeedConfig::<f64>::with_kind(EstimatorKind::FastestAxle, 4);
    let mut e = ReferenceSpeed::new(c).expect("valid");
    // rolling: the bound is the fastest axle, which is v̂
    let out = e.update(&ReferenceSpeedInput::axles(&[20.0, 19.0, 18.0, 20.0]));
    assert_eq!((out.speed_m_s, out.speed_upper_bound_m_s), (20.0, 20.0));
    // an axle jumps by 1 m/s: v̂ is capped at a_max·h, the bound is the axle
    let out = e.update(&ReferenceSpeedInput::axles(&[21.0, 19.0, 18.0, 20.0]));
    assert!(out.speed_m_s < 20.01);
    assert_eq!(out.speed_upper_bound_m_s, 21.0);
    // every axle drops (a slide): v̂ ramps at d_max, above the axles, and is the bound
    let out = e.update(&ReferenceSpeedInput::axles(&[15.0; 4]));
    assert!(out.speed_m_s > 15.0);
    assert_eq!(out.speed_upper_bound_m_s, out.speed_m_s);
}

#[test]
fn without_an_estimate_the_bound_is_the_maximum_speed() {
    for kind in EstimatorKind::ALL {
        let c = ReferenceSpeedConfig::<f64>::with_kind(kind, 4);
        let mut e = ReferenceSpeed::new(c).expect("valid");
        let out = e.update(&ReferenceSpeedInput::axles(&[f64::NAN; 4]));
        assert_eq!(out.speed_upper_bound_m_s, c.max_speed_m_s, "{kind:?}");
    }
}

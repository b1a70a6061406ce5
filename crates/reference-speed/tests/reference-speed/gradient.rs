//! A 3 % gradient: the accelerometer reads v̇ + g·sin θ. Told θ, the filter
//! removes it; not told, its bias state absorbs g·sin θ while the axles
//! roll. Either way dead reckoning through a 10 s slide of every axle stays
//! within 0.1 m/s.

use crate::common;

use antislip_reference_speed::{
    EstimatorKind, Health, ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedInput,
};
use common::{Car, G, H, Noise, Sensors, estimator, input};

/// Braking down a 3 % gradient: rolls 20 s at −0.3 m/s², then every axle
/// slides at 4 m/s² for 10 s while the car decelerates at 0.8 m/s². Returns
/// the bias estimate just before the slide and the worst speed error during
/// it.
fn downhill(seed: u64, told: bool) -> (f64, f64) {
    let s = Sensors {
        bias_walk: 0.0,
        ..Sensors::default()
    };
    let grade = -0.03;
    let mut noise = Noise::new(seed);
    let mut car = Car::new(30.0);
    car.grade = grade;
    let mut kalman = estimator(EstimatorKind::Kalman, 4);
    let mut bias_before = f64::NAN;
    let mut worst = 0.0_f64;
    let roll = (20.0 / H).round() as usize;
    let mut slide_start = 0.0;
    for k in 0..roll + (10.0 / H).round() as usize {
        let sliding = k >= roll;
        if k == roll {
            slide_start = car.v;
        }
        let am = car.step(if sliding { -0.8 } else { -0.3 }, &s, &mut noise);
        let axles: Vec<f64> = (0..4)
            .map(|_| {
                if sliding {
                    let t = (k - roll + 1) as f64 * H;
                    (slide_start - 4.0 * t + noise.normal(s.axle_sd)).max(0.0)
                } else {
                    car.axle(0.0, &s, &mut noise)
                }
            })
            .collect();
        let out = kalman.update(&input(&axles, Some(am), None, told.then_some(grade)));
        if k == roll - 1 {
            bias_before = out.bias_m_s2;
        }
        if sliding {
            worst = worst.max((out.speed_m_s - car.v).abs());
            if k > roll + 200 {
                assert!(out.health.contains(Health::DEAD_RECKONING));
            }
        }
    }
    (bias_before, worst)
}

#[test]
fn told_the_gradient_the_filter_removes_it() {
    for seed in 1..=5 {
        let (bias, worst) = downhill(seed, true);
        assert!(bias.abs() < 0.005, "seed {seed}: b = {bias}");
        assert!(worst < 0.1, "seed {seed}: worst {worst}");
    }
}

#[test]
fn not_told_the_bias_absorbs_g_sin_theta() {
    let g_sin = G * -0.03 / (1.0_f64 + 0.03 * 0.03).sqrt();
    for seed in 1..=5 {
        let (bias, worst) = downhill(seed, false);
        assert!(
            (bias - g_sin).abs() < 0.005,
            "seed {seed}: b = {bias}, g sin θ = {g_sin}"
        );
        assert!(worst < 0.1, "seed {seed}: worst {worst}");
    }
}

/// A noise-free accelerometer on gradients up to tan θ = ±3 (the branch for
/// |tan θ| > 1 included) reads exactly v̇ + g·sin θ: told θ, the filter's bias
/// stays 0 and its speed follows v̇.
#[test]
fn the_gradient_term_is_g_sin_theta_for_any_gradient() {
    for grade in [-3.0, -1.0, -0.25, 0.0, 0.04, 1.0, 3.0_f64] {
        let sin = grade / (1.0 + grade * grade).sqrt();
        // readings up to g·sin θ ≈ 9.3 m/s²: widen the plausible range
        let mut config = ReferenceSpeedConfig::<f64>::with_kind(EstimatorKind::Kalman, 2);
        config.kalman.accelerometer_range_m_s2 = 20.0;
        let mut e = ReferenceSpeed::new(config).expect("valid");
        let _ = e.update(&ReferenceSpeedInput::axles(&[20.0, 20.0]));
        let mut v = 20.0;
        let mut out = None;
        for k in 0..2000 {
            v -= H * 0.5;
            // every axle slides: dead reckoning on the accelerometer alone;
            // a tiny ripple keeps the stuck-sensor check quiet
            let ripple = 1e-9 * f64::from(k % 2);
            out = Some(e.update(&input(
                &[v - 5.0, v - 5.0],
                Some(-0.5 + G * sin + ripple),
                None,
                Some(grade),
            )));
        }
        let out = out.expect("ran");
        assert!(
            out.health.contains(Health::DEAD_RECKONING),
            "{grade}: {}, used {}",
            out.health,
            out.axles_used
        );
        assert!(out.bias_m_s2.abs() < 1e-6, "{grade}: {}", out.bias_m_s2);
        assert!(
            (out.speed_m_s - v).abs() < 1e-5,
            "{grade}: {} vs {v}",
            out.speed_m_s
        );
    }
}

/// Rolls 20 s on the level at −0.3 m/s², then every axle slides while the
/// car, decelerating at 0.8 m/s², runs onto a 3 % down-gradient for 10 s;
/// the accelerometer reads v̇ + g_world·sin θ (no noise, no bias; a
/// ±1 mm/s² alternating dither)
/// and the filter, configured with `g_config`, is told θ. Returns the worst
/// speed error during the slide.
fn onto_a_gradient(g_world: f64, g_config: f64) -> f64 {
    let config = ReferenceSpeedConfig {
        gravity_m_s2: g_config,
        ..ReferenceSpeedConfig::with_kind(EstimatorKind::Kalman, 4)
    };
    let mut kalman = ReferenceSpeed::new(config).expect("valid");
    let (roll, slide) = ((20.0 / H).round() as usize, (10.0 / H).round() as usize);
    let (mut v, mut worst, mut slide_start) = (32.0_f64, 0.0_f64, 0.0);
    for k in 0..roll + slide {
        let sliding = k >= roll;
        if k == roll {
            slide_start = v;
        }
        let (a, grade) = if sliding { (-0.8, -0.03) } else { (-0.3, 0.0) };
        let sin = grade / (1.0_f64 + grade * grade).sqrt();
        // ±1 mm/s² of alternating dither: a constant reading is a frozen sensor.
        let dither = if k % 2 == 0 { 1e-3 } else { -1e-3 };
        let am = a + g_world * sin + dither;
        v += H * a;
        let axle = if sliding {
            (slide_start - 4.0 * (k - roll + 1) as f64 * H).max(0.0)
        } else {
            v
        };
        let out = kalman.update(&input(&[axle; 4], Some(am), None, Some(grade)));
        if sliding {
            worst = worst.max((out.speed_m_s - v).abs());
        }
    }
    worst
}

#[test]
fn the_filter_removes_the_configured_g() {
    // Its own g (Mars' 3.71 m/s², or the default's): dead reckoning holds.
    let own = onto_a_gradient(3.71, 3.71);
    assert!(own < 0.01, "worst error {own}");
    let default = onto_a_gradient(G, G);
    assert!(default < 0.01, "worst error {default}");
    // The default g (9.81) on a 3.71 m/s² world: (9.81 − 3.71)·sin θ
    // unexplained for the 10 s slide (the bias, learnt on the level, cannot
    // have absorbed it): 1.83 m/s, within 5 %.
    let expected = 10.0 * (G - 3.71) * 0.03 / (1.0_f64 + 0.03 * 0.03).sqrt();
    let wrong = onto_a_gradient(3.71, G);
    assert!(
        (wrong - expected).abs() < 0.05 * expected,
        "worst error {wrong}, expected {expected}"
    );
}

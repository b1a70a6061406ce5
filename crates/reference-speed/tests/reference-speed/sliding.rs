//! The test: with every axle sliding at a known constant
//! deceleration, the fastest-axle estimate falls at d_max and the Kalman
//! estimate (unbiased accelerometer) stays within 0.1 m/s for 10 s; and the
//! gate leaves a single sliding axle out.

use crate::common;

use antislip_reference_speed::{AxleFlags, EstimatorKind, Health, MAX_AXLES};
use common::{Car, H, Noise, Sensors, estimator, input, used};

/// Coasts for 30 s (−0.1 m/s²), brakes at 1 m/s² for 3 s with every axle
/// rolling, then every axle slides at a constant 4 m/s² (down to 0, locked)
/// for 10 s while the car decelerates at 0.8 m/s². Returns, per period of
/// the slide, the truth, both estimates, their health and the Kalman
/// filter's axles.
fn all_sliding(seed: u64) -> Vec<(f64, f64, f64, Health, Health, u8)> {
    // An unbiased accelerometer: no bias, no walk (the filter still models
    // one).
    let s = Sensors {
        bias_walk: 0.0,
        ..Sensors::default()
    };
    let mut noise = Noise::new(seed);
    let mut car = Car::new(33.0);
    let mut fastest = estimator(EstimatorKind::FastestAxle, 4);
    let mut kalman = estimator(EstimatorKind::Kalman, 4);
    let coast = (30.0 / H) as usize;
    let roll = coast + (3.0 / H) as usize;
    let slide = (10.0 / H) as usize;
    let mut slide_start = 0.0;
    let mut rows = Vec::with_capacity(slide);
    for k in 0..roll + slide {
        let sliding = k >= roll;
        let a = if sliding {
            -0.8
        } else if k < coast {
            -0.1
        } else {
            -1.0
        };
        let am = car.step(a, &s, &mut noise);
        if k == roll {
            slide_start = car.v;
        }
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
        let i = input(&axles, Some(am), None, None);
        let f = fastest.update(&i);
        let kal = kalman.update(&i);
        if sliding {
            rows.push((
                car.v,
                f.speed_m_s,
                kal.speed_m_s,
                f.health,
                kal.health,
                kal.axles_used,
            ));
        }
    }
    rows
}

#[test]
fn every_axle_sliding_the_fastest_axle_falls_at_d_max() {
    let rows = all_sliding(1);
    let d_max = 2.0; // the default
    // From 0.3 s into the slide (the noisy axles, σ = 0.2 m/s, are then
    // below the ramp).
    for w in rows[300..].windows(2) {
        let slope = (w[1].1 - w[0].1) / H;
        assert!((slope + d_max).abs() < 1e-6, "slope {slope}");
        assert!(
            w[1].3
                .contains(Health::DEAD_RECKONING | Health::FALLBACK_RAMP)
        );
    }
    // It under-estimates v: after 10 s it lies (d_max − 0.8)·10 = 12 m/s
    // low, less the fastest axle's over-reading when the slide began (the
    // largest of four readings of σ = 0.2 m/s).
    let (v, f, ..) = *rows.last().unwrap();
    assert!((v - f - 12.0).abs() < 0.6, "{v} {f}");
}

#[test]
fn every_axle_sliding_the_kalman_filter_stays_within_0_1_m_s_for_10_s() {
    for seed in 1..=20 {
        let rows = all_sliding(seed);
        let mut worst = 0.0_f64;
        let mut last_used = 0;
        for (k, &(v, _, kal, _, health, used)) in rows.iter().enumerate() {
            worst = worst.max((kal - v).abs());
            if used != 0 {
                last_used = k;
            } else {
                assert!(health.contains(Health::DEAD_RECKONING));
            }
            assert!(!health.contains(Health::FALLBACK_RAMP));
        }
        eprintln!("seed {seed}: worst error {worst:.4} m/s, last axle used at {last_used} ms");
        // The slide detector catches the axles after ≈ 0.1 s, while their
        // slip (≈ 0.3 m/s) is still inside the gate (≈ 0.6 m/s, reached after
        // 0.19 s), and keeps them out.
        assert!(
            last_used < 150,
            "seed {seed}: an axle used at {last_used} ms"
        );
        assert!(worst < 0.1, "seed {seed}: worst error {worst} m/s");
    }
}

/// One axle slides at 1.2 m/s of slip (the paper's optimum), the others roll.
#[test]
fn the_gate_leaves_a_sliding_axle_out() {
    let s = Sensors::default();
    let mut noise = Noise::new(7);
    let mut car = Car::new(25.0);
    let mut fastest = estimator(EstimatorKind::FastestAxle, 4);
    let mut kalman = estimator(EstimatorKind::Kalman, 4);
    let mut worst = [0.0_f64; 2];
    let (mut during, mut after, mut periods) = (0, 0, [0; 2]);
    for k in 0..5000 {
        let am = car.step(-1.0, &s, &mut noise);
        // axle 2 slides from 1 s to 4 s, its slip rising to 1.2 m/s in 0.2 s
        let t = k as f64 * H;
        let slip = if (1.0..4.0).contains(&t) {
            (6.0 * (t - 1.0)).min(1.2)
        } else {
            0.0
        };
        let axles: Vec<f64> = (0..4)
            .map(|i| car.axle(0.0, &s, &mut noise) - if i == 2 { slip } else { 0.0 })
            .collect();
        let i = input(&axles, Some(am), None, None);
        let f = fastest.update(&i);
        let kal = kalman.update(&i);
        if t > 0.5 {
            worst[0] = worst[0].max((f.speed_m_s - car.v).abs());
            worst[1] = worst[1].max((kal.speed_m_s - car.v).abs());
        }
        if (1.2..4.0).contains(&t) {
            assert!(!kal.axle_used(2) && !f.axle_used(2), "{t}");
            assert!(kal.axle_flags[2].contains(AxleFlags::SLIDING));
            assert!(f.axle_flags[2].contains(AxleFlags::SLIDING));
            assert!(!kal.health.contains(Health::DEAD_RECKONING));
            during += usize::from(used(&kal) == [0, 1, 3]);
            periods[0] += 1;
        }
        if t > 4.2 {
            after += usize::from(used(&kal) == [0, 1, 2, 3]);
            periods[1] += 1;
        }
        for i in 4..MAX_AXLES {
            assert!(kal.axle_flags[i].is_empty());
        }
    }
    // A 3σ gate leaves out 0.13 % of a rolling axle's readings.
    assert!(
        during * 100 >= periods[0] * 99,
        "{during} of {}",
        periods[0]
    );
    assert!(after * 100 >= periods[1] * 99, "{after} of {}", periods[1]);
    // The fastest of four noisy axles reads about 1σ high; the filter
    // averages them.
    assert!(worst[0] < 0.4, "fastest axle {}", worst[0]);
    assert!(worst[1] < 0.05, "kalman {}", worst[1]);
}

//! The sensor faults of model §10, each against an independent truth: a tacho
//! that drops out (0, NaN) or holds its value, a wheel-radius error, a
//! biased, stuck or wild accelerometer, a ground-speed dropout, no sensor at
//! all. Each estimate either stays close to the truth or falls back to the
//! d_max ramp and says so.

use crate::common;

use antislip_reference_speed::{
    AxleFlags, EstimatorKind, Health, ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedInput,
    ReferenceSpeedOutput,
};
use common::{Car, H, Noise, Sensors, estimator, input};

/// The default d_max [m/s²].
const D_MAX: f64 = 2.0;

/// One period of a scenario: the car's acceleration and the input built from
/// the truth.
type Period<'a> =
    dyn FnMut(f64, &mut Car, &Sensors, &mut Noise) -> (f64, ReferenceSpeedInput<f64>) + 'a;

/// What a scenario checks each period: the time, the truth, the fastest-axle
/// and the Kalman outputs.
type Check<'a> = dyn FnMut(f64, &Car, &ReferenceSpeedOutput<f64>, &ReferenceSpeedOutput<f64>) + 'a;

/// Runs `seconds` of a scenario through both estimators and hands each
/// period's time, truth and outputs to `check`.
fn run(seconds: f64, v0: f64, seed: u64, period: &mut Period<'_>, check: &mut Check<'_>) {
    run_with(Sensors::default(), seconds, v0, seed, period, check);
}

/// [`run`] with other sensor noise.
fn run_with(
    s: Sensors,
    seconds: f64,
    v0: f64,
    seed: u64,
    period: &mut Period<'_>,
    check: &mut Check<'_>,
) {
    let mut noise = Noise::new(seed);
    let mut car = Car::new(v0);
    let mut fastest = estimator(EstimatorKind::FastestAxle, 4);
    let mut kalman = estimator(EstimatorKind::Kalman, 4);
    for k in 0..(seconds / H).round() as usize {
        let t = k as f64 * H;
        let (_, i) = period(t, &mut car, &s, &mut noise);
        let f = fastest.update(&i);
        let kal = kalman.update(&i);
        check(t, &car, &f, &kal);
    }
}

/// Braking at 1 m/s² with four rolling axles, each reading passed through
/// `fault(t, axle, reading)`, and an unbiased accelerometer.
fn braking_with<'a>(
    mut fault: impl FnMut(f64, usize, f64) -> f64 + 'a,
) -> impl FnMut(f64, &mut Car, &Sensors, &mut Noise) -> (f64, ReferenceSpeedInput<f64>) + 'a {
    move |t, car, s, noise| {
        let am = car.step(-1.0, s, noise);
        let axles: Vec<f64> = (0..4)
            .map(|i| fault(t, i, car.axle(0.0, s, noise)))
            .collect();
        (-1.0, input(&axles, Some(am), None, None))
    }
}

#[test]
fn a_tacho_that_drops_to_zero_is_flagged_and_left_out() {
    let mut scenario = braking_with(|t, i, y| if i == 1 && t >= 2.0 { 0.0 } else { y });
    let mut flagged_at = [None; 2];
    run(8.0, 25.0, 1, &mut scenario, &mut |t, car, f, kal| {
        if t > 0.5 {
            assert!(
                (f.speed_m_s - car.v).abs() < 0.4,
                "{t}: fastest {}",
                f.speed_m_s
            );
            assert!(
                (kal.speed_m_s - car.v).abs() < 0.05,
                "{t}: kalman {}",
                kal.speed_m_s
            );
        }
        if t >= 2.0 {
            assert!(!kal.axle_used(1) && !f.axle_used(1), "{t}");
            // A reading stuck at 0 is frozen too: flagged once the other
            // axles have moved by 0.5 m/s (≈ 0.5 s), low after 1 s.
            for (out, at) in [f, kal].into_iter().zip(&mut flagged_at) {
                let flags = out.axle_flags[1];
                let failed = flags.intersects(AxleFlags::FAILED);
                assert_eq!(failed, out.health.contains(Health::TACHO_FAULT), "{t}");
                if failed && at.is_none() {
                    *at = Some(t);
                }
                if at.is_some() {
                    assert!(failed, "{t}: the flag holds while the tacho reads 0");
                }
                assert_eq!(
                    flags.contains(AxleFlags::TACHO_LOW),
                    t >= 2.999 - 1e-9,
                    "{t}"
                );
            }
        }
    });
    for at in flagged_at {
        let at = at.expect("flagged");
        assert!((2.3..2.7).contains(&at), "flagged at {at}");
    }
}

#[test]
fn a_tacho_without_a_reading_is_left_out() {
    for bad in [f64::NAN, f64::INFINITY, -1.0, 1e6] {
        let mut scenario = braking_with(move |t, i, y| if i == 2 && t >= 1.0 { bad } else { y });
        run(4.0, 25.0, 2, &mut scenario, &mut |t, car, f, kal| {
            if t >= 1.0 {
                for out in [f, kal] {
                    assert!(out.axle_flags[2].contains(AxleFlags::NO_READING));
                    assert!(!out.axle_used(2));
                    assert_eq!(out.innovations_m_s[2], 0.0);
                }
                assert!((kal.speed_m_s - car.v).abs() < 0.05, "{t}");
                assert!((f.speed_m_s - car.v).abs() < 0.4, "{t}");
            }
        });
    }
}

/// A tacho that holds its last reading while the car brakes at 1 m/s²:
/// the fastest axle follows it up until the frozen rule flags it (after
/// the other axles have moved by 0.5 m/s), then falls at d_max back to the
/// truth; the Kalman filter leaves it out as too fast before that.
#[test]
fn a_held_tacho_is_flagged_and_does_not_keep_the_fastest_axle_up() {
    let mut held = None;
    let mut scenario = braking_with(move |t, i, y| {
        if i == 0 && t >= 2.0 {
            *held.get_or_insert(y)
        } else {
            y
        }
    });
    let mut flagged_at = None;
    let mut worst_kalman = 0.0_f64;
    run(6.0, 25.0, 3, &mut scenario, &mut |t, car, f, kal| {
        if t > 0.5 {
            worst_kalman = worst_kalman.max((kal.speed_m_s - car.v).abs());
        }
        let frozen = f.axle_flags[0].contains(AxleFlags::TACHO_FROZEN);
        if frozen && flagged_at.is_none() {
            flagged_at = Some(t);
        }
        if (2.3..2.45).contains(&t) {
            // held up: the estimate is the held reading
            assert!(f.speed_m_s - car.v > 0.2, "{t}");
        }
        if t > 3.3 {
            assert!(frozen && kal.axle_flags[0].contains(AxleFlags::TACHO_FROZEN));
            assert!(!f.axle_used(0) && !kal.axle_used(0), "{t}");
            assert!(
                (f.speed_m_s - car.v).abs() < 0.4,
                "{t}: {}",
                f.speed_m_s - car.v
            );
        }
    });
    // the others move 0.5 m/s in 0.5 s; their fastest reading is noisy
    // (σ ≈ 0.15 m/s), so it can seem to sooner, but not before 0.2 s
    let at = flagged_at.expect("flagged");
    assert!((2.2..2.7).contains(&at), "flagged at {at}");
    // Until it is flagged the held axle pulls the filter up, by less than a
    // quarter of its 0.5 m/s lead (the filter lags).
    assert!(worst_kalman < 0.1, "kalman {worst_kalman}");
}

/// Wheel radii r_i = r̂·(1 + δ_i) read r̂·ω_i = v/(1 + δ_i): a worn
/// (smaller) wheel reads high. Runs 8 s at 25 m/s braking at 0.5 m/s² with
/// the given δ and returns the mean relative error of both estimates and
/// the share of periods the Kalman filter used each axle, from 4 s on. The
/// tachos are quieter than the filter assumes (σ = 0.02 m/s), so the fastest
/// axle's own over-reading (the largest of four noisy readings) does not
/// hide the radius error.
fn with_radii(deltas: [f64; 4]) -> (f64, f64, [f64; 4]) {
    let mut scenario = move |_t: f64, car: &mut Car, s: &Sensors, noise: &mut Noise| {
        let am = car.step(-0.5, s, noise);
        let axles: Vec<f64> = deltas.iter().map(|&d| car.axle(d, s, noise)).collect();
        (-0.5, input(&axles, Some(am), None, None))
    };
    let mut sums = [0.0; 2];
    let mut used = [0.0; 4];
    let mut count = 0.0;
    let quiet = Sensors {
        axle_sd: 0.02,
        ..Sensors::default()
    };
    run_with(quiet, 8.0, 25.0, 4, &mut scenario, &mut |t, car, f, kal| {
        if t >= 4.0 {
            sums[0] += f.speed_m_s / car.v - 1.0;
            sums[1] += kal.speed_m_s / car.v - 1.0;
            for (i, u) in used.iter_mut().enumerate() {
                *u += f64::from(u8::from(kal.axle_used(i)));
            }
            count += 1.0;
        }
    });
    (sums[0] / count, sums[1] / count, used.map(|u| u / count))
}

/// ±1 %: the fastest axle reads the small wheel, 1/0.99 − 1 = +1.01 %; the
/// Kalman filter keeps every axle (the slide detector has learnt each one's
/// offset) and averages them, (1/0.99 + 2 + 1/1.01)/4 − 1 = +0.005 %.
#[test]
fn wheel_radii_within_one_per_cent_are_averaged() {
    let (fastest, kalman, used) = with_radii([-0.01, 0.0, 0.0, 0.01]);
    eprintln!("±1 %: fastest {fastest:+.5}, kalman {kalman:+.5}, used {used:?}");
    assert!((fastest - 0.0101).abs() < 0.0005, "fastest {fastest}");
    assert!(kalman.abs() < 0.0008, "kalman {kalman}");
    assert!(used.iter().all(|&u| u > 0.99), "{used:?}");
}

/// +5 % (a wheel larger than r̂: it reads 1.0–1.2 m/s low at 21–25 m/s)
/// looks like a slide to the Kalman filter, which leaves it out; −3 %
/// (reads 0.6–0.7 m/s high) pulls the Kalman estimate up by a quarter of it
/// and sets the fastest axle.
#[test]
fn a_wheel_radius_well_off_is_left_out_or_read_high() {
    let (fastest, kalman, used) = with_radii([0.0, 0.0, 0.0, 0.05]);
    eprintln!("+5 %: fastest {fastest:+.5}, kalman {kalman:+.5}, used {used:?}");
    assert!(fastest.abs() < 0.0015, "fastest {fastest}");
    assert!(kalman.abs() < 0.0008, "kalman {kalman}");
    assert!(
        used[3] < 0.01 && used[..3].iter().all(|&u| u > 0.99),
        "{used:?}"
    );
    let (fastest, kalman, used) = with_radii([-0.03, 0.0, 0.0, 0.0]);
    eprintln!("−3 %: fastest {fastest:+.5}, kalman {kalman:+.5}, used {used:?}");
    assert!((fastest - 0.0309).abs() < 0.0005, "fastest {fastest}");
    assert!((kalman - 0.0309 / 4.0).abs() < 0.001, "kalman {kalman}");
    assert!(used.iter().all(|&u| u > 0.99), "{used:?}");
}

/// A constant accelerometer bias of 0.3 m/s² is learnt while the axles
/// roll; every axle then slides and the filter dead-reckons on it.
#[test]
fn a_biased_accelerometer_is_learnt_and_dead_reckoning_stays_close() {
    let mut scenario = move |t: f64, car: &mut Car, s: &Sensors, noise: &mut Noise| {
        car.bias = 0.3;
        let sliding = t >= 30.0;
        let a = if sliding { -0.8 } else { -0.2 };
        let am = car.step(a, s, noise);
        let axles: Vec<f64> = (0..4)
            .map(|_| {
                if sliding {
                    // v(30 s) = 30 − 0.2·30 = 24 m/s; the axles fall at 4 m/s²
                    (24.0 - 4.0 * (t - 30.0) + noise.normal(s.axle_sd)).max(0.0)
                } else {
                    car.axle(0.0, s, noise)
                }
            })
            .collect();
        (a, input(&axles, Some(am), None, None))
    };
    run(36.0, 30.0, 5, &mut scenario, &mut |t, car, _, kal| {
        if (29.0..30.0).contains(&t) {
            assert!(
                (kal.bias_m_s2 - 0.3).abs() < 0.005,
                "{t}: b {}",
                kal.bias_m_s2
            );
        }
        if t > 30.2 {
            assert!(kal.health.contains(Health::DEAD_RECKONING));
            assert!(!kal.health.contains(Health::FALLBACK_RAMP));
        }
        if t > 1.0 {
            assert!(
                (kal.speed_m_s - car.v).abs() < 0.1,
                "{t}: {}",
                kal.speed_m_s - car.v
            );
        }
    });
}

/// An accelerometer that sticks at its last reading is flagged after
/// 0.5 s and no longer used: while the axles roll the filter tracks them;
/// when they all slide it falls back to the ramp and says so. The ramp
/// falls at ρ = 0.8 times the deceleration last trusted: the reading at
/// 2.5 s, when the car braked at 1 m/s² (the stuck reading is its value
/// at 2 s, still true then), less b̂; so at 0.8 m/s², within the accuracy
/// of one reading and of b̂, every period alike, with σ_v growing by
/// d_max·h.
#[test]
fn a_stuck_accelerometer_is_flagged_and_the_filter_falls_back() {
    let s = Sensors::default();
    let mut noise = Noise::new(6);
    let mut car = Car::new(25.0);
    let mut kalman = estimator(EstimatorKind::Kalman, 4);
    let mut stuck = None;
    let mut ramp = None;
    let mut previous: Option<ReferenceSpeedOutput<f64>> = None;
    for k in 0..8000 {
        let t = k as f64 * H;
        let sliding = t >= 5.0;
        let am = car.step(if sliding { -0.8 } else { -1.0 }, &s, &mut noise);
        let am = if t >= 2.0 {
            *stuck.get_or_insert(am)
        } else {
            am
        };
        let axles: Vec<f64> = (0..4)
            .map(|_| {
                if sliding {
                    (car.v - 2.0 - 4.0 * (t - 5.0)).max(0.0)
                } else {
                    car.axle(0.0, &s, &mut noise)
                }
            })
            .collect();
        let out = kalman.update(&input(&axles, Some(am), None, None));
        let flagged = out.health.contains(Health::ACCELEROMETER_STUCK);
        assert_eq!(flagged, t >= 2.0 + 0.5 - 1e-9, "{t}");
        // Without the accelerometer the axles' noise shows (σ_v ≈ 3 cm).
        if (0.5..5.0).contains(&t) {
            assert!((out.speed_m_s - car.v).abs() < 0.15, "{t}");
        }
        if t > 5.0 {
            assert!(
                out.health
                    .contains(Health::DEAD_RECKONING | Health::FALLBACK_RAMP)
            );
            let p = previous.expect("previous");
            let fall = (p.speed_m_s - out.speed_m_s) / H;
            assert!((fall - 0.8).abs() < 0.1, "{t}: falls at {fall} m/s²");
            let first = *ramp.get_or_insert(fall);
            assert!((fall - first).abs() < 1e-6, "{t}: {fall} vs {first}");
            let growth = out.variance_m2_s2.sqrt() - p.variance_m2_s2.sqrt();
            assert!(
                (growth - D_MAX * H).abs() < 1e-9,
                "{t}: σ grows by {growth}"
            );
        }
        previous = Some(out);
    }
}

#[test]
fn a_wild_accelerometer_reading_is_rejected() {
    let mut scenario = move |t: f64, car: &mut Car, s: &Sensors, noise: &mut Noise| {
        let am = car.step(-1.0, s, noise);
        let am = if (2.0..2.01).contains(&t) { 50.0 } else { am };
        let axles: Vec<f64> = (0..4).map(|_| car.axle(0.0, s, noise)).collect();
        (-1.0, input(&axles, Some(am), None, None))
    };
    run(3.0, 25.0, 7, &mut scenario, &mut |t, car, _, kal| {
        let wild = (2.0..2.01).contains(&t);
        assert_eq!(
            kal.health.contains(Health::ACCELEROMETER_OUT_OF_RANGE),
            wild
        );
        if t > 0.5 {
            assert!((kal.speed_m_s - car.v).abs() < 0.05, "{t}");
        }
    });
}

/// A bias beyond `bias_limit_m_s2` (1 m/s²) is learnt while the axles
/// roll and flagged; the filter then does not dead-reckon on it.
#[test]
fn an_implausible_bias_is_flagged_and_not_dead_reckoned_on() {
    let s = Sensors::default();
    let mut noise = Noise::new(8);
    let mut car = Car::new(30.0);
    car.bias = 1.5;
    let mut kalman = estimator(EstimatorKind::Kalman, 4);
    let mut out = ReferenceSpeedOutput::default();
    for k in 0..22_000 {
        let t = k as f64 * H;
        let sliding = t >= 20.0;
        let am = car.step(-0.5, &s, &mut noise);
        let axles: Vec<f64> = (0..4)
            .map(|_| {
                if sliding {
                    car.v - 3.0
                } else {
                    car.axle(0.0, &s, &mut noise)
                }
            })
            .collect();
        out = kalman.update(&input(&axles, Some(am), None, None));
        if (19.0..20.0).contains(&t) {
            assert!(out.health.contains(Health::BIAS_IMPLAUSIBLE), "{t}");
            assert!((out.speed_m_s - car.v).abs() < 0.1, "{t}");
        }
        // The ramp falls 1.5 m/s/s faster than the car: it reaches the
        // sliding axles, 3 m/s below, after 2 s (less the 0.5 m/s gate), and
        // the estimate then follows them, as the fastest axle would.
        if (20.01..21.6).contains(&t) {
            let expected = Health::DEAD_RECKONING | Health::FALLBACK_RAMP;
            assert!(out.health.contains(expected), "{t}: {}", out.health);
        }
    }
    assert!((out.bias_m_s2 - 1.5).abs() < 0.05, "{}", out.bias_m_s2);
}

/// Every axle slides; a ground-speed sensor holds the estimate until it
/// drops out for 2 s: the filter dead-reckons, says so, and its variance
/// grows every period; when the sensor returns, the variance falls again.
#[test]
fn a_ground_speed_dropout_dead_reckons_with_a_growing_variance() {
    let s = Sensors::default();
    let mut noise = Noise::new(9);
    let mut car = Car::new(30.0);
    let config = ReferenceSpeedConfig::<f64>::default();
    let mut kalman = ReferenceSpeed::new(config).expect("valid");
    let mut previous_variance = f64::INFINITY;
    for k in 0..8000 {
        let t = k as f64 * H;
        let am = car.step(-0.8, &s, &mut noise);
        let axles: Vec<f64> = (0..4).map(|i| car.v - 1.5 - 0.1 * i as f64).collect();
        let dropout = (3.0..5.0).contains(&t);
        let ground = (!dropout).then(|| car.v + noise.normal(s.ground_sd));
        let out = kalman.update(&input(&axles, Some(am), ground, None));
        // In the first period σ_v = 1 m/s makes the gate 3 m/s wide.
        if k > 0 {
            assert_eq!(out.axles_used, 0, "{t}");
        }
        assert_eq!(out.ground_speed_used, !dropout);
        assert_eq!(out.health.contains(Health::DEAD_RECKONING), dropout, "{t}");
        if t > 1.0 {
            assert!((out.speed_m_s - car.v).abs() < 0.05, "{t}");
        }
        if dropout {
            assert!(out.variance_m2_s2 > previous_variance, "{t}");
        }
        if (5.0..5.001).contains(&t) {
            assert!(
                out.variance_m2_s2 < previous_variance,
                "{t}: falls when it returns"
            );
        }
        previous_variance = out.variance_m2_s2;
    }
}

/// No tacho, no ground speed, no accelerometer: the estimate falls at
/// d_max from its last value, its σ grows by d_max·h per period, and the
/// health says there is nothing to go on. The fastest axle does the same.
#[test]
fn without_any_sensor_both_fall_back_to_the_d_max_ramp() {
    for kind in EstimatorKind::ALL {
        let mut e = estimator(kind, 4);
        let first = e.update(&ReferenceSpeedInput::axles(&[20.0; 4]));
        assert_eq!(first.speed_m_s, 20.0);
        let mut previous = first;
        for k in 1..=1000 {
            let out = e.update(&ReferenceSpeedInput::default());
            let expected = Health::DEAD_RECKONING | Health::FALLBACK_RAMP | Health::NO_MEASUREMENT;
            assert!(out.health.contains(expected), "{kind} {k}: {}", out.health);
            assert!((out.speed_m_s - (20.0 - D_MAX * H * k as f64)).abs() < 1e-9);
            assert!(
                out.axle_flags[..4]
                    .iter()
                    .all(|f| f.contains(AxleFlags::NO_READING))
            );
            if kind == EstimatorKind::Kalman {
                let growth = out.variance_m2_s2.sqrt() - previous.variance_m2_s2.sqrt();
                assert!((growth - D_MAX * H).abs() < 1e-9, "{growth}");
                assert!(out.health.contains(Health::ACCELEROMETER_MISSING));
            } else {
                // uniform on [0, v̂]
                assert!((out.variance_m2_s2 - out.speed_m_s * out.speed_m_s / 12.0).abs() < 1e-9);
            }
            previous = out;
        }
    }
}

#[test]
fn before_any_reading_the_estimate_is_a_flagged_placeholder() {
    for kind in EstimatorKind::ALL {
        let mut e = estimator(kind, 2);
        let out = e.update(&ReferenceSpeedInput {
            acceleration_m_s2: Some(-1.0),
            ..ReferenceSpeedInput::default()
        });
        assert_eq!(out.speed_m_s, 0.0);
        assert!(
            out.health
                .contains(Health::UNINITIALISED | Health::NO_MEASUREMENT)
        );
        assert!((out.variance_m2_s2 - 100.0 * 100.0 / 12.0).abs() < 1e-9);
        let out = e.update(&ReferenceSpeedInput::axles(&[12.0, 12.1]));
        assert!(!out.health.contains(Health::UNINITIALISED));
        assert!(
            (out.speed_m_s - 12.05).abs() < 0.06,
            "{kind}: {}",
            out.speed_m_s
        );
        e.reset();
        let out = e.update(&ReferenceSpeedInput::default());
        assert!(out.health.contains(Health::UNINITIALISED));
    }
}

/// Hours without a sensor: the variance is capped at max_speed², the
/// estimate rests at 0, and the first readings afterwards are taken.
#[test]
fn a_long_fallback_stays_bounded_and_recovers() {
    for kind in EstimatorKind::ALL {
        let mut e = estimator(kind, 4);
        let _ = e.update(&ReferenceSpeedInput::axles(&[30.0; 4]));
        let mut out = ReferenceSpeedOutput::default();
        for _ in 0..80_000 {
            out = e.update(&ReferenceSpeedInput::default());
            assert!(
                out.variance_m2_s2 <= 100.0 * 100.0 * (1.0 + 1e-12),
                "{kind}: {}",
                out.variance_m2_s2
            );
        }
        assert_eq!(out.speed_m_s, 0.0);
        if kind == EstimatorKind::Kalman {
            assert!(
                (out.variance_m2_s2 - 100.0 * 100.0).abs() < 1e-6,
                "capped: {}",
                out.variance_m2_s2
            );
        }
        let mut v = 12.0;
        for k in 0..10_000 {
            v -= 0.5 * H;
            let axles = [v + 0.01 * f64::from(k % 3); 4];
            out = e.update(&input(&axles, None, None, None));
        }
        assert!(
            (out.speed_m_s - v).abs() < 0.05,
            "{kind}: {} vs {v}",
            out.speed_m_s
        );
    }
}

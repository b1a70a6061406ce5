//! Issue 23: an axle its WSP holds (`ReferenceSpeedInput::held_axles`) is a
//! lower bound on v, not a measurement. Against truths written out here: a
//! car on a rail of very low adhesion whose four axles the WSP holds at a
//! slip that builds up slowly (so that the gates and the slide detector
//! follow it down), run with and without the held mask (without it the
//! filter must fail: the test can tell); a held axle that reads above v̂;
//! a released axle that rejoins only once it rolls again.

use crate::common::{Car, H, Noise, Sensors, input};

use antislip_reference_speed::{
    AxleFlags, EstimatorKind, Health, ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedInput,
    ReferenceSpeedOutput,
};

fn kalman() -> ReferenceSpeed<f64> {
    ReferenceSpeed::new(ReferenceSpeedConfig::with_kind(EstimatorKind::Kalman, 4)).expect("valid")
}

fn held(i: ReferenceSpeedInput<f64>, mask: u8) -> ReferenceSpeedInput<f64> {
    ReferenceSpeedInput {
        held_axles: mask,
        ..i
    }
}

/// What a run left: v − v̂ at the end, the largest |v̂ − v|/σ while held,
/// σ when the hold began and at the end.
#[derive(Debug)]
struct Held {
    deficit_end: f64,
    worst_sigmas: f64,
    sd_start: f64,
    sd_end: f64,
    last: ReferenceSpeedOutput<f64>,
}

/// A car at 20 m/s coasts 5 s (the filter learns b), then brakes at
/// 0.25 m/s² (the deceleration of a μ ≈ 0.03 rail) for 40 s; from the
/// brake's start its four axles are held at a slip that rises at
/// 0.3 m/s² to 0.6–1.1 m/s (one per axle), their readings v − s_i plus
/// white tacho noise (σ_y = 0.2 m/s, the filter's own); the accelerometer
/// reads v̇ + b + noise. `mask`: the held bits given while braking.
fn held_at_low_adhesion(mask: u8, seed: u64) -> Held {
    let sensors = Sensors::default();
    let mut noise = Noise::new(seed);
    let mut car = Car::new(20.0);
    car.bias = noise.normal(0.05);
    let slips = [0.6, 0.8, 0.95, 1.1];
    let mut e = kalman();
    let (mut worst, mut sd_start) = (0.0_f64, f64::NAN);
    let mut last = ReferenceSpeedOutput::default();
    for step in 0..45_000 {
        let t = step as f64 * H;
        let braking = t >= 5.0;
        let a = if braking { -0.25 } else { 0.0 };
        let am = car.step(a, &sensors, &mut noise);
        let rise = if braking { 0.3 * (t - 5.0) } else { 0.0 };
        let readings: Vec<f64> = slips
            .iter()
            .map(|s| car.v - rise.min(*s) + noise.normal(sensors.axle_sd))
            .collect();
        let bits = if braking { mask } else { 0 };
        last = e.update(&held(input(&readings, Some(am), None, None), bits));
        let sd = last.variance_m2_s2.sqrt();
        if braking {
            if sd_start.is_nan() {
                sd_start = sd;
            }
            worst = worst.max((last.speed_m_s - car.v).abs() / sd);
        }
    }
    Held {
        deficit_end: car.v - last.speed_m_s,
        worst_sigmas: worst,
        sd_start,
        sd_end: last.variance_m2_s2.sqrt(),
        last,
    }
}

/// Held: the filter dead-reckons on the accelerometer, v̂ stays inside
/// 3σ of v for the whole hold and σ grows (more than twice, below 0.3 m/s
/// after 40 s: σ_a = 0.1 m/s² white over 40 s alone gives
/// 0.1·√(40·10⁻³) = 0.02 m/s, the bias learnt over 5 s and the grade walk
/// over 200 m the rest). Not held (the mask 0): v̂ follows the held
/// wheels down by about their mean slip, 0.86 m/s, far outside 3σ.
#[test]
fn axles_held_at_a_slip_are_a_lower_bound_only() {
    for seed in 0..5 {
        let h = held_at_low_adhesion(0b1111, 2323 + seed);
        eprintln!("held, seed {seed}: {h:?}");
        assert!(h.worst_sigmas <= 3.0, "seed {seed}: {h:?}");
        assert!(h.sd_end > 2.0 * h.sd_start, "seed {seed}: {h:?}");
        assert!(
            h.sd_end < 0.3,
            "seed {seed}: a bound still worth having, {h:?}"
        );
        assert!(h.last.health.contains(Health::DEAD_RECKONING));
        assert_eq!(h.last.axles_used, 0);
        assert!(
            h.last.axle_flags[..4]
                .iter()
                .all(|f| f.contains(AxleFlags::HELD))
        );
        // The same run without the mask: the defect this rule removes.
        let blind = held_at_low_adhesion(0, 2323 + seed);
        eprintln!("not held, seed {seed}: {blind:?}");
        assert!(blind.deficit_end > 0.5, "seed {seed}: {blind:?}");
        assert!(blind.worst_sigmas > 3.0, "seed {seed}: {blind:?}");
    }
}

/// Every axle held while the filter dead-reckons on an accelerometer that
/// reads 0.25 m/s² more deceleration than there is (an offset that
/// appears with the hold, after b̂ was learnt): v̂ falls 0.25·t below v.
/// After 2 s (v̂ 0.5 m/s low) axle 0, still held, reads v (its wheel
/// rolls again): its bound v ≥ y_0 − k·σ_y (k = 3, σ_y = 0.05 m/s here,
/// so 0.15 m/s) lies above v̂, so v̂ rises to it, and no further; the
/// axles held below v̂ stay out.
#[test]
fn a_held_axle_reading_above_the_estimate_raises_it() {
    let sensors = Sensors {
        accel_sd: 0.0,
        axle_sd: 0.0,
        ..Sensors::default()
    };
    let mut config = ReferenceSpeedConfig::<f64>::with_kind(EstimatorKind::Kalman, 4);
    config.kalman.axle_noise_m_s = 0.05;
    let margin = 3.0 * 0.05;
    let mut noise = Noise::new(7);
    let mut car = Car::new(20.0);
    let mut e = ReferenceSpeed::new(config).expect("valid");
    let mut out = ReferenceSpeedOutput::default();
    let mut lowest = f64::INFINITY;
    for step in 0..10_000 {
        let t = step as f64 * H;
        let holding = t >= 5.0;
        let am = car.step(-0.25, &sensors, &mut noise) - if holding { 0.25 } else { 0.0 };
        let wheel = car.v - if holding { 1.0 } else { 0.0 };
        let first = if t >= 7.0 { car.v } else { wheel };
        let readings = [first, wheel, wheel, wheel];
        out = e.update(&held(
            input(&readings, Some(am + 1e-9 * step as f64), None, None),
            if holding { 0b1111 } else { 0 },
        ));
        if (6.99..7.0).contains(&t) {
            // dead reckoning on the offset accelerometer: about 0.5 m/s low
            let low = car.v - out.speed_m_s;
            assert!((0.4..0.6).contains(&low), "{low}");
            assert_eq!(out.axles_used, 0);
        }
        if t >= 7.0 {
            assert!(!out.axle_used(1) && !out.axle_used(2) && !out.axle_used(3));
            // never above the bound y_0 − k·σ_y
            assert!(out.speed_m_s <= car.v - margin + 1e-9, "t = {t}");
        }
        if t >= 7.5 {
            lowest = lowest.min(car.v - out.speed_m_s);
        }
    }
    // from 0.5 s after the wheel rolls again, v̂ sits just under the bound:
    // the offset pulls it down by 0.25 mm a period, the bound lifts it back
    // by its gain P/(P + σ_y²) times the gap, a balance a few cm under it
    // (dead reckoning alone would leave v̂ 1.25 m/s low at 10 s)
    assert!(
        lowest >= margin - 1e-9 && car.v - out.speed_m_s < margin + 0.05,
        "v = {}, v̂ = {}, lowest deficit {lowest}",
        car.v,
        out.speed_m_s
    );
    assert!(out.axle_flags[0].contains(AxleFlags::HELD));
}

/// Axle 0 held 0.8 m/s below v for 2 s while the others roll, then
/// released while it still reads 0.8 m/s low (its wheel spins up again
/// over 0.5 s): it stays out until it reads within the rejoin gate
/// max(min(0.2 m/s, 0.1·v̂), 0.02·v̂) (0.33 m/s at 16.5 m/s), then
/// updates again.
#[test]
fn a_released_axle_rejoins_once_it_rolls_again() {
    let sensors = Sensors {
        accel_sd: 0.0,
        axle_sd: 0.0,
        ..Sensors::default()
    };
    let mut noise = Noise::new(8);
    let mut car = Car::new(20.0);
    let mut e = kalman();
    for step in 0..9_000 {
        let t = step as f64 * H;
        let am = car.step(-0.5, &sensors, &mut noise);
        // held 0.8 m/s low from 5 to 7 s; released, it spins up over 0.5 s
        let slip = if t < 5.0 {
            0.0
        } else if t < 7.0 {
            0.8 * ((t - 5.0) / 0.1).min(1.0)
        } else {
            (0.8 * (1.0 - (t - 7.0) / 0.5)).max(0.0)
        };
        let readings = [car.v - slip, car.v, car.v, car.v];
        let mask = u8::from((5.0..7.0).contains(&t));
        let out = e.update(&held(
            input(&readings, Some(am + 1e-9 * step as f64), None, None),
            mask,
        ));
        if (5.0..7.0).contains(&t) {
            // (at 5.0 s it still reads v: as a lower bound it may update)
            assert!(slip < 0.05 || !out.axle_used(0), "t = {t}: held");
            assert!(out.axle_flags[0].contains(AxleFlags::HELD));
        }
        if t >= 7.0 {
            assert!(!out.axle_flags[0].contains(AxleFlags::HELD));
            let gate = (0.2_f64).min(0.1 * car.v).max(0.02 * car.v);
            let rolling = slip < gate - 0.01;
            let outside = slip > gate + 0.01;
            if outside {
                assert!(!out.axle_used(0), "t = {t}: slip {slip} not yet rolling");
            }
            if rolling {
                assert!(out.axle_used(0), "t = {t}: slip {slip} rolls again");
            }
        }
        assert!(out.axle_used(1) && out.axle_used(2) && out.axle_used(3));
        assert!((out.speed_m_s - car.v).abs() < 0.05, "t = {t}");
    }
}

/// The fastest-axle estimator ignores the mask (its max over the axles is
/// already a lower-bound rule), and every estimator ignores bits at and
/// beyond `axle_count`.
#[test]
fn the_mask_is_ignored_where_it_means_nothing() {
    let run = |kind: EstimatorKind, n: usize, mask: u8| {
        let mut e =
            ReferenceSpeed::new(ReferenceSpeedConfig::<f64>::with_kind(kind, n)).expect("valid");
        let mut v = 20.0;
        let mut outs = Vec::new();
        for k in 0..3000 {
            v -= 1e-3;
            let slip = if k > 500 {
                1e-3 * f64::from(k - 500)
            } else {
                0.0
            };
            let axles = [v - slip, v, v - 0.5 * slip, v];
            let i = input(&axles[..n], Some(-1.0 + 1e-9 * f64::from(k)), None, None);
            outs.push(e.update(&held(i, mask)));
        }
        outs
    };
    let fastest = EstimatorKind::FastestAxle;
    assert_eq!(run(fastest, 4, 0b1111), run(fastest, 4, 0));
    assert_eq!(
        run(EstimatorKind::Kalman, 2, 0b1111_1100),
        run(EstimatorKind::Kalman, 2, 0)
    );
    assert_ne!(
        run(EstimatorKind::Kalman, 2, 0b01),
        run(EstimatorKind::Kalman, 2, 0)
    );
}

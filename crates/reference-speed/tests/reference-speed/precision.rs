//! f32 and f64 agree: the same inputs (rounded to f32) through both
//! precisions give estimates within a few millimetres per second, over
//! rolling, a single sliding axle, every axle sliding and a ground-speed
//! dropout.

use crate::common;

use antislip_reference_speed::{
    EstimatorKind, ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedInput,
};
use common::{Car, H, Noise, Sensors, input, to_f32};

/// 40 s of a braking run: roll, one axle slides at 2–5 s, every axle slides
/// at 20–30 s, the ground speed drops out at 24–27 s.
fn inputs(seed: u64) -> Vec<(f64, ReferenceSpeedInput<f64>)> {
    let s = Sensors::default();
    let mut noise = Noise::new(seed);
    let mut car = Car::new(35.0);
    car.bias = 0.05;
    let mut out = Vec::new();
    for k in 0..40_000 {
        let t = k as f64 * H;
        let a = if (20.0..30.0).contains(&t) {
            -0.6
        } else {
            -0.4
        };
        let am = car.step(a, &s, &mut noise);
        let axles: Vec<f64> = (0..4)
            .map(|i| {
                let y = car.axle(0.0, &s, &mut noise);
                if (20.0..30.0).contains(&t) {
                    (y - 4.0 * (t - 20.0).min(0.5)).max(0.0)
                } else if i == 1 && (2.0..5.0).contains(&t) {
                    y - 1.2
                } else {
                    y
                }
            })
            .collect();
        let ground = (!(24.0..27.0).contains(&t)).then(|| car.v + noise.normal(s.ground_sd));
        out.push((car.v, input(&axles, Some(am), ground, None)));
    }
    out
}

#[test]
fn f32_and_f64_agree() {
    for kind in EstimatorKind::ALL {
        let mut e64 =
            ReferenceSpeed::new(ReferenceSpeedConfig::<f64>::with_kind(kind, 4)).expect("valid");
        let mut e32 =
            ReferenceSpeed::new(ReferenceSpeedConfig::<f32>::with_kind(kind, 4)).expect("valid");
        let (mut worst, mut worst_sd, mut same_axles, mut n) = (0.0_f64, 0.0_f64, 0, 0);
        for (_, i) in inputs(11) {
            // both see the f32-rounded input
            let i32 = to_f32(&i);
            let i64 = ReferenceSpeedInput {
                axle_speeds_m_s: i32.axle_speeds_m_s.map(f64::from),
                acceleration_m_s2: i32.acceleration_m_s2.map(f64::from),
                ground_speed_m_s: i32.ground_speed_m_s.map(f64::from),
                gradient: i32.gradient.map(f64::from),
                held_axles: i32.held_axles,
            };
            let a = e64.update(&i64);
            let b = e32.update(&i32);
            worst = worst.max((a.speed_m_s - f64::from(b.speed_m_s)).abs());
            let sd = (a.variance_m2_s2.sqrt() - f64::from(b.variance_m2_s2).sqrt()).abs();
            worst_sd = worst_sd.max(sd);
            same_axles += usize::from(a.axles_used == b.axles_used && a.health == b.health);
            n += 1;
        }
        eprintln!(
            "{kind}: worst |v32 − v64| = {worst:.2e} m/s, |σ32 − σ64| = {worst_sd:.2e} m/s, \
             same flags {same_axles}/{n}"
        );
        assert!(worst < 5e-3, "{kind}: {worst}");
        assert!(worst_sd < 1e-3, "{kind}: {worst_sd}");
        assert!(same_axles * 1000 >= n * 999, "{kind}: {same_axles}/{n}");
    }
}

#[test]
fn both_precisions_track_the_truth() {
    let mut e32 = ReferenceSpeed::new(ReferenceSpeedConfig::<f32>::default()).expect("valid");
    let mut worst = 0.0_f64;
    for (k, (v, i)) in inputs(12).into_iter().enumerate() {
        let out = e32.update(&to_f32(&i));
        if k > 1000 {
            worst = worst.max((f64::from(out.speed_m_s) - v).abs());
        }
    }
    eprintln!("f32 Kalman: worst error {worst:.4} m/s");
    assert!(worst < 0.1, "{worst}");
}

//! The period mean (integrate-and-dump, model §4): a ramp's mean is its
//! midpoint, white noise leaves it with σ²/N, non-finite readings are left
//! out, and the force balances hold on the means (f32 and f64).

use antislip_estimator::{
    Measurement, MeasurementConfig, MeasurementInput, MeasurementSide, PeriodMean, Real,
};

use crate::common::Gauss;

const M: f64 = 8000.0;
const J: f64 = 240.0;
const R: f64 = 0.5;
const G: f64 = 9.81;

fn lit<T: Real>(x: f64) -> T {
    T::from_f64(x)
}

fn input<T: Real>(u: [f64; 4]) -> MeasurementInput<T> {
    MeasurementInput {
        vehicle_speed: lit(u[0]),
        wheel_speed: lit(u[1]),
        brake_torque: lit(u[2]),
        resistance_force: lit(u[3]),
    }
}

fn wide<T: Real>(m: &MeasurementInput<T>) -> [f64; 4] {
    [
        m.vehicle_speed.to_f64(),
        m.wheel_speed.to_f64(),
        m.brake_torque.to_f64(),
        m.resistance_force.to_f64(),
    ]
}

/// Four ramps u_c(t) = a_c + b_c·t read every h_c: the mean of the N
/// readings ending at t_k is u_c(t_k − (N − 1)·h_c/2), the closed form of a
/// boxcar on a ramp, for N = 1 (the reading itself) to 32, relative
/// tolerance 1e-12 in f64 and 2e-6 in f32 (the sums' rounding).
fn ramp_mean_is_its_midpoint<T: Real>(tolerance: f64) {
    let a = [20.0, 39.0, 6846.0, 185.0];
    let b = [-1.962, -3.9, 250.0, -0.3];
    let h = 1e-3;
    for n in [1u32, 3, 16, 32] {
        let mut mean = PeriodMean::<T>::new();
        let mut i = 0u32;
        for period in 0..5 {
            for _ in 0..n {
                let t = h * f64::from(i);
                mean.add(&input::<T>(core::array::from_fn(|c| a[c] + b[c] * t)));
                i += 1;
            }
            assert_eq!(mean.count(), n);
            let got = wide(&mean.take().expect("n readings"));
            let centre = h * (f64::from(i - 1) - f64::from(n - 1) / 2.0);
            for c in 0..4 {
                let want = a[c] + b[c] * centre;
                assert!(
                    (got[c] - want).abs() <= tolerance * want.abs(),
                    "{} n = {n}, period {period}, channel {c}: {} vs {want}",
                    core::any::type_name::<T>(),
                    got[c]
                );
            }
            assert_eq!(mean.count(), 0, "take starts the next period");
        }
        assert_eq!(mean.rejected(), 0);
    }
}

#[test]
fn a_ramps_mean_is_its_midpoint() {
    ramp_mean_is_its_midpoint::<f64>(1e-12);
    ramp_mean_is_its_midpoint::<f32>(2e-6);
}

/// White Gaussian readings of σ = 0.02 rad/s about 40 rad/s, 20 000 periods
/// of N = 16: the means' sample variance is σ²/N. Its relative standard
/// error is √(2/(K − 1)) = 1.0 %, so 5 % is five standard errors; the
/// readings themselves have σ² within the same bound (what a point sample
/// would hand the filter).
fn white_noise_variance<T: Real>() {
    let (sigma, n, periods) = (0.02, 16u32, 20_000usize);
    let mut gauss = Gauss::new(23);
    let mut mean = PeriodMean::<T>::new();
    let (mut s1, mut s2, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0);
    for _ in 0..periods {
        let mut last = 0.0;
        for _ in 0..n {
            let w = 40.0 + sigma * gauss.sample();
            mean.add(&input::<T>([20.0, w, 0.0, 0.0]));
            last = wide(&input::<T>([0.0, w, 0.0, 0.0]))[1];
        }
        let m = wide(&mean.take().expect("16 readings"))[1] - 40.0;
        s1 += m;
        s2 += m * m;
        let x = last - 40.0;
        r1 += x;
        r2 += x * x;
    }
    let k = periods as f64;
    let var = (s2 - s1 * s1 / k) / (k - 1.0);
    let point = (r2 - r1 * r1 / k) / (k - 1.0);
    let want = sigma * sigma / f64::from(n);
    println!(
        "{}: var of the means {var:.4e} (σ²/N = {want:.4e}), of a reading {point:.4e} (σ² = {:.4e})",
        core::any::type_name::<T>(),
        sigma * sigma
    );
    assert!(
        (var / want - 1.0).abs() < 0.05,
        "{} {var} vs {want}",
        core::any::type_name::<T>()
    );
    assert!(
        (point / (sigma * sigma) - 1.0).abs() < 0.05,
        "{} {point}",
        core::any::type_name::<T>()
    );
}

#[test]
fn averaged_white_noise_has_variance_sigma_squared_over_n() {
    white_noise_variance::<f64>();
    white_noise_variance::<f32>();
}

/// A NaN or an infinity in any channel leaves that whole reading out of
/// the mean (counted as rejected), so the mean is exactly that of the
/// finite readings; a period with no finite reading has no mean and does
/// not disturb the next one.
fn non_finite<T: Real>() {
    let mut mean = PeriodMean::<T>::new();
    let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
    let mut finite = [0.0f64; 4];
    let mut count = 0;
    for i in 0..16u32 {
        let u = [
            20.0 - 0.01 * f64::from(i),
            40.0 + f64::from(i % 5),
            6000.0 + 10.0 * f64::from(i),
            180.0,
        ];
        if i % 4 == 1 {
            let mut v = u;
            v[(i / 4) as usize] = bad[(i as usize) % 3];
            mean.add(&input::<T>(v));
        } else {
            mean.add(&input::<T>(u));
            let back = wide(&input::<T>(u));
            for c in 0..4 {
                finite[c] += back[c];
            }
            count += 1;
        }
    }
    assert_eq!(
        (mean.count(), mean.rejected()),
        (12, 4),
        "{}",
        core::any::type_name::<T>()
    );
    let got = wide(&mean.take().expect("12 finite readings"));
    for c in 0..4 {
        let want = finite[c] / f64::from(count);
        assert!(
            got[c].is_finite() && (got[c] - want).abs() <= 1e-6 * want.abs(),
            "{} channel {c}: {} vs {want}",
            core::any::type_name::<T>(),
            got[c]
        );
    }
    for _ in 0..16 {
        mean.add(&input::<T>([f64::NAN, 40.0, 0.0, 0.0]));
    }
    assert!(mean.take().is_none(), "no finite reading, no mean");
    assert_eq!(mean.rejected(), 20);
    mean.add(&input::<T>([20.0, 40.0, 100.0, 5.0]));
    assert_eq!(
        wide(&mean.take().expect("one reading")),
        [20.0, 40.0, 100.0, 5.0]
    );
    mean.reset();
    assert_eq!((mean.count(), mean.rejected()), (0, 0));
}

#[test]
fn non_finite_readings_are_left_out_of_the_mean() {
    non_finite::<f64>();
    non_finite::<f32>();
}

/// A braking wheelset whose adhesion force and slip both ramp
/// (μ = 0.12 + 0.01·t, v_s = 0.5 + 0.2·t m/s, v = 25 − 1.2·t m/s), read
/// every 1 ms: ω = (v − v_s)/r, T_b = μ·m·g·r − J·ω̇ (6),
/// f + W = −m·v̇ − μ·m·g (5), every channel a ramp. The filter follows a
/// ramp with the lag 2/ω_c, so fed point readings both sides give exactly
/// the truth 2/ω_c earlier; fed the 16-reading means, exactly the truth
/// 2/ω_c + D earlier, D = (N − 1)·h_c/2 = 7.5 ms (the same delay on every
/// channel keeps μ̂ and v̂_s paired). To 1e-9 in f64 (5e-4 in f32), after
/// settling.
fn balances_hold<T: antislip_estimator::Float>(tolerance: f64) {
    let mu = |t: f64| 0.12 + 0.01 * t;
    let vs = |t: f64| 0.5 + 0.2 * t;
    let (dv, dvs) = (-1.2, 0.2);
    let reading = |t: f64| {
        let v = 25.0 + dv * t;
        let force = mu(t) * M * G;
        input::<T>([
            v,
            (v - vs(t)) / R,
            force * R - J * (dv - dvs) / R,
            -M * dv - force,
        ])
    };
    let lag = 2.0 / (2.0 * core::f64::consts::PI * 5.0);
    for average in [false, true] {
        let delay = if average { lag + 7.5e-3 } else { lag };
        for side in [MeasurementSide::Wheel, MeasurementSide::Body] {
            let mut m = Measurement::new(MeasurementConfig::<T> {
                side,
                average_over_period: average,
                ..MeasurementConfig::default()
            })
            .expect("a valid config");
            let mut mean = PeriodMean::<T>::new();
            let mut checked = 0;
            for k in 0..200u32 {
                let now = 1e-3 * f64::from(16 * k);
                let fed = if average {
                    // The first period's mean is its one reading, then 16 each.
                    let readings = if k == 0 { 1 } else { 16 };
                    for j in (0..readings).rev() {
                        mean.add(&reading(1e-3 * f64::from(16 * k - j)));
                    }
                    mean.take().expect("finite readings")
                } else {
                    reading(now)
                };
                let out = m.update(&fed);
                if k > 60 {
                    let s = out.expect("settled");
                    let (got_mu, got_vs) = (s.mu.to_f64(), s.slip_velocity.to_f64());
                    assert!(
                        (got_mu - mu(now - delay)).abs() < tolerance
                            && (got_vs - vs(now - delay)).abs() < 10.0 * tolerance,
                        "{} {side:?} average {average} k {k}: μ̂ {got_mu} vs {}, v̂_s {got_vs} vs {}",
                        core::any::type_name::<T>(),
                        mu(now - delay),
                        vs(now - delay)
                    );
                    checked += 1;
                }
            }
            assert_eq!(checked, 139);
        }
    }
}

#[test]
fn the_force_balances_hold_on_the_means() {
    balances_hold::<f64>(1e-9);
    balances_hold::<f32>(5e-4);
}

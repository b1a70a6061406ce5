//! The consistency test: over 100 seeded runs of a rolling car whose
//! sensors follow the filter's noise model, the normalised estimation error
//! squared ε = eᵀ·P⁻¹·e of the two states (v, b) averages to a value inside
//! the 95 % two-sided interval of χ²(2·100)/100 (Bar-Shalom, Li,
//! Kirubarajan, "Estimation with Applications to Tracking and Navigation",
//! 2001, §5.4.2).

use crate::common;

use antislip_reference_speed::{
    EstimatorKind, ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedOutput,
};
use common::{Car, H, Noise, Sensors, input};

/// The 2.5 % and 97.5 % quantiles of χ²(200), divided by 100 (computed by
/// bisection on the regularised incomplete gamma function: 162.728 and
/// 241.058, as chi-square tables give them).
const BOUNDS: (f64, f64) = (1.627_28, 2.410_58);

const RUNS: u64 = 100;
/// The instants [s] at which ε is taken.
const CHECKS: [f64; 3] = [2.0, 5.0, 10.0];

/// ε of one output against the truth.
fn nees(out: &ReferenceSpeedOutput<f64>, car: &Car) -> f64 {
    let e = [out.speed_m_s - car.v, out.bias_m_s2 - car.bias];
    let (a, b, d) = (
        out.variance_m2_s2,
        out.speed_bias_covariance_m2_s3,
        out.bias_variance_m2_s4,
    );
    let det = a * d - b * b;
    assert!(det > 0.0, "P not positive definite: {a} {b} {d}");
    (d * e[0] * e[0] - 2.0 * b * e[0] * e[1] + a * e[1] * e[1]) / det
}

/// The mean ε at each instant of `CHECKS` over the runs, for `axles` rolling
/// axles and, if `ground`, a ground-speed sensor.
fn mean_nees(axles: usize, ground: bool, sensors: Sensors) -> [f64; 3] {
    // The truth here has white tacho noise only, no creep (its axles roll
    // unbraked) and no gradient: the creep and gradient terms of the model,
    // which it does not have, are off (`creep.rs` tests them against a
    // truth that creeps).
    let mut config = ReferenceSpeedConfig::<f64>::with_kind(EstimatorKind::Kalman, axles);
    config.kalman.creep_per_acceleration_s = 0.0;
    config.kalman.grade_walk_m_s2_per_sqrt_m = 0.0;
    let sigma_b0 = config.kalman.initial_bias_sd_m_s2;
    let mut sums = [0.0; 3];
    for run in 0..RUNS {
        let mut noise = Noise::new(1000 + run);
        let mut car = Car::new(noise.uniform(15.0, 30.0));
        car.bias = noise.normal(sigma_b0);
        let amplitude = noise.uniform(0.0, 0.5);
        let period = noise.uniform(3.0, 10.0);
        let phase = noise.uniform(0.0, std::f64::consts::TAU);
        let mean = noise.uniform(-0.5, 0.3);
        let mut estimator = ReferenceSpeed::new(config).expect("valid");
        let mut next = 0;
        let steps = (CHECKS[2] / H).round() as usize;
        for k in 1..=steps {
            let t = k as f64 * H;
            let a = mean + amplitude * (std::f64::consts::TAU * t / period + phase).sin();
            let am = car.step(a, &sensors, &mut noise);
            let readings: Vec<f64> = (0..axles)
                .map(|_| car.axle(0.0, &sensors, &mut noise))
                .collect();
            let z = ground.then(|| car.v + noise.normal(sensors.ground_sd));
            let out = estimator.update(&input(&readings, Some(am), z, None));
            if k == (CHECKS[next] / H).round() as usize {
                sums[next] += nees(&out, &car);
                next += 1;
            }
        }
    }
    sums.map(|s| s / RUNS as f64)
}

fn check(name: &str, means: [f64; 3]) {
    for (t, m) in CHECKS.iter().zip(means) {
        eprintln!("{name}: mean NEES at {t} s = {m:.3} (95 % bounds {BOUNDS:?})");
        assert!(
            (BOUNDS.0..=BOUNDS.1).contains(&m),
            "{name}: mean NEES {m} at {t} s outside {BOUNDS:?}"
        );
    }
}

#[test]
fn four_rolling_axles_and_an_accelerometer_are_consistent() {
    check("4 axles", mean_nees(4, false, Sensors::default()));
}

#[test]
fn two_axles_a_ground_speed_sensor_and_an_accelerometer_are_consistent() {
    check("2 axles + ground", mean_nees(2, true, Sensors::default()));
}

/// The same test fails when the truth is noisier than the filter believes:
/// it can tell a consistent filter from an overconfident one.
#[test]
fn an_overconfident_filter_fails_the_test() {
    let noisy = Sensors {
        accel_sd: 0.3,
        bias_walk: 1e-3,
        ..Sensors::default()
    };
    let means = mean_nees(4, false, noisy);
    eprintln!("overconfident: {means:?}");
    assert!(means.iter().all(|&m| m > BOUNDS.1), "{means:?}");
}

//! An independent truth for the tests: a car whose speed is integrated
//! exactly over each period at a piecewise-constant acceleration, seeded
//! Gaussian sensor noise, and the sensor models of model §9–§10 written out
//! here (not taken from the crate).
#![allow(dead_code)]

use antislip_reference_speed::{
    MAX_AXLES, ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedInput, ReferenceSpeedOutput,
};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

/// The control period [s] of every test.
pub const H: f64 = 1e-3;
/// g [m/s²], model §1.
pub const G: f64 = 9.81;

/// Seeded Gaussian noise.
pub struct Noise(Pcg64Mcg);

impl Noise {
    pub fn new(seed: u64) -> Self {
        Self(Pcg64Mcg::seed_from_u64(seed))
    }

    /// A draw of N(0, sd²).
    pub fn normal(&mut self, sd: f64) -> f64 {
        let z: f64 = StandardNormal.sample(&mut self.0);
        sd * z
    }

    /// A draw of U(lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u: f64 = rand::RngExt::random(&mut self.0);
        lo + (hi - lo) * u
    }
}

/// The sensors' noise: the defaults of the crate's `KalmanConfig`, so the
/// filter's model is the truth's.
#[derive(Clone, Copy)]
pub struct Sensors {
    /// σ_y [m/s].
    pub axle_sd: f64,
    /// σ_a [m/s²].
    pub accel_sd: f64,
    /// σ_g [m/s].
    pub ground_sd: f64,
    /// σ_b [m/s²/√s].
    pub bias_walk: f64,
}

impl Default for Sensors {
    fn default() -> Self {
        Self {
            axle_sd: 0.2,
            accel_sd: 0.1,
            ground_sd: 0.05,
            bias_walk: 1e-4,
        }
    }
}

/// The car: speed, accelerometer bias, gradient.
#[derive(Clone, Copy)]
pub struct Car {
    /// v [m/s].
    pub v: f64,
    /// b [m/s²]: the accelerometer's true bias.
    pub bias: f64,
    /// tan θ [–], positive uphill.
    pub grade: f64,
}

impl Car {
    pub fn new(v: f64) -> Self {
        Self {
            v,
            bias: 0.0,
            grade: 0.0,
        }
    }

    /// Moves the car through one period at acceleration `a` [m/s²] (the
    /// true v̇) and returns that period's accelerometer reading
    /// a_m = v̇ + g·sin θ + b + noise; the bias then walks.
    pub fn step(&mut self, a: f64, s: &Sensors, noise: &mut Noise) -> f64 {
        let sin = self.grade / (1.0 + self.grade * self.grade).sqrt();
        let reading = a + G * sin + self.bias + noise.normal(s.accel_sd);
        self.v = (self.v + H * a).max(0.0);
        self.bias += noise.normal(s.bias_walk * H.sqrt());
        reading
    }

    /// A rolling axle's reading r̂·ω̃ [m/s]: v/(1 + δ) for a radius
    /// r = r̂·(1 + δ), plus noise.
    pub fn axle(&self, delta: f64, s: &Sensors, noise: &mut Noise) -> f64 {
        self.v / (1.0 + delta) + noise.normal(s.axle_sd)
    }
}

/// An input of `n` axle readings, an optional accelerometer, ground speed
/// and gradient.
pub fn input(
    axles: &[f64],
    accel: Option<f64>,
    ground: Option<f64>,
    grade: Option<f64>,
) -> ReferenceSpeedInput<f64> {
    ReferenceSpeedInput {
        acceleration_m_s2: accel,
        ground_speed_m_s: ground,
        gradient: grade,
        ..ReferenceSpeedInput::axles(axles)
    }
}

/// The same input in f32.
pub fn to_f32(i: &ReferenceSpeedInput<f64>) -> ReferenceSpeedInput<f32> {
    ReferenceSpeedInput {
        axle_speeds_m_s: i.axle_speeds_m_s.map(|v| v as f32),
        acceleration_m_s2: i.acceleration_m_s2.map(|v| v as f32),
        ground_speed_m_s: i.ground_speed_m_s.map(|v| v as f32),
        gradient: i.gradient.map(|v| v as f32),
        held_axles: i.held_axles,
    }
}

/// An estimator of `kind` with the default configuration and `n` axles.
pub fn estimator(kind: antislip_reference_speed::EstimatorKind, n: usize) -> ReferenceSpeed<f64> {
    ReferenceSpeed::new(ReferenceSpeedConfig::with_kind(kind, n)).expect("default is valid")
}

/// Whether output `out` used exactly the axles of `mask`.
pub fn used(out: &ReferenceSpeedOutput<f64>) -> Vec<usize> {
    (0..MAX_AXLES).filter(|&i| out.axle_used(i)).collect()
}

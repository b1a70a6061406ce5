//! A small wheelset plant for the tests (model §2 without resistance,
//! explicit Euler at 0.1 ms) and a closed loop that records what the unit
//! was given and returned.

#![allow(dead_code)]

use antislip_wsp::{
    AdhesionCurve, AntiSlipUnit, DoubleExponential, Oracle, Sample, Scalar, UnitConfig, UnitInput,
    UnitOutput,
};

/// Paper Table 3.
pub const MASS: f64 = 8000.0;
pub const INERTIA: f64 = 240.0;
pub const RADIUS: f64 = 0.5;
pub const GRAVITY: f64 = 9.81;

/// `x` as `T`.
pub fn lit<T: Scalar>(x: f64) -> T {
    <T as antislip_estimator::Real>::from_f64(x)
}

/// `x` as `f64`.
pub fn wide<T: Scalar>(x: T) -> f64 {
    antislip_estimator::Real::to_f64(x)
}

/// The rail: dry, then wet from `change_s`.
pub fn surface(t: f64, change_s: f64) -> DoubleExponential<f64> {
    if t < change_s {
        antislip_adhesion::Preset::Dry.curve()
    } else {
        antislip_adhesion::Preset::Wet.curve()
    }
}

/// v [m/s], ω [rad/s].
#[derive(Debug, Clone, Copy)]
pub struct Wheelset {
    pub speed: f64,
    pub wheel_speed: f64,
}

impl Wheelset {
    /// Rolling at `speed`.
    pub fn rolling(speed: f64) -> Self {
        Self {
            speed,
            wheel_speed: speed / RADIUS,
        }
    }

    pub fn slip(&self) -> f64 {
        self.speed - RADIUS * self.wheel_speed
    }

    /// One control period of 1 ms under `torque` [N·m] on `curve`, as ten
    /// Euler steps; the wheel never turns backwards.
    pub fn step(&mut self, torque: f64, curve: &DoubleExponential<f64>) {
        for _ in 0..10 {
            let force = curve.mu(self.slip()) * MASS * GRAVITY;
            let dv = -force / MASS;
            let dw = (force * RADIUS - torque) / INERTIA;
            self.speed += 1e-4 * dv;
            self.wheel_speed = (self.wheel_speed + 1e-4 * dw).max(0.0);
        }
    }
}

/// The ideal measurement of the test plant: its true (v_s, μ).
pub struct PlantOracle {
    pub sample: Sample<f64>,
    pub asked: u32,
}

impl<T: Scalar> Oracle<T> for PlantOracle {
    fn ideal_sample(&mut self) -> Option<Sample<T>> {
        self.asked += 1;
        Some(Sample::new(
            lit(self.sample.slip_velocity),
            lit(self.sample.mu),
        ))
    }
}

/// One recorded control period.
#[derive(Debug, Clone, Copy)]
pub struct Period<T> {
    pub input: UnitInput<T>,
    /// The ideal sample the oracle gave (if asked).
    pub sample: Sample<T>,
    pub output: UnitOutput<T>,
}

/// Runs `periods` control periods of emergency braking from 20 m/s with
/// the unit in precision `T` closing the loop on the test plant (dry, wet
/// from 1 s), and records every period.
pub fn closed_loop<T: Scalar>(config: UnitConfig<T>, periods: usize) -> Vec<Period<T>> {
    let mut unit = AntiSlipUnit::new(config).expect("valid config");
    let mut plant = Wheelset::rolling(20.0);
    let mut log = Vec::with_capacity(periods);
    for k in 0..periods {
        let t = k as f64 * 1e-3;
        let curve = surface(t, 1.0);
        let truth = Sample::new(plant.slip(), curve.mu(plant.slip()));
        let input = UnitInput {
            wheel_speed_rad_s: lit(plant.wheel_speed),
            vehicle_speed_m_s: lit(plant.speed),
            vehicle_speed_bound_m_s: None,
            demand_torque_n_m: T::infinity(),
            applied_torque_n_m: None,
            resistance_force_n: lit(150.0 + 0.5 * plant.speed),
        };
        let mut oracle = PlantOracle {
            sample: truth,
            asked: 0,
        };
        let output = unit.update_with(&input, &mut oracle);
        log.push(Period {
            input,
            sample: Sample::new(lit(truth.slip_velocity), lit(truth.mu)),
            output,
        });
        plant.step(wide(output.torque_n_m), &curve);
    }
    log
}

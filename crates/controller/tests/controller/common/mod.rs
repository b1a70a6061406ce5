//! Shared test helpers: the surrogate ṡ = (r/J)·T − Φ and a wheelset plant.
#![allow(dead_code)]

use antislip_controller::{
    Controller, ControllerConfig, ControllerInput, ControllerKind, ControllerOutput, Discretisation,
};

pub const G: f64 = 9.81;

/// A configuration for the surrogate tests: paper plant and gains, a torque
/// limit far away so only the discretisation shows, fail-safe off.
pub fn surrogate_config(
    kind: ControllerKind,
    discretisation: Discretisation,
) -> ControllerConfig<f64> {
    ControllerConfig {
        torque_max: 1e9,
        failsafe_release_time: f64::INFINITY,
        ..ControllerConfig::with_kind(kind, discretisation)
    }
}

/// The surrogate of model §6 with a known constant Φ: ṡ = (r/J)·T − Φ,
/// integrated exactly between control updates (T is held, so ṡ is constant).
pub struct Surrogate {
    pub s: f64,
    /// The true Φ [m/s²].
    pub phi: f64,
    /// What the controller is told: F̂_a and f + W (its Φ̂).
    pub adhesion_force: f64,
    pub resistance_force: f64,
    pub r_over_j: f64,
    pub h: f64,
}

impl Surrogate {
    /// A surrogate whose Φ equals the controller's Φ̂ plus `disturbance`.
    /// F̂_a = 3 MN makes Φ ≈ 3500 m/s², large enough that even the explicit
    /// super-twisting swings keep the torque positive (no saturation).
    pub fn new(config: &ControllerConfig<f64>, s0: f64, disturbance: f64) -> Self {
        let p = config.plant;
        let adhesion_force = 3.0e6;
        let resistance_force = 500.0;
        let phi_hat = (adhesion_force + resistance_force) * (1.0 / p.mass)
            + adhesion_force * (p.radius * p.radius / p.inertia);
        Self {
            s: s0,
            phi: phi_hat + disturbance,
            adhesion_force,
            resistance_force,
            r_over_j: p.radius / p.inertia,
            h: config.period,
        }
    }

    pub fn input(&self) -> ControllerInput<f64> {
        ControllerInput {
            slip_velocity: self.s,
            reference: 0.0,
            reference_rate: 0.0,
            adhesion_force: self.adhesion_force,
            resistance_force: self.resistance_force,
            demand_torque: 1e9,
            vehicle_speed: 20.0,
            vehicle_speed_bound: None,
            wheel_speed: 40.0,
        }
    }

    pub fn advance(&mut self, torque: f64) {
        self.s += self.h * (self.r_over_j * torque - self.phi);
    }

    /// Runs `n` periods; returns (s before each update, output of each).
    pub fn run(
        &mut self,
        controller: &mut Controller<f64>,
        n: usize,
    ) -> Vec<(f64, ControllerOutput<f64>)> {
        (0..n)
            .map(|_| {
                let s = self.s;
                let out = controller.update(&self.input());
                self.advance(out.torque);
                (s, out)
            })
            .collect()
    }
}

/// A rational adhesion curve with its peak μ_p at v*: μ = 2μ_p·v·v*/(v² + v*²)
/// (odd, only IEEE operations).
#[derive(Clone, Copy)]
pub struct Rational {
    pub peak: f64,
    pub optimum: f64,
}

impl Rational {
    pub fn mu(&self, vs: f64) -> f64 {
        2.0 * self.peak * vs * self.optimum / (vs * vs + self.optimum * self.optimum)
    }
}

/// The corrected wheelset of model §2 (no resistance): m v̇ = −F_a,
/// J ω̇ = F_a r − T_b, ω ≥ 0, integrated by RK4.
pub struct Wheelset {
    pub v: f64,
    pub omega: f64,
    pub mass: f64,
    pub inertia: f64,
    pub radius: f64,
    pub curve: Rational,
}

impl Wheelset {
    pub fn new(config: &ControllerConfig<f64>, v0: f64, curve: Rational) -> Self {
        Self {
            v: v0,
            omega: v0 / config.plant.radius,
            mass: config.plant.mass,
            inertia: config.plant.inertia,
            radius: config.plant.radius,
            curve,
        }
    }

    pub fn slip(&self) -> f64 {
        self.v - self.radius * self.omega
    }

    pub fn adhesion_force(&self) -> f64 {
        self.curve.mu(self.slip()) * self.mass * G
    }

    fn derivative(&self, v: f64, omega: f64, torque: f64) -> (f64, f64) {
        let fa = self.curve.mu(v - self.radius * omega) * self.mass * G;
        let dv = -fa / self.mass;
        let mut domega = (fa * self.radius - torque) / self.inertia;
        if omega <= 0.0 && domega < 0.0 {
            domega = 0.0; // locked
        }
        (dv, domega)
    }

    pub fn step(&mut self, torque: f64, dt: f64) {
        let (v, w) = (self.v, self.omega);
        let (a1, b1) = self.derivative(v, w, torque);
        let (a2, b2) = self.derivative(v + 0.5 * dt * a1, w + 0.5 * dt * b1, torque);
        let (a3, b3) = self.derivative(v + 0.5 * dt * a2, w + 0.5 * dt * b2, torque);
        let (a4, b4) = self.derivative(v + dt * a3, w + dt * b3, torque);
        self.v = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        self.omega = (w + dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)).max(0.0);
    }

    /// The ideal measurement of model §4, the true force as the estimate.
    pub fn input(&self, reference: f64, demand: f64) -> ControllerInput<f64> {
        ControllerInput {
            slip_velocity: self.slip(),
            reference,
            reference_rate: 0.0,
            adhesion_force: self.adhesion_force(),
            resistance_force: 0.0,
            demand_torque: demand,
            vehicle_speed: self.v,
            vehicle_speed_bound: None,
            wheel_speed: self.omega,
        }
    }
}

/// Total variation of a sequence.
pub fn total_variation(xs: &[f64]) -> f64 {
    xs.windows(2).map(|w| (w[1] - w[0]).abs()).sum()
}

//! The wheelset braking model of model §2 (sign-corrected) and its RK4 step.

use antislip_adhesion::Peak;

use crate::track::Surface;
use crate::vehicle::held_mu;

/// Mechanical parameters of the single-wheelset model (model §1, paper Table 3).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WheelsetParams {
    /// m \[kg\]: mass carried by the wheelset, also its normal load (8000).
    pub mass_kg: f64,
    /// J [kg·m²]: wheelset rotational inertia (240).
    pub inertia_kg_m2: f64,
    /// r \[m\]: wheel radius (0.5).
    pub radius_m: f64,
    /// g [m/s²]: gravity (9.81).
    pub gravity_m_s2: f64,
    /// l_t \[m\]: train length, for the curve resistance (136).
    pub train_length_m: f64,
}

impl Default for WheelsetParams {
    fn default() -> Self {
        Self {
            mass_kg: 8000.0,
            inertia_kg_m2: 240.0,
            radius_m: 0.5,
            gravity_m_s2: 9.81,
            train_length_m: 136.0,
        }
    }
}

impl WheelsetParams {
    /// Normal load m·g \[N\].
    pub fn normal_load(&self) -> f64 {
        self.mass_kg * self.gravity_m_s2
    }
}

/// Running resistance f = μ0 + μ1·v + μ2·v² \[N\] (7), Davis form, for v > 0:
/// the car crate's type, which the plant (the truth) and the car's brake
/// control (its nominal model) share.
///
/// Defaults: the OSRD commuter train (390 t: A = 3003 N, B = 129.2 N/(m/s),
/// C = 8.59 N/(m/s)², docs/references.md) scaled by mass to one 8000 kg
/// wheelset's share (× 8000/390000).
pub type RunningResistance = antislip_car::RunningResistance<f64>;

/// The plant state: position x \[m\], vehicle speed v [m/s], wheel speed ω [rad/s].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantState {
    /// x \[m\]: position along the track.
    pub position: f64,
    /// v [m/s]: vehicle (body) speed.
    pub speed: f64,
    /// ω [rad/s]: wheel angular speed, never negative.
    pub wheel_speed: f64,
}

impl PlantState {
    /// v_s = v − r·ω [m/s] (1).
    pub fn slip_velocity(&self, radius: f64) -> f64 {
        self.speed - radius * self.wheel_speed
    }

    fn axpy(&self, k: f64, d: &PlantState) -> PlantState {
        PlantState {
            position: self.position + k * d.position,
            speed: self.speed + k * d.speed,
            wheel_speed: self.wheel_speed + k * d.wheel_speed,
        }
    }
}

/// The inputs held constant over one plant step.
#[derive(Debug, Clone, Copy)]
pub struct PlantInput<'a> {
    /// T_b [N·m]: applied brake torque, ≥ 0.
    pub brake_torque: f64,
    /// W \[N\]: curve resistance.
    pub curve_resistance: f64,
    /// The rail surface under the wheel.
    pub surface: &'a Surface,
}

/// Forces of one evaluation, for logging and the momentum balance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Forces {
    /// μ(v_s) [–]: adhesion coefficient.
    pub mu: f64,
    /// F_a = μ·m·g \[N\] (8): adhesion force.
    pub adhesion: f64,
    /// f \[N\]: running resistance.
    pub running_resistance: f64,
    /// W \[N\]: curve resistance.
    pub curve_resistance: f64,
}

/// The wheelset model (model §2):
///
/// ẋ = v; m·v̇ = −F_a − f − W (5); J·ω̇ = F_a·r − T_b (6, sign corrected);
/// F_a = μ(v_s)·m·g (8).
///
/// Wheel lock: ω never goes negative; at ω = 0 with T_b ≥ F_a·r the wheel
/// stays locked (ω̇ = 0). A stopped wheel (ω = 0) below the curve's peak
/// slip (v < v_s*) holds: the rail gives T_b/r, at least μ(v)·m·g and at most
/// μ*·m·g (the standstill rule of [`Vehicle::derivative`](crate::Vehicle),
/// so the case n = 1 of the car is this plant bit for bit). Standstill: at
/// v ≤ 0 nothing moves the vehicle (level track).
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    /// Mechanical parameters.
    pub wheelset: WheelsetParams,
    /// Running resistance (7).
    pub resistance: RunningResistance,
}

impl Plant {
    /// The forces at `state` under `input`.
    pub fn forces(&self, state: &PlantState, input: &PlantInput<'_>) -> Forces {
        let w = &self.wheelset;
        let moving = state.speed > 0.0;
        let speed = state.speed.max(0.0);
        let mut mu = input.surface.mu(state.slip_velocity(w.radius_m), speed);
        if state.wheel_speed <= 0.0 {
            // The standstill rule of `Vehicle::derivative`: a stopped wheel
            // below the peak slip holds up to the peak.
            mu = held_mu(
                mu,
                input.surface.peak(speed),
                speed,
                input.brake_torque / (w.radius_m * w.normal_load()),
            );
        }
        Forces {
            mu,
            adhesion: mu * w.normal_load(),
            running_resistance: self.resistance.force(state.speed),
            curve_resistance: if moving { input.curve_resistance } else { 0.0 },
        }
    }

    /// The state derivative at `state` under `input`, written into `dx`.
    pub fn derivative(&self, state: &PlantState, input: &PlantInput<'_>, dx: &mut PlantState) {
        let w = &self.wheelset;
        let f = self.forces(state, input);
        dx.position = state.speed.max(0.0);
        dx.speed = if state.speed > 0.0 {
            -(f.adhesion + f.running_resistance + f.curve_resistance) / w.mass_kg
        } else {
            0.0
        };
        let spin = f.adhesion * w.radius_m - input.brake_torque;
        dx.wheel_speed = if state.wheel_speed <= 0.0 && spin <= 0.0 {
            0.0 // locked: static brake torque holds the wheel
        } else {
            spin / w.inertia_kg_m2
        };
    }

    /// One classic RK4 step of `dt` \[s\], stages on the stack, then the
    /// constraints (ω ≥ 0, v ≥ 0).
    pub fn step(&self, state: &PlantState, input: &PlantInput<'_>, dt: f64) -> PlantState {
        let mut k1 = PlantState::default();
        let mut k2 = PlantState::default();
        let mut k3 = PlantState::default();
        let mut k4 = PlantState::default();
        self.derivative(state, input, &mut k1);
        self.derivative(&state.axpy(0.5 * dt, &k1), input, &mut k2);
        self.derivative(&state.axpy(0.5 * dt, &k2), input, &mut k3);
        self.derivative(&state.axpy(dt, &k3), input, &mut k4);
        let mut next = PlantState {
            position: state.position
                + dt / 6.0 * (k1.position + 2.0 * k2.position + 2.0 * k3.position + k4.position),
            speed: state.speed + dt / 6.0 * (k1.speed + 2.0 * k2.speed + 2.0 * k3.speed + k4.speed),
            wheel_speed: state.wheel_speed
                + dt / 6.0
                    * (k1.wheel_speed
                        + 2.0 * k2.wheel_speed
                        + 2.0 * k3.wheel_speed
                        + k4.wheel_speed),
        };
        next.wheel_speed = next.wheel_speed.max(0.0);
        next.speed = next.speed.max(0.0);
        next
    }

    /// The true optimum of `surface` at `state`'s speed.
    pub fn true_peak(&self, surface: &Surface, state: &PlantState) -> Peak<f64> {
        surface.peak(state.speed.max(0.0))
    }
}

//! The paper's single wheelset (model §2, sign-corrected) as its own small
//! API: the one-axle car of [`Vehicle`], stepped by the car's RK4 (one
//! stepper over one system).

use antislip_adhesion::Peak;

use crate::track::Surface;
use crate::vehicle::{
    AxleContact, Grade, MAX_AXLES, RunningResistance, Vehicle, VehicleInput, VehicleState,
    WheelsetParams,
};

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

    /// The one-axle car's state.
    fn car(&self) -> VehicleState {
        let mut wheel_speeds = [0.0; MAX_AXLES];
        wheel_speeds[0] = self.wheel_speed;
        VehicleState {
            position: self.position,
            speed: self.speed,
            wheel_speeds,
        }
    }

    fn from_car(s: &VehicleState) -> Self {
        Self {
            position: s.position,
            speed: s.speed,
            wheel_speed: s.wheel_speeds[0],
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

impl PlantInput<'_> {
    /// The one-axle car's input: level track, no load transfer (the single
    /// wheelset has none), the surface without cleaning.
    fn car(&self) -> VehicleInput {
        let mut brake_torques = [0.0; MAX_AXLES];
        brake_torques[0] = self.brake_torque;
        VehicleInput {
            brake_torques,
            axles: [AxleContact::plain(*self.surface); MAX_AXLES],
            curve_resistance: self.curve_resistance,
            grade: Grade::LEVEL,
            deceleration: 0.0,
        }
    }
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
/// It is the one-axle car ([`Vehicle::single_wheelset`]) on level track:
/// every rule is the car's ([`Vehicle::derivative`]), wheel lock and the
/// standstill rule included, and every step is the car's RK4
/// ([`Vehicle::step`]), so a scenario's `[wheelset]` (which always ran as
/// the one-axle car) and this API give the same bits. It had its own copy
/// of the model and of RK4 until it became the car; the copy differed only
/// at rest (v = 0), where it reported F_a = μ·m·g instead of the static
/// friction the standstill rule gives (0 on level track) and kept a wheel
/// turning at rest from moving the wheelset.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    /// Mechanical parameters.
    pub wheelset: WheelsetParams,
    /// Running resistance (7).
    pub resistance: RunningResistance,
}

impl Plant {
    /// The one-axle car this plant is.
    pub fn vehicle(&self) -> Vehicle {
        Vehicle::single_wheelset(&self.wheelset, self.resistance)
    }

    /// The forces at `state` under `input`.
    pub fn forces(&self, state: &PlantState, input: &PlantInput<'_>) -> Forces {
        let f = self.vehicle().forces(&state.car(), &input.car());
        Forces {
            mu: f.axles[0].mu,
            adhesion: f.axles[0].adhesion,
            running_resistance: f.running_resistance,
            curve_resistance: f.curve_resistance,
        }
    }

    /// The state derivative at `state` under `input`, written into `dx`.
    pub fn derivative(&self, state: &PlantState, input: &PlantInput<'_>, dx: &mut PlantState) {
        let mut d = VehicleState::default();
        self.vehicle()
            .derivative(&state.car(), &input.car(), &mut d);
        *dx = PlantState::from_car(&d);
    }

    /// One classic RK4 step of `dt` \[s\] ([`Vehicle::step`]), then the
    /// constraints (ω ≥ 0, v ≥ 0).
    pub fn step(&self, state: &PlantState, input: &PlantInput<'_>, dt: f64) -> PlantState {
        PlantState::from_car(&self.vehicle().step(&state.car(), &input.car(), dt))
    }

    /// The true optimum of `surface` at `state`'s speed.
    pub fn true_peak(&self, surface: &Surface, state: &PlantState) -> Peak<f64> {
        surface.peak(state.speed.max(0.0))
    }
}

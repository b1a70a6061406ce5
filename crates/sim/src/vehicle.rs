//! The car of model §9: n axles (1–8) on one body, each with its own rotation,
//! normal load and adhesion; load transfer under braking; the gradient;
//! per-axle wheel radii. The single wheelset of model §2 is the case n = 1.

use antislip_adhesion::{AdhesionCurve, Peak, numeric_peak};
use serde::{Deserialize, Serialize};

use crate::track::Surface;

/// The most axles a vehicle has (a const so per-axle state lives in arrays).
pub use antislip_car::MAX_AXLES;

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

/// Which bogie an axle belongs to, for the load transfer under braking.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Bogie {
    /// The leading bogie: braking loads it.
    #[default]
    Front,
    /// The trailing bogie: braking unloads it.
    Rear,
}

/// One axle as a scenario gives it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AxleParams {
    /// d_i \[m\]: distance behind the leading axle, ≥ 0 (the first axle: 0).
    pub offset_m: f64,
    /// w_i [–]: static load share, > 0; the shares are normalised so that
    /// Σ w_i = n (1 on every axle: an equal share).
    pub load_share: f64,
    /// J_i [kg·m²]: inertia of the axle and everything that turns with it.
    pub inertia_kg_m2: f64,
    /// δ_i [–]: the true wheel radius is r_i = r̂·(1 + δ_i) (wear,
    /// calibration); the brake control uses r̂. In (−0.2, 0.2).
    pub radius_error: f64,
    /// The bogie the axle sits in (load transfer).
    pub bogie: Bogie,
}

impl Default for AxleParams {
    fn default() -> Self {
        Self {
            offset_m: 0.0,
            load_share: 1.0,
            inertia_kg_m2: 240.0,
            radius_error: 0.0,
            bogie: Bogie::Front,
        }
    }
}

/// A documented vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VehiclePreset {
    /// A four-axle metro car on two bogies (Bo'Bo' or 2'2'), as model §9
    /// describes a typical one. Sources and choices:
    /// - axle load 15.5 t, so M = 62 t: Delhi Metro RS-3 axle loads of
    ///   15.4–15.8 t (docs/references.md); an Indore metro car of 22 m weighs
    ///   60 t (a news report seen through the search tool);
    /// - wheelbase 2.5 m: the Bombardier FLEXX Metro 3000 bogie of the Delhi
    ///   MOVIA cars (its data sheet, seen through the search tool);
    /// - bogie pivots 15.0 m apart, car length 22 m: a choice inside
    ///   model §9's 12.6–15.7 m for a 22 m car;
    /// - wheel radius 0.43 m (Ø 860 mm): a choice inside model §9's
    ///   0.42–0.46 m;
    /// - centre of gravity 1.4 m above the rail: an assumption (no source
    ///   here);
    /// - axle inertia 240 kg·m²: the paper's Table 3 value, kept so the axle
    ///   dynamics stay the paper's (an assumption for a metro axle with its
    ///   brake discs and drive).
    #[serde(rename = "metro-4")]
    Metro4,
}

impl VehiclePreset {
    /// Every preset.
    pub const ALL: [Self; 1] = [Self::Metro4];

    /// The name scenario files use.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Metro4 => "metro-4",
        }
    }

    /// The preset's parameters.
    pub fn params(self) -> VehicleParams {
        match self {
            Self::Metro4 => {
                let axle = |offset_m, bogie| AxleParams {
                    offset_m,
                    bogie,
                    ..AxleParams::default()
                };
                VehicleParams {
                    preset: Some(self),
                    mass_kg: 62_000.0,
                    wheel_radius_m: 0.43,
                    gravity_m_s2: 9.81,
                    cog_height_m: 1.4,
                    bogie_pivot_distance_m: 15.0,
                    length_m: 22.0,
                    axles: vec![
                        axle(0.0, Bogie::Front),
                        axle(2.5, Bogie::Front),
                        axle(15.0, Bogie::Rear),
                        axle(17.5, Bogie::Rear),
                    ],
                }
            }
        }
    }
}

/// The vehicle as a scenario's `[vehicle]` table gives it. Without the
/// table the vehicle is the paper's single wheelset (`[wheelset]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// A documented vehicle to start from; the other keys of the table
    /// change it.
    pub preset: Option<VehiclePreset>,
    /// M \[kg\]: the whole car (body, bogies, wheelsets).
    pub mass_kg: f64,
    /// r̂ \[m\]: the nominal wheel radius the brake control uses.
    pub wheel_radius_m: f64,
    /// g [m/s²].
    pub gravity_m_s2: f64,
    /// h \[m\]: height of the centre of gravity above the rail; 0 turns the
    /// load transfer off.
    pub cog_height_m: f64,
    /// L_p \[m\]: distance between the bogie pivots (a two-axle vehicle
    /// without bogies: its wheelbase).
    pub bogie_pivot_distance_m: f64,
    /// l_t \[m\]: the length the curve resistance uses (model §2.2).
    pub length_m: f64,
    /// The axles, leading first.
    pub axles: Vec<AxleParams>,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehiclePreset::Metro4.params()
    }
}

/// sin θ and cos θ of the track gradient under the vehicle, θ positive
/// uphill.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grade {
    /// sin θ [–].
    pub sin: f64,
    /// cos θ [–].
    pub cos: f64,
}

impl Grade {
    /// Level track.
    pub const LEVEL: Self = Self { sin: 0.0, cos: 1.0 };

    /// The gradient of rise over run `grade` [–] (tan θ; a 3 % downhill is
    /// −0.03).
    pub fn from_rise_over_run(grade: f64) -> Self {
        let hypotenuse = antislip_adhesion::Real::sqrt(1.0 + grade * grade);
        Self {
            sin: grade / hypotenuse,
            cos: 1.0 / hypotenuse,
        }
    }
}

/// The validated vehicle, with what is derived from it once.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle {
    /// The parameters it was built from.
    pub params: VehicleParams,
    /// Running resistance of the car (7).
    pub resistance: RunningResistance,
    axles: usize,
    /// r_i [m], the true radii.
    radius: [f64; MAX_AXLES],
    /// J_i [kg·m²].
    inertia: [f64; MAX_AXLES],
    /// w_i / n [–], normalised so Σ = 1.
    share: [f64; MAX_AXLES],
    /// ±1/(axles on the bogie): how the transferred load ΔN spreads.
    transfer: [f64; MAX_AXLES],
}

/// An invalid vehicle: the field (relative to `[vehicle]`) and what is wrong.
pub type VehicleError = (String, String);

impl Vehicle {
    /// Validates `params`.
    ///
    /// # Errors
    /// The field path under `vehicle` and what to change.
    pub fn new(params: VehicleParams, resistance: RunningResistance) -> Result<Self, VehicleError> {
        let bad = |path: &str, message: String| Err((path.to_owned(), message));
        let n = params.axles.len();
        if !(1..=MAX_AXLES).contains(&n) {
            return bad(
                "axles",
                format!("{n} axles: a vehicle has 1 to {MAX_AXLES} axles ([[vehicle.axles]])"),
            );
        }
        for (path, value, low) in [
            ("mass_kg", params.mass_kg, 0.0),
            ("wheel_radius_m", params.wheel_radius_m, 0.0),
            ("gravity_m_s2", params.gravity_m_s2, 0.0),
            ("bogie_pivot_distance_m", params.bogie_pivot_distance_m, 0.0),
            ("length_m", params.length_m, 0.0),
        ] {
            if !(value.is_finite() && value > low) {
                return bad(
                    path,
                    format!("{value} is out of range: it must be a finite number > 0"),
                );
            }
        }
        if !(params.cog_height_m.is_finite() && params.cog_height_m >= 0.0) {
            return bad(
                "cog_height_m",
                format!(
                    "{} is out of range: it must be a finite number >= 0",
                    params.cog_height_m
                ),
            );
        }
        let total_share: f64 = params.axles.iter().map(|a| a.load_share).sum();
        let fronts = params
            .axles
            .iter()
            .filter(|a| a.bogie == Bogie::Front)
            .count();
        let rears = n - fronts;
        let mut v = Self {
            resistance,
            axles: n,
            radius: [0.0; MAX_AXLES],
            inertia: [0.0; MAX_AXLES],
            share: [0.0; MAX_AXLES],
            transfer: [0.0; MAX_AXLES],
            params: params.clone(),
        };
        let mut previous_offset = f64::NEG_INFINITY;
        for (i, a) in params.axles.iter().enumerate() {
            let at = |key: &str| format!("axles[{i}].{key}");
            if !(a.offset_m.is_finite() && a.offset_m >= 0.0 && a.offset_m >= previous_offset) {
                return bad(
                    &at("offset_m"),
                    format!(
                        "{} m is out of range: offsets are ≥ 0 and ordered, leading axle first",
                        a.offset_m
                    ),
                );
            }
            previous_offset = a.offset_m;
            if !(a.load_share.is_finite() && a.load_share > 0.0) {
                return bad(
                    &at("load_share"),
                    format!(
                        "{} is out of range: it must be a finite number > 0",
                        a.load_share
                    ),
                );
            }
            if !(a.inertia_kg_m2.is_finite() && a.inertia_kg_m2 > 0.0) {
                return bad(
                    &at("inertia_kg_m2"),
                    format!(
                        "{} is out of range: it must be a finite number > 0",
                        a.inertia_kg_m2
                    ),
                );
            }
            if !(a.radius_error.is_finite() && a.radius_error.abs() < 0.2) {
                return bad(
                    &at("radius_error"),
                    format!(
                        "{} is out of range: it must be in (-0.2, 0.2)",
                        a.radius_error
                    ),
                );
            }
            v.radius[i] = params.wheel_radius_m * (1.0 + a.radius_error);
            v.inertia[i] = a.inertia_kg_m2;
            // Σ share = 1; for one axle exactly 1.
            v.share[i] = a.load_share / total_share;
            v.transfer[i] = match a.bogie {
                Bogie::Front => 1.0 / fronts as f64,
                Bogie::Rear => -1.0 / rears as f64,
            };
        }
        if params.cog_height_m > 0.0 && (fronts == 0 || rears == 0) {
            return bad(
                "axles",
                "with cog_height_m > 0 the load moves from the rear bogie to the front one: give each at least one axle (bogie = \"front\" / \"rear\")".into(),
            );
        }
        Ok(v)
    }

    /// The paper's single wheelset (model §2) as a one-axle vehicle: the
    /// wheelset's mass, inertia and radius, no load transfer.
    pub fn single_wheelset(wheelset: &WheelsetParams, resistance: RunningResistance) -> Self {
        let params = VehicleParams {
            preset: None,
            mass_kg: wheelset.mass_kg,
            wheel_radius_m: wheelset.radius_m,
            gravity_m_s2: wheelset.gravity_m_s2,
            cog_height_m: 0.0,
            bogie_pivot_distance_m: 1.0,
            length_m: wheelset.train_length_m,
            axles: vec![AxleParams {
                inertia_kg_m2: wheelset.inertia_kg_m2,
                ..AxleParams::default()
            }],
        };
        let mut v = Self {
            resistance,
            axles: 1,
            radius: [0.0; MAX_AXLES],
            inertia: [0.0; MAX_AXLES],
            share: [0.0; MAX_AXLES],
            transfer: [0.0; MAX_AXLES],
            params,
        };
        v.radius[0] = wheelset.radius_m;
        v.inertia[0] = wheelset.inertia_kg_m2;
        v.share[0] = 1.0;
        v.transfer[0] = 1.0;
        v
    }

    /// n, the number of axles.
    pub fn axles(&self) -> usize {
        self.axles
    }

    /// r_i \[m\]: the true radius of axle `i`.
    pub fn radius(&self, i: usize) -> f64 {
        self.radius[i]
    }

    /// The true radius of axle `i` becomes r̂·(1 + `error`) (a wheel-radius
    /// fault that starts during a run, model §10); `error` in (−0.2, 0.2),
    /// validated with the fault.
    pub fn set_radius_error(&mut self, i: usize, error: f64) {
        self.radius[i] = self.params.wheel_radius_m * (1.0 + error);
    }

    /// J_i [kg·m²].
    pub fn inertia(&self, i: usize) -> f64 {
        self.inertia[i]
    }

    /// w_i/Σw [–]: axle `i`'s share of the static load (and of the demand).
    pub fn share(&self, i: usize) -> f64 {
        self.share[i]
    }

    /// M \[kg\].
    pub fn mass(&self) -> f64 {
        self.params.mass_kg
    }

    /// M·g \[N\].
    pub fn weight(&self) -> f64 {
        self.params.mass_kg * self.params.gravity_m_s2
    }

    /// N_i \[N\] (model §9): (M g cos θ)·w_i/Σw + ΔN_i, with the load ΔN =
    /// M·d·h/L_p moved from the rear bogie to the front one at deceleration
    /// `deceleration` = −v̇ [m/s²], shared equally by each bogie's axles.
    pub fn normal_load(&self, i: usize, grade: Grade, deceleration: f64) -> f64 {
        let p = &self.params;
        let transferred = p.mass_kg * deceleration * p.cog_height_m / p.bogie_pivot_distance_m;
        p.mass_kg * p.gravity_m_s2 * grade.cos * self.share[i] + transferred * self.transfer[i]
    }

    /// The forces at `state` under `input`, with the wheel-lock and
    /// standstill rules of [`Vehicle::derivative`].
    pub fn forces(&self, state: &VehicleState, input: &VehicleInput) -> VehicleForces {
        let mut f = VehicleForces {
            running_resistance: self.resistance.force(state.speed),
            curve_resistance: if state.speed > 0.0 {
                input.curve_resistance
            } else {
                0.0
            },
            gravity: self.weight() * input.grade.sin,
            ..VehicleForces::default()
        };
        let speed = state.speed.max(0.0);
        let standstill = state.speed <= 0.0;
        // At standstill: the most the held axles' contacts can give [N], and
        // what the rolling ones give.
        let (mut capacity, mut rolling) = (0.0, 0.0);
        for i in 0..self.axles {
            let slip = state.speed - self.radius[i] * state.wheel_speeds[i];
            let contact = &input.axles[i];
            let mut mu = contact.mu(slip, speed);
            let normal = self.normal_load(i, input.grade, input.deceleration);
            let stopped_wheel = state.wheel_speeds[i] <= 0.0 && normal > 0.0;
            let mut held = false;
            if stopped_wheel {
                let peak = contact.peak(speed);
                (mu, held) = held_mu(
                    mu,
                    peak,
                    speed,
                    input.brake_torques[i] / (self.radius[i] * normal),
                );
            }
            f.axles[i] = AxleForces {
                mu,
                normal_load: normal,
                adhesion: mu * normal,
                held,
            };
            if standstill {
                if stopped_wheel {
                    capacity += mu * normal;
                } else {
                    rolling += mu * normal;
                }
            }
        }
        if standstill {
            // Static friction: the held axles give what keeps the car at
            // rest, shared in proportion to what each can give, up to that.
            let needed = -(f.gravity + rolling);
            f.held = needed <= capacity;
            let scale = if capacity > 0.0 {
                (needed / capacity).clamp(-1.0, 1.0)
            } else {
                0.0
            };
            for (i, a) in f.axles[..self.axles].iter_mut().enumerate() {
                if state.wheel_speeds[i] <= 0.0 && a.normal_load > 0.0 {
                    a.adhesion *= scale;
                    a.mu *= scale;
                }
            }
        }
        f
    }

    /// The state derivative (model §9) at `state` under `input`, into `dx`.
    ///
    /// ẋ = v; M·v̇ = −Σ F_a,i − f − W − M·g·sin θ; J_i·ω̇_i = F_a,i·r_i − T_b,i.
    /// A locked axle (ω_i = 0 with T_b,i ≥ F_a,i·r_i) stays locked.
    ///
    /// The standstill rule (this project's, documented as a modelling
    /// choice; the paper's curve in v_s says nothing about a stopped
    /// wheel). A wheel at ω_i = 0 slides with v_s = v; the curve read there
    /// tends to μ(0) = 0 as the car slows, so a braked car on a 3 % downhill
    /// never stopped: it crept at 0.18 m/s with its wheels locked. So:
    /// - a stopped wheel (ω_i = 0) below its contact's peak slip (v < v_s*)
    ///   holds: the rail gives what the brake holds, F_a,i = T_b,i/r_i, at
    ///   least μ(v)·N_i and at most μ_static·N_i, μ_static the peak μ* of the
    ///   curve the wheel sees ([`AxleContact::peak`]): a fully sliding
    ///   contact keeps the curve's largest friction as it slows (no drop to
    ///   0 at v = 0). Continuous in v (at v = v_s* the curve gives μ*) and in
    ///   T_b. Such a wheel is held, ω̇_i = 0, whenever T_b,i/(r_i·N_i) ≥ μ(v)
    ///   ([`AxleForces::held`]): the rule then gives F_a,i·r_i ≤ T_b,i, and
    ///   deciding it on that ratio rather than on the rounded F_a,i·r_i −
    ///   T_b,i keeps every RK4 stage at ω_i = 0, so it cannot chatter;
    /// - at v = 0 the car stays at rest, v̇ = 0 exactly, while the held
    ///   axles can give what the gradient (and any rolling axle) needs: Σ
    ///   min(T_b,i/r_i, μ*_i·N_i) ≥ −M·g·sin θ; they give exactly that, shared
    ///   in proportion to what each can give, so M·v̇ = −ΣF balances. When
    ///   they cannot, the car moves off downhill with M·v̇ = −M·g·sin θ −
    ///   Σ min(T_b,i/r_i, μ*_i·N_i), the kinetic friction at v → 0⁺;
    /// - the model keeps v ≥ 0: on an uphill whose pull the held axles
    ///   cannot hold the car would roll back, which is outside it (it stays
    ///   at rest and the forces do not balance).
    ///
    /// Resistances are 0 at rest (they never push the car backwards).
    pub fn derivative(&self, state: &VehicleState, input: &VehicleInput, dx: &mut VehicleState) {
        let f = self.forces(state, input);
        let mut adhesion = 0.0;
        for a in &f.axles[..self.axles] {
            adhesion += a.adhesion;
        }
        let acceleration =
            -(adhesion + f.running_resistance + f.curve_resistance + f.gravity) / self.mass();
        dx.position = state.speed.max(0.0);
        dx.speed = if state.speed > 0.0 {
            acceleration
        } else if f.held {
            0.0
        } else {
            acceleration.max(0.0)
        };
        for i in 0..self.axles {
            let spin = f.axles[i].adhesion * self.radius[i] - input.brake_torques[i];
            dx.wheel_speeds[i] = if f.axles[i].held || (state.wheel_speeds[i] <= 0.0 && spin <= 0.0)
            {
                0.0 // locked: static brake torque holds the wheel
            } else {
                spin / self.inertia[i]
            };
        }
    }

    /// One classic RK4 step of `dt` \[s\], stages on the stack, then the
    /// constraints (ω_i ≥ 0, v ≥ 0).
    pub fn step(&self, state: &VehicleState, input: &VehicleInput, dt: f64) -> VehicleState {
        let mut k1 = VehicleState::default();
        let mut k2 = VehicleState::default();
        let mut k3 = VehicleState::default();
        let mut k4 = VehicleState::default();
        self.derivative(state, input, &mut k1);
        self.derivative(&state.axpy(0.5 * dt, &k1, self.axles), input, &mut k2);
        self.derivative(&state.axpy(0.5 * dt, &k2, self.axles), input, &mut k3);
        self.derivative(&state.axpy(dt, &k3, self.axles), input, &mut k4);
        let combine =
            |x: f64, a: f64, b: f64, c: f64, d: f64| x + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d);
        let mut next = VehicleState {
            position: combine(
                state.position,
                k1.position,
                k2.position,
                k3.position,
                k4.position,
            ),
            speed: combine(state.speed, k1.speed, k2.speed, k3.speed, k4.speed),
            wheel_speeds: [0.0; MAX_AXLES],
        };
        for i in 0..self.axles {
            next.wheel_speeds[i] = combine(
                state.wheel_speeds[i],
                k1.wheel_speeds[i],
                k2.wheel_speeds[i],
                k3.wheel_speeds[i],
                k4.wheel_speeds[i],
            )
            .max(0.0);
        }
        next.speed = next.speed.max(0.0);
        next
    }
}

/// The vehicle's state: position x of the leading axle \[m\], speed v [m/s],
/// and each axle's angular speed ω_i [rad/s] (the first n are used).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VehicleState {
    /// x \[m\]: position of the leading axle along the track.
    pub position: f64,
    /// v [m/s]: vehicle speed.
    pub speed: f64,
    /// ω_i [rad/s], never negative.
    pub wheel_speeds: [f64; MAX_AXLES],
}

impl VehicleState {
    /// v_s,i = v − r_i·ω_i [m/s] of axle `i` with true radius `radius` \[m\].
    pub fn slip_velocity(&self, i: usize, radius: f64) -> f64 {
        self.speed - radius * self.wheel_speeds[i]
    }

    fn axpy(&self, k: f64, d: &Self, axles: usize) -> Self {
        let mut out = Self {
            position: self.position + k * d.position,
            speed: self.speed + k * d.speed,
            wheel_speeds: [0.0; MAX_AXLES],
        };
        for i in 0..axles {
            out.wheel_speeds[i] = self.wheel_speeds[i] + k * d.wheel_speeds[i];
        }
        out
    }
}

/// What an axle's wheels run on during one plant step: the surface under
/// it, and the adhesion gain of the cleaning effect (1: none), capped by
/// the dry curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxleContact {
    /// The rail surface under the axle.
    pub surface: Surface,
    /// 1 + g_max·(1 − e^(−q/q₀)) [–] (model §9 "cleaning effect"); 1 off.
    pub gain: f64,
    /// The curve the gain may not lift μ above (the dry rail), when the
    /// gain is above 1.
    pub cap: Option<Surface>,
}

impl AxleContact {
    /// The contact with `surface`, without cleaning.
    pub fn plain(surface: Surface) -> Self {
        Self {
            surface,
            gain: 1.0,
            cap: None,
        }
    }

    /// The peak [m/s, –] of the curve the wheel sees, [`AxleContact::mu`],
    /// at vehicle speed `speed` [m/s]: the surface's peak without cleaning
    /// (gain 1), the lifted peak g·μ* at the surface's optimum when the dry
    /// cap does not cut it there (the lifted curve is nowhere above g·μ*),
    /// else the numeric maximum of the capped curve on [0, 10] m/s. The
    /// metrics' μ*, the estimator's truth and the ideal car use it, so a
    /// cleaned rail is scored against what it gives.
    pub fn peak(&self, speed: f64) -> Peak<f64> {
        let peak = self.surface.peak(speed);
        if self.gain == 1.0 {
            return peak;
        }
        let lifted = peak.mu * self.gain;
        if self.mu(peak.slip_velocity, speed) >= lifted {
            return Peak {
                slip_velocity: peak.slip_velocity,
                mu: lifted,
            };
        }
        numeric_peak(
            &FrozenContact {
                contact: self,
                speed,
            },
            0.0,
            10.0,
        )
    }

    /// μ [–] at slip `slip` [m/s] and vehicle speed `speed` [m/s].
    pub fn mu(&self, slip: f64, speed: f64) -> f64 {
        let mu = self.surface.mu(slip, speed);
        if self.gain == 1.0 {
            return mu;
        }
        let lifted = mu * self.gain;
        match self.cap {
            Some(cap) => {
                let limit = cap.mu(slip, speed).abs().max(mu.abs());
                lifted.clamp(-limit, limit)
            }
            None => lifted,
        }
    }
}

/// A contact at one vehicle speed, as a curve of slip alone.
struct FrozenContact<'a> {
    contact: &'a AxleContact,
    speed: f64,
}

impl AdhesionCurve<f64> for FrozenContact<'_> {
    fn mu(&self, slip: f64) -> f64 {
        self.contact.mu(slip, self.speed)
    }
    fn slope(&self, slip: f64) -> f64 {
        let h = 1e-6;
        (self.mu(slip + h) - self.mu(slip - h)) / (2.0 * h)
    }
}

/// The inputs held constant over one plant step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleInput {
    /// T_b,i [N·m]: applied brake torque of each axle, ≥ 0.
    pub brake_torques: [f64; MAX_AXLES],
    /// What each axle runs on.
    pub axles: [AxleContact; MAX_AXLES],
    /// W \[N\]: curve resistance of the car.
    pub curve_resistance: f64,
    /// The gradient under the car.
    pub grade: Grade,
    /// d = −v̇ [m/s²] of the previous plant step, for the load transfer
    /// (the one-step lag avoids an algebraic loop: N_i depends on v̇, which
    /// depends on N_i).
    pub deceleration: f64,
}

/// The forces on one axle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxleForces {
    /// μ_i [–].
    pub mu: f64,
    /// N_i \[N\].
    pub normal_load: f64,
    /// F_a,i = μ_i·N_i \[N\].
    pub adhesion: f64,
    /// The stopped wheel (ω_i = 0) is held by the standstill rule of
    /// [`Vehicle::derivative`]: its brake holds at least what the curve
    /// gives at v_s = v, so ω̇_i = 0 exactly (decided on T_b,i/(r_i·N_i) ≥
    /// μ(v), never on the rounded F_a,i·r_i − T_b,i).
    pub held: bool,
}

/// The forces of one evaluation, for logging and the momentum balance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VehicleForces {
    /// Per axle (the first n).
    pub axles: [AxleForces; MAX_AXLES],
    /// f \[N\]: running resistance of the car.
    pub running_resistance: f64,
    /// W \[N\]: curve resistance.
    pub curve_resistance: f64,
    /// M·g·sin θ \[N\]: the gradient's pull (negative downhill).
    pub gravity: f64,
    /// At v = 0: the held axles keep the car at rest (the standstill rule
    /// of [`Vehicle::derivative`]); false while moving.
    pub held: bool,
}

/// μ [–] of a stopped wheel (ω = 0, so v_s = v) under the standstill rule
/// of [`Vehicle::derivative`]: below the contact's peak slip (`speed` <
/// v_s* of `peak`, at vehicle speed `speed` [m/s]) the rail gives what the
/// brake holds, `torque_ratio` = T_b/(r·N) [–], at least the curve's `mu` at
/// v_s = v and at most the peak μ*; at or above v_s* the curve's `mu`.
/// With it: whether the wheel is held (below v_s* and `torque_ratio` ≥
/// `mu`: the brake holds all the rail gives, so F·r ≤ T_b), a discrete
/// decision the RK4 stages cannot toggle. Tested as F·r − T_b ≤ 0 on the
/// rounded F = (T_b/(r·N))·N it came out +1 ulp on 32 of the 392 locked
/// samples of metro-4-dry-low-dry: the next stage saw ω > 0 and read
/// μ(v_s ≈ v) instead, and the car decelerated 1.5 % less over its last
/// 92 ms.
fn held_mu(mu: f64, peak: Peak<f64>, speed: f64, torque_ratio: f64) -> (f64, bool) {
    if speed < peak.slip_velocity {
        (mu.max(torque_ratio.min(peak.mu)), torque_ratio >= mu)
    } else {
        (mu, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::SurfaceModel;
    use antislip_adhesion::Preset;

    fn surface(preset: Preset) -> Surface {
        Surface {
            previous: None,
            current: SurfaceModel::DoubleExponential(preset.curve()),
            weight: 1.0,
        }
    }

    fn input(vehicle: &Vehicle, torque: f64, preset: Preset) -> VehicleInput {
        let mut brake_torques = [0.0; MAX_AXLES];
        brake_torques[..vehicle.axles()].fill(torque);
        VehicleInput {
            brake_torques,
            axles: [AxleContact::plain(surface(preset)); MAX_AXLES],
            curve_resistance: 0.0,
            grade: Grade::LEVEL,
            deceleration: 0.0,
        }
    }

    #[test]
    fn the_normal_loads_sum_to_the_weight_and_transfer_as_the_closed_form() {
        let v = Vehicle::new(VehiclePreset::Metro4.params(), RunningResistance::default())
            .expect("valid");
        let p = &v.params;
        for grade in [0.0, -0.03, 0.04] {
            let g = Grade::from_rise_over_run(grade);
            for d in [0.0, 0.5, 1.2, 2.8] {
                let loads: Vec<f64> = (0..4).map(|i| v.normal_load(i, g, d)).collect();
                let total: f64 = loads.iter().sum();
                let weight = p.mass_kg * p.gravity_m_s2 * g.cos;
                assert!(
                    (total - weight).abs() < 1e-9 * weight,
                    "{grade} {d}: {total}"
                );
                // Front axles gain M·d·h/L_p / 2 each, rear axles lose it.
                let shift = p.mass_kg * d * p.cog_height_m / p.bogie_pivot_distance_m / 2.0;
                for (i, &n) in loads.iter().enumerate() {
                    let expected = weight / 4.0 + if i < 2 { shift } else { -shift };
                    assert!(
                        (n - expected).abs() < 1e-9 * weight,
                        "axle {i}: {n} vs {expected}"
                    );
                }
            }
        }
    }

    #[test]
    fn momentum_and_each_axle_s_angular_momentum_balance() {
        let mut params = VehiclePreset::Metro4.params();
        params.axles[2].radius_error = -0.02;
        let v = Vehicle::new(params, RunningResistance::default()).expect("valid");
        let mut s = VehicleState {
            speed: 22.0,
            ..VehicleState::default()
        };
        for i in 0..4 {
            s.wheel_speeds[i] = 22.0 / v.radius(i);
        }
        let dt = 1e-4;
        let mut i = input(&v, 5000.0, Preset::Wet);
        i.grade = Grade::from_rise_over_run(-0.03);
        i.curve_resistance = 400.0;
        let (v0, w0) = (s.speed, s.wheel_speeds);
        // ∫ forces dt by the trapezoid rule over small steps, held input.
        let mut impulse = 0.0;
        let mut spin = [0.0; 4];
        for _ in 0..5000 {
            let before = v.forces(&s, &i);
            let next = v.step(&s, &i, dt);
            let after = v.forces(&next, &i);
            let total = |f: &VehicleForces| {
                f.axles[..4].iter().map(|a| a.adhesion).sum::<f64>()
                    + f.running_resistance
                    + f.curve_resistance
                    + f.gravity
            };
            impulse += 0.5 * dt * (total(&before) + total(&after));
            for (k, spin) in spin.iter_mut().enumerate() {
                let torque = |f: &VehicleForces| f.axles[k].adhesion * v.radius(k) - 5000.0;
                *spin += 0.5 * dt * (torque(&before) + torque(&after));
            }
            s = next;
        }
        let lhs = v.mass() * (s.speed - v0);
        assert!(
            (lhs + impulse).abs() < 1e-6 * impulse.abs(),
            "{lhs} vs {}",
            -impulse
        );
        for k in 0..4 {
            let l = v.inertia(k) * (s.wheel_speeds[k] - w0[k]);
            assert!(
                (l - spin[k]).abs() < 1e-6 * spin[k].abs(),
                "axle {k}: {l} vs {}",
                spin[k]
            );
        }
    }

    #[test]
    fn invalid_vehicles_name_the_field_and_range() {
        let mut p = VehiclePreset::Metro4.params();
        p.axles[1].offset_m = -1.0;
        let e = Vehicle::new(p, RunningResistance::default()).unwrap_err();
        assert_eq!(e.0, "axles[1].offset_m");
        let mut p = VehiclePreset::Metro4.params();
        p.axles = vec![AxleParams::default(); 9];
        assert!(
            Vehicle::new(p, RunningResistance::default())
                .unwrap_err()
                .1
                .contains("1 to 8")
        );
        let mut p = VehiclePreset::Metro4.params();
        p.axles[3].radius_error = 0.5;
        assert_eq!(
            Vehicle::new(p, RunningResistance::default()).unwrap_err().0,
            "axles[3].radius_error"
        );
        let mut p = VehiclePreset::Metro4.params();
        p.mass_kg = f64::NAN;
        assert_eq!(
            Vehicle::new(p, RunningResistance::default()).unwrap_err().0,
            "mass_kg"
        );
    }

    /// The metro car without running resistance on a 3 % downhill, every
    /// wheel stopped (ω = 0) under `torque` [N·m], at `speed` [m/s].
    fn downhill(preset: Preset, torque: f64, speed: f64) -> (Vehicle, VehicleState, VehicleInput) {
        let none = RunningResistance {
            constant_n: 0.0,
            linear_n_per_m_s: 0.0,
            quadratic_n_per_m2_s2: 0.0,
        };
        let v = Vehicle::new(VehiclePreset::Metro4.params(), none).expect("valid");
        let mut i = input(&v, torque, preset);
        i.grade = Grade::from_rise_over_run(-0.03);
        let s = VehicleState {
            speed,
            ..VehicleState::default()
        };
        (v, s, i)
    }

    fn total(f: &VehicleForces, n: usize) -> f64 {
        f.axles[..n].iter().map(|a| a.adhesion).sum::<f64>()
            + f.running_resistance
            + f.curve_resistance
            + f.gravity
    }

    #[test]
    fn a_braked_car_on_a_downhill_stops_and_is_held_at_rest() {
        // Wet rail (μ* = 0.083 at 1.21 m/s), 8 kN·m per axle (μ*·N·r =
        // 5.4 kN·m): the locked wheels keep μ* below 1.21 m/s, so
        // d = g·(μ*·cos θ + sin θ) (Σ N_i = M·g·cos θ whatever the load
        // transfer) and the car stops at v0/d. Before the rule μ(v_s = v)
        // fell to 0 with v and the car crept at ≈ 0.19 m/s for ever.
        let (v, mut s, mut i) = downhill(Preset::Wet, 8000.0, 1.0);
        let mu = Preset::Wet.curve::<f64>().peak().mu;
        let g = v.params.gravity_m_s2;
        let d = g * (mu * i.grade.cos + i.grade.sin);
        let dt = 1e-4;
        let (mut t, mut impulse, v0) = (0.0, 0.0, s.speed);
        while s.speed > 0.0 && t < 20.0 {
            let before = v.forces(&s, &i);
            let next = v.step(&s, &i, dt);
            if next.speed > 0.0 {
                // Momentum while moving (the step that reaches 0 clamps v).
                impulse += 0.5 * dt * (total(&before, 4) + total(&v.forces(&next, &i), 4));
                assert!(
                    (v.mass() * (next.speed - v0) + impulse).abs() < 1e-6 * impulse.abs(),
                    "momentum at {t} s"
                );
            }
            i.deceleration = (s.speed - next.speed) / dt;
            s = next;
            t += dt;
            assert!(s.wheel_speeds[..4].iter().all(|&w| w == 0.0), "locked");
        }
        assert_eq!(s.speed, 0.0, "stopped within 20 s");
        assert!(
            (t - v0 / d).abs() < 2.0 * dt,
            "stopped at {t} s, closed form {} s",
            v0 / d
        );
        assert!(
            (s.position - v0 * v0 / (2.0 * d)).abs() < 1e-4,
            "{} m vs {} m",
            s.position,
            v0 * v0 / (2.0 * d)
        );
        // Held exactly at rest for 10 s: v, x and ω do not move, and the
        // rail gives exactly the gradient's pull, within what each axle can.
        let x = s.position;
        for _ in 0..100_000 {
            i.deceleration = 0.0;
            s = v.step(&s, &i, dt);
            assert_eq!(s.speed, 0.0);
            assert_eq!(s.position, x);
            assert!(s.wheel_speeds[..4].iter().all(|&w| w == 0.0));
        }
        let f = v.forces(&s, &i);
        assert!(f.held);
        assert!(
            total(&f, 4).abs() < 1e-9 * f.gravity.abs(),
            "{}",
            total(&f, 4)
        );
        for k in 0..4 {
            let a = f.axles[k];
            assert!(a.adhesion > 0.0 && a.adhesion <= mu * a.normal_load * (1.0 + 1e-12));
            assert!(
                a.adhesion * v.radius(k) <= 8000.0,
                "the brake holds the wheel"
            );
        }
    }

    #[test]
    fn a_car_the_rail_or_the_brake_cannot_hold_moves_off_downhill() {
        // Ice (μ* = 0.0286) under locked wheels: its peak is below the 3 %
        // gradient's pull, M·v̇ = −M·g·sin θ − μ*·M·g·cos θ > 0 at rest.
        let (v, s, i) = downhill(Preset::Ice, 8000.0, 0.0);
        let mu = Preset::Ice.curve::<f64>().peak().mu;
        let g = v.params.gravity_m_s2;
        let mut dx = VehicleState::default();
        v.derivative(&s, &i, &mut dx);
        let expected = -g * (i.grade.sin + mu * i.grade.cos);
        assert!(expected > 0.0);
        assert!(
            (dx.speed - expected).abs() < 1e-12,
            "{} vs {expected}",
            dx.speed
        );
        assert!(!v.forces(&s, &i).held);
        // Wet rail, but a brake of 100 N·m per axle: each axle holds only
        // T/r, so M·v̇ = −M·g·sin θ − 4·T/r.
        let (v, s, i) = downhill(Preset::Wet, 100.0, 0.0);
        v.derivative(&s, &i, &mut dx);
        let expected = (-v.weight() * i.grade.sin - 4.0 * 100.0 / v.radius(0)) / v.mass();
        assert!(
            (dx.speed - expected).abs() < 1e-12,
            "{} vs {expected}",
            dx.speed
        );
        // The same brake on level track: nothing to hold, the car stays.
        let (v, s, mut i) = downhill(Preset::Wet, 100.0, 0.0);
        i.grade = Grade::LEVEL;
        v.derivative(&s, &i, &mut dx);
        assert_eq!(dx.speed, 0.0);
    }

    #[test]
    fn a_stopped_wheel_the_brake_barely_holds_stays_stopped_without_chatter() {
        // At 0.5 m/s on the wet rail μ(v_s = v) = 0.062 < T/(r·N) = 0.07 <
        // μ* = 0.083: the wheel stays at ω = 0 and the rail gives T/r, every
        // step (no lock/unlock toggling); with T/(r·N) = 0.03 < μ(v) the
        // wheel turns again, as before the rule.
        let (v, mut s, mut i) = downhill(Preset::Wet, 0.0, 0.5);
        i.grade = Grade::LEVEL;
        let n = v.normal_load(0, Grade::LEVEL, 0.0);
        let torque = 0.07 * n * v.radius(0);
        i.brake_torques[..4].fill(torque);
        for _ in 0..2000 {
            let f = v.forces(&s, &i);
            assert!((f.axles[0].adhesion - torque / v.radius(0)).abs() < 1e-9 * n);
            i.deceleration = 4.0 * f.axles[0].adhesion / v.mass();
            s = v.step(&s, &i, 1e-4);
            assert!(s.wheel_speeds[..4].iter().all(|&w| w == 0.0));
        }
        let wet = Preset::Wet.curve::<f64>();
        assert!(wet.mu(s.speed) < 0.07 && 0.07 < wet.peak().mu);
        i.brake_torques[..4].fill(0.03 * n * v.radius(0));
        assert!(wet.mu(s.speed) > 0.03);
        let s = v.step(&s, &i, 1e-4);
        assert!(s.wheel_speeds[0] > 0.0, "turns again");
    }

    /// The dry-rail metro car without running resistance, every wheel
    /// stopped (ω = 0) at `speed` [m/s], each axle braked with
    /// T_b,i = `ratio`·r_i·N_i at deceleration `deceleration` [m/s²].
    fn held_dry(
        speed: f64,
        ratio: f64,
        deceleration: f64,
    ) -> (Vehicle, VehicleState, VehicleInput) {
        let (v, mut s, mut i) = downhill(Preset::Dry, 0.0, speed);
        i.grade = Grade::LEVEL;
        i.deceleration = deceleration;
        for k in 0..4 {
            i.brake_torques[k] = ratio * v.radius(k) * v.normal_load(k, Grade::LEVEL, deceleration);
        }
        s.wheel_speeds = [0.0; MAX_AXLES];
        (v, s, i)
    }

    #[test]
    fn a_held_wheel_never_turns_inside_a_step_however_its_forces_round() {
        // A stopped wheel below the peak slip whose brake holds more than
        // the curve gives at v_s = v (μ(v) ≤ T/(r·N) ≤ μ*) is held: ω̇ = 0
        // exactly. Before, the lock test F·r − T_b ≤ 0 read the rounded
        // F = (T/(r·N))·N and came out +1 ulp on some states: the next RK4
        // stage saw ω > 0 and read μ(v_s ≈ v) instead of the held friction
        // (metro-4-dry-low-dry: 32 of its 392 locked samples). 4000 states
        // over the whole held band, four axles each.
        let dry = Preset::Dry.curve::<f64>();
        let peak = dry.peak();
        let mut rng = <rand_pcg::Pcg64Mcg as rand::SeedableRng>::seed_from_u64(21);
        let (mut chatter, mut held) = (0, 0);
        for _ in 0..4000 {
            let speed = rand::RngExt::random_range(&mut rng, 0.01..peak.slip_velocity);
            let ratio = rand::RngExt::random_range(&mut rng, dry.mu(speed)..peak.mu);
            let decel = rand::RngExt::random_range(&mut rng, 0.0..3.0);
            let (v, s, i) = held_dry(speed, ratio, decel);
            let mut dx = VehicleState::default();
            v.derivative(&s, &i, &mut dx);
            let f = v.forces(&s, &i);
            for k in 0..4 {
                held += 1;
                if dx.wheel_speeds[k] != 0.0 {
                    chatter += 1;
                }
                // The rail gives what the brake holds.
                let expected = i.brake_torques[k] / v.radius(k);
                assert!(
                    (f.axles[k].adhesion - expected).abs() <= 1e-12 * expected,
                    "{} vs {expected}",
                    f.axles[k].adhesion
                );
            }
        }
        assert_eq!(chatter, 0, "{chatter} of {held} held wheels turned");
    }

    #[test]
    fn a_held_car_decelerates_at_its_brakes_closed_form_every_step() {
        // Dry rail, no resistance, level: every axle held at T_b,i/r_i, so
        // M·v̇ = −Σ T_b,i/r_i, the same at every speed (N_i moves with the
        // load transfer, the held friction does not): each RK4 step takes
        // exactly a·dt off v, to rounding. From 0.6 m/s, where μ(v) = 0.237
        // is below every axle's T/(r·N) (0.248 on the loaded front axles,
        // 0.273 on the rear ones, under μ* = 0.286). Before the held state
        // was discrete, wheels left ω = 0 inside a step.
        let dt = 1e-4;
        let (v, mut s, mut i) = held_dry(0.6, 0.26, 0.0);
        let a: f64 = (0..4)
            .map(|k| i.brake_torques[k] / v.radius(k))
            .sum::<f64>()
            / v.mass();
        let (mut short, mut steps) = (0, 0);
        while s.speed > 0.05 {
            let next = v.step(&s, &i, dt);
            assert!(next.wheel_speeds[..4].iter().all(|&w| w == 0.0), "locked");
            if ((s.speed - next.speed) - a * dt).abs() > 1e-9 * a * dt {
                short += 1;
            }
            steps += 1;
            i.deceleration = (s.speed - next.speed) / dt;
            s = next;
        }
        assert!(steps > 2000, "{steps} steps");
        assert_eq!(
            short, 0,
            "{short} of {steps} steps off the closed form {a} m/s²"
        );
    }
}

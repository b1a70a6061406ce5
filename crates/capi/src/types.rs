//! The plain C structs of the ABI and their conversions to and from the
//! Rust units' types. Every struct is `#[repr(C)]`, generic over the float
//! type `T` (`double` or `float` in C: the header has one of each, named
//! `…F64` and `…F32`). SI units in every field's name and comment.
//!
//! "No reading" is NaN where a Rust field is a plain float that may be NaN
//! (a tacho); a Rust `Option` is a value with a `has_…` flag (nonzero:
//! present), so `Some(NaN)` and `None` stay distinct and a C caller drives
//! the unit exactly as a Rust caller does.

use antislip_car::{BrakeDemand, CarConfig, CarHealth, CarInput, CarOutput, MAX_AXLES};
use antislip_numeric::{GRAVITY_M_S2, lit};
use antislip_reference_speed::{EstimatorKind, ReferenceSpeedConfig};
use antislip_wsp::{
    ActiveLimit, EstimationStep, MeasurementSide, Scalar, UnitConfig, UnitInput, UnitOutput,
};

use crate::error::{AntislipStatus, Error};

/// The most axles a car has: the length of every per-axle array.
pub const ANTISLIP_MAX_AXLES: usize = 8;
const _: () = assert!(ANTISLIP_MAX_AXLES == MAX_AXLES);

/// `demand_kind`: no brake (`demand_value` unread).
pub const ANTISLIP_DEMAND_RELEASED: u32 = 0;
/// `demand_kind`: emergency, every axle asks its unit's T_max
/// (`demand_value` unread).
pub const ANTISLIP_DEMAND_MAXIMUM: u32 = 1;
/// `demand_kind`: the same brake torque `demand_value` \[N·m\] on every axle.
pub const ANTISLIP_DEMAND_AXLE_TORQUE: u32 = 2;
/// `demand_kind`: a brake force `demand_value` \[N\] for the whole car.
pub const ANTISLIP_DEMAND_FORCE: u32 = 3;
/// `demand_kind`: a deceleration `demand_value` \[m/s²\] for the whole car.
pub const ANTISLIP_DEMAND_DECELERATION: u32 = 4;

/// `reference_speed`: no estimator; the car is given its speed
/// (`vehicle_speed_m_s` of the input).
pub const ANTISLIP_REFERENCE_SPEED_NONE: u32 = 0;
/// `reference_speed`: the Kalman reference-speed estimator (model §10).
pub const ANTISLIP_REFERENCE_SPEED_KALMAN: u32 = 1;
/// `reference_speed`: the industry baseline, the fastest plausible axle.
pub const ANTISLIP_REFERENCE_SPEED_FASTEST_AXLE: u32 = 2;

/// `measurement_side`: the wheel-side adhesion measurement (model §4),
/// from the tacho and the applied torque.
pub const ANTISLIP_MEASUREMENT_WHEEL: u32 = 0;
/// `measurement_side`: the body-side adhesion measurement (model §4), from
/// the vehicle's deceleration.
pub const ANTISLIP_MEASUREMENT_BODY: u32 = 1;

/// `follows[i]`: axle i follows no other axle (its tacho is healthy).
pub const ANTISLIP_FOLLOWS_NONE: u8 = 0xFF;

/// `estimation`: not an estimation period.
pub const ANTISLIP_ESTIMATION_SKIPPED: u8 = 0;
/// `estimation`: an estimation period without a sample.
pub const ANTISLIP_ESTIMATION_NO_SAMPLE: u8 = 1;
/// `estimation`: the estimator ran on a sample.
pub const ANTISLIP_ESTIMATION_UPDATED: u8 = 2;

/// `estimator_health` bit: too little excitation to trust the fit.
pub const ANTISLIP_ESTIMATOR_INSUFFICIENT_EXCITATION: u8 = 1;
/// `estimator_health` bit: the RLS covariance is at its bound.
pub const ANTISLIP_ESTIMATOR_COVARIANCE_AT_BOUND: u8 = 2;

const N: usize = ANTISLIP_MAX_AXLES;

fn nan<T: Scalar>() -> T {
    <T as num_traits::Float>::nan()
}

fn flag(x: u8) -> bool {
    x != 0
}

/// The `struct_size` a config struct must carry: its size in this library.
pub(crate) fn size_u32<S>() -> u32 {
    u32::try_from(core::mem::size_of::<S>()).unwrap_or(u32::MAX)
}

fn check_size<S>(struct_size: u32) -> Result<(), Error> {
    if struct_size == size_u32::<S>() {
        Ok(())
    } else {
        Err(Error::new(AntislipStatus::StructSize).with(format_args!(
            "struct_size = {struct_size}: must be {} (sizeof the struct this library was built \
             with; fill the struct with its *_config_default function first)",
            size_u32::<S>()
        )))
    }
}

/// The parameters of one anti-slip unit that the C structs set; the rest
/// keep their Rust defaults.
struct UnitParams<T> {
    measurement_side: u32,
    mass_kg: T,
    inertia_kg_m2: T,
    radius_m: T,
    gravity_m_s2: T,
    control_period_s: T,
    estimation_period_s: T,
    torque_max_n_m: T,
    cut_out_speed_m_s: T,
}

impl<T: Scalar> UnitParams<T> {
    fn unit_config(&self) -> Result<UnitConfig<T>, Error> {
        let side = match self.measurement_side {
            ANTISLIP_MEASUREMENT_WHEEL => MeasurementSide::Wheel,
            ANTISLIP_MEASUREMENT_BODY => MeasurementSide::Body,
            other => {
                return Err(
                    Error::new(AntislipStatus::InvalidArgument).with(format_args!(
                        "measurement_side = {other}: must be ANTISLIP_MEASUREMENT_WHEEL (0) or \
                     ANTISLIP_MEASUREMENT_BODY (1)"
                    )),
                );
            }
        };
        let mut unit = UnitConfig::<T>::default()
            .with_nominal_axle(
                self.mass_kg,
                self.inertia_kg_m2,
                self.radius_m,
                self.gravity_m_s2,
            )
            .with_periods(self.control_period_s, self.estimation_period_s);
        unit.estimator.measurement.side = side;
        unit.controller.torque_max = self.torque_max_n_m;
        unit.controller.low_speed.cut_out_speed = self.cut_out_speed_m_s;
        Ok(unit)
    }
}

/// A car's brake control as a plain C struct: the main nominal parameters;
/// everything else (the estimator's RLS and search, the controller's law and
/// gains, the reference shaper, the estimator's gates) keeps the Rust
/// defaults of the library it is linked with. Fill it with
/// `antislip_car_f64_config_default` (or `…_f32_…`), then change fields.
///
/// Each axle's anti-slip unit gets the nominal axle m_i = load share × M,
/// J_i, r̂_i and g (as a scenario's car does), the control and estimation
/// periods, T_max and the cut-out speed.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AntislipCarConfig<T> {
    /// \[bytes\] `sizeof` this struct, as the `*_config_default` function
    /// sets it: a library whose struct grew refuses an older caller's
    /// struct rather than read past it.
    pub struct_size: u32,
    /// How many axles the car has, in 1..=`ANTISLIP_MAX_AXLES`.
    pub axle_count: u32,
    /// M \[kg\]: the car's nominal mass.
    pub mass_kg: T,
    /// g \[m/s²\].
    pub gravity_m_s2: T,
    /// μ0 \[N\]: the running resistance's constant term (model §2, (7)).
    pub resistance_constant_n: T,
    /// μ1 \[N/(m/s)\]: its linear term.
    pub resistance_linear_n_per_m_s: T,
    /// μ2 \[N/(m/s)²\]: its quadratic term.
    pub resistance_quadratic_n_per_m2_s2: T,
    /// h \[s\]: the control period, one update (every unit's and the
    /// reference-speed estimator's).
    pub control_period_s: T,
    /// \[s\]: the estimation period, a whole multiple of h.
    pub estimation_period_s: T,
    /// T_max \[N·m\]: every axle's largest brake torque.
    pub torque_max_n_m: T,
    /// \[m/s\]: below it anti-slip control is cut out and the demand
    /// applies.
    pub cut_out_speed_m_s: T,
    /// A \[–\] in (0, 1]: the sliding floor the recovery release of a frozen
    /// tacho's axle counts on, as a fraction of the estimated peak.
    pub recovery_floor_ratio: T,
    /// w_i/Σw \[–\]: each axle's share of the static load (the first
    /// `axle_count`, summing to 1).
    pub axle_load_share: [T; ANTISLIP_MAX_AXLES],
    /// J_i \[kg·m²\]: each axle's inertia.
    pub axle_inertia_kg_m2: [T; ANTISLIP_MAX_AXLES],
    /// r̂_i \[m\]: each axle's nominal wheel radius.
    pub axle_radius_m: [T; ANTISLIP_MAX_AXLES],
    /// Each axle's bogie (0 = the leading one): an axle whose tacho fails
    /// follows a healthy axle of its bogie.
    pub axle_bogie: [u8; ANTISLIP_MAX_AXLES],
    /// The reference-speed estimator: `ANTISLIP_REFERENCE_SPEED_NONE`,
    /// `…_KALMAN` or `…_FASTEST_AXLE`.
    pub reference_speed: u32,
    /// Every unit's adhesion measurement: `ANTISLIP_MEASUREMENT_WHEEL` or
    /// `…_BODY`.
    pub measurement_side: u32,
}

impl<T: Scalar> Default for AntislipCarConfig<T> {
    /// Four of the paper's wheelsets (Table 3: 8000 kg, 240 kg·m², 0.5 m)
    /// on two bogies, M = 32 000 kg, g = 9.81 m/s², the OSRD commuter
    /// resistance's share of M, h = 1 ms, estimation every 16 ms, the unit
    /// defaults' T_max and cut-out speed, the Kalman reference speed, the
    /// wheel-side measurement, A = 0.4.
    fn default() -> Self {
        let unit = UnitConfig::<T>::default();
        let mass = lit::<T>(32_000.0);
        let resistance = antislip_car::RunningResistance::<T>::osrd_commuter_share(mass);
        let mut axle_bogie = [0u8; N];
        axle_bogie[2] = 1;
        axle_bogie[3] = 1;
        let mut axle_load_share = [T::zero(); N];
        for share in &mut axle_load_share[..4] {
            *share = lit(0.25);
        }
        Self {
            struct_size: size_u32::<Self>(),
            axle_count: 4,
            mass_kg: mass,
            gravity_m_s2: lit(GRAVITY_M_S2),
            resistance_constant_n: resistance.constant_n,
            resistance_linear_n_per_m_s: resistance.linear_n_per_m_s,
            resistance_quadratic_n_per_m2_s2: resistance.quadratic_n_per_m2_s2,
            control_period_s: unit.controller.period,
            estimation_period_s: unit.estimator.period,
            torque_max_n_m: unit.controller.torque_max,
            cut_out_speed_m_s: unit.controller.low_speed.cut_out_speed,
            recovery_floor_ratio: lit(0.4),
            axle_load_share,
            axle_inertia_kg_m2: [lit(240.0); N],
            axle_radius_m: [lit(0.5); N],
            axle_bogie,
            reference_speed: ANTISLIP_REFERENCE_SPEED_KALMAN,
            measurement_side: ANTISLIP_MEASUREMENT_WHEEL,
        }
    }
}

impl<T: Scalar> AntislipCarConfig<T> {
    /// The Rust configuration this struct describes (not yet validated:
    /// `CarUnit::new` does that).
    pub(crate) fn rust(&self) -> Result<CarConfig<T>, Error> {
        check_size::<Self>(self.struct_size)?;
        let n = self.axle_count as usize;
        if !(1..=N).contains(&n) {
            return Err(Error::new(AntislipStatus::InvalidConfig)
                .with(format_args!("axle_count = {n}: must be in 1..={N}")));
        }
        let kind = match self.reference_speed {
            ANTISLIP_REFERENCE_SPEED_NONE => None,
            ANTISLIP_REFERENCE_SPEED_KALMAN => Some(EstimatorKind::Kalman),
            ANTISLIP_REFERENCE_SPEED_FASTEST_AXLE => Some(EstimatorKind::FastestAxle),
            other => {
                return Err(
                    Error::new(AntislipStatus::InvalidArgument).with(format_args!(
                        "reference_speed = {other}: must be ANTISLIP_REFERENCE_SPEED_NONE (0), \
                     _KALMAN (1) or _FASTEST_AXLE (2)"
                    )),
                );
            }
        };
        let resistance = antislip_car::RunningResistance {
            constant_n: self.resistance_constant_n,
            linear_n_per_m_s: self.resistance_linear_n_per_m_s,
            quadratic_n_per_m2_s2: self.resistance_quadratic_n_per_m2_s2,
        };
        let mut car = CarConfig::<T>::uniform(
            n,
            self.mass_kg,
            self.gravity_m_s2,
            resistance,
            antislip_car::AxleNominal::default(),
            UnitConfig::default(),
        );
        car.recovery_floor_ratio = self.recovery_floor_ratio;
        for i in 0..n {
            let share = self.axle_load_share[i];
            car.axles[i] = antislip_car::AxleNominal {
                bogie: self.axle_bogie[i],
                load_share: share,
                inertia_kg_m2: self.axle_inertia_kg_m2[i],
                radius_m: self.axle_radius_m[i],
            };
            car.units[i] = UnitParams {
                measurement_side: self.measurement_side,
                mass_kg: self.mass_kg * share,
                inertia_kg_m2: self.axle_inertia_kg_m2[i],
                radius_m: self.axle_radius_m[i],
                gravity_m_s2: self.gravity_m_s2,
                control_period_s: self.control_period_s,
                estimation_period_s: self.estimation_period_s,
                torque_max_n_m: self.torque_max_n_m,
                cut_out_speed_m_s: self.cut_out_speed_m_s,
            }
            .unit_config()?;
        }
        car.reference_speed = kind.map(|kind| ReferenceSpeedConfig {
            kind,
            period_s: self.control_period_s,
            gravity_m_s2: self.gravity_m_s2,
            axle_count: n,
            ..ReferenceSpeedConfig::default()
        });
        Ok(car)
    }
}

/// One axle's anti-slip unit as a plain C struct: the nominal axle, the
/// periods, T_max, the cut-out speed and the measurement side; everything
/// else keeps the Rust defaults. Fill it with
/// `antislip_axle_f64_config_default` (or `…_f32_…`), then change fields.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AntislipAxleConfig<T> {
    /// \[bytes\] `sizeof` this struct, as `*_config_default` sets it.
    pub struct_size: u32,
    /// `ANTISLIP_MEASUREMENT_WHEEL` or `…_BODY`.
    pub measurement_side: u32,
    /// m \[kg\]: the mass the axle carries (its normal load is m·g).
    pub mass_kg: T,
    /// J \[kg·m²\]: the axle's inertia.
    pub inertia_kg_m2: T,
    /// r̂ \[m\]: the nominal wheel radius.
    pub radius_m: T,
    /// g \[m/s²\].
    pub gravity_m_s2: T,
    /// h \[s\]: the control period, one update.
    pub control_period_s: T,
    /// \[s\]: the estimation period, a whole multiple of h.
    pub estimation_period_s: T,
    /// T_max \[N·m\]: the largest brake torque.
    pub torque_max_n_m: T,
    /// \[m/s\]: below it anti-slip control is cut out.
    pub cut_out_speed_m_s: T,
}

impl<T: Scalar> Default for AntislipAxleConfig<T> {
    /// The Rust unit's defaults: the paper's Table 3 wheelset (8000 kg,
    /// 240 kg·m², 0.5 m, 9.81 m/s²), h = 1 ms, estimation every 16 ms, the
    /// wheel-side measurement.
    fn default() -> Self {
        let unit = UnitConfig::<T>::default();
        let plant = unit.controller.plant;
        Self {
            struct_size: size_u32::<Self>(),
            measurement_side: ANTISLIP_MEASUREMENT_WHEEL,
            mass_kg: plant.mass,
            inertia_kg_m2: plant.inertia,
            radius_m: plant.radius,
            gravity_m_s2: unit.estimator.measurement.gravity,
            control_period_s: unit.controller.period,
            estimation_period_s: unit.estimator.period,
            torque_max_n_m: unit.controller.torque_max,
            cut_out_speed_m_s: unit.controller.low_speed.cut_out_speed,
        }
    }
}

impl<T: Scalar> AntislipAxleConfig<T> {
    pub(crate) fn rust(&self) -> Result<UnitConfig<T>, Error> {
        check_size::<Self>(self.struct_size)?;
        UnitParams {
            measurement_side: self.measurement_side,
            mass_kg: self.mass_kg,
            inertia_kg_m2: self.inertia_kg_m2,
            radius_m: self.radius_m,
            gravity_m_s2: self.gravity_m_s2,
            control_period_s: self.control_period_s,
            estimation_period_s: self.estimation_period_s,
            torque_max_n_m: self.torque_max_n_m,
            cut_out_speed_m_s: self.cut_out_speed_m_s,
        }
        .unit_config()
    }
}

/// What the car's electronics has at the start of one control period (the
/// Rust `CarInput`). A reading the Rust side takes as an `Option` is a
/// value and a `has_…` flag (nonzero: present); a tacho without a reading
/// is NaN. Fill it with `antislip_car_f64_input_default` (every flag 0,
/// every tacho NaN, no demand).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AntislipCarInput<T> {
    /// t \[s\]: the time of this period (k·h on the brake control's clock).
    pub time_s: T,
    /// ω̃_i \[rad/s\]: each axle's tacho; NaN (or anything not finite or
    /// negative): no reading.
    pub wheel_speeds_rad_s: [T; ANTISLIP_MAX_AXLES],
    /// T_b,i \[N·m\]: each axle's measured brake torque over the last
    /// period, read where bit i of `applied_torques_mask` is set (else the
    /// unit's own last command).
    pub applied_torques_n_m: [T; ANTISLIP_MAX_AXLES],
    /// a_m \[m/s²\]: the longitudinal accelerometer, positive forwards
    /// (read if `has_acceleration`).
    pub acceleration_m_s2: T,
    /// \[m/s\]: a ground-speed sensor (read if `has_ground_speed`).
    pub ground_speed_m_s: T,
    /// tan θ \[–\]: the track gradient, positive uphill (read if
    /// `has_gradient`).
    pub gradient: T,
    /// v \[m/s\]: a measured vehicle speed, used only by a car without a
    /// reference-speed estimator (read if `has_vehicle_speed`).
    pub vehicle_speed_m_s: T,
    /// The demand's value: \[N·m\], \[N\] or \[m/s²\] by `demand_kind`.
    pub demand_value: T,
    /// W \[N\]: the curve resistance the brake control is told (0: none).
    pub curve_resistance_n: T,
    /// `ANTISLIP_DEMAND_RELEASED`, `…_MAXIMUM`, `…_AXLE_TORQUE`,
    /// `…_FORCE` or `…_DECELERATION`.
    pub demand_kind: u32,
    /// Bit i: `applied_torques_n_m[i]` is a measurement.
    pub applied_torques_mask: u8,
    /// Nonzero: `acceleration_m_s2` is a reading.
    pub has_acceleration: u8,
    /// Nonzero: `ground_speed_m_s` is a reading.
    pub has_ground_speed: u8,
    /// Nonzero: `gradient` is known.
    pub has_gradient: u8,
    /// Nonzero: `vehicle_speed_m_s` is a reading.
    pub has_vehicle_speed: u8,
}

impl<T: Scalar> Default for AntislipCarInput<T> {
    fn default() -> Self {
        Self::from_rust(&CarInput::default())
    }
}

fn opt<T: Scalar>(present: u8, value: T) -> Option<T> {
    flag(present).then_some(value)
}

fn unopt<T: Scalar>(value: Option<T>) -> (u8, T) {
    value.map_or((0, nan()), |v| (1, v))
}

impl<T: Scalar> AntislipCarInput<T> {
    /// The Rust input.
    pub(crate) fn rust(&self) -> Result<CarInput<T>, Error> {
        let v = self.demand_value;
        let demand = match self.demand_kind {
            ANTISLIP_DEMAND_RELEASED => BrakeDemand::Released,
            ANTISLIP_DEMAND_MAXIMUM => BrakeDemand::Maximum,
            ANTISLIP_DEMAND_AXLE_TORQUE => BrakeDemand::AxleTorque(v),
            ANTISLIP_DEMAND_FORCE => BrakeDemand::Force(v),
            ANTISLIP_DEMAND_DECELERATION => BrakeDemand::Deceleration(v),
            other => {
                return Err(
                    Error::new(AntislipStatus::InvalidArgument).with(format_args!(
                        "demand_kind = {other}: must be one of ANTISLIP_DEMAND_RELEASED (0) .. \
                     ANTISLIP_DEMAND_DECELERATION (4)"
                    )),
                );
            }
        };
        Ok(CarInput {
            time_s: self.time_s,
            wheel_speeds_rad_s: self.wheel_speeds_rad_s,
            acceleration_m_s2: opt(self.has_acceleration, self.acceleration_m_s2),
            ground_speed_m_s: opt(self.has_ground_speed, self.ground_speed_m_s),
            gradient: opt(self.has_gradient, self.gradient),
            vehicle_speed_m_s: opt(self.has_vehicle_speed, self.vehicle_speed_m_s),
            demand,
            curve_resistance_n: self.curve_resistance_n,
            applied_torques_n_m: core::array::from_fn(|i| {
                (self.applied_torques_mask & (1 << i) != 0).then_some(self.applied_torques_n_m[i])
            }),
        })
    }

    /// The C input of a Rust input (a demand kind added later in Rust
    /// becomes "released").
    pub fn from_rust(input: &CarInput<T>) -> Self {
        let (kind, value) = match input.demand {
            BrakeDemand::Released => (ANTISLIP_DEMAND_RELEASED, nan()),
            BrakeDemand::Maximum => (ANTISLIP_DEMAND_MAXIMUM, nan()),
            BrakeDemand::AxleTorque(t) => (ANTISLIP_DEMAND_AXLE_TORQUE, t),
            BrakeDemand::Force(f) => (ANTISLIP_DEMAND_FORCE, f),
            BrakeDemand::Deceleration(a) => (ANTISLIP_DEMAND_DECELERATION, a),
            _ => (ANTISLIP_DEMAND_RELEASED, nan()),
        };
        let (has_acceleration, acceleration_m_s2) = unopt(input.acceleration_m_s2);
        let (has_ground_speed, ground_speed_m_s) = unopt(input.ground_speed_m_s);
        let (has_gradient, gradient) = unopt(input.gradient);
        let (has_vehicle_speed, vehicle_speed_m_s) = unopt(input.vehicle_speed_m_s);
        let mut mask = 0u8;
        let mut applied = [nan(); N];
        for (i, t) in input.applied_torques_n_m.iter().enumerate() {
            if let Some(t) = t {
                mask |= 1 << i;
                applied[i] = *t;
            }
        }
        Self {
            time_s: input.time_s,
            wheel_speeds_rad_s: input.wheel_speeds_rad_s,
            applied_torques_n_m: applied,
            acceleration_m_s2,
            ground_speed_m_s,
            gradient,
            vehicle_speed_m_s,
            demand_value: value,
            curve_resistance_n: input.curve_resistance_n,
            demand_kind: kind,
            applied_torques_mask: mask,
            has_acceleration,
            has_ground_speed,
            has_gradient,
            has_vehicle_speed,
        }
    }
}

/// The car's health this period (the Rust `CarHealth`): bit i of each mask
/// is axle i.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AntislipCarHealth {
    /// The reference-speed estimator's health bits
    /// (`antislip_reference_speed::Health`), 0 without one.
    pub speed: u16,
    /// Axles whose tacho is found faulty (they follow a partner).
    pub tacho_faults: u8,
    /// Axles whose tacho is found frozen (a subset of `tacho_faults`).
    pub frozen_tachos: u8,
    /// Axles released to recover from a slide a frozen tacho hid.
    pub released: u8,
    /// Axles whose controller fell back (an input it could not use).
    pub fallback: u8,
    /// Axles whose supervisor is in fail-safe.
    pub failsafe: u8,
    /// Axles whose anti-slip control is cut out (low speed).
    pub cut_out: u8,
    /// Axles whose wheel-diameter calibration is learning this period.
    pub calibrating: u8,
}

impl From<CarHealth> for AntislipCarHealth {
    fn from(h: CarHealth) -> Self {
        Self {
            speed: h.speed,
            tacho_faults: h.tacho_faults,
            frozen_tachos: h.frozen_tachos,
            released: h.released,
            fallback: h.fallback,
            failsafe: h.failsafe,
            cut_out: h.cut_out,
            calibrating: h.calibrating,
        }
    }
}

/// What one control period of the car gives (the Rust `CarOutput`'s
/// commands, speed and health; each axle's unit in full through
/// `antislip_car_f64_axle_output`). Every number is finite except the
/// NaN of an absent value (documented per field).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AntislipCarOutput<T> {
    /// T_cmd,i \[N·m\]: each axle's brake torque command, in [0, T_max]
    /// (0 beyond `axle_count`).
    pub torque_commands_n_m: [T; ANTISLIP_MAX_AXLES],
    /// T_demand,i \[N·m\]: what the demand asked of each axle.
    pub demand_torques_n_m: [T; ANTISLIP_MAX_AXLES],
    /// \[N·m\]: each axle's own unit's command, before the tacho-fault
    /// fallback.
    pub unit_torques_n_m: [T; ANTISLIP_MAX_AXLES],
    /// v̂ \[m/s\]: the vehicle speed the units were given.
    pub speed_m_s: T,
    /// v̄ \[m/s\]: the estimator's upper bound of v, on which the cut-out is
    /// decided; NaN without an estimator.
    pub speed_bound_m_s: T,
    /// \[m²/s²\]: the variance of v̂; NaN without an estimator.
    pub speed_variance_m2_s2: T,
    /// b̂ \[m/s²\]: the accelerometer bias estimate; NaN without an
    /// estimator.
    pub bias_m_s2: T,
    /// k_i \[–\]: each axle's wheel-diameter calibration ratio (true radius
    /// over nominal as learnt; 1 without the calibration, and beyond
    /// `axle_count`).
    pub radius_ratios: [T; ANTISLIP_MAX_AXLES],
    /// The car's health.
    pub health: AntislipCarHealth,
    /// The axle whose command each axle follows (its tacho failed), or
    /// `ANTISLIP_FOLLOWS_NONE`.
    pub follows: [u8; ANTISLIP_MAX_AXLES],
    /// Bit i: axle i updated the speed estimate (0 without an estimator).
    pub axles_used: u8,
    /// Nonzero: the ground speed updated the estimate.
    pub ground_speed_used: u8,
    /// Nonzero: the car has a reference-speed estimator (the fields marked
    /// "NaN without an estimator" are set).
    pub has_reference_speed: u8,
}

impl<T: Scalar> AntislipCarOutput<T> {
    /// The C output of a Rust output.
    pub fn from_rust(out: &CarOutput<T>) -> Self {
        let speed = out.reference_speed.as_ref();
        Self {
            torque_commands_n_m: out.torque_commands_n_m,
            demand_torques_n_m: out.demand_torques_n_m,
            unit_torques_n_m: core::array::from_fn(|i| out.units[i].torque_n_m),
            speed_m_s: out.speed_m_s,
            speed_bound_m_s: out.speed_bound_m_s.unwrap_or_else(nan),
            speed_variance_m2_s2: speed.map_or_else(nan, |s| s.variance_m2_s2),
            bias_m_s2: speed.map_or_else(nan, |s| s.bias_m_s2),
            radius_ratios: out.radius_ratios,
            health: out.health.into(),
            follows: out.follows.map(|f| f.unwrap_or(ANTISLIP_FOLLOWS_NONE)),
            axles_used: speed.map_or(0, |s| s.axles_used),
            ground_speed_used: speed.map_or(0, |s| u8::from(s.ground_speed_used)),
            has_reference_speed: u8::from(speed.is_some()),
        }
    }
}

/// What one axle's anti-slip unit has at the start of a control period
/// (the Rust `UnitInput`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AntislipAxleInput<T> {
    /// ω̃ \[rad/s\]: the axle's tacho.
    pub wheel_speed_rad_s: T,
    /// v \[m/s\]: the vehicle speed, measured or estimated.
    pub vehicle_speed_m_s: T,
    /// v̄ \[m/s\]: a speed the vehicle is taken not to exceed, on which the
    /// cut-out is decided (read if `has_vehicle_speed_bound`; else v).
    pub vehicle_speed_bound_m_s: T,
    /// T_demand \[N·m\]: the brake torque asked of this axle; +inf: the
    /// maximum; ≤ 0: no brake.
    pub demand_torque_n_m: T,
    /// T_b \[N·m\]: the measured brake torque over the last period (read if
    /// `has_applied_torque`; else the unit's own last command).
    pub applied_torque_n_m: T,
    /// f + W \[N\]: the running plus curve resistance the brake control
    /// knows, 0 when none.
    pub resistance_force_n: T,
    /// Nonzero: `vehicle_speed_bound_m_s` is set.
    pub has_vehicle_speed_bound: u8,
    /// Nonzero: `applied_torque_n_m` is a measurement.
    pub has_applied_torque: u8,
}

impl<T: Scalar> AntislipAxleInput<T> {
    pub(crate) fn rust(&self) -> UnitInput<T> {
        UnitInput {
            wheel_speed_rad_s: self.wheel_speed_rad_s,
            vehicle_speed_m_s: self.vehicle_speed_m_s,
            vehicle_speed_bound_m_s: opt(
                self.has_vehicle_speed_bound,
                self.vehicle_speed_bound_m_s,
            ),
            demand_torque_n_m: self.demand_torque_n_m,
            applied_torque_n_m: opt(self.has_applied_torque, self.applied_torque_n_m),
            resistance_force_n: self.resistance_force_n,
        }
    }

    /// The C input of a Rust input.
    pub fn from_rust(input: &UnitInput<T>) -> Self {
        let (has_vehicle_speed_bound, vehicle_speed_bound_m_s) =
            unopt(input.vehicle_speed_bound_m_s);
        let (has_applied_torque, applied_torque_n_m) = unopt(input.applied_torque_n_m);
        Self {
            wheel_speed_rad_s: input.wheel_speed_rad_s,
            vehicle_speed_m_s: input.vehicle_speed_m_s,
            vehicle_speed_bound_m_s,
            demand_torque_n_m: input.demand_torque_n_m,
            applied_torque_n_m,
            resistance_force_n: input.resistance_force_n,
            has_vehicle_speed_bound,
            has_applied_torque,
        }
    }
}

/// What one control period of an axle's anti-slip unit gives (the Rust
/// `UnitOutput`, its controller's main diagnostics included).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AntislipAxleOutput<T> {
    /// T_cmd \[N·m\]: the torque to command, finite, in [0, T_max].
    pub torque_n_m: T,
    /// v_s = v − r̂·ω̃ \[m/s\]: the measured slip velocity.
    pub slip_velocity_m_s: T,
    /// \[m/s\]: what the reference shaper was driven towards.
    pub target_m_s: T,
    /// v_s,ref \[m/s\]: the shaped reference (before the low-speed limit).
    pub reference_m_s: T,
    /// v̇_s,ref \[m/s²\]: the shaper's rate.
    pub reference_rate_m_s2: T,
    /// F̂_a \[N\]: the adhesion force fed forward.
    pub adhesion_force_n: T,
    /// v̂_s* \[m/s\]: the estimator's latest optimum.
    pub optimum_m_s: T,
    /// β̂ = [c1 \[–\], c2 \[–\], a \[s/m\], b \[s/m\]]: the estimated curve.
    pub parameters: [T; 4],
    /// v_s* \[m/s\]: the exact peak of β̂ (model §3.1).
    pub peak_slip_velocity_m_s: T,
    /// μ* \[–\]: the peak adhesion of β̂.
    pub peak_mu: T,
    /// v̂_s \[m/s\]: the sample the estimator ran on; NaN unless
    /// `estimation` is `ANTISLIP_ESTIMATION_UPDATED`.
    pub sample_slip_velocity_m_s: T,
    /// μ̂ \[–\]: the sample's adhesion; NaN unless updated.
    pub sample_mu: T,
    /// s \[m/s\]: the controller's sliding variable.
    pub sliding_variable_m_s: T,
    /// v_s,ref \[m/s\]: the reference the law tracked (after the low-speed
    /// limit).
    pub limited_reference_m_s: T,
    /// T_ctrl \[N·m\]: the law's torque before the demand and saturation.
    pub controller_torque_n_m: T,
    /// \[N·m\]: the demand the controller used (clamped to [0, T_max]).
    pub controller_demand_torque_n_m: T,
    /// Samples rejected within the estimator's health window (0 when
    /// healthy).
    pub rejected_samples: u32,
    /// Samples the RLS has rejected since the unit was built, as its
    /// update this period counts them (what `antislip run`'s
    /// `rejected_samples` metric sums); 0 unless `estimation` is
    /// `ANTISLIP_ESTIMATION_UPDATED`.
    pub rls_rejected_samples: u32,
    /// `ANTISLIP_ESTIMATION_SKIPPED`, `…_NO_SAMPLE` or `…_UPDATED`.
    pub estimation: u8,
    /// The active limit: 0 none, 1 the demand, 2 T_max, 3 zero.
    pub active_limit: u8,
    /// Nonzero: the controller fell back to a safe torque.
    pub fallback: u8,
    /// Nonzero: the fail-safe holds the demand.
    pub failsafe: u8,
    /// Nonzero: below the cut-out speed.
    pub cut_out: u8,
    /// The estimator's health bits (`ANTISLIP_ESTIMATOR_…`), 0: healthy
    /// (besides `rejected_samples`).
    pub estimator_health: u8,
}

impl<T: Scalar> AntislipAxleOutput<T> {
    /// The C output of a Rust output.
    pub fn from_rust(out: &UnitOutput<T>) -> Self {
        let (estimation, sample, rls_rejected_samples) = match &out.estimation {
            EstimationStep::Skipped => (ANTISLIP_ESTIMATION_SKIPPED, None, 0),
            EstimationStep::NoSample => (ANTISLIP_ESTIMATION_NO_SAMPLE, None, 0),
            EstimationStep::Updated { sample, output } => (
                ANTISLIP_ESTIMATION_UPDATED,
                Some(*sample),
                output.rls.rejected,
            ),
        };
        let d = &out.controller;
        let e = &out.health.estimator;
        Self {
            torque_n_m: out.torque_n_m,
            slip_velocity_m_s: out.slip_velocity_m_s,
            target_m_s: out.target_m_s,
            reference_m_s: out.reference_m_s,
            reference_rate_m_s2: out.reference_rate_m_s2,
            adhesion_force_n: out.adhesion_force_n,
            optimum_m_s: out.optimum_m_s,
            parameters: out.parameters,
            peak_slip_velocity_m_s: out.peak.slip_velocity,
            peak_mu: out.peak.mu,
            sample_slip_velocity_m_s: sample.map_or_else(nan, |s| s.slip_velocity),
            sample_mu: sample.map_or_else(nan, |s| s.mu),
            sliding_variable_m_s: d.sliding_variable,
            limited_reference_m_s: d.reference,
            controller_torque_n_m: d.controller_torque,
            controller_demand_torque_n_m: d.demand_torque,
            rejected_samples: e.rejected_samples,
            rls_rejected_samples,
            estimation,
            active_limit: match d.limit {
                ActiveLimit::None => 0,
                ActiveLimit::Demand => 1,
                ActiveLimit::Upper => 2,
                ActiveLimit::Lower => 3,
            },
            fallback: u8::from(out.health.fallback),
            failsafe: u8::from(out.health.failsafe),
            cut_out: u8::from(out.health.cut_out),
            estimator_health: (u8::from(e.insufficient_excitation)
                * ANTISLIP_ESTIMATOR_INSUFFICIENT_EXCITATION)
                | (u8::from(e.covariance_at_bound) * ANTISLIP_ESTIMATOR_COVARIANCE_AT_BOUND),
        }
    }
}

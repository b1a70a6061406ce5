//! What a car's brake control gets and gives each control period.

use antislip_reference_speed::ReferenceSpeedOutput;
use antislip_wsp::{UnitInput, UnitOutput};

use crate::{BrakeDemand, MAX_AXLES};

/// Exactly what a car's WSP electronics has at the start of a control
/// period. SI units; arrays have one slot per axle (the first
/// `axle_count` are read).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarInput<T, const N: usize = MAX_AXLES> {
    /// t \[s\]: the time of this period (k·h on the brake control's clock).
    pub time_s: T,
    /// ω̃_i \[rad/s\]: each axle's tacho. NaN (or anything not finite or
    /// negative) when a tacho has no reading.
    pub wheel_speeds_rad_s: [T; N],
    /// a_m \[m/s²\]: the longitudinal accelerometer, positive forwards,
    /// when one is fitted and reads.
    pub acceleration_m_s2: Option<T>,
    /// \[m/s\]: a ground-speed sensor (radar, GNSS), when fitted and
    /// reading.
    pub ground_speed_m_s: Option<T>,
    /// tan θ \[–\]: the track gradient (rise over run, positive uphill),
    /// when the brake control knows it (a line map).
    pub gradient: Option<T>,
    /// v \[m/s\]: a measured vehicle speed, read only by a car without a
    /// reference-speed estimator (a simulation's ideal speed source).
    /// `None` there: the units get NaN and fall back (say so in their
    /// health) — the safe side.
    pub vehicle_speed_m_s: Option<T>,
    /// The car's brake demand.
    pub demand: BrakeDemand<T>,
    /// W \[N\]: the curve resistance the brake control is told (a line
    /// map; the paper's controller knows W, (10)); 0 when it is not.
    pub curve_resistance_n: T,
    /// T_b,i \[N·m\]: each axle's brake torque over the last period where
    /// the brake control measures it (e.g. from the cylinder pressure);
    /// `None`: its unit's own last command.
    pub applied_torques_n_m: [Option<T>; N],
}

impl<T: num_traits::Float, const N: usize> Default for CarInput<T, N> {
    /// No reading from any sensor, no demand, at t = 0.
    fn default() -> Self {
        Self {
            time_s: T::zero(),
            wheel_speeds_rad_s: [T::nan(); N],
            acceleration_m_s2: None,
            ground_speed_m_s: None,
            gradient: None,
            vehicle_speed_m_s: None,
            demand: BrakeDemand::Released,
            curve_resistance_n: T::zero(),
            applied_torques_n_m: [None; N],
        }
    }
}

/// The car's health this period, for the driver's display and the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CarHealth {
    /// Bit i: axle i's tacho is found faulty (its axle follows a partner,
    /// see [`CarOutput::follows`]).
    pub tacho_faults: u8,
    /// Bit i: axle i's tacho is found frozen (a subset of `tacho_faults`).
    pub frozen_tachos: u8,
    /// Bit i: axle i is released to recover from a slide its frozen tacho
    /// hid.
    pub released: u8,
    /// Bit i: axle i's controller fell back (an input it could not use).
    pub fallback: u8,
    /// Bit i: axle i's supervisor is in fail-safe.
    pub failsafe: u8,
    /// Bit i: axle i's anti-slip control is cut out (low speed).
    pub cut_out: u8,
    /// Bit i: axle i's wheel-diameter ratio learnt this period (clear:
    /// frozen, or the calibration is off).
    pub calibrating: u8,
    /// The reference-speed estimator's health bits
    /// (`antislip_reference_speed::Health`), 0 without one.
    pub speed: u16,
}

/// Everything one control period gives: the commands, the speed estimate
/// and everything worth logging. Every number is finite whatever the
/// input (each unit's torque is, and so are the estimator's outputs).
#[derive(Debug, Clone, Copy, PartialEq)]
#[must_use]
pub struct CarOutput<T, const N: usize = MAX_AXLES> {
    /// T_cmd,i \[N·m\]: each axle's brake torque command, in [0, T_max]:
    /// its unit's, or, for an axle whose tacho failed, its partner's (its
    /// measured applied torque where that is given, else its command)
    /// scaled by the load shares (0 while it is released to recover).
    pub torque_commands_n_m: [T; N],
    /// T_demand,i \[N·m\]: what the demand asked of each axle.
    pub demand_torques_n_m: [T; N],
    /// v̂ \[m/s\]: the vehicle speed the units were given (the estimate,
    /// or the given speed without an estimator).
    pub speed_m_s: T,
    /// v̄ \[m/s\]: the estimator's upper bound of v, on which the units
    /// decide the cut-out (`None` without an estimator).
    pub speed_bound_m_s: Option<T>,
    /// The reference-speed estimator's output, when the car has one.
    pub reference_speed: Option<ReferenceSpeedOutput<T>>,
    /// The axle whose command each axle follows (its tacho failed), or
    /// `None`.
    pub follows: [Option<u8>; N],
    /// k_i = r_i/r̂_i \[–\]: each axle's wheel-radius ratio as the
    /// diameter calibration has learnt it (1 when it is off); the car
    /// reads axle i's tacho as k_i·ω̃_i.
    pub radius_ratios: [T; N],
    /// What each unit was given.
    pub unit_inputs: [UnitInput<T>; N],
    /// What each unit gave (its torque before the tacho-fault fallback).
    pub units: [UnitOutput<T>; N],
    /// The car's health.
    pub health: CarHealth,
}

//! What goes into and comes out of every control period.

use antislip_adhesion::Peak;
use antislip_controller::Diagnostics;
use antislip_estimator::{EstimatorOutput, Health, Sample};

/// What a brake controller has for one axle at the start of a control
/// period. SI units.
///
/// The unit counts its periods itself (one call of
/// [`AntiSlipUnit::update`](crate::AntiSlipUnit::update) is one control
/// period h), so there is no time field: its clock is k·h, never an
/// accumulated sum.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct UnitInput<T> {
    /// ω̃ [rad/s]: the axle's measured angular speed (tacho).
    pub wheel_speed_rad_s: T,
    /// v [m/s]: the vehicle speed, measured or estimated (a reference-speed
    /// estimator's output).
    pub vehicle_speed_m_s: T,
    /// v̄ [m/s]: a speed the vehicle is taken not to exceed, the
    /// reference-speed estimator's upper bound
    /// (`antislip_reference_speed::ReferenceSpeedOutput::speed_upper_bound_m_s`):
    /// the low-speed cut-out is decided on max(v, v̄), so an estimate that
    /// may be too low does not cut out anti-slip control while the car
    /// still runs above the cut-out speed
    /// ([`antislip_controller::ControllerInput::vehicle_speed_bound`]).
    /// The slip and everything else use `vehicle_speed_m_s`. `None` (a
    /// measured speed): the cut-out is decided on `vehicle_speed_m_s`.
    #[cfg_attr(feature = "serde", serde(default))]
    pub vehicle_speed_bound_m_s: Option<T>,
    /// T_demand [N·m]: the brake torque the driver or the brake control asks
    /// of this axle; anti-slip only ever reduces it. `+inf` means "maximum"
    /// (emergency: track the optimum, bounded by T_max); ≤ 0 means no brake.
    pub demand_torque_n_m: T,
    /// T_b [N·m]: the brake torque applied over the last period, where the
    /// brake control measures it (e.g. from the cylinder pressure). `None`:
    /// the unit's own command of the previous period, held (an ideal
    /// actuator). Read by the wheel-side measurement, on estimation periods.
    pub applied_torque_n_m: Option<T>,
    /// f + W \[N\]: the nominal running plus curve resistance the brake
    /// control knows (model §2.1, §2.2), 0 when it knows none. Fed forward by
    /// the controller (if `controller.feedforward.resistance`) and read by
    /// the body-side measurement.
    pub resistance_force_n: T,
}

/// What the estimator did in this control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum EstimationStep<T> {
    /// Not an estimation period: the estimator did not run.
    #[default]
    Skipped,
    /// An estimation period without a sample: the measurement filter was
    /// settling, an input was not finite, or (ideal side) the oracle gave
    /// none. The estimator did not run; the estimate is unchanged.
    NoSample,
    /// The estimator ran on `sample` (accepted or rejected: see the output's
    /// `rls.status`).
    Updated {
        /// The sample (v̂_s \[m/s\], μ̂ \[–\]) the estimator ran on.
        sample: Sample<T>,
        /// Its output this period: β̂, v̂_s*, μ̂*, health, the RLS and
        /// search diagnostics.
        output: EstimatorOutput<T>,
    },
}

impl<T: Copy> EstimationStep<T> {
    /// True on an estimation period (every N-th control period, from the
    /// first), whether or not there was a sample.
    pub fn is_estimation_period(&self) -> bool {
        !matches!(self, Self::Skipped)
    }

    /// The sample the estimator ran on this period, if it ran.
    pub fn sample(&self) -> Option<Sample<T>> {
        match *self {
            Self::Updated { sample, .. } => Some(sample),
            _ => None,
        }
    }

    /// The estimator's output this period, if it ran.
    pub fn output(&self) -> Option<&EstimatorOutput<T>> {
        match self {
            Self::Updated { output, .. } => Some(output),
            _ => None,
        }
    }
}

/// Whether the unit's output can be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct UnitHealth {
    /// The estimator's latest health flags (excitation, covariance bound,
    /// rejected samples).
    pub estimator: Health,
    /// The controller fell back to a safe torque (an input was not finite or
    /// the law overflowed).
    pub fallback: bool,
    /// The fail-safe holds the demand (the brake stayed released too long).
    pub failsafe: bool,
    /// Below the cut-out speed: anti-slip control is inhibited and the
    /// demand applies (a normal mode at the end of a stop, not a fault).
    pub cut_out: bool,
}

impl UnitHealth {
    /// The estimator is healthy and the controller neither fell back nor
    /// tripped the fail-safe.
    pub fn is_healthy(&self) -> bool {
        self.estimator.is_healthy() && !self.fallback && !self.failsafe
    }
}

/// Everything worth logging from one control period. One code path feeds
/// the simulator's log, the Python dicts, the firmware's checksums and the
/// tests.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[must_use]
pub struct UnitOutput<T> {
    /// T_cmd [N·m]: the torque to command to the brake. Always finite, in
    /// [0, T_max], and never above the demand the controller used
    /// ([`Diagnostics::demand_torque`]: the input clamped to [0, T_max], a
    /// NaN demand replaced by the last usable one).
    pub torque_n_m: T,
    /// ω [rad/s]: the wheel speed the slip and the controller read this
    /// period: the tacho's ω̃ or, with the measurement front end enabled,
    /// its estimate ω̂.
    pub wheel_speed_rad_s: T,
    /// v_s = v − r̂·ω [m/s]: the measured slip velocity the controller was
    /// given (ω as in `wheel_speed_rad_s`).
    pub slip_velocity_m_s: T,
    /// [m/s]: what the reference shaper was driven towards this period: the
    /// estimated optimum ([`UnitOutput::optimum_m_s`]), or the oracle's true
    /// optimum where it gives one.
    pub target_m_s: T,
    /// v_s,ref [m/s]: the shaped reference given to the controller (before
    /// its low-speed limit; the limited one is [`Diagnostics::reference`]).
    pub reference_m_s: T,
    /// v̇_s,ref [m/s²]: the shaper's rate, fed forward.
    pub reference_rate_m_s2: T,
    /// F̂_a \[N\]: the adhesion force fed forward, μ(v_s; β̂)·m·g on the
    /// estimated curve (or on the oracle's true curve).
    pub adhesion_force_n: T,
    /// v̂_s* [m/s]: the estimator's latest optimum, the shaper's target
    /// (before the first sample: the exact peak of the initial curve β₀).
    pub optimum_m_s: T,
    /// β̂ = [c1 \[–\], c2 \[–\], a \[s/m\], b \[s/m\]]: the estimated curve the
    /// feedforward read this period (before the first sample: β₀).
    pub parameters: [T; 4],
    /// The exact peak (model §3.1) of β̂: v_s* \[m/s\], μ* \[–\]. Updated
    /// when the estimator runs.
    pub peak: Peak<T>,
    /// What the estimator did this period, with its output when it ran
    /// (the latest is [`AntiSlipUnit::estimate`](crate::AntiSlipUnit::estimate)).
    pub estimation: EstimationStep<T>,
    /// The controller's diagnostics (sliding variable, law state, active
    /// limit, fallback, fail-safe, cut-out, …).
    pub controller: Diagnostics<T>,
    /// Health of the estimator and the controller, at a glance.
    pub health: UnitHealth,
}

//! What goes into and comes out of every control period.

use core::fmt;

/// The measurements and estimates a brake controller is given each period.
/// SI units. The controller knows neither the adhesion model nor the
/// estimator: it is given the slip, the reference and the force estimate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ControllerInput<T> {
    /// v_s [m/s]: measured slip velocity v − r·ω (1)(9).
    pub slip_velocity: T,
    /// v_s,ref [m/s]: the slip velocity to track (the estimated optimum).
    pub reference: T,
    /// dv_s,ref/dt [m/s²]: the reference's rate of change (0 for a
    /// piecewise-constant reference).
    pub reference_rate: T,
    /// F̂_a \[N\]: estimated adhesion force, μ(v_s; β̂)·m·g or measured.
    pub adhesion_force: T,
    /// f + W \[N\]: nominal running plus curve resistance (7)(10).
    pub resistance_force: T,
    /// T_demand [N·m]: the brake torque the driver or the brake controller
    /// asks for; anti-slip only ever reduces it. `+inf` means "maximum"
    /// (emergency: track the optimum, bounded by T_max); ≤ 0 means no brake.
    pub demand_torque: T,
    /// v [m/s]: measured vehicle speed.
    pub vehicle_speed: T,
    /// v̄ [m/s]: a speed the vehicle is taken not to exceed (a
    /// reference-speed estimator's upper bound, e.g. v̂ + k·σ_v), on which
    /// the low-speed cut-out is decided: control is inhibited only when
    /// max(v, v̄) < [`crate::LowSpeed::cut_out_speed`], so an estimate that
    /// may be too low cannot cut out a sliding wheel while the car still
    /// runs above the cut-out. Everything else (slip, low-speed slip limit,
    /// rule thresholds) uses [`Self::vehicle_speed`]. `None`, or a value
    /// that is not finite: the cut-out is decided on `vehicle_speed`.
    pub vehicle_speed_bound: Option<T>,
    /// ω [rad/s]: measured wheel angular speed.
    pub wheel_speed: T,
}

/// Which input (or computation) made the controller fall back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum FallbackCause {
    /// [`ControllerInput::slip_velocity`] was not finite.
    SlipVelocity,
    /// [`ControllerInput::reference`] was not finite.
    Reference,
    /// [`ControllerInput::reference_rate`] was not finite.
    ReferenceRate,
    /// [`ControllerInput::adhesion_force`] was not finite.
    AdhesionForce,
    /// [`ControllerInput::resistance_force`] was not finite.
    ResistanceForce,
    /// [`ControllerInput::demand_torque`] was NaN or −∞ (+∞ is "maximum").
    DemandTorque,
    /// [`ControllerInput::vehicle_speed`] was not finite.
    VehicleSpeed,
    /// [`ControllerInput::wheel_speed`] was not finite.
    WheelSpeed,
    /// Every input was finite but the control law overflowed (a torque or a
    /// state that is not finite); the law's state was not updated.
    Overflow,
}

impl fmt::Display for FallbackCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::SlipVelocity => "slip velocity is not finite",
            Self::Reference => "slip reference is not finite",
            Self::ReferenceRate => "slip reference rate is not finite",
            Self::AdhesionForce => "adhesion force estimate is not finite",
            Self::ResistanceForce => "resistance force is not finite",
            Self::DemandTorque => "demand torque is NaN or -inf",
            Self::VehicleSpeed => "vehicle speed is not finite",
            Self::WheelSpeed => "wheel speed is not finite",
            Self::Overflow => "control law overflowed",
        })
    }
}

/// Which limit decided the commanded torque.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ActiveLimit {
    /// T_cmd = T_ctrl: the controller's torque is applied as computed.
    #[default]
    None,
    /// The demand is the smaller: T_cmd = T_demand < T_ctrl.
    Demand,
    /// The controller asks for more than T_max (and the demand allows it).
    Upper,
    /// The controller asks for a negative torque: T_cmd = 0.
    Lower,
}

/// The state of the rule-based wheel-slide-protection baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum RuleState {
    /// (Re-)apply: the torque rises at the re-apply rate towards the demand.
    #[default]
    Apply,
    /// Hold: the torque is kept (the wheel is recovering).
    Hold,
    /// Release: the torque falls at the release rate (dump valve venting).
    Release,
}

impl fmt::Display for RuleState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Apply => "apply",
            Self::Hold => "hold",
            Self::Release => "release",
        })
    }
}

/// The phase of the threshold law with [`crate::RulePhases::Full`]: the
/// industry (Bosch-ABS-style) cycle, numbered as the Bosch automotive
/// handbook numbers it (secondary copy; see [`crate::RulePhases::Full`] for
/// the transition table). The valve action of each phase is its
/// [`RuleState`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum RulePhase {
    /// Phase 1: the torque rises with the demand at the normal rate.
    #[default]
    Apply,
    /// Phase 2: the wheel decelerates faster than a (−a crossed): hold.
    HoldDeceleration,
    /// Phase 3: slip past λ1 (or the speed difference): vent until the wheel
    /// deceleration is back within a, or the venting timer runs out.
    Release,
    /// Phases 4 and 6: the wheel spins back up: hold.
    HoldAcceleration,
    /// Phase 5: the wheel spins up faster than +A: re-apply at the fast rate.
    FastReapply,
    /// Phase 7: pulsed re-apply (fill, hold, fill, …) until −a is crossed
    /// again or the demand is reached.
    Pulse,
}

impl RulePhase {
    /// The valve action of the phase.
    pub const fn action(self) -> RuleState {
        match self {
            Self::Apply | Self::FastReapply | Self::Pulse => RuleState::Apply,
            Self::HoldDeceleration | Self::HoldAcceleration => RuleState::Hold,
            Self::Release => RuleState::Release,
        }
    }

    /// The phase's number in the cycle (4 for phases 4 and 6).
    pub const fn number(self) -> u8 {
        match self {
            Self::Apply => 1,
            Self::HoldDeceleration => 2,
            Self::Release => 3,
            Self::HoldAcceleration => 4,
            Self::FastReapply => 5,
            Self::Pulse => 7,
        }
    }
}

impl fmt::Display for RulePhase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Apply => "apply",
            Self::HoldDeceleration => "hold-deceleration",
            Self::Release => "release",
            Self::HoldAcceleration => "hold-acceleration",
            Self::FastReapply => "fast-reapply",
            Self::Pulse => "pulse",
        })
    }
}

/// Everything worth logging from one control period. One code path feeds
/// the simulator's log, the Python arrays and the tests.
///
/// Only the torques are guaranteed finite; the other values are what the
/// controller computed and can be NaN when an input was (see `fallback`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Diagnostics<T> {
    /// s = v_s − v_s,ref [m/s], the sliding variable (34).
    pub sliding_variable: T,
    /// v_s,ref [m/s]: the reference the law tracked, after the low-speed
    /// slip-ratio limit ([`crate::LowSpeed::max_slip_ratio`]).
    pub reference: T,
    /// True when the slip-ratio limit cut the input reference (its rate was
    /// then not fed forward).
    pub reference_limited: bool,
    /// True when the measured vehicle speed is below the cut-out speed
    /// ([`crate::LowSpeed::cut_out_speed`]): anti-slip control is inhibited
    /// and the demand applies (always false for [`crate::ControllerKind::None`]).
    pub cut_out: bool,
    /// u [m/s²]: the ṡ the law asked for (for the implicit laws
    /// (s_{k+1} − s_k)/h). 0 for the pass-through and rule-based laws and
    /// whenever the law did not run (fallback, fail-safe).
    pub desired_rate: T,
    /// u_sw [m/s²]: the super-twisting integral term after this period
    /// (after anti-windup); 0 for the other laws.
    pub switching_term: T,
    /// Φ̂ [m/s²]: the feedforward disturbance estimate
    /// (F̂_a + f + W)/m + F̂_a·r²/J, with the switched-off terms left out.
    pub disturbance_estimate: T,
    /// T_ctrl [N·m]: the law's torque before demand and saturation (in
    /// fallback and fail-safe: the torque that replaced it).
    pub controller_torque: T,
    /// The demand actually used [N·m], in [0, T_max]: the input clamped,
    /// +∞ → T_max, NaN → the last finite demand (0 before any).
    pub demand_torque: T,
    /// T_cmd [N·m]: the commanded torque, equal to
    /// [`ControllerOutput::torque`]. Always finite, in [0, T_max] and never
    /// above the demand.
    pub commanded_torque: T,
    /// Which limit decided T_cmd.
    pub limit: ActiveLimit,
    /// True when an input was not finite (or the law overflowed) and the
    /// safe fallback torque was commanded.
    pub fallback: bool,
    /// Why the controller fell back (the first cause found).
    pub fallback_cause: Option<FallbackCause>,
    /// True while the fail-safe holds the demanded torque (latched after the
    /// brake stayed released longer than the configured time, until the
    /// demand drops to zero or the controller is reset).
    pub failsafe: bool,
    /// How long the brake has been continuously released \[s\] (T_cmd below
    /// the release fraction of the demand).
    pub release_time: T,
    /// Wheel circumferential deceleration −r·ω̇ [m/s²], differenced from
    /// successive wheel speeds and low-pass filtered (rule-based filter
    /// time constant); positive when the wheel slows down.
    pub wheel_deceleration: T,
    /// The rule-based baseline's state after this period; `None` for the
    /// other laws. With [`crate::RulePhases::Full`], the valve action of
    /// the phase ([`LawDiagnostics::RuleFull`]; a pulse's hold periods are
    /// `Hold`).
    pub rule_state: Option<RuleState>,
}

/// What a strategy family reports beyond [`Diagnostics`], after the last
/// period ([`crate::Controller::law_diagnostics`]): one variant per family,
/// so that the paper's laws' [`Diagnostics`] (copied out every period) carry
/// nothing of the families.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum LawDiagnostics<T> {
    /// The pass-through, SMC, STSMC and the simple threshold law: nothing
    /// beyond [`Diagnostics`].
    #[default]
    Paper,
    /// The threshold law with [`crate::RulePhases::Full`].
    RuleFull {
        /// The phase after this period (its valve action is
        /// [`Diagnostics::rule_state`]).
        phase: RulePhase,
    },
    /// [`crate::ControllerKind::DisturbanceObserver`].
    DisturbanceObserver {
        /// F̂_a \[N\]: the observer's adhesion force after this period.
        force: T,
        /// True while the law limits the torque past the peak.
        limiting: bool,
    },
    /// [`crate::ControllerKind::PerturbationEs`].
    PerturbationEs {
        /// θ̂ [m/s]: the dither's centre after this period.
        centre: T,
    },
    /// [`crate::ControllerKind::SlidingModeEs`].
    SlidingModeEs {
        /// v_s,ref [m/s]: the sliding-mode seeker's reference after this
        /// period.
        reference: T,
    },
}

impl<T: Copy + num_traits::Zero> LawDiagnostics<T> {
    /// The threshold law's phase with [`crate::RulePhases::Full`]; `None`
    /// for the other laws.
    pub fn rule_phase(&self) -> Option<RulePhase> {
        match self {
            Self::RuleFull { phase } => Some(*phase),
            _ => None,
        }
    }

    /// F̂_a \[N\] of the disturbance observer; 0 for the other laws.
    pub fn observer_force(&self) -> T {
        match self {
            Self::DisturbanceObserver { force, .. } => *force,
            _ => T::zero(),
        }
    }

    /// True while the disturbance-observer law limits the torque past the
    /// peak; false for the other laws.
    pub fn observer_limiting(&self) -> bool {
        matches!(self, Self::DisturbanceObserver { limiting: true, .. })
    }

    /// θ̂ [m/s]: the extremum seekers' slip estimate (the dither's centre,
    /// or the sliding-mode reference); 0 for the other laws.
    pub fn seeking_centre(&self) -> T {
        match self {
            Self::PerturbationEs { centre } => *centre,
            Self::SlidingModeEs { reference } => *reference,
            _ => T::zero(),
        }
    }
}

/// The result of one control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[must_use]
pub struct ControllerOutput<T> {
    /// T_cmd [N·m]: the torque to command to the brake. Always finite, in
    /// [0, T_max], and never above max(T_demand, 0).
    pub torque: T,
    /// What happened, for logging.
    pub diagnostics: Diagnostics<T>,
}

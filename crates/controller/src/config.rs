//! Immutable, validated configuration. State lives in [`crate::Controller`].

use core::fmt;
use core::str::FromStr;

use antislip_numeric::GRAVITY_M_S2;
use num_traits::Float;

use crate::error::{
    ConfigError, non_negative, non_negative_or_infinite, positive, positive_or_infinite,
    unit_interval,
};
use crate::families::{ObserverConfig, PerturbationEsConfig, SlidingModeEsConfig};
use crate::num::lit;

/// Nominal wheelset model the controller inverts (model §1, §6): the mass
/// and inertia in Φ̂ and the gain J/r from a desired ṡ to a torque.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(deserialize = "T: Float + serde::Deserialize<'de>")
    )
)]
pub struct PlantModel<T> {
    /// m \[kg\]: mass carried by the wheelset, also its normal load. Paper
    /// Table 3: 8000 kg.
    #[cfg_attr(feature = "serde", serde(rename = "mass_kg"))]
    pub mass: T,
    /// J [kg·m²]: wheelset rotational inertia. Paper Table 3: 240 kg·m².
    #[cfg_attr(feature = "serde", serde(rename = "inertia_kg_m2"))]
    pub inertia: T,
    /// r \[m\]: wheel radius. Paper Table 3: 0.5 m.
    #[cfg_attr(feature = "serde", serde(rename = "radius_m"))]
    pub radius: T,
    /// g [m/s²]: gravity, with which the extremum seekers turn the
    /// observed adhesion force into the objective J = F̂_a/(m·g). Default
    /// [`antislip_numeric::GRAVITY_M_S2`] (model §1: 9.81 m/s²).
    #[cfg_attr(feature = "serde", serde(rename = "gravity_m_s2"))]
    pub gravity: T,
}

impl<T: Float> Default for PlantModel<T> {
    /// The paper's Table 3: m = 8000 kg, J = 240 kg·m², r = 0.5 m; g =
    /// 9.81 m/s² ([`antislip_numeric::GRAVITY_M_S2`]).
    fn default() -> Self {
        Self {
            mass: lit(8000.0),
            inertia: lit(240.0),
            radius: lit(0.5),
            gravity: lit(GRAVITY_M_S2),
        }
    }
}

impl<T: Float> PlantModel<T> {
    /// The torque [N·m] that holds the wheel at a steady slip while the
    /// contact transmits `adhesion_force` \[N\] and the vehicle decelerates
    /// under it alone: F_a·r·(1 + J/(m r²)) (from (5) and corrected (6)).
    pub fn holding_torque(&self, adhesion_force: T) -> T {
        adhesion_force
            * self.radius
            * (T::one() + self.inertia / (self.mass * self.radius * self.radius))
    }

    fn validate(&self) -> Result<(), ConfigError> {
        positive("plant.mass_kg", self.mass)?;
        positive("plant.inertia_kg_m2", self.inertia)?;
        positive("plant.radius_m", self.radius)?;
        positive("plant.gravity_m_s2", self.gravity)
    }
}

/// Which control law computes the brake torque.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ControllerKind {
    /// No anti-slip: the demand passes straight to the brake (baseline).
    None,
    /// Classic sliding mode control with the exponential reaching law (23).
    Smc,
    /// Super-twisting sliding mode control (32)(33): the paper's controller.
    #[default]
    #[cfg_attr(feature = "serde", serde(rename = "stsmc", alias = "super-twisting"))]
    SuperTwisting,
    /// Rule-based wheel-slide protection: slip and wheel-deceleration
    /// thresholds driving release / hold / re-apply (what trains run today);
    /// [`RulePhases::Full`] gives the industry phase cycle.
    RuleBased,
    /// Perturbation extremum seeking on the slip reference
    /// ([`crate::PerturbationEsConfig`]), tracked by the super-twisting law.
    PerturbationEs,
    /// Sliding-mode extremum seeking, Drakunov et al. 1995
    /// ([`crate::SlidingModeEsConfig`]), tracked by the super-twisting law.
    SlidingModeEs,
    /// Disturbance-observer re-adhesion, Ohishi / Kadowaki type
    /// ([`crate::ObserverConfig`]).
    DisturbanceObserver,
}

impl ControllerKind {
    /// Every kind, in the order of the comparison tables.
    pub const ALL: [Self; 7] = [
        Self::None,
        Self::Smc,
        Self::SuperTwisting,
        Self::RuleBased,
        Self::PerturbationEs,
        Self::SlidingModeEs,
        Self::DisturbanceObserver,
    ];

    /// The name used in configuration files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Smc => "smc",
            Self::SuperTwisting => "stsmc",
            Self::RuleBased => "rule-based",
            Self::PerturbationEs => "perturbation-es",
            Self::SlidingModeEs => "sliding-mode-es",
            Self::DisturbanceObserver => "disturbance-observer",
        }
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ControllerKind {
    type Err = ConfigError;
    /// Parses `none`, `smc`, `stsmc` (or `super-twisting`), `rule-based`,
    /// `perturbation-es`, `sliding-mode-es`, `disturbance-observer`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "none" => Ok(Self::None),
            "smc" => Ok(Self::Smc),
            "stsmc" | "super-twisting" => Ok(Self::SuperTwisting),
            "rule-based" => Ok(Self::RuleBased),
            "perturbation-es" => Ok(Self::PerturbationEs),
            "sliding-mode-es" => Ok(Self::SlidingModeEs),
            "disturbance-observer" => Ok(Self::DisturbanceObserver),
            _ => Err(ConfigError::UnknownName {
                parameter: "kind",
                expected: "none, smc, stsmc, rule-based, perturbation-es, sliding-mode-es, disturbance-observer",
            }),
        }
    }
}

/// How the continuous-time sliding laws are discretised at the period h
/// (model §6). Ignored by [`ControllerKind::None`] and
/// [`ControllerKind::RuleBased`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Discretisation {
    /// Forward Euler: the sign is evaluated at the current s. What the
    /// paper's (29)–(31) analyse; chatters with amplitude ≈ h·γ2 (SMC) or
    /// ≈ (h·k1/2)² (STSMC).
    Explicit,
    /// Backward Euler with the set-valued sign: lands exactly on s = 0 when
    /// it can, chattering-free at any h. The default.
    #[default]
    Implicit,
}

impl Discretisation {
    /// The name used in configuration files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Explicit => "explicit",
            Self::Implicit => "implicit",
        }
    }
}

impl fmt::Display for Discretisation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Discretisation {
    type Err = ConfigError;
    /// Parses `explicit` or `implicit`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "explicit" => Ok(Self::Explicit),
            "implicit" => Ok(Self::Implicit),
            _ => Err(ConfigError::UnknownName {
                parameter: "discretisation",
                expected: "explicit, implicit",
            }),
        }
    }
}

/// Gains of the SMC reaching law (23): ṡ = −γ1·s − γ2·sign(s).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(deserialize = "T: Float + serde::Deserialize<'de>")
    )
)]
pub struct SmcGains<T> {
    /// γ1 [1/s]: exponential reaching gain, ≥ 0. Paper: 36.
    #[cfg_attr(feature = "serde", serde(rename = "gamma1_per_s"))]
    pub gamma1: T,
    /// γ2 [m/s²]: constant reaching (switching) gain, ≥ 0. Paper: 12.
    #[cfg_attr(feature = "serde", serde(rename = "gamma2_m_s2"))]
    pub gamma2: T,
}

impl<T: Float> Default for SmcGains<T> {
    /// The paper's γ1 = 36, γ2 = 12.
    fn default() -> Self {
        Self {
            gamma1: lit(36.0),
            gamma2: lit(12.0),
        }
    }
}

/// Gains of the super-twisting law (32)(33):
/// ṡ = −k1·|s|^½·sign(s) + u_sw, u̇_sw = −k2·sign(s).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(deserialize = "T: Float + serde::Deserialize<'de>")
    )
)]
pub struct SuperTwistingGains<T> {
    /// k1 [m^½/s]: gain of the |s|^½ term, ≥ 0 (condition (48) wants
    /// k1 > 2). Paper: 2000.
    #[cfg_attr(feature = "serde", serde(rename = "k1_sqrt_m_per_s"))]
    pub k1: T,
    /// k2 [m/s³]: integral (twisting) gain, ≥ 0 (condition (48) gives its
    /// lower bound). Paper: 1.5.
    #[cfg_attr(feature = "serde", serde(rename = "k2_m_s3"))]
    pub k2: T,
}

impl<T: Float> Default for SuperTwistingGains<T> {
    /// The paper's k1 = 2000, k2 = 1.5 (these violate its own (48): see
    /// [`crate::check_gains`]).
    fn default() -> Self {
        Self {
            k1: lit(2000.0),
            k2: lit(1.5),
        }
    }
}

/// Which terms of Φ̂ and of the reference feed forward into
/// T_b = (J/r)·(Φ̂ + v̇_s,ref + u) (model §6). All on by default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct Feedforward {
    /// Feed forward the estimated adhesion force F̂_a: the terms
    /// F̂_a/m + F̂_a·r²/J of Φ̂.
    pub adhesion: bool,
    /// Feed forward the nominal resistance f + W: the term (f + W)/m of Φ̂.
    pub resistance: bool,
    /// Feed forward the reference rate v̇_s,ref.
    pub reference_rate: bool,
}

impl Default for Feedforward {
    fn default() -> Self {
        Self {
            adhesion: true,
            resistance: true,
            reference_rate: true,
        }
    }
}

/// Thresholds and rates of the rule-based wheel-slide-protection baseline
/// ([`ControllerKind::RuleBased`]).
///
/// The defaults are choices, reasoned on the paper's Table 1 curves and
/// the brake facts in `docs/references.md`; none is a value taken from a
/// standard (EN 15595 prescribes tests, not thresholds):
///
/// - slip thresholds: on every Table 1 surface μ stays within 93 % of its
///   peak for 0.8 ≤ v_s ≤ 1.5 m/s (the optimum is 1.21 m/s), so releasing
///   above 1.5 m/s and re-applying below 0.8 m/s keeps the cycle on the
///   plateau of the curve. The slip-ratio thresholds (0.3 and 0.15) take
///   over below 5 m/s, where a fixed speed difference would let a wheel lock;
/// - deceleration: the vehicle cannot decelerate faster than μ*·g ≈
///   2.8 m/s² on the driest Table 1 rail, so a wheel whose circumference
///   decelerates faster than 4 m/s² is running away from the vehicle;
/// - rates: re-application takes 1.0 s from zero to the full torque
///   T_max (EN 14531's worked example brake-cylinder rise time), release
///   0.25 s (dump valves act faster than the fill; the factor 4 is a choice);
/// - below the cut-out speed ([`LowSpeed::cut_out_speed`], shared with the
///   sliding laws) the protection is inhibited and the demand re-applied at
///   the normal rate, so the train stops and holds.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(deserialize = "T: Float + serde::Deserialize<'de>")
    )
)]
pub struct RuleBasedConfig<T> {
    /// Release when the slip velocity v_s exceeds this [m/s] (or the ratio
    /// threshold, whichever is lower). Default 1.5 m/s.
    #[cfg_attr(feature = "serde", serde(rename = "release_slip_velocity_m_s"))]
    pub release_slip_velocity: T,
    /// Release when the slip ratio v_s/v exceeds this [–] (or the velocity
    /// threshold is exceeded). Default 0.3.
    pub release_slip_ratio: T,
    /// Re-apply once v_s is at most this [m/s] (and the ratio threshold is
    /// met). Default 0.8 m/s; must be below `release_slip_velocity`.
    #[cfg_attr(feature = "serde", serde(rename = "reapply_slip_velocity_m_s"))]
    pub reapply_slip_velocity: T,
    /// Re-apply once v_s/v is at most this [–]. Default 0.15; must be below
    /// `release_slip_ratio`.
    pub reapply_slip_ratio: T,
    /// Release when the wheel's circumferential deceleration −r·ω̇ exceeds
    /// this [m/s²]. Default 4.0 m/s².
    #[cfg_attr(feature = "serde", serde(rename = "release_deceleration_m_s2"))]
    pub release_deceleration: T,
    /// Go from release to hold once the wheel's circumferential acceleration
    /// r·ω̇ exceeds this [m/s²] (the wheel is spinning back up). Default
    /// 0.5 m/s².
    #[cfg_attr(feature = "serde", serde(rename = "recovery_acceleration_m_s2"))]
    pub recovery_acceleration: T,
    /// Time \[s\] for the release ramp to go from T_max to 0. Default 0.25 s.
    #[cfg_attr(feature = "serde", serde(rename = "release_time_s"))]
    pub release_time: T,
    /// Time \[s\] for the re-apply ramp to go from 0 to T_max. Default 1.0 s.
    #[cfg_attr(feature = "serde", serde(rename = "reapply_time_s"))]
    pub reapply_time: T,
    /// Time constant \[s\] of the first-order low-pass filter on the wheel
    /// deceleration (computed by differencing successive wheel speeds over
    /// h); 0 uses the raw difference. Default 0.01 s.
    #[cfg_attr(feature = "serde", serde(rename = "deceleration_filter_time_s"))]
    pub deceleration_filter_time: T,
    /// Which phase logic runs: [`RulePhases::Simple`] (the default, the
    /// three-state release / hold / re-apply law above, unchanged) or
    /// [`RulePhases::Full`] (the industry phase cycle; opt-in).
    pub phases: RulePhases,
    /// +A [m/s²] > `recovery_acceleration_m_s2` (full phases only): a wheel
    /// spinning up faster than this is re-applied at the fast rate
    /// (phase 5). Default 2.0 m/s² (a choice: half the −a threshold; no
    /// published value was found).
    #[cfg_attr(feature = "serde", serde(rename = "reapply_acceleration_m_s2"))]
    pub reapply_acceleration: T,
    /// Time \[s\] > 0 for the fast re-apply ramp of phase 5 to go from 0 to
    /// T_max (full phases only). Default 0.25 s (a choice: as fast as the
    /// release).
    #[cfg_attr(feature = "serde", serde(rename = "fast_reapply_time_s"))]
    pub fast_reapply_time: T,
    /// \[s\] > 0: each pulse of the pulsed re-apply (phase 7) raises the
    /// torque at the normal re-apply rate for this long (full phases only).
    /// Default 0.02 s (a choice: a few valve cycles of 5–20 ms).
    #[cfg_attr(feature = "serde", serde(rename = "pulse_apply_time_s"))]
    pub pulse_apply_time: T,
    /// \[s\] > 0: ... then holds it this long (full phases only). Default
    /// 0.08 s (a choice: the mean re-apply rate in phase 7 is a fifth of
    /// the normal one).
    #[cfg_attr(feature = "serde", serde(rename = "pulse_hold_time_s"))]
    pub pulse_hold_time: T,
    /// The venting timer \[s\] (full phases only): continuous venting in
    /// phase 3 longer than this goes to hold (phase 4) whatever the wheel
    /// does; `inf` disables it. Default 1.5 s (a choice, well inside the
    /// supervisor's 7 s fail-safe, which still applies).
    #[cfg_attr(feature = "serde", serde(rename = "max_release_time_s"))]
    pub max_release_time: T,
}

/// The phase logic of the threshold law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum RulePhases {
    /// Three states ([`crate::RuleState`]): release past the slip or −a
    /// threshold, hold once the wheel recovers, re-apply once the slip is
    /// back below the re-apply threshold. What the rule-based law has
    /// always done (the shipped numbers).
    #[default]
    Simple,
    /// The industry (Bosch-ABS-style) cycle of [`crate::RulePhase`],
    /// with a = `release_deceleration_m_s2` (−a), +a =
    /// `recovery_acceleration_m_s2`, +A = `reapply_acceleration_m_s2`, λ1 =
    /// the release slip (speed difference or ratio):
    ///
    /// | phase | valve | leaves when | to |
    /// |---|---|---|---|
    /// | 1 apply | fill (normal rate) | decel > a; slip > λ1 | 2; 3 |
    /// | 2 hold at −a | hold | slip > λ1; decel ≤ a | 3; 7 |
    /// | 3 release | vent | decel ≤ a; venting timer | 4; 4 |
    /// | 4/6 hold at +a | hold | accel > A; accel ≤ +a; decel > a | 5; 7; 3 |
    /// | 5 re-apply at +A | fill (fast rate) | accel ≤ A | 4/6 |
    /// | 7 pulsed re-apply | fill / hold pulses | decel > a or slip > λ1; T ≥ demand | 3; 1 |
    ///
    /// Below the cut-out speed: phase 1.
    Full,
}

impl<T: Float> Default for RuleBasedConfig<T> {
    fn default() -> Self {
        Self {
            release_slip_velocity: lit(1.5),
            release_slip_ratio: lit(0.3),
            reapply_slip_velocity: lit(0.8),
            reapply_slip_ratio: lit(0.15),
            release_deceleration: lit(4.0),
            recovery_acceleration: lit(0.5),
            release_time: lit(0.25),
            reapply_time: lit(1.0),
            deceleration_filter_time: lit(0.01),
            phases: RulePhases::Simple,
            reapply_acceleration: lit(2.0),
            fast_reapply_time: lit(0.25),
            pulse_apply_time: lit(0.02),
            pulse_hold_time: lit(0.08),
            max_release_time: lit(1.5),
        }
    }
}

impl<T: Float> RuleBasedConfig<T> {
    fn validate(&self) -> Result<(), ConfigError> {
        positive(
            "rule_based.release_slip_velocity_m_s",
            self.release_slip_velocity,
        )?;
        positive("rule_based.release_slip_ratio", self.release_slip_ratio)?;
        non_negative(
            "rule_based.reapply_slip_velocity_m_s",
            self.reapply_slip_velocity,
        )?;
        non_negative("rule_based.reapply_slip_ratio", self.reapply_slip_ratio)?;
        if self.reapply_slip_velocity >= self.release_slip_velocity {
            return Err(ConfigError::Relation {
                requirement: "rule_based.reapply_slip_velocity_m_s < rule_based.release_slip_velocity_m_s",
                reason: "the re-apply threshold must lie below the release threshold (hysteresis)",
            });
        }
        if self.reapply_slip_ratio >= self.release_slip_ratio {
            return Err(ConfigError::Relation {
                requirement: "rule_based.reapply_slip_ratio < rule_based.release_slip_ratio",
                reason: "the re-apply threshold must lie below the release threshold (hysteresis)",
            });
        }
        positive(
            "rule_based.release_deceleration_m_s2",
            self.release_deceleration,
        )?;
        non_negative(
            "rule_based.recovery_acceleration_m_s2",
            self.recovery_acceleration,
        )?;
        positive("rule_based.release_time_s", self.release_time)?;
        positive("rule_based.reapply_time_s", self.reapply_time)?;
        non_negative(
            "rule_based.deceleration_filter_time_s",
            self.deceleration_filter_time,
        )?;
        positive(
            "rule_based.reapply_acceleration_m_s2",
            self.reapply_acceleration,
        )?;
        if self.reapply_acceleration <= self.recovery_acceleration {
            return Err(ConfigError::Relation {
                requirement: "rule_based.recovery_acceleration_m_s2 < rule_based.reapply_acceleration_m_s2",
                reason: "+a must lie below +A",
            });
        }
        positive("rule_based.fast_reapply_time_s", self.fast_reapply_time)?;
        positive("rule_based.pulse_apply_time_s", self.pulse_apply_time)?;
        positive("rule_based.pulse_hold_time_s", self.pulse_hold_time)?;
        positive_or_infinite("rule_based.max_release_time_s", self.max_release_time)
    }
}

/// What anti-slip control does at low speed (issue 12: without it every
/// sliding law locks the wheel at the end of a stop).
///
/// The paper's reference is a slip *velocity* (≈ 1.21 m/s on Table 1
/// rail): once the vehicle runs slower than that, tracking it means driving
/// ω to 0, and in paper scenario A run to standstill the wheel was locked
/// for the last 5.8 s with every law. Real wheel-slide protection has a
/// low-speed behaviour; this one has two parts:
///
/// - the slip reference the sliding laws track is limited to a fraction
///   of the measured vehicle speed, v_s,ref ≤ η_max·v (its rate is then not
///   fed forward: the limited reference moves with v, slowly);
/// - below the cut-out speed anti-slip control stops releasing: every law
///   commands the demand (the rule-based baseline re-applies it at its
///   normal rate), so the train stops and stays braked.
///
/// [`LowSpeed::off`] (cut-out 0, η_max = 1) is the paper-faithful setting:
/// the reference is never limited below v itself.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(deserialize = "T: Float + serde::Deserialize<'de>")
    )
)]
pub struct LowSpeed<T> {
    /// v_co [m/s], ≥ 0: below this measured vehicle speed anti-slip control
    /// is inhibited and the demand applies (decided on the larger of
    /// [`crate::ControllerInput::vehicle_speed`] and, when given, its upper
    /// bound [`crate::ControllerInput::vehicle_speed_bound`]). Default 1.0 m/s (3.6 km/h): a
    /// choice, in the "few km/h" at which wheel-slide protection typically
    /// cuts out (no standard's figure is checked here; set it from the
    /// system being modelled). It is also the speed above which the
    /// simulator counts a wheel lock as one that matters. 0 = never.
    #[cfg_attr(feature = "serde", serde(rename = "cut_out_speed_m_s"))]
    pub cut_out_speed: T,
    /// η_max [–], in (0, 1]: the largest slip ratio v_s/v the sliding laws
    /// are asked to hold; the reference is min(v_s,ref, η_max·v). Default
    /// 0.2: above the slip ratio of the Table 1 optimum down to 6 m/s
    /// (1.21/6), so the paper's scenarios above that speed are unchanged,
    /// and far from a lock (η = 1) when the explicit laws chatter about the
    /// limited reference. 1 = no limit below v (paper-faithful).
    pub max_slip_ratio: T,
}

impl<T: Float> LowSpeed<T> {
    /// The paper-faithful setting: no cut-out, no slip-ratio limit.
    pub fn off() -> Self {
        Self {
            cut_out_speed: T::zero(),
            max_slip_ratio: T::one(),
        }
    }

    fn validate(&self) -> Result<(), ConfigError> {
        non_negative("low_speed.cut_out_speed_m_s", self.cut_out_speed)?;
        unit_interval("low_speed.max_slip_ratio", self.max_slip_ratio)?;
        positive("low_speed.max_slip_ratio", self.max_slip_ratio)
    }
}

impl<T: Float> Default for LowSpeed<T> {
    fn default() -> Self {
        Self {
            cut_out_speed: lit(1.0),
            max_slip_ratio: lit(0.2),
        }
    }
}

/// Everything a [`crate::Controller`] needs, validated once by
/// [`crate::Controller::new`]. SI units throughout.
///
/// `Default` is the paper's setting (Table 3 plant, h = 1 ms, paper gains)
/// with the super-twisting law, implicitly discretised (the explicit
/// discretisation at k1 = 2000 chatters with an amplitude of ≈ 1 m/s; see
/// the crate documentation), and the documented defaults of the parts the
/// paper does not have.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(deserialize = "T: Float + serde::Deserialize<'de>")
    )
)]
pub struct ControllerConfig<T> {
    /// The control law. Default: super-twisting (`"stsmc"`).
    pub kind: ControllerKind,
    /// Explicit or implicit discretisation of the sliding laws. Default:
    /// implicit.
    pub discretisation: Discretisation,
    /// h \[s\]: the control period, the time between two `update` calls.
    /// Default 1 ms (the paper's continuous-time gains need h ≤ 1 ms).
    #[cfg_attr(feature = "serde", serde(rename = "period_s"))]
    pub period: T,
    /// Nominal wheelset model. Default: paper Table 3.
    pub plant: PlantModel<T>,
    /// SMC gains, equation (23). Default: paper (36, 12).
    pub smc: SmcGains<T>,
    /// Super-twisting gains, equations (32)(33). Default: paper (2000, 1.5).
    pub stsmc: SuperTwistingGains<T>,
    /// Rule-based baseline thresholds and rates.
    pub rule_based: RuleBasedConfig<T>,
    /// Perturbation extremum seeking.
    pub perturbation_es: PerturbationEsConfig<T>,
    /// Sliding-mode extremum seeking.
    pub sliding_mode_es: SlidingModeEsConfig<T>,
    /// Disturbance-observer re-adhesion.
    pub observer: ObserverConfig<T>,
    /// Low-speed behaviour of every law: slip-ratio limit of the reference
    /// and cut-out speed. Default on ([`LowSpeed::default`]);
    /// [`LowSpeed::off`] is the paper-faithful setting.
    pub low_speed: LowSpeed<T>,
    /// Feedforward switches. Default: all on.
    pub feedforward: Feedforward,
    /// T_max [N·m]: the brake's torque limit; every output lies in
    /// [0, T_max]. Default 17 000 N·m: about 1.5× the dry peak adhesion
    /// torque μ*·m·g·r = 0.2862 · 8000 · 9.81 · 0.5 ≈ 11 230 N·m, or 1.35×
    /// the torque that holds the wheel at the dry peak,
    /// F*·r·(1 + J/(m r²)) ≈ 12 580 N·m, so the actuator is not the binding
    /// limit on any paper surface and the controller can overshoot the peak
    /// and must correct it, as a real brake can.
    #[cfg_attr(feature = "serde", serde(rename = "torque_max_n_m"))]
    pub torque_max: T,
    /// \[s\]: how long the brake may stay released (T_cmd below
    /// `failsafe_release_fraction` of the demand) before the fail-safe
    /// restores the demand; `inf` disables it. Default 7 s, the dump-valve
    /// lockout after 7 s of continuous venting in the Open Rails train
    /// simulator (EN 15595 asks for such a time monitoring; its value there
    /// is not checked here).
    #[cfg_attr(feature = "serde", serde(rename = "failsafe_release_time_s"))]
    pub failsafe_release_time: T,
    /// [–] in [0, 1]: the brake counts as released while
    /// T_cmd < fraction · T_demand. Default 0.02 (the brake cylinder is
    /// practically vented): lower than the ratio to T_max of the torque
    /// that holds the wheel on Table 1 ice at the low-speed slip limit down
    /// to the cut-out (μ(0.2 m/s) = 0.011 at v = 1 m/s and η_max = 0.2:
    /// ≈ 0.026; at the ice peak ≈ 0.075), so tracking the ice optimum, or
    /// the limited reference near standstill, in an emergency brake does
    /// not trip the fail-safe. (It was 0.05 until the low-speed rule: 7 s of
    /// holding the limited reference on ice below 5 m/s then tripped it and
    /// locked the wheel above the cut-out.) 1 counts every reduction.
    pub failsafe_release_fraction: T,
    /// \[s\]: while an input is not finite, the last good torque (bounded by
    /// the demand) is held this long, then the demand applies until the
    /// inputs are good again. Default 0.1 s: covers a glitch lasting a few
    /// 16 ms estimator periods, and is far shorter than the 1 s pneumatic
    /// rise time, so a lasting fault gives the demanded brake.
    #[cfg_attr(feature = "serde", serde(rename = "fallback_hold_time_s"))]
    pub fallback_hold_time: T,
}

impl<T: Float> Default for ControllerConfig<T> {
    fn default() -> Self {
        Self {
            kind: ControllerKind::default(),
            discretisation: Discretisation::default(),
            period: lit(1e-3),
            plant: PlantModel::default(),
            smc: SmcGains::default(),
            stsmc: SuperTwistingGains::default(),
            rule_based: RuleBasedConfig::default(),
            perturbation_es: PerturbationEsConfig::default(),
            sliding_mode_es: SlidingModeEsConfig::default(),
            observer: ObserverConfig::default(),
            low_speed: LowSpeed::default(),
            feedforward: Feedforward::default(),
            torque_max: lit(17_000.0),
            failsafe_release_time: lit(7.0),
            failsafe_release_fraction: lit(0.02),
            fallback_hold_time: lit(0.1),
        }
    }
}

impl<T: Float> ControllerConfig<T> {
    /// The default configuration with another control law.
    pub fn with_kind(kind: ControllerKind, discretisation: Discretisation) -> Self {
        Self {
            kind,
            discretisation,
            ..Self::default()
        }
    }

    /// Checks every parameter (of every law, not only the selected one, so a
    /// bad file is caught whichever law it selects).
    ///
    /// # Errors
    /// The first [`ConfigError`] found, naming the field path.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("period_s", self.period)?;
        self.plant.validate()?;
        non_negative("smc.gamma1_per_s", self.smc.gamma1)?;
        non_negative("smc.gamma2_m_s2", self.smc.gamma2)?;
        non_negative("stsmc.k1_sqrt_m_per_s", self.stsmc.k1)?;
        non_negative("stsmc.k2_m_s3", self.stsmc.k2)?;
        self.rule_based.validate()?;
        self.perturbation_es.validate(self.period)?;
        self.sliding_mode_es.validate()?;
        let p = &self.plant;
        // The margin's relation to the plant is checked only when the law
        // runs: it depends on the axle, which other laws do not constrain.
        self.observer.validate(
            p.inertia / (p.mass * p.radius * p.radius),
            self.kind == ControllerKind::DisturbanceObserver,
        )?;
        self.low_speed.validate()?;
        positive("torque_max_n_m", self.torque_max)?;
        positive_or_infinite("failsafe_release_time_s", self.failsafe_release_time)?;
        unit_interval("failsafe_release_fraction", self.failsafe_release_fraction)?;
        non_negative_or_infinite("fallback_hold_time_s", self.fallback_hold_time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_and_valid() {
        let c = ControllerConfig::<f64>::default();
        assert_eq!(c.period, 1e-3);
        assert_eq!(
            (c.plant.mass, c.plant.inertia, c.plant.radius),
            (8000.0, 240.0, 0.5)
        );
        assert_eq!((c.smc.gamma1, c.smc.gamma2), (36.0, 12.0));
        assert_eq!((c.stsmc.k1, c.stsmc.k2), (2000.0, 1.5));
        assert!(c.validate().is_ok());
        assert!(ControllerConfig::<f32>::default().validate().is_ok());
    }

    #[test]
    fn torque_max_default_exceeds_the_dry_peak_holding_torque() {
        let c = ControllerConfig::<f64>::default();
        let dry_peak_force = 0.2862 * 8000.0 * 9.81;
        let hold = c.plant.holding_torque(dry_peak_force);
        assert!((hold - 12_580.0).abs() < 10.0, "{hold}");
        assert!(c.torque_max > 1.3 * hold);
        // the ice peak (0.0286) holding torque against T_max is above the
        // release fraction, so tracking it does not count as a release
        let ice = c.plant.holding_torque(0.0286 * 8000.0 * 9.81);
        assert!(ice / c.torque_max > c.failsafe_release_fraction);
    }

    #[test]
    fn invalid_values_name_their_field() {
        let c = ControllerConfig::<f64> {
            period: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            c.validate(),
            Err(ConfigError::OutOfRange {
                parameter: "period_s",
                ..
            })
        ));
        let mut c = ControllerConfig::<f64>::default();
        c.stsmc.k2 = f64::NAN;
        assert_eq!(
            c.validate(),
            Err(ConfigError::NotFinite {
                parameter: "stsmc.k2_m_s3"
            })
        );
        let mut c = ControllerConfig::<f64>::default();
        c.rule_based.reapply_slip_velocity = 2.0;
        assert!(matches!(c.validate(), Err(ConfigError::Relation { .. })));
        let mut c = ControllerConfig::<f64> {
            failsafe_release_time: f64::INFINITY,
            fallback_hold_time: f64::INFINITY,
            ..Default::default()
        };
        assert!(c.validate().is_ok());
        c.torque_max = f64::INFINITY;
        assert!(c.validate().is_err());
    }

    #[test]
    fn names_round_trip() {
        for kind in ControllerKind::ALL {
            assert_eq!(kind.name().parse::<ControllerKind>(), Ok(kind));
        }
        assert_eq!(
            "super-twisting".parse::<ControllerKind>(),
            Ok(ControllerKind::SuperTwisting)
        );
        assert!("pid".parse::<ControllerKind>().is_err());
        assert_eq!("explicit".parse(), Ok(Discretisation::Explicit));
        assert_eq!(format!("{}", Discretisation::Implicit), "implicit");
    }
}

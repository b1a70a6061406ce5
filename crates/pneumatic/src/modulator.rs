//! The valve modulator (model §11): the anti-slip unit's continuous torque
//! command turned into apply / hold / vent, with a minimum dwell and the
//! watchdog of model §6.

use core::fmt;

use crate::cylinder::{BrakeCylinder, BrakeCylinderConfig, CylinderInput};
use crate::error::{ConfigError, non_negative, positive, positive_or_infinite};
use crate::scalar::{Scalar, lit};
use crate::valve::ValveState;

/// Where the modulator learns the pressure (hence the torque) it compares
/// with the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum PressureSource {
    /// A cylinder-pressure transducer:
    /// [`ModulatorInput::cylinder_pressure_pa`], read every period. The
    /// default.
    #[default]
    Transducer,
    /// The modulator's own [`BrakeCylinder`] model, stepped every period
    /// with the valve state it chose and the demand pressure it was given
    /// (open loop: exact when the model matches the cylinder);
    /// [`ModulatorInput::cylinder_pressure_pa`] is ignored.
    Model,
}

impl PressureSource {
    /// The name used in configuration files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Transducer => "transducer",
            Self::Model => "model",
        }
    }
}

impl fmt::Display for PressureSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How the modulator turns the command into valve states (model §11.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ModulatorKind {
    /// The band rule: the valve follows the command within ±b, venting as
    /// soon as the applied torque is above T_cmd + b. The default.
    #[default]
    Band,
    /// The hold-preferring modulator (model §11.4): the command read as a
    /// direction after a low-pass filter to the valve's bandwidth; a
    /// release in model-timed vent steps that double while the law keeps
    /// asking for less, each followed by a hold; a re-application fast to a
    /// fraction of the way back to the torque the release started at, then
    /// a slow creep whose rate doubles while no release is needed.
    HoldPreferring,
}

impl ModulatorKind {
    /// The name used in configuration files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Band => "band",
            Self::HoldPreferring => "hold-preferring",
        }
    }
}

impl fmt::Display for ModulatorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The parameters of [`ModulatorKind::HoldPreferring`] (model §11.4); only
/// that kind reads them. SI units; TOML keys are the field names. Every
/// default is **a choice** (none is taken from a source): they were set
/// from the default cylinder's time constants and the air and switching
/// budget of model §11.4, then checked on the type-test programme.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(deserialize = "T: Scalar + serde::Deserialize<'de>")
    )
)]
pub struct HoldPreferringConfig<T> {
    /// τ_f \[s\]: time constant of the first-order low-pass filter of the
    /// command, ≥ 0 (0: no filter). Default 0.3 s, a choice, measured: the
    /// filter averages a sliding-mode law's switching into its equivalent
    /// control; on the programme's low-adhesion stop (noise, front end)
    /// behind the paper's implicit STSMC, τ_f = 0.02 / 0.1 / 0.3 / 0.6 / 1 s
    /// vented 274 / 99 / 42 / 35 / 33 NL and stopped in 524 / 526 / 528 /
    /// 575 / 573 m: 0.3 s is the longest that keeps the stop.
    pub command_filter_time_constant_s: T,
    /// Δ_v [N·m]: the first vent step of a release, > 0; each further step
    /// of the same release doubles (Δ_v, 2Δ_v, 4Δ_v, …). The vent ends when
    /// one more period would take the torque below its step's target (the
    /// cylinder model's e^(−h/τ_v)), but lasts at least the minimum dwell.
    /// Default 300 N·m, a choice: below the 570 N·m one minimum dwell
    /// (10 ms) of venting removes at 120 kPa, so the first step is the
    /// valve's smallest vent.
    pub release_step_n_m: T,
    /// t_h \[s\]: the hold after each vent step before the next may start,
    /// ≥ 0. Default 0.06 s, a choice: the time an axle's slip needs to turn
    /// back after a step of a few hundred N·m (J = 240 kg·m², r = 0.43 m:
    /// 300 N·m change the slip's rate by 0.54 m/s²).
    pub release_hold_s: T,
    /// f [–]: after a release from T_s down to T_e the re-application goes
    /// fast (plain apply) up to T_e + f·(T_s − T_e), then creeps; in [0, 1].
    /// Default 0.5, a choice.
    pub reapply_fraction: T,
    /// r_c [N·m/s]: the creep's initial rate above that level, > 0.
    /// Default 50 N·m/s, a choice: the air of model §11.4's budget.
    pub reapply_rate_n_m_per_s: T,
    /// τ_d \[s\]: the creep's rate doubles every τ_d without a release
    /// (> 0, or `inf` for a constant rate), so a rail that got better is
    /// found again: the ceiling after τ seconds is
    /// T_e + f·(T_s − T_e) + r_c·τ_d/ln 2·(2^(τ/τ_d) − 1). Default 2 s, a
    /// choice.
    pub reapply_doubling_time_s: T,
}

impl<T: Scalar> Default for HoldPreferringConfig<T> {
    fn default() -> Self {
        Self {
            command_filter_time_constant_s: lit(0.3),
            release_step_n_m: lit(300.0),
            release_hold_s: lit(0.06),
            reapply_fraction: lit(0.5),
            reapply_rate_n_m_per_s: lit(50.0),
            reapply_doubling_time_s: lit(2.0),
        }
    }
}

impl<T: Scalar> HoldPreferringConfig<T> {
    /// Checks every parameter.
    ///
    /// # Errors
    /// The first [`ConfigError`] found, naming the field path
    /// (`hold_preferring.release_step_n_m`, …).
    pub fn validate(&self) -> Result<(), ConfigError> {
        non_negative(
            "hold_preferring.command_filter_time_constant_s",
            self.command_filter_time_constant_s,
        )?;
        positive("hold_preferring.release_step_n_m", self.release_step_n_m)?;
        non_negative("hold_preferring.release_hold_s", self.release_hold_s)?;
        crate::error::within(
            "hold_preferring.reapply_fraction",
            self.reapply_fraction,
            T::zero(),
            T::one(),
            "in [0, 1]",
        )?;
        positive(
            "hold_preferring.reapply_rate_n_m_per_s",
            self.reapply_rate_n_m_per_s,
        )?;
        positive_or_infinite(
            "hold_preferring.reapply_doubling_time_s",
            self.reapply_doubling_time_s,
        )
    }
}

/// Everything a [`ValveModulator`] needs, validated once by
/// [`ValveModulator::new`]. SI units; TOML keys are the field names.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(deserialize = "T: Scalar + serde::Deserialize<'de>")
    )
)]
pub struct ValveModulatorConfig<T> {
    /// h \[s\]: the modulator's period, the time between two `update` calls
    /// (the anti-slip unit's control period), > 0. Default 1 ms, the
    /// controller crate's default period.
    pub period_s: T,
    /// b [N·m]: half-width of the hold band, ≥ 0: vent while the applied
    /// torque is above T_cmd + b, apply while below T_cmd − b, hold between.
    /// Default 200 N·m, **a choice**: ≈ 1.2 % of T_max, and more than half
    /// the largest one-period torque change of the default cylinder at
    /// h = 1 ms (venting from full pressure: 189 N·m, see
    /// [`ValveModulatorConfig::largest_torque_step_n_m`]), so a step cannot
    /// jump over the band. Scale it with h.
    pub band_n_m: T,
    /// \[s\]: every valve state lasts at least this long (rounded up to whole
    /// periods, at least one) unless a fault or the watchdog forces apply;
    /// ≥ 0. Default 10 ms, **a choice**: of the order of the 0.01–0.02 s
    /// actuator lags of car ABS models (docs/references.md), which a solenoid
    /// valve does not beat.
    pub minimum_dwell_s: T,
    /// \[s\]: no valve vents continuously longer than this (rounded down to
    /// whole periods); the watchdog then forces apply and locks out venting
    /// until the brake demand is released. > 0, or `inf` to disable (not
    /// for a train). Default 7 s, the dump-valve lockout after 7 s of
    /// continuous venting in the Open Rails train simulator (EN 15595
    /// §5.1.4 asks for such a safety timer; its value there is not checked
    /// here), the same as the controller crate's fail-safe time.
    pub failsafe_time_s: T,
    /// Where the applied torque comes from. Default: the transducer.
    pub pressure_source: PressureSource,
    /// The band rule (default) or the hold-preferring modulator.
    pub kind: ModulatorKind,
    /// The hold-preferring modulator's parameters (read only with
    /// [`ModulatorKind::HoldPreferring`]).
    pub hold_preferring: HoldPreferringConfig<T>,
    /// The cylinder behind the valve: its p_0 and K_b turn pressures into
    /// torques, and the [`PressureSource::Model`] runs it. For a bogie
    /// valve, K_b is one axle's and V the volume of every cylinder behind
    /// the valve.
    pub cylinder: BrakeCylinderConfig<T>,
}

impl<T: Scalar> Default for ValveModulatorConfig<T> {
    fn default() -> Self {
        Self {
            period_s: lit(1e-3),
            band_n_m: lit(200.0),
            minimum_dwell_s: lit(0.01),
            failsafe_time_s: lit(7.0),
            pressure_source: PressureSource::default(),
            kind: ModulatorKind::default(),
            hold_preferring: HoldPreferringConfig::default(),
            cylinder: BrakeCylinderConfig::default(),
        }
    }
}

/// Values derived once from the configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Derived {
    /// Every state lasts at least this many periods (≥ 1).
    dwell_periods: u32,
    /// The valve may vent for at most this many consecutive periods; `None`:
    /// no watchdog.
    failsafe_periods: Option<u32>,
    /// The hold-preferring modulator's hold after a vent step, in periods.
    release_hold_periods: u32,
}

/// A period that falls short of a whole number of periods by less than
/// this fraction of a period counts as whole (so 7 s at h = 1 ms is 7000
/// periods in `f32` too, where 7/0.001 rounds to 6999.9995).
const PERIOD_TOLERANCE: f64 = 0.01;

impl<T: Scalar> ValveModulatorConfig<T> {
    /// Checks every parameter, and the relations between them.
    ///
    /// # Errors
    /// The first [`ConfigError`] found, naming the field path.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.derive().map(|_| ())
    }

    /// The largest change of the applied torque [N·m] over one period with
    /// this cylinder: the larger of venting from p_max,
    /// K_b·p_max·(1 − e^(−h/τ_v)) (while the pressure stays above p_0), and
    /// filling from p_0 towards p_max, K_b·(p_max − p_0)·(1 − e^(−h/τ_a)).
    /// A band narrower than half of it can be jumped over in one period.
    pub fn largest_torque_step_n_m(&self) -> T {
        let c = &self.cylinder;
        let h = self.period_s;
        let one = T::one();
        let vent_to = (c.max_pressure_pa * (-h / c.vent_time_constant_s).exp_libm())
            .max(c.return_spring_pressure_pa);
        let vent = c.rigging_gain_n_m_per_pa * (c.max_pressure_pa - vent_to);
        let fill = c.max_torque() * (one - (-h / c.fill_time_constant_s).exp_libm());
        vent.max(fill)
    }

    fn derive(&self) -> Result<Derived, ConfigError> {
        positive("period_s", self.period_s)?;
        non_negative("band_n_m", self.band_n_m)?;
        non_negative("minimum_dwell_s", self.minimum_dwell_s)?;
        positive_or_infinite("failsafe_time_s", self.failsafe_time_s)?;
        self.cylinder.validate()?;
        self.hold_preferring.validate()?;
        let tolerance = lit::<T>(PERIOD_TOLERANCE);
        let h = self.period_s;
        let dwell = (self.minimum_dwell_s / h - tolerance).ceil();
        crate::error::finite("minimum_dwell_s", dwell)?;
        let dwell_periods = dwell.to_u32().unwrap_or(u32::MAX).max(1);
        let failsafe_periods = if self.failsafe_time_s.is_finite() {
            let n = (self.failsafe_time_s / h + tolerance).floor();
            let n = if n.is_finite() {
                n.to_u32().unwrap_or(u32::MAX)
            } else {
                u32::MAX
            };
            if n < 1 {
                return Err(ConfigError::Relation {
                    requirement: "failsafe_time_s >= period_s",
                    reason: "the watchdog counts whole periods of venting",
                });
            }
            Some(n)
        } else {
            None
        };
        if let Some(n) = failsafe_periods
            && dwell_periods > n
        {
            return Err(ConfigError::Relation {
                requirement: "minimum_dwell_s <= failsafe_time_s",
                reason: "a vent held for its minimum dwell must not outlast the fail-safe time",
            });
        }
        let hold = (self.hold_preferring.release_hold_s / h - tolerance).ceil();
        crate::error::finite("hold_preferring.release_hold_s", hold)?;
        let release_hold_periods = hold.to_u32().unwrap_or(u32::MAX);
        Ok(Derived {
            dwell_periods,
            failsafe_periods,
            release_hold_periods,
        })
    }
}

/// What a [`ValveModulator`] is given each period. SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ModulatorInput<T> {
    /// T_cmd [N·m]: the anti-slip unit's torque command (the controller's
    /// output, already min(T_demand, T_ctrl)). A negative command is a full
    /// release; `+inf` asks for no reduction; NaN and `−inf` are faults.
    pub torque_command_n_m: T,
    /// p_c \[Pa\]: the pressure the brake demand calls for (the distributor
    /// or relay valve's output; [`BrakeCylinderConfig::pressure_for_torque`]
    /// converts a demand torque). Clamped to [0, p_max]; NaN and `−inf` are
    /// faults (the last usable value is kept, 0 before any).
    pub demand_pressure_pa: T,
    /// p \[Pa\]: the cylinder-pressure transducer's reading (used with
    /// [`PressureSource::Transducer`], ignored with
    /// [`PressureSource::Model`]); a reading that is not finite is a fault.
    pub cylinder_pressure_pa: T,
}

/// Why the modulator chose this period's valve state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ValveCause {
    /// The command does not reduce the demand (T_cmd ≥ T_demand − b): the
    /// WSP is inactive and the valves pass the demand through (apply).
    #[default]
    PassThrough,
    /// The command is within the band of zero (T_cmd ≤ b): full release,
    /// vent (so the cylinder empties below p_0 and the torque reaches zero,
    /// not b).
    FullRelease,
    /// The band rule: vent above T_cmd + b, apply below T_cmd − b, hold
    /// between.
    Band,
    /// The band rule asked for another state, but the current one has not
    /// lasted its minimum dwell yet.
    Dwell,
    /// An input was not usable: apply (brake), flagged in
    /// [`ModulatorOutput::fault`].
    Fault,
    /// The watchdog tripped this period: the valve had vented for the whole
    /// fail-safe time; apply, and lock out.
    Watchdog,
    /// Locked out after a watchdog trip: apply until the demand is released
    /// (p_c ≤ p_0) or [`ValveModulator::reset`].
    Lockout,
}

/// Which input made the modulator fall back to apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum ModulatorFault {
    /// [`ModulatorInput::torque_command_n_m`] was NaN or `−inf`.
    TorqueCommand,
    /// [`ModulatorInput::demand_pressure_pa`] was NaN or `−inf`.
    DemandPressure,
    /// [`ModulatorInput::cylinder_pressure_pa`] was not finite (transducer
    /// source only).
    CylinderPressure,
}

impl fmt::Display for ModulatorFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::TorqueCommand => "torque command is NaN or -inf",
            Self::DemandPressure => "demand pressure is NaN or -inf",
            Self::CylinderPressure => "cylinder pressure reading is not finite",
        })
    }
}

/// Running totals since construction or [`ValveModulator::reset`]: the
/// metrics of model §11 for one valve (one axle, or one bogie).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ModulatorCounters<T> {
    /// Valve state changes (any of apply, hold, vent to another).
    pub switchings: u32,
    /// Watchdog trips.
    pub watchdog_trips: u32,
    /// Periods in which an input was not usable.
    pub fault_periods: u32,
    /// Air vented by this valve \[NL\], from the pressures the modulator
    /// knows (model or transducer) across each period it vented:
    /// [`BrakeCylinderConfig::vented_air_nl`]. A period is counted at the
    /// next update, once its closing pressure is known; a period whose
    /// closing reading is not finite is not counted. The simulator's plant
    /// counts the true figure.
    pub vented_air_nl: T,
}

/// The result of one [`ValveModulator::update`]. Every value is finite
/// whatever the input.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[must_use]
pub struct ModulatorOutput<T> {
    /// The valve state for the coming period.
    pub valve: ValveState,
    /// True when `valve` differs from the previous period's.
    pub switched: bool,
    /// Why `valve` was chosen.
    pub cause: ValveCause,
    /// p \[Pa\]: the cylinder pressure the decision used (the reading, the
    /// model's, or while a reading is missing the last finite one, 0 before
    /// any).
    pub cylinder_pressure_pa: T,
    /// T_b [N·m] = K_b·max(p − p_0, 0) at that pressure.
    pub applied_torque_n_m: T,
    /// p_c \[Pa\]: the demand pressure used, in [0, p_max].
    pub demand_pressure_pa: T,
    /// How many consecutive periods the valve will have vented at the end
    /// of the coming one (0 unless `valve` is vent).
    pub vent_periods: u32,
    /// True in the period the watchdog trips.
    pub watchdog_tripped: bool,
    /// True while the watchdog's lockout forces apply.
    pub lockout: bool,
    /// The first unusable input, if any (the valve is then apply).
    pub fault: Option<ModulatorFault>,
    /// Running totals, after this period.
    pub counters: ModulatorCounters<T>,
}

/// Everything that changes from period to period.
#[derive(Debug, Clone, Copy, PartialEq)]
struct State<T> {
    /// The valve state chosen last period.
    valve: ValveState,
    /// Periods the current state has lasted, including the last.
    periods_in_state: u32,
    /// Consecutive periods vented, including the last.
    vent_periods: u32,
    /// The watchdog's lockout.
    lockout: bool,
    /// The last known cylinder pressure \[Pa\].
    pressure: T,
    /// Whether `pressure` was known (read or modelled) at the last update.
    pressure_known: bool,
    /// The last usable demand pressure \[Pa\].
    demand: T,
    /// The modulator's model of its cylinder.
    model: BrakeCylinder<T>,
    /// Running totals.
    counters: ModulatorCounters<T>,
    /// The hold-preferring modulator's own state.
    hold: HoldState<T>,
}

/// What the hold-preferring modulator remembers between periods.
#[derive(Debug, Clone, Copy, PartialEq)]
struct HoldState<T> {
    /// T_f [N·m]: the filtered command; `None` until the first usable one.
    filtered: Option<T>,
    /// Vent steps of the release in progress (0: none).
    steps: u32,
    /// T_s [N·m]: the applied torque when the release in progress began.
    release_start: T,
    /// The torque the vent step in progress aims at [N·m].
    step_target: T,
    /// Periods of hold left before the next vent step may start.
    hold_left: u32,
    /// The release reached zero torque: vent continuously while the
    /// command asks for (almost) nothing (the watchdog's case).
    full: bool,
    /// T_e + f·(T_s − T_e) [N·m] of the last release, the creep's base;
    /// `None` before the first release of a brake application.
    ceiling_base: Option<T>,
    /// Periods since that release ended.
    since_release: u32,
}

impl<T: Scalar> HoldState<T> {
    fn new() -> Self {
        Self {
            filtered: None,
            steps: 0,
            release_start: T::zero(),
            step_target: T::zero(),
            hold_left: 0,
            full: false,
            ceiling_base: None,
            since_release: 0,
        }
    }
}

/// The valve modulator of model §11: called once per period h with the
/// anti-slip unit's torque command, the demand pressure and (with a
/// transducer) the cylinder pressure; returns the valve state for the
/// coming period.
///
/// Each period, with T_b the applied torque it knows, T_demand =
/// K_b·max(p_c − p_0, 0) and b the band:
///
/// 1. **pass-through**: if T_cmd ≥ T_demand − b the WSP is inactive: apply
///    (the valves de-energised, the cylinder follows the demand; a release
///    of the demand is the distributor's, not counted as WSP air);
/// 2. **full release**: else if T_cmd ≤ b, vent;
/// 3. **band**: else vent if T_b > T_cmd + b, apply if T_b < T_cmd − b,
///    hold between;
/// 4. **minimum dwell**: a state that has lasted fewer than the dwell's
///    periods is kept (`ValveCause::Dwell`);
/// 5. **watchdog**: a valve that has vented for the fail-safe time's
///    periods is forced to apply in the next (counted, flagged) and
///    **locked out** (apply) until the demand is released (p_c ≤ p_0) or
///    [`ValveModulator::reset`]. A lockout rather than re-arming as soon
///    as the command stops asking for release, for the reason the
///    controller crate's fail-safe latches and Open Rails locks its dump
///    valve out: a command that asks for release for 7 s comes from a
///    fault, or from adhesion so low that the stop must be made on the
///    brake; re-arming on the command would let a faulty command that
///    blips back cycle 7 s vents for ever;
/// 6. **faults**: a NaN or `−inf` command or demand, or a reading that is
///    not finite, gives apply (brake) at once, flagged.
///
/// Steps 5 and 6 override the dwell. Time is counted in periods, never
/// accumulated.
///
/// **Bogie valves.** When two axles' cylinders share one valve unit, feed
/// one modulator the smaller of the axles' commands
/// ([`shared_valve_command`]: the axle that must release decides, so
/// neither slides), the shared demand and cylinder pressure, with K_b of
/// one axle (each axle's torque is K_b·max(p − p_0, 0) of the shared p) and
/// V the volume of both cylinders.
///
/// ```
/// use antislip_pneumatic::{
///     BrakeCylinder, CylinderInput, ModulatorInput, ValveModulator, ValveModulatorConfig,
///     ValveState,
/// };
///
/// let config = ValveModulatorConfig::<f64>::default();
/// let mut modulator = ValveModulator::new(config)?;
/// let mut cylinder = BrakeCylinder::new(config.cylinder)?;
/// let demand = 380_000.0; // Pa, full brake
/// for _ in 0..2000 {
///     let out = modulator.update(&ModulatorInput {
///         torque_command_n_m: 8_000.0,
///         demand_pressure_pa: demand,
///         cylinder_pressure_pa: cylinder.pressure_pa(),
///     });
///     cylinder.update(&CylinderInput {
///         valve: out.valve,
///         demand_pressure_pa: demand,
///         duration_s: config.period_s,
///     });
/// }
/// assert!((cylinder.torque_n_m() - 8_000.0).abs() <= config.band_n_m);
/// # Ok::<(), antislip_pneumatic::ConfigError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValveModulator<T> {
    config: ValveModulatorConfig<T>,
    derived: Derived,
    state: State<T>,
}

impl<T: Scalar> ValveModulator<T> {
    /// Validates `config` and builds the modulator in its reset state
    /// (valve apply and free to switch, no lockout, counters zero, the
    /// model cylinder vented).
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid parameter
    /// ([`ValveModulatorConfig::validate`]).
    pub fn new(config: ValveModulatorConfig<T>) -> Result<Self, ConfigError> {
        let derived = config.derive()?;
        let model = BrakeCylinder::new(config.cylinder)?;
        Ok(Self {
            config,
            derived,
            state: Self::initial_state(derived, model),
        })
    }

    fn initial_state(derived: Derived, model: BrakeCylinder<T>) -> State<T> {
        State {
            valve: ValveState::Apply,
            periods_in_state: derived.dwell_periods,
            vent_periods: 0,
            lockout: false,
            pressure: T::zero(),
            pressure_known: false,
            demand: T::zero(),
            model,
            counters: ModulatorCounters {
                switchings: 0,
                watchdog_trips: 0,
                fault_periods: 0,
                vented_air_nl: T::zero(),
            },
            hold: HoldState::new(),
        }
    }

    /// The validated configuration.
    pub fn config(&self) -> &ValveModulatorConfig<T> {
        &self.config
    }

    /// The minimum dwell in periods (≥ 1).
    pub fn dwell_periods(&self) -> u32 {
        self.derived.dwell_periods
    }

    /// The most periods the valve may vent in a row; `None` with the
    /// watchdog disabled.
    pub fn failsafe_periods(&self) -> Option<u32> {
        self.derived.failsafe_periods
    }

    /// p \[Pa\]: the pressure of the modulator's own cylinder model now,
    /// at the end of the period the last `update` chose the valve for (so
    /// at the start of the coming one). With [`PressureSource::Model`] this
    /// is what the brake control knows of its cylinder between updates
    /// (e.g. the applied torque it reports); with the transducer source the
    /// model is not stepped and reads its initial 0 Pa.
    pub fn model_pressure_pa(&self) -> T {
        self.state.model.pressure_pa()
    }

    /// Forgets all state (valve, timers, lockout, model, counters), as after
    /// [`ValveModulator::new`].
    pub fn reset(&mut self) {
        let mut model = self.state.model;
        model.reset();
        self.state = Self::initial_state(self.derived, model);
    }

    /// The band rule (steps 1–3 of the type's documentation) for usable
    /// inputs.
    fn band_rule(&self, command: T, applied: T, demand: T) -> (ValveState, ValveCause) {
        let b = self.config.band_n_m;
        let demand_torque = self.config.cylinder.torque(demand);
        if command >= demand_torque - b {
            (ValveState::Apply, ValveCause::PassThrough)
        } else if command <= b {
            (ValveState::Vent, ValveCause::FullRelease)
        } else if applied > command + b {
            (ValveState::Vent, ValveCause::Band)
        } else if applied < command - b {
            (ValveState::Apply, ValveCause::Band)
        } else {
            (ValveState::Hold, ValveCause::Band)
        }
    }

    /// The hold-preferring rule (model §11.4) for usable inputs: the valve
    /// state wanted for the coming period, the dwell included (a state that
    /// has not lasted its dwell is kept and nothing else changes).
    fn hold_preferring_rule(
        &mut self,
        command: T,
        applied: T,
        pressure: T,
        demand: T,
        current: ValveState,
    ) -> (ValveState, ValveCause) {
        let cyl = self.config.cylinder;
        let hp = self.config.hold_preferring;
        let h = self.config.period_s;
        let b = self.config.band_n_m;
        let zero = T::zero();
        let demand_torque = cyl.torque(demand);
        let released = demand <= cyl.return_spring_pressure_pa;

        // The filter: T_f ← T_f + (1 − e^(−h/τ_f))·(T_cmd − T_f), the
        // command clamped to [0, T_demand].
        let clamped = command.max(zero).min(demand_torque);
        let filtered = match self.state.hold.filtered {
            Some(f) if !released => {
                let tau = hp.command_filter_time_constant_s;
                let alpha = if tau > zero {
                    T::one() - (-h / tau).exp_libm()
                } else {
                    T::one()
                };
                f + alpha * (clamped - f)
            }
            _ => clamped,
        };
        let dwell = self.derived.dwell_periods;
        let hold_periods = self.derived.release_hold_periods;
        let st = &mut self.state;
        let in_dwell = st.periods_in_state < dwell;
        let hs = &mut st.hold;
        hs.filtered = Some(filtered);
        hs.hold_left = hs.hold_left.saturating_sub(1);
        if hs.ceiling_base.is_some() {
            hs.since_release = hs.since_release.saturating_add(1);
        }
        // A released demand ends the brake application: forget the release.
        if released {
            *hs = HoldState {
                filtered: Some(filtered),
                ..HoldState::new()
            };
        }
        if in_dwell {
            return (current, ValveCause::Dwell);
        }
        if released {
            return (ValveState::Apply, ValveCause::PassThrough);
        }
        // The ceiling has reached the demand: the last release is history.
        if ceiling(&hp, hs, h) >= demand_torque {
            hs.ceiling_base = None;
            hs.since_release = 0;
        }

        let less = filtered < applied - b && command <= applied + b;
        let more = filtered > applied + b && command >= applied - b;

        // Full release: vent while the law asks for (almost) nothing.
        if hs.full {
            if filtered <= b && command <= applied + b {
                return (ValveState::Vent, ValveCause::FullRelease);
            }
            hs.full = false;
        }
        // A vent step in progress: stop when one more period of venting
        // would take the torque below the step's target, or when the law
        // no longer asks for less than the applied torque.
        if current == ValveState::Vent && hs.steps > 0 {
            let next = cyl.torque(pressure * (-h / cyl.vent_time_constant_s).exp_libm());
            if command <= applied + b && next >= hs.step_target {
                return (ValveState::Vent, ValveCause::Band);
            }
            hs.hold_left = hold_periods;
            return (ValveState::Hold, ValveCause::Band);
        }
        // A release ends once its hold is over and the law asks for more
        // (the raw command above the applied torque by the band, or the
        // filtered one): the re-application starts from its base. Not on
        // the filter's lag alone: a command still at release while T_f
        // decays towards it keeps the release open (held), so a release
        // that takes longer than its steps keeps its T_s.
        let turned = command > applied + b || more;
        if hs.steps > 0 && hs.hold_left == 0 && !less && turned {
            let end = applied;
            let base = end + hp.reapply_fraction * (hs.release_start - end).max(zero);
            hs.ceiling_base = Some(base);
            hs.since_release = 0;
            hs.steps = 0;
        }
        if less {
            if hs.hold_left > 0 {
                return (ValveState::Hold, ValveCause::Band);
            }
            if hs.steps == 0 {
                hs.release_start = applied;
            }
            let factor = T::from(2u32.saturating_pow(hs.steps.min(30))).unwrap_or_else(T::one);
            let target = applied - hp.release_step_n_m * factor;
            hs.steps = hs.steps.saturating_add(1);
            if target <= b {
                hs.full = true;
                return (ValveState::Vent, ValveCause::FullRelease);
            }
            hs.step_target = target;
            return (ValveState::Vent, ValveCause::Band);
        }
        if hs.steps == 0 && hs.ceiling_base.is_none() && command >= demand_torque - b {
            return (ValveState::Apply, ValveCause::PassThrough);
        }
        if more {
            let target = filtered.min(ceiling(&hp, hs, h));
            if current == ValveState::Apply {
                // Model-timed: keep filling while one more period stays at
                // or below the target.
                let next = cyl.torque(cyl.pressure_after(pressure, ValveState::Apply, demand, h));
                if next <= target {
                    return (ValveState::Apply, ValveCause::Band);
                }
            } else if applied < target - b {
                // A fill lasts at least the dwell: start one only if a
                // dwell of filling does not overshoot the target.
                let dwell_s = h * T::from(dwell).unwrap_or_else(T::one);
                let after =
                    cyl.torque(cyl.pressure_after(pressure, ValveState::Apply, demand, dwell_s));
                if after <= target {
                    return (ValveState::Apply, ValveCause::Band);
                }
            }
        }
        (ValveState::Hold, ValveCause::Band)
    }

    /// Runs one period. See the type's documentation for the steps.
    pub fn update(&mut self, input: &ModulatorInput<T>) -> ModulatorOutput<T> {
        let cyl = self.config.cylinder;
        let zero = T::zero();
        let st = &mut self.state;

        // Inputs.
        let command = input.torque_command_n_m;
        let command_fault = command.is_nan() || command == T::neg_infinity();
        let d = input.demand_pressure_pa;
        let demand_fault = d.is_nan() || d == T::neg_infinity();
        if !demand_fault {
            st.demand = d.max(zero).min(cyl.max_pressure_pa);
        }
        let demand = st.demand;
        let (pressure, pressure_fault) = match self.config.pressure_source {
            PressureSource::Model => (st.model.pressure_pa(), false),
            PressureSource::Transducer => {
                let p = input.cylinder_pressure_pa;
                if p.is_finite() {
                    (p, false)
                } else {
                    (st.pressure, true)
                }
            }
        };

        // Air vented over the period that has just ended.
        if st.valve == ValveState::Vent && st.pressure_known && !pressure_fault {
            st.counters.vented_air_nl =
                st.counters.vented_air_nl + cyl.vented_air_nl(st.pressure, pressure);
        }
        st.pressure = pressure;
        st.pressure_known = !pressure_fault;
        let applied = cyl.torque(pressure);

        let fault = if command_fault {
            Some(ModulatorFault::TorqueCommand)
        } else if demand_fault {
            Some(ModulatorFault::DemandPressure)
        } else if pressure_fault {
            Some(ModulatorFault::CylinderPressure)
        } else {
            None
        };

        // The lockout re-arms once the demand is released.
        if st.lockout && !demand_fault && demand <= cyl.return_spring_pressure_pa {
            st.lockout = false;
        }

        let current = st.valve;
        let (mut valve, mut cause) = if fault.is_some() {
            (ValveState::Apply, ValveCause::Fault)
        } else if st.lockout {
            (ValveState::Apply, ValveCause::Lockout)
        } else if self.config.kind == ModulatorKind::HoldPreferring {
            self.hold_preferring_rule(command, applied, pressure, demand, current)
        } else {
            let (wanted, why) = self.band_rule(command, applied, demand);
            let st = &self.state;
            if wanted != current && st.periods_in_state < self.derived.dwell_periods {
                (current, ValveCause::Dwell)
            } else {
                (wanted, why)
            }
        };
        let st = &mut self.state;

        // Watchdog: at most `failsafe_periods` consecutive periods of venting.
        let mut tripped = false;
        if valve == ValveState::Vent {
            match self.derived.failsafe_periods {
                Some(n) if st.vent_periods >= n => {
                    valve = ValveState::Apply;
                    cause = ValveCause::Watchdog;
                    tripped = true;
                    st.lockout = true;
                    st.vent_periods = 0;
                    st.counters.watchdog_trips = st.counters.watchdog_trips.saturating_add(1);
                }
                _ => st.vent_periods = st.vent_periods.saturating_add(1),
            }
        } else {
            st.vent_periods = 0;
        }

        let switched = valve != current;
        if switched {
            st.counters.switchings = st.counters.switchings.saturating_add(1);
            st.periods_in_state = 1;
        } else {
            st.periods_in_state = st.periods_in_state.saturating_add(1);
        }
        if fault.is_some() {
            st.counters.fault_periods = st.counters.fault_periods.saturating_add(1);
        }
        st.valve = valve;

        if self.config.pressure_source == PressureSource::Model {
            let _ = st.model.update(&CylinderInput {
                valve,
                demand_pressure_pa: demand,
                duration_s: self.config.period_s,
            });
        }

        ModulatorOutput {
            valve,
            switched,
            cause,
            cylinder_pressure_pa: pressure,
            applied_torque_n_m: applied,
            demand_pressure_pa: demand,
            vent_periods: st.vent_periods,
            watchdog_tripped: tripped,
            lockout: st.lockout,
            fault,
            counters: st.counters,
        }
    }
}

/// The hold-preferring re-application's ceiling [N·m]: `+inf` before the
/// first release of a brake application, else
/// T_base + r_c·τ_d/ln 2·(2^(τ/τ_d) − 1) (r_c·τ with τ_d = inf), τ the time
/// since the release ended (model §11.4).
fn ceiling<T: Scalar>(hp: &HoldPreferringConfig<T>, hs: &HoldState<T>, period: T) -> T {
    let Some(base) = hs.ceiling_base else {
        return T::infinity();
    };
    let tau = T::from(hs.since_release).unwrap_or_else(T::infinity) * period;
    let r = hp.reapply_rate_n_m_per_s;
    let td = hp.reapply_doubling_time_s;
    let creep = if td.is_finite() {
        let ln2 = lit::<T>(core::f64::consts::LN_2);
        r * td / ln2 * ((tau / td * ln2).exp_libm() - T::one())
    } else {
        r * tau
    };
    base + creep
}

/// The command for one valve shared by several axles (a bogie valve): the
/// smallest of the axles' commands [N·m], i.e. the axle that must release
/// decides, so no axle on the valve slides. NaN if any command is NaN, or
/// if there is none: the modulator then falls back to apply, flagged.
///
/// ```
/// use antislip_pneumatic::shared_valve_command;
///
/// assert_eq!(shared_valve_command(&[9_000.0, 4_500.0_f64]), 4_500.0);
/// assert!(shared_valve_command(&[9_000.0, f64::NAN]).is_nan());
/// assert!(shared_valve_command::<f32>(&[]).is_nan());
/// ```
pub fn shared_valve_command<T: Scalar>(axle_commands: &[T]) -> T {
    let mut commands = axle_commands.iter();
    let Some(&first) = commands.next() else {
        return T::nan();
    };
    commands.fold(first, |smallest, &c| {
        if smallest.is_nan() || c.is_nan() {
            T::nan()
        } else {
            smallest.min(c)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_derive_whole_periods() {
        let m = ValveModulator::new(ValveModulatorConfig::<f64>::default()).expect("valid");
        assert_eq!(m.dwell_periods(), 10);
        assert_eq!(m.failsafe_periods(), Some(7000));
        let m = ValveModulator::new(ValveModulatorConfig::<f32>::default()).expect("valid");
        assert_eq!(m.dwell_periods(), 10);
        assert_eq!(m.failsafe_periods(), Some(7000));
        let c = ValveModulatorConfig::<f64> {
            period_s: 0.016,
            minimum_dwell_s: 0.0,
            ..Default::default()
        };
        let m = ValveModulator::new(c).expect("valid");
        // 7/0.016 = 437.5 periods: rounded down, never longer than 7 s
        assert_eq!(m.failsafe_periods(), Some(437));
        assert_eq!(m.dwell_periods(), 1);
        let c = ValveModulatorConfig::<f64> {
            failsafe_time_s: f64::INFINITY,
            ..Default::default()
        };
        assert_eq!(
            ValveModulator::new(c).expect("valid").failsafe_periods(),
            None
        );
    }

    #[test]
    fn default_band_cannot_be_jumped_in_one_period() {
        let c = ValveModulatorConfig::<f64>::default();
        let step = c.largest_torque_step_n_m();
        assert!((step - 189.05).abs() < 0.1, "{step}");
        assert!(2.0 * c.band_n_m > step);
    }

    #[test]
    fn invalid_parameters_name_their_field() {
        let c = ValveModulatorConfig::<f64> {
            band_n_m: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            c.validate(),
            Err(ConfigError::OutOfRange {
                parameter: "band_n_m",
                range: ">= 0",
                ..
            })
        ));
        let mut c = ValveModulatorConfig::<f64>::default();
        c.cylinder.fill_time_constant_s = f64::NAN;
        assert_eq!(
            c.validate(),
            Err(ConfigError::NotFinite {
                parameter: "cylinder.fill_time_constant_s"
            })
        );
        let c = ValveModulatorConfig::<f64> {
            failsafe_time_s: 1e-4,
            ..Default::default()
        };
        assert!(matches!(
            c.validate(),
            Err(ConfigError::Relation {
                requirement: "failsafe_time_s >= period_s",
                ..
            })
        ));
        let c = ValveModulatorConfig::<f64> {
            minimum_dwell_s: 8.0,
            ..Default::default()
        };
        assert!(matches!(
            c.validate(),
            Err(ConfigError::Relation {
                requirement: "minimum_dwell_s <= failsafe_time_s",
                ..
            })
        ));
        let c = ValveModulatorConfig::<f64> {
            period_s: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            ValveModulator::new(c),
            Err(ConfigError::OutOfRange {
                parameter: "period_s",
                ..
            })
        ));
        let c = ValveModulatorConfig::<f64> {
            minimum_dwell_s: 1e300,
            period_s: 1e-300,
            failsafe_time_s: f64::INFINITY,
            ..Default::default()
        };
        assert_eq!(
            c.validate(),
            Err(ConfigError::NotFinite {
                parameter: "minimum_dwell_s"
            })
        );
    }

    #[test]
    fn names() {
        assert_eq!(PressureSource::Model.to_string(), "model");
        assert_eq!(ValveState::Vent.to_string(), "vent");
        assert_eq!(
            ModulatorFault::CylinderPressure.to_string(),
            "cylinder pressure reading is not finite"
        );
    }
}

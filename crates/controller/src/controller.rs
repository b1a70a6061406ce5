//! The controller: a law (none, SMC, STSMC, rule-based) inside the
//! supervisor every law shares (demand, saturation, anti-windup, fallback,
//! fail-safe).

use antislip_numeric::periods;
use num_traits::Float;

use crate::config::RulePhases;
use crate::families::{Observer, PerturbationDerived, PerturbationEs, Readhesion, SlidingModeEs};
use crate::law::{smc_explicit, smc_implicit, super_twisting_explicit, super_twisting_implicit};
use crate::minmax::MinMax;
use crate::num::lit;
use crate::{
    ActiveLimit, ConfigError, ControllerConfig, ControllerInput, ControllerKind, ControllerOutput,
    Diagnostics, Discretisation, FallbackCause, LawDiagnostics, RulePhase, RuleState,
};

/// A brake controller: called once per control period h with the latest
/// measurements and estimates, returns the torque to command.
///
/// `update` is infallible and never allocates; its torque is finite, inside
/// [0, T_max] and never above the demand, whatever the input.
pub trait BrakeController<T> {
    /// Runs one control period.
    fn update(&mut self, input: &ControllerInput<T>) -> ControllerOutput<T>;
    /// Forgets all state (integrators, timers, latches, history), as after
    /// construction.
    fn reset(&mut self);
}

/// Values derived once from the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Derived<T> {
    /// 1/m [1/kg].
    inv_mass: T,
    /// r²/J [1/kg].
    r2_over_j: T,
    /// J/r [kg·m]: from a desired ṡ [m/s²] to a torque [N·m].
    j_over_r: T,
    /// The fail-safe trips when the release has lasted more than this many
    /// periods.
    failsafe_periods: u32,
    /// The fallback holds the last good torque for this many periods.
    fallback_periods: u32,
    /// Rule-based re-apply ramp per period [N·m].
    apply_step: T,
    /// Rule-based release ramp per period [N·m].
    release_step: T,
    /// Wheel-deceleration low-pass coefficient h/(τ + h) [–].
    decel_alpha: T,
    /// Full threshold phases: fast re-apply ramp per period [N·m].
    fast_apply_step: T,
    /// Full threshold phases: periods of a pulse's fill and hold (≥ 1).
    pulse_apply_periods: u32,
    pulse_hold_periods: u32,
    /// Full threshold phases: the venting timer in periods.
    max_release_periods: u32,
    /// Observer: J_n/τ [kg·m²/s], 1 − e^(−h/τ) [–], apply ramp per period [N·m].
    observer_gain: T,
    observer_alpha: T,
    observer_step: T,
    /// 1/(m·g) [1/N]: from F̂_a to the seekers' J.
    inv_weight: T,
    /// Perturbation seeker's constants.
    perturbation: PerturbationDerived<T>,
}

/// Everything that changes from period to period.
#[derive(Debug, Clone, Copy, PartialEq)]
struct State<T> {
    /// u_sw [m/s²] of the super-twisting law.
    switching_term: T,
    /// Rule-based state.
    rule_state: RuleState,
    /// Last commanded torque [N·m].
    last_torque: T,
    /// Last torque commanded with good inputs [N·m] (what the fallback holds).
    last_good_torque: T,
    /// Last usable demand [N·m] (what a NaN demand is replaced by).
    last_demand: T,
    /// Last finite wheel speed [rad/s] and how many periods ago it came.
    last_wheel_speed: Option<T>,
    wheel_speed_age: u32,
    /// Filtered wheel circumferential deceleration [m/s²].
    wheel_deceleration: T,
    /// Consecutive periods with the brake released.
    release_periods: u32,
    /// Consecutive periods in fallback.
    fallback_periods: u32,
    /// The fail-safe latch.
    failsafe: bool,
}

/// The state a law keeps beyond [`State`], one variant per family, each
/// holding only its own state. The paper's laws (pass-through, SMC, STSMC)
/// and the simple threshold law keep all theirs in [`State`] (u_sw, the
/// rule state), exactly as before the families existed: their variant,
/// [`LawState::Paper`], carries nothing, and their period neither reads nor
/// copies another family's state.
#[derive(Debug, Clone, Copy, PartialEq)]
enum LawState<T> {
    /// Pass-through, SMC, STSMC, the simple threshold law.
    Paper,
    /// The threshold law with [`RulePhases::Full`].
    RuleFull(RuleFull),
    /// [`ControllerKind::DisturbanceObserver`].
    Observer(ObserverLaw<T>),
    /// [`ControllerKind::PerturbationEs`].
    PerturbationEs(Seeker<PerturbationEs<T>>),
    /// [`ControllerKind::SlidingModeEs`].
    SlidingModeEs(Seeker<SlidingModeEs<T>>),
}

/// The full threshold phases' state.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RuleFull {
    phase: RulePhase,
    /// Periods into the current pulse (fill, then hold).
    pulse_count: u32,
    /// Consecutive periods of venting.
    release_count: u32,
    /// The venting timer expired: no venting until the slip recovers.
    vent_locked: bool,
}

/// The disturbance-observer law's state.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ObserverLaw<T> {
    observer: Observer<T>,
    /// F̂_a \[N\] after the last period.
    force: T,
    readhesion: Readhesion<T>,
}

/// An extremum seeker's state (its u_sw is [`State::switching_term`]: it
/// tracks its reference with the STSMC).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Seeker<S> {
    seeker: S,
    /// Whether the last period tracked the slip reference (no torque
    /// limit, no low-speed limit, above the cut-out): the seeker adapts
    /// only then.
    tracked: bool,
}

impl<S> Seeker<S> {
    fn new(seeker: S) -> Self {
        Self {
            seeker,
            tracked: false,
        }
    }
}

impl<T: Float> LawState<T> {
    fn new(config: &ControllerConfig<T>) -> Self {
        match config.kind {
            ControllerKind::RuleBased if config.rule_based.phases == RulePhases::Full => {
                Self::RuleFull(RuleFull {
                    phase: RulePhase::Apply,
                    pulse_count: 0,
                    release_count: 0,
                    vent_locked: false,
                })
            }
            ControllerKind::DisturbanceObserver => Self::Observer(ObserverLaw {
                observer: Observer::new(),
                force: T::zero(),
                readhesion: Readhesion::new(),
            }),
            ControllerKind::PerturbationEs => {
                Self::PerturbationEs(Seeker::new(PerturbationEs::new(&config.perturbation_es)))
            }
            ControllerKind::SlidingModeEs => {
                Self::SlidingModeEs(Seeker::new(SlidingModeEs::new(&config.sliding_mode_es)))
            }
            _ => Self::Paper,
        }
    }

    /// Records whether this period tracked the reference (the seekers'
    /// adaptation condition for the next period).
    fn set_tracked(&mut self, tracked: bool) {
        match self {
            Self::PerturbationEs(s) => s.tracked = tracked,
            Self::SlidingModeEs(s) => s.tracked = tracked,
            _ => {}
        }
    }

    /// What the family reports beyond [`Diagnostics`].
    fn diagnostics(&self) -> LawDiagnostics<T> {
        match self {
            Self::Paper => LawDiagnostics::Paper,
            Self::RuleFull(r) => LawDiagnostics::RuleFull { phase: r.phase },
            Self::Observer(o) => LawDiagnostics::DisturbanceObserver {
                force: o.force,
                limiting: o.readhesion.limiting,
            },
            Self::PerturbationEs(s) => LawDiagnostics::PerturbationEs {
                centre: s.seeker.centre,
            },
            Self::SlidingModeEs(s) => LawDiagnostics::SlidingModeEs {
                reference: s.seeker.reference,
            },
        }
    }
}

impl<T: Float> State<T> {
    fn new() -> Self {
        Self {
            switching_term: T::zero(),
            rule_state: RuleState::Apply,
            last_torque: T::zero(),
            last_good_torque: T::zero(),
            last_demand: T::zero(),
            last_wheel_speed: None,
            wheel_speed_age: 0,
            wheel_deceleration: T::zero(),
            release_periods: 0,
            fallback_periods: 0,
            failsafe: false,
        }
    }
}

/// The slip reference after the low-speed limit.
#[derive(Debug, Clone, Copy)]
struct LimitedReference<T> {
    /// v_s,ref [m/s] the law tracks.
    value: T,
    /// Whether η_max·v cut the input reference.
    limited: bool,
    /// s = v_s − v_s,ref [m/s] (34).
    sliding_variable: T,
    /// dv_s,ref/dt [m/s²] as the law's reference source gave it (before
    /// the limit: the limited reference's rate is not fed forward).
    rate: T,
}

/// What a law proposes for this period, before the supervisor's limits.
#[derive(Debug, Clone, Copy)]
struct Proposal<T> {
    /// u [m/s²].
    rate: T,
    /// T_ctrl [N·m].
    torque: T,
    /// u_sw for the next period (before anti-windup).
    switching_term: T,
    /// Rule-based state for the next period.
    rule_state: RuleState,
}

/// The brake controller of model §6: the configured law (enum dispatch, no
/// `dyn`, no allocation) inside the supervisor shared by all laws.
///
/// Each period, with s = v_s − v_s,ref (34) and
/// Φ̂ = (F̂_a + f + W)/m + F̂_a·r²/J (each term switchable):
///
/// 1. the law computes T_ctrl: for the sliding laws
///    T_ctrl = (J/r)·(Φ̂ + v̇_s,ref + u) with u the ṡ it wants; for the
///    pass-through the demand; for the rule-based baseline its ramp;
/// 2. T_cmd = min(T_demand, T_ctrl), saturated to [0, T_max], and the
///    active limit reported;
/// 3. anti-windup: while a limit is active the super-twisting integral u_sw
///    is not moved further into it (conditional integration);
/// 4. fallback: if any input is not finite (+∞ demand excepted: it means
///    "maximum") or the law overflows, the last good torque bounded by the
///    demand is held for `fallback_hold_time`, then the demand applies,
///    until the inputs are good again; the law's state is frozen meanwhile;
/// 5. fail-safe: once the brake has been released (T_cmd below
///    `failsafe_release_fraction` × demand) for longer than
///    `failsafe_release_time`, the demand is commanded and latched until
///    the demand drops to zero (brake released) or [`Controller::reset`].
///
/// ```
/// use antislip_controller::{Controller, ControllerConfig, ControllerInput};
///
/// let mut controller = Controller::new(ControllerConfig::<f64>::default())?;
/// let out = controller.update(&ControllerInput {
///     slip_velocity: 1.5,
///     reference: 1.2099,
///     adhesion_force: 0.28 * 8000.0 * 9.81,
///     demand_torque: 15_000.0,
///     vehicle_speed: 20.0,
///     wheel_speed: (20.0 - 1.5) / 0.5,
///     ..Default::default()
/// });
/// assert!(out.torque >= 0.0 && out.torque <= 15_000.0);
/// assert!(!out.diagnostics.fallback);
/// # Ok::<(), antislip_controller::ConfigError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller<T> {
    // The per-period state first, the families' last: the paper's fields
    // stay near the start of the controller (short offsets on the MCU).
    state: State<T>,
    derived: Derived<T>,
    config: ControllerConfig<T>,
    /// The state only the configured family keeps.
    law: LawState<T>,
}

impl<T: Float> Controller<T> {
    /// Validates `config` and builds the controller, in its reset state.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid parameter
    /// ([`ControllerConfig::validate`]).
    #[inline(never)] // construction: kept out of the callers' periodic code
    pub fn new(config: ControllerConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let h = config.period;
        let p = &config.plant;
        let rb = &config.rule_based;
        let derived = Derived {
            inv_mass: T::one() / p.mass,
            r2_over_j: p.radius * p.radius / p.inertia,
            j_over_r: p.inertia / p.radius,
            failsafe_periods: periods(config.failsafe_release_time, h),
            fallback_periods: periods(config.fallback_hold_time, h),
            apply_step: config.torque_max * h / rb.reapply_time,
            release_step: config.torque_max * h / rb.release_time,
            decel_alpha: h / (rb.deceleration_filter_time + h),
            fast_apply_step: config.torque_max * h / rb.fast_reapply_time,
            pulse_apply_periods: periods(rb.pulse_apply_time, h).max(1),
            pulse_hold_periods: periods(rb.pulse_hold_time, h).max(1),
            max_release_periods: periods(rb.max_release_time, h),
            observer_gain: p.inertia / config.observer.time_constant,
            observer_alpha: lit(1.0
                - libm::exp(
                    -(h / config.observer.time_constant)
                        .to_f64()
                        .unwrap_or(f64::NAN),
                )),
            observer_step: config.torque_max * h / config.observer.reapply_time,
            inv_weight: T::one() / (p.mass * p.gravity),
            perturbation: PerturbationDerived::new(&config.perturbation_es, h),
        };
        for (parameter, value) in [
            ("plant", derived.inv_mass),
            ("plant", derived.r2_over_j),
            ("plant", derived.j_over_r),
            ("rule_based", derived.apply_step),
            ("rule_based", derived.release_step),
            ("rule_based.deceleration_filter_time_s", derived.decel_alpha),
            ("rule_based.fast_reapply_time_s", derived.fast_apply_step),
            ("observer.time_constant_s", derived.observer_gain),
            ("observer.time_constant_s", derived.observer_alpha),
            ("observer.reapply_time_s", derived.observer_step),
            ("plant", derived.inv_weight),
            ("perturbation_es", derived.perturbation.dither_rate),
            (
                "perturbation_es.high_pass_hz",
                derived.perturbation.high_alpha,
            ),
            (
                "perturbation_es.low_pass_hz",
                derived.perturbation.low_alpha,
            ),
        ] {
            crate::error::finite(parameter, value)?;
        }
        Ok(Self {
            config,
            derived,
            state: State::new(),
            law: LawState::new(&config),
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &ControllerConfig<T> {
        &self.config
    }

    /// The configured law.
    pub fn kind(&self) -> ControllerKind {
        self.config.kind
    }

    /// What the configured strategy family reports beyond [`Diagnostics`],
    /// after the last [`Controller::update`] (as after [`Controller::new`]
    /// before the first). [`LawDiagnostics::Paper`] for the paper's laws
    /// and the simple threshold law.
    pub fn law_diagnostics(&self) -> LawDiagnostics<T> {
        self.law.diagnostics()
    }

    /// Forgets all state, as after [`Controller::new`].
    pub fn reset(&mut self) {
        self.state = State::new();
        self.law = LawState::new(&self.config);
    }

    /// The feedforward disturbance estimate Φ̂ [m/s²].
    fn disturbance_estimate(&self, input: &ControllerInput<T>) -> T {
        let ff = &self.config.feedforward;
        let fa = if ff.adhesion {
            input.adhesion_force
        } else {
            T::zero()
        };
        let fr = if ff.resistance {
            input.resistance_force
        } else {
            T::zero()
        };
        (fa + fr) * self.derived.inv_mass + fa * self.derived.r2_over_j
    }

    /// The reference after the low-speed slip-ratio limit
    /// v_s,ref ≤ η_max·v ([`crate::LowSpeed`]), and s = v_s − v_s,ref (34).
    fn limited_reference(
        &self,
        input: &ControllerInput<T>,
        reference: T,
        rate: T,
    ) -> LimitedReference<T> {
        let bound = self.config.low_speed.max_slip_ratio * input.vehicle_speed.max_num(T::zero());
        let limited = reference > bound;
        let value = if limited { bound } else { reference };
        LimitedReference {
            value,
            limited,
            sliding_variable: input.slip_velocity - value,
            rate,
        }
    }

    /// The first input that is not usable, if any: the demand (NaN or
    /// −∞), then the slip, the reference and its rate, F̂_a, the
    /// resistance, the vehicle speed and the wheel speed (not finite).
    fn first_fault(input: &ControllerInput<T>) -> Option<FallbackCause> {
        let d = input.demand_torque;
        if d.is_nan() || d == T::neg_infinity() {
            return Some(FallbackCause::DemandTorque);
        }
        // x·0 is 0 for every finite x and NaN for ±∞ and NaN: one sum of
        // products tells whether all are finite (the usual case), with no
        // branch per input; only a fault walks the chain below. (The chain
        // alone, not a search over an array of pairs, which was built on
        // the stack every period: about 70 instructions on the Cortex-M4F.)
        let zero = T::zero();
        let all_finite = input.slip_velocity * zero
            + input.reference * zero
            + input.reference_rate * zero
            + input.adhesion_force * zero
            + input.resistance_force * zero
            + input.vehicle_speed * zero
            + input.wheel_speed * zero
            == zero;
        if all_finite {
            return None;
        }
        let fault = |value: T, cause| (!value.is_finite()).then_some(cause);
        fault(input.slip_velocity, FallbackCause::SlipVelocity)
            .or_else(|| fault(input.reference, FallbackCause::Reference))
            .or_else(|| fault(input.reference_rate, FallbackCause::ReferenceRate))
            .or_else(|| fault(input.adhesion_force, FallbackCause::AdhesionForce))
            .or_else(|| fault(input.resistance_force, FallbackCause::ResistanceForce))
            .or_else(|| fault(input.vehicle_speed, FallbackCause::VehicleSpeed))
            .or_else(|| fault(input.wheel_speed, FallbackCause::WheelSpeed))
    }

    /// Below the cut-out speed: max(v, v̄) < v_cut-out, v the input's
    /// vehicle speed and v̄ its upper bound of v when it is given and finite
    /// (a NaN `v` is below nothing: a fault then decides).
    fn is_cut_out(&self, input: &ControllerInput<T>) -> bool {
        let v = input.vehicle_speed;
        // Comparisons only (no max): a NaN bound fails `bound > v`.
        let speed = match input.vehicle_speed_bound {
            Some(bound) if bound > v && bound.is_finite() => bound,
            _ => v,
        };
        speed < self.config.low_speed.cut_out_speed
    }

    /// Updates the wheel-deceleration estimate from a new wheel speed.
    fn track_wheel(&mut self, wheel_speed: T) -> T {
        let st = &mut self.state;
        st.wheel_speed_age = st.wheel_speed_age.saturating_add(1);
        if wheel_speed.is_finite() {
            if let Some(previous) = st.last_wheel_speed {
                let dt = lit::<T>(f64::from(st.wheel_speed_age)) * self.config.period;
                let raw = -self.config.plant.radius * (wheel_speed - previous) / dt;
                let filtered = st.wheel_deceleration
                    + self.derived.decel_alpha * (raw - st.wheel_deceleration);
                if filtered.is_finite() {
                    st.wheel_deceleration = filtered;
                }
            }
            st.last_wheel_speed = Some(wheel_speed);
            st.wheel_speed_age = 0;
        }
        st.wheel_deceleration
    }

    /// The rule-based baseline's next state and torque.
    fn rule_based(
        &self,
        input: &ControllerInput<T>,
        deceleration: T,
        cut_out: bool,
    ) -> (RuleState, T) {
        let rb = &self.config.rule_based;
        let zero = T::zero();
        let v = input.vehicle_speed.max_num(zero);
        let vs = input.slip_velocity;
        let next = if cut_out {
            RuleState::Apply
        } else {
            let release_at = rb.release_slip_velocity.min_num(rb.release_slip_ratio * v);
            let reapply_at = rb.reapply_slip_velocity.min_num(rb.reapply_slip_ratio * v);
            let sliding = vs > release_at || deceleration > rb.release_deceleration;
            let recovered = vs <= reapply_at && deceleration <= rb.release_deceleration;
            let recovering = -deceleration > rb.recovery_acceleration;
            match self.state.rule_state {
                RuleState::Apply if sliding => RuleState::Release,
                RuleState::Apply => RuleState::Apply,
                RuleState::Release if recovered || recovering => RuleState::Hold,
                RuleState::Release => RuleState::Release,
                RuleState::Hold if recovered => RuleState::Apply,
                RuleState::Hold if vs > release_at && deceleration > zero => RuleState::Release,
                RuleState::Hold => RuleState::Hold,
            }
        };
        let last = self.state.last_torque;
        let torque = match next {
            RuleState::Apply => last + self.derived.apply_step,
            RuleState::Hold => last,
            RuleState::Release => (last - self.derived.release_step).max_num(zero),
        };
        (next, torque)
    }

    /// The full threshold phases' next phase and torque
    /// ([`RulePhases::Full`]; the transition table is there), with the
    /// pulse and venting counters in `f`.
    #[inline(never)] // out of the paper's path
    fn rule_full(
        &self,
        input: &ControllerInput<T>,
        deceleration: T,
        cut_out: bool,
        demand: T,
        f: &mut RuleFull,
    ) -> T {
        // The period's copy `f` was taken before `update` re-arms the
        // fail-safe, and the re-arm resets the stored phases (to phase 1,
        // vent lock off): start from the stored state, so the restart holds
        // in this period too (the copy is what is committed). It equals the
        // copy in every other period. Here, out of the paper's laws' path.
        if let LawState::RuleFull(stored) = self.law {
            *f = stored;
        }
        let rb = &self.config.rule_based;
        let zero = T::zero();
        let v = input.vehicle_speed.max_num(zero);
        let vs = input.slip_velocity;
        let release_at = rb.release_slip_velocity.min_num(rb.release_slip_ratio * v);
        let slipping = vs > release_at;
        let a = rb.release_deceleration;
        let acceleration = -deceleration;
        let hard = deceleration > a;
        let last = self.state.last_torque;
        if !slipping {
            f.vent_locked = false;
        }
        let locked = f.vent_locked;
        let next = if cut_out {
            RulePhase::Apply
        } else {
            match f.phase {
                RulePhase::Apply if slipping => RulePhase::Release,
                RulePhase::Apply if hard => RulePhase::HoldDeceleration,
                RulePhase::Apply => RulePhase::Apply,
                RulePhase::HoldDeceleration if slipping => RulePhase::Release,
                RulePhase::HoldDeceleration if !hard => RulePhase::Pulse,
                RulePhase::HoldDeceleration => RulePhase::HoldDeceleration,
                RulePhase::Release if f.release_count >= self.derived.max_release_periods => {
                    f.vent_locked = true;
                    RulePhase::HoldAcceleration
                }
                RulePhase::Release
                    if !hard && (acceleration > rb.recovery_acceleration || !slipping) =>
                {
                    RulePhase::HoldAcceleration
                }
                RulePhase::Release => RulePhase::Release,
                RulePhase::HoldAcceleration
                    if !locked && (hard || (slipping && deceleration > zero)) =>
                {
                    RulePhase::Release
                }
                RulePhase::HoldAcceleration if acceleration > rb.reapply_acceleration => {
                    RulePhase::FastReapply
                }
                RulePhase::HoldAcceleration
                    if acceleration <= rb.recovery_acceleration && (!slipping || locked) =>
                {
                    RulePhase::Pulse
                }
                RulePhase::HoldAcceleration => RulePhase::HoldAcceleration,
                RulePhase::FastReapply if hard && !locked => RulePhase::Release,
                RulePhase::FastReapply if acceleration <= rb.reapply_acceleration => {
                    RulePhase::HoldAcceleration
                }
                RulePhase::FastReapply => RulePhase::FastReapply,
                RulePhase::Pulse if (hard || slipping) && !locked => RulePhase::Release,
                RulePhase::Pulse if last >= demand => RulePhase::Apply,
                RulePhase::Pulse => RulePhase::Pulse,
            }
        };
        if next == RulePhase::Release {
            f.release_count = f.release_count.saturating_add(1);
        } else {
            f.release_count = 0;
        }
        let pulse = self.derived.pulse_apply_periods + self.derived.pulse_hold_periods;
        let torque = match next {
            RulePhase::Apply => last + self.derived.apply_step,
            RulePhase::HoldDeceleration | RulePhase::HoldAcceleration => last,
            RulePhase::Release => (last - self.derived.release_step).max_num(zero),
            RulePhase::FastReapply => last + self.derived.fast_apply_step,
            RulePhase::Pulse => {
                let count = if f.phase == RulePhase::Pulse {
                    f.pulse_count
                } else {
                    0
                };
                f.pulse_count = if count + 1 >= pulse { 0 } else { count + 1 };
                if count < self.derived.pulse_apply_periods {
                    last + self.derived.apply_step
                } else {
                    last
                }
            }
        };
        if next != RulePhase::Pulse {
            f.pulse_count = 0;
        }
        f.phase = next;
        torque
    }

    /// The extremum seekers' next state (in `law`) and the slip reference
    /// [m/s] and rate [m/s²] they ask to track this period; the input's
    /// reference for the other laws.
    fn seek(&self, input: &ControllerInput<T>, law: Option<&mut LawState<T>>) -> (T, T) {
        let c = &self.config;
        match law {
            Some(LawState::PerturbationEs(s)) => {
                let objective = input.adhesion_force * self.derived.inv_weight;
                let (next, reference, rate) = s.seeker.step(
                    &c.perturbation_es,
                    &self.derived.perturbation,
                    objective,
                    s.tracked && !self.is_cut_out(input),
                    c.period,
                );
                s.seeker = next;
                (reference, rate)
            }
            Some(LawState::SlidingModeEs(s)) => {
                let objective = input.adhesion_force * self.derived.inv_weight;
                s.seeker = s.seeker.step(
                    &c.sliding_mode_es,
                    objective,
                    s.tracked && !self.is_cut_out(input),
                    c.period,
                );
                (s.seeker.reference, T::zero())
            }
            _ => (input.reference, input.reference_rate),
        }
    }

    /// The configured law's proposal.
    // One call site; the period's values as `update` computed them, in
    // registers (bundling them cost the MCU's control update instructions).
    #[allow(clippy::too_many_arguments)]
    fn propose(
        &self,
        input: &ControllerInput<T>,
        reference: &LimitedReference<T>,
        law: Option<&mut LawState<T>>,
        phi: T,
        demand: T,
        deceleration: T,
        cut_out: bool,
    ) -> Proposal<T> {
        let c = &self.config;
        let h = c.period;
        let s = reference.sliding_variable;
        let implicit = c.discretisation == Discretisation::Implicit;
        let reference_rate = if c.feedforward.reference_rate && !reference.limited {
            reference.rate
        } else {
            T::zero()
        };
        let torque_for = |u: T| self.derived.j_over_r * (phi + reference_rate + u);
        let keep = Proposal {
            rate: T::zero(),
            torque: demand,
            switching_term: self.state.switching_term,
            rule_state: self.state.rule_state,
        };
        match c.kind {
            ControllerKind::None => keep,
            ControllerKind::Smc
            | ControllerKind::SuperTwisting
            | ControllerKind::PerturbationEs
            | ControllerKind::SlidingModeEs
                if cut_out =>
            {
                keep
            }
            ControllerKind::Smc => {
                let u = if implicit {
                    smc_implicit(s, h, &c.smc)
                } else {
                    smc_explicit(s, &c.smc)
                };
                Proposal {
                    rate: u,
                    torque: torque_for(u),
                    ..keep
                }
            }
            ControllerKind::SuperTwisting
            | ControllerKind::PerturbationEs
            | ControllerKind::SlidingModeEs => {
                let w = self.state.switching_term;
                let step = if implicit {
                    super_twisting_implicit(s, w, h, &c.stsmc)
                } else {
                    super_twisting_explicit(s, w, h, &c.stsmc)
                };
                Proposal {
                    rate: step.rate,
                    torque: torque_for(step.rate),
                    switching_term: step.switching_term,
                    ..keep
                }
            }
            ControllerKind::RuleBased if c.rule_based.phases == RulePhases::Full => {
                let Some(LawState::RuleFull(f)) = law else {
                    return keep;
                };
                let torque = self.rule_full(input, deceleration, cut_out, demand, f);
                Proposal {
                    torque,
                    rule_state: f.phase.action(),
                    ..keep
                }
            }
            ControllerKind::RuleBased => {
                let (rule_state, torque) = self.rule_based(input, deceleration, cut_out);
                Proposal {
                    torque,
                    rule_state,
                    ..keep
                }
            }
            ControllerKind::DisturbanceObserver => {
                let Some(LawState::Observer(f)) = law else {
                    return keep;
                };
                let d = &self.derived;
                let radius = c.plant.radius;
                let (observer, force) = f.observer.step(
                    self.state.last_torque,
                    input.wheel_speed,
                    d.observer_gain,
                    d.observer_alpha,
                    radius,
                );
                f.observer = observer;
                f.force = force;
                if cut_out {
                    f.readhesion = Readhesion::new();
                    return keep;
                }
                let (readhesion, torque) = f.readhesion.step(
                    &c.observer,
                    force,
                    input.slip_velocity,
                    c.low_speed.max_slip_ratio * input.vehicle_speed.max_num(T::zero()),
                    radius,
                    self.state.last_torque,
                    d.observer_step,
                );
                f.readhesion = readhesion;
                Proposal { torque, ..keep }
            }
        }
    }

    /// Runs one control period. See the type's documentation for the steps.
    pub fn update(&mut self, input: &ControllerInput<T>) -> ControllerOutput<T> {
        let zero = T::zero();
        let t_max = self.config.torque_max;

        // The demand actually used, in [0, T_max].
        let raw_demand = input.demand_torque;
        let demand = if raw_demand.is_nan() {
            self.state.last_demand
        } else {
            raw_demand.max_num(zero).min_num(t_max)
        };
        self.state.last_demand = demand;

        let fault = Self::first_fault(input);
        let deceleration = self.track_wheel(input.wheel_speed);
        // The family's own state, copied only for a law that has one (the
        // paper's laws have none: `LawState::Paper`), committed with the
        // rest of the law's proposal.
        let mut law = match self.law {
            LawState::Paper => None,
            law => Some(law),
        };
        let (law_reference, law_reference_rate) = self.seek(input, law.as_mut());
        let reference = self.limited_reference(input, law_reference, law_reference_rate);
        let s = reference.sliding_variable;
        let phi = self.disturbance_estimate(input);
        let cut_out = self.is_cut_out(input);

        // The fail-safe re-arms when the brake demand is removed.
        if self.state.failsafe && demand <= zero {
            self.state.failsafe = false;
            self.state.switching_term = zero;
            self.state.rule_state = RuleState::Apply;
            if let LawState::RuleFull(r) = &mut self.law {
                r.phase = RulePhase::Apply;
                r.vent_locked = false;
            }
        }

        let mut d = Diagnostics {
            sliding_variable: s,
            reference: reference.value,
            reference_limited: reference.limited,
            cut_out: self.config.kind != ControllerKind::None && cut_out,
            desired_rate: zero,
            switching_term: self.state.switching_term,
            disturbance_estimate: phi,
            controller_torque: demand,
            demand_torque: demand,
            commanded_torque: demand,
            limit: ActiveLimit::None,
            fallback: false,
            fallback_cause: None,
            failsafe: self.state.failsafe,
            release_time: zero,
            wheel_deceleration: deceleration,
            rule_state: None,
        };

        let mut fault = fault;
        let mut torque = if self.state.failsafe {
            demand
        } else {
            let proposal = if fault.is_none() {
                let p = self.propose(
                    input,
                    &reference,
                    law.as_mut(),
                    phi,
                    demand,
                    deceleration,
                    cut_out,
                );
                if p.torque.is_finite() && p.switching_term.is_finite() {
                    Some(p)
                } else {
                    fault = Some(FallbackCause::Overflow);
                    None
                }
            } else {
                None
            };
            match proposal {
                Some(p) => {
                    let (torque, limit) = if p.torque < zero {
                        (zero, ActiveLimit::Lower)
                    } else if p.torque > demand {
                        if demand >= t_max {
                            (t_max, ActiveLimit::Upper)
                        } else {
                            (demand, ActiveLimit::Demand)
                        }
                    } else {
                        (p.torque, ActiveLimit::None)
                    };
                    // Anti-windup: never move u_sw further into an active limit.
                    let old = self.state.switching_term;
                    let w = p.switching_term;
                    self.state.switching_term = match limit {
                        ActiveLimit::Upper | ActiveLimit::Demand if w > old => old,
                        ActiveLimit::Lower if w < old => old,
                        _ => w,
                    };
                    self.state.rule_state = p.rule_state;
                    if let Some(mut l) = law {
                        l.set_tracked(limit == ActiveLimit::None && !reference.limited && !cut_out);
                        self.law = l;
                    }
                    d.desired_rate = p.rate;
                    d.controller_torque = p.torque;
                    d.limit = limit;
                    torque
                }
                None => {
                    // Fallback: hold the last good torque (bounded by the
                    // demand) for the hold time, then give the demand.
                    let hold = self.state.fallback_periods < self.derived.fallback_periods;
                    let t = if hold {
                        self.state.last_good_torque.min_num(demand)
                    } else {
                        demand
                    };
                    d.controller_torque = t;
                    t
                }
            }
        };

        match fault {
            Some(cause) => {
                self.state.fallback_periods = self.state.fallback_periods.saturating_add(1);
                d.fallback = true;
                d.fallback_cause = Some(cause);
            }
            None => self.state.fallback_periods = 0,
        }

        // Fail-safe: count the periods with the brake released.
        if self.state.failsafe {
            self.state.release_periods = 0;
        } else {
            if torque < self.config.failsafe_release_fraction * demand {
                self.state.release_periods = self.state.release_periods.saturating_add(1);
            } else {
                self.state.release_periods = 0;
            }
            if self.state.release_periods > self.derived.failsafe_periods {
                self.state.failsafe = true;
                self.state.release_periods = 0;
                torque = demand;
                d.failsafe = true;
                d.limit = ActiveLimit::None;
            }
        }

        // Belt and braces: the torque is finite and in range by construction.
        if !(torque >= zero && torque <= demand) {
            torque = demand;
        }
        if fault.is_none() && !self.state.failsafe {
            self.state.last_good_torque = torque;
        }
        self.state.last_torque = torque;

        d.commanded_torque = torque;
        d.switching_term = self.state.switching_term;
        d.release_time = lit::<T>(f64::from(self.state.release_periods)) * self.config.period;
        if self.config.kind == ControllerKind::RuleBased {
            d.rule_state = Some(self.state.rule_state);
        }
        ControllerOutput {
            torque,
            diagnostics: d,
        }
    }
}

impl<T: Float> BrakeController<T> for Controller<T> {
    fn update(&mut self, input: &ControllerInput<T>) -> ControllerOutput<T> {
        Controller::update(self, input)
    }

    fn reset(&mut self) {
        Controller::reset(self);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::size_of;

    /// Every configuration of the paper's laws and the simple threshold law.
    fn paper_configs() -> impl Iterator<Item = ControllerConfig<f64>> {
        [
            ControllerKind::None,
            ControllerKind::Smc,
            ControllerKind::SuperTwisting,
            ControllerKind::RuleBased,
        ]
        .into_iter()
        .flat_map(|kind| {
            [Discretisation::Explicit, Discretisation::Implicit]
                .map(|d| ControllerConfig::with_kind(kind, d))
        })
    }

    /// The paper's per-period state and output do not depend on the
    /// families: `State` (what the paper's laws read and write each period),
    /// a law's `Proposal` and the `Diagnostics` copied out each period have
    /// the sizes they had before the families (main 04c13f8, field for
    /// field: 5 floats, an `Option` of one, 3 `u32`, a rule state and a
    /// bool: 44 bytes in f32, 72 in f64; the proposal 3 floats and a rule state; the diagnostics 10
    /// floats and 7 one-byte fields), and the paper's laws carry no family
    /// state (`LawState::Paper`), before and after running.
    #[test]
    fn the_paper_laws_pay_nothing_for_the_families() {
        assert_eq!(size_of::<State<f32>>(), 44);
        assert_eq!(size_of::<State<f64>>(), 72);
        assert_eq!(size_of::<Proposal<f32>>(), 16);
        assert_eq!(size_of::<Proposal<f64>>(), 32);
        assert_eq!(size_of::<Diagnostics<f32>>(), 48);
        assert_eq!(size_of::<Diagnostics<f64>>(), 88);
        for config in paper_configs() {
            let mut c = Controller::new(config).expect("valid");
            assert_eq!(c.law, LawState::Paper, "{:?}", config.kind);
            for k in 0..50 {
                let x = f64::from(k);
                let _ = c.update(&ControllerInput {
                    slip_velocity: 0.1 * x,
                    reference: 1.2,
                    adhesion_force: 15_000.0,
                    demand_torque: 15_000.0,
                    vehicle_speed: 20.0,
                    wheel_speed: (20.0 - 0.1 * x) / 0.5,
                    ..Default::default()
                });
                assert_eq!(c.law, LawState::Paper);
                assert_eq!(c.law_diagnostics(), LawDiagnostics::Paper);
            }
        }
    }

    /// Each family keeps its own variant, and only that one, through
    /// updates and a reset.
    #[test]
    fn each_family_keeps_only_its_own_state() {
        let mut full =
            ControllerConfig::<f64>::with_kind(ControllerKind::RuleBased, Discretisation::Implicit);
        full.rule_based.phases = RulePhases::Full;
        let cases = [
            (full, "rule-full"),
            (
                ControllerConfig::with_kind(
                    ControllerKind::DisturbanceObserver,
                    Discretisation::Implicit,
                ),
                "observer",
            ),
            (
                ControllerConfig::with_kind(
                    ControllerKind::PerturbationEs,
                    Discretisation::Explicit,
                ),
                "perturbation",
            ),
            (
                ControllerConfig::with_kind(
                    ControllerKind::SlidingModeEs,
                    Discretisation::Implicit,
                ),
                "sliding",
            ),
        ];
        let variant = |l: &LawState<f64>| match l {
            LawState::Paper => "paper",
            LawState::RuleFull(_) => "rule-full",
            LawState::Observer(_) => "observer",
            LawState::PerturbationEs(_) => "perturbation",
            LawState::SlidingModeEs(_) => "sliding",
        };
        for (config, name) in cases {
            let mut c = Controller::new(config).expect("valid");
            let initial = c.law;
            assert_eq!(variant(&c.law), name);
            for k in 0..200 {
                let x = f64::from(k % 40);
                let _ = c.update(&ControllerInput {
                    slip_velocity: 0.05 * x,
                    reference: 1.2,
                    adhesion_force: 15_000.0 + 100.0 * x,
                    demand_torque: 15_000.0,
                    vehicle_speed: 20.0,
                    wheel_speed: (20.0 - 0.05 * x) / 0.5,
                    ..Default::default()
                });
                assert_eq!(variant(&c.law), name);
            }
            assert_ne!(c.law, initial, "{name}: its state moved");
            c.reset();
            assert_eq!(c.law, initial, "{name}: reset");
        }
    }
}

//! The controller: a law (none, SMC, STSMC, rule-based) inside the
//! supervisor every law shares (demand, saturation, anti-windup, fallback,
//! fail-safe).

use num_traits::Float;

use crate::config::{RulePhases, lit};
use crate::families::{
    GRAVITY, Observer, PerturbationDerived, PerturbationEs, Readhesion, SlidingModeEs,
};
use crate::law::{smc_explicit, smc_implicit, super_twisting_explicit, super_twisting_implicit};
use crate::minmax::MinMax;
use crate::{
    ActiveLimit, ConfigError, ControllerConfig, ControllerInput, ControllerKind, ControllerOutput,
    Diagnostics, Discretisation, FallbackCause, RulePhase, RuleState,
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

/// Whole periods in `time` (rounded), `u32::MAX` for ∞ or beyond.
fn periods<T: Float>(time: T, period: T) -> u32 {
    let n = (time / period).round();
    if !n.is_finite() {
        return u32::MAX;
    }
    n.to_u32().unwrap_or(u32::MAX)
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
    /// The other families' state.
    families: Families<T>,
    /// Whether the last period tracked the slip reference (no torque
    /// limit, no low-speed limit, above the cut-out): the seekers adapt
    /// only then.
    tracked: bool,
}

/// The state of the laws of [`crate::families`] and of the full threshold
/// phases, committed together with the rest of a law's proposal.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Families<T> {
    rule_phase: RulePhase,
    /// Periods into the current pulse (fill, then hold).
    pulse_count: u32,
    /// Consecutive periods of venting.
    release_count: u32,
    /// The venting timer expired: no venting until the slip recovers.
    vent_locked: bool,
    observer: Observer<T>,
    observer_force: T,
    readhesion: Readhesion<T>,
    perturbation: PerturbationEs<T>,
    sliding: SlidingModeEs<T>,
}

impl<T: Float> Families<T> {
    fn new(config: &ControllerConfig<T>) -> Self {
        Self {
            rule_phase: RulePhase::Apply,
            pulse_count: 0,
            release_count: 0,
            vent_locked: false,
            observer: Observer::new(),
            observer_force: T::zero(),
            readhesion: Readhesion::new(),
            perturbation: PerturbationEs::new(&config.perturbation_es),
            sliding: SlidingModeEs::new(&config.sliding_mode_es),
        }
    }
}

impl<T: Float> State<T> {
    fn new(config: &ControllerConfig<T>) -> Self {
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
            families: Families::new(config),
            tracked: false,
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
    config: ControllerConfig<T>,
    derived: Derived<T>,
    state: State<T>,
}

impl<T: Float> Controller<T> {
    /// Validates `config` and builds the controller, in its reset state.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid parameter
    /// ([`ControllerConfig::validate`]).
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
            inv_weight: T::one() / (p.mass * lit::<T>(GRAVITY)),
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
            state: State::new(&config),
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

    /// Forgets all state, as after [`Controller::new`].
    pub fn reset(&mut self) {
        self.state = State::new(&self.config);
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
    fn rule_full(
        &self,
        input: &ControllerInput<T>,
        deceleration: T,
        cut_out: bool,
        demand: T,
        f: &mut Families<T>,
    ) -> T {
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
            match f.rule_phase {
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
                let count = if f.rule_phase == RulePhase::Pulse {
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
        f.rule_phase = next;
        torque
    }

    /// The extremum seekers' next state and the slip reference [m/s] and
    /// rate [m/s²] they ask to track this period; the input's reference for
    /// the other laws.
    fn seek(
        &self,
        input: &ControllerInput<T>,
        cut_out: bool,
        families: Option<&mut Families<T>>,
    ) -> (T, T) {
        let c = &self.config;
        let Some(f) = families else {
            return (input.reference, input.reference_rate);
        };
        let objective = input.adhesion_force * self.derived.inv_weight;
        let adapt = self.state.tracked && !cut_out;
        match c.kind {
            ControllerKind::PerturbationEs => {
                let (next, reference, rate) = f.perturbation.step(
                    &c.perturbation_es,
                    &self.derived.perturbation,
                    objective,
                    adapt,
                    c.period,
                );
                f.perturbation = next;
                (reference, rate)
            }
            ControllerKind::SlidingModeEs => {
                f.sliding = f
                    .sliding
                    .step(&c.sliding_mode_es, objective, adapt, c.period);
                (f.sliding.reference, T::zero())
            }
            _ => (input.reference, input.reference_rate),
        }
    }

    /// Whether the configured law keeps state in [`Families`] (the others
    /// neither read nor copy it: the paper's law pays nothing for them).
    fn uses_families(&self) -> bool {
        match self.config.kind {
            ControllerKind::PerturbationEs
            | ControllerKind::SlidingModeEs
            | ControllerKind::DisturbanceObserver => true,
            ControllerKind::RuleBased => self.config.rule_based.phases == RulePhases::Full,
            _ => false,
        }
    }

    /// The configured law's proposal.
    fn propose(
        &self,
        input: &ControllerInput<T>,
        reference: &LimitedReference<T>,
        families: Option<&mut Families<T>>,
        phi: T,
        demand: T,
        cut_out: bool,
    ) -> Proposal<T> {
        // The filtered wheel deceleration of this period ([`Self::track_wheel`]).
        let deceleration = self.state.wheel_deceleration;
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
                let Some(f) = families else {
                    return keep;
                };
                let torque = self.rule_full(input, deceleration, cut_out, demand, f);
                Proposal {
                    torque,
                    rule_state: f.rule_phase.action(),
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
                let Some(f) = families else {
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
                f.observer_force = force;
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
        let cut_out = self.is_cut_out(input);
        // The other families' state, copied only for a law that keeps it,
        // committed with the rest of the law's proposal.
        // (Not `then_some`: its argument, the copy, would be made every
        // period.)
        let mut families = if self.uses_families() {
            Some(self.state.families)
        } else {
            None
        };
        let (law_reference, law_reference_rate) = self.seek(input, cut_out, families.as_mut());
        let reference = self.limited_reference(input, law_reference, law_reference_rate);
        let s = reference.sliding_variable;
        let phi = self.disturbance_estimate(input);

        // The fail-safe re-arms when the brake demand is removed.
        if self.state.failsafe && demand <= zero {
            self.state.failsafe = false;
            self.state.switching_term = zero;
            self.state.rule_state = RuleState::Apply;
            self.state.families.rule_phase = RulePhase::Apply;
            self.state.families.vent_locked = false;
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
            rule_phase: None,
            observer_force: zero,
            observer_limiting: false,
            seeking_centre: zero,
        };

        let mut fault = fault;
        let mut torque = if self.state.failsafe {
            demand
        } else {
            let proposal = if fault.is_none() {
                let p = self.propose(input, &reference, families.as_mut(), phi, demand, cut_out);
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
                    if let Some(f) = families {
                        self.state.families = f;
                    }
                    self.state.tracked =
                        limit == ActiveLimit::None && !reference.limited && !cut_out;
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
        let f = &self.state.families;
        match self.config.kind {
            ControllerKind::RuleBased => {
                d.rule_state = Some(self.state.rule_state);
                if self.config.rule_based.phases == RulePhases::Full {
                    d.rule_phase = Some(f.rule_phase);
                }
            }
            ControllerKind::DisturbanceObserver => {
                d.observer_force = f.observer_force;
                d.observer_limiting = f.readhesion.limiting;
            }
            ControllerKind::PerturbationEs => d.seeking_centre = f.perturbation.centre,
            ControllerKind::SlidingModeEs => d.seeking_centre = f.sliding.reference,
            _ => {}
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

//! The anti-slip unit of one axle: the paper's Figure 4 composed once.

use antislip_adhesion::{AdhesionCurve, DoubleExponential, Peak};
use antislip_controller::{Controller, ControllerInput, ReferenceShaper};
use antislip_estimator::{
    EstimatorOutput, Health, Measurement, MeasurementInput, MeasurementSide, OnlineEstimator,
    PeriodMean,
};

use crate::config::Derived;
use crate::front_end::FrontEnd;
use crate::{
    ConfigError, EstimationStep, NoOracle, Oracle, Sample, Scalar, UnitConfig, UnitHealth,
    UnitInput, UnitOutput,
};

/// One axle's anti-slip control (model §4–§6; the paper's Figure 4):
/// measurement → RLS → optimum search → reference shaper → controller →
/// supervisor, updated once per control period h.
///
/// Each call of [`update`](Self::update) is one control period. In order:
///
/// 1. the wheel speed ω: the tacho's ω̃, or, with the measurement front end
///    enabled (`front_end`), its observer's estimate ω̂ (model §13; see
///    [`FrontEndConfig`](crate::FrontEndConfig)), which the slip and the
///    controller read in place of ω̃ (the adhesion measurement keeps ω̃);
///    then the measured slip v_s = v − r̂·ω (r̂ = `controller.plant.radius_m`);
/// 2. on an estimation period (the first call, then every N-th, N =
///    `estimator.period_s` / `controller.period_s`): the adhesion measurement
///    turns the inputs into a sample (v̂_s, μ̂) — wheel or body side, fed
///    the applied torque or else the previous period's command, and the raw
///    tacho ω̃: this period's reading, or, with
///    `estimator.measurement.average_over_period`, the mean of the N
///    readings since the last estimation period (this one included; the
///    first period's mean is its one reading), accumulated in every control
///    period ([`PeriodMean`], model §4); on the
///    ideal side the oracle's sample — and, if there is one, the estimator
///    runs on it (RLS, then the search of the updated curve). Its output is
///    the only thing the unit reads from it: β̂ (the curve) and v̂_s*;
/// 3. the reference shaper moves one period towards the latest optimum
///    (before any sample: the exact peak of β₀), or the oracle's true
///    optimum;
/// 4. the controller (law and supervisor) gets v_s, the shaped reference and
///    its rate, F̂_a = μ(v_s; β̂)·m·g (or the oracle's true μ times m·g), the
///    resistance, the demand, v and ω, and returns the torque command.
///
/// `update` is infallible and never allocates; its torque is finite, inside
/// [0, T_max] and never above the demand, whatever the input (NaN and
/// infinities included: the controller falls back and says so).
///
/// ```
/// use antislip_wsp::{AntiSlipUnit, UnitConfig, UnitInput};
///
/// let mut unit = AntiSlipUnit::new(UnitConfig::<f64>::default())?;
/// let out = unit.update(&UnitInput {
///     wheel_speed_rad_s: (20.0 - 1.5) / 0.5,
///     vehicle_speed_m_s: 20.0,
///     vehicle_speed_bound_m_s: None,
///     demand_torque_n_m: 15_000.0,
///     applied_torque_n_m: None,
///     resistance_force_n: 180.0,
/// });
/// assert!(out.torque_n_m >= 0.0 && out.torque_n_m <= 15_000.0);
/// assert!(out.estimation.is_estimation_period()); // the first period is one
/// # Ok::<(), antislip_wsp::ConfigError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct AntiSlipUnit<T: Scalar> {
    config: UnitConfig<T>,
    derived: Derived<T>,
    state: State<T>,
}

/// The mean of an estimation period's readings, when
/// `estimator.measurement.average_over_period` is on (and the side is not
/// ideal).
///
/// Then the unit's own phase counter wraps every period (its
/// `derived.estimation_every` is 1), so that every update takes the
/// estimation branch, and this counter counts the N control periods: the
/// update without the mean runs exactly the code it ran before the mean
/// existed (the firmware's closed-form instruction goal has no room for a
/// test per control period, firmware/README.md).
#[derive(Debug, Clone, PartialEq)]
struct Averaging<T> {
    enabled: bool,
    /// N: control periods per estimation period.
    every: u32,
    /// Control periods since the last estimation period (0: this one is).
    phase: u32,
    mean: PeriodMean<T>,
}

/// Where a control period lies in its estimation period.
enum Due<X> {
    /// Inside: its reading was added to the mean.
    No,
    /// At the end, an estimation period: what the period gives (the mean of
    /// its readings, or the sample of that mean), `None` if nothing.
    Yes(Option<X>),
}

impl<T: Scalar> Averaging<T> {
    fn new(config: &UnitConfig<T>, every: u32) -> Self {
        let m = &config.estimator.measurement;
        Self {
            enabled: m.average_over_period && m.side != MeasurementSide::Ideal,
            every,
            phase: 0,
            mean: PeriodMean::new(),
        }
    }

    /// Adds this control period's reading; on an estimation period (the
    /// first, then every N-th) returns the mean of the readings since the
    /// last one, this one included, and starts the next.
    fn push(&mut self, reading: &MeasurementInput<T>) -> Due<MeasurementInput<T>> {
        self.mean.add(reading);
        let due = self.phase == 0;
        self.phase += 1;
        if self.phase >= self.every {
            self.phase = 0;
        }
        if due {
            Due::Yes(self.mean.take())
        } else {
            Due::No
        }
    }
}

/// Everything that changes from period to period.
#[derive(Debug, Clone, PartialEq)]
struct State<T: Scalar> {
    /// Turns measured speeds and torques into samples (model §4).
    measurement: Measurement<T>,
    estimator: OnlineEstimator<T>,
    shaper: ReferenceShaper<T>,
    controller: Controller<T>,
    /// The estimated curve β̂ the feedforward reads.
    curve: DoubleExponential<T>,
    /// Its exact peak.
    peak: Peak<T>,
    /// The shaper's target from the estimator [m/s].
    optimum: T,
    /// The health of the estimator's latest output (the output itself is
    /// `estimator.output()`).
    health: Health,
    /// The period mean (model §4).
    averaging: Averaging<T>,
    /// Control periods since the last estimation period (0: this one is).
    phase: u32,
    /// The torque commanded last period [N·m].
    last_command: T,
    /// The adhesion force fed forward last period \[N\].
    last_force: T,
    /// The measurement front end's observer (used when enabled).
    front_end: FrontEnd<T>,
}

impl<T: Scalar> State<T> {
    /// `every`: N, control periods per estimation period.
    fn new(config: &UnitConfig<T>, every: u32) -> Result<Self, ConfigError> {
        let estimator = OnlineEstimator::new(config.estimator)?;
        let estimate = *estimator.output();
        let curve = DoubleExponential::from_array(estimate.parameters)
            .map_err(|e| ConfigError::Estimator(e.into()))?;
        let peak = curve.peak();
        Ok(Self {
            measurement: Measurement::new(config.estimator.measurement)?,
            estimator,
            shaper: ReferenceShaper::new(config.reference, peak.slip_velocity)
                .map_err(ConfigError::Reference)?,
            controller: Controller::new(config.controller).map_err(ConfigError::Controller)?,
            curve,
            peak,
            optimum: peak.slip_velocity,
            health: estimate.health,
            averaging: Averaging::new(config, every),
            phase: 0,
            last_command: T::ZERO,
            last_force: T::ZERO,
            front_end: FrontEnd::default(),
        })
    }

    /// Whether the next update is an estimation period.
    fn estimates_next(&self) -> bool {
        self.phase == 0
    }

    /// Whether the next update asks the oracle for the ideal sample: an
    /// estimation period with the ideal measurement side.
    fn asks_for_ideal_sample(&self) -> bool {
        self.estimates_next() && self.measurement.config().side == MeasurementSide::Ideal
    }

    /// This control period's reading for the adhesion measurement (of the
    /// raw tacho `wheel_speed`).
    #[inline(always)]
    fn reading(&self, input: &UnitInput<T>, wheel_speed: T) -> MeasurementInput<T> {
        MeasurementInput {
            vehicle_speed: input.vehicle_speed_m_s,
            wheel_speed,
            brake_torque: input.applied_torque_n_m.unwrap_or(self.last_command),
            resistance_force: input.resistance_force_n,
        }
    }

    /// Step 2 of an estimation period: measurement (of the raw tacho
    /// `wheel_speed`), then the estimator if there is a sample. With the
    /// period mean, every control period comes here (see [`Averaging`]) and
    /// [`measure_averaged`](Self::measure_averaged) measures.
    fn estimate(
        &mut self,
        input: &UnitInput<T>,
        wheel_speed: T,
        oracle: &mut impl Oracle<T>,
    ) -> EstimationStep<T> {
        let sample = if self.asks_for_ideal_sample() {
            oracle
                .ideal_sample()
                .and_then(|s| self.measurement.ideal(s.slip_velocity, s.mu))
        } else if self.averaging.enabled {
            match self.measure_averaged(input, wheel_speed) {
                Due::No => return EstimationStep::Skipped,
                Due::Yes(sample) => sample,
            }
        } else {
            self.measurement.update(&self.reading(input, wheel_speed))
        };
        match sample {
            Some(sample) => self.run_estimator(sample),
            None => EstimationStep::NoSample,
        }
    }

    /// The measurement with the period mean, in every control period: adds
    /// the reading; on an estimation period feeds the measurement the mean
    /// of the period's readings (this one included) and returns its sample
    /// (`None` while the filter settles, or if no reading was finite). Out
    /// of line: the unit's update without the mean must stay as it was for
    /// the firmware's instruction counts (firmware/README.md).
    #[cold]
    #[inline(never)]
    fn measure_averaged(&mut self, input: &UnitInput<T>, wheel_speed: T) -> Due<Sample<T>> {
        let reading = self.reading(input, wheel_speed);
        match self.averaging.push(&reading) {
            Due::No => Due::No,
            Due::Yes(mean) => Due::Yes(mean.and_then(|m| self.measurement.update(&m))),
        }
    }

    /// The estimator on a sample, and what the unit keeps of its output.
    fn run_estimator(&mut self, sample: Sample<T>) -> EstimationStep<T> {
        let output = self.estimator.update(sample);
        // β̂ is projected onto the physical set after every update, so this
        // always succeeds; otherwise the previous curve is kept.
        if let Ok(curve) = DoubleExponential::from_array(output.parameters) {
            self.curve = curve;
            self.peak = curve.peak();
        }
        self.optimum = output.optimal_slip;
        self.health = output.health;
        EstimationStep::Updated { sample, output }
    }
}

impl<T: Scalar> AntiSlipUnit<T> {
    /// Validates `config` ([`UnitConfig::validate`]) and builds every part,
    /// in the reset state.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid parameter by its key path.
    // Out of line: built once, it would otherwise be inlined into a caller's
    // update loop, whose control path the firmware counts (firmware/README.md).
    #[inline(never)]
    pub fn new(config: UnitConfig<T>) -> Result<Self, ConfigError> {
        let mut derived = config.derive()?;
        let state = State::new(&config, derived.estimation_every)?;
        if state.averaging.enabled {
            // Every update takes the estimation branch; `averaging` counts.
            derived.estimation_every = 1;
        }
        Ok(Self {
            config,
            derived,
            state,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &UnitConfig<T> {
        &self.config
    }

    /// N: control periods per estimation period.
    pub fn estimation_every(&self) -> u32 {
        if self.state.averaging.enabled {
            self.state.averaging.every
        } else {
            self.derived.estimation_every
        }
    }

    /// Whether the next update is an estimation period (the measurement,
    /// the RLS and the optimum search run in it; the car's brake control
    /// spreads such periods' units over threads): every
    /// [`estimation_every`](Self::estimation_every)-th update, the first
    /// after [`new`](Self::new) or [`reset`](Self::reset) included.
    pub fn estimates_next(&self) -> bool {
        self.state.estimates_next()
            && (!self.state.averaging.enabled || self.state.averaging.phase == 0)
    }

    /// The estimated adhesion curve β̂ the feedforward reads now.
    pub fn curve(&self) -> DoubleExponential<T> {
        self.state.curve
    }

    /// The estimator's latest output (before the first sample: the output
    /// of construction, β₀ and its search, `insufficient_excitation`).
    pub fn estimate(&self) -> &EstimatorOutput<T> {
        self.state.estimator.output()
    }

    /// Forgets all state (measurement filter, estimate, reference,
    /// controller, period count, last command), as after [`AntiSlipUnit::new`].
    pub fn reset(&mut self) {
        // The configuration was validated in `new`: this cannot fail.
        if let Ok(state) = State::new(&self.config, self.estimation_every()) {
            self.state = state;
        }
    }

    /// Runs one control period with what a brake controller has. See the
    /// type's documentation for the steps.
    pub fn update(&mut self, input: &UnitInput<T>) -> UnitOutput<T> {
        self.update_with(input, &mut NoOracle)
    }

    /// Runs one control period, asking `oracle` for what only a simulation
    /// knows (the ideal sample, the true optimum, the true curve); where it
    /// answers `None`, as [`update`](Self::update).
    pub fn update_with(
        &mut self,
        input: &UnitInput<T>,
        oracle: &mut impl Oracle<T>,
    ) -> UnitOutput<T> {
        let derived = &self.derived;
        let st = &mut self.state;
        let vehicle_speed = input.vehicle_speed_m_s;
        let wheel_speed = match &derived.front_end {
            Some(gains) => st.front_end.update(
                gains,
                input.wheel_speed_rad_s,
                st.last_force,
                input.applied_torque_n_m.unwrap_or(st.last_command),
            ),
            None => input.wheel_speed_rad_s,
        };
        let slip = vehicle_speed - derived.radius * wheel_speed;

        let estimation = if st.estimates_next() {
            st.estimate(input, input.wheel_speed_rad_s, oracle)
        } else {
            EstimationStep::Skipped
        };
        st.phase += 1;
        if st.phase >= derived.estimation_every {
            st.phase = 0;
        }

        let target = oracle.true_optimum().unwrap_or(st.optimum);
        // The controller tracks `reference` now and feeds forward the rate to
        // where the shaper takes it next.
        let (reference, reference_rate) = st.shaper.update(target);
        let mu = match oracle.true_mu(slip, vehicle_speed) {
            Some(mu) => mu,
            None => st.curve.mu(slip),
        };
        let adhesion_force = mu * derived.weight;
        let out = st.controller.update(&ControllerInput {
            slip_velocity: slip,
            reference,
            reference_rate,
            adhesion_force,
            resistance_force: input.resistance_force_n,
            demand_torque: input.demand_torque_n_m,
            vehicle_speed,
            vehicle_speed_bound: input.vehicle_speed_bound_m_s,
            wheel_speed,
        });
        st.last_command = out.torque;
        st.last_force = adhesion_force;
        let d = out.diagnostics;
        UnitOutput {
            torque_n_m: out.torque,
            wheel_speed_rad_s: wheel_speed,
            slip_velocity_m_s: slip,
            target_m_s: target,
            reference_m_s: reference,
            reference_rate_m_s2: reference_rate,
            adhesion_force_n: adhesion_force,
            optimum_m_s: st.optimum,
            parameters: st.curve.to_array(),
            peak: st.peak,
            estimation,
            controller: d,
            health: UnitHealth {
                estimator: st.health,
                fallback: d.fallback,
                failsafe: d.failsafe,
                cut_out: d.cut_out,
            },
        }
    }
}

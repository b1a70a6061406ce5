//! The car's brake control: one update per control period.

use antislip_reference_speed::{
    AxleFlags, ReferenceSpeed, ReferenceSpeedInput, ReferenceSpeedOutput,
};
use antislip_wsp::{AntiSlipUnit, NoOracle, Oracle, RuleState, Scalar, UnitInput, UnitOutput};
use num_traits::Float;

use crate::config::lit;

use crate::calibration::{Calibration, CalibrationInput};
use crate::{CarConfig, CarConfigError, CarHealth, CarInput, CarOutput, MAX_AXLES};

/// Runs the axles' units of one period. Two implementations exist: one
/// after the other ([`Sequential`], the embedded default) and, in the
/// simulator, at once on a thread pool. Each unit reads only its own input
/// and oracle, so both give the same bits.
pub trait UnitRunner {
    /// Calls `step(i, &mut a[i], &mut b[i])` exactly once for every `i` in
    /// `0..a.len()` (`b` is at least as long), in any order or at once.
    /// `heavy`: some unit runs its estimator this period (the periods
    /// worth spreading over threads).
    fn for_each<A: Send, B: Send>(
        &self,
        a: &mut [A],
        b: &mut [B],
        heavy: bool,
        step: &(dyn Fn(usize, &mut A, &mut B) + Sync),
    );
}

/// Runs the units one after the other, in axle order.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sequential;

impl UnitRunner for Sequential {
    fn for_each<A: Send, B: Send>(
        &self,
        a: &mut [A],
        b: &mut [B],
        _heavy: bool,
        step: &(dyn Fn(usize, &mut A, &mut B) + Sync),
    ) {
        for (i, (a, b)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
            step(i, a, b);
        }
    }
}

/// The axles (bit i for axle i, of the first `n`) whose flags in `out`
/// intersect `flag` (e.g. [`AxleFlags::FAILED`]: any failed rule).
pub fn axles_flagged<T>(out: &ReferenceSpeedOutput<T>, flag: AxleFlags, n: usize) -> u8 {
    out.axle_flags
        .iter()
        .take(n)
        .enumerate()
        .fold(
            0u8,
            |m, (i, f)| if f.intersects(flag) { m | 1 << i } else { m },
        )
}

/// Whether a unit's output holds its axle: the torque it commanded is
/// below the demand it used by more than max(1 N·m, 1 % of the demand)
/// (the law limits the torque: the wheel's slip is the law's choice), or
/// the rule-based law's valve action is not apply (hold or release). What
/// the brake control itself decided, never the plant's state.
pub fn unit_holds<T: Scalar>(out: &UnitOutput<T>) -> bool {
    let demand = out.controller.demand_torque;
    let limited = out.torque_n_m < demand - margin(demand);
    let rule_holds = out
        .controller
        .rule_state
        .is_some_and(|state| state != RuleState::Apply);
    !out.health.cut_out && (limited || rule_holds)
}

/// The axles (bit i for axle i, of the first `n`) held by their WSP, the
/// reference speed's [`ReferenceSpeedInput::held_axles`]: axle i is held
/// when its unit held it last period ([`unit_holds`]), or when its unit has
/// held it since its torque was last at the demand (bit i of `holding`)
/// and the torque measured on it this period (`applied`, where given) is
/// still below that demand by the same margin: behind valves the unit's
/// command is the law's wish, back at the demand while the valve still
/// holds the cylinder below it. Updates `holding`.
fn held_axles<T: Scalar>(axles: &[Axle<T>], applied: &[Option<T>], holding: &mut u8) -> u8 {
    let mut held = 0u8;
    for (i, (a, applied)) in axles.iter().zip(applied).enumerate() {
        let bit = 1u8 << i;
        if a.unit.is_none() {
            *holding &= !bit;
            continue;
        }
        let demand = a.output.controller.demand_torque;
        let below = applied
            .filter(|t| Float::is_finite(*t))
            .is_some_and(|t| t < demand - margin(demand));
        if unit_holds(&a.output) {
            *holding |= bit;
            held |= bit;
        } else if *holding & bit != 0 && below && !a.output.health.cut_out {
            held |= bit;
        } else {
            *holding &= !bit;
        }
    }
    held
}

/// max(1 N·m, 1 % of `demand`) [N·m]: how far below the demand a torque
/// counts as held back.
fn margin<T: Scalar>(demand: T) -> T {
    Float::max(lit(1.0), lit::<T>(0.01) * demand)
}

/// One axle's part of the car: its unit, what it got and gave this period.
#[derive(Debug, Clone, PartialEq)]
struct Axle<T: Scalar> {
    /// `None` only in the slots beyond `axle_count`.
    unit: Option<AntiSlipUnit<T>>,
    input: UnitInput<T>,
    output: UnitOutput<T>,
}

/// A car's wheel-slide protection (model §9–§10): the reference-speed
/// estimator, one [`AntiSlipUnit`] per axle, the tacho-fault fallback (an
/// axle whose tacho failed follows a healthy axle of its bogie) with the
/// recovery release of an axle whose frozen tacho hid a slide, and the
/// car's demand shared over the axles by the nominal model. It knows only
/// its [`CarConfig`] and its inputs. `no_std`, no allocation; one
/// [`update`](Self::update) per control period.
///
/// ```
/// use antislip_car::{AxleNominal, BrakeDemand, CarConfig, CarInput, CarUnit, RunningResistance};
/// use antislip_wsp::UnitConfig;
///
/// // A two-axle car of 16 t given its speed, braking at 1 m/s².
/// let config = CarConfig::<f64, 2>::uniform(
///     2, 16_000.0, 9.81, RunningResistance::osrd_commuter_share(16_000.0),
///     AxleNominal::default(), UnitConfig::default(),
/// );
/// let mut car = CarUnit::new(config)?;
/// let mut input = CarInput::<f64, 2> {
///     wheel_speeds_rad_s: [40.0, 40.0], // 20 m/s on 0.5 m wheels: rolling
///     vehicle_speed_m_s: Some(20.0),
///     demand: BrakeDemand::Deceleration(1.0),
///     ..Default::default()
/// };
/// for k in 0..20 {
///     input.time_s = f64::from(k) * 1e-3;
///     let out = car.update(&input);
///     for t in out.torque_commands_n_m {
///         assert!(t.is_finite() && t >= 0.0 && t <= 17_000.0);
///     }
/// }
/// # Ok::<(), antislip_car::CarConfigError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CarUnit<T: Scalar, const N: usize = MAX_AXLES> {
    config: CarConfig<T, N>,
    axles: [Axle<T>; N],
    speed: Option<ReferenceSpeed<T>>,
    /// The axles whose tacho the estimator has found frozen so far (bit i).
    frozen_seen: u8,
    /// Until when \[s\] each axle is released to recover from a slide its
    /// frozen tacho hid.
    released_until: [Option<T>; N],
    /// The wheel-diameter ratios k_i.
    calibration: Calibration<T, N>,
    /// Bit i: axle i's unit has held it since its torque was last at the
    /// demand (see [`held_axles`]).
    holding: u8,
}

impl<T: Scalar, const N: usize> CarUnit<T, N> {
    /// Validates `config` and builds every part, in the reset state.
    ///
    /// # Errors
    /// [`CarConfigError`] naming the first invalid parameter.
    pub fn new(config: CarConfig<T, N>) -> Result<Self, CarConfigError> {
        config.validate()?;
        let speed = config
            .reference_speed
            .map(ReferenceSpeed::new)
            .transpose()
            .map_err(CarConfigError::ReferenceSpeed)?;
        let mut axles: [Axle<T>; N] = core::array::from_fn(|_| Axle {
            unit: None,
            input: UnitInput::default(),
            output: UnitOutput::default(),
        });
        for (i, axle) in axles.iter_mut().enumerate().take(config.axle_count) {
            let unit = AntiSlipUnit::new(config.units[i])
                .map_err(|error| CarConfigError::Unit { axle: i, error })?;
            axle.unit = Some(unit);
        }
        Ok(Self {
            config,
            axles,
            speed,
            frozen_seen: 0,
            released_until: [None; N],
            calibration: Calibration::new(),
            holding: 0,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &CarConfig<T, N> {
        &self.config
    }

    /// Axle `i`'s unit (`None` beyond the axle count).
    pub fn unit(&self, i: usize) -> Option<&AntiSlipUnit<T>> {
        self.axles.get(i).and_then(|a| a.unit.as_ref())
    }

    /// Forgets all state, as after [`CarUnit::new`].
    pub fn reset(&mut self) {
        for axle in &mut self.axles {
            if let Some(unit) = &mut axle.unit {
                unit.reset();
            }
            axle.input = UnitInput::default();
            axle.output = UnitOutput::default();
        }
        if let Some(speed) = &mut self.speed {
            speed.reset();
        }
        self.frozen_seen = 0;
        self.released_until = [None; N];
        self.calibration = Calibration::new();
        self.holding = 0;
    }

    /// Runs one control period with what the car's brake control has.
    pub fn update(&mut self, input: &CarInput<T, N>) -> CarOutput<T, N>
    where
        T: Send,
    {
        let mut oracles = [NoOracle; N];
        self.update_with(input, &mut oracles, &Sequential)
    }

    /// Runs one control period, axle i's unit asking `oracles[i]` for what
    /// only a simulation knows (see [`Oracle`]), the units run by `runner`.
    ///
    /// In order: the reference speed from the axle speeds r̂_i·ω̃_i, the
    /// accelerometer and the ground speed (or the given speed); each axle's
    /// demand torque and resistance share from the nominal model; the
    /// units; then the tacho-fault fallback: an axle whose tacho the
    /// estimator found faulty takes the command of the first healthy axle
    /// of its bogie — or that axle's measured applied torque
    /// ([`CarInput::applied_torques_n_m`]) when it is given — scaled by
    /// the load shares w_i/w_k — after a release of
    /// t_rec = J_i·v̂/(r̂_i²·A·μ̂*·N_i) when its tacho was just found frozen
    /// at a reading that showed its unit less slip than its reference (the
    /// held reading hid a slide: the time the rail's sliding floor A·μ̂*·N_i
    /// takes to spin a locked wheel up to v̂/r̂_i, μ̂* the partner unit's
    /// estimated peak, N_i = w_i·M·g, A = `recovery_floor_ratio`).
    ///
    /// # Panics
    /// Never for `oracles.len() ≥ axle_count`; with fewer, the missing
    /// axles' units are not run (debug builds stop).
    pub fn update_with<O: Oracle<T> + Send>(
        &mut self,
        input: &CarInput<T, N>,
        oracles: &mut [O],
        runner: &impl UnitRunner,
    ) -> CarOutput<T, N>
    where
        T: Send,
    {
        let n = self.config.axle_count;
        debug_assert!(oracles.len() >= n, "one oracle per axle");
        let cfg = &self.config;
        let t = input.time_s;
        // The tachos as the car reads them: k_i·ω̃_i (the calibration's
        // ratios of the last period; ω̃_i itself when it is off).
        let calibrating = cfg.diameter_calibration.enabled;
        let mut wheel_speeds = input.wheel_speeds_rad_s;
        if calibrating {
            for (w, k) in wheel_speeds
                .iter_mut()
                .zip(self.calibration.ratios())
                .take(n)
            {
                *w *= *k;
            }
        }

        // The vehicle speed the units are given.
        let (speed, bound, reference_speed, failed, frozen) = match &mut self.speed {
            Some(estimator) => {
                let mut speed_input = ReferenceSpeedInput::<T> {
                    acceleration_m_s2: input.acceleration_m_s2,
                    ground_speed_m_s: input.ground_speed_m_s,
                    gradient: input.gradient,
                    held_axles: held_axles(
                        &self.axles[..n],
                        &input.applied_torques_n_m[..n],
                        &mut self.holding,
                    ),
                    ..ReferenceSpeedInput::default()
                };
                let slots = speed_input.axle_speeds_m_s.iter_mut();
                for (slot, (a, w)) in slots.zip(cfg.axles.iter().zip(&wheel_speeds)).take(n) {
                    *slot = a.radius_m * *w;
                }
                let out = estimator.update(&speed_input);
                let mask = |flag: AxleFlags| {
                    out.axle_flags
                        .iter()
                        .take(n)
                        .enumerate()
                        .fold(
                            0u8,
                            |m, (i, f)| {
                                if f.intersects(flag) { m | 1 << i } else { m }
                            },
                        )
                };
                (
                    out.speed_m_s,
                    Some(out.speed_upper_bound_m_s),
                    Some(out),
                    mask(AxleFlags::FAILED),
                    mask(AxleFlags::TACHO_FROZEN),
                )
            }
            None => (
                input.vehicle_speed_m_s.unwrap_or_else(T::nan),
                None,
                None,
                0,
                0,
            ),
        };

        // Each unit's input, from the nominal model.
        let resistance = cfg.resistance.force(speed) + input.curve_resistance_n;
        let mut demands = [T::zero(); N];
        let mut heavy = false;
        for (i, (axle, slot)) in self.axles.iter_mut().zip(&mut demands).enumerate().take(n) {
            let demand = cfg.demand_torque(i, input.demand, speed, input.curve_resistance_n);
            *slot = demand;
            axle.input = UnitInput {
                wheel_speed_rad_s: wheel_speeds[i],
                vehicle_speed_m_s: speed,
                vehicle_speed_bound_m_s: bound,
                demand_torque_n_m: demand,
                applied_torque_n_m: input.applied_torques_n_m[i],
                resistance_force_n: cfg.axles[i].load_share * resistance,
            };
            heavy |= axle.unit.as_ref().is_some_and(AntiSlipUnit::estimates_next);
        }

        // The units.
        runner.for_each(
            &mut self.axles[..n],
            &mut oracles[..n],
            heavy,
            &|_, axle: &mut Axle<T>, oracle: &mut O| {
                if let Some(unit) = &mut axle.unit {
                    axle.output = unit.update_with(&axle.input, oracle);
                }
            },
        );

        // The tacho-fault fallback and the recovery release.
        let mut commands = [T::zero(); N];
        let mut follows = [None; N];
        let mut released = 0u8;
        for (command, axle) in commands.iter_mut().zip(&self.axles).take(n) {
            *command = axle.output.torque_n_m;
        }
        for i in 0..n {
            let Some(k) = self.partner(i, failed) else {
                continue;
            };
            follows[i] = u8::try_from(k).ok();
            let out = &self.axles[i].output;
            let newly_frozen = frozen & !self.frozen_seen & (1 << i) != 0;
            let hid_a_slide = out.slip_velocity_m_s < out.controller.reference;
            if newly_frozen && hid_a_slide {
                self.released_until[i] = self
                    .recovery_release(i, speed, self.axles[k].output.peak.mu)
                    .map(|duration| t + duration);
            }
            let a = &self.config.axles;
            commands[i] = match self.released_until[i] {
                Some(until) if t < until => {
                    released |= 1 << i;
                    T::zero()
                }
                _ => {
                    // The torque the partner's wheel holds where that is
                    // measured, else its command: behind valves the
                    // command is the law's wish (an on/off sliding-mode
                    // command sits at the demand while the valve holds far
                    // below it), the applied torque what the partner's
                    // rail carries.
                    let partner = match input.applied_torques_n_m[k] {
                        Some(applied) if Float::is_finite(applied) => applied,
                        _ => commands[k],
                    };
                    partner * a[i].load_share / a[k].load_share
                }
            };
        }
        self.frozen_seen |= frozen;

        // The diameter calibration learns from this period's readings.
        let learnt = if calibrating {
            let cfg = &self.config;
            let radii: [T; N] = core::array::from_fn(|i| cfg.axles[i].radius_m);
            let force = (0..n).fold(T::zero(), |f, i| f + demands[i] / radii[i]);
            let wsp_active = (0..n).any(|i| {
                let demand = demands[i];
                self.axles[i].output.torque_n_m
                    < demand - Float::max(lit(1.0), lit::<T>(0.01) * demand)
            });
            self.calibration.update(
                &cfg.diameter_calibration,
                &CalibrationInput {
                    n,
                    period: cfg.period_s(),
                    wheel_speeds: &input.wheel_speeds_rad_s,
                    radii: &radii,
                    failed,
                    ground_speed: input.ground_speed_m_s,
                    demanded_deceleration: force / cfg.mass_kg,
                    wsp_active,
                },
            )
        } else {
            0
        };

        let mut health = CarHealth {
            tacho_faults: failed,
            frozen_tachos: frozen,
            released,
            calibrating: learnt,
            speed: reference_speed.map_or(0, |o| o.health.bits()),
            ..CarHealth::default()
        };
        for (i, axle) in self.axles.iter().enumerate().take(n) {
            let h = axle.output.health;
            health.fallback |= u8::from(h.fallback) << i;
            health.failsafe |= u8::from(h.failsafe) << i;
            health.cut_out |= u8::from(h.cut_out) << i;
        }
        CarOutput {
            torque_commands_n_m: commands,
            demand_torques_n_m: demands,
            speed_m_s: speed,
            speed_bound_m_s: bound,
            reference_speed,
            follows,
            radius_ratios: *self.calibration.ratios(),
            unit_inputs: core::array::from_fn(|i| self.axles[i].input),
            units: core::array::from_fn(|i| self.axles[i].output),
            health,
        }
    }

    /// The axle whose command axle `i` follows: once its tacho is found
    /// faulty (bit i of `failed`), the first healthy axle of its bogie.
    fn partner(&self, i: usize, failed: u8) -> Option<usize> {
        if failed & (1 << i) == 0 {
            return None;
        }
        let axles = self.config.axles();
        (0..axles.len())
            .find(|&k| k != i && failed & (1 << k) == 0 && axles[k].bogie == axles[i].bogie)
    }

    /// t_rec \[s\] of axle `i` at the speed estimate `speed` \[m/s\] and the
    /// partner's estimated peak `peak` \[–\] (see
    /// [`update_with`](Self::update_with)); `None` without a usable floor.
    fn recovery_release(&self, i: usize, speed: T, peak: T) -> Option<T> {
        let cfg = &self.config;
        let a = &cfg.axles[i];
        let r = a.radius_m;
        let weight = cfg.mass_kg * cfg.gravity_m_s2;
        let floor = cfg.recovery_floor_ratio * peak * weight * a.load_share;
        (floor > T::zero() && Float::is_finite(floor) && speed > T::zero())
            .then(|| a.inertia_kg_m2 * speed / (r * r * floor))
    }
}

//! The estimator: validated configuration, values derived from it, and the
//! state `update` changes, apart.

use num_traits::Float;

use crate::config::{MAX_AXLES, lit, periods};
use crate::error::{ConfigError, finite};
use crate::io::{AxleFlags, Health, ReferenceSpeedInput, ReferenceSpeedOutput};
use crate::sqrt_cov::SqrtCov;
use crate::tacho::{TachoLimits, TachoMonitor};
use crate::{EstimatorKind, ReferenceSpeedConfig};

/// Values derived once from the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Derived<T> {
    tacho: TachoLimits<T>,
    /// d_max·h [m/s].
    fall_step: T,
    /// a_max·h [m/s].
    rise_step: T,
    /// d_min·h [m/s]: the Kalman fallback ramp's least step.
    least_fall_step: T,
    /// h·σ_a [m/s]: the accelerometer's noise on v per period.
    accel_step_sd: T,
    /// √(q_u·h) [m/s]: the unmodelled acceleration's noise on v per period.
    unmodelled_step_sd: T,
    /// σ_b·√h [m/s²]: the bias walk per period.
    bias_step_sd: T,
    /// σ_y² [m²/s²].
    axle_variance: T,
    /// σ_g² [m²/s²].
    ground_variance: T,
    /// The accelerometer is stuck after this many equal readings.
    accel_frozen_periods: u32,
    /// h/(T_offset + h) [–]: the step of each axle's mean innovation.
    offset_alpha: T,
    /// Standstill evidence must hold this many periods.
    standstill_periods: u32,
    /// σ_θg² [m³/s⁴ per m, i.e. (m/s²)²/m]: the grade's walk.
    grade_walk_variance_per_m: T,
    /// h/(T_still/4 + h) [–]: the step of the low-passed deceleration.
    standstill_alpha: T,
    /// τ_c/h [–]: the periods over which the creep is correlated.
    creep_periods: T,

    /// g [m/s²].
    gravity: T,
}

/// Everything that changes from period to period.
#[derive(Debug, Clone, Copy, PartialEq)]
struct State<T> {
    /// Something has been measured since construction or reset.
    initialised: bool,
    /// v̂ [m/s].
    speed: T,
    /// b̂ [m/s²] (Kalman).
    bias: T,
    /// √P of (v, b) (Kalman).
    cov: SqrtCov<T>,
    tacho: TachoMonitor<T>,
    /// The last finite accelerometer reading [m/s²].
    last_accel: Option<T>,
    /// How many consecutive periods it equalled the previous one.
    accel_same_periods: u32,

    /// Each axle's slide-detector statistic g \[σ\] (Kalman).
    cusum: [T; MAX_AXLES],
    /// Each axle's mean innovation ν̄ [m/s] (Kalman).
    offset: [T; MAX_AXLES],
    /// Bit i: axle i was taken as sliding last period (Kalman). A sliding
    /// axle re-enters only through the absolute and relative gates, not
    /// the σ gate, which widens while the filter dead-reckons.
    sliding: u8,
    /// The last period fell back to the ramp (Kalman).
    ramping: bool,
    /// The deceleration −(a_m − b̂ − g·sin θ) [m/s²] of the last period with
    /// a usable accelerometer reading and a plausible bias (Kalman): the
    /// fallback ramp's rate, times ρ.
    trusted_deceleration: Option<T>,
    /// Consecutive periods of standstill evidence (Kalman).
    standstill_periods: u32,
    /// C [m²/s²]: the variance of the creep v̂ carries (Kalman).
    creep_variance: T,
    /// The low-passed deceleration a_m − b̂ − g·sin θ [m/s²] (Kalman).
    mean_deceleration: Option<T>,
}

impl<T: Float> State<T> {
    fn new(cov: SqrtCov<T>) -> Self {
        Self {
            initialised: false,
            speed: T::zero(),
            bias: T::zero(),
            cov,
            tacho: TachoMonitor::new(),
            last_accel: None,
            accel_same_periods: 0,

            cusum: [T::zero(); MAX_AXLES],
            offset: [T::zero(); MAX_AXLES],
            sliding: 0,
            ramping: false,
            trusted_deceleration: None,
            standstill_periods: 0,
            creep_variance: T::zero(),
            mean_deceleration: None,
        }
    }
}

/// What both estimators start a period from: the readings checked.
struct Checked<T> {
    /// The readings that are finite and in [0, max speed] [m/s].
    readings: [Option<T>; MAX_AXLES],
    /// Those of them whose tacho has not failed [m/s].
    usable: [Option<T>; MAX_AXLES],
    /// The fastest usable reading [m/s].
    fastest: Option<T>,
    /// A usable ground speed [m/s].
    ground: Option<T>,
    /// sin θ [–] of a usable gradient.
    sin_gradient: Option<T>,
    /// A usable accelerometer reading [m/s²] (Kalman).
    accel: Option<T>,
    /// Bit i: axle i is held by its WSP (of the first `axle_count`).
    held: u8,
}

/// Bit i set for every axle i < n.
fn axle_mask(n: usize) -> u8 {
    u8::try_from((1_u16 << n.min(8)) - 1).unwrap_or(u8::MAX)
}

/// A reference-speed estimator (model §10): called once per period h with
/// the axle speeds and, optionally, an accelerometer, a ground-speed sensor
/// and the gradient; returns v̂, its variance, an upper bound v̄ of v and the diagnostics.
///
/// `update` is infallible and never allocates; every number it returns is
/// finite and v̂ lies in [0, `max_speed_m_s`], whatever the input.
///
/// Each period:
/// 1. readings that are not finite, negative or above `max_speed_m_s` are
///    no readings; the tacho rules ([`crate::TachoCheckConfig`]) flag failed
///    tachos, which are left out;
/// 2. [`EstimatorKind::FastestAxle`]:
///    v̂_k = min(max(max_i y_i, v̂_(k−1) − d_max·h), v̂_(k−1) + a_max·h)
///    over the usable axles, at least 0;
/// 3. [`EstimatorKind::Kalman`]: predict with the accelerometer
///    (v⁻ = v + h·(a_m − b − g·sin θ)) or, without a usable reading, hold v
///    with the unmodelled-acceleration noise; gate every usable axle
///    against v⁻ (one-sided: slower by more than the sliding gate is
///    sliding, faster by more than the fast gate is implausible), and leave
///    out an axle whose slide detector (a CUSUM on its normalised
///    innovation) has fired; update with the axles that pass (their noise
///    grows with the braking effort, the creep: `kalman.creep_per_acceleration_s`),
///    then with the ground speed; an axle once found sliding rejoins only
///    within the rejoin gate, which shrinks with v̂, so locked wheels never
///    pull v̂ to 0 while the car moves; an axle its WSP holds
///    ([`ReferenceSpeedInput::held_axles`]) is only a lower bound: left out
///    unless y_i − `gate_sigma`·σ_y lies above v⁻, then an update towards
///    that bound with σ_y² alone, and it rejoins like a sliding axle once
///    released; at standstill, shown by every axle
///    near 0 and no deceleration for `kalman.standstill_time_s`, every
///    axle is taken as it reads; with neither, dead-reckon on the prediction, or,
///    without a usable accelerometer, fall at ρ times the deceleration
///    last trusted (`kalman.fallback_deceleration_ratio`), within
///    [`kalman.fallback_min_deceleration_m_s2`, d_max], or, before any and
///    with an implausible bias, at d_max (the fastest-axle ramp), with σ_v
///    growing by d_max·h per period; while on the ramp, a slower axle
///    re-enters only once the ramp reaches it (the sliding gate without its
///    σ term), a faster one as soon as it passes the fast gate.
///
/// ```
/// use antislip_reference_speed::{AxleFlags, ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedInput};
///
/// let mut estimator = ReferenceSpeed::new(ReferenceSpeedConfig::<f64>::default())?;
/// let mut v = 20.0; // m/s
/// let mut out = estimator.update(&ReferenceSpeedInput::axles(&[v; 4]));
/// for _ in 0..300 {
///     v -= 1e-3 * 1.0; // braking at 1 m/s² for h = 1 ms
///     out = estimator.update(&ReferenceSpeedInput {
///         acceleration_m_s2: Some(-1.0),
///         ..ReferenceSpeedInput::axles(&[v, v, v - 1.5, v]) // axle 2 slides
///     });
/// }
/// assert!((out.speed_m_s - v).abs() < 0.01);
/// assert!(!out.axle_used(2) && out.axle_flags[2].contains(AxleFlags::SLIDING));
/// # Ok::<(), antislip_reference_speed::ConfigError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceSpeed<T> {
    config: ReferenceSpeedConfig<T>,
    derived: Derived<T>,
    state: State<T>,
}

impl<T: Float> ReferenceSpeed<T> {
    /// Validates `config` and builds the estimator, in its reset state.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid parameter
    /// ([`ReferenceSpeedConfig::validate`]), or a relation if a per-period
    /// noise is not representable in `T` (squares to 0 or overflows).
    pub fn new(config: ReferenceSpeedConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let h = config.period_s;
        let k = &config.kalman;
        let t = &config.tacho;
        let derived = Derived {
            tacho: TachoLimits {
                low_m_s: t.low_reading_m_s,
                low_periods: periods(t.low_reading_time_s, h).max(1),
                frozen_periods: periods(t.frozen_time_s, h).max(1),
                frozen_change_m_s: t.frozen_change_m_s,
                others_alpha: h / (t.frozen_time_s / lit(4.0) + h),
            },
            fall_step: config.d_max_m_s2 * h,
            rise_step: config.a_max_m_s2 * h,
            least_fall_step: k.fallback_min_deceleration_m_s2 * h,
            accel_step_sd: h * k.accelerometer_noise_m_s2,
            unmodelled_step_sd: (k.unmodelled_acceleration_m2_s3 * h).sqrt(),
            bias_step_sd: k.bias_walk_m_s2_per_sqrt_s * h.sqrt(),
            axle_variance: k.axle_noise_m_s * k.axle_noise_m_s,
            ground_variance: k.ground_speed_noise_m_s * k.ground_speed_noise_m_s,
            accel_frozen_periods: periods(k.accelerometer_frozen_time_s, h).max(1),
            offset_alpha: h / (k.offset_time_s + h),
            standstill_periods: periods(k.standstill_time_s, h).max(1),
            creep_periods: k.creep_time_s / h,
            standstill_alpha: h / (k.standstill_time_s / lit(4.0) + h),
            grade_walk_variance_per_m: k.grade_walk_m_s2_per_sqrt_m * k.grade_walk_m_s2_per_sqrt_m,
            gravity: config.gravity_m_s2,
        };
        finite("d_max_m_s2", derived.fall_step)?;
        finite("a_max_m_s2", derived.rise_step)?;
        for value in [
            derived.accel_step_sd,
            derived.unmodelled_step_sd,
            derived.bias_step_sd,
            k.axle_noise_m_s,
            k.ground_speed_noise_m_s,
            k.initial_speed_sd_m_s,
            k.initial_bias_sd_m_s2,
        ] {
            let square = value * value;
            if !(square.is_normal() && (square * lit(1e4)).is_finite()) {
                return Err(ConfigError::Relation {
                    requirement: "every kalman noise, scaled to one period_s, squares to a normal number",
                    reason: "a variance that underflows to 0 or overflows would stall the filter",
                });
            }
        }
        let cov = SqrtCov::diagonal(k.initial_speed_sd_m_s, k.initial_bias_sd_m_s2);
        Ok(Self {
            config,
            derived,
            state: State::new(cov),
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &ReferenceSpeedConfig<T> {
        &self.config
    }

    /// The configured estimator.
    pub fn kind(&self) -> EstimatorKind {
        self.config.kind
    }

    /// Forgets all state, as after [`ReferenceSpeed::new`]: the next
    /// estimate starts from the next reading.
    pub fn reset(&mut self) {
        let k = &self.config.kalman;
        self.state = State::new(SqrtCov::diagonal(
            k.initial_speed_sd_m_s,
            k.initial_bias_sd_m_s2,
        ));
    }

    /// Runs one period. See the type's documentation for the steps.
    pub fn update(&mut self, input: &ReferenceSpeedInput<T>) -> ReferenceSpeedOutput<T> {
        let mut out = ReferenceSpeedOutput {
            health: Health::empty(),
            ..ReferenceSpeedOutput::default()
        };
        let checked = self.check(input, &mut out);
        match self.config.kind {
            EstimatorKind::FastestAxle => self.fastest_axle(&checked, &mut out),
            EstimatorKind::Kalman => self.kalman(&checked, &mut out),
        }
        out.speed_m_s = self.state.speed;
        let max_speed = self.config.max_speed_m_s;
        let bound = match self.config.kind {
            EstimatorKind::FastestAxle => checked.fastest.unwrap_or(max_speed),
            EstimatorKind::Kalman => {
                out.speed_m_s + self.config.kalman.speed_bound_sigma * out.variance_m2_s2.sqrt()
            }
        };
        out.speed_upper_bound_m_s = bound.max(out.speed_m_s).min(max_speed);
        if !self.state.initialised {
            // Uniform on [0, max speed]: nothing is known.
            out.variance_m2_s2 = max_speed * max_speed / lit(12.0);
            out.speed_upper_bound_m_s = max_speed;
            out.health |= Health::UNINITIALISED;
        }
        out
    }

    /// Step 1: which readings are usable.
    fn check(
        &mut self,
        input: &ReferenceSpeedInput<T>,
        out: &mut ReferenceSpeedOutput<T>,
    ) -> Checked<T> {
        let n = self.config.axle_count;
        let zero = T::zero();
        let max_speed = self.config.max_speed_m_s;
        let plausible = |v: T| v.is_finite() && v >= zero && v <= max_speed;
        let mut readings = [None; MAX_AXLES];
        for ((reading, &y), flags) in readings
            .iter_mut()
            .zip(&input.axle_speeds_m_s)
            .zip(&mut out.axle_flags)
            .take(n)
        {
            if plausible(y) {
                *reading = Some(y);
            } else {
                *flags |= AxleFlags::NO_READING;
            }
        }
        let ground = match input.ground_speed_m_s {
            Some(z) if plausible(z) => Some(z),
            Some(_) => {
                out.health |= Health::INPUT_REJECTED;
                None
            }
            None => None,
        };
        let sin_gradient = match input.gradient {
            Some(t) if t.is_finite() => {
                // sin θ = tan θ / √(1 + tan²θ), without overflow for large t.
                let one = T::one();
                Some(if t.abs() <= one {
                    t / (one + t * t).sqrt()
                } else {
                    t.signum() / (one + one / (t * t)).sqrt()
                })
            }
            Some(_) => {
                out.health |= Health::INPUT_REJECTED;
                None
            }
            None => None,
        };
        let accel = match self.config.kind {
            EstimatorKind::Kalman => self.accelerometer(input.acceleration_m_s2, &mut out.health),
            EstimatorKind::FastestAxle => None,
        };
        let st = &mut self.state;
        let estimate = st.initialised.then_some(st.speed);
        let failed = st
            .tacho
            .check(&self.derived.tacho, &readings, n, ground, estimate);
        let mut usable = readings;
        for i in 0..n {
            if failed[i].intersects(AxleFlags::FAILED) {
                out.axle_flags[i] |= failed[i];
                out.health |= Health::TACHO_FAULT;
                usable[i] = None;
            }
        }
        let fastest = usable.iter().flatten().fold(None, |best: Option<T>, &v| {
            Some(best.map_or(v, |b| b.max(v)))
        });
        // The fastest axle does not use the ground speed.
        let ground_counts = self.config.kind == EstimatorKind::Kalman && ground.is_some();
        if fastest.is_none() && !ground_counts {
            out.health |= Health::NO_MEASUREMENT;
        }
        Checked {
            readings,
            usable,
            fastest,
            ground,
            sin_gradient,
            accel,
            held: input.held_axles & axle_mask(n),
        }
    }

    /// The sliding gate's absolute and relative floors at speed `v` [m/s].
    fn slide_gate(&self, v: T) -> T {
        self.config
            .slide_gate_m_s
            .max(self.config.gate_fraction * v.abs())
    }

    /// The fastest-axle rule (model §10).
    fn fastest_axle(&mut self, c: &Checked<T>, out: &mut ReferenceSpeedOutput<T>) {
        let n = self.config.axle_count;
        let zero = T::zero();
        let st = &mut self.state;
        let previous = st.speed;
        if st.initialised {
            for i in 0..n {
                if let Some(y) = c.readings[i] {
                    out.innovations_m_s[i] = y - previous;
                }
            }
        }
        let Some(fastest) = c.fastest else {
            if st.initialised {
                st.speed = (previous - self.derived.fall_step).max(zero);
                out.health |= Health::DEAD_RECKONING | Health::FALLBACK_RAMP;
                out.variance_m2_s2 = st.speed * st.speed / lit(12.0);
            }
            return;
        };
        let mut capped = false;
        let mut set_by_axle = true;
        st.speed = if !st.initialised {
            st.initialised = true;
            fastest
        } else {
            let floor = (previous - self.derived.fall_step).max(zero);
            let ceiling = (previous + self.derived.rise_step).min(self.config.max_speed_m_s);
            if fastest < floor {
                set_by_axle = false;
                out.health |= Health::DEAD_RECKONING | Health::FALLBACK_RAMP;
                floor
            } else if fastest > ceiling {
                capped = true;
                ceiling
            } else {
                fastest
            }
        };
        let speed = st.speed;
        let gate = self.slide_gate(speed);
        for i in 0..n {
            let Some(y) = c.usable[i] else {
                continue;
            };
            if set_by_axle && y == fastest {
                out.axles_used |= 1 << i;
                if capped {
                    out.axle_flags[i] |= AxleFlags::TOO_FAST;
                }
            }
            if y < speed - gate {
                out.axle_flags[i] |= AxleFlags::SLIDING;
            }
        }
        let gap = speed - fastest;
        out.variance_m2_s2 = gap * gap / lit(12.0);
    }

    /// The accelerometer reading this period, if usable; flags it.
    fn accelerometer(&mut self, a: Option<T>, health: &mut Health) -> Option<T> {
        let st = &mut self.state;
        let Some(a) = a.filter(|a| a.is_finite()) else {
            st.last_accel = None;
            st.accel_same_periods = 0;
            *health |= Health::ACCELEROMETER_MISSING;
            return None;
        };
        st.accel_same_periods = if st.last_accel == Some(a) {
            st.accel_same_periods.saturating_add(1)
        } else {
            0
        };
        st.last_accel = Some(a);
        if a.abs() > self.config.kalman.accelerometer_range_m_s2 {
            *health |= Health::ACCELEROMETER_OUT_OF_RANGE;
            None
        } else if st.accel_same_periods >= self.derived.accel_frozen_periods {
            *health |= Health::ACCELEROMETER_STUCK;
            None
        } else {
            Some(a)
        }
    }

    /// The Kalman filter on (v, b).
    fn kalman(&mut self, c: &Checked<T>, out: &mut ReferenceSpeedOutput<T>) {
        let accel = c.accel;
        let cfg = &self.config;
        let d = self.derived;
        let n = cfg.axle_count;
        let zero = T::zero();
        let st = &mut self.state;
        let previous_speed = st.speed;
        let previous_sd = st.cov.p_vv().sqrt();
        // g·sin θ [m/s²]: the accelerometer's share of gravity.
        let g = c.sin_gradient.map_or(zero, |s| d.gravity * s);
        if !st.initialised {
            let Some(first) = c.ground.or(c.fastest) else {
                return;
            };
            st.initialised = true;
            st.speed = first;
            st.bias = zero;
            st.cov = SqrtCov::diagonal(
                cfg.kalman.initial_speed_sd_m_s,
                cfg.kalman.initial_bias_sd_m_s2,
            );
        } else {
            // Without a given gradient b holds g·sin θ too, which changes
            // with the distance run: b walks by σ_θg·√(|v|·h) more.
            let bias_step_sd = if c.sin_gradient.is_some() {
                d.bias_step_sd
            } else {
                let walk = d.grade_walk_variance_per_m * st.speed.abs() * cfg.period_s;
                (d.bias_step_sd * d.bias_step_sd + walk).sqrt()
            };
            match accel {
                Some(a) => {
                    st.speed = st.speed + cfg.period_s * (a - st.bias - g);
                    st.cov.predict(cfg.period_s, d.accel_step_sd, bias_step_sd);
                }
                None => st.cov.predict(zero, d.unmodelled_step_sd, bias_step_sd),
            }
        }

        // Gate every usable axle against the prediction, and run its slide
        // detector (a one-sided CUSUM on the normalised innovation).
        let predicted = st.speed;
        // The creep error σ_c = c·|a_m| of the rolling axles: the
        // accelerometer reads the force per mass the wheels (and the running
        // resistance) exert on the car, not gravity's, so on a gradient a
        // coasting car's axles do not creep however it accelerates (0
        // without a usable accelerometer).
        let creep_sd = cfg.kalman.creep_per_acceleration_s * accel.map_or(zero, T::abs);
        let creep_variance = creep_sd * creep_sd;
        let axle_variance = d.axle_variance + creep_variance * d.creep_periods;
        let sqrt_s = (st.cov.p_vv() + d.axle_variance).sqrt();
        let sigma_gate = cfg.kalman.gate_sigma * sqrt_s;
        let relative = cfg.gate_fraction * predicted.abs();
        // On the ramp the estimate is a bound, not a distribution: as for the
        // fastest axle, a slower axle re-enters only when the ramp reaches it.
        let floor_gate = cfg.slide_gate_m_s.max(relative);
        let open_gate = if st.ramping {
            floor_gate
        } else {
            floor_gate.max(sigma_gate)
        };
        let rejoin_gate = cfg
            .rejoin_gate_m_s
            .min(cfg.rejoin_fraction * predicted.abs())
            .max(relative);
        // Standstill on evidence: every usable axle (one at least) at most
        // `standstill_speed_m_s` and the car not decelerating, for
        // `standstill_time_s`. Until then an axle that reads 0 while v̂ > 0
        // is kept out like any other sliding axle.
        let mut any_axle = false;
        let all_still = c.usable.iter().take(n).flatten().all(|&y| {
            any_axle = true;
            y <= cfg.kalman.standstill_speed_m_s
        });
        // The deceleration a_m − b̂ − g·sin θ, low-passed over a quarter of
        // `standstill_time_s` against the accelerometer's noise.
        let still_deceleration = accel.map(|a| {
            let x = a - st.bias - g;
            let mean = st
                .mean_deceleration
                .map_or(x, |m| m + d.standstill_alpha * (x - m));
            st.mean_deceleration = Some(mean);
            mean
        });
        if accel.is_none() {
            st.mean_deceleration = None;
        }
        let still = any_axle
            && all_still
            && still_deceleration
                .is_some_and(|x| x.abs() <= cfg.kalman.standstill_deceleration_m_s2);
        st.standstill_periods = if still {
            st.standstill_periods.saturating_add(1)
        } else {
            0
        };
        let standstill = st.standstill_periods >= d.standstill_periods;
        let high_gate = cfg.fast_gate_m_s.max(relative).max(sigma_gate);
        let slack = cfg.kalman.cusum_slack_sigma;
        let threshold = cfg.kalman.cusum_threshold_sigma;
        // Bit i: axle i passed.
        let mut accepted = 0_u8;
        // Bit i: axle i passed as a lower bound only (held, above v⁻).
        let mut bound_only = 0_u8;
        // k·σ_y [m/s]: a held axle bounds v from below by y_i − k·σ_y.
        let bound_margin = cfg.kalman.gate_sigma * cfg.kalman.axle_noise_m_s;
        for i in 0..n {
            let Some(y) = c.readings[i] else {
                continue;
            };
            let nu = y - predicted;
            out.innovations_m_s[i] = nu;
            if c.usable[i].is_none() {
                st.cusum[i] = zero;
                st.sliding &= !(1 << i);
                continue;
            }
            let g = (st.cusum[i] - (nu - st.offset[i]) / sqrt_s - slack)
                .max(zero)
                .min(threshold + threshold);
            st.cusum[i] = g;
            // While dead reckoning √S grows, and a σ gate would take back
            // every sliding axle at a slip of about 3√S; the slide gate
            // would take back every axle the WSP holds at a small slip near
            // the end of a stop (all of them at once when they slide
            // together on a low-adhesion rail, pulling v̂ down to them): an
            // axle found sliding rejoins only within the rejoin gate.
            let was_sliding = st.sliding & (1 << i) != 0;
            let low_gate = if was_sliding { rejoin_gate } else { open_gate };
            // A sliding axle that reads (about) 0 is a locked wheel, whatever
            // v̂ has fallen to: it rejoins only on standstill evidence.
            let locked = was_sliding && y <= cfg.kalman.standstill_speed_m_s;
            // An axle its WSP holds reads v̂ − s* whatever v is (the law
            // tracks the slip it measures against v̂): only a lower bound
            // v ≥ y_i. It updates only when it reads above the prediction,
            // and counts as sliding, so once released it rejoins only
            // within the rejoin gate (when it rolls again).
            let held = c.held & (1 << i) != 0;
            if held {
                out.axle_flags[i] |= AxleFlags::HELD;
            }
            if standstill {
                st.sliding &= !(1 << i);
                st.cusum[i] = zero;
                accepted |= 1 << i;
            } else if locked || nu < -low_gate || g >= threshold {
                st.sliding |= 1 << i;
                out.axle_flags[i] |= AxleFlags::SLIDING;
            } else if nu > high_gate {
                st.sliding &= !(1 << i);
                out.axle_flags[i] |= AxleFlags::TOO_FAST;
            } else if held {
                st.sliding |= 1 << i;
                if y - bound_margin > predicted {
                    accepted |= 1 << i;
                    bound_only |= 1 << i;
                }
            } else {
                st.sliding &= !(1 << i);
                accepted |= 1 << i;
            }
            st.offset[i] = st.offset[i] + d.offset_alpha * (nu - st.offset[i]);
        }

        // Sequential scalar updates: the axles that passed, the ground speed.
        for (i, reading) in c.usable.iter().enumerate().take(n) {
            if let (true, Some(y)) = (accepted & (1 << i) != 0, *reading) {
                // A held axle whose bound m_i = y_i − k·σ_y lies above v̂
                // updates towards m_i (never beyond it: no bias from its
                // noise while v̂ ≥ m_i), with the tacho's σ_y alone (the
                // creep only slows a wheel: no part of the bound's error).
                let bound = bound_only & (1 << i) != 0;
                let (y, variance) = if bound {
                    (y - bound_margin, d.axle_variance)
                } else {
                    (y, axle_variance)
                };
                let nu = y - st.speed;
                if bound && nu <= zero {
                    // an axle before it already lifted v̂ above the bound
                    continue;
                }
                let (kv, kb) = st.cov.update_speed(variance);
                st.speed = st.speed + kv * nu;
                st.bias = st.bias + kb * nu;
                out.axles_used |= 1 << i;
            }
        }
        // The creep is common to the axles and lasts: averaging them cannot
        // remove it, so v̂ carries it. Its variance C (a considered error,
        // not a state) is σ_c² of the last period an axle updated, and is
        // kept while nothing does (dead reckoning starts from that anchor).
        if out.axles_used != 0 {
            st.creep_variance = creep_variance;
        }
        if let Some(z) = c.ground {
            let nu = z - st.speed;
            let (kv, kb) = st.cov.update_speed(d.ground_variance);
            // The ground speed measures v itself: the creep v̂ carries
            // falls with the weight the update gives it.
            let keep = T::one() - kv;
            st.creep_variance = st.creep_variance * keep * keep;
            st.speed = st.speed + kv * nu;
            st.bias = st.bias + kb * nu;
            out.ground_speed_used = true;
        }

        let bias_plausible = st.bias.abs() <= cfg.kalman.bias_limit_m_s2;
        if !bias_plausible {
            out.health |= Health::BIAS_IMPLAUSIBLE;
        }
        if let (Some(a), true) = (accel, bias_plausible) {
            st.trusted_deceleration = Some(g + st.bias - a);
        }
        st.ramping = false;
        if out.axles_used == 0 && !out.ground_speed_used && st.initialised {
            out.health |= Health::DEAD_RECKONING;
            if (accel.is_none() || !bias_plausible) && previous_sd > zero {
                st.ramping = true;
                // Nothing to predict with: the ramp, its standard deviation
                // growing by d_max·h. The accelerometer lost with a
                // plausible bias: at ρ times the deceleration last trusted,
                // within [d_min, d_max]; an implausible bias (the readings
                // before it are suspect too) or none trusted yet: d_max.
                out.health |= Health::FALLBACK_RAMP;
                let fall = match (bias_plausible, st.trusted_deceleration) {
                    (true, Some(deceleration)) => {
                        (cfg.kalman.fallback_deceleration_ratio * deceleration * cfg.period_s)
                            .max(d.least_fall_step)
                            .min(d.fall_step)
                    }
                    _ => d.fall_step,
                };
                st.speed = (previous_speed - fall).max(zero);
                let target = previous_sd + d.fall_step;
                st.cov.scale_speed(target / st.cov.p_vv().sqrt());
            }
        }

        // Keep the state inside its physical range.
        let max_speed = cfg.max_speed_m_s;
        let range = cfg.kalman.accelerometer_range_m_s2;
        st.speed = st.speed.max(zero).min(max_speed);
        st.bias = st.bias.max(-range).min(range);
        let sd_v = st.cov.p_vv().sqrt();
        if sd_v > max_speed {
            st.cov.scale_speed(max_speed / sd_v);
        }
        let sd_b = st.cov.p_bb().sqrt();
        if sd_b > range {
            st.cov.scale_bias(range / sd_b);
        }
        out.variance_m2_s2 = st.cov.p_vv() + st.creep_variance;
        out.bias_m_s2 = st.bias;
        out.bias_variance_m2_s4 = st.cov.p_bb();
        out.speed_bias_covariance_m2_s3 = st.cov.p_vb();
    }
}

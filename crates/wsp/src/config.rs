//! The unit's configuration: the estimator, the reference shaper and the
//! controller, validated together once. State lives in
//! [`crate::AntiSlipUnit`].

use antislip_controller::{
    ControllerConfig, ControllerKind, ReferenceShaper, ReferenceShaperConfig,
};
use antislip_estimator::{EstimatorConfig, Real};

use crate::front_end::FrontEndGains;
use crate::{ConfigError, FrontEndConfig, Scalar};

/// Relative tolerance of the period relations: a ratio of two periods is
/// taken as whole when it is within this fraction of a whole number (f32
/// periods such as 0.016/0.001 come out a few ulp off).
const PERIOD_TOLERANCE: f64 = 1e-6;

/// Everything an [`AntiSlipUnit`](crate::AntiSlipUnit) needs, validated once
/// by [`AntiSlipUnit::new`](crate::AntiSlipUnit::new). SI units throughout.
///
/// The unit takes every number from these three tables and has none of its
/// own:
///
/// - the control period h is `controller.period_s`; the reference shaper runs
///   at it too (`reference.period_s` must equal it);
/// - the estimation period is `estimator.period_s` (= its
///   `measurement.period`), a whole multiple N ≥ 1 of h: the estimator runs
///   on the first control period and then every N-th;
///   with `estimator.measurement.average_over_period` the measurement is
///   fed the mean of the N readings of each estimation period, which the
///   unit sums in every control period (model §4), else the last reading;
/// - the measured slip is v − r̂·ω with r̂ = `controller.plant.radius_m`, the
///   radius of the model the controller inverts;
/// - the weight in the feedforward F̂_a = μ(v_s; β̂)·m·g is
///   `estimator.measurement.mass_kg` × `estimator.measurement.gravity_m_s2`: the
///   m·g the measurement divided the force by to make the samples μ̂, so the
///   feedforward inverts exactly what the estimated curve was fitted to.
///
/// To state each fact once, set the nominal axle with
/// [`UnitConfig::with_nominal_axle`] and the periods with
/// [`UnitConfig::with_periods`].
///
/// `Default` is the defaults of the three parts: h = 1 ms, the estimator
/// every 16 ms (N = 16, the paper's sampling period), the paper's Table 3
/// axle (m = 8000 kg, J = 240 kg·m², r = 0.5 m, g = 9.81 m/s²), the
/// estimator's default RLS and the paper's DE, the implicit super-twisting
/// law with the paper's gains, the measurement front end off.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        default,
        deny_unknown_fields,
        bound(deserialize = "T: Scalar + serde::Deserialize<'de>")
    )
)]
pub struct UnitConfig<T> {
    /// The online estimator: the adhesion measurement (model §4), the RLS
    /// (§5.1) and the optimum searcher (§5.2), run every `estimator.period_s`.
    pub estimator: EstimatorConfig<T>,
    /// The reference shaper between the optimum and the controller (rate
    /// limit and low-pass), run every control period; `reference.period_s`
    /// must equal `controller.period_s`.
    pub reference: ReferenceShaperConfig<T>,
    /// The controller and the supervisor every law shares (model §6); its
    /// `period_s` is the unit's control period h.
    pub controller: ControllerConfig<T>,
    /// The measurement front end (model §13): the observer of ω whose
    /// estimate ω̂ the unit reads instead of the raw tacho. Off by default;
    /// its model is `controller.plant` (r̂, J) and its period h.
    pub front_end: FrontEndConfig<T>,
}

impl<T: Scalar> Default for UnitConfig<T> {
    fn default() -> Self {
        Self {
            estimator: EstimatorConfig::default(),
            reference: ReferenceShaperConfig::default(),
            controller: ControllerConfig::default(),
            front_end: FrontEndConfig::default(),
        }
    }
}

impl<T: Scalar> UnitConfig<T> {
    /// This configuration with the nominal axle m \[kg\] (the mass the axle
    /// carries, also its normal load), J [kg·m²], r \[m\] and g [m/s²] set
    /// everywhere the parts use them: `controller.plant` and
    /// `estimator.measurement`.
    #[must_use]
    pub fn with_nominal_axle(mut self, mass: T, inertia: T, radius: T, gravity: T) -> Self {
        let plant = &mut self.controller.plant;
        plant.mass = mass;
        plant.inertia = inertia;
        plant.radius = radius;
        plant.gravity = gravity;
        let m = &mut self.estimator.measurement;
        m.mass = mass;
        m.inertia = inertia;
        m.radius = radius;
        m.gravity = gravity;
        self
    }

    /// This configuration with the control period h \[s\] (`controller.period_s`,
    /// `reference.period_s`) and the estimation period \[s\]
    /// (`estimator.period_s`, `estimator.measurement.period_s`) set.
    #[must_use]
    pub fn with_periods(mut self, control: T, estimation: T) -> Self {
        self.controller.period = control;
        self.reference.period = control;
        self.estimator.period = estimation;
        self.estimator.measurement.period = estimation;
        self
    }

    /// Checks the three tables and the relations between them.
    ///
    /// # Errors
    /// The first [`ConfigError`] found, naming the key path.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.derive().map(|_| ())
    }

    /// Validates and returns the values the unit derives once.
    pub(crate) fn derive(&self) -> Result<Derived<T>, ConfigError> {
        self.estimator.validate()?;
        self.controller
            .validate()
            .map_err(ConfigError::Controller)?;
        ReferenceShaper::new(self.reference, T::ZERO).map_err(ConfigError::Reference)?;
        let h = self.controller.period.to_f64();
        let reference = self.reference.period.to_f64();
        if (reference - h).abs() > PERIOD_TOLERANCE * h {
            return Err(ConfigError::Relation {
                parameter: "reference.period_s",
                value: reference,
                requirement: "equal to",
                other: "controller.period_s",
                other_value: h,
            });
        }
        let estimation = self.estimator.period.to_f64();
        let ratio = estimation / h;
        let n = libm::round(ratio);
        if !(n >= 1.0 && n <= f64::from(u32::MAX) && (ratio - n).abs() <= PERIOD_TOLERANCE * n) {
            return Err(ConfigError::Relation {
                parameter: "estimator.period_s",
                value: estimation,
                requirement: "a whole multiple (≥ 1) of",
                other: "controller.period_s",
                other_value: h,
            });
        }
        let m = &self.estimator.measurement;
        let weight = m.mass * m.gravity;
        if !Real::is_finite(weight) {
            return Err(ConfigError::Relation {
                parameter: "estimator.measurement.gravity_m_s2",
                value: m.gravity.to_f64(),
                requirement: "small enough for a finite weight m·g with",
                other: "estimator.measurement.mass_kg",
                other_value: m.mass.to_f64(),
            });
        }
        // Checked even when off, so a bad value is never latent.
        let (alpha, beta) = self
            .front_end
            .gains(self.controller.period)
            .map_err(ConfigError::FrontEnd)?;
        let (alpha_fast, beta_fast) = self
            .front_end
            .fast_gains(self.controller.period)
            .map_err(ConfigError::FrontEnd)?;
        let plant = &self.controller.plant;
        // The sliding laws and the disturbance observer: the rule-based
        // baseline's thresholds on the wheel's deceleration are set for the
        // raw tacho (measured on the pneumatic low-adhesion car with noise:
        // with ω̂ it vented 405 NL instead of 7 and locked 0.81 s instead of
        // 0.14 s); the observer differentiates ω (J_n·s·ω), which on the
        // raw tacho's noise swamped its peak detector (the type-test
        // programme's low-adhesion test, one seed: no stop, utilisation
        // 0.178; with ω̂, +5.2 % and 0.908). The extremum seekers keep the
        // raw tacho: they were measured so.
        let sliding = matches!(
            self.controller.kind,
            ControllerKind::Smc
                | ControllerKind::SuperTwisting
                | ControllerKind::DisturbanceObserver
        );
        let front_end = (self.front_end.enabled && sliding).then(|| FrontEndGains {
            alpha,
            beta_over_h: beta / self.controller.period,
            gate: self.front_end.innovation_gate_rad_s,
            alpha_fast,
            beta_over_h_fast: beta_fast / self.controller.period,
            period: self.controller.period,
            r_over_j: plant.radius / plant.inertia,
            inv_j: T::one() / plant.inertia,
        });
        Ok(Derived {
            estimation_every: n as u32,
            weight,
            radius: self.controller.plant.radius,
            front_end,
        })
    }
}

/// Values derived once from the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Derived<T> {
    /// N: control periods per estimation period.
    pub(crate) estimation_every: u32,
    /// m·g \[N\] of the feedforward F̂_a = μ·m·g.
    pub(crate) weight: T,
    /// r̂ \[m\] of the measured slip v − r̂·ω.
    pub(crate) radius: T,
    /// The front end's gains, when it is enabled.
    pub(crate) front_end: Option<FrontEndGains<T>>,
}

//! The online estimator: measurement → RLS → optimum search, once per
//! estimation period (the paper's 16 ms), with a health flag.

use antislip_adhesion::Real;

use crate::error::{ConfigError, check};
use crate::fit::{RlsDiagnostics, UpdateStatus};
use crate::float::{Float, c};
use crate::measurement::{Measurement, MeasurementConfig, MeasurementInput};
use crate::rls::{Rls, RlsConfig};
use crate::sample::Sample;
use crate::search::{OptimumSearch, SearchResult, Searcher, SearcherConfig};

/// Largest excitation window, in samples (a fixed ring buffer).
pub const MAX_WINDOW: usize = 64;

/// Configuration of the online estimator; what a TOML `[estimator]` table
/// fills. Every field has a documented default.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        default,
        deny_unknown_fields,
        bound(deserialize = "T: Real + serde::Deserialize<'de>")
    )
)]
pub struct EstimatorConfig<T> {
    /// Estimation period h \[s\], > 0; default 0.016 (the paper's 16 ms). Must
    /// equal `measurement.period`.
    #[cfg_attr(feature = "serde", serde(rename = "period_s"))]
    pub period: T,
    /// The adhesion measurement, used by [`OnlineEstimator::update_measured`].
    pub measurement: MeasurementConfig<T>,
    /// The RLS: which fitter and its settings.
    pub rls: RlsConfig<T>,
    /// The optimum searcher; default the paper's DE.
    pub searcher: SearcherConfig<T>,
    /// Length of the health window \[s\], > 0, at most 64 periods; default 0.5
    /// (the paper's convergence claim).
    #[cfg_attr(feature = "serde", serde(rename = "excitation_window_s"))]
    pub excitation_window: T,
    /// Excitation threshold \[m/s\], ≥ 0: the fit is flagged as poorly
    /// excited when the accepted slips in the window span less than this;
    /// default 0.1. A proxy for persistent excitation: the four parameters
    /// are identifiable only from samples at several slips.
    #[cfg_attr(feature = "serde", serde(rename = "min_slip_spread_m_s"))]
    pub min_slip_spread: T,
}

impl<T: Real> Default for EstimatorConfig<T> {
    fn default() -> Self {
        Self {
            period: c(0.016),
            measurement: MeasurementConfig::default(),
            rls: RlsConfig::default(),
            searcher: SearcherConfig::default(),
            excitation_window: c(0.5),
            min_slip_spread: c(0.1),
        }
    }
}

impl<T: Real> EstimatorConfig<T> {
    /// Checks every field and the relations between them.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let h = check::positive("period_s", self.period.to_f64())?;
        self.measurement.validate()?;
        check::relation(
            (self.measurement.period.to_f64() - h).abs() <= 1e-9 * h,
            "measurement.period_s == period_s",
            "the measurement gives one sample per estimation period",
        )?;
        self.rls.validate()?;
        self.searcher.validate()?;
        check::range(
            "excitation_window_s",
            self.excitation_window.to_f64(),
            "> 0 and ≤ 64 periods",
            |w| w > 0.0 && w / h <= MAX_WINDOW as f64 + 0.5,
        )?;
        check::range(
            "min_slip_spread_m_s",
            self.min_slip_spread.to_f64(),
            "≥ 0",
            |x| x >= 0.0,
        )?;
        Ok(())
    }
}

/// Whether the estimate can be trusted. All false is healthy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Health {
    /// Too little excitation to trust the fit: the accepted slips of the
    /// window span less than `min_slip_spread`, or fewer than 4 samples of
    /// the window were accepted.
    pub insufficient_excitation: bool,
    /// tr P is at its bound (within 1 %): the data no longer shrink P, a
    /// sign of poor excitation under forgetting.
    pub covariance_at_bound: bool,
    /// Samples rejected within the window (0 when healthy).
    pub rejected_samples: u32,
}

impl Health {
    /// No flag raised.
    pub fn is_healthy(&self) -> bool {
        !self.insufficient_excitation && !self.covariance_at_bound && self.rejected_samples == 0
    }
}

/// What one estimation period produces.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[must_use]
pub struct EstimatorOutput<T> {
    /// β̂ = [c1 \[–\], c2 \[–\], a \[s/m\], b \[s/m\]] after this period's update.
    pub parameters: [T; 4],
    /// Estimated optimal slip velocity v̂_s* \[m/s\] (21).
    pub optimal_slip: T,
    /// Estimated peak adhesion μ̂* = μ(v̂_s*; β̂) \[–\].
    pub peak_mu: T,
    /// Health flags.
    pub health: Health,
    /// This period's RLS diagnostics.
    pub rls: RlsDiagnostics<T>,
    /// This period's search.
    pub search: SearchResult<T>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot<T> {
    Empty,
    Accepted(T),
    Rejected,
}

/// The online estimator (model §5): every period, one sample updates the
/// RLS and the searcher finds the optimum of the updated curve.
///
/// ```
/// use antislip_adhesion::{AdhesionCurve, Preset};
/// use antislip_estimator::{EstimatorConfig, OnlineEstimator, Sample};
///
/// let truth = Preset::Wet.curve::<f64>();
/// let mut estimator = OnlineEstimator::new(EstimatorConfig::default())?;
/// let mut out = None;
/// for k in 0..200 {
///     let v = 0.2 + 2.6 * (f64::from(k % 32) / 32.0); // slip sweep, 0.5 s
///     out = Some(estimator.update(Sample::new(v, truth.mu(v))));
/// }
/// let out = out.unwrap();
/// assert!((out.optimal_slip - truth.peak().slip_velocity).abs() < 0.05 * 1.21);
/// assert!(out.health.is_healthy());
/// # Ok::<(), antislip_estimator::ConfigError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct OnlineEstimator<T: Float> {
    config: EstimatorConfig<T>,
    measurement: Measurement<T>,
    rls: Rls<T>,
    searcher: Searcher<T>,
    window: [Slot<T>; MAX_WINDOW],
    window_len: usize,
    head: usize,
    /// 0.99·`rls.trace_bound`: tr P at or above it raises
    /// `covariance_at_bound` (kept here so that the health check does not
    /// ask the fitter's configuration every period).
    covariance_bound: T,
    last: EstimatorOutput<T>,
}

impl<T: Float> OnlineEstimator<T> {
    /// Validates `config` and builds every part.
    ///
    /// # Errors
    /// [`ConfigError`] from [`EstimatorConfig::validate`].
    pub fn new(config: EstimatorConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let rls = Rls::new(config.rls)?;
        let mut searcher = Searcher::new(&config.searcher)?;
        let curve = rls.curve();
        let search = searcher.search(&curve);
        let window_len = libm::round(config.excitation_window.to_f64() / config.period.to_f64())
            .clamp(1.0, MAX_WINDOW as f64) as usize;
        let last = EstimatorOutput {
            parameters: rls.parameters(),
            optimal_slip: search.slip_velocity,
            peak_mu: search.mu,
            health: Health {
                insufficient_excitation: true,
                ..Health::default()
            },
            rls: rls.idle_diagnostics(),
            search,
        };
        Ok(Self {
            config,
            measurement: Measurement::new(config.measurement)?,
            rls,
            searcher,
            window: [Slot::Empty; MAX_WINDOW],
            window_len,
            head: 0,
            covariance_bound: c::<T>(0.99) * config.rls.common().trace_bound,
            last,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &EstimatorConfig<T> {
        &self.config
    }

    /// The RLS.
    pub fn rls(&self) -> &Rls<T> {
        &self.rls
    }

    /// The RLS, mutable (e.g. to [`Rls::reset_covariance`] on an external
    /// surface-change detection).
    pub fn rls_mut(&mut self) -> &mut Rls<T> {
        &mut self.rls
    }

    /// The searcher.
    pub fn searcher(&self) -> &Searcher<T> {
        &self.searcher
    }

    /// The measurement.
    pub fn measurement(&self) -> &Measurement<T> {
        &self.measurement
    }

    /// The last period's output (before the first update: β_0, its optimum,
    /// and `insufficient_excitation`).
    pub fn output(&self) -> &EstimatorOutput<T> {
        &self.last
    }

    /// The health window, in periods.
    pub fn window_len(&self) -> usize {
        self.window_len
    }

    /// Restarts everything from the configuration.
    pub fn reset(&mut self) {
        if let Ok(fresh) = Self::new(self.config) {
            *self = fresh;
        }
    }

    /// One period with a ready sample (v̂_s, μ̂): the ideal measurement, or a
    /// sample the caller reconstructed.
    pub fn update(&mut self, sample: Sample<T>) -> EstimatorOutput<T> {
        let diagnostics = self.rls.update(sample);
        self.finish(diagnostics, sample.slip_velocity)
    }

    /// One period from raw measurements: the configured [`Measurement`]
    /// turns them into a sample (none while its filter settles, and none for
    /// [`MeasurementSide::Ideal`](crate::MeasurementSide::Ideal); the RLS
    /// then keeps its estimate and the search runs on it). `input` is what
    /// the measurement filters: one reading, or, for
    /// [`MeasurementConfig::average_over_period`](crate::MeasurementConfig::average_over_period),
    /// the period's [`PeriodMean`](crate::PeriodMean), which the caller that
    /// sees every reading keeps (this estimator runs once per period).
    pub fn update_measured(&mut self, input: &MeasurementInput<T>) -> EstimatorOutput<T> {
        match self.measurement.update(input) {
            Some(sample) => self.update(sample),
            None => {
                let diagnostics = self.rls.idle_diagnostics();
                self.finish(diagnostics, T::ZERO)
            }
        }
    }

    fn finish(&mut self, rls: RlsDiagnostics<T>, slip: T) -> EstimatorOutput<T> {
        self.window[self.head] = match rls.status {
            UpdateStatus::Accepted => Slot::Accepted(slip),
            UpdateStatus::Rejected(_) => Slot::Rejected,
            UpdateStatus::NoSample => Slot::Empty,
        };
        self.head = (self.head + 1) % self.window_len;
        let curve = self.rls.curve();
        let search = self.searcher.search(&curve);
        let health = self.health(&rls);
        self.last = EstimatorOutput {
            parameters: curve.to_array(),
            optimal_slip: search.slip_velocity,
            peak_mu: search.mu,
            health,
            rls,
            search,
        };
        self.last
    }

    fn health(&self, rls: &RlsDiagnostics<T>) -> Health {
        let mut accepted = 0;
        let mut rejected = 0;
        let (mut lo, mut hi) = (T::INFINITY, -T::INFINITY);
        for slot in &self.window[..self.window_len] {
            match *slot {
                Slot::Accepted(v) => {
                    accepted += 1;
                    // Comparisons, not libm's fmin/fmax: an accepted slip is
                    // finite (the RLS rejects a sample that is not), so there
                    // is no NaN to lose, and this scan runs over the whole
                    // window every period (on the Cortex-M4F the libm pair
                    // cost about 17 instructions a slot).
                    if v < lo {
                        lo = v;
                    }
                    if v > hi {
                        hi = v;
                    }
                }
                Slot::Rejected => rejected += 1,
                Slot::Empty => {}
            }
        }
        Health {
            insufficient_excitation: accepted < 4 || hi - lo < self.config.min_slip_spread,
            covariance_at_bound: rls.covariance_trace >= self.covariance_bound,
            rejected_samples: rejected,
        }
    }
}

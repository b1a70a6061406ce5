//! A bank of linear RLS filters over a grid of curve shapes (a, b): the
//! fitter [`BankRls`], configured by [`BankRlsConfig`], behind
//! [`RlsVariant::Bank`](crate::RlsVariant::Bank).
//!
//! For fixed rates (a, b) the double exponential is linear in (c1, c2), and
//! the exponentially weighted least-squares problem (14) has an exact
//! recursive solution: the linear variant. The bank runs that exact
//! recursion for every (a, b) of a grid at once, as statistics about each
//! candidate's own coefficients c (its information S = Σ λ^(n−i) φφᵀ, and
//! the gradient g = Σ λ^(n−i) φ r and misfit e = Σ λ^(n−i) r² of its
//! residuals r = μ̂ − φᵀc, recentred on the new c every period), so each
//! candidate's best (c1, c2) and its weighted cost J are exact at every
//! period, and accurate in f32 as in f64: J is e plus small corrections,
//! never the difference Σ μ̂² − 2cᵀt + cᵀSc of sums that agree to 1e-7 (see
//! `BankState`). The estimate is the candidate of least cost, refined
//! between grid points: one Newton step on a quadratic fitted to the costs
//! of its 3 × 3 neighbours gives the shape, and the peak (v*, μ*) is
//! extrapolated from the neighbours' peaks to that step (see `refine`).
//!
//! Everything is computed in `T` (f32 natively on a Cortex-M4F's FPU), and
//! the per-candidate loops are flat arrays that compile to SIMD code on a
//! host: one update costs about 33 000 instructions on average (85 000 at
//! most, a change of surface's replay) in f32 on a Cortex-M4F under qemu,
//! where computing in f64 cost 1.5 M (software floating point).
//!
//! Because the search over (a, b) is global on the grid, the bank has no
//! local minima and cannot diverge; the extended RLS over all of β
//! ([`RlsVariant::Full`](crate::RlsVariant::Full)) takes hundreds of samples
//! to cross the model's sloppy valleys after a change of surface (measured in
//! this crate's tests), the bank a window's worth.
//!
//! Grid: rates ρ_k = ρ_lo·q^k (k = 0, 1, … while ρ_k ≤ ρ_hi) and candidates
//! (a, b) = (ρ_i, ρ_(i+m)) for m in [m_lo, m_hi] (so b/a = q^m), which needs
//! only one exponential per rate and sample.

use antislip_adhesion::{AdhesionCurve, DoubleExponential, Real};

use crate::error::{ConfigError, check};
use crate::fit::{
    CommonConfig, Rejection, RejectionCounts, RlsDiagnostics, Tally, UpdateStatus,
    initial_covariance,
};
use crate::float::{Float, c};
use crate::projection::Projection;
use crate::sample::Sample;

/// Most rates of the grid.
pub const BANK_RATES: usize = 40;
/// Most ratio steps m of the grid.
pub const BANK_RATIOS: usize = 8;

/// The shape grid of the bank.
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
pub struct BankConfig<T> {
    /// [ρ_lo, ρ_hi], the range of the rates a and b \[s/m\]; default
    /// [0.08, 8] (with c1 = c2 and b/a ≈ 2.2 the peak then lies between
    /// about 0.1 and 8 m/s).
    #[cfg_attr(feature = "serde", serde(rename = "rate_range_s_per_m"))]
    pub rate_range: [T; 2],
    /// q, the ratio between neighbouring rates \[–\], > 1.01; default 1.125
    /// (40 rates over the default range, the most the grid holds).
    pub rate_step: T,
    /// [m_lo, m_hi]: b/a = q^m for m in this range, at most 8 values;
    /// default [4, 9] (b/a from 1.60 to 2.89; Table 1 has 2.22). q^m_lo must
    /// be at least `projection.rate_ratio`.
    pub ratio_steps: [u32; 2],
    /// Hysteresis of the choice \[–\], in [0, 1]: once the bank has seen
    /// one memory's worth of samples (⌈1/(1 − λ)⌉ since it started; the
    /// change detector's resets do not restart this), it leaves the
    /// candidate it chose last only for one whose data misfit (the cost
    /// without the ridge) is below `switch_ratio` times the chosen one's,
    /// less a floor of 1e-9 of the weighted Σ μ̂² against rounding, or by
    /// the `switch_tolerance` rule below. Samples held at one slip (the
    /// controller at the optimum) fit many (a, b) about equally well;
    /// without hysteresis the least-cost choice flips among them every
    /// period and the optimum with it. 1 disables the hysteresis; default
    /// 0.01 (in the simulator's paper scenario A, ideal measurement, this
    /// keeps the fit of each surface, where 1 lets the optimum wander by
    /// ±0.3 m/s). With measurement noise every candidate's misfit sits on
    /// the noise floor, so the ratio test rarely fires after the warm-up.
    pub switch_ratio: T,
    /// The second way out of the hysteresis \[–\], ≥ 0: when the chosen
    /// candidate's RMS misfit per sample, √(J/N_eff), exceeds this, a
    /// candidate with at most half its misfit replaces it (a choice frozen
    /// by the ratio test but no longer fitting, e.g. after a change of
    /// surface that the old shape fits only roughly). Default 0.002, the
    /// measurement noise this crate is tested with.
    pub switch_tolerance: T,
    /// Ridge ρ \[–\], > 0 and finite, added to every candidate's
    /// information matrix S: each candidate minimises
    /// Σ λ^(n−i) (μ̂ − φᵀc)² + ρ‖c − c_prev‖² ((14) for a fixed shape, the
    /// pull towards its own previous coefficients). Default 2e-6 in both
    /// precisions (the bank computes in `T`, with a formulation that keeps
    /// f32 as accurate as the choice needs, see `BankState`): the smallest
    /// pull that keeps S + ρI invertible. A larger ridge pulls
    /// (c1, c2) towards 0 along the model's sloppy valley while the samples
    /// sit at one slip (the controller at the optimum): ρ = 2e-3, the value
    /// 2/trace_bound gave f32 before this field existed, walked the f32
    /// estimate of the optimum from 1.2 to 0.93 m/s within 1 s on the paper
    /// scenario's dry rail. The reported covariance (S + ρI)⁻¹ is scaled
    /// down to `trace_bound` when its trace exceeds it.
    pub ridge: T,
    /// Weight w \[–\], ≥ 0 and finite, of a pseudo-sample μ(0) = 0 at zero
    /// slip that never fades, in units of one sample (the bank's samples
    /// weigh Σ λ^(n−i) ≈ 20 with λ = 0.95): each candidate minimises its
    /// cost plus w (c1 − c2)². No creep force at zero creep: model §3.1's
    /// physical curves have c1 = c2 (every preset does), and a candidate
    /// that fits with c1 ≠ c2 puts a step of c1 − c2 at zero slip. Without
    /// it, samples along a short stretch of slip, or taken while the surface
    /// changes gradually, let (c1, c2) run along the sloppy valley to a shape
    /// with c2 ≫ c1 and its peak far out, which the slip then held there
    /// cannot contradict (the simulator's `adhesion-drop-recovery.toml`:
    /// c = [3.3, 7.9], optimum 3.58 m/s, true 1.21). Default 100, five
    /// memories' worth: c1 = c2 to about 1e-3 of c in practice, and the
    /// 2 × 2 system each candidate solves stays well conditioned in f32
    /// (the pseudo-sample is diagonal in the coordinates it is solved in).
    /// 0 disables it; in f32 a slip held still then leaves that system
    /// near singular, and a candidate whose determinant rounds to zero
    /// keeps its coefficients for the period.
    pub origin_weight: T,
}

impl<T: Real> Default for BankConfig<T> {
    fn default() -> Self {
        Self {
            rate_range: [c(0.08), c(8.0)],
            rate_step: c(1.125),
            ratio_steps: [4, 9],
            switch_ratio: c(0.01),
            switch_tolerance: c(0.002),
            ridge: c(2e-6),
            origin_weight: c(100.0),
        }
    }
}

impl<T: Real> BankConfig<T> {
    /// Number of rates of the grid (0 if the range is invalid).
    pub fn rates(&self) -> usize {
        let [lo, hi] = self.rate_range.map(Real::to_f64);
        let q = self.rate_step.to_f64();
        if !(lo > 0.0 && hi > lo && q > 1.0) {
            return 0;
        }
        (libm::floor(libm::log(hi / lo) / libm::log(q) + 1e-9) as usize) + 1
    }

    pub(crate) fn validate(&self, projection: &Projection<T>) -> Result<(), ConfigError> {
        let [lo, hi] = self.rate_range.map(Real::to_f64);
        check::positive("rls.bank.rate_range_s_per_m[0]", lo)?;
        check::finite("rls.bank.rate_range_s_per_m[1]", hi)?;
        check::relation(
            hi > lo,
            "rls.bank.rate_range_s_per_m[0] < rls.bank.rate_range_s_per_m[1]",
            "the bank's rates are spread between the two",
        )?;
        let q = check::range(
            "rls.bank.rate_step",
            self.rate_step.to_f64(),
            "> 1.01",
            |q| q > 1.01,
        )?;
        check::count(
            "rls.bank.rate_range_s_per_m",
            self.rates(),
            3,
            BANK_RATES,
            "spanning 3 to 40 rates of rate_step",
        )?;
        check::range(
            "rls.bank.switch_ratio",
            self.switch_ratio.to_f64(),
            "in [0, 1]",
            |r| (0.0..=1.0).contains(&r),
        )?;
        check::range(
            "rls.bank.switch_tolerance",
            self.switch_tolerance.to_f64(),
            "≥ 0",
            |x| x >= 0.0,
        )?;
        check::range(
            "rls.bank.ridge",
            self.ridge.to_f64(),
            "> 0 and finite",
            |x| x > 0.0 && x.is_finite(),
        )?;
        check::range(
            "rls.bank.origin_weight",
            self.origin_weight.to_f64(),
            "≥ 0 and finite",
            |x| x >= 0.0 && x.is_finite(),
        )?;
        let [m_lo, m_hi] = self.ratio_steps;
        check::count(
            "rls.bank.ratio_steps[0]",
            m_lo as usize,
            1,
            64,
            "in [1, 64]",
        )?;
        check::relation(
            m_hi >= m_lo,
            "rls.bank.ratio_steps[0] ≤ rls.bank.ratio_steps[1]",
            "the pairs' rate ratios run from the first to the second",
        )?;
        check::count(
            "rls.bank.ratio_steps",
            (m_hi - m_lo + 1) as usize,
            1,
            BANK_RATIOS,
            "at most 8 values",
        )?;
        check::relation(
            (m_hi as usize) < self.rates(),
            "rls.bank: ratio_steps[1] < the number of rates",
            "a pair's second rate must be one of the bank's",
        )?;
        check::relation(
            libm::pow(q, f64::from(m_lo)) >= projection.rate_ratio.to_f64(),
            "rls.bank: rate_step^ratio_steps[0] ≥ rls.projection.rate_ratio",
            "every pair's b/a must be in the physical set the estimate is projected onto",
        )?;
        check::relation(
            lo >= projection.rate_range[0].to_f64() && hi <= projection.rate_range[1].to_f64(),
            "rls.bank.rate_range_s_per_m inside rls.projection.rate_range_s_per_m",
            "every rate of the bank must be in the physical set the estimate is projected onto",
        )?;
        Ok(())
    }
}

/// Configuration of the bank fitter (`variant = "bank"`, the default, in a
/// TOML `[estimator.rls]` table): the shared settings, the change detector
/// and the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BankRlsConfig<T> {
    /// The settings every fitter takes (forgetting, β_0, gates, trace bound
    /// and floor of the reported covariance, projection).
    pub common: CommonConfig<T>,
    /// Change detection threshold \[–\], ≥ 0 (0 disables): after
    /// `change_samples` consecutive accepted samples with |ξ| above it, the
    /// bank forgets its past (a change of surface): it clears its statistics
    /// and replays those samples. Default 0.02, ten times the noise the
    /// crate is tested with and a fifth of the prior error after Table 1's
    /// dry → wet. The recursive fitters have none: resetting P there (tried)
    /// makes the far-from-converged extended and linear RLS reset again and
    /// again instead of converging.
    pub change_threshold: T,
    /// Consecutive large prior errors that signal a change, in [1, 8];
    /// default 3.
    pub change_samples: u32,
    /// The shape grid and the choice on it (the `bank` sub-table).
    pub bank: BankConfig<T>,
}

impl<T: Real> Default for BankRlsConfig<T> {
    fn default() -> Self {
        Self {
            common: CommonConfig::default(),
            change_threshold: c(0.02),
            change_samples: 3,
            bank: BankConfig::default(),
        }
    }
}

impl<T: Real> BankRlsConfig<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.common.validate()?;
        check::range(
            "rls.change_threshold",
            self.change_threshold.to_f64(),
            "≥ 0 (0 disables)",
            |x| x >= 0.0,
        )?;
        check::count(
            "rls.change_samples",
            self.change_samples as usize,
            1,
            RECENT,
            "in [1, 8]",
        )?;
        self.bank.validate(&self.common.projection)?;
        self.common.validate_initial()?;
        Ok(())
    }
}

/// The bank fitter: a linear RLS for every (a, b) of a grid, the least-cost
/// candidate refined between grid points, with change detection; see the
/// module documentation. Its state is a few kB (every candidate's
/// statistics), which only this fitter carries.
///
/// ```
/// use antislip_adhesion::{AdhesionCurve, Preset};
/// use antislip_estimator::{BankRls, BankRlsConfig, Sample};
///
/// let truth = Preset::Wet.curve::<f64>();
/// let mut rls = BankRls::new(BankRlsConfig::default())?; // from dry
/// for k in 0..400 {
///     let v = 0.05 + 2.4 * (f64::from(k % 40) / 40.0); // sweep past the peak
///     assert!(rls.update(Sample::new(v, truth.mu(v))).status.is_accepted());
/// }
/// let peak = rls.curve().peak();
/// assert!((peak.slip_velocity - truth.peak().slip_velocity).abs() < 0.05 * 1.21);
/// # Ok::<(), antislip_estimator::ConfigError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct BankRls<T: Float> {
    config: BankRlsConfig<T>,
    /// The grid and settings, derived once from the configuration.
    bank: Bank<T>,
    /// The estimate β, always a physical curve (projected, validated).
    curve: DoubleExponential<T>,
    /// The reported (c1, c2) covariance: P_0 before the first estimate,
    /// then the chosen candidate's (S + R)⁻¹, bounded and floored.
    covariance: [[T; 2]; 2],
    tally: Tally<T>,
    /// The statistics, choice and change detector.
    state: BankState<T>,
}

impl<T: Float> BankRls<T> {
    /// Validates `config` and starts from β_0, no statistics, and a
    /// reported covariance P_0 = I over (c1, c2) (scaled down to the trace
    /// bound if 2 exceeds it).
    ///
    /// # Errors
    /// [`ConfigError`] from [`BankRlsConfig::validate`].
    pub fn new(config: BankRlsConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let curve = config.common.initial.curve()?;
        let bank = Bank::new(&config);
        let state = bank.initial_state();
        let mut rls = Self {
            config,
            bank,
            curve,
            covariance: [[T::ZERO; 2]; 2],
            tally: Tally::new(T::ZERO),
            state,
        };
        rls.reset_covariance();
        Ok(rls)
    }

    /// The configuration.
    pub fn config(&self) -> &BankRlsConfig<T> {
        &self.config
    }

    /// Restarts from β_0 with no statistics, clearing the counters and the
    /// change detector.
    pub fn reset(&mut self) {
        // Validated in `new`.
        if let Ok(curve) = self.config.common.initial.curve() {
            self.curve = curve;
        }
        self.reset_covariance();
        self.state.reset_all();
        self.tally.accepted = 0;
        self.tally.rejections = RejectionCounts::default();
    }

    /// Forgets the statistics and the choice, keeping β, and reports P_0
    /// again: restarts the adaptation from the current estimate, e.g. after
    /// an external surface-change detection.
    pub fn reset_covariance(&mut self) {
        self.state.reset();
        // The reported covariance before any estimate: the recursive
        // fitters' default P_0 = diag(1/σ) with σ = 1, over (c1, c2).
        let ([p11, p22], trace) =
            initial_covariance::<T, 2>(&[T::ONE; 4], self.config.common.trace_bound);
        self.covariance = [[p11, T::ZERO], [T::ZERO, p22]];
        self.tally.last_trace = trace;
    }

    /// Restarts from `beta` (projected onto the physical set; ignored if not
    /// finite) as [`reset_covariance`](Self::reset_covariance) does, keeping
    /// the counters.
    pub fn restart_from(&mut self, beta: [T; 4]) {
        if beta.iter().all(|x| x.is_finite()) {
            let mut beta = beta;
            self.config.common.projection.apply(&mut beta);
            if let Ok(curve) = DoubleExponential::from_array(beta) {
                self.curve = curve;
            }
        }
        self.reset_covariance();
    }

    /// The estimate β = [c1 \[–\], c2 \[–\], a \[s/m\], b \[s/m\]]; always physical.
    pub fn parameters(&self) -> [T; 4] {
        self.curve.to_array()
    }

    /// The estimated curve.
    pub fn curve(&self) -> DoubleExponential<T> {
        self.curve
    }

    /// The reported covariance as a 4 × 4 array over [c1, c2, a, b]: the
    /// (c1, c2) covariance of the best candidate per unit noise variance,
    /// (S + R)⁻¹ (bounded and floored, see [`CommonConfig::trace_bound`] and
    /// [`CommonConfig::covariance_floor`]); zero a, b rows and columns.
    pub fn covariance(&self) -> [[T; 4]; 4] {
        let mut out = [[T::ZERO; 4]; 4];
        for (row, p) in out.iter_mut().zip(&self.covariance) {
            row[..2].copy_from_slice(p);
        }
        out
    }

    /// tr P of the reported covariance \[–\].
    pub fn covariance_trace(&self) -> T {
        self.tally.last_trace
    }

    /// Samples accepted since construction or [`reset`](Self::reset).
    pub fn accepted(&self) -> u32 {
        self.tally.accepted
    }

    /// Changes of surface detected since construction or reset.
    pub fn changes_detected(&self) -> u32 {
        self.state.changes()
    }

    /// Samples rejected since construction or reset, per reason.
    pub fn rejections(&self) -> RejectionCounts {
        self.tally.rejections
    }

    /// Diagnostics for a period without a sample (β and P unchanged).
    pub fn idle_diagnostics(&self) -> RlsDiagnostics<T> {
        self.tally.idle()
    }

    /// One update of every candidate with `sample` and a new choice;
    /// infallible (a bad sample is rejected and reported, see
    /// [`Rejection`]).
    pub fn update(&mut self, sample: Sample<T>) -> RlsDiagnostics<T> {
        let prior_error = match self.config.common.admit(&self.curve, sample) {
            Ok((prior_error, _)) => prior_error,
            Err((reason, prior_error)) => return self.tally.reject(reason, prior_error),
        };
        let (change, estimate) = match self.bank.update(&mut self.state, sample, prior_error) {
            BankUpdate::Ignored => {
                self.tally.accept();
                return RlsDiagnostics {
                    status: UpdateStatus::Accepted,
                    prior_error,
                    ..self.tally.idle()
                };
            }
            BankUpdate::Learnt { change, estimate } => (change, estimate),
        };
        // The bank's β is projected, so physical; a failure would be a
        // numerical one.
        let Some((estimate, curve)) = estimate.and_then(|e| {
            DoubleExponential::from_array(e.beta)
                .ok()
                .map(|curve| (e, curve))
        }) else {
            return self.tally.reject(Rejection::Numerical, prior_error);
        };
        let mut p = estimate.covariance;
        let mut trace = p[0][0] + p[1][1];
        if !trace.is_finite() {
            return self.tally.reject(Rejection::Numerical, prior_error);
        }
        // (S + ρI)⁻¹ has trace up to 2/ρ; report it within the trace bound,
        // with the covariance floor q added to its diagonal after the
        // scaling: its condition number can exceed 1/ε of f32 (the
        // direction c1 = c2 may be seen only through the ridge, c1 − c2
        // through the pseudo-sample), and the floor keeps the reported P
        // positive definite in T.
        let floor = self.config.common.covariance_floor;
        let bound = self.config.common.trace_bound - (floor + floor);
        let clipped = trace > bound;
        if clipped {
            let scale = bound / trace;
            p = p.map(|row| row.map(|x| x * scale));
            trace = bound;
        }
        p[0][0] += floor;
        p[1][1] += floor;
        trace = trace + floor + floor;
        let step = self
            .curve
            .to_array()
            .iter()
            .zip(&estimate.beta)
            .fold(T::ZERO, |acc, (&x, &y)| acc + (y - x) * (y - x))
            .sqrt();
        self.curve = curve;
        self.covariance = p;
        self.tally.last_trace = trace;
        self.tally.accept();
        RlsDiagnostics {
            status: UpdateStatus::Accepted,
            prior_error,
            gain_norm: if prior_error != T::ZERO {
                step / prior_error.abs()
            } else {
                T::ZERO
            },
            covariance_trace: trace,
            covariance_clipped: clipped,
            projected: false,
            change_detected: change,
            accepted: self.tally.accepted,
            rejected: self.tally.rejections.total(),
        }
    }
}

/// Slip velocities \[m/s\] at or below which a sample is at zero slip: the
/// bank accepts it but learns nothing from it (every curve has μ(0) = 0,
/// which the origin pseudo-sample already holds).
const ZERO_SLIP: f64 = 1e-9;

/// Samples kept for the change detector's replay (the most
/// `change_samples` may be).
const RECENT: usize = 8;

/// `x`, or `lo` if `x` is below it (NaN stays NaN): a compare and a select,
/// which vectorises, where `Real::max` is a call of libm's `fmax`.
#[inline(always)]
fn at_least<T: Real>(x: T, lo: T) -> T {
    if x < lo { lo } else { x }
}

/// `x`, or `hi` if `x` is above it (NaN stays NaN), likewise.
#[inline(always)]
fn at_most<T: Real>(x: T, hi: T) -> T {
    if x > hi { hi } else { x }
}

/// Candidates the grid holds at most, rounded up to a multiple of
/// [`LANES`]: rows of at most BANK_RATIOS candidates (i, i + m_lo + j)
/// with every rate below BANK_RATES and m_lo ≥ 1 (276).
const CANDIDATES: usize = {
    let mut total = 0;
    let mut i = 0;
    while i + 2 < BANK_RATES {
        let row = BANK_RATES - 2 - i;
        total += if row < BANK_RATIOS { row } else { BANK_RATIOS };
        i += 1;
    }
    total.div_ceil(LANES) * LANES
};

/// The per-candidate loops run over a multiple of 4 candidates (one f32x4
/// or two f64x2 SIMD registers on a host), so they compile to straight
/// vector code; the padding candidates compute on finite copies of the last
/// row's values and are never chosen.
const LANES: usize = 4;

/// One value per candidate, in row-major order of (rate i, ratio step j).
type PerCandidate<T> = [T; CANDIDATES];

/// The bank's estimate at one period.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BankEstimate<T> {
    /// Refined β = [c1, c2, a, b], projected.
    beta: [T; 4],
    /// (S + R)⁻¹ of the chosen grid candidate: its (c1, c2) covariance per
    /// unit noise variance.
    covariance: [[T; 2]; 2],
}

/// What one sample did to the bank.
#[derive(Debug, Clone, Copy, PartialEq)]
enum BankUpdate<T> {
    /// A sample at zero slip: accepted, not learnt from.
    Ignored,
    /// Learnt from; `change`: the change detector fired (the past was
    /// forgotten and the samples that signalled it replayed); `estimate`:
    /// the new choice, `None` if no candidate was finite.
    Learnt {
        change: bool,
        estimate: Option<BankEstimate<T>>,
    },
}

/// The change detector's state: the last accepted samples and the current
/// streak of large prior errors.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ChangeDetector<T> {
    /// The last accepted samples, newest at `(head + RECENT − 1) % RECENT`.
    recent: [Sample<T>; RECENT],
    head: usize,
    /// Consecutive accepted samples with |ξ| > change_threshold.
    streak: u32,
    /// Changes detected since construction or [`BankState::reset_all`].
    changes: u32,
}

/// The bank's state: what [`Bank::update`] mutates, all in `T`.
///
/// Each candidate (a, b) = (ρ_i, ρ_k), k = i + m_lo + j, with regressor
/// φ = [p, −q], p = e^(−ρ_i v), q = e^(−ρ_k v), keeps its coefficients c,
/// its information S = Σ λ^(n−i) φφᵀ = [[s11, −m], [−m, s22]] and its
/// statistics *about c* (recentred): g = Σ λ^(n−i) φ r = [g1, −h2] and
/// e = Σ λ^(n−i) r², r = μ̂ − φᵀc, the data misfit at c itself. A cost is
/// then e plus small corrections, never a difference of two sums of squares
/// of μ̂ (Σ μ̂² − 2cᵀt + cᵀSc), which in `f32` would lose the 1e-7 relative
/// differences that the choice depends on.
#[derive(Debug, Clone, PartialEq)]
struct BankState<T> {
    /// Σ λ^(n−i) μ̂² (the hysteresis' rounding floor).
    yy: T,
    /// N_eff = Σ λ^(n−i), the weight of the samples.
    weight: T,
    /// e^(−ρ_k v) of the current sample, per rate (zero beyond the rates,
    /// so that a row's width can be copied from any rate).
    exps: [T; BANK_RATES + BANK_RATIOS],
    /// p and q of the current sample, per candidate (copied from `exps`,
    /// a row's width at a time).
    p: [T; CANDIDATES + BANK_RATIOS],
    q: [T; CANDIDATES + BANK_RATIOS],
    /// Σ λ^(n−i) e^(−2ρ_k v) per rate (zero beyond the rates), and copied
    /// from it like p and q: S's diagonal, s11 = Σ λ^(n−i) p²,
    /// s22 = Σ λ^(n−i) q².
    diagonal: [T; BANK_RATES + BANK_RATIOS],
    s11: [T; CANDIDATES + BANK_RATIOS],
    s22: [T; CANDIDATES + BANK_RATIOS],
    /// m = Σ λ^(n−i) p q (S's off-diagonal is −m).
    m: PerCandidate<T>,
    g1: PerCandidate<T>,
    /// h2 = Σ λ^(n−i) q r (g's second entry is −h2).
    h2: PerCandidate<T>,
    /// e, the data misfit at c (without the origin term).
    misfit: PerCandidate<T>,
    /// The coefficients (c1, c2) of the last estimate: the point the
    /// statistics are centred on and the ridge pulls towards.
    c1: PerCandidate<T>,
    c2: PerCandidate<T>,
    /// The regularised cost at c: e + w (c1 − c2)² + ρ‖Δc‖².
    cost: PerCandidate<T>,
    /// The candidate chosen last (its index), kept unless another is
    /// clearly better.
    selected: Option<usize>,
    /// Updates since construction or a full reset (the change detector's
    /// `forget` keeps it).
    seen: u32,
    detector: ChangeDetector<T>,
}

impl<T: Float> BankState<T> {
    /// Forgets every sample and the choice (not the change detector).
    fn reset(&mut self) {
        self.forget();
        self.selected = None;
        self.seen = 0;
    }

    /// [`reset`](Self::reset), and the change detector's streak and count.
    fn reset_all(&mut self) {
        self.reset();
        self.detector.streak = 0;
        self.detector.changes = 0;
    }

    /// Forgets every sample and the coefficients the ridge pulls towards,
    /// but keeps the choice (the change detector: a new surface often keeps
    /// the old shape, Table 1 changes only the scale).
    fn forget(&mut self) {
        let zero = [T::ZERO; CANDIDATES];
        self.yy = T::ZERO;
        self.weight = T::ZERO;
        self.diagonal = [T::ZERO; BANK_RATES + BANK_RATIOS];
        self.m = zero;
        self.g1 = zero;
        self.h2 = zero;
        self.misfit = zero;
        self.c1 = zero;
        self.c2 = zero;
    }

    /// Changes of surface detected since construction or
    /// [`reset_all`](Self::reset_all).
    fn changes(&self) -> u32 {
        self.detector.changes
    }
}

/// The bank's configuration, validated, and the values derived from it
/// once (the grid, the change detector's settings, the projection), in `T`.
#[derive(Debug, Clone, PartialEq)]
struct Bank<T> {
    rates: [T; BANK_RATES],
    /// Index of candidate (i, j): `row_start[i] + j`, for j < `ratios_at(i)`.
    row_start: [usize; BANK_RATES + 1],
    /// Candidates, and the loops' length (a multiple of [`LANES`]).
    candidates: usize,
    padded: usize,
    /// rise_ratio · ρ_i / ρ_k: the projection's c2 b ≥ rise_ratio · c1 a of
    /// each candidate, as c2 ≥ κ c1.
    rise: PerCandidate<T>,
    ln_step: T,
    rate_lo: T,
    n_rates: usize,
    m_lo: usize,
    n_ratios: usize,
    lambda: T,
    /// Ridge ρ added to every S (bounds tr (S + ρI)⁻¹ by 2/ρ).
    ridge: T,
    /// Weight w of the pseudo-sample μ(0) = 0: w·[[1, −1], [−1, 1]] added
    /// to every S.
    origin_weight: T,
    /// Updates that make the warm-up of the hysteresis.
    warm_up: u32,
    /// switch_tolerance².
    switch_tolerance_sq: T,
    switch_ratio: T,
    /// The change detector: `change_samples` consecutive |ξ| above
    /// `change_threshold` (0 disables).
    change_threshold: T,
    change_samples: u32,
    projection: Projection<T>,
}

impl<T: Float> Bank<T> {
    /// The grid and settings of `config.bank`, with the forgetting factor,
    /// the change detector and the projection of `config` (validated).
    fn new(config: &BankRlsConfig<T>) -> Self {
        let (bank, lambda) = (&config.bank, config.common.forgetting);
        let n_rates = bank.rates().min(BANK_RATES);
        let lo = bank.rate_range[0].to_f64();
        let q = bank.rate_step.to_f64();
        let mut rates = [T::ZERO; BANK_RATES];
        for (k, r) in rates.iter_mut().take(n_rates).enumerate() {
            *r = T::from_f64(lo * libm::pow(q, k as f64));
        }
        let [m_lo, m_hi] = bank.ratio_steps;
        let (m_lo, n_ratios) = (m_lo as usize, ((m_hi - m_lo) as usize + 1).min(BANK_RATIOS));
        let ratios_at = |i: usize| n_rates.saturating_sub(i + m_lo + 1).min(n_ratios);
        let mut row_start = [0; BANK_RATES + 1];
        let mut rise = [T::ZERO; CANDIDATES];
        let mut next = 0;
        for i in 0..BANK_RATES {
            row_start[i] = next;
            for j in 0..ratios_at(i) {
                rise[next] = config.common.projection.rise_ratio * rates[i] / rates[i + m_lo + j];
                next += 1;
            }
        }
        row_start[BANK_RATES] = next;
        let tolerance = bank.switch_tolerance;
        Self {
            rates,
            row_start,
            candidates: next,
            padded: next.div_ceil(LANES) * LANES,
            rise,
            ln_step: T::from_f64(libm::log(q)),
            rate_lo: T::from_f64(lo),
            n_rates,
            m_lo,
            n_ratios,
            lambda,
            ridge: bank.ridge,
            origin_weight: bank.origin_weight,
            warm_up: libm::ceil(1.0 / (1.0 - lambda.to_f64()).max(1e-6)).min(1e6) as u32,
            switch_tolerance_sq: tolerance * tolerance,
            switch_ratio: bank.switch_ratio,
            change_threshold: config.change_threshold,
            change_samples: config.change_samples,
            projection: config.common.projection,
        }
    }

    /// The state before any sample.
    fn initial_state(&self) -> BankState<T> {
        let zero = [T::ZERO; CANDIDATES];
        BankState {
            yy: T::ZERO,
            weight: T::ZERO,
            exps: [T::ZERO; BANK_RATES + BANK_RATIOS],
            p: [T::ZERO; CANDIDATES + BANK_RATIOS],
            q: [T::ZERO; CANDIDATES + BANK_RATIOS],
            diagonal: [T::ZERO; BANK_RATES + BANK_RATIOS],
            s11: [T::ZERO; CANDIDATES + BANK_RATIOS],
            s22: [T::ZERO; CANDIDATES + BANK_RATIOS],
            m: zero,
            g1: zero,
            h2: zero,
            misfit: zero,
            c1: zero,
            c2: zero,
            cost: [T::INFINITY; CANDIDATES],
            selected: None,
            seen: 0,
            detector: ChangeDetector {
                recent: [Sample::default(); RECENT],
                head: 0,
                streak: 0,
                changes: 0,
            },
        }
    }

    /// Candidates (i, j) exist for i + m_lo + j < n_rates.
    #[inline]
    fn ratios_at(&self, i: usize) -> usize {
        self.n_rates
            .saturating_sub(i + self.m_lo + 1)
            .min(self.n_ratios)
    }

    /// The index of candidate (i + di, j + dj), if it exists.
    #[inline]
    fn index(&self, i: usize, j: usize, di: isize, dj: isize) -> Option<usize> {
        let i = i.checked_add_signed(di)?;
        let j = j.checked_add_signed(dj)?;
        (i < self.n_rates && j < self.ratios_at(i)).then(|| self.row_start[i] + j)
    }

    /// The grid position (i, j) of candidate `index`.
    fn position(&self, index: usize) -> (usize, usize) {
        let i = self.row_start[1..].partition_point(|&start| start <= index);
        (i, index - self.row_start[i])
    }

    /// One accepted sample with its prior error ξ against the current
    /// estimate: the change detector, then every candidate's update, then a
    /// new choice.
    fn update(&self, state: &mut BankState<T>, sample: Sample<T>, prior_error: T) -> BankUpdate<T> {
        // At zero slip every curve gives μ = 0, which the bank's origin
        // pseudo-sample already holds: the sample says nothing about the
        // shape, and in the statistics it only let the first fit of a run
        // from rest take any shape (the grid's first, optimum 9.8 m/s, for
        // one period). Accepted, not used.
        if sample.slip_velocity.abs() <= c::<T>(ZERO_SLIP) {
            return BankUpdate::Ignored;
        }
        // Change detection, on accepted samples only.
        let d = &mut state.detector;
        d.recent[d.head] = sample;
        d.head = (d.head + 1) % RECENT;
        let threshold = self.change_threshold;
        d.streak = if threshold > T::ZERO && prior_error.abs() > threshold {
            d.streak + 1
        } else {
            0
        };
        let change = d.streak >= self.change_samples;
        if change {
            d.streak = 0;
            d.changes = d.changes.saturating_add(1);
            // Forget the past (not the choice), replay the samples that
            // signalled the change (the last of them is this one), oldest
            // first.
            let n = self.change_samples as usize;
            let mut replayed = [Sample::default(); RECENT];
            for (k, s) in replayed[..n].iter_mut().enumerate() {
                *s = d.recent[(d.head + RECENT - n + k) % RECENT];
            }
            state.forget();
            for &s in &replayed[..n - 1] {
                self.pass::<false>(state, s);
            }
            self.pass::<true>(state, replayed[n - 1]);
            self.recompute_residuals(state, &replayed[..n]);
        } else {
            self.pass::<true>(state, sample);
        }
        let settled = state.detector.streak == 0;
        BankUpdate::Learnt {
            change,
            estimate: self.choose(state, settled),
        }
    }

    /// The sample's exponentials e^(−ρ_k v) and every candidate's p and q:
    /// a row of one rate i, with the rates i + m_lo + j after it, copied a
    /// whole row's width at a time (the next row overwrites the excess; the
    /// last row's lands in the padding, finite and never chosen). Returns
    /// the sample's μ̂ with the sign of its slip (the curve is odd: the fit
    /// is of (|v|, sign·μ̂)).
    fn prepare(&self, state: &mut BankState<T>, sample: Sample<T>) -> T {
        let v = sample.slip_velocity.abs();
        let n = self.n_rates;
        for (x, &rate) in state.exps[..n].iter_mut().zip(&self.rates[..n]) {
            *x = (-rate * v).exp();
        }
        for i in 0..n {
            let start = self.row_start[i];
            if start == self.row_start[i + 1] {
                break;
            }
            let (row, k) = (
                start..start + BANK_RATIOS,
                i + self.m_lo..i + self.m_lo + BANK_RATIOS,
            );
            state.p[row.clone()].fill(state.exps[i]);
            state.q[row].copy_from_slice(&state.exps[k]);
        }
        if sample.slip_velocity < T::ZERO {
            -sample.mu
        } else {
            sample.mu
        }
    }

    /// After a change (the statistics forgotten, the detector's samples
    /// replayed and a first estimate from c = 0): the statistics about the
    /// new c computed afresh from those samples, e = Σ λ^(n−i) r² and g,
    /// rather than recentred by e − Δᵀ(g + g_new) from Σ μ̂², the one step
    /// whose Δ is a whole c (its rounding, about ε·Σ μ̂², would otherwise
    /// decide between shapes that fit the few samples equally well); then
    /// every cost again.
    fn recompute_residuals(&self, state: &mut BankState<T>, samples: &[Sample<T>]) {
        let len = self.padded;
        for x in [&mut state.g1, &mut state.h2, &mut state.misfit] {
            x[..len].fill(T::ZERO);
        }
        let l = self.lambda;
        for &sample in samples {
            let y = self.prepare(state, sample);
            let (p, q) = (&state.p[..len], &state.q[..len]);
            let (c1, c2) = (&state.c1[..len], &state.c2[..len]);
            let (g1, h2) = (&mut state.g1[..len], &mut state.h2[..len]);
            let e = &mut state.misfit[..len];
            for j in 0..len {
                let (p, q) = (p[j], q[j]);
                let r = y - p * c1[j] + q * c2[j];
                g1[j] = l * g1[j] + p * r;
                h2[j] = l * h2[j] + q * r;
                e[j] = l * e[j] + r * r;
            }
        }
        // The step of this period was from c = 0.
        let (rho, w0) = (self.ridge, self.origin_weight);
        for j in 0..len {
            let (c1, c2) = (state.c1[j], state.c2[j]);
            let dn = c1 - c2;
            state.cost[j] = state.misfit[j] + w0 * dn * dn + rho * (c1 * c1 + c2 * c2);
        }
    }

    /// Adds one sample (v̂_s \[m/s\], μ̂ \[–\]) to every candidate's
    /// statistics, about its current coefficients, and if `ESTIMATE`, then
    /// gives every candidate its new coefficients and cost, in the same pass.
    ///
    /// The estimate: regularised cost
    /// J(c) = Σλ^(n−i)(μ̂ − φᵀc)² + w (c1 − c2)² + ρ‖c − c_prev‖², with the
    /// constant ridge ρ that bounds
    /// the covariance, towards the candidate's own previous coefficients:
    /// where the samples say nothing (the slip held at one point, so S is
    /// rank one and fading with λ), c stays where it was instead of sliding
    /// to the minimum-norm fit (a ridge towards 0 made the held-slip
    /// estimate degenerate within 4 s). No prior towards β₀: in the model's
    /// sloppy valley any lasting pull on c chooses the shape (a prior at
    /// dry's c = 1 makes a wet fit pick b → a). The pseudo-sample μ(0) = 0
    /// of weight w adds w (c1 − c2)² to the cost, in the data part (it is a
    /// measurement: no creep force at zero creep), so the hysteresis
    /// compares it too.
    ///
    /// About c_prev,
    /// J(c_prev + Δ) = e − 2Δᵀg + ΔᵀSΔ + w (dc + Δ1 − Δ2)² + ρ‖Δ‖², minimised
    /// by (S + R) Δ = g − w dc [1, −1] (dc = c1 − c2),
    /// solved in the coordinates s = (c1 + c2)/2, D = (c1 − c2)/2
    /// (c1 = s + D, c2 = s − D), where the pseudo-sample is diagonal (4w D²)
    /// and the 2 × 2 system is well conditioned whatever the precision:
    /// with u = p − q and v = p + q the regressors of s and D,
    /// S_uu = s11 + s22 − 2m, S_uv = s11 − s22, S_vv = s11 + s22 + 2m and
    /// A = [[S_uu + 2ρ, S_uv], [S_uv, S_vv + 4w + 2ρ]] (its determinant
    /// has no cancellation: S_uv² ≤ S_uu S_vv). Then c + Δ is projected, and
    /// the statistics are recentred on it.
    fn pass<const ESTIMATE: bool>(&self, state: &mut BankState<T>, sample: Sample<T>) {
        let y = self.prepare(state, sample);
        let n = self.n_rates;
        let l = self.lambda;
        state.yy = l * state.yy + y * y;
        state.weight = l * state.weight + T::ONE;
        state.seen = state.seen.saturating_add(1);
        for (d, &x) in state.diagonal[..n].iter_mut().zip(&state.exps[..n]) {
            *d = l * *d + x * x;
        }
        if ESTIMATE {
            // s11 and s22 of every candidate, copied like p and q.
            for i in 0..n {
                let start = self.row_start[i];
                if start == self.row_start[i + 1] {
                    break;
                }
                let (row, k) = (
                    start..start + BANK_RATIOS,
                    i + self.m_lo..i + self.m_lo + BANK_RATIOS,
                );
                state.s11[row.clone()].fill(state.diagonal[i]);
                state.s22[row].copy_from_slice(&state.diagonal[k]);
            }
        }
        let len = self.padded;
        let (rho, w0) = (self.ridge, self.origin_weight);
        let (two_rho, two_w) = (rho + rho, w0 + w0);
        let four_w_two_rho = two_w + two_w + two_rho;
        let [c_lo, c_hi] = self.projection.coefficient_range;
        let (p, q, rise) = (&state.p[..len], &state.q[..len], &self.rise[..len]);
        let (s11, s22) = (&state.s11[..len], &state.s22[..len]);
        let (m, g1, h2) = (
            &mut state.m[..len],
            &mut state.g1[..len],
            &mut state.h2[..len],
        );
        let (e, cost) = (&mut state.misfit[..len], &mut state.cost[..len]);
        let (c1, c2) = (&mut state.c1[..len], &mut state.c2[..len]);
        for j in 0..len {
            let (p, q) = (p[j], q[j]);
            let (c1_j, c2_j) = (c1[j], c2[j]);
            // The residual about the candidate's own coefficients.
            let r = y - p * c1_j + q * c2_j;
            let m_j = l * m[j] + p * q;
            let g1_j = l * g1[j] + p * r;
            let h2_j = l * h2[j] + q * r;
            let e_j = l * e[j] + r * r;
            m[j] = m_j;
            if !ESTIMATE {
                g1[j] = g1_j;
                h2[j] = h2_j;
                e[j] = e_j;
                continue;
            }
            let (s11_j, s22_j) = (s11[j], s22[j]);
            let sum = s11_j + s22_j;
            let s_uu = at_least(sum - (m_j + m_j), T::ZERO);
            let s_uv = s11_j - s22_j;
            let s_vv = sum + (m_j + m_j);
            // g = [g1, −h2] about c; h = g − W c in (s, D): h_s = g1 − h2,
            // h_D = g1 + h2 − 2w (c1 − c2).
            let h_s = g1_j - h2_j;
            let h_d = g1_j + h2_j - two_w * (c1_j - c2_j);
            let a_ss = s_uu + two_rho;
            let a_dd = s_vv + four_w_two_rho;
            let det = a_ss * a_dd - s_uv * s_uv;
            // A singular system (only without the pseudo-sample, in f32)
            // keeps c.
            let inv = if det > T::ZERO { T::ONE / det } else { T::ZERO };
            let ds = (a_dd * h_s - s_uv * h_d) * inv;
            let dd = (a_ss * h_d - s_uv * h_s) * inv;
            // The projection onto the physical set, for a grid shape:
            // c1, c2 in the coefficient range and c2 b ≥ rise·c1 a.
            let n1 = at_least(at_most(c1_j + ds + dd, c_hi), c_lo);
            let n2 = at_least(at_most(c2_j + ds - dd, c_hi), c_lo);
            let n2 = at_least(n2, rise[j] * n1);
            let (d1, d2) = (n1 - c1_j, n2 - c2_j);
            // Recentre on the new c: g ← g − SΔ, e ← e − Δᵀ(g + g_new).
            let g1_new = g1_j - s11_j * d1 + m_j * d2;
            let h2_new = h2_j - m_j * d1 + s22_j * d2;
            let e_new = at_least(e_j - d1 * (g1_j + g1_new) + d2 * (h2_j + h2_new), T::ZERO);
            let dn = n1 - n2;
            g1[j] = g1_new;
            h2[j] = h2_new;
            e[j] = e_new;
            c1[j] = n1;
            c2[j] = n2;
            cost[j] = e_new + w0 * dn * dn + rho * (d1 * d1 + d2 * d2);
        }
    }

    /// The choice after an estimating [`pass`](Self::pass): the least-cost
    /// candidate, or the one chosen last (hysteresis), refined; `None` if
    /// no candidate is finite. `settled`: no large prior error is pending
    /// (the change detector's streak is empty), so a poor fit of the kept
    /// candidate is not a change of surface the detector is about to handle.
    fn choose(&self, state: &mut BankState<T>, settled: bool) -> Option<BankEstimate<T>> {
        // The least cost: four running minima (a vector's worth), then the
        // first candidate that has it.
        let costs = &state.cost[..self.candidates];
        let mut lanes = [T::INFINITY; LANES];
        let mut chunks = costs.chunks_exact(LANES);
        for chunk in &mut chunks {
            for (low, &x) in lanes.iter_mut().zip(chunk) {
                *low = if x < *low { x } else { *low };
            }
        }
        let least = chunks
            .remainder()
            .iter()
            .chain(&lanes)
            .fold(T::INFINITY, |low, &x| if x < low { x } else { low });
        let mut chosen = costs.iter().position(|&x| x == least)?;
        // Hysteresis: keep the last choice unless the best is clearly better.
        // The ratio compares the data misfits, without the ridge's pull
        // (which would put a floor under every cost).
        if let Some(kept_index) = state.selected.filter(|_| state.seen >= self.warm_up) {
            let kept = self.data_misfit(state, kept_index);
            let fresh = self.data_misfit(state, chosen);
            // Leave it when clearly beaten, or when it fits badly in absolute
            // terms (RMS misfit per sample above switch_tolerance) and
            // another fits at least twice as well.
            let clearly = fresh < self.switch_ratio * kept - c::<T>(1e-9) * state.yy;
            let poor =
                settled && kept > self.switch_tolerance_sq * state.weight && fresh < T::HALF * kept;
            if kept.is_finite() && !clearly && !poor {
                chosen = kept_index;
            }
        }
        state.selected = Some(chosen);
        let (i, j) = self.position(chosen);
        Some(BankEstimate {
            beta: self.refine(state, i, j),
            covariance: self.covariance(state, chosen),
        })
    }

    /// The data misfit of candidate `index` at its coefficients, with the
    /// origin pseudo-sample: e + w (c1 − c2)².
    #[inline]
    fn data_misfit(&self, state: &BankState<T>, index: usize) -> T {
        let dc = state.c1[index] - state.c2[index];
        state.misfit[index] + self.origin_weight * dc * dc
    }

    /// (S + R)⁻¹ of candidate `index` in (c1, c2), with R the ridge ρI and
    /// the origin pseudo-sample w·[[1, −1], [−1, 1]]; computed as M A⁻¹ Mᵀ
    /// from the well-conditioned (s, D) form A (see [`pass`](Self::pass)),
    /// with c = M [s, D], M = [[1, 1], [1, −1]].
    fn covariance(&self, state: &BankState<T>, index: usize) -> [[T; 2]; 2] {
        let (s11, s22, m) = (state.s11[index], state.s22[index], state.m[index]);
        let (rho, w0) = (self.ridge, self.origin_weight);
        let four_w = (w0 + w0) + (w0 + w0);
        let a_ss = at_least(s11 + s22 - (m + m), T::ZERO) + rho + rho;
        let a_dd = s11 + s22 + (m + m) + four_w + rho + rho;
        let s_uv = s11 - s22;
        let det = a_ss * a_dd - s_uv * s_uv;
        // A⁻¹ = [[b11, b12], [b12, b22]].
        let (b11, b12, b22) = (a_dd / det, -s_uv / det, a_ss / det);
        let p12 = b11 - b22;
        [
            [b11 + (b12 + b12) + b22, p12],
            [p12, b11 - (b12 + b12) + b22],
        ]
    }

    /// Cost of candidate (i + di, j + dj), if it exists.
    #[inline]
    fn cost_at(&self, state: &BankState<T>, i: usize, j: usize, di: isize, dj: isize) -> Option<T> {
        self.index(i, j, di, dj).map(|k| state.cost[k])
    }

    /// One Newton step on the quadratic through the 3 × 3 costs around the
    /// best candidate (i, j), clamped to half a cell for the shape; c1, c2
    /// bilinear between the candidates around the refined point. Then the
    /// peak: the neighbours' peaks (v*, μ*) are extrapolated linearly to the
    /// unclamped step, and the shape is scaled and stretched to peak there.
    ///
    /// Why the peak: with c1 = c2 held by the origin pseudo-sample, v* =
    /// ln(b/a)/(b − a) depends on (a, b) alone, and the cost is far from
    /// quadratic over a cell of the sloppy valley: the Newton step runs
    /// 2–5 cells along it (wet-moving: (−2.0, +3.6), the truth at
    /// (+0.8, −1.2)), so clamped it misses the valley floor (v* 3.4 % off;
    /// free c1 ≠ c2 used to absorb this). Along the valley v* hardly
    /// changes, so the neighbours' peaks, nearly linear in (i, j), read at
    /// the unclamped step give the optimum to 0.05 % there. Tried and
    /// worse: a bilinear peak at the clamped step (3.6 %), the quadratic's
    /// minimum over the half-cell box (3.8 % on dry).
    fn refine(&self, state: &BankState<T>, i: usize, j: usize) -> [T; 4] {
        let j0 = state.cost[self.row_start[i] + j];
        let axis = |di: isize, dj: isize| -> Option<(T, T)> {
            let plus = self.cost_at(state, i, j, di, dj)?;
            let minus = self.cost_at(state, i, j, -di, -dj)?;
            Some(((plus - minus) * T::HALF, plus - T::TWO * j0 + minus))
        };
        let (gi, hi) = axis(1, 0).unwrap_or((T::ZERO, T::ZERO));
        let (gj, hj) = axis(0, 1).unwrap_or((T::ZERO, T::ZERO));
        let hij = match (
            self.cost_at(state, i, j, 1, 1),
            self.cost_at(state, i, j, 1, -1),
            self.cost_at(state, i, j, -1, 1),
            self.cost_at(state, i, j, -1, -1),
        ) {
            (Some(pp), Some(pm), Some(mp), Some(mm)) => (pp - pm - mp + mm) * T::HALF * T::HALF,
            _ => T::ZERO,
        };
        let det = hi * hj - hij * hij;
        let (di, dj) = if hi > T::ZERO && hj > T::ZERO && det > T::ZERO {
            ((hij * gj - hj * gi) / det, (hij * gi - hi * gj) / det)
        } else {
            (
                if hi > T::ZERO { -gi / hi } else { T::ZERO },
                if hj > T::ZERO { -gj / hj } else { T::ZERO },
            )
        };
        let step_i = if di.is_finite() { di } else { T::ZERO };
        let step_j = if dj.is_finite() { dj } else { T::ZERO };
        let (di, dj) = (
            step_i.clamp(-T::HALF, T::HALF),
            step_j.clamp(-T::HALF, T::HALF),
        );
        // Bilinear c between (i, j), (i + si, j), (i, j + sj), (i + si, j + sj).
        let si: isize = if di < T::ZERO { -1 } else { 1 };
        let sj: isize = if dj < T::ZERO { -1 } else { 1 };
        let at = |a: isize, b: isize| -> Option<[T; 2]> {
            self.index(i, j, a, b).map(|k| [state.c1[k], state.c2[k]])
        };
        let c00 = at(0, 0).unwrap_or([T::ONE; 2]);
        let (wi, wj) = (di.abs(), dj.abs());
        let (c10, c01, c11) = (at(si, 0), at(0, sj), at(si, sj));
        let (wi, wj) = (
            if c10.is_some() { wi } else { T::ZERO },
            if c01.is_some() { wj } else { T::ZERO },
        );
        let c10 = c10.unwrap_or(c00);
        let c01 = c01.unwrap_or(c00);
        let c11 = c11.unwrap_or(c00);
        let mut coeffs = [T::ZERO; 2];
        for (k, x) in coeffs.iter_mut().enumerate() {
            *x = (T::ONE - wi) * (T::ONE - wj) * c00[k]
                + wi * (T::ONE - wj) * c10[k]
                + (T::ONE - wi) * wj * c01[k]
                + wi * wj * c11[k];
        }
        let di = if wi > T::ZERO { di } else { T::ZERO };
        let dj = if wj > T::ZERO { dj } else { T::ZERO };
        let ki = c::<T>(i as f64) + di;
        let km = c::<T>((i + self.m_lo + j) as f64) + di + dj;
        let a = self.rate_lo * (ki * self.ln_step).exp();
        let b = self.rate_lo * (km * self.ln_step).exp();
        let mut beta = [coeffs[0], coeffs[1], a, b];
        // The peak: the 3 × 3 candidates' peaks (v*, μ*) are smooth and
        // nearly linear in (i, j), so it is extrapolated linearly to the
        // unclamped Newton step; the refined shape (b/a, c2/c1) is then
        // scaled and stretched to put its peak there.
        if let Some(p00) = self.peak_at(state, i, j, 0, 0) {
            let grad = |di: isize, dj: isize| -> (T, T) {
                match (
                    self.peak_at(state, i, j, di, dj),
                    self.peak_at(state, i, j, -di, -dj),
                ) {
                    (Some(p), Some(m)) => ((p.0 - m.0) * T::HALF, (p.1 - m.1) * T::HALF),
                    (Some(p), None) => (p.0 - p00.0, p.1 - p00.1),
                    (None, Some(m)) => (p00.0 - m.0, p00.1 - m.1),
                    (None, None) => (T::ZERO, T::ZERO),
                }
            };
            let (gvi, gmi) = grad(1, 0);
            let (gvj, gmj) = grad(0, 1);
            // At most a quarter cell's change along both axes: noise-free,
            // the correction from the best candidate's peak needs at most
            // 0.11 of it (a model of 40 shapes, b/a in [1.8, 2.7]); with
            // noise the Newton step is noisy, and half a cell let the
            // noisy test's dry v* err by 8 % (a quarter: 3.5 %, an eighth:
            // 1.3 % but too near the 0.11).
            let quarter = T::HALF * T::HALF;
            let (dv, dm) = (
                quarter * (gvi.abs() + gvj.abs()),
                quarter * (gmi.abs() + gmj.abs()),
            );
            let v_star = p00.0 + (gvi * step_i + gvj * step_j).clamp(-dv, dv);
            let mu_star = p00.1 + (gmi * step_i + gmj * step_j).clamp(-dm, dm);
            let [c1, c2, a, b] = beta;
            let (r, k) = (b / a, c2 / c1);
            let lr = (r * k).ln();
            if v_star > T::ZERO && mu_star > T::ZERO && r > T::ONE && lr > T::ZERO && lr.is_finite()
            {
                let a = lr / (v_star * (r - T::ONE));
                let b = r * a;
                let c1 = mu_star / ((-a * v_star).exp() - k * (-b * v_star).exp());
                let fitted = [c1, k * c1, a, b];
                if fitted.iter().all(|x| x.is_finite() && *x > T::ZERO) {
                    beta = fitted;
                }
            }
        }
        self.projection.apply(&mut beta);
        beta
    }

    /// The peak of candidate (i + di, j + dj), if it exists and has one.
    fn peak_at(
        &self,
        state: &BankState<T>,
        i: usize,
        j: usize,
        di: isize,
        dj: isize,
    ) -> Option<(T, T)> {
        let k = self.index(i, j, di, dj)?;
        let (ii, jj) = (i.wrapping_add_signed(di), j.wrapping_add_signed(dj));
        let (c1, c2) = (state.c1[k], state.c2[k]);
        Self::peak_of(c1, c2, self.rates[ii], self.rates[ii + self.m_lo + jj])
    }

    /// The peak (v*, μ*) of c1 e^(−a v) − c2 e^(−b v), if the parameters are
    /// a physical curve ([`DoubleExponential::new`]) and the peak is finite
    /// and positive.
    fn peak_of(c1: T, c2: T, a: T, b: T) -> Option<(T, T)> {
        let peak = DoubleExponential::new(c1, c2, a, b).ok()?.peak();
        let (v, mu) = (peak.slip_velocity, peak.mu);
        (v.is_finite() && mu.is_finite() && mu > T::ZERO).then_some((v, mu))
    }
}

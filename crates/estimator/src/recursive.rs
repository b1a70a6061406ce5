//! The recursive fitters of the paper, (11)–(19) as corrected by model
//! §5.1: [`RecursiveRls`], the extended RLS over all of β
//! ([`RlsVariant::Full`](crate::RlsVariant::Full)) or the plain, exact RLS of
//! (c1, c2) with a, b fixed at β_0's
//! ([`RlsVariant::Linear`](crate::RlsVariant::Linear)), configured by
//! [`RecursiveRlsConfig`]. Its state is β and P (at most 4 × 4): none of the
//! bank's memory.
//!
//! # The extended recursion
//!
//! The model μ = c1 e^(−a v) − c2 e^(−b v) is non-linear in a and b, so the
//! regressor is the gradient of μ at the previous estimate (extended, or
//! recursive Gauss–Newton, RLS):
//!
//! ```text
//! φ_k = ∂μ/∂β(β_{k−1}, v̂_k) = [e^(−a v), −e^(−b v), −c1 v e^(−a v), c2 v e^(−b v)]
//! π_k = P_{k−1} φ_k                                    (16)
//! g_k = π_k / (λ + φ_kᵀ π_k)                           (17)
//! P_k = (P_{k−1} − g_k π_kᵀ) / λ  (+ q I, trace bound) (15)
//! ξ_k = μ̂_k − μ(β_{k−1}, v̂_k)                         (18)
//! β_k = Proj(β_{k−1} + g_k ξ_k)                        (19)
//! ```
//!
//! with P_0 = I/σ, which minimises (14) Σ λ^(n−i) ε_i² + σ λⁿ ‖β − β_0‖²
//! (the paper's ‖β‖² with its β_0 = 0; from a non-zero β_0 the
//! regularisation pulls towards β_0). (15) uses g πᵀ = g φᵀ P, exact for a
//! symmetric P, and is evaluated on the upper triangle and mirrored, so P is
//! symmetric bit for bit.
//!
//! # What the plain recursion lacks, and what is added
//!
//! - **Initial estimate.** The paper's β_0 = 0 gives φ = [1, −1, 0, 0]
//!   forever (a and b never move). β_0 is a preset (dry by default) or any
//!   physical set ([`InitialEstimate`](crate::InitialEstimate)).
//! - **Covariance bound: trace bound plus a floor.** With λ < 1 and a slip
//!   held still, P grows as λ^(−k) in the unexcited directions. After every
//!   update, P ← P + q I (`covariance_floor`, a random-walk model of β, a
//!   Kalman filter's process noise Q = q I) and then, if tr P exceeds
//!   `trace_bound`, P ← P · trace_bound / tr P. The trace bound keeps every
//!   eigenvalue ≤ trace_bound, so the gain stays bounded after a long quiet
//!   spell; the floor keeps every eigenvalue ≥ about q, so P stays
//!   positive definite in floating point and the condition number ≤
//!   trace_bound/q. Chosen over directional forgetting because it costs one
//!   trace and one scaling, keeps the plain RLS equations (so the tests can
//!   compare with them), and bounds P from both sides whatever the
//!   excitation; directional forgetting bounds P only from above and needs
//!   more tuning.
//! - **Projection** onto the physical set of model §3.1 after every update,
//!   with margins ([`Projection`](crate::Projection)): each of c1, c2 clamped to
//!   `coefficient_range`, a and b to `rate_range`, then b ≥ `rate_ratio`·a
//!   (b raised), then c2 b ≥ `rise_ratio`·c1 a (c2 raised, or c1 lowered if
//!   c2 would exceed its range). The result is always a valid
//!   [`DoubleExponential`] whose peak is at v_s* ≥ ln(rise_ratio)/(b − a) > 0.
//! - **Rejection** (counted, [`Rejection`]) of a sample that is not finite,
//!   whose slip or μ lies outside `slip_range` / `mu_range`, whose prior
//!   error exceeds `max_prior_error`, or whose update would not be finite.
//!   A rejected sample changes neither β nor P.
//! - **The paper's one-sided prior error** (18) is `one_sided_error`, off by
//!   default: it keeps ξ only when positive, so the fitted curve can only
//!   rise at the sampled slips; it cannot follow a drop in adhesion (dry →
//!   wet) at all. Kept to reproduce the paper, not for use.
//!
//! # The linear variant
//!
//! [`RlsVariant::Linear`](crate::RlsVariant::Linear) fixes a and b at β_0's
//! and estimates (c1, c2) only, with the exact regressor
//! [e^(−a v), −e^(−b v)]: μ is linear in (c1, c2), so this is plain RLS,
//! exact (the structure of Table 1, whose surfaces differ only in scale).
//! P is then 2 × 2 and the a, b rows of [`RecursiveRls::covariance`] are
//! zero.

use antislip_adhesion::{DoubleExponential, Real};
use nalgebra::{SMatrix, SVector};

use crate::error::{ConfigError, check};
use crate::fit::{
    CommonConfig, Rejection, RejectionCounts, RlsDiagnostics, Tally, UpdateStatus,
    initial_covariance,
};
use crate::float::{Float, c};
use crate::sample::Sample;

/// Configuration of the recursive fitters (`variant = "full"` or
/// `"linear"` in a TOML `[estimator.rls]` table): the shared settings and
/// the recursion's own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecursiveRlsConfig<T> {
    /// The settings every fitter takes (forgetting, β_0, gates, trace bound
    /// and floor, projection).
    pub common: CommonConfig<T>,
    /// Regularisation σ = [σ_c1, σ_c2, σ_a, σ_b] \[–\], each > 0: P_0 =
    /// diag(1/σ) (14), the paper's σ I generalised to one weight per
    /// parameter; default [1, 1, 1, 1] (the linear variant reads the first
    /// two).
    pub regularisation: [T; 4],
    /// The paper's one-sided prior error (18): ξ ← max(ξ, 0); default false.
    pub one_sided_error: bool,
}

impl<T: Real> Default for RecursiveRlsConfig<T> {
    fn default() -> Self {
        Self {
            common: CommonConfig::default(),
            regularisation: [c(1.0); 4],
            one_sided_error: false,
        }
    }
}

impl<T: Real> RecursiveRlsConfig<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.common.validate()?;
        for (i, name) in [
            "rls.regularisation[0]",
            "rls.regularisation[1]",
            "rls.regularisation[2]",
            "rls.regularisation[3]",
        ]
        .into_iter()
        .enumerate()
        {
            check::positive(name, self.regularisation[i].to_f64())?;
        }
        self.common.validate_initial()?;
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Covariance<T: Float> {
    /// The extended RLS's P over [c1, c2, a, b].
    Full(SMatrix<T, 4, 4>),
    /// The linear RLS's P over (c1, c2).
    Linear(SMatrix<T, 2, 2>),
}

/// The outcome of one covariance step.
struct Step<T: Float, const N: usize> {
    gain: SVector<T, N>,
    trace: T,
    clipped: bool,
}

/// (15)–(17) with the floor and the trace bound, on a copy of P; `None` if
/// the result would not be finite or positive on the diagonal.
#[inline]
fn covariance_step<T: Float, const N: usize>(
    p: &SMatrix<T, N, N>,
    phi: &SVector<T, N>,
    lambda: T,
    inv_lambda: T,
    floor: T,
    trace_bound: T,
) -> Option<(SMatrix<T, N, N>, Step<T, N>)> {
    let pi: SVector<T, N> = p * phi;
    let denominator = lambda + phi.dot(&pi);
    if !(denominator.is_finite() && denominator > T::ZERO) {
        return None;
    }
    let inv_d = T::ONE / denominator;
    let gain = pi * inv_d;
    let mut next = SMatrix::<T, N, N>::zeros();
    let mut trace = T::ZERO;
    for i in 0..N {
        for j in i..N {
            let x = (p[(i, j)] - pi[i] * pi[j] * inv_d) * inv_lambda;
            next[(i, j)] = x;
            next[(j, i)] = x;
        }
        next[(i, i)] += floor;
        trace += next[(i, i)];
    }
    let clipped = trace > trace_bound;
    if clipped {
        next *= trace_bound / trace;
        trace = trace_bound;
    }
    let ok = trace.is_finite() && (0..N).all(|i| next[(i, i)] > T::ZERO);
    ok.then_some((
        next,
        Step {
            gain,
            trace,
            clipped,
        },
    ))
}

/// The recursive fitter of β = [c1, c2, a, b]: the extended RLS (`full`) or
/// the linear one; see the module documentation.
///
/// ```
/// use antislip_adhesion::{AdhesionCurve, Preset};
/// use antislip_estimator::{RecursiveRlsConfig, RecursiveRls, Sample};
///
/// let truth = Preset::Wet.curve::<f64>();
/// let mut config = RecursiveRlsConfig::default(); // from dry
/// config.common.trace_bound = 1e6;
/// let mut rls = RecursiveRls::full(config)?;
/// for k in 0..5000 {
///     let v = 0.05 + 1.16 * (f64::from(k % 32) / 32.0); // the rising part
///     assert!(rls.update(Sample::new(v, truth.mu(v))).status.is_accepted());
/// }
/// assert!((rls.curve().peak().slip_velocity - truth.peak().slip_velocity).abs() < 1e-6);
/// # Ok::<(), antislip_estimator::ConfigError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RecursiveRls<T: Float> {
    config: RecursiveRlsConfig<T>,
    /// 1/λ.
    inv_lambda: T,
    /// The estimate β, always a physical curve (projected, validated).
    curve: DoubleExponential<T>,
    covariance: Covariance<T>,
    tally: Tally<T>,
}

impl<T: Float> RecursiveRls<T> {
    /// The extended RLS over all of β: validates `config` and starts from
    /// β_0 and P_0 = diag(1/σ) (scaled down to the trace bound if tr P_0
    /// exceeds it).
    ///
    /// # Errors
    /// [`ConfigError`] from [`RecursiveRlsConfig::validate`].
    pub fn full(config: RecursiveRlsConfig<T>) -> Result<Self, ConfigError> {
        Self::new(config, Covariance::Full(SMatrix::zeros()))
    }

    /// The linear RLS of (c1, c2), a and b fixed at β_0's; otherwise as
    /// [`full`](Self::full).
    ///
    /// # Errors
    /// [`ConfigError`] from [`RecursiveRlsConfig::validate`].
    pub fn linear(config: RecursiveRlsConfig<T>) -> Result<Self, ConfigError> {
        Self::new(config, Covariance::Linear(SMatrix::zeros()))
    }

    fn new(config: RecursiveRlsConfig<T>, shape: Covariance<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let curve = config.common.initial.curve()?;
        let mut rls = Self {
            config,
            inv_lambda: T::ONE / config.common.forgetting,
            curve,
            covariance: shape,
            tally: Tally::new(T::ZERO),
        };
        rls.reset_covariance();
        Ok(rls)
    }

    /// The configuration.
    pub fn config(&self) -> &RecursiveRlsConfig<T> {
        &self.config
    }

    /// Whether this is the extended RLS over all of β (else the linear one).
    pub fn is_full(&self) -> bool {
        matches!(self.covariance, Covariance::Full(_))
    }

    /// Restarts from β_0 and P_0, clearing the counters.
    pub fn reset(&mut self) {
        // Validated in `new`.
        if let Ok(curve) = self.config.common.initial.curve() {
            self.curve = curve;
        }
        self.reset_covariance();
        self.tally.accepted = 0;
        self.tally.rejections = RejectionCounts::default();
    }

    /// Resets P to P_0 = diag(1/σ) (bounded), keeping β: restarts the
    /// adaptation from the current estimate, e.g. after a detected surface
    /// change.
    pub fn reset_covariance(&mut self) {
        let (sigma, bound) = (&self.config.regularisation, self.config.common.trace_bound);
        let trace = match &mut self.covariance {
            Covariance::Full(p) => {
                let (diagonal, trace) = initial_covariance::<T, 4>(sigma, bound);
                *p = SMatrix::from_diagonal(&SVector::from(diagonal));
                trace
            }
            Covariance::Linear(p) => {
                let (diagonal, trace) = initial_covariance::<T, 2>(sigma, bound);
                *p = SMatrix::from_diagonal(&SVector::from(diagonal));
                trace
            }
        };
        self.tally.last_trace = trace;
    }

    /// Restarts the recursion from `beta` (projected onto the physical set;
    /// ignored if not finite) with P = P_0, keeping the counters.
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

    /// P as a 4 × 4 array over [c1, c2, a, b]; zero a, b rows and columns
    /// for the linear variant.
    pub fn covariance(&self) -> [[T; 4]; 4] {
        let mut out = [[T::ZERO; 4]; 4];
        match &self.covariance {
            Covariance::Full(p) => {
                for (i, row) in out.iter_mut().enumerate() {
                    for (j, x) in row.iter_mut().enumerate() {
                        *x = p[(i, j)];
                    }
                }
            }
            Covariance::Linear(p) => {
                for (i, row) in out.iter_mut().take(2).enumerate() {
                    for (j, x) in row.iter_mut().take(2).enumerate() {
                        *x = p[(i, j)];
                    }
                }
            }
        }
        out
    }

    /// tr P \[–\].
    pub fn covariance_trace(&self) -> T {
        self.tally.last_trace
    }

    /// Samples accepted since construction or [`reset`](Self::reset).
    pub fn accepted(&self) -> u32 {
        self.tally.accepted
    }

    /// Samples rejected since construction or reset, per reason.
    pub fn rejections(&self) -> RejectionCounts {
        self.tally.rejections
    }

    /// Diagnostics for a period without a sample (β and P unchanged).
    pub fn idle_diagnostics(&self) -> RlsDiagnostics<T> {
        self.tally.idle()
    }

    /// One step of (15)–(19) with `sample`; infallible (a bad sample is
    /// rejected and reported, see [`Rejection`]).
    pub fn update(&mut self, sample: Sample<T>) -> RlsDiagnostics<T> {
        let cfg = &self.config;
        let (prior_error, gradient) = match cfg.common.admit(&self.curve, sample) {
            Ok(x) => x,
            Err((reason, prior_error)) => return self.tally.reject(reason, prior_error),
        };
        let xi = if cfg.one_sided_error {
            prior_error.max(T::ZERO)
        } else {
            prior_error
        };
        let common = &cfg.common;
        let (lambda, floor, bound) = (
            common.forgetting,
            common.covariance_floor,
            common.trace_bound,
        );
        let inv_lambda = self.inv_lambda;
        let mut beta = self.curve.to_array();
        // P is written only when the whole step is finite and β physical.
        let outcome = match &mut self.covariance {
            Covariance::Full(p) => {
                let phi = SVector::<T, 4>::from(gradient);
                covariance_step(p, &phi, lambda, inv_lambda, floor, bound).and_then(
                    |(next, step)| {
                        for (x, g) in beta.iter_mut().zip(step.gain.iter()) {
                            *x += *g * xi;
                        }
                        beta.iter().all(|x| x.is_finite()).then(|| {
                            *p = next;
                            (step.trace, step.clipped, step.gain.dot(&step.gain))
                        })
                    },
                )
            }
            Covariance::Linear(p) => {
                // a, b fixed: the exact regressor of (c1, c2).
                let phi = SVector::<T, 2>::new(gradient[0], gradient[1]);
                covariance_step(p, &phi, lambda, inv_lambda, floor, bound).and_then(
                    |(next, step)| {
                        beta[0] += step.gain[0] * xi;
                        beta[1] += step.gain[1] * xi;
                        (beta[0].is_finite() && beta[1].is_finite()).then(|| {
                            *p = next;
                            (step.trace, step.clipped, step.gain.dot(&step.gain))
                        })
                    },
                )
            }
        };
        let Some((trace, clipped, gain_norm)) = outcome else {
            return self.tally.reject(Rejection::Numerical, prior_error);
        };
        let projected = self.config.common.projection.apply(&mut beta);
        // Projected, so physical; a failure would be a numerical one.
        let Ok(curve) = DoubleExponential::from_array(beta) else {
            return self.tally.reject(Rejection::Numerical, prior_error);
        };
        self.curve = curve;
        self.tally.last_trace = trace;
        self.tally.accept();
        RlsDiagnostics {
            status: UpdateStatus::Accepted,
            prior_error,
            gain_norm: gain_norm.sqrt(),
            covariance_trace: trace,
            covariance_clipped: clipped,
            projected,
            change_detected: false,
            accepted: self.tally.accepted,
            rejected: self.tally.rejections.total(),
        }
    }
}

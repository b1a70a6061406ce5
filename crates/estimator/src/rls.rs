//! Recursive least squares of the double-exponential curve, the paper's
//! (11)–(19) as corrected by model §5.1, in three variants behind one
//! [`Rls`]:
//!
//! - [`RlsVariant::Full`]: the extended RLS over β = [c1, c2, a, b] that
//!   model §5.1 specifies (below);
//! - [`RlsVariant::Linear`]: plain, exact RLS of (c1, c2) with a, b fixed;
//! - [`RlsVariant::Bank`] (default): the linear RLS run for every (a, b) of
//!   a grid at once, the least-cost candidate refined between grid points
//!   ([`BankConfig`]), with change detection.
//!
//! # Why the default is the bank
//!
//! The double exponential is sloppy: for a slip sweep over the rising part
//! the information matrix Σ φφᵀ has eigenvalues from about 1 down to 1e-7
//! (c and b − a trade off; as b → a the curve tends to K·v·e^(−a v)). The
//! extended RLS, a Gauss–Newton step per sample, converges exactly from
//! nearby (this crate's tests recover every preset's β to 1e-8 from the
//! rising part, noise-free, in 80 s of samples), but after a change of
//! surface it wanders along that valley: with the moving-optimum presets,
//! dry → wet, noise-free and a slip sweep over both peaks, it needed 55 to
//! 230 samples (0.9–3.7 s) to come within 5 % of the new optimum, or never,
//! for every λ in [0.8, 0.95] and trace bound in [10, 1e4] tried (the tests
//! keep one such run). The bank has no valley to cross: each candidate's fit
//! is exact linear RLS and the choice among them is global, so it follows
//! the same change in 3 samples (48 ms) with its change detector, and in
//! about 30 (0.48 s) on forgetting alone at λ = 0.85.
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
//!   physical set ([`InitialEstimate`]).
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
//!   with margins ([`Projection`]): each of c1, c2 clamped to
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
//! # The linear variant and the bank
//!
//! [`RlsVariant::Linear`] fixes a and b at β_0's and estimates (c1, c2)
//! only, with the exact regressor [e^(−a v), −e^(−b v)]: μ is linear in
//! (c1, c2), so this is plain RLS, exact (the structure of Table 1, whose
//! surfaces differ only in scale). P is then 2 × 2 and the a, b rows of
//! [`Rls::covariance`] are zero.
//!
//! The bank ([`RlsVariant::Bank`]) runs that exact recursion for each (a, b)
//! of a grid (see [`BankConfig`] for the grid and the refinement), with a
//! constant ridge (`bank.ridge`) on each candidate's information matrix
//! instead of P's trace bound and floor, and no pull towards β_0 (in the
//! sloppy valley any pull on c picks the shape), computed in `T` (f32
//! natively) with statistics recentred on each candidate's coefficients so
//! that f32 ranks the candidates as f64 does. Its change detector (part of
//! the bank): `change_samples` consecutive prior errors above
//! `change_threshold` clear the statistics and replay those samples. The
//! shared rejection, projection and diagnostics apply; `gain_norm` is
//! ‖Δβ‖/|ξ| there, and the reported covariance is (S + R)⁻¹ of the chosen
//! candidate, scaled to the trace bound, plus the covariance floor.

use antislip_adhesion::{DoubleExponential, Preset, Real};
use nalgebra::{SMatrix, SVector};

use crate::bank::{Bank, BankConfig, BankState, BankUpdate, RECENT};
use crate::error::{ConfigError, check};
use crate::float::{Float, c};
use crate::projection::Projection;
use crate::sample::Sample;

/// Which parameters the RLS estimates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum RlsVariant {
    /// All of β = [c1, c2, a, b], extended RLS with the gradient regressor.
    Full,
    /// (c1, c2) with a, b fixed at the initial estimate's: plain, exact RLS.
    Linear,
    /// A bank of linear RLS over a grid of (a, b), the least-cost candidate
    /// refined between grid points (see [`BankConfig`]): global over the
    /// grid, so it follows a change of surface in a window's worth of
    /// samples where the extended RLS takes hundreds.
    #[default]
    Bank,
}

/// The initial estimate β_0: a named preset or explicit [c1, c2, a, b].
///
/// In a TOML table either `initial = "dry"` or
/// `initial = [1.0, 1.0, 0.54, 1.2]`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        untagged,
        expecting = "a preset name (\"dry\", \"wet\", \"ice\", \"dry-moving\", \"wet-moving\", \"ice-moving\") or [c1, c2, a, b]"
    )
)]
pub enum InitialEstimate<T> {
    /// A preset of the adhesion crate (`"dry"`, `"wet-moving"`, …).
    Preset(Preset),
    /// β_0 = [c1 \[–\], c2 \[–\], a \[s/m\], b \[s/m\]]; must be physical.
    Parameters([T; 4]),
}

impl<T: Real> InitialEstimate<T> {
    /// The validated curve.
    ///
    /// # Errors
    /// [`ConfigError::InitialEstimate`] if the parameters are not physical.
    pub fn curve(&self) -> Result<DoubleExponential<T>, ConfigError> {
        match *self {
            Self::Preset(p) => Ok(p.curve()),
            Self::Parameters(beta) => Ok(DoubleExponential::from_array(beta)?),
        }
    }
}

impl<T> Default for InitialEstimate<T> {
    fn default() -> Self {
        Self::Preset(Preset::Dry)
    }
}

/// Configuration of the RLS. Every default is documented on its field; the
/// forgetting factor, regularisation and trace bound were tuned on the
/// step-change and noise tests of this crate (16 ms samples, σ_μ = 0.002).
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
pub struct RlsConfig<T> {
    /// Parameters estimated; default [`RlsVariant::Bank`] (the one that meets
    /// the paper's 0.5 s claim on a moving optimum, see the crate README).
    pub variant: RlsVariant,
    /// Forgetting factor λ \[–\], in (0, 1]; default 0.95 (memory
    /// h/(1 − λ) = 0.32 s at 16 ms; the change detector, not the forgetting,
    /// makes a change of surface be followed within a few samples).
    pub forgetting: T,
    /// Regularisation σ = [σ_c1, σ_c2, σ_a, σ_b] \[–\], each > 0: P_0 =
    /// diag(1/σ) (14), the paper's σ I generalised to one weight per
    /// parameter; default [1, 1, 1, 1].
    pub regularisation: [T; 4],
    /// Initial estimate β_0; default the dry preset.
    pub initial: InitialEstimate<T>,
    /// Upper bound of tr P \[–\], > 0 (P has the units of β², mixed; β's
    /// entries are all of order 1); default 1e6 for f64, 1e3 for f32. The
    /// model is sloppy (the information of a sweep over the rising part has
    /// eigenvalues from about 1 down to 1e-7), so a small bound freezes the
    /// poorly seen directions. For the bank it bounds the reported
    /// covariance only (scaled down to it; the bank's own regularisation is
    /// `bank.ridge`).
    pub trace_bound: T,
    /// q ≥ 0, added to P's diagonal after every accepted update (its
    /// eigenvalue floor, see the module docs); default 1e-8 for f64 and
    /// 1e-3 for f32 (about 50 and 10 times the rounding of P at the default
    /// trace bound in each precision). For the bank, added to the diagonal of
    /// the reported covariance, after its scaling to the trace bound (which
    /// keeps it positive definite in f32).
    pub covariance_floor: T,
    /// The paper's one-sided prior error (18): ξ ← max(ξ, 0); default false.
    pub one_sided_error: bool,
    /// Accepted slip velocities [min, max] \[m/s\]; default [0, 10] (braking,
    /// up to the search range's end). A negative minimum admits a wheel
    /// faster than the vehicle (the curve's odd extension).
    #[cfg_attr(feature = "serde", serde(rename = "slip_range_m_s"))]
    pub slip_range: [T; 2],
    /// Accepted adhesion coefficients [min, max] \[–\]; default [−0.1, 1]
    /// (steel on steel stays below about 0.6; the negative margin admits
    /// noise near zero slip).
    pub mu_range: [T; 2],
    /// Largest accepted |prior error| |ξ| \[–\], > 0 (∞ disables the gate);
    /// default 0.5, more than any surface change between Table 1's curves.
    pub max_prior_error: T,
    /// Change detection threshold of the bank \[–\], ≥ 0 (0 disables): after
    /// `change_samples` consecutive accepted samples with |ξ| above it, the
    /// bank forgets its past (a change of surface): it clears its statistics
    /// and replays those samples. Default 0.02, ten times the noise the
    /// crate is tested with and a fifth of the prior error after Table 1's
    /// dry → wet. Not used by the other variants: resetting P there (tried)
    /// makes the far-from-converged extended and linear RLS reset again and
    /// again instead of converging.
    pub change_threshold: T,
    /// Consecutive large prior errors that signal a change, in [1, 8];
    /// default 3.
    pub change_samples: u32,
    /// The physical set and its margins.
    pub projection: Projection<T>,
    /// The shape grid of [`RlsVariant::Bank`] (unused by the others).
    pub bank: BankConfig<T>,
}

impl<T: Real> Default for RlsConfig<T> {
    fn default() -> Self {
        let single = T::EPSILON.to_f64() > 1e-10;
        Self {
            variant: RlsVariant::Bank,
            forgetting: c(0.95),
            regularisation: [c(1.0); 4],
            initial: InitialEstimate::Preset(Preset::Dry),
            trace_bound: c(if single { 1e3 } else { 1e6 }),
            covariance_floor: c(if single { 1e-3 } else { 1e-8 }),
            one_sided_error: false,
            slip_range: [c(0.0), c(10.0)],
            mu_range: [c(-0.1), c(1.0)],
            max_prior_error: c(0.5),
            change_threshold: c(0.02),
            change_samples: 3,
            projection: Projection::default(),
            bank: BankConfig::default(),
        }
    }
}

impl<T: Real> RlsConfig<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::range(
            "rls.forgetting",
            self.forgetting.to_f64(),
            "in (0, 1]",
            |x| x > 0.0 && x <= 1.0,
        )?;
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
        check::positive("rls.trace_bound", self.trace_bound.to_f64())?;
        check::range(
            "rls.covariance_floor",
            self.covariance_floor.to_f64(),
            "≥ 0",
            |x| x >= 0.0,
        )?;
        check::relation(
            self.covariance_floor.to_f64() * 4.0 < self.trace_bound.to_f64(),
            "rls: 4·covariance_floor < trace_bound",
            "P's trace is held below the bound and each of its 4 eigenvalues above the floor",
        )?;
        let [s_lo, s_hi] = self.slip_range.map(Real::to_f64);
        check::finite("rls.slip_range_m_s[0]", s_lo)?;
        check::finite("rls.slip_range_m_s[1]", s_hi)?;
        check::relation(
            s_lo < s_hi,
            "rls.slip_range_m_s[0] < rls.slip_range_m_s[1]",
            "the samples accepted lie between the two",
        )?;
        let [m_lo, m_hi] = self.mu_range.map(Real::to_f64);
        check::finite("rls.mu_range[0]", m_lo)?;
        check::finite("rls.mu_range[1]", m_hi)?;
        check::relation(
            m_lo < m_hi,
            "rls.mu_range[0] < rls.mu_range[1]",
            "the samples accepted lie between the two",
        )?;
        let gate = self.max_prior_error.to_f64();
        if gate.is_nan() || gate <= 0.0 {
            return Err(check::out_of_range(
                "rls.max_prior_error",
                gate,
                "> 0 (∞ disables the gate)",
            ));
        }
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
        self.projection.validate()?;
        if self.variant == RlsVariant::Bank {
            self.bank.validate(&self.projection)?;
        }
        let beta = self.initial.curve()?.to_array();
        check::relation(
            self.projection.contains(&beta),
            "rls.initial inside rls.projection's physical set",
            "every update is projected onto that set, so the estimate must start in it",
        )?;
        Ok(())
    }
}

/// Why a sample was rejected (it changed neither β nor P).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Rejection {
    /// The slip velocity or μ is NaN or infinite.
    NotFinite,
    /// The slip velocity lies outside `slip_range`.
    SlipOutOfRange,
    /// μ lies outside `mu_range`.
    MuOutOfRange,
    /// |ξ| exceeds `max_prior_error`.
    PriorErrorTooLarge,
    /// The update would make β or P non-finite, or P's diagonal non-positive.
    Numerical,
}

/// What happened to one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum UpdateStatus {
    /// Used: β and P were updated.
    Accepted,
    /// Not used, for the reason given.
    Rejected(Rejection),
    /// There was no sample this period (the measurement was still settling).
    #[default]
    NoSample,
}

impl UpdateStatus {
    /// The sample was used.
    pub fn is_accepted(self) -> bool {
        self == Self::Accepted
    }
}

/// Counts of rejected samples, per reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RejectionCounts {
    /// [`Rejection::NotFinite`].
    pub not_finite: u32,
    /// [`Rejection::SlipOutOfRange`].
    pub slip_out_of_range: u32,
    /// [`Rejection::MuOutOfRange`].
    pub mu_out_of_range: u32,
    /// [`Rejection::PriorErrorTooLarge`].
    pub prior_error_too_large: u32,
    /// [`Rejection::Numerical`].
    pub numerical: u32,
}

impl RejectionCounts {
    /// All rejections.
    pub fn total(&self) -> u32 {
        self.not_finite
            .saturating_add(self.slip_out_of_range)
            .saturating_add(self.mu_out_of_range)
            .saturating_add(self.prior_error_too_large)
            .saturating_add(self.numerical)
    }

    fn count(&mut self, reason: Rejection) {
        let n = match reason {
            Rejection::NotFinite => &mut self.not_finite,
            Rejection::SlipOutOfRange => &mut self.slip_out_of_range,
            Rejection::MuOutOfRange => &mut self.mu_out_of_range,
            Rejection::PriorErrorTooLarge => &mut self.prior_error_too_large,
            Rejection::Numerical => &mut self.numerical,
        };
        *n = n.saturating_add(1);
    }
}

/// Everything worth logging about one RLS update.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[must_use]
pub struct RlsDiagnostics<T> {
    /// Accepted, or rejected and why.
    pub status: UpdateStatus,
    /// Prior error ξ = μ̂ − μ(β_{k−1}, v̂) \[–\] (18), before the one-sided
    /// option; 0 when the sample was not finite or out of range.
    pub prior_error: T,
    /// ‖g‖₂, the Euclidean norm of the gain (17) [units of β per unit μ];
    /// for the bank, the effective gain ‖β_k − β_{k−1}‖₂ / |ξ|; 0 when
    /// rejected.
    pub gain_norm: T,
    /// tr P after the update \[–\].
    pub covariance_trace: T,
    /// The trace bound scaled P down at this update.
    pub covariance_clipped: bool,
    /// The projection moved β at this update.
    pub projected: bool,
    /// The change detector fired at this update (the past was forgotten).
    pub change_detected: bool,
    /// Samples accepted since construction.
    pub accepted: u32,
    /// Samples rejected since construction.
    pub rejected: u32,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Covariance<T: Float> {
    Full(SMatrix<T, 4, 4>),
    /// Linear, and the bank's best candidate (per unit noise variance).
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

/// The RLS estimator of β = [c1, c2, a, b]; see the module documentation.
///
/// ```
/// use antislip_adhesion::{AdhesionCurve, Preset};
/// use antislip_estimator::{Rls, RlsConfig, Sample};
///
/// let truth = Preset::Wet.curve::<f64>();
/// let mut rls = Rls::new(RlsConfig::default())?; // the bank, from dry
/// for k in 0..400 {
///     let v = 0.05 + 2.4 * (f64::from(k % 40) / 40.0); // sweep past the peak
///     let d = rls.update(Sample::new(v, truth.mu(v)));
///     assert!(d.status.is_accepted());
/// }
/// let peak = rls.curve().peak();
/// assert!((peak.slip_velocity - truth.peak().slip_velocity).abs() < 0.05 * 1.21);
/// # Ok::<(), antislip_estimator::ConfigError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Rls<T: Float> {
    config: RlsConfig<T>,
    derived: Derived<T>,
    state: State<T>,
}

/// Values derived once from the configuration.
#[derive(Debug, Clone, PartialEq)]
struct Derived<T: Float> {
    /// 1/λ.
    inv_lambda: T,
    /// The bank's grid and settings ([`RlsVariant::Bank`] only; always
    /// present).
    bank: Bank<T>,
}

/// What [`Rls::update`] mutates.
#[derive(Debug, Clone, PartialEq)]
struct State<T: Float> {
    /// The estimate β, always a physical curve (projected, validated).
    curve: DoubleExponential<T>,
    covariance: Covariance<T>,
    accepted: u32,
    rejections: RejectionCounts,
    last_trace: T,
    /// The bank's statistics, choice and change detector
    /// ([`RlsVariant::Bank`] only; a few kB, always present).
    bank: BankState<T>,
}

impl<T: Float> Rls<T> {
    /// Validates `config` and starts from β_0 and P_0 = I/σ (scaled down to
    /// the trace bound if tr P_0 exceeds it).
    ///
    /// # Errors
    /// [`ConfigError`] from [`RlsConfig::validate`].
    pub fn new(config: RlsConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let curve = config.initial.curve()?;
        let bank = Bank::new(&config);
        let state = State {
            curve,
            covariance: Covariance::Linear(SMatrix::zeros()),
            accepted: 0,
            rejections: RejectionCounts::default(),
            last_trace: T::ZERO,
            bank: bank.initial_state(),
        };
        let mut rls = Self {
            config,
            derived: Derived {
                inv_lambda: T::ONE / config.forgetting,
                bank,
            },
            state,
        };
        rls.reset_covariance();
        Ok(rls)
    }

    /// The configuration.
    pub fn config(&self) -> &RlsConfig<T> {
        &self.config
    }

    /// Restarts from β_0 and P_0, clearing the counters.
    pub fn reset(&mut self) {
        // Validated in `new`.
        if let Ok(curve) = self.config.initial.curve() {
            self.state.curve = curve;
        }
        self.reset_covariance();
        self.state.bank.reset_all();
        self.state.accepted = 0;
        self.state.rejections = RejectionCounts::default();
    }

    /// Resets P to P_0 = diag(1/σ) (bounded), keeping β: restarts the
    /// adaptation from the current estimate, e.g. after a detected surface
    /// change. For the bank, forgets its statistics.
    pub fn reset_covariance(&mut self) {
        let n = match self.config.variant {
            RlsVariant::Full => 4,
            RlsVariant::Linear | RlsVariant::Bank => 2,
        };
        if self.config.variant == RlsVariant::Bank {
            self.state.bank.reset();
        }
        let diagonal = self.config.regularisation.map(|s| T::ONE / s);
        let mut trace = diagonal[..n].iter().fold(T::ZERO, |acc, &x| acc + x);
        let scale = if trace > self.config.trace_bound {
            let s = self.config.trace_bound / trace;
            trace = self.config.trace_bound;
            s
        } else {
            T::ONE
        };
        self.state.covariance = match self.config.variant {
            RlsVariant::Full => {
                Covariance::Full(SMatrix::from_diagonal(&SVector::from(diagonal)) * scale)
            }
            RlsVariant::Linear | RlsVariant::Bank => Covariance::Linear(
                SMatrix::from_diagonal(&SVector::from([diagonal[0], diagonal[1]])) * scale,
            ),
        };
        self.state.last_trace = trace;
    }

    /// Restarts the recursion from `beta` (projected onto the physical set;
    /// ignored if not finite) with P = P_0, keeping the counters.
    pub fn restart_from(&mut self, beta: [T; 4]) {
        if beta.iter().all(|x| x.is_finite()) {
            let mut beta = beta;
            self.config.projection.apply(&mut beta);
            if let Ok(curve) = DoubleExponential::from_array(beta) {
                self.state.curve = curve;
            }
        }
        self.reset_covariance();
    }

    /// The estimate β = [c1 \[–\], c2 \[–\], a \[s/m\], b \[s/m\]]; always physical.
    pub fn parameters(&self) -> [T; 4] {
        self.state.curve.to_array()
    }

    /// The estimated curve.
    pub fn curve(&self) -> DoubleExponential<T> {
        self.state.curve
    }

    /// P as a 4 × 4 array over [c1, c2, a, b]. Zero a, b rows and columns
    /// for the linear variant and the bank; for the bank, the (c1, c2)
    /// covariance of its best candidate per unit noise variance,
    /// (S + R)⁻¹.
    pub fn covariance(&self) -> [[T; 4]; 4] {
        let mut out = [[T::ZERO; 4]; 4];
        match &self.state.covariance {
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
        self.state.last_trace
    }

    /// Samples accepted since construction or [`reset`](Self::reset).
    pub fn accepted(&self) -> u32 {
        self.state.accepted
    }

    /// Changes of surface detected since construction or reset.
    pub fn changes_detected(&self) -> u32 {
        self.state.bank.changes()
    }

    /// Samples rejected since construction or reset, per reason.
    pub fn rejections(&self) -> RejectionCounts {
        self.state.rejections
    }

    /// Diagnostics for a period without a sample (β and P unchanged).
    pub fn idle_diagnostics(&self) -> RlsDiagnostics<T> {
        RlsDiagnostics {
            status: UpdateStatus::NoSample,
            prior_error: T::ZERO,
            gain_norm: T::ZERO,
            covariance_trace: self.state.last_trace,
            covariance_clipped: false,
            projected: false,
            change_detected: false,
            accepted: self.state.accepted,
            rejected: self.state.rejections.total(),
        }
    }

    fn reject(&mut self, reason: Rejection, prior_error: T) -> RlsDiagnostics<T> {
        self.state.rejections.count(reason);
        RlsDiagnostics {
            status: UpdateStatus::Rejected(reason),
            prior_error,
            ..self.idle_diagnostics()
        }
    }

    /// One step of (15)–(19) with `sample` (for the bank: one update of
    /// every candidate and a new choice); infallible (a bad sample is
    /// rejected and reported, see [`Rejection`]).
    pub fn update(&mut self, sample: Sample<T>) -> RlsDiagnostics<T> {
        let cfg = &self.config;
        let (v, measured) = (sample.slip_velocity, sample.mu);
        if !(v.is_finite() && measured.is_finite()) {
            return self.reject(Rejection::NotFinite, T::ZERO);
        }
        if !(v >= cfg.slip_range[0] && v <= cfg.slip_range[1]) {
            return self.reject(Rejection::SlipOutOfRange, T::ZERO);
        }
        if !(measured >= cfg.mu_range[0] && measured <= cfg.mu_range[1]) {
            return self.reject(Rejection::MuOutOfRange, T::ZERO);
        }
        // μ(β, v) and ∂μ/∂β from one pair of exponentials.
        let (model, gradient) = self.state.curve.value_and_gradient(v);
        let prior_error = measured - model;
        if prior_error.is_nan() || prior_error.abs() > cfg.max_prior_error {
            return self.reject(Rejection::PriorErrorTooLarge, prior_error);
        }
        let xi = if cfg.one_sided_error {
            prior_error.max(T::ZERO)
        } else {
            prior_error
        };
        if cfg.variant == RlsVariant::Bank {
            return self.update_bank(sample, prior_error);
        }
        let (lambda, floor, bound) = (cfg.forgetting, cfg.covariance_floor, cfg.trace_bound);
        let inv_lambda = self.derived.inv_lambda;
        let mut beta = self.state.curve.to_array();
        // P is written only when the whole step is finite and β physical.
        let outcome = match &mut self.state.covariance {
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
            return self.reject(Rejection::Numerical, prior_error);
        };
        let projected = self.config.projection.apply(&mut beta);
        // Projected, so physical; a failure would be a numerical one.
        let Ok(curve) = DoubleExponential::from_array(beta) else {
            return self.reject(Rejection::Numerical, prior_error);
        };
        self.state.curve = curve;
        self.state.last_trace = trace;
        self.state.accepted = self.state.accepted.saturating_add(1);
        RlsDiagnostics {
            status: UpdateStatus::Accepted,
            prior_error,
            gain_norm: gain_norm.sqrt(),
            covariance_trace: trace,
            covariance_clipped: clipped,
            projected,
            change_detected: false,
            accepted: self.state.accepted,
            rejected: self.state.rejections.total(),
        }
    }

    fn update_bank(&mut self, sample: Sample<T>, prior_error: T) -> RlsDiagnostics<T> {
        let (change, estimate) =
            match self
                .derived
                .bank
                .update(&mut self.state.bank, sample, prior_error)
            {
                BankUpdate::Ignored => {
                    self.state.accepted = self.state.accepted.saturating_add(1);
                    return RlsDiagnostics {
                        status: UpdateStatus::Accepted,
                        prior_error,
                        ..self.idle_diagnostics()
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
            return self.reject(Rejection::Numerical, prior_error);
        };
        let mut p = estimate.covariance;
        let mut trace = p[0][0] + p[1][1];
        if !trace.is_finite() {
            return self.reject(Rejection::Numerical, prior_error);
        }
        // (S + ρI)⁻¹ has trace up to 2/ρ; report it within the trace bound,
        // with the covariance floor q added to its diagonal after the
        // scaling: its condition number can exceed 1/ε of f32 (the
        // direction c1 = c2 may be seen only through the ridge, c1 − c2
        // through the pseudo-sample), and the floor keeps the reported P
        // positive definite in T.
        let floor = self.config.covariance_floor;
        let bound = self.config.trace_bound - (floor + floor);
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
            .state
            .curve
            .to_array()
            .iter()
            .zip(&estimate.beta)
            .fold(T::ZERO, |acc, (&x, &y)| acc + (y - x) * (y - x))
            .sqrt();
        self.state.curve = curve;
        self.state.covariance =
            Covariance::Linear(SMatrix::<T, 2, 2>::new(p[0][0], p[0][1], p[1][0], p[1][1]));
        self.state.last_trace = trace;
        self.state.accepted = self.state.accepted.saturating_add(1);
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
            accepted: self.state.accepted,
            rejected: self.state.rejections.total(),
        }
    }
}

//! What every fitter of the curve shares: the settings both take
//! ([`CommonConfig`]: forgetting, initial estimate, the acceptance gates, the
//! reported covariance's bounds, the physical set), the gates themselves,
//! the initial estimate, and what an update reports ([`RlsDiagnostics`],
//! [`UpdateStatus`], [`Rejection`]).
//!
//! The one owner of these for the recursive fitter (`recursive.rs`) and the
//! bank (`bank.rs`); neither imports the other, and the enum over them
//! ([`Rls`](crate::Rls), `rls.rs`) imports all three.

use antislip_adhesion::{DoubleExponential, Preset, Real};

use crate::error::{ConfigError, check};
use crate::float::c;
use crate::projection::Projection;
use crate::sample::Sample;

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

/// The settings every fitter takes (in a TOML `[estimator.rls]` table they
/// are keys of the table itself, beside `variant`). Every default is
/// documented on its field; the forgetting factor and trace bound were tuned
/// on the step-change and noise tests of this crate (16 ms samples,
/// σ_μ = 0.002).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommonConfig<T> {
    /// Forgetting factor λ \[–\], in (0, 1]; default 0.95 (memory
    /// h/(1 − λ) = 0.32 s at 16 ms; the bank's change detector, not the
    /// forgetting, makes a change of surface be followed within a few
    /// samples).
    pub forgetting: T,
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
    /// eigenvalue floor, see the recursive fitter's docs); default 1e-8 for
    /// f64 and 1e-3 for f32 (about 50 and 10 times the rounding of P at the
    /// default trace bound in each precision). For the bank, added to the
    /// diagonal of the reported covariance, after its scaling to the trace
    /// bound (which keeps it positive definite in f32).
    pub covariance_floor: T,
    /// Accepted slip velocities [min, max] \[m/s\] (TOML key
    /// `slip_range_m_s`); default [0, 10] (braking, up to the search range's
    /// end). A negative minimum admits a wheel faster than the vehicle (the
    /// curve's odd extension).
    pub slip_range: [T; 2],
    /// Accepted adhesion coefficients [min, max] \[–\]; default [−0.1, 1]
    /// (steel on steel stays below about 0.6; the negative margin admits
    /// noise near zero slip).
    pub mu_range: [T; 2],
    /// Largest accepted |prior error| |ξ| \[–\], > 0 (∞ disables the gate);
    /// default 0.5, more than any surface change between Table 1's curves.
    pub max_prior_error: T,
    /// The physical set and its margins.
    pub projection: Projection<T>,
}

impl<T: Real> Default for CommonConfig<T> {
    fn default() -> Self {
        let single = T::EPSILON.to_f64() > 1e-10;
        Self {
            forgetting: c(0.95),
            initial: InitialEstimate::Preset(Preset::Dry),
            trace_bound: c(if single { 1e3 } else { 1e6 }),
            covariance_floor: c(if single { 1e-3 } else { 1e-8 }),
            slip_range: [c(0.0), c(10.0)],
            mu_range: [c(-0.1), c(1.0)],
            max_prior_error: c(0.5),
            projection: Projection::default(),
        }
    }
}

impl<T: Real> CommonConfig<T> {
    /// Checks every field (the paths are the `[estimator.rls]` table's).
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
        self.projection.validate()?;
        Ok(())
    }

    /// The check that closes every fitter's validation: β_0 is physical and
    /// inside the projection's set.
    pub(crate) fn validate_initial(&self) -> Result<DoubleExponential<T>, ConfigError> {
        let curve = self.initial.curve()?;
        check::relation(
            self.projection.contains(&curve.to_array()),
            "rls.initial inside rls.projection's physical set",
            "every update is projected onto that set, so the estimate must start in it",
        )?;
        Ok(curve)
    }

    /// The acceptance gates on one sample against the current estimate
    /// `curve`: finite, slip in `slip_range`, μ in `mu_range`, |ξ| within
    /// `max_prior_error`. On success the prior error ξ = μ̂ − μ(β, v̂) (18)
    /// and ∂μ/∂β at v̂ (one pair of exponentials gives both); on failure the
    /// reason and the prior error known so far (0 before it is computed).
    pub(crate) fn admit(
        &self,
        curve: &DoubleExponential<T>,
        sample: Sample<T>,
    ) -> Result<(T, [T; 4]), (Rejection, T)> {
        let (v, measured) = (sample.slip_velocity, sample.mu);
        if !(v.is_finite() && measured.is_finite()) {
            return Err((Rejection::NotFinite, T::ZERO));
        }
        if !(v >= self.slip_range[0] && v <= self.slip_range[1]) {
            return Err((Rejection::SlipOutOfRange, T::ZERO));
        }
        if !(measured >= self.mu_range[0] && measured <= self.mu_range[1]) {
            return Err((Rejection::MuOutOfRange, T::ZERO));
        }
        let (model, gradient) = curve.value_and_gradient(v);
        let prior_error = measured - model;
        if prior_error.is_nan() || prior_error.abs() > self.max_prior_error {
            return Err((Rejection::PriorErrorTooLarge, prior_error));
        }
        Ok((prior_error, gradient))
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

/// The counters every fitter keeps: samples accepted, rejected per reason,
/// and the last reported tr P.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Tally<T> {
    pub(crate) accepted: u32,
    pub(crate) rejections: RejectionCounts,
    pub(crate) last_trace: T,
}

impl<T: Real> Tally<T> {
    /// No sample yet; tr P = `trace`.
    pub(crate) fn new(trace: T) -> Self {
        Self {
            accepted: 0,
            rejections: RejectionCounts::default(),
            last_trace: trace,
        }
    }

    /// Diagnostics for a period without a sample (β and P unchanged).
    pub(crate) fn idle(&self) -> RlsDiagnostics<T> {
        RlsDiagnostics {
            status: UpdateStatus::NoSample,
            prior_error: T::ZERO,
            gain_norm: T::ZERO,
            covariance_trace: self.last_trace,
            covariance_clipped: false,
            projected: false,
            change_detected: false,
            accepted: self.accepted,
            rejected: self.rejections.total(),
        }
    }

    /// Counts a rejection and reports it.
    pub(crate) fn reject(&mut self, reason: Rejection, prior_error: T) -> RlsDiagnostics<T> {
        self.rejections.count(reason);
        RlsDiagnostics {
            status: UpdateStatus::Rejected(reason),
            prior_error,
            ..self.idle()
        }
    }

    /// Counts an accepted sample.
    pub(crate) fn accept(&mut self) {
        self.accepted = self.accepted.saturating_add(1);
    }
}

/// P_0 = diag(1/σ) over the first `N` parameters, scaled down to
/// `trace_bound` when its trace exceeds it; with its trace.
pub(crate) fn initial_covariance<T: Real, const N: usize>(
    regularisation: &[T; 4],
    trace_bound: T,
) -> ([T; N], T) {
    let mut diagonal = [T::ZERO; N];
    for (d, &s) in diagonal.iter_mut().zip(regularisation) {
        *d = T::ONE / s;
    }
    let mut trace = diagonal.iter().fold(T::ZERO, |acc, &x| acc + x);
    let scale = if trace > trace_bound {
        let s = trace_bound / trace;
        trace = trace_bound;
        s
    } else {
        T::ONE
    };
    (diagonal.map(|x| x * scale), trace)
}

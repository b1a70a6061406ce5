//! Recursive least squares of the double-exponential curve, the paper's
//! (11)–(19) as corrected by model §5.1: the fitters behind one [`Rls`],
//! each configured by its own variant of [`RlsConfig`] (as the searchers
//! are by [`SearcherConfig`](crate::SearcherConfig)):
//!
//! - [`RlsVariant::Full`]: the extended RLS over β = [c1, c2, a, b] that
//!   model §5.1 specifies ([`RecursiveRls`], [`RecursiveRlsConfig`]);
//! - [`RlsVariant::Linear`]: plain, exact RLS of (c1, c2) with a, b fixed
//!   (the same type and configuration);
//! - [`RlsVariant::Bank`] (default): the linear RLS run for every (a, b) of
//!   a grid at once, the least-cost candidate refined between grid points,
//!   with change detection ([`BankRls`], [`BankRlsConfig`]).
//!
//! What they share (forgetting, β_0, the acceptance gates, the trace bound
//! and floor, the projection: [`CommonConfig`]; the diagnostics and the
//! rejections) has one owner, `fit.rs`, which both fitters use; neither
//! fitter knows the other, and only the enums here know both. Each fitter's
//! state is its own: a [`RecursiveRls`] is β and P, the bank's few kB of
//! statistics live in [`BankRls`] alone (an [`Rls`] is as large as its
//! largest variant, the bank).
//!
//! In a TOML `[estimator.rls]` table the variant is the `variant` key
//! (default `"bank"`) beside every setting of that variant, flat: the
//! shared ones, `regularisation` and `one_sided_error` for `"full"` and
//! `"linear"`, `change_threshold`, `change_samples` and the `bank`
//! sub-table for `"bank"`. A key of another variant is an error that names
//! it.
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
//! The recursions themselves are documented with [`RecursiveRls`], the bank
//! with [`BankRls`]. The bank runs the linear variant's exact recursion for
//! each (a, b) of a grid (see [`BankConfig`] for the grid and the
//! refinement), with a constant ridge (`bank.ridge`) on each candidate's
//! information matrix instead of P's trace bound and floor, and no pull
//! towards β_0 (in the sloppy valley any pull on c picks the shape),
//! computed in `T` (f32 natively) with statistics recentred on each
//! candidate's coefficients so that f32 ranks the candidates as f64 does.
//! Its change detector (part of the bank): `change_samples` consecutive
//! prior errors above `change_threshold` clear the statistics and replay
//! those samples. The shared rejection, projection and diagnostics apply;
//! `gain_norm` is ‖Δβ‖/|ξ| there, and the reported covariance is (S + R)⁻¹
//! of the chosen candidate, scaled to the trace bound, plus the covariance
//! floor.

use antislip_adhesion::{DoubleExponential, Real};

#[cfg(doc)]
use crate::bank::BankConfig;
use crate::bank::{BankRls, BankRlsConfig};
use crate::error::ConfigError;
use crate::fit::{CommonConfig, RejectionCounts, RlsDiagnostics};
use crate::float::Float;
use crate::recursive::{RecursiveRls, RecursiveRlsConfig};
use crate::sample::Sample;

/// Which fitter, as configuration files spell it (`variant = "…"`).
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

impl RlsVariant {
    /// The name configuration files use.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Full => "full",
            Self::Linear => "linear",
            Self::Bank => "bank",
        }
    }
}

/// A fitter's configuration: which one, and its settings (see the module
/// documentation for the TOML table).
///
/// ```
/// use antislip_estimator::{RecursiveRlsConfig, RlsConfig, RlsVariant};
///
/// let mut config = RlsConfig::<f64>::of_variant(RlsVariant::Full);
/// config.common_mut().forgetting = 0.99;
/// let RlsConfig::Full(full) = config else { unreachable!() };
/// assert_eq!(full.regularisation, RecursiveRlsConfig::<f64>::default().regularisation);
/// assert_eq!(RlsConfig::<f64>::default().variant(), RlsVariant::Bank);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        try_from = "table::RlsTable<T>",
        bound(deserialize = "T: Real + serde::Deserialize<'de>")
    )
)]
pub enum RlsConfig<T> {
    /// The extended RLS over all of β (`variant = "full"`).
    Full(RecursiveRlsConfig<T>),
    /// The linear RLS of (c1, c2) (`variant = "linear"`).
    Linear(RecursiveRlsConfig<T>),
    /// The bank (`variant = "bank"`).
    Bank(BankRlsConfig<T>),
}

impl<T: Real> Default for RlsConfig<T> {
    /// The bank (the one that meets the paper's 0.5 s claim on a moving
    /// optimum, see the crate README).
    fn default() -> Self {
        Self::Bank(BankRlsConfig::default())
    }
}

impl<T: Real> RlsConfig<T> {
    /// The default configuration of `variant`.
    pub fn of_variant(variant: RlsVariant) -> Self {
        match variant {
            RlsVariant::Full => Self::Full(RecursiveRlsConfig::default()),
            RlsVariant::Linear => Self::Linear(RecursiveRlsConfig::default()),
            RlsVariant::Bank => Self::Bank(BankRlsConfig::default()),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self {
            Self::Full(c) | Self::Linear(c) => c.validate(),
            Self::Bank(c) => c.validate(),
        }
    }
}

impl<T> RlsConfig<T> {
    /// Which fitter this configures.
    pub fn variant(&self) -> RlsVariant {
        match self {
            Self::Full(_) => RlsVariant::Full,
            Self::Linear(_) => RlsVariant::Linear,
            Self::Bank(_) => RlsVariant::Bank,
        }
    }

    /// The settings every fitter takes.
    pub fn common(&self) -> &CommonConfig<T> {
        match self {
            Self::Full(c) | Self::Linear(c) => &c.common,
            Self::Bank(c) => &c.common,
        }
    }

    /// The settings every fitter takes, mutable.
    pub fn common_mut(&mut self) -> &mut CommonConfig<T> {
        match self {
            Self::Full(c) | Self::Linear(c) => &mut c.common,
            Self::Bank(c) => &mut c.common,
        }
    }
}

/// The flat `[estimator.rls]` table that (de)serialises an [`RlsConfig`]:
/// `variant` and every key of every variant, each optional; a key given for
/// a variant that has no such setting is an error.
#[cfg(feature = "serde")]
mod table {
    use core::fmt;

    use antislip_adhesion::Real;

    use super::{RlsConfig, RlsVariant};
    use crate::bank::{BankConfig, BankRlsConfig};
    use crate::fit::{CommonConfig, InitialEstimate};
    use crate::projection::Projection;
    use crate::recursive::RecursiveRlsConfig;

    #[derive(serde::Deserialize)]
    #[serde(
        deny_unknown_fields,
        bound(deserialize = "T: Real + serde::Deserialize<'de>")
    )]
    pub(super) struct RlsTable<T> {
        #[serde(default)]
        variant: RlsVariant,
        #[serde(default)]
        forgetting: Option<T>,
        #[serde(default)]
        regularisation: Option<[T; 4]>,
        #[serde(default)]
        initial: Option<InitialEstimate<T>>,
        #[serde(default)]
        trace_bound: Option<T>,
        #[serde(default)]
        covariance_floor: Option<T>,
        #[serde(default)]
        one_sided_error: Option<bool>,
        #[serde(default, rename = "slip_range_m_s")]
        slip_range: Option<[T; 2]>,
        #[serde(default)]
        mu_range: Option<[T; 2]>,
        #[serde(default)]
        max_prior_error: Option<T>,
        #[serde(default)]
        change_threshold: Option<T>,
        #[serde(default)]
        change_samples: Option<u32>,
        #[serde(default)]
        projection: Option<Projection<T>>,
        #[serde(default)]
        bank: Option<BankConfig<T>>,
    }

    /// A key given for a variant without that setting.
    #[derive(Debug)]
    pub(super) struct Misplaced {
        key: &'static str,
        variant: RlsVariant,
        belongs: &'static str,
    }

    impl fmt::Display for Misplaced {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(
                f,
                "`{}` is not a setting of variant = \"{}\": it belongs to {}",
                self.key,
                self.variant.name(),
                self.belongs
            )
        }
    }

    impl<T: Real> TryFrom<RlsTable<T>> for RlsConfig<T> {
        type Error = Misplaced;

        fn try_from(t: RlsTable<T>) -> Result<Self, Misplaced> {
            let d = CommonConfig::<T>::default();
            let common = CommonConfig {
                forgetting: t.forgetting.unwrap_or(d.forgetting),
                initial: t.initial.unwrap_or(d.initial),
                trace_bound: t.trace_bound.unwrap_or(d.trace_bound),
                covariance_floor: t.covariance_floor.unwrap_or(d.covariance_floor),
                slip_range: t.slip_range.unwrap_or(d.slip_range),
                mu_range: t.mu_range.unwrap_or(d.mu_range),
                max_prior_error: t.max_prior_error.unwrap_or(d.max_prior_error),
                projection: t.projection.unwrap_or(d.projection),
            };
            let misplaced = |key, belongs| Misplaced {
                key,
                variant: t.variant,
                belongs,
            };
            match t.variant {
                RlsVariant::Full | RlsVariant::Linear => {
                    let bank_only = "variant = \"bank\"";
                    for (given, key) in [
                        (t.change_threshold.is_some(), "change_threshold"),
                        (t.change_samples.is_some(), "change_samples"),
                        (t.bank.is_some(), "bank"),
                    ] {
                        if given {
                            return Err(misplaced(key, bank_only));
                        }
                    }
                    let d = RecursiveRlsConfig::<T>::default();
                    let c = RecursiveRlsConfig {
                        common,
                        regularisation: t.regularisation.unwrap_or(d.regularisation),
                        one_sided_error: t.one_sided_error.unwrap_or(d.one_sided_error),
                    };
                    Ok(if t.variant == RlsVariant::Full {
                        Self::Full(c)
                    } else {
                        Self::Linear(c)
                    })
                }
                RlsVariant::Bank => {
                    let recursive_only = "variant = \"full\" and \"linear\"";
                    for (given, key) in [
                        (t.regularisation.is_some(), "regularisation"),
                        (t.one_sided_error.is_some(), "one_sided_error"),
                    ] {
                        if given {
                            return Err(misplaced(key, recursive_only));
                        }
                    }
                    let d = BankRlsConfig::<T>::default();
                    Ok(Self::Bank(BankRlsConfig {
                        common,
                        change_threshold: t.change_threshold.unwrap_or(d.change_threshold),
                        change_samples: t.change_samples.unwrap_or(d.change_samples),
                        bank: t.bank.unwrap_or(d.bank),
                    }))
                }
            }
        }
    }

    /// What an [`RlsConfig`] serialises as: the table's keys of its
    /// variant, borrowed (`Serialize` needs no more of `T` than that).
    #[derive(serde::Serialize)]
    struct RlsTableRef<'a, T> {
        variant: RlsVariant,
        forgetting: &'a T,
        #[serde(skip_serializing_if = "Option::is_none")]
        regularisation: Option<&'a [T; 4]>,
        initial: &'a InitialEstimate<T>,
        trace_bound: &'a T,
        covariance_floor: &'a T,
        #[serde(skip_serializing_if = "Option::is_none")]
        one_sided_error: Option<bool>,
        #[serde(rename = "slip_range_m_s")]
        slip_range: &'a [T; 2],
        mu_range: &'a [T; 2],
        max_prior_error: &'a T,
        #[serde(skip_serializing_if = "Option::is_none")]
        change_threshold: Option<&'a T>,
        #[serde(skip_serializing_if = "Option::is_none")]
        change_samples: Option<u32>,
        projection: &'a Projection<T>,
        #[serde(skip_serializing_if = "Option::is_none")]
        bank: Option<&'a BankConfig<T>>,
    }

    impl<T: serde::Serialize> serde::Serialize for RlsConfig<T> {
        fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            let c = self.common();
            let (recursive, bank) = match self {
                RlsConfig::Full(r) | RlsConfig::Linear(r) => (Some(r), None),
                RlsConfig::Bank(b) => (None, Some(b)),
            };
            RlsTableRef {
                variant: self.variant(),
                forgetting: &c.forgetting,
                regularisation: recursive.map(|r| &r.regularisation),
                initial: &c.initial,
                trace_bound: &c.trace_bound,
                covariance_floor: &c.covariance_floor,
                one_sided_error: recursive.map(|r| r.one_sided_error),
                slip_range: &c.slip_range,
                mu_range: &c.mu_range,
                max_prior_error: &c.max_prior_error,
                change_threshold: bank.map(|b| &b.change_threshold),
                change_samples: bank.map(|b| b.change_samples),
                projection: &c.projection,
                bank: bank.map(|b| &b.bank),
            }
            .serialize(serializer)
        }
    }
}

/// Any fitter, dispatched by `match` (no allocation, no `dyn`); see the
/// module documentation.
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
#[allow(
    clippy::large_enum_variant,
    reason = "no allocation (no_std, no alloc): the bank cannot be boxed; an Rls is built once and updated in place"
)]
pub enum Rls<T: Float> {
    /// The extended or the linear RLS.
    Recursive(RecursiveRls<T>),
    /// The bank.
    Bank(BankRls<T>),
}

/// `$body` with `$f` bound to the fitter, whichever it is.
macro_rules! each {
    ($self:expr, $f:ident => $body:expr) => {
        match $self {
            Rls::Recursive($f) => $body,
            Rls::Bank($f) => $body,
        }
    };
}

impl<T: Float> Rls<T> {
    /// Validates `config` and builds the fitter it names, at β_0.
    ///
    /// # Errors
    /// [`ConfigError`] from [`RlsConfig::validate`].
    pub fn new(config: RlsConfig<T>) -> Result<Self, ConfigError> {
        Ok(match config {
            RlsConfig::Full(c) => Self::Recursive(RecursiveRls::full(c)?),
            RlsConfig::Linear(c) => Self::Recursive(RecursiveRls::linear(c)?),
            RlsConfig::Bank(c) => Self::Bank(BankRls::new(c)?),
        })
    }

    /// Which fitter this is.
    pub fn variant(&self) -> RlsVariant {
        match self {
            Self::Recursive(r) if r.is_full() => RlsVariant::Full,
            Self::Recursive(_) => RlsVariant::Linear,
            Self::Bank(_) => RlsVariant::Bank,
        }
    }

    /// The configuration.
    pub fn config(&self) -> RlsConfig<T> {
        match self {
            Self::Recursive(r) if r.is_full() => RlsConfig::Full(*r.config()),
            Self::Recursive(r) => RlsConfig::Linear(*r.config()),
            Self::Bank(b) => RlsConfig::Bank(*b.config()),
        }
    }

    /// The settings every fitter takes.
    pub fn common(&self) -> &CommonConfig<T> {
        match self {
            Self::Recursive(r) => &r.config().common,
            Self::Bank(b) => &b.config().common,
        }
    }

    /// Restarts from β_0 and P_0, clearing the counters.
    pub fn reset(&mut self) {
        each!(self, f => f.reset())
    }

    /// Resets P to P_0 = diag(1/σ) (bounded), keeping β: restarts the
    /// adaptation from the current estimate, e.g. after a detected surface
    /// change. For the bank, forgets its statistics.
    pub fn reset_covariance(&mut self) {
        each!(self, f => f.reset_covariance())
    }

    /// Restarts the recursion from `beta` (projected onto the physical set;
    /// ignored if not finite) with P = P_0, keeping the counters.
    pub fn restart_from(&mut self, beta: [T; 4]) {
        each!(self, f => f.restart_from(beta))
    }

    /// The estimate β = [c1 \[–\], c2 \[–\], a \[s/m\], b \[s/m\]]; always physical.
    pub fn parameters(&self) -> [T; 4] {
        each!(self, f => f.parameters())
    }

    /// The estimated curve.
    pub fn curve(&self) -> DoubleExponential<T> {
        each!(self, f => f.curve())
    }

    /// P as a 4 × 4 array over [c1, c2, a, b]. Zero a, b rows and columns
    /// for the linear variant and the bank; for the bank, the (c1, c2)
    /// covariance of its best candidate per unit noise variance,
    /// (S + R)⁻¹.
    pub fn covariance(&self) -> [[T; 4]; 4] {
        each!(self, f => f.covariance())
    }

    /// tr P \[–\].
    pub fn covariance_trace(&self) -> T {
        each!(self, f => f.covariance_trace())
    }

    /// Samples accepted since construction or [`reset`](Self::reset).
    pub fn accepted(&self) -> u32 {
        each!(self, f => f.accepted())
    }

    /// Changes of surface detected since construction or reset (the bank's
    /// change detector; 0 for the recursive fitters, which have none).
    pub fn changes_detected(&self) -> u32 {
        match self {
            Self::Recursive(_) => 0,
            Self::Bank(b) => b.changes_detected(),
        }
    }

    /// Samples rejected since construction or reset, per reason.
    pub fn rejections(&self) -> RejectionCounts {
        each!(self, f => f.rejections())
    }

    /// Diagnostics for a period without a sample (β and P unchanged).
    pub fn idle_diagnostics(&self) -> RlsDiagnostics<T> {
        each!(self, f => f.idle_diagnostics())
    }

    /// One step of (15)–(19) with `sample` (for the bank: one update of
    /// every candidate and a new choice); infallible (a bad sample is
    /// rejected and reported, see [`Rejection`](crate::Rejection)).
    pub fn update(&mut self, sample: Sample<T>) -> RlsDiagnostics<T> {
        each!(self, f => f.update(sample))
    }
}

//! Optimal-slip searchers (model §5.2): maximise μ(v_s; β̂) over a bounded
//! slip range, the paper's (20)–(21).
//!
//! Four interchangeable searchers behind [`OptimumSearch`]:
//!
//! | searcher | μ evaluations (defaults, f64) | notes |
//! |---|---|---|
//! | [`DifferentialEvolution`] | 15 050 (paper), ~500–650 ([`DeConfig::fast`] on a drifting curve) | Table 2, (22), Algorithm 1 |
//! | [`GoldenSection`] | 45 (f64), 24 (f32) | any unimodal curve |
//! | [`Brent`] | 13–16 (f64), 11 (f32) | parabolic steps, golden fallback |
//! | [`ClosedForm`] | 1 (+ one ln) | double exponential only |
//!
//! Every searcher is derivative-free except the closed form. Near a smooth
//! maximum μ(v* + d) − μ* ≈ ½ μ''(v*) d², so a search that compares values
//! cannot place v* closer than about √(2 ε |μ*| / |μ''|): ~1e-8 m/s in f64,
//! ~5e-4 m/s in f32 for Table 1's dry curve.

mod bracket;
mod closed_form;
mod de;

pub use bracket::{BracketConfig, Brent, GoldenSection};
pub use closed_form::{ClosedForm, ClosedFormConfig};
pub use de::{DeConfig, DifferentialEvolution, MAX_POPULATION, mutation_factor};

use antislip_adhesion::{DoubleExponential, Real};

use crate::error::{ConfigError, check};
use crate::float::Float;

/// The result of one search.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SearchResult<T> {
    /// The optimal slip velocity found, v̂_s* \[m/s\], inside the bounds.
    pub slip_velocity: T,
    /// μ at that slip velocity, the estimated peak μ̂* \[–\].
    pub mu: T,
    /// Evaluations of μ spent.
    pub evaluations: u32,
    /// Iterations: generations for DE, bracket reductions for golden-section
    /// and Brent, 0 for the closed form.
    pub iterations: u32,
    /// The stopping tolerance was met (DE: the population spread; brackets:
    /// the bracket width) rather than the iteration limit. Always true for
    /// the closed form.
    pub converged: bool,
    /// Final uncertainty of the slip velocity \[m/s\]: the population's
    /// max − min for DE, the bracket width otherwise, 0 for the closed form.
    pub spread: T,
}

/// A search for the slip velocity that maximises an estimated curve.
pub trait OptimumSearch<T> {
    /// Finds the maximum of `curve` over the searcher's bounds. Infallible:
    /// the curve is valid by construction and the bounds were validated.
    fn search(&mut self, curve: &DoubleExponential<T>) -> SearchResult<T>;
}

/// Which searcher, as configuration files spell it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SearcherKind {
    /// Differential evolution, the paper's searcher (`"de"`).
    #[default]
    #[cfg_attr(feature = "serde", serde(rename = "de"))]
    DifferentialEvolution,
    /// Golden-section search (`"golden"`).
    #[cfg_attr(feature = "serde", serde(rename = "golden"))]
    GoldenSection,
    /// Brent's parabolic search (`"brent"`).
    #[cfg_attr(feature = "serde", serde(rename = "brent"))]
    Brent,
    /// The double exponential's closed-form peak (`"closed-form"`).
    #[cfg_attr(feature = "serde", serde(rename = "closed-form"))]
    ClosedForm,
}

impl SearcherKind {
    /// The name configuration files use.
    pub const fn name(self) -> &'static str {
        match self {
            Self::DifferentialEvolution => "de",
            Self::GoldenSection => "golden",
            Self::Brent => "brent",
            Self::ClosedForm => "closed-form",
        }
    }
}

/// A searcher's configuration: which one, and its settings. In a TOML table
/// the kind is the `kind` key next to the searcher's own fields:
///
/// ```toml
/// [estimator.searcher]
/// kind = "de"
/// warm_start = true
/// spread_tolerance = 1e-7
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(tag = "kind", bound(deserialize = "T: Real + serde::Deserialize<'de>"))
)]
pub enum SearcherConfig<T> {
    /// Differential evolution (`kind = "de"`).
    #[cfg_attr(feature = "serde", serde(rename = "de"))]
    DifferentialEvolution(DeConfig<T>),
    /// Golden-section search (`kind = "golden"`).
    #[cfg_attr(feature = "serde", serde(rename = "golden"))]
    GoldenSection(BracketConfig<T>),
    /// Brent's method (`kind = "brent"`).
    #[cfg_attr(feature = "serde", serde(rename = "brent"))]
    Brent(BracketConfig<T>),
    /// Closed form (`kind = "closed-form"`).
    #[cfg_attr(feature = "serde", serde(rename = "closed-form"))]
    ClosedForm(ClosedFormConfig<T>),
}

impl<T: Real> Default for SearcherConfig<T> {
    /// The paper's DE (Table 2).
    fn default() -> Self {
        Self::DifferentialEvolution(DeConfig::default())
    }
}

impl<T: Real> SearcherConfig<T> {
    /// The default configuration of `kind`.
    pub fn of_kind(kind: SearcherKind) -> Self {
        match kind {
            SearcherKind::DifferentialEvolution => Self::DifferentialEvolution(DeConfig::default()),
            SearcherKind::GoldenSection => Self::GoldenSection(BracketConfig::default()),
            SearcherKind::Brent => Self::Brent(BracketConfig::default()),
            SearcherKind::ClosedForm => Self::ClosedForm(ClosedFormConfig::default()),
        }
    }

    /// Which searcher this configures.
    pub fn kind(&self) -> SearcherKind {
        match self {
            Self::DifferentialEvolution(_) => SearcherKind::DifferentialEvolution,
            Self::GoldenSection(_) => SearcherKind::GoldenSection,
            Self::Brent(_) => SearcherKind::Brent,
            Self::ClosedForm(_) => SearcherKind::ClosedForm,
        }
    }

    /// The slip range searched, [lower, upper] \[m/s\].
    pub fn bounds(&self) -> [T; 2] {
        match self {
            Self::DifferentialEvolution(c) => c.bounds,
            Self::GoldenSection(c) | Self::Brent(c) => c.bounds,
            Self::ClosedForm(c) => c.bounds,
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self {
            Self::DifferentialEvolution(c) => c.validate(),
            Self::GoldenSection(c) | Self::Brent(c) => c.validate(),
            Self::ClosedForm(c) => validate_bounds(c.bounds),
        }
    }
}

/// The paper's search range (20) and Table 2, [0.01, 10] m/s.
pub(crate) fn paper_bounds<T: Real>() -> [T; 2] {
    [T::from_f64(0.01), T::from_f64(10.0)]
}

pub(crate) fn validate_bounds<T: Real>(bounds: [T; 2]) -> Result<(), ConfigError> {
    let [lo, hi] = bounds.map(Real::to_f64);
    check::range("searcher.bounds_m_s[0]", lo, "≥ 0", |x| x >= 0.0)?;
    check::finite("searcher.bounds_m_s[1]", hi)?;
    check::relation(
        lo < hi,
        "searcher.bounds_m_s[0] < searcher.bounds_m_s[1]",
        "the optimum is searched between the two",
    )
}

/// Any searcher, dispatched by `match` (no allocation, no `dyn`).
#[derive(Debug, Clone, PartialEq)]
pub enum Searcher<T: Float> {
    /// Differential evolution.
    DifferentialEvolution(DifferentialEvolution<T>),
    /// Golden-section search.
    GoldenSection(GoldenSection<T>),
    /// Brent's method.
    Brent(Brent<T>),
    /// Closed form.
    ClosedForm(ClosedForm<T>),
}

impl<T: Float> Searcher<T> {
    /// Validates `config` and builds the searcher it names.
    ///
    /// # Errors
    /// [`ConfigError`] from [`SearcherConfig::validate`].
    pub fn new(config: &SearcherConfig<T>) -> Result<Self, ConfigError> {
        Ok(match *config {
            SearcherConfig::DifferentialEvolution(c) => {
                Self::DifferentialEvolution(DifferentialEvolution::new(c)?)
            }
            SearcherConfig::GoldenSection(c) => Self::GoldenSection(GoldenSection::new(c)?),
            SearcherConfig::Brent(c) => Self::Brent(Brent::new(c)?),
            SearcherConfig::ClosedForm(c) => Self::ClosedForm(ClosedForm::new(c)?),
        })
    }

    /// Which searcher this is.
    pub fn kind(&self) -> SearcherKind {
        match self {
            Self::DifferentialEvolution(_) => SearcherKind::DifferentialEvolution,
            Self::GoldenSection(_) => SearcherKind::GoldenSection,
            Self::Brent(_) => SearcherKind::Brent,
            Self::ClosedForm(_) => SearcherKind::ClosedForm,
        }
    }
}

impl<T: Float> OptimumSearch<T> for Searcher<T> {
    #[inline]
    fn search(&mut self, curve: &DoubleExponential<T>) -> SearchResult<T> {
        match self {
            Self::DifferentialEvolution(s) => s.search(curve),
            Self::GoldenSection(s) => s.search(curve),
            Self::Brent(s) => s.search(curve),
            Self::ClosedForm(s) => s.search(curve),
        }
    }
}

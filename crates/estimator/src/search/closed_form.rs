use antislip_adhesion::{AdhesionCurve, DoubleExponential, Real};

use super::{OptimumSearch, SearchResult, paper_bounds, validate_bounds};
use crate::error::ConfigError;
use crate::float::Float;

/// Configuration of the closed-form searcher.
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
pub struct ClosedFormConfig<T> {
    /// Slip range [lower, upper] \[m/s\] the peak is clamped to; default the
    /// paper's [0.01, 10] (20).
    #[cfg_attr(feature = "serde", serde(rename = "bounds_m_s"))]
    pub bounds: [T; 2],
}

impl<T: Real> Default for ClosedFormConfig<T> {
    fn default() -> Self {
        Self {
            bounds: paper_bounds(),
        }
    }
}

/// The double exponential's peak in closed form (model §3.1),
/// [`DoubleExponential::peak`](AdhesionCurve::peak), clamped to the bounds:
///
/// v_s* = ln(c2 b / (c1 a)) / (b − a),  μ* = μ(v_s*)
///
/// When the peak lies outside the bounds, the nearer bound and μ there. One
/// logarithm and two exponentials: the cost floor of any search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedForm<T> {
    config: ClosedFormConfig<T>,
}

impl<T: Float> ClosedForm<T> {
    /// Validates the bounds and builds the searcher.
    ///
    /// # Errors
    /// [`ConfigError`] if the bounds are not finite, negative or empty.
    pub fn new(config: ClosedFormConfig<T>) -> Result<Self, ConfigError> {
        validate_bounds(config.bounds)?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &ClosedFormConfig<T> {
        &self.config
    }
}

impl<T: Float> OptimumSearch<T> for ClosedForm<T> {
    #[inline]
    fn search(&mut self, curve: &DoubleExponential<T>) -> SearchResult<T> {
        let peak = curve.peak();
        let [lo, hi] = self.config.bounds;
        let v = peak.slip_velocity;
        let (slip_velocity, mu) = if v < lo || v > hi {
            let v = v.clamp(lo, hi);
            (v, curve.mu(v))
        } else {
            (v, peak.mu)
        };
        SearchResult {
            slip_velocity,
            mu,
            evaluations: 1,
            iterations: 0,
            converged: true,
            spread: T::ZERO,
        }
    }
}

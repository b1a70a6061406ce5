use antislip_adhesion::{AdhesionCurve, DoubleExponential, Real, golden_section_max};

use super::{OptimumSearch, SearchResult, paper_bounds, validate_bounds};
use crate::error::{ConfigError, check};
use crate::float::{Float, c};

/// Configuration of the bracketing searchers ([`GoldenSection`], [`Brent`]).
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
pub struct BracketConfig<T> {
    /// Slip range [lower, upper] \[m/s\]; default the paper's [0.01, 10] (20).
    #[cfg_attr(feature = "serde", serde(rename = "bounds_m_s"))]
    pub bounds: [T; 2],
    /// Absolute tolerance on the slip velocity \[m/s\], > 0; default √ε of
    /// `T` (1.5e-8 for f64, 3.5e-4 for f32), the resolution of a
    /// comparison-based search near a smooth maximum. Brent adds the
    /// relative tolerance √ε·|v|.
    #[cfg_attr(feature = "serde", serde(rename = "tolerance_m_s"))]
    pub tolerance: T,
    /// Iteration limit, ≥ 1; default 100 (golden-section needs 42 for f64's
    /// default tolerance over [0.01, 10]).
    pub max_iterations: u32,
}

impl<T: Real> Default for BracketConfig<T> {
    fn default() -> Self {
        Self {
            bounds: paper_bounds(),
            tolerance: T::EPSILON.sqrt(),
            max_iterations: 100,
        }
    }
}

impl<T: Real> BracketConfig<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        validate_bounds(self.bounds)?;
        check::positive("searcher.tolerance_m_s", self.tolerance.to_f64())?;
        check::count(
            "searcher.max_iterations",
            self.max_iterations as usize,
            1,
            u32::MAX as usize,
            "≥ 1",
        )?;
        Ok(())
    }
}

/// Golden-section search for the maximum of a unimodal curve
/// ([`golden_section_max`], the adhesion crate's one implementation): each
/// iteration keeps the sub-bracket holding the better interior point and
/// reuses the other, shrinking the bracket by 1/φ ≈ 0.618 for one
/// evaluation. Stops when the bracket is no wider than `tolerance` (or after
/// `max_iterations`); returns the better of the two final interior points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoldenSection<T> {
    config: BracketConfig<T>,
}

impl<T: Float> GoldenSection<T> {
    /// Validates `config` and builds the searcher.
    ///
    /// # Errors
    /// [`ConfigError`] from [`BracketConfig::validate`].
    pub fn new(config: BracketConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &BracketConfig<T> {
        &self.config
    }
}

impl<T: Float> OptimumSearch<T> for GoldenSection<T> {
    fn search(&mut self, curve: &DoubleExponential<T>) -> SearchResult<T> {
        let g = golden_section_max(
            |v| curve.mu(v),
            self.config.bounds,
            self.config.tolerance,
            self.config.max_iterations,
        );
        let (slip_velocity, mu) = g.best();
        let spread = g.width();
        SearchResult {
            slip_velocity,
            mu,
            evaluations: g.evaluations,
            iterations: g.iterations,
            converged: spread <= self.config.tolerance,
            spread,
        }
    }
}

/// Brent's method (R. P. Brent, *Algorithms for Minimization without
/// Derivatives*, 1973, procedure `localmin`) on −μ: parabolic interpolation
/// through the three best points, with a golden-section step whenever the
/// parabola is not trustworthy. Superlinear on a smooth peak; stops when
/// the bracket's half-width around the best point is within
/// 2·(√ε·|v| + tolerance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Brent<T> {
    config: BracketConfig<T>,
}

impl<T: Float> Brent<T> {
    /// Validates `config` and builds the searcher.
    ///
    /// # Errors
    /// [`ConfigError`] from [`BracketConfig::validate`].
    pub fn new(config: BracketConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &BracketConfig<T> {
        &self.config
    }
}

impl<T: Float> OptimumSearch<T> for Brent<T> {
    fn search(&mut self, curve: &DoubleExponential<T>) -> SearchResult<T> {
        let f = |v: T| -curve.mu(v);
        let golden: T = c(0.381_966_011_250_105_1); // (3 − √5)/2
        let relative = T::EPSILON.sqrt();
        let t = self.config.tolerance;
        let [mut a, mut b] = self.config.bounds;
        let mut x = a + golden * (b - a);
        let (mut w, mut v) = (x, x);
        let mut fx = f(x);
        let (mut fw, mut fv) = (fx, fx);
        let (mut d, mut e) = (T::ZERO, T::ZERO);
        let mut evaluations = 1;
        let mut iterations = 0;
        let mut converged = false;
        while iterations < self.config.max_iterations {
            let m = (a + b) * T::HALF;
            let tol = relative * x.abs() + t;
            let tol2 = T::TWO * tol;
            if (x - m).abs() <= tol2 - (b - a) * T::HALF {
                converged = true;
                break;
            }
            iterations += 1;
            let mut parabolic = false;
            if e.abs() > tol {
                let mut r = (x - w) * (fx - fv);
                let mut q = (x - v) * (fx - fw);
                let mut p = (x - v) * q - (x - w) * r;
                q = T::TWO * (q - r);
                if q > T::ZERO {
                    p = -p;
                } else {
                    q = -q;
                }
                r = e;
                e = d;
                if p.abs() < (T::HALF * q * r).abs() && p > q * (a - x) && p < q * (b - x) {
                    d = p / q;
                    let u = x + d;
                    if u - a < tol2 || b - u < tol2 {
                        d = if x < m { tol } else { -tol };
                    }
                    parabolic = true;
                }
            }
            if !parabolic {
                e = if x < m { b - x } else { a - x };
                d = golden * e;
            }
            let u = if d.abs() >= tol {
                x + d
            } else if d > T::ZERO {
                x + tol
            } else {
                x - tol
            };
            let fu = f(u);
            evaluations += 1;
            if fu <= fx {
                if u < x {
                    b = x;
                } else {
                    a = x;
                }
                v = w;
                fv = fw;
                w = x;
                fw = fx;
                x = u;
                fx = fu;
            } else {
                if u < x {
                    a = u;
                } else {
                    b = u;
                }
                if fu <= fw || w == x {
                    v = w;
                    fv = fw;
                    w = u;
                    fw = fu;
                } else if fu <= fv || v == x || v == w {
                    v = u;
                    fv = fu;
                }
            }
        }
        SearchResult {
            slip_velocity: x,
            mu: -fx,
            evaluations,
            iterations,
            converged,
            spread: b - a,
        }
    }
}

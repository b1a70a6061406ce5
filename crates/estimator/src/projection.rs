//! The physical set of the double exponential (model §3.1) with margins, and
//! the projection onto it that every RLS variant applies after each update.

use antislip_adhesion::Real;

use crate::error::{ConfigError, check};
use crate::float::c;

/// The physical set that β is projected onto after every update, with its
/// margins (model §3.1: c1, c2 > 0, 0 < a < b, c2 b > c1 a).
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
pub struct Projection<T> {
    /// [min, max] of c1 and of c2 \[–\]; default [1e-3, 10].
    pub coefficient_range: [T; 2],
    /// [min, max] of a and of b \[s/m\]; default [1e-3, 100].
    #[cfg_attr(feature = "serde", serde(rename = "rate_range_s_per_m"))]
    pub rate_range: [T; 2],
    /// Minimum b/a \[–\], > 1; default 1.05 (the c2 term decays at least 5 %
    /// faster).
    pub rate_ratio: T,
    /// Minimum c2 b / (c1 a) \[–\], > 1 and ≤ `rate_ratio`; default 1.01 (the
    /// curve rises at zero slip with at least 1 % of margin, so the peak is
    /// at v_s* ≥ ln 1.01 / (b − a)).
    pub rise_ratio: T,
}

impl<T: Real> Default for Projection<T> {
    fn default() -> Self {
        Self {
            coefficient_range: [c(1e-3), c(10.0)],
            rate_range: [c(1e-3), c(100.0)],
            rate_ratio: c(1.5),
            rise_ratio: c(1.01),
        }
    }
}

impl<T: Real> Projection<T> {
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        let [c_lo, c_hi] = self.coefficient_range.map(Real::to_f64);
        check::positive("rls.projection.coefficient_range[0]", c_lo)?;
        check::finite("rls.projection.coefficient_range[1]", c_hi)?;
        let [r_lo, r_hi] = self.rate_range.map(Real::to_f64);
        check::positive("rls.projection.rate_range_s_per_m[0]", r_lo)?;
        check::finite("rls.projection.rate_range_s_per_m[1]", r_hi)?;
        let rate = check::range(
            "rls.projection.rate_ratio",
            self.rate_ratio.to_f64(),
            "> 1",
            |x| x > 1.0,
        )?;
        let rise = check::range(
            "rls.projection.rise_ratio",
            self.rise_ratio.to_f64(),
            "> 1 and ≤ rate_ratio",
            |x| x > 1.0 && x <= rate,
        )?;
        check::relation(
            c_hi > c_lo * rise,
            "rls.projection: coefficient_range[1] > coefficient_range[0]·rise_ratio",
            "the projection may lower c1 to c2·b/(rise_ratio·a), which must stay in the range",
        )?;
        check::relation(
            r_hi > r_lo * rate,
            "rls.projection: rate_range_s_per_m[1] > rate_range_s_per_m[0]·rate_ratio",
            "a is kept at most rate_range_s_per_m[1]/rate_ratio, which must stay in the range",
        )?;
        Ok(())
    }

    /// The same set in `f64`.
    pub fn to_f64(&self) -> Projection<f64> {
        Projection {
            coefficient_range: self.coefficient_range.map(Real::to_f64),
            rate_range: self.rate_range.map(Real::to_f64),
            rate_ratio: self.rate_ratio.to_f64(),
            rise_ratio: self.rise_ratio.to_f64(),
        }
    }

    /// Brings β = [c1, c2, a, b] into the physical set; returns whether it moved.
    pub fn apply(&self, beta: &mut [T; 4]) -> bool {
        let before = *beta;
        let [c_lo, c_hi] = self.coefficient_range;
        let [r_lo, r_hi] = self.rate_range;
        let [mut c1, mut c2, mut a, mut b] = *beta;
        c1 = c1.clamp(c_lo, c_hi);
        c2 = c2.clamp(c_lo, c_hi);
        // a ∈ [r_lo, r_hi/rate_ratio], dividing only when a is too large.
        if a < r_lo {
            a = r_lo;
        }
        if a * self.rate_ratio > r_hi {
            a = r_hi / self.rate_ratio;
        }
        b = b.clamp(a * self.rate_ratio, r_hi);
        if c2 * b < self.rise_ratio * c1 * a {
            let raised = self.rise_ratio * c1 * a / b;
            if raised <= c_hi {
                c2 = raised;
            } else {
                c2 = c_hi;
                c1 = c2 * b / (self.rise_ratio * a);
            }
        }
        *beta = [c1, c2, a, b];
        *beta != before
    }

    /// Whether β satisfies every bound and relation (to rounding: the
    /// relations are checked with a relative slack of 1e-6).
    pub fn contains(&self, beta: &[T; 4]) -> bool {
        let [c1, c2, a, b] = *beta;
        let [c_lo, c_hi] = self.coefficient_range;
        let [r_lo, r_hi] = self.rate_range;
        let slack = T::ONE - c(1e-6);
        beta.iter().all(|x| x.is_finite())
            && (c_lo..=c_hi).contains(&c1)
            && (c_lo..=c_hi).contains(&c2)
            && (r_lo..=r_hi).contains(&a)
            && (r_lo..=r_hi).contains(&b)
            && b >= slack * self.rate_ratio * a
            && c2 * b >= slack * self.rise_ratio * c1 * a
    }
}

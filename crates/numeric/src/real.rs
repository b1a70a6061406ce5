//! The scalar type of every core crate: `f32` (MCUs with a single-precision
//! FPU) or `f64` (simulation).
//!
//! Transcendental functions go through [`libm`], never `std`, so a host
//! simulation and a Cortex-M build give the same bits (std's `exp` and libm's
//! differ in the last bit for about one input in ten on x86-64). The one
//! exception is e^x in `f32`: this crate's own division-free kernel (as
//! accurate as libm's `expf`, ≤ 0.989 ulp, 60–75 % of its instructions on a
//! Cortex-M4F), equally portable.

use core::fmt::{Debug, Display};
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar, implemented for `f32` and `f64`, whose transcendental
/// functions are libm's, except `f32`'s e^x (this crate's; see the module
/// documentation); bit-identical on every platform.
pub trait Real:
    Copy
    + Default
    + PartialEq
    + PartialOrd
    + Debug
    + Display
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// 2.
    const TWO: Self;
    /// 0.5.
    const HALF: Self;
    /// π.
    const PI: Self;
    /// Machine epsilon.
    const EPSILON: Self;
    /// Largest finite value.
    const MAX: Self;
    /// Positive infinity.
    const INFINITY: Self;
    /// A quiet NaN.
    const NAN: Self;

    /// The nearest value to `x` (rounding to nearest).
    fn from_f64(x: f64) -> Self;
    /// Widens (or is) `f64`, exactly.
    fn to_f64(self) -> f64;
    /// e^x (f64: libm's `exp`; f32: this crate's division-free kernel,
    /// faithfully rounded, ≤ 0.989 ulp).
    fn exp(self) -> Self;
    /// Natural logarithm (libm).
    fn ln(self) -> Self;
    /// Square root (IEEE, correctly rounded).
    fn sqrt(self) -> Self;
    /// Arc tangent (libm), radians.
    fn atan(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Fused or plain `self * a + b`; plain here, so results do not depend on FMA support.
    #[inline]
    fn mul_add(self, a: Self, b: Self) -> Self {
        self * a + b
    }
    /// Neither NaN nor infinite.
    fn is_finite(self) -> bool;
    /// NaN.
    fn is_nan(self) -> bool;
    /// The larger of two values; NaN loses to a number (IEEE maxNum).
    fn max(self, other: Self) -> Self;
    /// The smaller of two values; NaN loses to a number (IEEE minNum).
    fn min(self, other: Self) -> Self;
    /// `self` clamped to `[lo, hi]`; NaN stays NaN.
    #[inline]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        if self < lo {
            lo
        } else if self > hi {
            hi
        } else {
            self
        }
    }
    /// 1 with the sign of `self` (0 for ±0 and NaN): the single-valued `sign`
    /// of the paper.
    #[inline]
    fn sign(self) -> Self {
        if self > Self::ZERO {
            Self::ONE
        } else if self < Self::ZERO {
            -Self::ONE
        } else {
            Self::ZERO
        }
    }
}

macro_rules! impl_real {
    ($t:ty, $exp:path, $ln:path, $sqrt:path, $atan:path, $fabs:path, $fmax:path, $fmin:path) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const TWO: Self = 2.0;
            const HALF: Self = 0.5;
            const PI: Self = core::f64::consts::PI as $t;
            const EPSILON: Self = <$t>::EPSILON;
            const MAX: Self = <$t>::MAX;
            const INFINITY: Self = <$t>::INFINITY;
            const NAN: Self = <$t>::NAN;

            #[inline]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                f64::from(self)
            }
            #[inline]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline]
            fn ln(self) -> Self {
                $ln(self)
            }
            #[inline]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline]
            fn atan(self) -> Self {
                $atan(self)
            }
            #[inline]
            fn abs(self) -> Self {
                $fabs(self)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline]
            fn is_nan(self) -> bool {
                <$t>::is_nan(self)
            }
            #[inline]
            fn max(self, other: Self) -> Self {
                $fmax(self, other)
            }
            #[inline]
            fn min(self, other: Self) -> Self {
                $fmin(self, other)
            }
        }
    };
}

impl_real!(
    f64,
    libm::exp,
    libm::log,
    libm::sqrt,
    libm::atan,
    libm::fabs,
    libm::fmax,
    libm::fmin
);
impl_real!(
    f32,
    crate::exp_f32::exp_f32,
    libm::logf,
    libm::sqrtf,
    libm::atanf,
    libm::fabsf,
    libm::fmaxf,
    libm::fminf
);

#[cfg(test)]
mod tests {
    use super::Real;

    #[test]
    fn sign_is_single_valued_with_zero_at_zero() {
        assert_eq!(Real::sign(3.0_f64), 1.0);
        assert_eq!(Real::sign(-0.1_f64), -1.0);
        assert_eq!(Real::sign(0.0_f64), 0.0);
        assert_eq!(Real::sign(-0.0_f32), 0.0);
        assert_eq!(Real::sign(f64::NAN), 0.0);
    }

    #[test]
    fn max_and_min_prefer_numbers_over_nan() {
        assert_eq!(Real::max(f64::NAN, 2.0), 2.0);
        assert_eq!(Real::min(1.0_f32, f32::NAN), 1.0);
    }

    #[test]
    fn exp_and_ln_are_inverse_and_match_known_values() {
        assert_eq!(Real::exp(0.0_f64), 1.0);
        assert!((Real::ln(Real::exp(1.234_f64)) - 1.234).abs() < 1e-15);
        assert!((Real::exp(1.0_f32) - core::f32::consts::E).abs() < 1e-6);
    }
}

//! maxNum and minNum written as comparisons, so that they inline.
//!
//! `Float::max` and `Float::min` (core's `f32::max`, …) are LLVM's
//! `maxnum`/`minnum`. A Cortex-M4F (FPv4-SP has no VMAXNM/VMINNM) makes each
//! one a call of compiler-builtins' `fmaxf`/`fminf`: about 14 instructions
//! with the call, and a control period made five of them. These are about
//! five, inlined.
//!
//! The results are those of core's `max`/`min` on x86-64: a NaN loses to a
//! number, and of two equal values `self` is returned, also for +0 and −0
//! (where the M4F's `fminf` returned `other`: the MCU now agrees with the
//! host there too).

use num_traits::Float;

/// IEEE 754-2008 maxNum and minNum on any [`Float`].
pub(crate) trait MinMax: Float {
    /// The larger of `self` and `other`; a NaN loses to a number; `self`
    /// when they are equal.
    #[inline]
    fn max_num(self, other: Self) -> Self {
        if self.is_nan() || self < other {
            other
        } else {
            self
        }
    }

    /// The smaller of `self` and `other`; a NaN loses to a number; `self`
    /// when they are equal.
    #[inline]
    fn min_num(self, other: Self) -> Self {
        if self.is_nan() || other < self {
            other
        } else {
            self
        }
    }
}

impl<T: Float> MinMax for T {}

#[cfg(test)]
mod tests {
    use super::MinMax;

    /// Every pair of a set of values that covers the cases (NaN, ±∞, ±0,
    /// ties, order), in both precisions: the same as core's `max`/`min`
    /// on the host, bit for bit.
    #[test]
    fn agree_with_core_on_the_host() {
        let values = [
            f64::NAN,
            f64::NEG_INFINITY,
            -1.5,
            -0.0,
            0.0,
            f64::MIN_POSITIVE,
            1.5,
            f64::INFINITY,
        ];
        for x in values {
            for y in values {
                assert_eq!(x.max_num(y).to_bits(), x.max(y).to_bits(), "max({x}, {y})");
                assert_eq!(x.min_num(y).to_bits(), x.min(y).to_bits(), "min({x}, {y})");
                let (a, b) = (x as f32, y as f32);
                assert_eq!(a.max_num(b).to_bits(), a.max(b).to_bits(), "max({a}, {b})");
                assert_eq!(a.min_num(b).to_bits(), a.min(b).to_bits(), "min({a}, {b})");
            }
        }
    }

    #[test]
    fn nan_loses_and_ties_keep_self() {
        assert_eq!(f32::NAN.max_num(2.0), 2.0);
        assert_eq!(2.0_f32.min_num(f32::NAN), 2.0);
        assert!(f64::NAN.min_num(f64::NAN).is_nan());
        assert!(0.0_f64.min_num(-0.0).is_sign_positive());
        assert!((-0.0_f64).max_num(0.0).is_sign_negative());
        assert_eq!(1.0_f64.max_num(3.0), 3.0);
        assert_eq!(1.0_f64.min_num(3.0), 1.0);
    }
}

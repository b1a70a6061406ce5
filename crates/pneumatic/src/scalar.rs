//! The float types the crate computes in.

use core::fmt::Debug;

use num_traits::Float;

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// `f32` (MCUs with a single-precision FPU) or `f64` (simulation): a
/// [`num_traits::Float`] whose one transcendental function here, e^x, comes
/// from [`libm`] (`exp` / `expf`), never `std`, so a host simulation and a
/// Cortex-M build give the same bits. Sealed: implemented for `f32` and
/// `f64` only.
pub trait Scalar: Float + Debug + Default + Send + Sync + 'static + sealed::Sealed {
    /// e^x from libm.
    fn exp_libm(self) -> Self;
}

impl Scalar for f64 {
    #[inline]
    fn exp_libm(self) -> Self {
        libm::exp(self)
    }
}

impl Scalar for f32 {
    #[inline]
    fn exp_libm(self) -> Self {
        libm::expf(self)
    }
}

pub(crate) use antislip_numeric::lit;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_libm() {
        assert_eq!(1.0_f64.exp_libm(), libm::exp(1.0));
        assert_eq!((-0.01_f32).exp_libm(), libm::expf(-0.01));
        assert_eq!(0.0_f32.exp_libm(), 1.0);
        assert_eq!(f64::NEG_INFINITY.exp_libm(), 0.0);
    }
}

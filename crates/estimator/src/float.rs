//! The scalar bound of the crate: [`Real`] (libm transcendentals, so host and
//! MCU agree bit for bit) plus the arithmetic traits nalgebra's static
//! matrices need. Implemented for `f32` and `f64` by a blanket impl.

use antislip_adhesion::{LaneExp, Real};
use nalgebra::{ClosedAddAssign, ClosedDivAssign, ClosedMulAssign, ClosedSubAssign, Scalar};
use num_traits::{One, Zero};

use crate::lane::LaneFloat;

/// A [`Real`] that nalgebra can put in an `SMatrix`, and whose e^x runs on
/// several lanes at once ([`LaneExp`]): `f32` or `f64`.
///
/// Blanket-implemented; name it in bounds instead of spelling out nalgebra's
/// traits.
pub trait Float:
    Real
    + LaneExp
    + LaneFloat
    + Scalar
    + Zero
    + One
    + ClosedAddAssign
    + ClosedSubAssign
    + ClosedMulAssign
    + ClosedDivAssign
{
}

impl<T> Float for T where
    T: Real
        + LaneExp
        + LaneFloat
        + Scalar
        + Zero
        + One
        + ClosedAddAssign
        + ClosedSubAssign
        + ClosedMulAssign
        + ClosedDivAssign
{
}

/// `x` as `T`, for constants written in `f64`.
#[inline(always)]
pub(crate) fn c<T: Real>(x: f64) -> T {
    T::from_f64(x)
}

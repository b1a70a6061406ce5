//! The crate's one numeric helper below every module: literals in the
//! float type. (The configuration uses the strategy families' configs, and
//! the families use this; nothing here uses either.)

use num_traits::Float;

/// `x` as `T` (exact for the constants of this crate; NaN only if `T`
/// cannot hold `x`, which `f32` and `f64` always can for these values).
#[inline]
pub(crate) fn lit<T: Float>(x: f64) -> T {
    T::from(x).unwrap_or_else(T::nan)
}

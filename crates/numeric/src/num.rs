//! Literals in the float type, whole control periods, and g.

use num_traits::Float;

/// g [m/s²]: gravity, as model §1 fixes it (9.81 m/s²): the one default of
/// the configured g of the reference-speed estimator
/// (`antislip-reference-speed`'s `ReferenceSpeedConfig::gravity_m_s2`) and
/// of the controller's nominal plant (`antislip-controller`'s
/// `PlantModel::gravity`).
pub const GRAVITY_M_S2: f64 = 9.81;

/// `x` as `T` (exact for the constants of the core crates, or the nearest
/// `f32`; NaN only if `T` cannot hold `x`, which `f32` and `f64` always can
/// for these values).
///
/// ```
/// assert_eq!(antislip_numeric::lit::<f32>(0.1), 0.1_f32);
/// assert_eq!(antislip_numeric::lit::<f64>(0.1), 0.1);
/// ```
#[inline]
#[must_use]
pub fn lit<T: Float>(x: f64) -> T {
    T::from(x).unwrap_or_else(T::nan)
}

/// Whole periods of `period` \[s\] in `time` \[s\]: time/period, rounded to
/// the nearest whole number (half away from zero) in `T`; `u32::MAX` for an
/// infinite or NaN time, or one beyond `u32::MAX` periods (and for a
/// negative one below −½ period, which validated configurations never
/// hold).
///
/// The one conversion of a configured time (a timer, a hold, a monitor's
/// window) into control periods of the core crates: the reference-speed
/// estimator's monitors and the controller's timers both use it. A caller
/// that needs at least one period takes `.max(1)`.
///
/// ```
/// use antislip_numeric::periods;
///
/// assert_eq!(periods(0.2_f64, 1e-3), 200);
/// assert_eq!(periods(0.2_f32, 0.016), 13); // 12.5 rounds up
/// assert_eq!(periods(0.0004_f64, 1e-3), 0);
/// assert_eq!(periods(f64::INFINITY, 1e-3), u32::MAX);
/// ```
#[must_use]
pub fn periods<T: Float>(time: T, period: T) -> u32 {
    let n = (time / period).round();
    if !n.is_finite() {
        return u32::MAX;
    }
    n.to_u32().unwrap_or(u32::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periods_round_to_nearest_in_the_float_type() {
        // Whole multiples: k·h for every k up to 100 000 at h = 1 ms.
        for k in 0..=100_000_u32 {
            let h = 1e-3_f64;
            assert_eq!(periods(f64::from(k) * h, h), k);
        }
        // Half a period rounds away from zero; just below, down.
        assert_eq!(periods(2.5e-3_f64, 1e-3), 3);
        assert_eq!(periods(2.49e-3_f64, 1e-3), 2);
        assert_eq!(periods(0.49e-3_f64, 1e-3), 0);
        // In T: the f32 quotient of 0.2 and 0.016 is 12.5 (→ 13), while the
        // exact quotient of the same two f32 values is 12.4999996 (→ 12):
        // the division must not be widened.
        let (t, h) = (0.2_f32, 0.016_f32);
        assert_eq!(periods(t, h), 13);
        assert_eq!((f64::from(t) / f64::from(h)).round(), 12.0);
        // Beyond u32 and non-finite: u32::MAX.
        assert_eq!(periods(f64::INFINITY, 1e-3), u32::MAX);
        assert_eq!(periods(f64::NAN, 1e-3), u32::MAX);
        assert_eq!(periods(5e6_f64, 1e-3), u32::MAX);
        assert_eq!(periods(4.0e6_f64, 1e-3), 4_000_000_000);
    }
}

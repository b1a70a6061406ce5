use crate::error::finite;
use crate::{AdhesionCurve, ParameterError, Peak, Real};

/// Polach's ratio of the friction at infinite slip velocity to the maximum
/// friction, A = 0.40, in both of his measured sets (Polach 2005, as the
/// Open Rails simulator uses it; docs/references.md): the default sliding floor
/// ratio of a plant curve.
pub const POLACH_SLIDING_RATIO: f64 = 0.4;

/// An adhesion curve with a realistic sliding floor: up to the peak it is
/// the wrapped curve, beyond it the curve falls towards A·μ* instead of 0.
///
/// The paper's double-exponential curve (4) with c1 = c2 (every Table 1
/// preset) tends to 0 at large slip: a locked wheel would slide without
/// friction. Real sliding friction is roughly 0.4–1 times the peak (Polach's
/// A = 0.4). With v_s* and μ* the wrapped curve's peak and A the `ratio`:
///
/// ```text
/// μ_floor(v_s) = μ(v_s)                       for |v_s| ≤ v_s*
///              = sign(v_s)·(A·μ* + (1 − A)·μ(|v_s|))  beyond
/// ```
///
/// so the peak (slip and value) is the wrapped curve's, the curve is
/// continuous with a continuous slope at v_s* (the slope is 0 on both
/// sides), still odd, falls monotonically beyond the peak when the wrapped
/// curve does, and tends to A·μ* + (1 − A)·μ(∞) (A·μ* for the
/// double-exponential curve, whose μ(∞) = 0). A = 0 is the wrapped curve.
///
/// ```
/// use antislip_adhesion::{AdhesionCurve, Preset, SlidingFloor};
///
/// let ice = Preset::Ice.curve::<f64>();
/// let floored = SlidingFloor::new(ice, 0.4)?;
/// let peak = ice.peak();
/// assert_eq!(floored.peak(), peak);
/// assert_eq!(floored.mu(1.0), ice.mu(1.0)); // below the peak: unchanged
/// assert!((floored.mu(1e3) - 0.4 * peak.mu).abs() < 1e-12); // a sliding wheel keeps 40 %
/// assert!(ice.mu(1e3) < 1e-12); // the paper's curve keeps nothing
/// # Ok::<(), antislip_adhesion::ParameterError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlidingFloor<T, C> {
    curve: C,
    ratio: T,
    peak: Peak<T>,
}

impl<T: Real, C: AdhesionCurve<T>> SlidingFloor<T, C> {
    /// Wraps `curve` with the sliding-floor ratio `ratio` = A ∈ [0, 1) [–].
    ///
    /// # Errors
    /// [`ParameterError`] naming `sliding_floor` when A is not finite or not
    /// in [0, 1), or the wrapped curve's peak is not finite and positive.
    pub fn new(curve: C, ratio: T) -> Result<Self, ParameterError> {
        let a = ratio.to_f64();
        finite("sliding_floor", a)?;
        if !(0.0..1.0).contains(&a) {
            return Err(ParameterError::OutOfRange {
                parameter: "sliding_floor",
                value: a,
                range: "in [0, 1) (μ at infinite slip over the peak μ*)",
            });
        }
        let peak = curve.peak();
        if !(peak.slip_velocity.is_finite() && peak.mu.is_finite() && peak.mu > T::ZERO) {
            return Err(ParameterError::Relation {
                requirement: "a finite peak μ* > 0 at a finite slip",
                reason: "the floor is a fraction of the wrapped curve's peak",
            });
        }
        Ok(Self { curve, ratio, peak })
    }

    /// μ at `slip_velocity` [m/s] with the wrapped curve's μ given by
    /// `curve_mu` (which must be the wrapped curve's μ, e.g. the same bits
    /// from [`crate::DoubleExponential::mu_lanes_packed`]): the one place
    /// the floor's formula μ = A·μ* + (1 − A)·μ_c(|v_s|) beyond the peak is
    /// written; [`AdhesionCurve::mu`] calls it with the curve's own μ.
    #[inline]
    pub fn mu_with(&self, slip_velocity: T, curve_mu: impl Fn(T) -> T) -> T {
        let x = slip_velocity.abs();
        if x.is_nan() || x <= self.peak.slip_velocity {
            // At or below the peak, and NaN: the wrapped curve.
            return curve_mu(slip_velocity);
        }
        let m = self.ratio * self.peak.mu + (T::ONE - self.ratio) * curve_mu(x);
        if slip_velocity < T::ZERO { -m } else { m }
    }

    /// The wrapped curve.
    pub fn curve(&self) -> &C {
        &self.curve
    }

    /// A [–]: μ at infinite slip over the peak μ* (for a wrapped curve
    /// that tends to 0).
    pub fn ratio(&self) -> T {
        self.ratio
    }
}

impl<T: Real, C: AdhesionCurve<T>> AdhesionCurve<T> for SlidingFloor<T, C> {
    fn mu(&self, slip_velocity: T) -> T {
        self.mu_with(slip_velocity, |v| self.curve.mu(v))
    }

    fn slope(&self, slip_velocity: T) -> T {
        let s = self.curve.slope(slip_velocity);
        if slip_velocity.abs() > self.peak.slip_velocity {
            (T::ONE - self.ratio) * s
        } else {
            s
        }
    }

    fn peak(&self) -> Peak<T> {
        self.peak
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DoubleExponential, Preset};

    fn floored(preset: Preset, ratio: f64) -> SlidingFloor<f64, DoubleExponential<f64>> {
        SlidingFloor::new(preset.curve(), ratio).expect("valid")
    }

    #[test]
    fn the_floor_is_the_ratio_of_the_peak_for_every_preset() {
        for preset in Preset::ALL {
            for ratio in [0.0, 0.25, POLACH_SLIDING_RATIO, 0.9] {
                let c = floored(preset, ratio);
                let peak = preset.curve::<f64>().peak();
                assert_eq!(c.peak(), peak);
                // e^(−0.27·200) is 3e-24: μ(200) is the floor to rounding.
                let far = c.mu(200.0);
                assert!(
                    (far - ratio * peak.mu).abs() < 1e-15,
                    "{preset:?} {ratio}: {far}"
                );
                assert!((c.mu(-200.0) + far).abs() < 1e-15, "odd");
            }
        }
    }

    #[test]
    fn below_the_peak_nothing_changes_and_beyond_it_the_curve_falls_to_the_floor() {
        let c = floored(Preset::Wet, 0.4);
        let wet = Preset::Wet.curve::<f64>();
        let v_star = wet.peak().slip_velocity;
        let mut previous = f64::INFINITY;
        for i in 0..=2000 {
            let v = f64::from(i) * 0.01;
            let mu = c.mu(v);
            if v <= v_star {
                assert_eq!(mu, wet.mu(v));
            } else {
                assert!(mu <= previous, "monotone beyond the peak at {v}");
                assert!(mu >= 0.4 * wet.peak().mu, "never below the floor at {v}");
                assert!(mu > wet.mu(v), "above the paper's curve at {v}");
                previous = mu;
            }
        }
    }

    #[test]
    fn continuous_with_a_continuous_slope_at_the_peak() {
        let c = floored(Preset::Dry, 0.4);
        let p = c.peak();
        let h = 1e-7;
        assert!((c.mu(p.slip_velocity + h) - p.mu).abs() < 1e-12);
        assert!(c.slope(p.slip_velocity + h).abs() < 1e-6);
        assert!(c.slope(p.slip_velocity - h).abs() < 1e-6);
        // The slope beyond the peak is the derivative of μ (central difference).
        for v in [1.5, 2.0, 4.0, 8.0] {
            let numeric = (c.mu(v + 1e-6) - c.mu(v - 1e-6)) / 2e-6;
            assert!((c.slope(v) - numeric).abs() < 1e-7, "{v}");
        }
    }

    #[test]
    fn invalid_ratios_name_the_parameter_and_range() {
        for bad in [-0.1, 1.0, 1.5, f64::NAN, f64::INFINITY] {
            let e = SlidingFloor::new(Preset::Ice.curve::<f64>(), bad).expect_err("invalid");
            assert!(e.to_string().contains("sliding_floor"), "{e}");
        }
        assert!(floored(Preset::Ice, 0.0).mu(200.0) < 1e-20);
        assert!(floored(Preset::Ice, 0.0).mu(f64::NAN).is_nan());
    }

    #[test]
    fn f32_follows_f64() {
        let c64 = floored(Preset::IceMoving, 0.4);
        let c32 = SlidingFloor::new(Preset::IceMoving.curve::<f32>(), 0.4f32).expect("valid");
        for i in 0..200 {
            let v = f64::from(i) * 0.05;
            assert!(
                (f64::from(c32.mu(v as f32)) - c64.mu(v)).abs() < 1e-6,
                "{v}"
            );
        }
    }
}

use crate::{Real, golden_section_max};

/// The peak of an adhesion curve: the optimal slip velocity and the
/// adhesion coefficient there.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Peak<T> {
    /// Optimal slip velocity v_s* [m/s].
    pub slip_velocity: T,
    /// Peak adhesion coefficient μ* = μ(v_s*) [–].
    pub mu: T,
}

/// An adhesion curve μ(v_s): the adhesion coefficient (tangential force over
/// normal load, [–]) as a function of the slip velocity v_s = v − rω [m/s].
///
/// Every curve is odd, μ(−v_s) = −μ(v_s) (model §2: a wheel faster than the
/// vehicle is pushed back), and bounded.
///
/// Non-finite input: `mu(NaN)` and `slope(NaN)` are NaN (a NaN slip has no
/// adhesion; callers reject it before use, as the estimator does);
/// `mu(±∞)` is the curve's limit at ±∞ and `slope(±∞)` is 0.
pub trait AdhesionCurve<T: Real> {
    /// Adhesion coefficient μ(v_s) [–] at slip velocity `slip_velocity` [m/s].
    fn mu(&self, slip_velocity: T) -> T;

    /// Slope dμ/dv_s [s/m] at slip velocity `slip_velocity` [m/s].
    fn slope(&self, slip_velocity: T) -> T;

    /// The maximum of μ over v_s > 0. The default searches numerically
    /// ([`numeric_peak`]) over [0, 20] m/s.
    fn peak(&self) -> Peak<T> {
        numeric_peak(self, T::ZERO, T::from_f64(20.0))
    }
}

impl<T: Real, C: AdhesionCurve<T> + ?Sized> AdhesionCurve<T> for &C {
    fn mu(&self, slip_velocity: T) -> T {
        (**self).mu(slip_velocity)
    }
    fn slope(&self, slip_velocity: T) -> T {
        (**self).slope(slip_velocity)
    }
    fn peak(&self) -> Peak<T> {
        (**self).peak()
    }
}

/// The maximum of `curve` on `[lo, hi]` [m/s], robust for any curve that
/// rises then falls (unimodal) and safe for any other: a coarse scan of 64
/// cells brackets the best grid point, then golden-section
/// ([`golden_section_max`]) refines it to the precision of `T`.
///
/// Costs 64 + about 50 (f64) evaluations of μ. Returns the better end point
/// when the curve is monotone on the interval.
pub fn numeric_peak<T: Real, C: AdhesionCurve<T> + ?Sized>(curve: &C, lo: T, hi: T) -> Peak<T> {
    const CELLS: usize = 64;
    let width = (hi - lo) / T::from_f64(CELLS as f64);
    let at = |i: usize| lo + width * T::from_f64(i as f64);
    let mut best = 0;
    let mut best_mu = curve.mu(lo);
    for i in 1..=CELLS {
        let mu = curve.mu(at(i));
        if mu > best_mu {
            best = i;
            best_mu = mu;
        }
    }
    let bracket = [at(best.saturating_sub(1)), at((best + 1).min(CELLS))];
    let tolerance = T::EPSILON.sqrt() * (T::ONE + hi.abs());
    let g = golden_section_max(|v| curve.mu(v), bracket, tolerance, u32::MAX);
    let (a, b) = (g.lower, g.upper);
    let mid = (a + b) * T::HALF;
    let mid_mu = curve.mu(mid);
    if mid_mu >= best_mu {
        Peak {
            slip_velocity: mid,
            mu: mid_mu,
        }
    } else {
        Peak {
            slip_velocity: at(best),
            mu: best_mu,
        }
    }
}

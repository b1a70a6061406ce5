use crate::Real;

/// 1/φ = (√5 − 1)/2, the golden section's reduction per step.
const INV_PHI: f64 = 0.618_033_988_749_894_8;

/// Where a golden-section search ([`golden_section_max`]) stopped: the
/// final bracket, its two interior points with their values, and the work
/// done. Units are those of the searched function's argument and value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoldenBracket<T> {
    /// The bracket's lower end.
    pub lower: T,
    /// The bracket's upper end.
    pub upper: T,
    /// The lower interior point, `upper − (upper − lower)/φ`.
    pub x1: T,
    /// f(`x1`).
    pub f1: T,
    /// The upper interior point, `lower + (upper − lower)/φ`.
    pub x2: T,
    /// f(`x2`).
    pub f2: T,
    /// Evaluations of f (2 + one per iteration, saturating).
    pub evaluations: u32,
    /// Bracket reductions done.
    pub iterations: u32,
}

impl<T: Real> GoldenBracket<T> {
    /// The better interior point and its value (`x1` on a tie).
    pub fn best(&self) -> (T, T) {
        if self.f1 >= self.f2 {
            (self.x1, self.f1)
        } else {
            (self.x2, self.f2)
        }
    }

    /// `upper − lower`.
    pub fn width(&self) -> T {
        self.upper - self.lower
    }
}

/// Golden-section search for the maximum of `f` on `[lower, upper]`: each
/// iteration keeps the sub-bracket holding the better interior point and
/// reuses the other, shrinking the bracket by 1/φ ≈ 0.618 for one
/// evaluation. Stops when the bracket is no wider than `tolerance` or after
/// `max_iterations` reductions. Finds the maximum of a unimodal `f`; for
/// any other it returns some local maximum of the sampled points.
///
/// The one implementation behind [`numeric_peak`](crate::numeric_peak) and
/// the estimator's golden-section searcher.
///
/// ```
/// use antislip_adhesion::golden_section_max;
///
/// let g = golden_section_max(|x: f64| -(x - 0.3) * (x - 0.3), [0.0, 1.0], 1e-8, 100);
/// assert!(g.width() <= 1e-8);
/// assert!((g.best().0 - 0.3).abs() < 1e-8);
/// assert_eq!(g.evaluations, g.iterations + 2);
/// ```
pub fn golden_section_max<T: Real>(
    mut f: impl FnMut(T) -> T,
    [lower, upper]: [T; 2],
    tolerance: T,
    max_iterations: u32,
) -> GoldenBracket<T> {
    let inv_phi = T::from_f64(INV_PHI);
    let (mut a, mut b) = (lower, upper);
    let mut x1 = b - inv_phi * (b - a);
    let mut x2 = a + inv_phi * (b - a);
    let mut f1 = f(x1);
    let mut f2 = f(x2);
    let mut evaluations: u32 = 2;
    let mut iterations: u32 = 0;
    while b - a > tolerance && iterations < max_iterations {
        iterations += 1;
        if f1 < f2 {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + inv_phi * (b - a);
            f2 = f(x2);
        } else {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - inv_phi * (b - a);
            f1 = f(x1);
        }
        evaluations = evaluations.saturating_add(1);
    }
    GoldenBracket {
        lower: a,
        upper: b,
        x1,
        f1,
        x2,
        f2,
        evaluations,
        iterations,
    }
}

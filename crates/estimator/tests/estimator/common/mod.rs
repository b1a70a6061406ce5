//! Shared helpers of the integration tests.
// Index loops read as the matrix formulas they check.
#![allow(clippy::needless_range_loop)]
#![allow(dead_code)]

use antislip_estimator::{Real, Sample};
use rand_pcg::Pcg64Mcg;
use rand_pcg::rand_core::{Rng, SeedableRng};

/// A triangle wave between `lo` and `hi` with `period` samples per cycle
/// (up then down), sample `k`.
pub fn triangle(k: usize, period: usize, lo: f64, hi: f64) -> f64 {
    let p = (k % period) as f64 / period as f64;
    let t = if p < 0.5 { 2.0 * p } else { 2.0 - 2.0 * p };
    lo + (hi - lo) * t
}

/// Seeded standard normal numbers (Box–Muller on PCG-64, libm functions).
pub struct Gauss(Pcg64Mcg);

impl Gauss {
    pub fn new(seed: u64) -> Self {
        Self(Pcg64Mcg::seed_from_u64(seed))
    }

    fn unit(&mut self) -> f64 {
        ((self.0.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    pub fn sample(&mut self) -> f64 {
        let (a, b) = (self.unit(), self.unit());
        Real::sqrt(-2.0 * Real::ln(a)) * libm::cos(2.0 * core::f64::consts::PI * b)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }
}

/// Whether the symmetric matrix `p` (upper `n` × `n` block) is positive
/// definite: its Cholesky factorisation succeeds with positive pivots.
pub fn positive_definite(p: &[[f64; 4]; 4], n: usize) -> bool {
    let mut l = [[0.0; 4]; 4];
    for j in 0..n {
        let mut d = p[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if d.is_nan() || d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = Real::sqrt(d);
        l[j][j] = d;
        for i in j + 1..n {
            let mut s = p[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / d;
        }
    }
    true
}

/// Relative error |x − y| / |y|.
pub fn rel(x: f64, y: f64) -> f64 {
    (x - y).abs() / y.abs()
}

/// A sample (v̂_s \[m/s\], μ̂ \[–\]) computed in f64, in precision `T`.
pub fn sample<T: Real>(slip_velocity: f64, mu: f64) -> Sample<T> {
    Sample::new(T::from_f64(slip_velocity), T::from_f64(mu))
}

/// `"f32"` or `"f64"`.
pub fn name<T: Real>() -> &'static str {
    if T::EPSILON.to_f64() > 1e-10 {
        "f32"
    } else {
        "f64"
    }
}

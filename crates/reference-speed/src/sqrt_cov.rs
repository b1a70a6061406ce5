//! The 2×2 covariance of (v, b) kept as a square root, P = S·Sᵀ, so it is
//! symmetric positive semi-definite by construction in `f32` as in `f64`:
//! no update can make a variance negative, whatever the rounding.
//!
//! - time update: the rows of [F·S | Q^½] are triangularised by one
//!   Householder-like step (a norm, a projection, a norm), giving a
//!   lower-triangular S with P = F·P·Fᵀ + Q; its second diagonal element is
//!   the norm of a vector whose last component is σ_b·√h > 0, so P stays
//!   positive definite;
//! - measurement update of v: Potter's square-root form,
//!   S⁺ = S − β·(S·f)·fᵀ, f = Sᵀ·Hᵀ, α = fᵀf + r, β = 1/(α + √(α·r)),
//!   K = S·f/α (Potter 1963, as in Bierman, "Factorization Methods for
//!   Discrete Sequential Estimation", 1977, ch. V).

use num_traits::Float;

/// P = S·Sᵀ; rows of S: v, b.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SqrtCov<T> {
    s: [[T; 2]; 2],
}

fn norm4<T: Float>(x: [T; 4]) -> T {
    (x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]).sqrt()
}

impl<T: Float> SqrtCov<T> {
    /// diag(sd_v², sd_b²).
    pub(crate) fn diagonal(sd_v: T, sd_b: T) -> Self {
        let z = T::zero();
        Self {
            s: [[sd_v, z], [z, sd_b]],
        }
    }

    /// P_vv [m²/s²].
    pub(crate) fn p_vv(&self) -> T {
        let [a, b] = self.s[0];
        a * a + b * b
    }

    /// P_vb [m²/s³].
    pub(crate) fn p_vb(&self) -> T {
        self.s[0][0] * self.s[1][0] + self.s[0][1] * self.s[1][1]
    }

    /// P_bb [m²/s⁴].
    pub(crate) fn p_bb(&self) -> T {
        let [a, b] = self.s[1];
        a * a + b * b
    }

    /// P ← F·P·Fᵀ + diag(sd_v², sd_b²), F = [[1, −c], [0, 1]] (c = h when
    /// the accelerometer drives the prediction, 0 otherwise). `sd_v` must
    /// be > 0.
    pub(crate) fn predict(&mut self, c: T, sd_v: T, sd_b: T) {
        let z = T::zero();
        let [[s00, s01], [s10, s11]] = self.s;
        let m0 = [s00 - c * s10, s01 - c * s11, sd_v, z];
        let m1 = [s10, s11, z, sd_b];
        let a = norm4(m0);
        let u = [m0[0] / a, m0[1] / a, m0[2] / a, z];
        let c1 = m1[0] * u[0] + m1[1] * u[1] + m1[2] * u[2];
        let w = [
            m1[0] - c1 * u[0],
            m1[1] - c1 * u[1],
            m1[2] - c1 * u[2],
            sd_b,
        ];
        self.s = [[a, z], [c1, norm4(w)]];
    }

    /// Measurement of v with noise variance `r` > 0 (Potter). Returns the
    /// gain (K_v, K_b).
    pub(crate) fn update_speed(&mut self, r: T) -> (T, T) {
        let [[s00, s01], [s10, s11]] = self.s;
        let g_v = s00 * s00 + s01 * s01;
        let g_b = s10 * s00 + s11 * s01;
        let alpha = g_v + r;
        let beta = T::one() / (alpha + (alpha * r).sqrt());
        self.s = [
            [s00 - beta * g_v * s00, s01 - beta * g_v * s01],
            [s10 - beta * g_b * s00, s11 - beta * g_b * s01],
        ];
        (g_v / alpha, g_b / alpha)
    }

    /// Scales the v row of S by `f` > 0: P_vv × f², P_vb × f.
    pub(crate) fn scale_speed(&mut self, f: T) {
        self.s[0] = [self.s[0][0] * f, self.s[0][1] * f];
    }

    /// Scales the b row of S by `f` > 0: P_bb × f², P_vb × f.
    pub(crate) fn scale_bias(&mut self, f: T) {
        self.s[1] = [self.s[1][0] * f, self.s[1][1] * f];
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    /// The textbook covariance form in f64, to compare with.
    #[derive(Clone, Copy)]
    struct Plain {
        vv: f64,
        vb: f64,
        bb: f64,
    }

    impl Plain {
        fn predict(&mut self, c: f64, qv: f64, qb: f64) {
            let (vv, vb, bb) = (self.vv, self.vb, self.bb);
            self.vv = vv - 2.0 * c * vb + c * c * bb + qv;
            self.vb = vb - c * bb;
            self.bb = bb + qb;
        }
        fn update(&mut self, r: f64) -> (f64, f64) {
            let s = self.vv + r;
            let (kv, kb) = (self.vv / s, self.vb / s);
            let (vv, vb, bb) = (self.vv, self.vb, self.bb);
            self.vv = vv - kv * vv;
            self.vb = vb - kv * vb;
            self.bb = bb - kb * vb;
            (kv, kb)
        }
    }

    #[test]
    fn matches_the_covariance_form() {
        let mut sq = SqrtCov::diagonal(1.0_f64, 0.5);
        let mut p = Plain {
            vv: 1.0,
            vb: 0.0,
            bb: 0.25,
        };
        for k in 0..5000 {
            let c = if k % 7 == 0 { 0.0 } else { 1e-3 };
            sq.predict(c, 1e-4, 3e-5);
            p.predict(c, 1e-8, 9e-10);
            for _ in 0..(k % 4) {
                let (kv, kb) = sq.update_speed(2.5e-3);
                let (pv, pb) = p.update(2.5e-3);
                assert!((kv - pv).abs() < 1e-12 && (kb - pb).abs() < 1e-12);
            }
            let rel = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1e-12);
            assert!(rel(sq.p_vv(), p.vv), "{k}: {} {}", sq.p_vv(), p.vv);
            assert!(rel(sq.p_bb(), p.bb), "{k}: {} {}", sq.p_bb(), p.bb);
            assert!((sq.p_vb() - p.vb).abs() <= 1e-9 * (p.vv * p.bb).sqrt());
        }
    }

    /// det(P) in f64 from S in f32: det(S)², ≥ 0 by construction; positive
    /// as long as S is not singular.
    fn det(s: &SqrtCov<f32>) -> f64 {
        let [[a, b], [c, d]] = s.s.map(|r| r.map(f64::from));
        let det_s = a * d - b * c;
        det_s * det_s
    }

    proptest! {
        /// Any sequence of predictions and updates in f32, over ten
        /// orders of magnitude of noise, keeps P positive definite.
        #[test]
        fn stays_positive_definite_in_f32(
            steps in proptest::collection::vec(
                (0.0f32..1e-2, (1.0f32..10.0, -8i32..0), (1.0f32..10.0, -8i32..0), (1.0f32..10.0, -8i32..2), 0usize..8),
                1..400,
            )
        ) {
            let mut sq = SqrtCov::diagonal(1.0_f32, 0.5);
            let value = |(m, e): (f32, i32)| m * 10f32.powi(e);
            for (c, qv, qb, r, updates) in steps {
                sq.predict(c, value(qv), value(qb));
                for _ in 0..updates {
                    sq.update_speed(value(r));
                }
                prop_assert!(sq.p_vv() > 0.0 && sq.p_bb() > 0.0);
                prop_assert!(sq.p_vv().is_finite() && sq.p_bb().is_finite());
                let d = det(&sq);
                prop_assert!(d > 0.0, "det {d}");
                let (vv, vb, bb) = (f64::from(sq.p_vv()), f64::from(sq.p_vb()), f64::from(sq.p_bb()));
                prop_assert!(vb * vb <= vv * bb * (1.0 + 1e-5), "{vv} {vb} {bb}");
            }
        }
    }
}

//! μ of the double-exponential curve and its e^x in AVX-512 instructions
//! (x86-64, feature `avx512`), each lane bit for bit
//! [`AdhesionCurve::mu`](crate::AdhesionCurve::mu): the kernels the DE's
//! AVX-512 lanes call (`antislip-estimator`), kept here with the curve and
//! its portable lane kernel ([`lanes`](crate::LaneExp)), whose constants
//! they share.
//!
//! [`exp8`] is libm's `exp` on its common path (−708.39 < x ≤ −2⁻²⁸), the
//! lane kernel of `lanes.rs` with two of its steps in one instruction each:
//! ⌊u⌋ by `vrndscalepd` (that kernel's rint and correction give the same
//! integer) and the scaling by 2^−m by `vscalefpd` (one correctly rounded
//! product by a power of two, as that kernel's multiplication by 2^−m built
//! from its bits). Every other operation is one correctly rounded IEEE
//! operation, in the same order. A chunk with a lane outside the common
//! path is recomputed by [`DoubleExponential::mu_lanes`] (or
//! `mu_lanes_packed`).
//!
//! The instructions come from `pulp`'s safe wrappers; the caller holds a
//! [`V4`] (the proof, checked at run time, that the processor has
//! AVX-512 F/BW/CD/DQ/VL).

use core::arch::x86_64::{__m512d, _CMP_GT_OQ, _CMP_LE_OQ, _CMP_LT_OQ};

use pulp::bytemuck::cast;
pub use pulp::x86::V4;

use crate::lanes::f64_kernel;
use crate::{DoubleExponential, Real};

/// libm's `exp` \[–\] of the 8 lanes of `x` \[–\] on its common path
/// (−708.39 < x ≤ −2⁻²⁸); returns e^x and the mask of the lanes outside
/// that path (garbage there).
#[inline(always)]
fn exp8(v4: V4, x: __m512d) -> (__m512d, u8) {
    use f64_kernel::*;
    let f = v4.avx512f;
    let set = |c: f64| f._mm512_set1_pd(c);
    let u = f._mm512_sub_pd(set(0.5), f._mm512_mul_pd(set(INV_LN2), x));
    // Round towards −∞, exceptions suppressed.
    let floor = f._mm512_roundscale_pd::<0x09>(u);
    let m = f._mm512_maskz_mov_pd(f._mm512_cmp_pd_mask::<_CMP_LE_OQ>(x, set(HALF_LN2)), floor);
    let hi = f._mm512_add_pd(x, f._mm512_mul_pd(m, set(LN2_HI)));
    let lo = f._mm512_mul_pd(m, set(LN2_LO));
    let r = f._mm512_add_pd(hi, lo);
    let rr = f._mm512_mul_pd(r, r);
    let p = f._mm512_add_pd(set(P4), f._mm512_mul_pd(rr, set(P5)));
    let p = f._mm512_add_pd(set(P3), f._mm512_mul_pd(rr, p));
    let p = f._mm512_add_pd(set(P2), f._mm512_mul_pd(rr, p));
    let p = f._mm512_add_pd(set(P1), f._mm512_mul_pd(rr, p));
    let c = f._mm512_sub_pd(r, f._mm512_mul_pd(rr, p));
    let q = f._mm512_div_pd(f._mm512_mul_pd(r, c), f._mm512_sub_pd(set(2.0), c));
    let y = f._mm512_add_pd(set(1.0), f._mm512_add_pd(f._mm512_add_pd(q, lo), hi));
    let e = f._mm512_scalef_pd(y, f._mm512_sub_pd(set(0.0), m));
    let common = f._mm512_cmp_pd_mask::<_CMP_LE_OQ>(x, set(TINY))
        & f._mm512_cmp_pd_mask::<_CMP_GT_OQ>(x, set(HUGE));
    (e, !common)
}

impl DoubleExponential<f64> {
    /// μ(v_s) \[–\] at the 8 slip velocities \[m/s\] of `v`, as
    /// [`mu_lanes`](Self::mu_lanes) computes it (|v|, −a|v| and −b|v|, the
    /// two exponentials, c1·e_a − c2·e_b, the odd extension) in AVX-512
    /// instructions; each lane bit for bit
    /// [`AdhesionCurve::mu`](crate::AdhesionCurve::mu). The whole chunk
    /// goes through `mu_lanes` when a lane leaves the common path.
    #[inline(always)]
    #[must_use]
    pub fn mu8_avx512(&self, v4: V4, v: [f64; 8]) -> [f64; 8] {
        let f = v4.avx512f;
        let set = |c: f64| f._mm512_set1_pd(c);
        let x: __m512d = cast(v);
        let magnitude = f._mm512_abs_pd(x);
        let (ea, out_a) = exp8(v4, f._mm512_mul_pd(set(-self.a()), magnitude));
        let (eb, out_b) = exp8(v4, f._mm512_mul_pd(set(-self.b()), magnitude));
        if out_a | out_b != 0 {
            return self.mu_lanes(v);
        }
        let m = f._mm512_sub_pd(
            f._mm512_mul_pd(set(self.c1()), ea),
            f._mm512_mul_pd(set(self.c2()), eb),
        );
        let negative = f._mm512_cmp_pd_mask::<_CMP_LT_OQ>(x, set(0.0));
        let mu = v4.avx512dq._mm512_mask_xor_pd(m, negative, m, set(-0.0));
        cast(mu)
    }

    /// μ(v_s) \[–\] at the 4 slip velocities \[m/s\] of `v`, with both
    /// exponentials of each in one register (e^(−a|v|) in lanes 0..4,
    /// e^(−b|v|) in lanes 4..8), as
    /// [`mu_lanes_packed`](Self::mu_lanes_packed) computes it; each lane
    /// bit for bit [`AdhesionCurve::mu`](crate::AdhesionCurve::mu). The
    /// whole chunk goes through `mu_lanes_packed` when a lane leaves the
    /// common path.
    #[inline(always)]
    #[must_use]
    pub fn mu4_avx512(&self, v4: V4, v: [f64; 4]) -> [f64; 4] {
        let mut x = [0.0; 8];
        for l in 0..4 {
            let magnitude = Real::abs(v[l]);
            x[l] = -self.a() * magnitude;
            x[4 + l] = -self.b() * magnitude;
        }
        let (e, outside) = exp8(v4, cast(x));
        if outside != 0 {
            return self.mu_lanes_packed::<8, 4>(v);
        }
        let e: [f64; 8] = cast(e);
        let mut mu = [0.0; 4];
        for l in 0..4 {
            let m = self.c1() * e[l] - self.c2() * e[4 + l];
            mu[l] = if v[l] < 0.0 { -m } else { m };
        }
        mu
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{AdhesionCurve, Preset};

    /// A xorshift stream.
    fn stream(mut s: u64) -> impl FnMut() -> u64 {
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        }
    }

    /// Every lane of `mu8_avx512` and `mu4_avx512` has `mu`'s bits: the
    /// presets and random curves, at random slips of either sign over
    /// 10⁻⁹..10³ m/s, zero, ±0, NaN, ±∞ and slips past libm's thresholds
    /// (whose chunks take the fallback). Skipped (passes) on a processor
    /// without AVX-512.
    #[test]
    fn avx512_mu_is_the_scalar_mu() {
        let Some(v4) = V4::try_new() else {
            return;
        };
        let mut next = stream(0x9e37_79b9_7f4a_7c15);
        let mut curves: Vec<DoubleExponential<f64>> =
            Preset::ALL.iter().map(|p| p.curve::<f64>()).collect();
        while curves.len() < 40 {
            let u = |x: u64| (x >> 11) as f64 / (1u64 << 53) as f64;
            let (c1, c2) = (0.05 + 0.5 * u(next()), 0.5 * u(next()));
            let (a, b) = (0.01 + 5.0 * u(next()), 0.01 + 50.0 * u(next()));
            if let Ok(c) = DoubleExponential::new(c1, c2, a, b) {
                curves.push(c);
            }
        }
        let edges = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            -f64::INFINITY,
            1e-300,
            1e300,
            -800.0,
        ];
        let mut fallbacks = 0;
        for curve in &curves {
            for round in 0..200 {
                let v: [f64; 8] = core::array::from_fn(|l| {
                    if round % 17 == 0 {
                        edges[(l + round) % edges.len()]
                    } else {
                        let e = (next() >> 11) as f64 / (1u64 << 53) as f64 * 12.0 - 9.0;
                        let sign = if next() & 1 == 0 { 1.0 } else { -1.0 };
                        sign * libm::pow(10.0, e)
                    }
                });
                let mu8 = curve.mu8_avx512(v4, v);
                let mu4 = curve.mu4_avx512(v4, [v[0], v[1], v[2], v[3]]);
                for l in 0..8 {
                    let want = curve.mu(v[l]).to_bits();
                    assert_eq!(mu8[l].to_bits(), want, "mu8 {curve:?} at {}", v[l]);
                    if l < 4 {
                        assert_eq!(mu4[l].to_bits(), want, "mu4 {curve:?} at {}", v[l]);
                    }
                }
                fallbacks += usize::from(round % 17 == 0);
            }
        }
        assert!(fallbacks > 0);
    }
}

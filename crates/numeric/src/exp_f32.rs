//! e^x in single precision without a division: `Real::exp` for `f32`.
//!
//! Every μ evaluation costs two exponentials, and the paper's DE spends
//! 15 050 of them per 16 ms period, so on a Cortex-M4F this function sets
//! whether the paper-faithful period fits (issue 8). libm's `expf`
//! (FreeBSD's) has the same accuracy but divides once per call (VDIV.F32: 14
//! cycles on the M4) and branches on five argument ranges; this one reduces
//! the argument, evaluates a polynomial and scales by 2^k, in 60–75 % of the
//! instructions (see `firmware/README.md`).
//!
//! **Accuracy**, checked over every `f32` in (−110, 89) against the
//! double-precision e^x (2.24e9 arguments, a one-off exhaustive run; the
//! tests check a strided subset): at most 0.989 ulp, so the result is always
//! one of the two floats around e^x (libm's `expf`: at most 0.910 ulp); not
//! the nearest float for 0.81 % of arguments (libm: 0.86 %); monotone
//! non-decreasing over the whole range, as libm's.
//!
//! Only IEEE single-precision +, −, × and bit moves: the same bits on every
//! platform (no fused multiply-add: Rust never contracts `a * b + c`).

/// log2(e), rounded to `f32`.
const LOG2_E: f32 = core::f32::consts::LOG2_E;
/// 1.5·2²³: adding it to |y| < 2²² rounds y to the nearest integer (ties
/// to even), left in the low mantissa bits.
const ROUNDER: f32 = 12_582_912.0;
/// ln 2 split in two (Cody and Waite): the high part has 16 significant
/// bits, so k·LN2_HI is exact for |k| ≤ 2⁸ (FreeBSD's constants).
const LN2_HI: f32 = f32::from_bits(0x3f31_7200);
/// ln 2 − LN2_HI.
const LN2_LO: f32 = f32::from_bits(0x35bf_be8e);
/// e^r ≈ 1 + r + r²·(C2 + r·(C3 + r·(C4 + r·(C5 + r·C6)))) on
/// |r| ≤ ln2/2: minimax of the relative error (Lawson's iteration on 4 000
/// Chebyshev points), 3.1e-9 before rounding to `f32`.
const C2: f32 = 0.499_999_94;
const C3: f32 = 0.166_665_21;
const C4: f32 = 0.041_668_39;
const C5: f32 = 0.008_368_71;
const C6: f32 = 0.001_381_461_3;
/// The fast path's range: inside it 2^k·p stays a normal float (k ∈ [−125,
/// 127], p ∈ [0.70, 1.42]), so the scaling is an exponent-field add.
/// Outside (overflow, results near or below the smallest normal, NaN) libm's
/// `expf` answers.
const FAST_LOW: f32 = -86.5;
const FAST_HIGH: f32 = 88.0;

/// e^x \[–\] of x \[–\], faithfully rounded (≤ 0.989 ulp), monotone; NaN for
/// NaN, +∞ above 88.72, 0 below −103.97.
#[inline]
pub(crate) fn exp_f32(x: f32) -> f32 {
    // `!(a && b)` so that NaN takes the slow path.
    if !(x > FAST_LOW && x < FAST_HIGH) {
        return outside_the_fast_range(x);
    }
    // x = k·ln2 + r, k = round(x·log2 e), |r| ≤ ln2/2 (plus rounding).
    let shifted = x * LOG2_E + ROUNDER;
    let k = shifted.to_bits() as i32 - ROUNDER.to_bits() as i32;
    let kf = shifted - ROUNDER;
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    let q = C2 + r * (C3 + r * (C4 + r * (C5 + r * C6)));
    let p = 1.0 + (r + r * r * q);
    // p·2^k: add k to the exponent field (no overflow in the fast range).
    f32::from_bits((p.to_bits() as i32 + (k << 23)) as u32)
}

/// libm's `expf`, on a path the register allocator may treat as cold (so
/// that a search loop keeps the kernel's constants in registers).
#[cold]
#[inline(never)]
fn outside_the_fast_range(x: f32) -> f32 {
    libm::expf(x)
}

#[cfg(test)]
mod tests {
    use super::exp_f32;

    /// |y − e^x| in units of the last place of e^x rounded to `f32`, with
    /// the double-precision e^x as the truth.
    fn ulp_error(y: f32, x: f32) -> f64 {
        let exact = libm::exp(f64::from(x));
        let nearest = exact as f32;
        let b = nearest.to_bits();
        let ulp = f64::from(f32::from_bits(b + 1)) - f64::from(nearest);
        (f64::from(y) - exact).abs() / ulp
    }

    #[test]
    fn faithful_over_a_stride_of_every_float_in_the_fast_range() {
        // Every 97th bit pattern of (−86.5, 88): about 19 M arguments, the
        // exponent's every binade and every k.
        let mut worst = 0.0_f64;
        let mut count = 0_u32;
        let mut bits = 0_u32;
        loop {
            let x = f32::from_bits(bits);
            if x > -86.5 && x < 88.0 {
                worst = worst.max(ulp_error(exp_f32(x), x));
                count += 1;
            }
            bits = match bits.checked_add(97) {
                Some(b) => b,
                None => break,
            };
        }
        assert!(count > 19_000_000, "{count} arguments");
        assert!(worst < 1.0, "worst {worst} ulp");
    }

    #[test]
    fn as_accurate_as_libm_where_mu_is_evaluated() {
        // The exponents of μ: −a·|v_s| for v_s ∈ [0, 10] m/s, a ≤ 2.
        let mut ours = 0.0_f64;
        let mut theirs = 0.0_f64;
        for i in 0..=200_000 {
            let x = -20.0 * i as f32 / 200_000.0;
            ours = ours.max(ulp_error(exp_f32(x), x));
            theirs = theirs.max(ulp_error(libm::expf(x), x));
        }
        assert!(ours < 1.0 && theirs < 1.0, "ours {ours}, libm {theirs}");
    }

    #[test]
    fn monotone_across_every_reduction_boundary() {
        // Where k changes (x = (k + ½)·ln2) the polynomial is evaluated at
        // both ends of its interval; the result must not step down there.
        for k in -124..=126 {
            let centre = (k as f32 + 0.5) * core::f32::consts::LN_2;
            let mut x = f32::from_bits(centre.to_bits().wrapping_sub(2000));
            if centre < 0.0 {
                x = f32::from_bits(centre.to_bits() + 2000);
            }
            let mut previous = exp_f32(x);
            for _ in 0..4000 {
                x = next_up(x);
                let y = exp_f32(x);
                assert!(y >= previous, "steps down at {x:e} (k = {k})");
                previous = y;
            }
        }
    }

    fn next_up(x: f32) -> f32 {
        if x == 0.0 {
            f32::from_bits(1)
        } else if x > 0.0 {
            f32::from_bits(x.to_bits() + 1)
        } else {
            f32::from_bits(x.to_bits() - 1)
        }
    }

    fn next_down(x: f32) -> f32 {
        -next_up(-x)
    }

    #[test]
    fn exact_values_and_the_edges_of_the_range() {
        assert_eq!(exp_f32(0.0), 1.0);
        assert_eq!(exp_f32(-0.0), 1.0);
        assert_eq!(exp_f32(core::f32::consts::LN_2), 2.0);
        assert!(exp_f32(f32::NAN).is_nan());
        assert_eq!(exp_f32(f32::INFINITY), f32::INFINITY);
        assert_eq!(exp_f32(f32::NEG_INFINITY), 0.0);
        assert_eq!(exp_f32(89.0), f32::INFINITY);
        assert_eq!(exp_f32(-104.0), 0.0);
        // Across each end of the fast path: ordered and within 1 ulp.
        for edge in [-86.5_f32, 88.0] {
            let xs = [next_down(edge), edge, next_up(edge)];
            let ys = xs.map(exp_f32);
            assert!(ys[0] <= ys[1] && ys[1] <= ys[2], "{ys:?}");
            for x in xs {
                assert!(ulp_error(exp_f32(x), x) < 1.0);
            }
        }
        // Results below the smallest normal come from libm, exactly.
        assert_eq!(exp_f32(-90.0), libm::expf(-90.0));
    }
}

//! e^x and μ of several arguments at once ("lanes"), each lane bit for bit
//! the scalar function: [`LaneExp::exp_lanes`] equals [`Real::exp`] and
//! [`DoubleExponential::mu_lanes`] equals [`AdhesionCurve::mu`](crate::AdhesionCurve::mu) on every
//! lane, for every argument.
//!
//! Each lane performs the same IEEE-754 operations, in the same order, as
//! the scalar kernel (libm's `exp` for `f64`, FreeBSD's algorithm as musl
//! has it; this crate's `exp_f32` for `f32`): written over arrays with no
//! branch inside the common range, the compiler turns them into SIMD
//! instructions where the target has them (SSE2 on every x86-64, wider
//! where enabled), and runs them one lane after the other where it has
//! none (a Cortex-M4F). IEEE addition, subtraction, multiplication and
//! division are correctly rounded, so the vector instruction gives the same
//! bits as the scalar one; Rust never contracts `a * b + c` into a fused
//! multiply-add, so no rounding is lost or gained. A lane whose argument
//! lies outside the common range (NaN, ±∞, overflow, underflow, |x| tiny)
//! is recomputed with the scalar function.
//!
//! The equality is tested exhaustively for `f32` over every argument of the
//! fast range and on edges, strides and random arguments for `f64`
//! (see the tests).

use crate::{DoubleExponential, Real};

/// A [`Real`] whose e^x can be evaluated on `L` lanes at once, each lane
/// bit-identical to [`Real::exp`]. Implemented for `f32` and `f64`.
pub trait LaneExp: Real {
    /// e^x \[–\] of each lane of `x` \[–\]: lane `l` of the result equals
    /// `x[l].exp()` bit for bit, NaN, infinities and subnormals included.
    ///
    /// ```
    /// use antislip_adhesion::{LaneExp, Real};
    ///
    /// let x = [-3.5_f64, -0.25, 0.0, 1e-300, 2.0, -800.0, f64::NAN, 710.0];
    /// let y = f64::exp_lanes(x);
    /// for (x, y) in x.iter().zip(y) {
    ///     assert_eq!(x.exp().to_bits(), y.to_bits());
    /// }
    /// ```
    fn exp_lanes<const L: usize>(x: [Self; L]) -> [Self; L];
}

/// FreeBSD's (musl's, libm's) constants of `exp` in double precision.
pub(crate) mod f64_kernel {
    /// ln 2, high part (its low 32 bits are zero: k·LN2_HI is exact).
    pub(crate) const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
    /// ln 2 − LN2_HI.
    pub(crate) const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    /// 1 / ln 2: libm's INVLN2, 0x3ff71547_652b82fe, which is `LOG2_E`.
    pub(crate) const INV_LN2: f64 = core::f64::consts::LOG2_E;
    /// The Remez polynomial of r·(e^r + 1)/(e^r − 1) − 2 in r².
    pub(crate) const P1: f64 = 1.666_666_666_666_660_190_37e-01;
    pub(crate) const P2: f64 = -2.777_777_777_701_559_338_42e-03;
    pub(crate) const P3: f64 = 6.613_756_321_437_934_361_17e-05;
    pub(crate) const P4: f64 = -1.653_390_220_546_525_153_90e-06;
    pub(crate) const P5: f64 = 4.138_136_797_057_238_460_39e-08;
    /// libm branches on the high word hx of |x| (bits 62..32). For x < 0,
    /// hx ≥ h ⟺ x ≤ −(the float with high word h and low word 0), and
    /// hx > h ⟺ x ≤ −(the float with high word h + 1): its branch points
    /// as floats, so that lanes compare floats.
    /// hx > 0x3e30_0000 (|x| > 2⁻²⁸): not returned as 1 + x.
    pub(crate) const TINY: f64 = -f64::from_bits(0x3e30_0001 << 32);
    /// hx > 0x3fd6_2e42 (|x| > ½ ln 2): k ≠ 0.
    pub(crate) const HALF_LN2: f64 = -f64::from_bits(0x3fd6_2e43 << 32);
    /// hx ≥ 0x4086_232b (|x| ≥ 708.39): overflow, underflow, NaN, ±∞.
    pub(crate) const HUGE: f64 = -f64::from_bits(0x4086_232b << 32);
    /// 2⁵²: (u + 2⁵²) − 2⁵² rounds 0 ≤ u < 2⁵¹ to the nearest integer.
    pub(crate) const TWO_52: f64 = 4_503_599_627_370_496.0;
    /// 2⁵² + 1023: this − m holds 1023 − m, the biased exponent of 2^−m,
    /// in its low mantissa bits.
    pub(crate) const BIASED: f64 = 4_503_599_627_371_519.0;
}

/// True when the lanes' kernel ([`f64_kernel`]) gives libm's `exp` for
/// `x`: −708.39 < x < −2⁻²⁸ (as libm's high words), where libm reduces,
/// evaluates and scales by 2^k with k ∈ [−1022, 0], a single
/// multiplication. The exponents of μ, −a·|v_s|, are negative; other
/// arguments (positive, tiny, huge, NaN) take the scalar function.
#[inline(always)]
fn f64_common(x: f64) -> bool {
    x <= f64_kernel::TINY && x > f64_kernel::HUGE
}

/// libm's `exp` for negative x on its common path ([`f64_common`]), as one
/// branch-free sequence of the same IEEE operations.
///
/// libm computes k three ways, by the size of |x|: `(x/ln2 − ½) as i32`
/// (truncation) for |x| ≥ 1.5 ln 2, −1 above ½ ln 2, and 0 below, where it
/// skips the reduction (hi = x, lo = 0). Here m = −k ≥ 0 is a float: the
/// truncation of t = x/ln2 − ½ < 0 is −⌊u⌋ with u = −t = ½ − x/ln2
/// (rounding to nearest is symmetric, so this u is −t to the bit), and
/// ⌊u⌋ = rint(u) − [rint(u) > u] with rint(u) = (u + 2⁵²) − 2⁵², exact for
/// the u < 1024 of the common path; above ½ ln 2 and below 1.5 ln 2 this
/// ⌊u⌋ is 1, libm's −k there. With m for −k, libm's x − k·LN2_HI is
/// x + m·LN2_HI, its lo = k·LN2_LO is −(m·LN2_LO), and hi − lo is
/// hi + m·LN2_LO: the same roundings (negation is exact), and for m = 0
/// the same values as its k = 0 branch (x + 0 = x). libm's scalbn(y, k)
/// multiplies by 2^k once for k ≥ −1022; 2^−m is built from the bits of
/// (2⁵² + 1023) − m. Garbage (never a panic) for other arguments.
#[inline(always)]
fn f64_kernel(x: f64) -> f64 {
    use f64_kernel::*;
    let u = 0.5 - INV_LN2 * x;
    let nearest = (u + TWO_52) - TWO_52;
    let floor = nearest - if nearest > u { 1.0 } else { 0.0 };
    let m = if x <= HALF_LN2 { floor } else { 0.0 };
    let hi = x + m * LN2_HI;
    let lo = m * LN2_LO;
    let r = hi + lo;
    let rr = r * r;
    let c = r - rr * (P1 + rr * (P2 + rr * (P3 + rr * (P4 + rr * P5))));
    let y = 1.0 + (r * c / (2.0 - c) + lo + hi);
    let scale = f64::from_bits((BIASED - m).to_bits() << 52);
    y * scale
}

impl LaneExp for f64 {
    #[inline(always)]
    fn exp_lanes<const L: usize>(x: [f64; L]) -> [f64; L] {
        let mut y = [0.0; L];
        let mut outside = false;
        for l in 0..L {
            y[l] = f64_kernel(x[l]);
            outside |= !f64_common(x[l]);
        }
        if outside {
            for l in 0..L {
                if !f64_common(x[l]) {
                    y[l] = Real::exp(x[l]);
                }
            }
        }
        y
    }
}

/// This crate's `exp_f32` constants (see `exp_f32.rs`, whose kernel this
/// is, lane for lane).
mod f32_kernel {
    pub(crate) const LOG2_E: f32 = core::f32::consts::LOG2_E;
    pub(crate) const ROUNDER: f32 = 12_582_912.0;
    pub(crate) const LN2_HI: f32 = f32::from_bits(0x3f31_7200);
    pub(crate) const LN2_LO: f32 = f32::from_bits(0x35bf_be8e);
    pub(crate) const C2: f32 = 0.499_999_94;
    pub(crate) const C3: f32 = 0.166_665_21;
    pub(crate) const C4: f32 = 0.041_668_39;
    pub(crate) const C5: f32 = 0.008_368_71;
    pub(crate) const C6: f32 = 0.001_381_461_3;
    pub(crate) const FAST_LOW: f32 = -86.5;
    pub(crate) const FAST_HIGH: f32 = 88.0;
}

/// True inside `exp_f32`'s fast range (−86.5, 88); false for NaN.
#[inline(always)]
fn f32_common(x: f32) -> bool {
    x > f32_kernel::FAST_LOW && x < f32_kernel::FAST_HIGH
}

/// `exp_f32`'s fast path: Cody–Waite reduction, the degree-6 polynomial,
/// 2^k by an exponent-field add (wrapping, so that arguments outside the
/// range give garbage, never a panic).
#[inline(always)]
fn f32_kernel(x: f32) -> f32 {
    use f32_kernel::*;
    let shifted = x * LOG2_E + ROUNDER;
    let k = (shifted.to_bits() as i32).wrapping_sub(ROUNDER.to_bits() as i32);
    let kf = shifted - ROUNDER;
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    let q = C2 + r * (C3 + r * (C4 + r * (C5 + r * C6)));
    let p = 1.0 + (r + r * r * q);
    f32::from_bits((p.to_bits() as i32).wrapping_add(k.wrapping_shl(23)) as u32)
}

impl LaneExp for f32 {
    #[inline(always)]
    fn exp_lanes<const L: usize>(x: [f32; L]) -> [f32; L] {
        let mut y = [0.0; L];
        let mut outside = false;
        for l in 0..L {
            y[l] = f32_kernel(x[l]);
            outside |= !f32_common(x[l]);
        }
        if outside {
            for l in 0..L {
                if !f32_common(x[l]) {
                    y[l] = Real::exp(x[l]);
                }
            }
        }
        y
    }
}

/// |x|, as libm's `fabs` computes it (the sign bit cleared).
#[inline(always)]
fn magnitude<T: Real>(x: T) -> T {
    x.abs()
}

impl<T: LaneExp> DoubleExponential<T> {
    /// μ(v_s) of (4) at `L` slip velocities \[m/s\] at once: lane `l` equals
    /// [`mu`](crate::AdhesionCurve::mu)`(slip_velocity[l])` bit for bit (the same
    /// operations: |v_s|, the two exponentials, c1·e^(−a|v_s|) −
    /// c2·e^(−b|v_s|), the odd extension), so a search may evaluate a batch
    /// of trials with it and still compute what the scalar search computes.
    ///
    /// ```
    /// use antislip_adhesion::{AdhesionCurve, Preset};
    ///
    /// let dry = Preset::Dry.curve::<f32>();
    /// let v = [0.01_f32, 0.5, 1.2, 3.0, 9.99, -1.0, 0.0, 40.0];
    /// let mu = dry.mu_lanes(v);
    /// for (v, mu) in v.iter().zip(mu) {
    ///     assert_eq!(dry.mu(*v).to_bits(), mu.to_bits());
    /// }
    /// ```
    #[inline(always)]
    pub fn mu_lanes<const L: usize>(&self, slip_velocity: [T; L]) -> [T; L] {
        let (c1, c2, a, b) = (self.c1(), self.c2(), self.a(), self.b());
        let mut xa = [T::ZERO; L];
        let mut xb = [T::ZERO; L];
        for l in 0..L {
            let v = magnitude(slip_velocity[l]);
            xa[l] = -a * v;
            xb[l] = -b * v;
        }
        let ea = T::exp_lanes(xa);
        let eb = T::exp_lanes(xb);
        let mut mu = [T::ZERO; L];
        for l in 0..L {
            let m = c1 * ea[l] - c2 * eb[l];
            mu[l] = if slip_velocity[l] < T::ZERO { -m } else { m };
        }
        mu
    }

    /// [`mu_lanes`](Self::mu_lanes) of `H` slip velocities \[m/s\] with
    /// both exponentials of each in one call of `L` = 2·`H` lanes (e^(−a|v|)
    /// in lanes 0..H, e^(−b|v|) in lanes H..L): the same bits, in half the
    /// instructions where `H` lanes fill only half a register (4 `f64` or 8
    /// `f32` where a register holds 8 or 16).
    ///
    /// ```
    /// use antislip_adhesion::{AdhesionCurve, Preset};
    ///
    /// let wet = Preset::Wet.curve::<f64>();
    /// let v = [0.3, -1.5, 0.0, 7.0];
    /// let mu = wet.mu_lanes_packed::<8, 4>(v);
    /// for (v, mu) in v.iter().zip(mu) {
    ///     assert_eq!(wet.mu(*v).to_bits(), mu.to_bits());
    /// }
    /// ```
    #[inline(always)]
    pub fn mu_lanes_packed<const L: usize, const H: usize>(&self, slip_velocity: [T; H]) -> [T; H] {
        const { assert!(L == 2 * H) };
        let (c1, c2, a, b) = (self.c1(), self.c2(), self.a(), self.b());
        let mut x = [T::ZERO; L];
        for l in 0..H {
            let v = magnitude(slip_velocity[l]);
            x[l] = -a * v;
            x[H + l] = -b * v;
        }
        let e = T::exp_lanes(x);
        let mut mu = [T::ZERO; H];
        for l in 0..H {
            let m = c1 * e[l] - c2 * e[H + l];
            mu[l] = if slip_velocity[l] < T::ZERO { -m } else { m };
        }
        mu
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{AdhesionCurve, Preset};

    /// A small xorshift generator (no dependency), deterministic.
    struct XorShift(u64);
    impl XorShift {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
    }

    fn same_bits_f64(x: [f64; 8]) {
        let y = f64::exp_lanes(x);
        for (x, y) in x.iter().zip(y) {
            let s = libm::exp(*x);
            assert!(
                s.to_bits() == y.to_bits() || (s.is_nan() && y.is_nan()),
                "exp({x:e}) [{:#018x}]: lanes {y:e}, libm {s:e}",
                x.to_bits()
            );
        }
    }

    fn same_bits_f32(x: [f32; 8]) {
        let y = f32::exp_lanes(x);
        for (x, y) in x.iter().zip(y) {
            let s = Real::exp(*x);
            assert!(
                s.to_bits() == y.to_bits() || (s.is_nan() && y.is_nan()),
                "exp({x:e}) [{:#010x}]: lanes {y:e}, scalar {s:e}",
                x.to_bits()
            );
        }
    }

    /// Every `stride`-th f32 bit pattern of the fast range (−86.5, 88), and
    /// every 4093rd of the rest (outside, NaN, ±∞), 8 lanes at a time;
    /// returns how many were compared.
    fn f32_by_stride(stride: u32) -> u64 {
        let mut batch = [0.0_f32; 8];
        let mut fill = 0;
        let mut count = 0_u64;
        let mut bits = 0_u32;
        loop {
            let x = f32::from_bits(bits);
            if (f32_common(x) && bits.is_multiple_of(stride)) || bits.is_multiple_of(4093) {
                batch[fill] = x;
                fill += 1;
                count += 1;
                if fill == 8 {
                    same_bits_f32(batch);
                    fill = 0;
                }
            }
            bits = match bits.checked_add(1) {
                Some(b) => b,
                None => break,
            };
        }
        count
    }

    #[test]
    fn f32_every_13th_argument_of_the_fast_range() {
        assert!(f32_by_stride(13) > 170_000_000);
    }

    /// Every f32 of the fast range, 2.2e9 arguments: `cargo test --release
    /// -p antislip-adhesion -- --ignored exhaustive` (about 1.5 min).
    #[test]
    #[ignore = "exhaustive, 2.2e9 arguments: run with --release --ignored"]
    fn f32_exhaustive_over_the_fast_range() {
        assert!(f32_by_stride(1) > 2_200_000_000);
    }

    #[test]
    fn f64_edges_of_every_branch_of_libm() {
        // The kernel's thresholds, as |x| and as high words, with ±, and
        // the floats around each.
        let mut edges = vec![
            0.0,
            f64::MIN_POSITIVE,
            5e-324,
            2f64.powi(-28),
            0.5 * core::f64::consts::LN_2,
            1.5 * core::f64::consts::LN_2,
            core::f64::consts::LN_2,
            1.0,
            708.396_418_532_264_106_22,
            709.782_712_893_383_973_096,
            745.133_219_101_941_108_42,
            1e308,
            f64::MAX,
            f64::INFINITY,
        ];
        for hw in [0x3e30_0000_u64, 0x3fd6_2e42, 0x3ff0_a2b2, 0x4086_232b] {
            edges.push(f64::from_bits(hw << 32));
            edges.push(f64::from_bits((hw << 32) | 0xffff_ffff));
            edges.push(f64::from_bits((hw + 1) << 32));
        }
        // Each k's rounding boundary |x| = (k + ½)·ln 2, k up to 1022.
        for k in 0..1023 {
            edges.push((f64::from(k) + 0.5) * core::f64::consts::LN_2);
        }
        let mut xs = Vec::new();
        for e in edges {
            for d in -3_i64..=3 {
                let b = (e.to_bits() as i64 + d).max(0) as u64;
                let x = f64::from_bits(b);
                xs.push(x);
                xs.push(-x);
            }
        }
        xs.push(f64::NAN);
        xs.push(-f64::NAN);
        xs.push(f64::from_bits(0x7ff0_0000_0000_0001));
        while xs.len() % 8 != 0 {
            xs.push(1.0);
        }
        for chunk in xs.chunks(8) {
            same_bits_f64(chunk.try_into().unwrap());
        }
    }

    #[test]
    fn f64_random_and_strided_arguments() {
        let mut rng = XorShift(0x9e37_79b9_7f4a_7c15);
        let mut x = [0.0_f64; 8];
        // 16 M arguments uniform in [−760, 760], the whole kernel range.
        for _ in 0..2_000_000 {
            for v in &mut x {
                *v = ((rng.next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1520.0;
            }
            same_bits_f64(x);
        }
        // 4 M arguments uniform in the exponents μ uses, −a·v for v ≤ 10 m/s,
        // a ≤ 3 s/m.
        for _ in 0..500_000 {
            for v in &mut x {
                *v = -((rng.next() >> 11) as f64 / (1u64 << 53) as f64) * 30.0;
            }
            same_bits_f64(x);
        }
        // 4 M random bit patterns (every binade, NaNs, infinities).
        for _ in 0..500_000 {
            for v in &mut x {
                *v = f64::from_bits(rng.next());
            }
            same_bits_f64(x);
        }
        // A stride through every bit pattern of |x| ≤ 800 (both signs): the
        // high word steps by about 2⁻¹⁰ of a binade.
        let top = 800.0_f64.to_bits();
        let step = top / 4_000_000;
        let mut b = 0_u64;
        let mut i = 0;
        while b < top {
            x[i] = f64::from_bits(b);
            x[i + 1] = -f64::from_bits(b);
            i += 2;
            if i == 8 {
                same_bits_f64(x);
                i = 0;
            }
            b += step;
        }
    }

    #[test]
    fn constants_are_libms_bits() {
        use f64_kernel::*;
        assert_eq!(INV_LN2.to_bits(), 0x3ff7_1547_652b_82fe);
        assert_eq!(LN2_HI.to_bits(), 0x3fe6_2e42_fee0_0000);
        assert_eq!(LN2_LO.to_bits(), 0x3dea_39ef_3579_3c76);
        assert_eq!(P1.to_bits(), 0x3fc5_5555_5555_553e);
        assert_eq!(P2.to_bits(), 0xbf66_c16c_16be_bd93);
        assert_eq!(P3.to_bits(), 0x3f11_566a_af25_de2c);
        assert_eq!(P4.to_bits(), 0xbebb_bd41_c5d2_6bf1);
        assert_eq!(P5.to_bits(), 0x3e66_3769_72be_a4d0);
    }

    #[test]
    fn a_wrong_kernel_is_caught() {
        // The tests above must see a one-ulp change: perturb the f64 kernel's
        // result and the f32 kernel's polynomial and count mismatches.
        let mut rng = XorShift(3);
        let mut f64_diff = 0;
        let mut f32_diff = 0;
        for _ in 0..10_000 {
            let x = -((rng.next() >> 11) as f64 / (1u64 << 53) as f64) * 30.0;
            let wrong = f64::from_bits(f64_kernel(x).to_bits() ^ 1);
            f64_diff += usize::from(wrong.to_bits() != libm::exp(x).to_bits());
            let xf = x as f32;
            let r = xf * 0.5;
            let wrong = f32_kernel(xf) * (1.0 + r * f32::EPSILON);
            f32_diff += usize::from(wrong.to_bits() != Real::exp(xf).to_bits());
        }
        assert_eq!(f64_diff, 10_000);
        assert!(f32_diff > 5_000, "{f32_diff}");
    }

    #[test]
    fn mu_lanes_equals_mu_on_every_preset_and_odd_arguments() {
        let mut rng = XorShift(77);
        for preset in Preset::ALL {
            let c64 = preset.curve::<f64>();
            let c32 = preset.curve::<f32>();
            for _ in 0..20_000 {
                let mut v = [0.0_f64; 8];
                for x in &mut v {
                    *x = ((rng.next() >> 11) as f64 / (1u64 << 53) as f64 - 0.2) * 15.0;
                }
                v[7] = 0.0;
                v[6] = -0.0;
                let m = c64.mu_lanes(v);
                let vf = v.map(|x| x as f32);
                let mf = c32.mu_lanes(vf);
                let v4: [f64; 4] = core::array::from_fn(|l| v[4 + l]);
                let m4 = c64.mu_lanes_packed::<8, 4>(v4);
                let vf8: [f32; 8] = core::array::from_fn(|l| vf[l]);
                let mf8 = c32.mu_lanes_packed::<16, 8>(vf8);
                let m2 = c64.mu_lanes_packed::<4, 2>([v[0], v[7]]);
                for l in 0..8 {
                    assert_eq!(m[l].to_bits(), c64.mu(v[l]).to_bits(), "v = {}", v[l]);
                    assert_eq!(mf[l].to_bits(), c32.mu(vf[l]).to_bits(), "v = {}", vf[l]);
                    assert_eq!(mf8[l].to_bits(), mf[l].to_bits(), "packed, v = {}", vf[l]);
                }
                for l in 0..4 {
                    assert_eq!(m4[l].to_bits(), m[4 + l].to_bits(), "packed, v = {}", v4[l]);
                }
                assert_eq!(m2.map(f64::to_bits), [m[0], m[7]].map(f64::to_bits));
            }
        }
    }
}

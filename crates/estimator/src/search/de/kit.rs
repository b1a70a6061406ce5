//! The lane operations of the DE's lane search (`lanes.rs`) that a compiler
//! does poorly from array code (measured): comparisons of lanes into the
//! bits of a word (the winners of a chunk, the rejected digits, the readers
//! of a member), the rejected triples ranked 8 at a time, the trials'
//! members looked up in the population, the winners moved into it, the best
//! of them, and μ of a chunk of trials. [`Portable`] writes them over
//! arrays, for every target; [`Avx512`] (x86-64 with `std`, chosen at run
//! time) with AVX-512 instructions through `pulp`'s safe wrappers:
//! comparisons into mask registers, permutations of the population held in
//! registers (`f32`), masked moves, a masked maximum, and μ in `f64` by
//! the curve's own AVX-512 kernels
//! (`DoubleExponential::<f64>::mu8_avx512` / `mu4_avx512`, in
//! `antislip-adhesion`, with its e^x). Every implementation gives the same
//! bits: the comparisons, integer arithmetic and moves round nothing, and
//! the adhesion crate's kernels perform libm's operations, each correctly
//! rounded (its tests compare them with `mu`); the tests here compare the
//! two kits on random and edge inputs (NaN, ±0, ties, subnormals,
//! arguments past libm's thresholds) and the AVX-512 kit's μ against
//! [`AdhesionCurve::mu`](antislip_adhesion::AdhesionCurve::mu).
//!
//! Arrays in the lane search are built with [`array`] rather than
//! `core::array::from_fn`: in a function as large as the inlined search,
//! the compiler left `from_fn` as a call returning its array through memory
//! (measured: a third of the `f32` search's time).

use antislip_adhesion::{DoubleExponential, LaneExp};

use crate::lane::{MAX_POPULATION, mu_of};
pub(crate) use crate::lane::{Row, array};

use super::ranked_others;

/// Lane operations on behalf of the lane search, on floats `T`; every
/// implementation computes the same bits.
pub(crate) trait Kit<T>: Masks {
    /// `table[index[c + l]]` for the `C` lanes l of the chunk at `c`
    /// (c + C ≤ 64), every index < `n`.
    fn lookup<const C: usize>(
        self,
        table: &Row<T>,
        index: &[u8; MAX_POPULATION],
        c: usize,
        n: usize,
    ) -> [T; C];

    /// Bit l set when `a[l] > b[l]` (IEEE: false when either is NaN), for the
    /// `C` ≤ 64 lanes of a chunk.
    fn greater<const C: usize>(self, a: &[T; C], b: &[T; C]) -> u64;

    /// μ(v_s) \[–\] of `curve` at the `L` slip velocities \[m/s\] of `v`,
    /// each lane bit for bit [`AdhesionCurve::mu`](antislip_adhesion::AdhesionCurve::mu).
    fn mu<const L: usize>(self, curve: &DoubleExponential<T>, v: [T; L]) -> [T; L];

    /// `into[r] = from[r]` where bit r (< `W` ≤ 64) of `mask` is set.
    fn select<const W: usize>(
        self,
        mask: u64,
        from: &[T; MAX_POPULATION],
        into: &mut [T; MAX_POPULATION],
    );

    /// The running maximum of the scalar search over the members in `mask`
    /// (r < `W` ≤ 64), in order: from (`best`, `value`), each r whose
    /// `values[r] > value` becomes (r, values\[r\]). No value in `mask` is
    /// NaN.
    fn best<const W: usize>(
        self,
        mask: u64,
        values: &[T; MAX_POPULATION],
        best: usize,
        value: T,
    ) -> (usize, T);
}

/// Lane operations on behalf of the lane search, on integers; every
/// implementation computes the same bits.
pub(crate) trait Masks: Copy {
    /// Bit i set (i < `W` ≤ 64) when the digits `others[0][i]`,
    /// `others[1][i]`, `others[2][i]` and `i` are not four distinct numbers.
    fn repeated<const W: usize>(self, others: &[[u8; MAX_POPULATION]; 3]) -> u64;

    /// `ranked_others(words[l], index[l], n)` for the 8 lanes l, as three
    /// arrays of r1, r2, r3.
    fn ranked(self, words: [u32; 8], index: [u64; 8], n: usize) -> [[u64; 8]; 3];

    /// Bit j set (j < `W` ≤ 64) when trial j reads member `r`: `r` is one
    /// of `others[0][j]`, `others[1][j]`, `others[2][j]`.
    fn readers<const W: usize>(self, others: &[[u8; MAX_POPULATION]; 3], r: u8) -> u64;
}

/// The flags `flag(0)`, …, `flag(N − 1)` as the bits of a u64, flag j in
/// bit j.
#[inline(always)]
pub(super) fn bits<const N: usize>(flag: impl Fn(usize) -> bool) -> u64 {
    let mut bits = 0_u64;
    for j in 0..N {
        bits |= u64::from(flag(j)) << (j & 63);
    }
    bits
}

/// The kit written over arrays, for every target.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Portable;

impl<T: LaneExp> Kit<T> for Portable {
    #[inline(always)]
    fn mu<const L: usize>(self, curve: &DoubleExponential<T>, v: [T; L]) -> [T; L] {
        mu_of(curve, v)
    }

    #[inline(always)]
    fn lookup<const C: usize>(
        self,
        table: &Row<T>,
        index: &[u8; MAX_POPULATION],
        c: usize,
        _n: usize,
    ) -> [T; C] {
        let mask = MAX_POPULATION - 1;
        array(table.0[0], |l| table.0[usize::from(index[(c + l) & mask])])
    }

    #[inline(always)]
    fn greater<const C: usize>(self, a: &[T; C], b: &[T; C]) -> u64 {
        bits::<C>(|l| a[l] > b[l])
    }

    #[inline(always)]
    fn select<const W: usize>(
        self,
        mask: u64,
        from: &[T; MAX_POPULATION],
        into: &mut [T; MAX_POPULATION],
    ) {
        let mut m = mask;
        while m != 0 {
            let r = m.trailing_zeros() as usize & (MAX_POPULATION - 1);
            m &= m - 1;
            into[r] = from[r];
        }
    }

    #[inline(always)]
    fn best<const W: usize>(
        self,
        mask: u64,
        values: &[T; MAX_POPULATION],
        mut best: usize,
        mut value: T,
    ) -> (usize, T) {
        let mut m = mask;
        while m != 0 {
            let r = m.trailing_zeros() as usize & (MAX_POPULATION - 1);
            m &= m - 1;
            if values[r] > value {
                best = r;
                value = values[r];
            }
        }
        (best, value)
    }
}

impl Masks for Portable {
    #[inline(always)]
    fn ranked(self, words: [u32; 8], index: [u64; 8], n: usize) -> [[u64; 8]; 3] {
        let mut out = [[0; 8]; 3];
        for l in 0..8 {
            let (r1, r2, r3) = ranked_others(words[l], index[l] as usize, n);
            out[0][l] = r1 as u64;
            out[1][l] = r2 as u64;
            out[2][l] = r3 as u64;
        }
        out
    }

    #[inline(always)]
    fn repeated<const W: usize>(self, others: &[[u8; MAX_POPULATION]; 3]) -> u64 {
        bits::<W>(|i| {
            let (r1, r2, r3) = (others[0][i], others[1][i], others[2][i]);
            let me = i as u8;
            (r1 == me) | (r2 == me) | (r3 == me) | (r1 == r2) | (r1 == r3) | (r2 == r3)
        })
    }

    #[inline(always)]
    fn readers<const W: usize>(self, others: &[[u8; MAX_POPULATION]; 3], r: u8) -> u64 {
        bits::<W>(|j| (others[0][j] == r) | (others[1][j] == r) | (others[2][j] == r))
    }
}

#[cfg(all(target_arch = "x86_64", feature = "std"))]
pub(crate) use avx512::Avx512;

#[cfg(all(target_arch = "x86_64", feature = "std"))]
mod avx512 {
    use core::arch::x86_64::__m512i;

    use pulp::bytemuck::cast;
    use pulp::x86::V4;

    use antislip_adhesion::DoubleExponential;

    use super::{Kit, MAX_POPULATION, Masks, Portable, Row};
    use crate::lane::Greater512;

    /// The kit in AVX-512 (F, BW): a comparison of 8 f64, 16 f32, 8 u64 or
    /// 64 bytes gives a mask register, moved to a word as it is.
    #[derive(Debug, Clone, Copy)]
    pub(crate) struct Avx512(pub(crate) V4);

    impl<T: Greater512> Kit<T> for Avx512 {
        #[inline(always)]
        fn mu<const L: usize>(self, curve: &DoubleExponential<T>, v: [T; L]) -> [T; L] {
            T::mu512(self.0, curve, v)
        }

        #[inline(always)]
        fn lookup<const C: usize>(
            self,
            table: &Row<T>,
            index: &[u8; MAX_POPULATION],
            c: usize,
            n: usize,
        ) -> [T; C] {
            if !T::PERMUTE || C != T::LANES || !c.is_multiple_of(C) {
                return Portable.lookup(table, index, c, n);
            }
            let found = T::lookup512(self.0, table, index, c, n);
            super::array(found[0], |l| found[l & 15])
        }

        #[inline(always)]
        fn greater<const C: usize>(self, a: &[T; C], b: &[T; C]) -> u64 {
            if !C.is_multiple_of(T::LANES) {
                return Portable.greater(a, b);
            }
            let mut bits = 0;
            for k in 0..C / T::LANES {
                let lanes = k * T::LANES..(k + 1) * T::LANES;
                let chunk = T::greater512(self.0, &a[lanes.clone()], &b[lanes]);
                bits |= chunk << ((k * T::LANES) & 63);
            }
            bits
        }

        #[inline(always)]
        fn select<const W: usize>(
            self,
            mask: u64,
            from: &[T; MAX_POPULATION],
            into: &mut [T; MAX_POPULATION],
        ) {
            for k in 0..W.div_ceil(T::LANES) {
                T::select512(self.0, mask, from, into, k);
            }
        }

        /// The largest value in `mask`: the first member that holds it
        /// wins if it beats `value` (the running maximum keeps the first
        /// of equals), else nothing changes.
        #[inline(always)]
        fn best<const W: usize>(
            self,
            mask: u64,
            values: &[T; MAX_POPULATION],
            best: usize,
            value: T,
        ) -> (usize, T) {
            let (top, holders) = T::max512::<W>(self.0, mask, values);
            if top > value && holders != 0 {
                let r = holders.trailing_zeros() as usize & (MAX_POPULATION - 1);
                (r, values[r])
            } else {
                (best, value)
            }
        }
    }

    impl Masks for Avx512 {
        /// `digit` three times (radices n − 1, n − 2, n − 3), then each
        /// digit moved past the indices already taken, as
        /// `ranked_others`, 8 lanes at a time.
        #[inline(always)]
        fn ranked(self, words: [u32; 8], index: [u64; 8], n: usize) -> [[u64; 8]; 3] {
            let f = self.0.avx512f;
            let word = f._mm512_cvtepu32_epi64(cast(words));
            let i: __m512i = cast(index);
            let radix = |m: usize| f._mm512_set1_epi64(m as i64);
            let p1 = f._mm512_mul_epu32(word, radix(n - 1));
            let p2 = f._mm512_mul_epu32(p1, radix(n - 2));
            let p3 = f._mm512_mul_epu32(p2, radix(n - 3));
            let [r1, r2, r3] = [p1, p2, p3].map(|p| f._mm512_srli_epi64::<32>(p));
            let one = f._mm512_set1_epi64(1);
            // r + 1 where r ≥ past.
            let skip = |r: __m512i, past: __m512i| {
                f._mm512_mask_add_epi64(r, f._mm512_cmpge_epu64_mask(r, past), r, one)
            };
            let r1 = skip(r1, i);
            let (lo, hi) = (f._mm512_min_epu64(i, r1), f._mm512_max_epu64(i, r1));
            let r2 = skip(skip(r2, lo), hi);
            let (s0, s2) = (f._mm512_min_epu64(lo, r2), f._mm512_max_epu64(hi, r2));
            let sum = f._mm512_add_epi64(f._mm512_add_epi64(lo, hi), r2);
            let s1 = f._mm512_sub_epi64(f._mm512_sub_epi64(sum, s0), s2);
            let r3 = skip(skip(skip(r3, s0), s1), s2);
            [r1, r2, r3].map(cast)
        }

        #[inline(always)]
        fn repeated<const W: usize>(self, others: &[[u8; MAX_POPULATION]; 3]) -> u64 {
            let v4 = self.0;
            let me: [u8; MAX_POPULATION] = super::array(0, |i| i as u8);
            let [r1, r2, r3]: [__m512i; 3] = others.map(cast);
            let me: __m512i = cast(me);
            let eq = |a, b| v4.avx512bw._mm512_cmpeq_epi8_mask(a, b);
            let repeated =
                eq(r1, me) | eq(r2, me) | eq(r3, me) | eq(r1, r2) | eq(r1, r3) | eq(r2, r3);
            repeated & (u64::MAX >> ((64 - W) & 63))
        }

        /// Three byte comparisons of 64 lanes into mask registers.
        #[inline(always)]
        fn readers<const W: usize>(self, others: &[[u8; MAX_POPULATION]; 3], r: u8) -> u64 {
            let v4 = self.0;
            let [r1, r2, r3]: [__m512i; 3] = others.map(cast);
            let r = v4.avx512f._mm512_set1_epi8(r as i8);
            let eq = |a| v4.avx512bw._mm512_cmpeq_epi8_mask(a, r);
            (eq(r1) | eq(r2) | eq(r3)) & (u64::MAX >> ((64 - W) & 63))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A xorshift stream for the tests.
    fn stream(mut s: u64) -> impl FnMut() -> u64 {
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        }
    }

    #[test]
    fn bits_are_the_flags_in_order() {
        let flags: [bool; 64] = core::array::from_fn(|j| (j * 7 + j / 5) % 3 == 0);
        let b = bits::<64>(|j| flags[j]);
        for (j, &f) in flags.iter().enumerate() {
            assert_eq!((b >> j) & 1 == 1, f, "bit {j}");
        }
        assert_eq!(bits::<16>(|j| flags[j]), b & 0xffff);
        assert_eq!(bits::<64>(|_| true), u64::MAX);
    }

    /// The portable kit against a direct reading of each definition.
    #[test]
    fn portable_kit_is_its_definition() {
        let mut next = stream(3);
        for round in 0..2_000 {
            let n = 4 + round % 61;
            let others: [[u8; 64]; 3] =
                core::array::from_fn(|_| core::array::from_fn(|_| (next() % n as u64) as u8));
            let r = Portable.repeated::<64>(&others);
            let [r1, r2, r3] = &others;
            for (i, ((&a, &b), &c)) in r1.iter().zip(r2).zip(r3).enumerate() {
                let d = [a, b, c, i as u8];
                let distinct = (0..4).all(|a| (0..a).all(|b| d[a] != d[b]));
                assert_eq!((r >> i) & 1 == 1, !distinct, "trial {i}: {d:?}");
            }
            for r in 0..=n as u8 {
                let readers = Portable.readers::<64>(&others, r);
                for j in 0..64 {
                    let reads = r1[j] == r || r2[j] == r || r3[j] == r;
                    assert_eq!((readers >> j) & 1 == 1, reads, "trial {j} reads {r}?");
                }
                assert_eq!(Portable.readers::<16>(&others, r), readers & 0xffff);
            }
            let a: [f64; 16] = core::array::from_fn(|_| (next() % 5) as f64 - 2.0);
            let b: [f64; 16] = core::array::from_fn(|_| (next() % 5) as f64 - 2.0);
            let g = Portable.greater(&a, &b);
            for l in 0..16 {
                assert_eq!((g >> l) & 1 == 1, a[l] > b[l]);
            }
        }
    }

    /// The AVX-512 kit gives the portable kit's bits (where the processor
    /// has AVX-512), NaN, ±0 and ties included.
    #[cfg(all(target_arch = "x86_64", feature = "std"))]
    #[test]
    fn avx512_kit_is_the_portable_kit() {
        let Some(v4) = pulp::x86::V4::try_new() else {
            return;
        };
        let kit = Avx512(v4);
        let mut next = stream(11);
        let odd = [f64::NAN, -0.0, 0.0, 1.0, -1.0, f64::INFINITY, 1e-310, 2.0];
        for round in 0..5_000 {
            let n = 4 + round % 61;
            let others: [[u8; 64]; 3] =
                core::array::from_fn(|_| core::array::from_fn(|_| (next() % n as u64) as u8));
            assert_eq!(
                kit.repeated::<64>(&others),
                Portable.repeated::<64>(&others)
            );
            assert_eq!(
                kit.repeated::<32>(&others),
                Portable.repeated::<32>(&others)
            );
            assert_eq!(
                kit.repeated::<16>(&others),
                Portable.repeated::<16>(&others)
            );
            // Readers of every member (and of one no trial reads).
            for r in 0..=n as u8 {
                for (k, p) in [
                    (
                        kit.readers::<64>(&others, r),
                        Portable.readers::<64>(&others, r),
                    ),
                    (
                        kit.readers::<56>(&others, r),
                        Portable.readers::<56>(&others, r),
                    ),
                    (
                        kit.readers::<16>(&others, r),
                        Portable.readers::<16>(&others, r),
                    ),
                ] {
                    assert_eq!(k, p, "readers of {r}");
                }
            }
            let a: [f64; 64] = core::array::from_fn(|_| odd[(next() % 8) as usize]);
            let b: [f64; 64] = core::array::from_fn(|_| odd[(next() % 8) as usize]);
            assert_eq!(kit.greater(&a, &b), Portable.greater(&a, &b));
            let a32: [f32; 64] = a.map(|x| x as f32);
            let b32: [f32; 64] = b.map(|x| x as f32);
            assert_eq!(kit.greater(&a32, &b32), Portable.greater(&a32, &b32));
            let a16: [f32; 16] = core::array::from_fn(|l| a32[l]);
            let b16: [f32; 16] = core::array::from_fn(|l| b32[l]);
            assert_eq!(kit.greater(&a16, &b16), Portable.greater(&a16, &b16));
            let a4: [f64; 4] = core::array::from_fn(|l| a[l]);
            let b4: [f64; 4] = core::array::from_fn(|l| b[l]);
            assert_eq!(kit.greater(&a4, &b4), Portable.greater(&a4, &b4));
            assert_eq!(
                kit.repeated::<56>(&others),
                Portable.repeated::<56>(&others)
            );

            // Ranked triples of 8 trials (indices < n, some repeated).
            let words: [u32; 8] = core::array::from_fn(|_| next() as u32);
            let index: [u64; 8] = core::array::from_fn(|_| next() % n as u64);
            assert_eq!(
                kit.ranked(words, index, n),
                Portable.ranked(words, index, n)
            );

            // Look-ups in a table of arbitrary bits, every chunk, both widths.
            let t64 = Row(core::array::from_fn(|_| f64::from_bits(next())));
            let t32 = Row(core::array::from_fn(|_| f32::from_bits(next() as u32)));
            for c in (0..64).step_by(8) {
                let x: [f64; 8] = kit.lookup(&t64, &others[1], c, n);
                let y: [f64; 8] = Portable.lookup(&t64, &others[1], c, n);
                assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits));
            }
            for c in (0..64).step_by(16) {
                let x: [f32; 16] = kit.lookup(&t32, &others[2], c, n);
                let y: [f32; 16] = Portable.lookup(&t32, &others[2], c, n);
                assert_eq!(x.map(f32::to_bits), y.map(f32::to_bits), "n {n}, c {c}");
                let x: [f32; 4] = kit.lookup(&t32, &others[0], c, n);
                let y: [f32; 4] = Portable.lookup(&t32, &others[0], c, n);
                assert_eq!(x.map(f32::to_bits), y.map(f32::to_bits));
            }

            // Selects and the running best, NaN-free values with ties and ±0.
            let mask = next() & next() & low(n);
            let values: [f64; 64] =
                core::array::from_fn(|_| [-0.0, 0.0, 0.5, 0.25, -1.0][(next() % 5) as usize]);
            let (mut p, mut q) = (a, a);
            kit.select::<64>(mask, &b, &mut p);
            Portable.select::<64>(mask, &b, &mut q);
            assert_eq!(p.map(f64::to_bits), q.map(f64::to_bits));
            let start = (round % 64, [-2.0, 0.0, 0.25][round % 3]);
            let k = kit.best::<64>(mask, &values, start.0, start.1);
            let p = Portable.best::<64>(mask, &values, start.0, start.1);
            assert_eq!((k.0, k.1.to_bits()), (p.0, p.1.to_bits()), "mask {mask:x}");
            let v32: [f32; 64] = values.map(|x| x as f32);
            let (mut p, mut q) = (a32, a32);
            kit.select::<64>(mask, &b32, &mut p);
            Portable.select::<64>(mask, &b32, &mut q);
            assert_eq!(p.map(f32::to_bits), q.map(f32::to_bits));
            let k = kit.best::<64>(mask, &v32, start.0, start.1 as f32);
            let p = Portable.best::<64>(mask, &v32, start.0, start.1 as f32);
            assert_eq!((k.0, k.1.to_bits()), (p.0, p.1.to_bits()));
        }
    }

    /// The AVX-512 μ (its own exponential: `vrndscalepd`, `vscalefpd`)
    /// gives `DoubleExponential::mu`'s bits on 1 to 16 lanes: random slip
    /// velocities over curves whose exponents range from tiny to past
    /// libm's overflow threshold, and ±0, negatives, NaN, ±∞, subnormals.
    #[cfg(all(target_arch = "x86_64", feature = "std"))]
    #[test]
    fn avx512_mu_is_the_scalar_mu() {
        use antislip_adhesion::{AdhesionCurve, Preset};
        let Some(v4) = pulp::x86::V4::try_new() else {
            return;
        };
        let kit = Avx512(v4);
        let mut next = stream(29);
        let mut unit = move || (next() >> 11) as f64 / (1u64 << 53) as f64;
        let odd = [
            0.0,
            -0.0,
            1e-310,
            -1e-310,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-12,
            3.7e-9,
            1.0,
            -2.5,
            700.0,
            1e6,
        ];
        let mut curves: Vec<DoubleExponential<f64>> =
            Preset::ALL.iter().map(|p| p.curve()).collect();
        for _ in 0..200 {
            let a = 1e-3 * libm::pow(1e5, unit());
            let b = a * (1.01 + 50.0 * unit());
            let c1 = 0.02 + unit();
            let c2 = c1 * (a / b * 1.001 + (2.0 - a / b) * unit());
            if let Ok(c) = DoubleExponential::new(c1, c2, a, b) {
                curves.push(c);
            }
        }
        let mut checked = 0;
        for curve in &curves {
            for round in 0..400 {
                let v: [f64; 16] = core::array::from_fn(|l| {
                    if (round + l) % 7 == 0 {
                        odd[(round * 3 + l) % odd.len()]
                    } else {
                        let scale = [0.01, 1.0, 10.0, 100.0][(round + l) % 4];
                        (unit() - 0.1) * scale
                    }
                });
                let same = |a: &[f64], b: &[f64]| {
                    a.iter()
                        .zip(b)
                        .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
                };
                let reference: Vec<f64> = v.iter().map(|&x| curve.mu(x)).collect();
                let m16: [f64; 16] = Kit::<f64>::mu(kit, curve, v);
                assert!(same(&m16, &reference), "16 lanes {v:?}");
                let v8: [f64; 8] = core::array::from_fn(|l| v[l]);
                let m8: [f64; 8] = Kit::<f64>::mu(kit, curve, v8);
                assert!(same(&m8, &reference[..8]), "8 lanes {v8:?}");
                let v4: [f64; 4] = core::array::from_fn(|l| v[8 + l]);
                let m4: [f64; 4] = Kit::<f64>::mu(kit, curve, v4);
                assert!(same(&m4, &reference[8..12]), "4 lanes {v4:?}");
                let v2 = [v[12], v[13]];
                let m2: [f64; 2] = Kit::<f64>::mu(kit, curve, v2);
                assert!(same(&m2, &reference[12..14]), "2 lanes {v2:?}");
                checked += 30;
            }
        }
        assert!(checked > 1_000_000, "{checked}");
    }

    /// The lowest `n` bits.
    fn low(n: usize) -> u64 {
        u64::MAX >> (64 - n)
    }
}

//! The floats the DE's lane search runs on, below both [`Float`](crate::Float)
//! and `search` (this module imports neither): [`LaneFloat`], the bound
//! that [`Float`](crate::Float) adds for the lanes; the population row
//! [`Row`]; the always-inlined array builder [`array`]; μ of a chunk
//! [`mu_of`]; and, on x86-64 with `std`, `Greater512`: the operations on
//! one AVX-512 register of `f32` or `f64` that the DE's AVX-512 kit
//! (`search/de/kit.rs`) is built from.

use antislip_adhesion::{DoubleExponential, LaneExp};

/// Largest DE population: the population lives in a fixed array of this
/// size (no allocation).
pub const MAX_POPULATION: usize = 64;

/// A population's 64 values aligned to 64 bytes, so that each 64 bytes of
/// them are one aligned register, and 192 entries more (unused), so that
/// any byte indexes it: a look-up by a `u8` needs neither a mask nor a
/// bounds check.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub struct Row<E>(pub [E; 4 * MAX_POPULATION]);

impl<E: Copy> Row<E> {
    /// `values`, then `fill` in the entries past them.
    #[inline(always)]
    pub(crate) fn new(values: [E; MAX_POPULATION], fill: E) -> Self {
        let mut row = [fill; 4 * MAX_POPULATION];
        row[..MAX_POPULATION].copy_from_slice(&values);
        Self(row)
    }

    /// The 64 values.
    #[inline(always)]
    pub(crate) fn values(&self) -> &[E; MAX_POPULATION] {
        let (values, _) = self.0.split_first_chunk().unwrap_or_else(|| unreachable!());
        values
    }

    /// The 64 values, to change.
    #[inline(always)]
    pub(crate) fn values_mut(&mut self) -> &mut [E; MAX_POPULATION] {
        let (values, _) = self
            .0
            .split_first_chunk_mut()
            .unwrap_or_else(|| unreachable!());
        values
    }
}

/// `[f(0), …, f(N − 1)]`, always inlined (the standard library's array
/// constructor is not always inlined into a search this large, and then
/// returns its array through memory).
#[inline(always)]
pub(crate) fn array<E: Copy, const N: usize>(zero: E, f: impl Fn(usize) -> E) -> [E; N] {
    let mut a = [zero; N];
    for (i, x) in a.iter_mut().enumerate() {
        *x = f(i);
    }
    a
}

/// μ of `L` trials \[–\]: [`DoubleExponential::mu_lanes`], or where `L`
/// lanes fill at most half an AVX-512 register (2 or 4 `f64`, 2, 4 or 8
/// `f32`) [`DoubleExponential::mu_lanes_packed`], both exponentials of each
/// trial in one register (the same bits).
#[inline(always)]
pub(crate) fn mu_of<T: LaneExp, const L: usize>(curve: &DoubleExponential<T>, v: [T; L]) -> [T; L] {
    let single = core::mem::size_of::<T>() == 4;
    match L {
        2 => {
            let mu = curve.mu_lanes_packed::<4, 2>(array(T::ZERO, |l| v[l % L]));
            array(T::ZERO, |l| mu[l & 1])
        }
        4 => {
            let mu = curve.mu_lanes_packed::<8, 4>(array(T::ZERO, |l| v[l % L]));
            array(T::ZERO, |l| mu[l & 3])
        }
        8 if single => {
            let mu = curve.mu_lanes_packed::<16, 8>(array(T::ZERO, |l| v[l % L]));
            array(T::ZERO, |l| mu[l & 7])
        }
        _ => curve.mu_lanes(v),
    }
}

#[cfg(all(target_arch = "x86_64", feature = "std"))]
pub(crate) use avx512::Greater512;

/// What the lane search needs of a float beyond [`Float`](crate::Float):
/// `f32` and `f64` (sealed: `Greater512` is private to the crate).
#[cfg(all(target_arch = "x86_64", feature = "std"))]
pub trait LaneFloat: avx512::Greater512 {}

/// What the lane search needs of a float beyond [`Float`](crate::Float):
/// `f32` and `f64` (sealed: `Greater512` is private to the crate).
#[cfg(not(all(target_arch = "x86_64", feature = "std")))]
pub trait LaneFloat {}

impl LaneFloat for f32 {}
impl LaneFloat for f64 {}

#[cfg(all(target_arch = "x86_64", feature = "std"))]
mod avx512 {
    use core::arch::x86_64::{__m128i, __m512, __m512d, _CMP_EQ_OQ, _CMP_GT_OQ};

    use pulp::bytemuck::cast;
    use pulp::x86::V4;

    use antislip_adhesion::{DoubleExponential, LaneExp};

    use super::{MAX_POPULATION, Row, mu_of};

    /// The comparison of one AVX-512 register of `T`, `a > b` ordered (as
    /// Rust's `>`), lane l in bit l.
    pub trait Greater512: LaneExp {
        /// Lanes per register.
        const LANES: usize;
        /// Whether [`Kit::lookup`] permutes the table's registers (f32:
        /// four registers of 16, two permutations and a blend) rather than
        /// gathering (f64: eight registers of 8, where the permutations and
        /// blends cost more than the gather; measured).
        const PERMUTE: bool;
        /// `a > b` on one register's lanes.
        fn greater512(v4: V4, a: &[Self], b: &[Self]) -> u64;
        /// μ of `curve` at the lanes of `v`, as [`DoubleExponential::mu`]
        /// bit for bit: in AVX-512 instructions where `L` fills a register
        /// (8 `f64`), else [`mu_of`].
        fn mu512<const L: usize>(
            v4: V4,
            curve: &DoubleExponential<Self>,
            v: [Self; L],
        ) -> [Self; L];
        /// The look-up of one register of indices (at `c`, a multiple of
        /// [`LANES`](Self::LANES)) in `table`, in the first `LANES` lanes.
        fn lookup512(
            v4: V4,
            table: &Row<Self>,
            index: &[u8; MAX_POPULATION],
            c: usize,
            n: usize,
        ) -> [Self; 16];
        /// Register `k` of `into` with the lanes of `from` where `mask`'s
        /// bits for it are set.
        fn select512(
            v4: V4,
            mask: u64,
            from: &[Self; MAX_POPULATION],
            into: &mut [Self; MAX_POPULATION],
            k: usize,
        );
        /// The largest of `values` where `mask` is set (−∞ if none), and
        /// the members equal to it.
        fn max512<const W: usize>(
            v4: V4,
            mask: u64,
            values: &[Self; MAX_POPULATION],
        ) -> (Self, u64);
    }

    impl Greater512 for f64 {
        const LANES: usize = 8;
        const PERMUTE: bool = false;
        #[inline(always)]
        fn mu512<const L: usize>(v4: V4, curve: &DoubleExponential<f64>, v: [f64; L]) -> [f64; L] {
            if L == 16 {
                let lo = curve.mu8_avx512(v4, super::array(0.0, |l| v[l % L]));
                let hi = curve.mu8_avx512(v4, super::array(0.0, |l| v[(8 + l) % L]));
                return super::array(0.0, |l| if l < 8 { lo[l & 7] } else { hi[l & 7] });
            }
            if L <= 4 {
                // Both exponentials of each trial in one register.
                let mu = curve.mu4_avx512(v4, super::array(0.0, |l| v[l % L]));
                return super::array(0.0, |l| mu[l & 3]);
            }
            if L != 8 {
                return mu_of(curve, v);
            }
            let mu = curve.mu8_avx512(v4, super::array(0.0, |l| v[l % L]));
            super::array(0.0, |l| mu[l & 7])
        }
        #[inline(always)]
        fn greater512(v4: V4, a: &[f64], b: &[f64]) -> u64 {
            let a: [f64; 8] = super::array(0.0, |l| a[l]);
            let b: [f64; 8] = super::array(0.0, |l| b[l]);
            u64::from(
                v4.avx512f
                    ._mm512_cmp_pd_mask::<_CMP_GT_OQ>(cast(a), cast(b)),
            )
        }
        /// The table's registers permuted two at a time (16 entries, index
        /// bits 0–3), blended by index bits 4 and 5; as few as `n` needs.
        #[inline(always)]
        fn lookup512(
            v4: V4,
            table: &Row<f64>,
            index: &[u8; MAX_POPULATION],
            c: usize,
            n: usize,
        ) -> [f64; 16] {
            let f = v4.avx512f;
            let t = table.0.as_chunks::<8>().0;
            let reg = |k: usize| -> __m512d { cast(t[k & 7]) };
            let eight = index.as_chunks::<8>().0[(c / 8) & 7];
            let i =
                f._mm512_cvtepu8_epi64(cast::<[u64; 2], __m128i>([u64::from_le_bytes(eight), 0]));
            let pair = |k: usize| f._mm512_permutex2var_pd(reg(2 * k), i, reg(2 * k + 1));
            let v = if n <= 16 {
                pair(0)
            } else {
                let bit4 = f._mm512_test_epi64_mask(i, f._mm512_set1_epi64(16));
                let low = f._mm512_mask_blend_pd(bit4, pair(0), pair(1));
                if n <= 32 {
                    low
                } else {
                    let bit5 = f._mm512_test_epi64_mask(i, f._mm512_set1_epi64(32));
                    let high = f._mm512_mask_blend_pd(bit4, pair(2), pair(3));
                    f._mm512_mask_blend_pd(bit5, low, high)
                }
            };
            let v: [f64; 8] = cast(v);
            super::array(0.0, |l| v[l & 7])
        }
        #[inline(always)]
        fn select512(
            v4: V4,
            mask: u64,
            from: &[f64; MAX_POPULATION],
            into: &mut [f64; MAX_POPULATION],
            k: usize,
        ) {
            let k = k & 7;
            let a = from.as_chunks::<8>().0[k];
            let b = &mut into.as_chunks_mut::<8>().0[k];
            let v = v4
                .avx512f
                ._mm512_mask_mov_pd(cast(*b), (mask >> (8 * k)) as u8, cast(a));
            *b = cast(v);
        }
        #[inline(always)]
        fn max512<const W: usize>(v4: V4, mask: u64, values: &[f64; MAX_POPULATION]) -> (f64, u64) {
            let f = v4.avx512f;
            let regs = values.as_chunks::<8>().0;
            let low = f._mm512_set1_pd(f64::NEG_INFINITY);
            let mut top = low;
            for k in 0..W.div_ceil(8) {
                let v = f._mm512_mask_mov_pd(low, (mask >> (8 * (k & 7))) as u8, cast(regs[k & 7]));
                top = f._mm512_max_pd(top, v);
            }
            let m = f._mm512_reduce_max_pd(top);
            let at = f._mm512_set1_pd(m);
            let mut equal = 0;
            for k in 0..W.div_ceil(8) {
                let e = f._mm512_cmp_pd_mask::<_CMP_EQ_OQ>(cast(regs[k & 7]), at);
                equal |= u64::from(e) << ((8 * k) & 63);
            }
            (m, equal & mask)
        }
    }

    impl Greater512 for f32 {
        const LANES: usize = 16;
        const PERMUTE: bool = true;
        #[inline(always)]
        fn mu512<const L: usize>(_: V4, curve: &DoubleExponential<f32>, v: [f32; L]) -> [f32; L] {
            mu_of(curve, v)
        }
        #[inline(always)]
        fn greater512(v4: V4, a: &[f32], b: &[f32]) -> u64 {
            let a: [f32; 16] = super::array(0.0, |l| a[l]);
            let b: [f32; 16] = super::array(0.0, |l| b[l]);
            u64::from(
                v4.avx512f
                    ._mm512_cmp_ps_mask::<_CMP_GT_OQ>(cast(a), cast(b)),
            )
        }
        /// The table's registers permuted two at a time (32 entries, index
        /// bits 0–4), blended by index bit 5; as few as `n` needs.
        #[inline(always)]
        fn lookup512(
            v4: V4,
            table: &Row<f32>,
            index: &[u8; MAX_POPULATION],
            c: usize,
            n: usize,
        ) -> [f32; 16] {
            let f = v4.avx512f;
            let t = table.0.as_chunks::<16>().0;
            let reg = |k: usize| -> __m512 { cast(t[k & 3]) };
            let sixteen = index.as_chunks::<16>().0[(c / 16) & 3];
            let i = f._mm512_cvtepu8_epi32(cast(sixteen));
            let low = f._mm512_permutex2var_ps(reg(0), i, reg(1));
            let v = if n <= 32 {
                low
            } else {
                let bit5 = f._mm512_test_epi32_mask(i, f._mm512_set1_epi32(32));
                let high = f._mm512_permutex2var_ps(reg(2), i, reg(3));
                f._mm512_mask_blend_ps(bit5, low, high)
            };
            cast(v)
        }
        #[inline(always)]
        fn select512(
            v4: V4,
            mask: u64,
            from: &[f32; MAX_POPULATION],
            into: &mut [f32; MAX_POPULATION],
            k: usize,
        ) {
            let k = k & 3;
            let a = from.as_chunks::<16>().0[k];
            let b = &mut into.as_chunks_mut::<16>().0[k];
            let v = v4
                .avx512f
                ._mm512_mask_mov_ps(cast(*b), (mask >> (16 * k)) as u16, cast(a));
            *b = cast(v);
        }
        #[inline(always)]
        fn max512<const W: usize>(v4: V4, mask: u64, values: &[f32; MAX_POPULATION]) -> (f32, u64) {
            let f = v4.avx512f;
            let regs = values.as_chunks::<16>().0;
            let low = f._mm512_set1_ps(f32::NEG_INFINITY);
            let mut top = low;
            for k in 0..W.div_ceil(16) {
                let v =
                    f._mm512_mask_mov_ps(low, (mask >> (16 * (k & 3))) as u16, cast(regs[k & 3]));
                top = f._mm512_max_ps(top, v);
            }
            let m = f._mm512_reduce_max_ps(top);
            let at = f._mm512_set1_ps(m);
            let mut equal = 0;
            for k in 0..W.div_ceil(16) {
                let e = f._mm512_cmp_ps_mask::<_CMP_EQ_OQ>(cast(regs[k & 3]), at);
                equal |= u64::from(e) << ((16 * k) & 63);
            }
            (m, equal & mask)
        }
    }
}

//! PCG32 (O'Neill's PCG-XSH-RR: a 64-bit LCG, a 32-bit output permutation),
//! the generator of `rand_pcg::Pcg32` with its state visible, so that the
//! DE can draw a whole generation's numbers in lanes.
//!
//! The stream is `rand_pcg`'s, word for word, from the same seed (the tests
//! compare the two over millions of draws, several seeds and streams): the
//! same multiplier, increment, seeding (`rand_core`'s `seed_from_u64`) and
//! output function, and `next_u64` as two `next_u32`, low word first.
//!
//! **Jumps.** The LCG s ← M·s + c (mod 2⁶⁴) composed j times is
//! s ← A_j·s + G_j·c with A_j = M^j and G_j = 1 + M + … + M^(j−1), both
//! known at compile time ([`JUMPS`]). Word j of the stream ahead is then the
//! output of A_j·s + G_j·c, independent of every other word: [`Pcg32::peek`]
//! computes a block of them in lanes, [`Pcg32::skip`] moves past them.

/// The LCG multiplier M (Knuth's MMIX constant, as `rand_pcg`).
const MULTIPLIER: u64 = 6_364_136_223_846_793_005;

/// How far [`Pcg32::peek`] and [`Pcg32::skip`] reach: words 0..128 ahead,
/// two per member of the largest population.
pub(super) const REACH: usize = 128;

/// `rand_core`'s seeding generator (`SeedableRng::seed_from_u64`): a PCG32
/// with its own multiplier and increment, stepped before each output.
const SEED_MULTIPLIER: u64 = 0x5851_f42d_4c95_7f2d;
const SEED_INCREMENT: u64 = 0xa176_54e4_6fbe_17f3;

/// (A_j, G_j) for j = 0..=[`REACH`]: s advanced by j steps is
/// A_j·s + G_j·c (mod 2⁶⁴).
const JUMPS: ([u64; REACH + 1], [u64; REACH + 1]) = {
    let mut a = [0_u64; REACH + 1];
    let mut g = [0_u64; REACH + 1];
    a[0] = 1;
    let mut j = 1;
    while j <= REACH {
        // A_j = M·A_(j−1); G_j = M·G_(j−1) + 1.
        a[j] = a[j - 1].wrapping_mul(MULTIPLIER);
        g[j] = g[j - 1].wrapping_mul(MULTIPLIER).wrapping_add(1);
        j += 1;
    }
    (a, g)
};

/// The PCG32 generator: 64-bit state and odd increment (the stream).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Pcg32 {
    state: u64,
    increment: u64,
}

impl Pcg32 {
    /// The generator `rand_pcg::Pcg32::new(state, stream)` builds (the
    /// tests compare streams other than the seeded ones).
    #[cfg(test)]
    pub(crate) fn new(state: u64, stream: u64) -> Self {
        Self::from_state_increment(state, (stream << 1) | 1)
    }

    /// The generator `rand_pcg::Pcg32::seed_from_u64(seed)` builds:
    /// `rand_core` fills the 16-byte seed with four words of its own PCG32
    /// (state `seed`), read as two little-endian u64: the state and the
    /// increment (forced odd).
    pub(crate) fn seed_from_u64(seed: u64) -> Self {
        let mut s = seed;
        let mut word = || {
            s = s.wrapping_mul(SEED_MULTIPLIER).wrapping_add(SEED_INCREMENT);
            output(s)
        };
        let mut halves = [0_u64; 2];
        for half in &mut halves {
            let low = u64::from(word());
            let high = u64::from(word());
            *half = low | (high << 32);
        }
        Self::from_state_increment(halves[0], halves[1] | 1)
    }

    /// `rand_pcg`'s `from_state_incr`: the state is moved one step past
    /// `state + increment` before the first output.
    fn from_state_increment(state: u64, increment: u64) -> Self {
        let mut pcg = Self {
            state: state.wrapping_add(increment),
            increment,
        };
        pcg.step();
        pcg
    }

    #[inline(always)]
    fn step(&mut self) {
        self.state = self
            .state
            .wrapping_mul(MULTIPLIER)
            .wrapping_add(self.increment);
    }

    /// The next 32-bit word: the output of the current state, then one step.
    #[inline(always)]
    pub(crate) fn next_u32(&mut self) -> u32 {
        let state = self.state;
        self.step();
        output(state)
    }

    /// Two words as one 64-bit number, the first in the low half.
    #[inline(always)]
    pub(crate) fn next_u64(&mut self) -> u64 {
        let low = u64::from(self.next_u32());
        let high = u64::from(self.next_u32());
        (high << 32) | low
    }

    /// The additive parts G_j·c of the jumps j = 0..[`REACH`] for this
    /// generator's increment c, for [`peek`](Self::peek).
    pub(crate) fn ahead(&self) -> Ahead {
        Ahead(core::array::from_fn(|j| {
            JUMPS.1[j].wrapping_mul(self.increment)
        }))
    }

    /// Words `offset .. offset + N` ahead (word 0 is what `next_u32` would
    /// return now), without moving: lane j is the output of the state
    /// `offset + j` steps on, A·s + G·c, each lane on its own. `ahead` is
    /// this generator's [`ahead`](Self::ahead); `offset + N` ≤ [`REACH`]
    /// (checked when compiled with debug assertions; beyond, the block is
    /// the last N words in reach).
    #[inline(always)]
    pub(crate) fn peek<const N: usize>(&self, ahead: &Ahead, offset: usize) -> [u32; N] {
        debug_assert!(offset + N <= REACH);
        // Contiguous table entries (loads, not gathers); the clamp keeps
        // them in range without a check (a no-op for callers in range).
        let offset = offset.min(REACH - N);
        let (a, g) = (&JUMPS.0[offset..offset + N], &ahead.0[offset..offset + N]);
        let mut words = [0_u32; N];
        for (j, w) in words.iter_mut().enumerate() {
            *w = output(multiply(a[j], self.state).wrapping_add(g[j]));
        }
        words
    }

    /// Moves `delta` ≤ [`REACH`] steps on in one jump: as `delta` calls of
    /// `next_u32`.
    #[inline]
    pub(crate) fn skip(&mut self, delta: usize) {
        debug_assert!(delta <= REACH);
        let k = delta.min(REACH);
        self.state = JUMPS.0[k]
            .wrapping_mul(self.state)
            .wrapping_add(JUMPS.1[k].wrapping_mul(self.increment));
    }
}

/// G_j·c for j = 0..[`REACH`]: the additive parts of the jumps, for one
/// increment c.
#[derive(Debug, Clone)]
pub(crate) struct Ahead([u64; REACH]);

/// a·b mod 2⁶⁴ from three 32 × 32 → 64-bit products (the low halves' and
/// the two cross products; the high halves' product only reaches bits ≥
/// 64): the form SIMD units without a 64-bit multiply (AVX2) have, and that
/// compilers turn back into one multiply where there is one.
#[inline(always)]
fn multiply(a: u64, b: u64) -> u64 {
    const LOW: u64 = 0xffff_ffff;
    let (a0, a1, b0, b1) = (a & LOW, a >> 32, b & LOW, b >> 32);
    (a0 * b0).wrapping_add((a1 * b0).wrapping_add(a0 * b1) << 32)
}

/// XSH-RR: the top 5 bits rotate the xor-shifted middle 32 bits.
#[inline(always)]
fn output(state: u64) -> u32 {
    let rotation = (state >> 59) as u32;
    let shifted = (((state >> 18) ^ state) >> 27) as u32;
    shifted.rotate_right(rotation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_pcg::rand_core::{Rng, SeedableRng};

    /// Seeds with few and many bits set, and random ones.
    const SEEDS: [u64; 8] = [
        0,
        1,
        2020,
        u64::MAX,
        0x8000_0000_0000_0000,
        0x9e37_79b9_7f4a_7c15,
        0xdead_beef,
        7919,
    ];

    #[test]
    fn the_stream_is_rand_pcgs_from_every_seed() {
        // 2 M words from each of 8 seeds, then 64-bit draws interleaved
        // with 32-bit ones; the state agrees all along (compared through
        // the next output).
        for seed in SEEDS {
            let mut ours = Pcg32::seed_from_u64(seed);
            let mut theirs = rand_pcg::Pcg32::seed_from_u64(seed);
            for k in 0..2_000_000 {
                assert_eq!(ours.next_u32(), theirs.next_u32(), "seed {seed}, word {k}");
            }
            for k in 0..100_000 {
                if k % 3 == 0 {
                    assert_eq!(ours.next_u32(), theirs.next_u32());
                } else {
                    assert_eq!(ours.next_u64(), theirs.next_u64(), "seed {seed}, u64 {k}");
                }
            }
        }
    }

    #[test]
    fn new_is_rand_pcgs_for_every_stream() {
        for (k, seed) in SEEDS.into_iter().enumerate() {
            for stream in [0, 1, 54, u64::MAX, SEEDS[(k + 3) % 8]] {
                let mut ours = Pcg32::new(seed, stream);
                let mut theirs = rand_pcg::Pcg32::new(seed, stream);
                for _ in 0..200_000 {
                    assert_eq!(ours.next_u32(), theirs.next_u32(), "{seed} {stream}");
                }
            }
        }
    }

    #[test]
    fn the_reference_streams_of_the_pcg_paper() {
        // pcg32-demo's first words of pcg32_srandom(42, 54) (O'Neill's
        // reference implementation, independent of rand_pcg).
        let mut pcg = Pcg32::new(42, 54);
        let expected = [
            0xa15c_02b7_u32,
            0x7b47_f409,
            0xba1d_3330,
            0x83d2_f293,
            0xbfa4_784b,
            0xcbed_606e,
        ];
        for e in expected {
            assert_eq!(pcg.next_u32(), e);
        }
    }

    #[test]
    fn peek_and_skip_are_next_u32_called_in_turn() {
        for seed in SEEDS {
            let mut pcg = Pcg32::seed_from_u64(seed);
            for round in 0..2_000 {
                // Blocks at every offset and of several widths, then a skip
                // of a varying length, checked against single steps.
                let offset = (round * 7) % 64;
                let ahead = pcg.ahead();
                let block8: [u32; 8] = pcg.peek(&ahead, offset);
                let block64: [u32; 64] = pcg.peek(&ahead, REACH - 64);
                let mut serial = pcg;
                let words: Vec<u32> = (0..REACH).map(|_| serial.next_u32()).collect();
                assert_eq!(block8[..], words[offset..offset + 8]);
                assert_eq!(block64[..], words[REACH - 64..]);
                let delta = (round * 13) % (REACH + 1);
                let mut stepped = pcg;
                for _ in 0..delta {
                    stepped.next_u32();
                }
                pcg.skip(delta);
                assert_eq!(pcg, stepped, "skip({delta})");
            }
        }
    }

    #[test]
    fn multiply_is_the_wrapping_product() {
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..1_000_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let y = x.rotate_left(29) ^ 0x5851_f42d_4c95_7f2d;
            assert_eq!(multiply(x, y), x.wrapping_mul(y));
        }
        for (a, b) in [
            (u64::MAX, u64::MAX),
            (0, u64::MAX),
            (1 << 32, 1 << 32),
            (u64::MAX, 2),
        ] {
            assert_eq!(multiply(a, b), a.wrapping_mul(b));
        }
    }

    #[test]
    fn a_wrong_jump_is_caught() {
        // Off by one step, the peeked words are the neighbours' words.
        let pcg = Pcg32::seed_from_u64(3);
        let table = pcg.ahead();
        let ahead: [u32; 9] = pcg.peek(&table, 0);
        let shifted: [u32; 8] = pcg.peek(&table, 1);
        assert_eq!(ahead[1..], shifted);
        assert_ne!(ahead[..8], shifted);
    }
}

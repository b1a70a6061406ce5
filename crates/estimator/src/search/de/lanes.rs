//! The DE search with a generation's trials computed together, in lanes:
//! the same bits as [`DifferentialEvolution::search_scalar`].
//!
//! A generation of the scalar search is a chain: a trial replaces its target
//! at once, and a later trial of the same generation may take the new member
//! as one of its three others. Here a generation runs in four steps:
//!
//! 1. **Draws** ([`Draws::draw`]): the n words the scalar search draws
//!    first, in lanes ([`Pcg32::peek`]), their mixed-radix digits and the
//!    test that they are distinct, in lanes; then, for the trials whose
//!    digits were rejected, in trial order, the next words ranked into
//!    triples, 8 trials at a time in lanes (the kit's `ranked`), as the
//!    scalar search draws them. The draws depend on the generator alone,
//!    never on the population, so generation g + 1 is drawn while
//!    generation g is evaluated (its instructions fill the time the
//!    processor waits for g's exponentials), and the generator moves past
//!    them ([`Pcg32::skip`]) only when g + 1 runs. A generation has `W`
//!    slots (16, 32, 56 or 64, the smallest that holds the population).
//! 2. **Speculation** ([`Generation::speculate`]): every trial formed from
//!    the population as it stands before the generation, and μ evaluated,
//!    in chunks of `C` lanes, the population's tail in a chunk of 2, 4 or 8
//!    ([`Kit::mu`]: on AVX-512 in `f64` its own exponential, elsewhere
//!    [`DoubleExponential::mu_lanes`], with both exponentials of a trial in
//!    one register where a chunk fills only half of one,
//!    [`DoubleExponential::mu_lanes_packed`]). The three members of each
//!    trial are looked up by the kit (`f32` on AVX-512: permutations of the
//!    population held in four registers; `f64`: a gather, measured faster
//!    there).
//! 3. **Repair** ([`Generation::repair`]): every trial whose operands are
//!    not those the scalar search uses is formed and evaluated again, 4
//!    trials at a time, in rounds, until none is left.
//! 4. **Selection**: the winners replace their targets (the kit's `select`,
//!    whole registers) and the best member follows them as the scalar
//!    search tracks it (the kit's `best`, a masked maximum).
//!
//! **Why the repair gives the scalar bits.** Trial j of the scalar search
//! reads member r as trial r left it when r < j (its new value if trial r
//! won), and as it stood before the generation when r > j. Here the set
//! `better` is the current guess of which trials win; a trial is
//! *consistent* when it was formed from the guess as it stands (the trial
//! values of the winners before it, the population for the others). The
//! speculation forms every trial as if none won, so the inconsistent trials
//! are those that read a winner before them. A round forms every
//! inconsistent ("stale") trial again from the guess at the round's start
//! and the trial values at the round's start (so that the round's chunks
//! do not wait for each other), and updates the guess. The members whose
//! value, as a later trial reads it, changed in the round are those whose
//! outcome flipped and the winners formed again; the trials after them that
//! read them (the kit's `readers`: three byte comparisons per member) are
//! the next round's stale trials, and every other trial is still
//! consistent. When no trial is stale, every trial agrees with the guess,
//! and the guess is the scalar search's outcome: trial 0 reads no earlier
//! trial, so its outcome is fixed; trial 1 reads at most trial 0 as it
//! stands; and so on, one outcome fixing the next. The rounds end: the
//! smallest stale trial of a round reads only settled trials, so it is
//! settled after the round, and the prefix of settled trials grows.
//!
//! Measured in the paper's DE (`f64`, the dry curve and the metro car's
//! rail): 2.7 speculated winners and 5.4 trials formed again per
//! generation of 50, in 0.56 to 0.64 rounds; nearly all of them in the
//! first 60 generations, while the population still spreads over the
//! bounds and many trials win (3.4 rounds and 41 trials formed again per
//! generation in generations 1–30, 2.1 and 21 in 31–60, fewer than 0.3
//! rounds after 90). The rounds cost what their exponentials' latency
//! costs: about a quarter of the search's time.

use antislip_adhesion::DoubleExponential;

use super::kit::{Kit, Masks, Row, array};
use super::pcg::{Ahead, Pcg32};
use super::{DifferentialEvolution, MAX_POPULATION, SearchResult, bound_rule};
use crate::float::Float;

/// Indices are masked to the array size (a no-op: all are < n ≤ 64) so that
/// the compiler drops the bounds checks and a shift by an index cannot
/// overflow.
const MASK: usize = MAX_POPULATION - 1;

/// The lowest `n` bits set, 1 ≤ n ≤ 64.
#[inline(always)]
fn low_bits(n: usize) -> u64 {
    u64::MAX >> ((64 - n) & 63)
}

/// `ABOVE[r]`: the trials after trial `r`, as bits.
const ABOVE: [u64; MAX_POPULATION] = {
    let mut above = [0_u64; MAX_POPULATION];
    let mut r = 0;
    while r < MAX_POPULATION {
        above[r] = !BELOW[r] & !(1_u64 << r);
        r += 1;
    }
    above
};

/// `BELOW[j]`: the trials before trial `j`, as bits.
const BELOW: [u64; MAX_POPULATION] = {
    let mut below = [0_u64; MAX_POPULATION];
    let mut j = 0;
    while j < MAX_POPULATION {
        below[j] = (1_u64 << j) - 1;
        j += 1;
    }
    below
};

/// One generation's draws, for `W` slots (n ≤ W; a multiple of 8, 16 to
/// 64): the three others of every trial and the members each reads.
pub(super) struct Draws<const W: usize> {
    /// r1, r2, r3 of every trial (< n; past n, digits of further words,
    /// also < n, so that the lanes past the population are harmless).
    others: [[u8; MAX_POPULATION]; 3],
}

impl<const W: usize> Draws<W> {
    pub(super) fn new() -> Self {
        const { assert!(W.is_multiple_of(8) && W >= 16 && W <= MAX_POPULATION) };
        Self {
            others: [[0; MAX_POPULATION]; 3],
        }
    }

    /// The triples `three_others` gives for every trial of a generation,
    /// drawing what the scalar search draws from a generator in the state
    /// `rng` (whose jumps are `ahead`): n words, then one more for each
    /// trial whose digits were rejected, in trial order. Returns the
    /// generator after these draws (`rng` itself is not moved, so that a
    /// generation can be drawn before it is known to run).
    #[inline(always)]
    pub(super) fn draw(&mut self, kit: impl Masks, ahead: &Ahead, rng: Pcg32, n: usize) -> Pcg32 {
        let words: [u32; W] = rng.peek(ahead, 0);
        // `digit` with the radix known to fit 32 bits: the same products, a
        // 32 × 32 → 64-bit multiply per lane.
        let radix = u64::from(n as u32);
        for (i, &word) in words.iter().enumerate() {
            let p1 = u64::from(word) * radix;
            let p2 = (p1 & 0xffff_ffff) * radix;
            let p3 = (p2 & 0xffff_ffff) * radix;
            self.others[0][i] = (p1 >> 32) as u8;
            self.others[1][i] = (p2 >> 32) as u8;
            self.others[2][i] = (p3 >> 32) as u8;
        }
        let mut rejected = kit.repeated::<W>(&self.others) & low_bits(n);
        let extra = rejected.count_ones() as usize;
        let mut rank = 0;
        while rejected != 0 {
            // The next 8 rejected trials and their words, the first's
            // repeated in the lanes past them (so that every lane's store
            // is harmless), ranked in lanes.
            let mut words: [u32; 8] = rng.peek(ahead, n + rank);
            let first = u64::from(rejected.trailing_zeros());
            let mut index = [first; 8];
            for l in 0..8 {
                let here = rejected != 0;
                index[l] = if here {
                    u64::from(rejected.trailing_zeros())
                } else {
                    first
                };
                words[l] = if here { words[l] } else { words[0] };
                rejected &= rejected.wrapping_sub(1);
            }
            let ranked = kit.ranked(words, index, n);
            for l in 0..8 {
                let i = index[l] as usize & MASK;
                self.others[0][i] = ranked[0][l] as u8;
                self.others[1][i] = ranked[1][l] as u8;
                self.others[2][i] = ranked[2][l] as u8;
            }
            rank += 8;
        }
        let mut after = rng;
        after.skip(n + extra);
        after
    }
}

/// The trials of one generation: their values and μ.
#[repr(C, align(64))]
pub(super) struct Generation<T> {
    /// The trial vectors u \[m/s\], as last formed, in 0..64; in 64..128
    /// the population before the generation while it is repaired: the two
    /// places a repaired trial reads a member from, one table.
    operands: [T; 2 * MAX_POPULATION],
    /// μ(u) \[–\] of each.
    values: [T; MAX_POPULATION],
}

impl<T: Float> Generation<T> {
    pub(super) fn new() -> Self {
        Self {
            operands: [T::ZERO; 2 * MAX_POPULATION],
            values: [T::ZERO; MAX_POPULATION],
        }
    }

    /// The trial vectors u \[m/s\], as last formed.
    #[inline(always)]
    fn trials(&self) -> &[T; MAX_POPULATION] {
        let (trials, _) = self
            .operands
            .split_first_chunk::<MAX_POPULATION>()
            .unwrap_or_else(|| unreachable!());
        trials
    }

    /// The speculation of the `L` trials at `c` (c + L ≤ 64): formed from
    /// the population before the generation and evaluated; returns the
    /// lanes whose μ beats their target's, as bits from bit `c` (bits past
    /// the population are garbage, for the caller to mask).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn speculate<const L: usize, const W: usize>(
        &mut self,
        kit: impl Kit<T>,
        population: &Row<T>,
        draws: &Draws<W>,
        fits: &[T; MAX_POPULATION],
        c: usize,
        n: usize,
        f: T,
        [lo, hi]: [T; 2],
        curve: &DoubleExponential<T>,
    ) -> u64 {
        let base: [T; L] = kit.lookup(population, &draws.others[0], c, n);
        let second: [T; L] = kit.lookup(population, &draws.others[1], c, n);
        let third: [T; L] = kit.lookup(population, &draws.others[2], c, n);
        let trials: [T; L] = array(T::ZERO, |l| {
            bound_rule(base[l] + f * (second[l] - third[l]), base[l], lo, hi)
        });
        let mu = kit.mu(curve, trials);
        let targets: [T; L] = array(T::ZERO, |l| fits[(c + l) & MASK]);
        let c = c & MASK;
        self.operands[c..][..L].copy_from_slice(&trials);
        self.values[c..][..L].copy_from_slice(&mu);
        kit.greater(&mu, &targets) << c
    }

    /// Forms again, in rounds, every trial whose operands are not those the
    /// scalar search uses, and updates the winners `better` (see the
    /// module's documentation).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn repair<const R: usize, const W: usize>(
        &mut self,
        kit: impl Kit<T>,
        draws: &Draws<W>,
        better: &mut u64,
        xs: &[T; MAX_POPULATION],
        fits: &[T; MAX_POPULATION],
        f: T,
        [lo, hi]: [T; 2],
        members: u64,
        curve: &DoubleExponential<T>,
    ) {
        // The members whose value, as a later trial reads it, changed:
        // first the speculation's winners (every trial was formed as if
        // none had won).
        let mut changed = *better;
        self.operands[MAX_POPULATION..].copy_from_slice(xs);
        loop {
            // The trials after each changed member that read it.
            let mut stale = 0;
            let mut c = changed;
            while c != 0 {
                let r = c.trailing_zeros() as usize & MASK;
                c &= c.wrapping_sub(1);
                stale |= kit.readers::<W>(&draws.others, r as u8) & ABOVE[r];
            }
            let stale = stale & members;
            if stale == 0 {
                return;
            }
            // Every trial of the round formed from the outcome as it stands
            // at the round's start, so that its chunks are independent.
            // Every chunk of the round reads the trial values as they stood
            // at the round's start and writes its own to `fresh` (merged
            // after the round): no chunk waits for another's stores.
            let guess = *better;
            let mut fresh = [T::ZERO; MAX_POPULATION];
            let mut round = stale;
            while round != 0 {
                // The next R stale trials, the first repeated in the lanes
                // past them (the same trial formed twice, so that every
                // lane's store is harmless): no branch on how many.
                let first = round.trailing_zeros() as usize & MASK;
                let mut chunk = [first; R];
                for lane in &mut chunk {
                    let next = round.trailing_zeros() as usize & MASK;
                    *lane = if round != 0 { next } else { first };
                    round &= round.wrapping_sub(1);
                }
                // Trial j reads member r as trial r left it when r < j, and
                // as it stood before the generation when r > j: at
                // `operands[r]` when r < j won (in the guess), else at
                // `operands[64 + r]`.
                let earlier: [u64; R] = array(0, |l| guess & BELOW[chunk[l]]);
                let operand = |k: usize| -> [T; R] {
                    array(T::ZERO, |l| {
                        let r = usize::from(draws.others[k][chunk[l]]) & MASK;
                        let old = (((earlier[l] >> r) & 1) ^ 1) as usize;
                        self.operands[r | old << 6]
                    })
                };
                let (base, second, third) = (operand(0), operand(1), operand(2));
                let trials: [T; R] = array(T::ZERO, |l| {
                    bound_rule(base[l] + f * (second[l] - third[l]), base[l], lo, hi)
                });
                let mu = kit.mu(curve, trials);
                for l in 0..R {
                    let j = chunk[l];
                    fresh[j] = trials[l];
                    self.values[j] = mu[l];
                    *better = (*better & !(1 << j)) | (u64::from(mu[l] > fits[j]) << j);
                }
            }
            let (trials, _) = self
                .operands
                .split_first_chunk_mut::<MAX_POPULATION>()
                .unwrap_or_else(|| unreachable!());
            kit.select::<W>(stale, &fresh, trials);
            // Changed in the round: the trials whose outcome flipped, and
            // the winners formed again (their values may have moved).
            changed = (guess ^ *better) | (stale & *better);
        }
    }
}

impl<T: Float> DifferentialEvolution<T> {
    /// The search with each generation's trials formed and evaluated in
    /// chunks of `C` lanes and repaired (see the module's documentation):
    /// what [`search_scalar`](Self::search_scalar) computes, bit for bit,
    /// with the same population and generator state after it.
    #[inline(always)]
    pub(super) fn search_lanes<const C: usize, const W: usize>(
        &mut self,
        kit: impl Kit<T>,
        curve: &DoubleExponential<T>,
    ) -> SearchResult<T> {
        const { assert!(C.is_power_of_two() && C <= MAX_POPULATION) };
        let n = self.config.population;
        let gm = self.config.generations;
        let bounds = self.config.bounds;
        debug_assert!(n <= W);
        let members = low_bits(n);
        self.start();
        let mut best = 0;
        {
            let (xs, fits) = (&self.positions, &mut self.fitness);
            for c in (0..n.div_ceil(C)).map(|k| k * C) {
                let values = curve.mu_lanes::<C>(array(T::ZERO, |l| xs[(c + l) & MASK]));
                let m = C.min(n - c);
                fits[c..c + m].copy_from_slice(&values[..m]);
            }
            for i in 1..n {
                if fits[i] > fits[best] {
                    best = i;
                }
            }
        }
        let mut best_value = self.fitness[best];
        let mut evaluations = n as u32;
        let mut generations = 0;
        let mut converged = false;
        let ahead = self.rng.ahead();
        let mut generation = Generation::<T>::new();
        // This generation's draws and the next one's, drawn while this one
        // is evaluated (the draws do not depend on the population); `rng`
        // is the generator after the current generation's draws, committed
        // to `self.rng` when the generation has run.
        let mut draws = [Draws::<W>::new(), Draws::<W>::new()];
        let mut rng = draws[0].draw(kit, &ahead, self.rng, n);
        // The population, aligned so that its registers are whole
        // (written back after the search).
        let mut population = Row::new(self.positions, T::ZERO);
        // Whole chunks of C, then the rest in a chunk of 2, 4, 8 or C lanes.
        let whole = n / C * C;
        let rest = n - whole;
        for g in 1..=gm {
            // Generation g's draws are in slot (g − 1) % 2.
            let current = (g - 1) as usize;
            let f = self.factor(g);
            let fits = &mut self.fitness;
            // Speculation: every trial from the population before the
            // generation.
            let mut better = 0_u64;
            {
                let d = &draws[current & 1];
                for c in (0..whole).step_by(C) {
                    better |= generation.speculate::<C, W>(
                        kit,
                        &population,
                        d,
                        fits,
                        c,
                        n,
                        f,
                        bounds,
                        curve,
                    );
                }
                if rest > 0 {
                    better |= if rest <= 2 {
                        generation.speculate::<2, W>(
                            kit,
                            &population,
                            d,
                            fits,
                            whole,
                            n,
                            f,
                            bounds,
                            curve,
                        )
                    } else if rest <= 4 {
                        generation.speculate::<4, W>(
                            kit,
                            &population,
                            d,
                            fits,
                            whole,
                            n,
                            f,
                            bounds,
                            curve,
                        )
                    } else if rest <= 8 {
                        generation.speculate::<8, W>(
                            kit,
                            &population,
                            d,
                            fits,
                            whole,
                            n,
                            f,
                            bounds,
                            curve,
                        )
                    } else {
                        generation.speculate::<C, W>(
                            kit,
                            &population,
                            d,
                            fits,
                            whole,
                            n,
                            f,
                            bounds,
                            curve,
                        )
                    };
                }
            }
            better &= members;
            // The next generation's draws, independent of this one's
            // outcome (not committed to the generator unless it runs).
            let next = if g < gm {
                let (a, b) = draws.split_at_mut(1);
                let (_, into) = if current & 1 == 0 {
                    (&a[0], &mut b[0])
                } else {
                    (&b[0], &mut a[0])
                };
                into.draw(kit, &ahead, rng, n)
            } else {
                rng
            };
            let xs = population.values_mut();
            if better != 0 {
                let d = &draws[current & 1];
                generation.repair::<4, W>(kit, d, &mut better, xs, fits, f, bounds, members, curve);
                // The winners replace their targets, in trial order (the
                // best member as the scalar search tracks it).
                kit.select::<W>(better, generation.trials(), xs);
                kit.select::<W>(better, &generation.values, fits);
                (best, best_value) = kit.best::<W>(better, &generation.values, best, best_value);
            }
            self.rng = rng;
            rng = next;
            evaluations += n as u32;
            generations = g;
            if let Some(tol) = self.config.spread_tolerance
                && super::spread(&xs[..n]) <= tol
            {
                converged = true;
                break;
            }
        }
        self.positions = *population.values();
        self.finish(best, evaluations, generations, converged)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks() {
        assert_eq!(low_bits(1), 1);
        assert_eq!(low_bits(50), (1 << 50) - 1);
        assert_eq!(low_bits(64), u64::MAX);
        assert_eq!(BELOW[0], 0);
        assert_eq!(BELOW[1], 1);
        assert_eq!(BELOW[63], u64::MAX >> 1);
    }
}

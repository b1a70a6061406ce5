use antislip_adhesion::{AdhesionCurve, DoubleExponential, Real};

mod kit;
mod lanes;
mod pcg;

use pcg::Pcg32;

use super::{OptimumSearch, SearchResult, paper_bounds, validate_bounds};
use crate::error::{ConfigError, check};
use crate::float::{Float, c};

pub use crate::lane::MAX_POPULATION;

/// Configuration of the differential evolution. The defaults are the
/// paper's Table 2 (population 50, D = 1, crossover 0.6, 300 generations,
/// v_s ∈ [0.01, 10]) with F0 = 0.5, no warm start and no early stop.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        default,
        deny_unknown_fields,
        bound(deserialize = "T: Real + serde::Deserialize<'de>")
    )
)]
pub struct DeConfig<T> {
    /// Population size N_p, in [4, [`MAX_POPULATION`]]; default 50 (Table 2).
    pub population: usize,
    /// Maximum number of generations G_m, ≥ 1; default 300 (Table 2).
    pub generations: u32,
    /// Crossover rate C \[–\], in [0, 1]; default 0.6 (Table 2). With D = 1 the
    /// binomial crossover's forced index j_rand = 1 makes every trial equal
    /// to its mutant, so C has no effect (kept for fidelity and validation).
    pub crossover: T,
    /// Base mutation factor F0 \[–\] of (22), > 0; default 0.5 (the paper
    /// gives none; 0.5 is Storn and Price's usual value). F then falls from
    /// 2·F0 at G = 1 to F0·2^(e^(1−G_m)) ≈ F0 at G = G_m.
    pub f0: T,
    /// Search range [lower, upper] of v_s \[m/s\]; default [0.01, 10] (20).
    #[cfg_attr(feature = "serde", serde(rename = "bounds_m_s"))]
    pub bounds: [T; 2],
    /// Seed of the PCG32 generator; the same seed gives the same bits on
    /// every platform. Default 2020.
    pub seed: u64,
    /// Start each search from the previous search's population (re-evaluated
    /// on the new curve, and widened to at least `warm_spread` about its
    /// best member) instead of a fresh uniform one; default false.
    pub warm_start: bool,
    /// Stop early once the population's spread max − min of v_s \[m/s\] is at
    /// most this, checked after every generation; default `None` (always run
    /// G_m generations, as the paper).
    #[cfg_attr(feature = "serde", serde(rename = "spread_tolerance_m_s"))]
    pub spread_tolerance: Option<T>,
    /// Minimum spread \[m/s\] of a warm-started population, ≥ 0; default 0.05.
    /// An early-stopped population has collapsed to `spread_tolerance`; DE
    /// cannot move a collapsed population fast, so a warm start first scales
    /// it about its best member (keeping its shape) to this spread.
    #[cfg_attr(feature = "serde", serde(rename = "warm_spread_m_s"))]
    pub warm_spread: T,
}

impl<T: Real> Default for DeConfig<T> {
    fn default() -> Self {
        Self {
            population: 50,
            generations: 300,
            crossover: c(0.6),
            f0: c(0.5),
            bounds: paper_bounds(),
            seed: 2020,
            warm_start: false,
            spread_tolerance: None,
            warm_spread: c(0.05),
        }
    }
}

impl<T: Real> DeConfig<T> {
    /// The paper's settings (Table 2), the same as `default()`.
    pub fn paper() -> Self {
        Self::default()
    }

    /// A fast online setting, measured in this crate's tests and benchmarks:
    /// 12 members, warm start (spread ≥ 0.02 m/s), early stop at a spread
    /// of 1e-7 m/s (f64) or 1e-3 m/s (f32), at most 300 generations. On a
    /// curve that moves between periods as an RLS estimate does it finds the
    /// closed-form optimum to the paper setting's 1e-6 m/s (worst 6.6e-8 in
    /// the test) with about 400 evaluations instead of 15 050.
    pub fn fast() -> Self {
        let single = T::EPSILON.to_f64() > 1e-10;
        Self {
            population: 12,
            warm_start: true,
            spread_tolerance: Some(c(if single { 1e-3 } else { 1e-7 })),
            warm_spread: c(0.02),
            ..Self::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::count(
            "searcher.population",
            self.population,
            4,
            MAX_POPULATION,
            "in [4, 64] (DE/rand/1 needs 3 others; MAX_POPULATION = 64)",
        )?;
        check::count(
            "searcher.generations",
            self.generations as usize,
            1,
            u32::MAX as usize,
            "≥ 1",
        )?;
        check::range(
            "searcher.crossover",
            self.crossover.to_f64(),
            "in [0, 1]",
            |x| (0.0..=1.0).contains(&x),
        )?;
        check::positive("searcher.f0", self.f0.to_f64())?;
        validate_bounds(self.bounds)?;
        if let Some(tol) = self.spread_tolerance {
            check::range(
                "searcher.spread_tolerance_m_s",
                tol.to_f64(),
                "≥ 0",
                |x| x >= 0.0,
            )?;
        }
        check::range(
            "searcher.warm_spread_m_s",
            self.warm_spread.to_f64(),
            "≥ 0",
            |x| x >= 0.0,
        )?;
        Ok(())
    }
}

/// The adaptive mutation factor of (22),
/// F(G) = F0 · 2^(e^(1 − G_m/(G_m + 1 − G))), for generation G in 1..=G_m.
///
/// F(1) = 2·F0 and F(G_m) = F0·2^(e^(1−G_m)) (≈ F0). Algorithm 1's line 8
/// prints the exponent without the outer e^(·), F = F0·2^(1 − G_m/(G_m+1−G)),
/// which would fall from 2·F0 to F0·2^(1−G_m) ≈ 0; model §5.2 follows (22).
pub fn mutation_factor<T: Real>(f0: T, generation: u32, generations: u32) -> T {
    let gm = T::from_f64(f64::from(generations));
    let g = T::from_f64(f64::from(generation));
    let inner = (T::ONE - gm / (gm + T::ONE - g)).exp();
    f0 * (inner * T::from_f64(core::f64::consts::LN_2)).exp()
}

/// Generations whose mutation factor F(G) is tabulated at construction
/// (beyond, it is computed each generation).
const TABULATED: usize = 512;

/// `bits` read as a fraction u = bits / 2³² ∈ [0, 1): returns ⌊u·m⌋ and the
/// fraction left, frac(u·m) · 2³² (one 32 × 32 → 64-bit multiply, a single
/// `umull` on a Cortex-M4).
#[inline(always)]
fn digit(bits: u32, m: usize) -> (usize, u32) {
    let product = u64::from(bits) * m as u64;
    ((product >> 32) as usize, product as u32)
}

/// Three distinct indices in [0, n), all different from `i`: uniform over the
/// (n−1)(n−2)(n−3) ordered triples, up to a bias of at most n³/2³² ≈ 3e-5
/// relative at n = 50 (6e-5 at n = 64).
///
/// The draw `bits` is read as a fraction and split into three mixed-radix
/// digits in [0, n) ([`digit`]: three multiplies); the triple is kept when
/// its four indices are distinct, with probability
/// (n−1)(n−2)(n−3)/n³ (0.88 at n = 50). Otherwise a fresh draw is ranked
/// into a triple directly ([`ranked_others`]); as both ways give every
/// distinct triple the same probability, so does their mixture. Nine in ten
/// trials of the paper's DE take the first way, which costs about a third of
/// the second on a Cortex-M4F.
#[inline(always)]
fn three_others(bits: u32, i: usize, n: usize, rng: &mut Pcg32) -> (usize, usize, usize) {
    let (r1, rest) = digit(bits, n);
    let (r2, rest) = digit(rest, n);
    let (r3, _) = digit(rest, n);
    if r1 != i && r2 != i && r3 != i && r1 != r2 && r1 != r3 && r2 != r3 {
        (r1, r2, r3)
    } else {
        ranked_others(rng.next_u32(), i, n)
    }
}

/// Three distinct indices in [0, n), all different from `i`, from one 32-bit
/// draw, without rejection: digits r1 ∈ [0, n−1), r2 ∈ [0, n−2),
/// r3 ∈ [0, n−3) ([`digit`]), each then moved past the indices already
/// taken, in ascending order (bias at most (n−1)(n−2)(n−3)/2³²).
#[inline(always)]
fn ranked_others(bits: u32, i: usize, n: usize) -> (usize, usize, usize) {
    let (mut r1, rest) = digit(bits, n - 1);
    r1 += usize::from(r1 >= i);
    let (lo, hi) = (i.min(r1), i.max(r1));
    let (mut r2, rest) = digit(rest, n - 2);
    r2 += usize::from(r2 >= lo);
    r2 += usize::from(r2 >= hi);
    // Sort {lo, hi, r2} (lo < hi already) and skip past each in turn.
    let s0 = lo.min(r2);
    let s2 = hi.max(r2);
    let s1 = lo + hi + r2 - s0 - s2;
    let (mut r3, _) = digit(rest, n - 3);
    r3 += usize::from(r3 >= s0);
    r3 += usize::from(r3 >= s1);
    r3 += usize::from(r3 >= s2);
    (r1, r2, r3)
}

/// A uniform number in [0, 1) from the top 53 bits of a draw.
#[inline]
fn unit<T: Real>(bits: u64) -> T {
    T::from_f64((bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64))
}

/// Differential evolution DE/rand/1/bin maximising μ (Algorithm 1 minimises
/// f = −μ: "f(u) < f(x)"), faithful to Table 2, (22) and Algorithm 1:
///
/// 1. population x_i uniform in the bounds (Algorithm 1, lines 1–6);
/// 2. for G = 1..=G_m: F = F(G) of (22) ([`mutation_factor`]); for each i,
///    the mutant q = x_r1 + F (x_r2 − x_r3) with r1, r2, r3 distinct and
///    ≠ i; the trial u = q (D = 1: crossover has no effect, see
///    [`DeConfig::crossover`]); u replaces x_i when μ(u) > μ(x_i), strictly,
///    as Algorithm 1's "f(u) < f(x)", and at once (in place: later mutants of
///    the same generation already see it, as Algorithm 1 overwrites x);
/// 3. the best member is returned (Algorithm 1 keeps v_s*).
///
/// Algorithm 1's loop `while G < G_m` would run G_m − 1 generations; this
/// runs G = 1..=G_m, so F(G_m) of (22) is used, and spends
/// N_p (1 + G_m) = 15 050 evaluations of μ at the paper's settings.
///
/// **Bound rule**: a mutant outside [lower, upper] is replaced by the
/// midpoint between its base x_r1 and the violated bound (Price, Storn and
/// Lampinen's "bounce-back" with a fixed midpoint instead of a random point:
/// feasible, no extra random draw, and it converges geometrically onto an
/// optimum that lies at a bound).
///
/// **Random numbers**: PCG32 (`rand_pcg::Pcg32`, PCG-XSH-RR with 64-bit
/// state, seeded with `seed_from_u64`), portable by construction and cheap
/// on a 32-bit MCU (one 64-bit multiply per draw, where a 128-bit PCG needs
/// ten 32-bit ones); one 32-bit draw per trial gives the three indices (see
/// `three_others`), two per member give its initial position (53 bits). No
/// float arithmetic touches the generator, so the same seed gives the same
/// population and result bits on every platform.
/// The stream continues from search to search; [`reset`](Self::reset)
/// restarts it.
#[derive(Debug, Clone, PartialEq)]
pub struct DifferentialEvolution<T> {
    config: DeConfig<T>,
    rng: Pcg32,
    positions: [T; MAX_POPULATION],
    fitness: [T; MAX_POPULATION],
    best: usize,
    has_population: bool,
    /// F(G) of (22) for G = 1..=min(G_m, 512), computed once.
    factors: [T; TABULATED],
}

impl<T: Float> DifferentialEvolution<T> {
    /// Validates `config` and seeds the generator.
    ///
    /// # Errors
    /// [`ConfigError`] from [`DeConfig::validate`].
    pub fn new(config: DeConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let mut factors = [T::ZERO; TABULATED];
        for (g, f) in factors.iter_mut().enumerate() {
            let g = g as u32 + 1;
            if g <= config.generations {
                *f = mutation_factor(config.f0, g, config.generations);
            }
        }
        Ok(Self {
            config,
            rng: Pcg32::seed_from_u64(config.seed),
            positions: [T::ZERO; MAX_POPULATION],
            fitness: [T::ZERO; MAX_POPULATION],
            best: 0,
            has_population: false,
            factors,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DeConfig<T> {
        &self.config
    }

    /// Reseeds the generator and forgets the population.
    pub fn reset(&mut self) {
        self.rng = Pcg32::seed_from_u64(self.config.seed);
        self.has_population = false;
    }

    /// The current population's slip velocities \[m/s\] (empty before the
    /// first search).
    pub fn population(&self) -> &[T] {
        if self.has_population {
            &self.positions[..self.config.population]
        } else {
            &[]
        }
    }

    /// Fresh population, uniform in the bounds.
    fn initialise(&mut self) {
        let [lo, hi] = self.config.bounds;
        let width = hi - lo;
        for x in &mut self.positions[..self.config.population] {
            let u: T = unit(self.rng.next_u64());
            *x = (lo + u * width).clamp(lo, hi);
        }
    }

    /// The previous population, widened to at least `warm_spread` about its
    /// best member.
    fn rewarm(&mut self) {
        let n = self.config.population;
        let [lo, hi] = self.config.bounds;
        let target = self.config.warm_spread;
        let best = self.positions[self.best];
        let spread = spread(&self.positions[..n]);
        if spread >= target {
            return;
        }
        if spread > T::ZERO {
            let scale = target / spread;
            for x in &mut self.positions[..n] {
                *x = (best + (*x - best) * scale).clamp(lo, hi);
            }
        } else {
            for x in &mut self.positions[..n] {
                let u: T = unit(self.rng.next_u64());
                *x = (best + (u - T::HALF) * target).clamp(lo, hi);
            }
        }
    }
}

/// max − min.
#[inline]
fn spread<T: Real>(xs: &[T]) -> T {
    let (mut lo, mut hi) = (xs[0], xs[0]);
    for &x in &xs[1..] {
        if x < lo {
            lo = x;
        }
        if x > hi {
            hi = x;
        }
    }
    hi - lo
}

/// Whether [`DifferentialEvolution::search`] evaluates a generation's trials
/// together (see `lanes.rs`): on targets with SIMD registers (x86, x86-64,
/// AArch64). Elsewhere (a Cortex-M4F) the search is
/// [`DifferentialEvolution::search_scalar`] itself.
const IN_LANES: bool = cfg!(any(
    target_arch = "x86_64",
    target_arch = "x86",
    target_arch = "aarch64"
));

impl<T: Float> DifferentialEvolution<T> {
    /// The population to start a search from: the previous one (widened)
    /// with a warm start, a fresh uniform one otherwise.
    fn start(&mut self) {
        if self.config.warm_start && self.has_population {
            self.rewarm();
        } else {
            self.initialise();
        }
    }

    /// F(G) of (22), from the table while it lasts.
    #[inline]
    fn factor(&self, g: u32) -> T {
        match self.factors.get(g as usize - 1) {
            Some(&f) => f,
            None => mutation_factor(self.config.f0, g, self.config.generations),
        }
    }

    /// Stores the outcome of a search and reports it.
    fn finish(
        &mut self,
        best: usize,
        evaluations: u32,
        generations: u32,
        converged: bool,
    ) -> SearchResult<T> {
        let n = self.config.population;
        self.best = best;
        self.has_population = true;
        SearchResult {
            slip_velocity: self.positions[best],
            mu: self.fitness[best],
            evaluations,
            iterations: generations,
            converged,
            spread: spread(&self.positions[..n]),
        }
    }

    /// The search one trial at a time, exactly as Algorithm 1 reads: the
    /// definition of what [`search`](OptimumSearch::search) computes, which
    /// returns the same result, bit for bit, and leaves the same population
    /// and generator state (the tests compare the two on random curves,
    /// seeds and configurations). It is the search itself on targets
    /// without SIMD registers (a Cortex-M4F); on an x86-64 with AVX-512 it
    /// is about 3 times (f64) and 4 times (f32) slower than
    /// [`search`](OptimumSearch::search) at the paper's settings (see the
    /// crate's benchmarks) and kept as the reference.
    pub fn search_scalar(&mut self, curve: &DoubleExponential<T>) -> SearchResult<T> {
        let n = self.config.population;
        let gm = self.config.generations;
        let [lo, hi] = self.config.bounds;
        if self.config.warm_start && self.has_population {
            self.rewarm();
        } else {
            self.initialise();
        }
        let xs = &mut self.positions;
        let fits = &mut self.fitness;
        let mut best = 0;
        for i in 0..n {
            fits[i] = curve.mu(xs[i]);
            if fits[i] > fits[best] {
                best = i;
            }
        }
        let mut evaluations = n as u32;
        let mut generations = 0;
        let mut converged = false;
        for g in 1..=gm {
            let f = match self.factors.get(g as usize - 1) {
                Some(&f) => f,
                None => mutation_factor(self.config.f0, g, gm),
            };
            // The generation's draws first: the generator's serial
            // dependency then stays out of the evaluation loop.
            let mut draws = [0_u32; MAX_POPULATION];
            for d in &mut draws[..n] {
                *d = self.rng.next_u32();
            }
            // Indices are masked to the array size (a no-op: all are < n ≤
            // 64) so the compiler drops the bounds checks.
            const MASK: usize = MAX_POPULATION - 1;
            for (i, &bits) in draws[..n].iter().enumerate() {
                let (r1, r2, r3) = three_others(bits, i, n, &mut self.rng);
                let base = xs[r1 & MASK];
                let mut trial = base + f * (xs[r2 & MASK] - xs[r3 & MASK]);
                if trial < lo {
                    trial = (base + lo) * T::HALF;
                } else if trial > hi {
                    trial = (base + hi) * T::HALF;
                }
                let value = curve.mu(trial);
                // A branch, not a select: predicted, it lets the next
                // trials' exponentials start before this one's is done.
                let i = i & MASK;
                if value > fits[i] {
                    xs[i] = trial;
                    fits[i] = value;
                    if value > fits[best & MASK] {
                        best = i;
                    }
                }
            }
            evaluations += n as u32;
            generations = g;
            if let Some(tol) = self.config.spread_tolerance
                && spread(&xs[..n]) <= tol
            {
                converged = true;
                break;
            }
        }
        let final_spread = spread(&xs[..n]);
        self.best = best;
        self.has_population = true;
        SearchResult {
            slip_velocity: xs[best],
            mu: fits[best],
            evaluations,
            iterations: generations,
            converged,
            spread: final_spread,
        }
    }
}

/// The bound rule of the scalar search, as a select: a mutant below `lo`
/// (above `hi`) becomes the midpoint between its base and `lo` (`hi`); the
/// same operations on the same operands.
#[inline(always)]
fn bound_rule<T: Real>(trial: T, base: T, lo: T, hi: T) -> T {
    // Two selects (at most one applies): no branch, no mask arithmetic.
    let low = if trial < lo {
        (base + lo) * T::HALF
    } else {
        trial
    };
    if trial > hi {
        (base + hi) * T::HALF
    } else {
        low
    }
}

impl<T: Float> OptimumSearch<T> for DifferentialEvolution<T> {
    /// The DE of the type's documentation, with each generation's trials
    /// computed together on targets with SIMD registers (on x86-64 with
    /// `std`, in the widest instructions the processor has, detected at run
    /// time); the same bits as [`DifferentialEvolution::search_scalar`].
    fn search(&mut self, curve: &DoubleExponential<T>) -> SearchResult<T> {
        if !IN_LANES {
            return self.search_scalar(curve);
        }
        // Chunks of 8 f64 or 16 f32 (one AVX-512 register); generations of
        // 16, 32, 56 or 64 slots (56 for the paper's 50: measured faster
        // than 64).
        let double = core::mem::size_of::<T>() == 8;
        match (double, self.config.population) {
            (true, ..=16) => self.dispatch::<8, 16>(curve),
            (true, ..=32) => self.dispatch::<8, 32>(curve),
            (true, ..=56) => self.dispatch::<16, 56>(curve),
            (true, _) => self.dispatch::<8, 64>(curve),
            (false, ..=16) => self.dispatch::<16, 16>(curve),
            (false, ..=32) => self.dispatch::<16, 32>(curve),
            (false, ..=56) => self.dispatch::<16, 56>(curve),
            (false, _) => self.dispatch::<16, 64>(curve),
        }
    }
}

impl<T: Float> DifferentialEvolution<T> {
    /// [`search_lanes`](Self::search_lanes) in the instruction set the
    /// processor has (x86-64 with `std`: AVX-512 with its mask registers,
    /// else AVX2 or baseline x86-64), or as compiled.
    #[inline]
    fn dispatch<const C: usize, const W: usize>(
        &mut self,
        curve: &DoubleExponential<T>,
    ) -> SearchResult<T> {
        #[cfg(all(target_arch = "x86_64", feature = "std"))]
        {
            if let Some(v4) = pulp::x86::V4::try_new() {
                let op = Dispatched::<T, _, C, W> {
                    de: self,
                    curve,
                    kit: kit::Avx512(v4),
                };
                return pulp::Simd::vectorize(v4, op);
            }
            let op = Dispatched::<T, _, C, W> {
                de: self,
                curve,
                kit: kit::Portable,
            };
            pulp::Arch::new().dispatch(op)
        }
        #[cfg(not(all(target_arch = "x86_64", feature = "std")))]
        {
            self.search_lanes::<C, W>(kit::Portable, curve)
        }
    }
}

/// [`DifferentialEvolution::search_lanes`] as a `pulp` operation: pulp
/// calls it inside a function compiled for the instruction set it detected
/// (AVX-512, AVX2 or baseline x86-64), into which the whole search is
/// inlined, so that the compiler vectorises the lanes for that set.
#[cfg(all(target_arch = "x86_64", feature = "std"))]
struct Dispatched<'a, T, K, const C: usize, const W: usize> {
    de: &'a mut DifferentialEvolution<T>,
    curve: &'a DoubleExponential<T>,
    kit: K,
}

#[cfg(all(target_arch = "x86_64", feature = "std"))]
impl<T: Float, K: kit::Kit<T>, const C: usize, const W: usize> pulp::WithSimd
    for Dispatched<'_, T, K, C, W>
{
    type Output = SearchResult<T>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> SearchResult<T> {
        self.de.search_lanes::<C, W>(self.kit, self.curve)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_others_are_distinct_and_in_range() {
        let mut rng = Pcg32::seed_from_u64(7);
        for n in 4..=MAX_POPULATION {
            for i in 0..n {
                for _ in 0..200 {
                    let (a, b, c) = three_others(rng.next_u32(), i, n, &mut rng);
                    assert!(a < n && b < n && c < n);
                    assert!(a != i && b != i && c != i && a != b && b != c && a != c);
                }
            }
        }
    }

    #[test]
    fn three_others_cover_every_triple() {
        // n = 5, i = 0: each ordered triple of {1, 2, 3, 4} appears.
        let mut seen = [[[false; 5]; 5]; 5];
        let mut rng = Pcg32::seed_from_u64(1);
        for _ in 0..10_000 {
            let (a, b, c) = three_others(rng.next_u32(), 0, 5, &mut rng);
            seen[a][b][c] = true;
        }
        let count = seen.iter().flatten().flatten().filter(|&&s| s).count();
        assert_eq!(count, 4 * 3 * 2);
    }

    /// Pearson's χ² of `draws` triples from `pick` over the 120 ordered
    /// triples of n = 7, i = 3 (none may be invalid).
    fn chi2_of_triples(mut pick: impl FnMut(&mut Pcg32) -> (usize, usize, usize)) -> f64 {
        let (n, i, draws) = (7, 3, 240_000_u32);
        let mut counts = [[[0_u32; 7]; 7]; 7];
        let mut rng = Pcg32::seed_from_u64(11);
        for _ in 0..draws {
            let (a, b, c) = pick(&mut rng);
            counts[a][b][c] += 1;
        }
        let expected = f64::from(draws) / 120.0;
        let mut cells = 0;
        let mut chi2 = 0.0;
        for (a, plane) in counts.iter().enumerate() {
            for (b, row) in plane.iter().enumerate() {
                for (c, &k) in row.iter().enumerate() {
                    let valid = a != i && b != i && c != i && a != b && b != c && a != c;
                    if valid {
                        cells += 1;
                        chi2 += (f64::from(k) - expected).powi(2) / expected;
                    } else {
                        assert_eq!(k, 0, "invalid triple ({a}, {b}, {c})");
                    }
                }
            }
        }
        assert!(n == 7 && cells == 120);
        chi2
    }

    #[test]
    fn both_ways_and_their_mixture_are_uniform_over_triples() {
        // 240 000 draws over 120 triples (2 000 expected each). χ² with 119
        // degrees of freedom has mean 119 and standard deviation 15.4; 200
        // is beyond its 99.99th percentile (≈ 182). At n = 7 the first way
        // keeps only 120/343 of its triples, so both ways take part.
        let mixture = chi2_of_triples(|rng| three_others(rng.next_u32(), 3, 7, rng));
        let ranked = chi2_of_triples(|rng| ranked_others(rng.next_u32(), 3, 7));
        assert!(mixture < 200.0, "three_others: χ² = {mixture}");
        assert!(ranked < 200.0, "ranked_others: χ² = {ranked}");
        // A mixture of a uniform and a non-uniform way must fail: the
        // first way alone, conditioned on success, then r1 forced low.
        let skewed = chi2_of_triples(|rng| {
            let (r1, r2, r3) = three_others(rng.next_u32(), 3, 7, rng);
            if r1 == 6 && rng.next_u32() % 2 == 0 {
                ranked_others(rng.next_u32(), 3, 7)
            } else {
                (r1, r2, r3)
            }
        });
        assert!(skewed > 200.0, "the χ² check cannot see a skew: {skewed}");
    }

    #[test]
    fn each_index_is_uniform_at_the_paper_population() {
        // n = 50, i = 17: each of r1, r2, r3 uniform over the 49 others.
        // χ² with 48 degrees of freedom: mean 48, sd 9.8; 100 is beyond its
        // 99.99th percentile (≈ 90).
        let (n, i, draws) = (50, 17, 490_000_u32);
        let mut counts = [[0_u32; 50]; 3];
        let mut rng = Pcg32::seed_from_u64(5);
        for _ in 0..draws {
            let (a, b, c) = three_others(rng.next_u32(), i, n, &mut rng);
            for (slot, r) in [a, b, c].into_iter().enumerate() {
                counts[slot][r] += 1;
            }
        }
        let expected = f64::from(draws) / 49.0;
        for (slot, row) in counts.iter().enumerate() {
            assert_eq!(row[i], 0);
            let chi2: f64 = row
                .iter()
                .enumerate()
                .filter(|&(r, _)| r != i)
                .map(|(_, &k)| (f64::from(k) - expected).powi(2) / expected)
                .sum();
            assert!(chi2 < 100.0, "r{}: χ² = {chi2}", slot + 1);
        }
    }

    // ---- The lane search against the scalar reference --------------------

    use antislip_adhesion::Preset;
    use proptest::prelude::*;

    /// Both searchers' whole state and results agree bit for bit.
    fn assert_same<T: Float>(
        lanes: &DifferentialEvolution<T>,
        scalar: &DifferentialEvolution<T>,
        a: &SearchResult<T>,
        b: &SearchResult<T>,
    ) {
        let bits = |x: T| x.to_f64().to_bits();
        assert_eq!(
            (bits(a.slip_velocity), bits(a.mu), bits(a.spread)),
            (bits(b.slip_velocity), bits(b.mu), bits(b.spread)),
            "result {a:?} vs {b:?}"
        );
        assert_eq!(
            (a.evaluations, a.iterations, a.converged),
            (b.evaluations, b.iterations, b.converged)
        );
        let n = lanes.config.population;
        for i in 0..n {
            assert_eq!(
                bits(lanes.positions[i]),
                bits(scalar.positions[i]),
                "x[{i}]"
            );
            assert_eq!(bits(lanes.fitness[i]), bits(scalar.fitness[i]), "f[{i}]");
        }
        assert_eq!(lanes.best, scalar.best);
        assert_eq!(lanes.has_population, scalar.has_population);
        assert_eq!(lanes.rng, scalar.rng, "generator state");
    }

    /// Runs `curves` one after the other through `search_scalar` and through
    /// the lane search in blocks of 16, 32 and 64 and as `search` runs it
    /// (dispatched), comparing after each; returns the evaluations compared.
    fn compare<T: Float>(config: DeConfig<T>, curves: &[DoubleExponential<T>]) -> usize {
        let mut scalar = DifferentialEvolution::new(config).unwrap();
        let mut lanes = [(); 4].map(|()| DifferentialEvolution::new(config).unwrap());
        let mut evaluations = 0;
        for curve in curves {
            let b = scalar.search_scalar(curve);
            for (k, de) in lanes.iter_mut().enumerate() {
                let a = match k {
                    0 => de.search_lanes::<8, 64>(kit::Portable, curve),
                    1 => de.search_lanes::<16, 64>(kit::Portable, curve),
                    2 => de.search_lanes::<4, 64>(kit::Portable, curve),
                    _ => de.search(curve),
                };
                assert_same(de, &scalar, &a, &b);
            }
            evaluations += b.evaluations as usize;
        }
        evaluations
    }

    /// A valid double-exponential curve from four numbers in [0, 1): a
    /// from 0.02 to 6 s/m, b/a from 1.01 to 60 (so b up to 360 s/m: e^(−b v)
    /// underflows for f32 and f64 in the search range), c1 from 0.02 to 2,
    /// c2/c1 from just above a/b to 4.
    fn curve<T: Float>(u: [f64; 4]) -> DoubleExponential<T> {
        let a = 0.02 * libm::pow(300.0, u[0]);
        let b = a * (1.01 + 59.0 * u[1] * u[1]);
        let c1 = 0.02 + 1.98 * u[2];
        let c2 = c1 * (a / b * 1.001 + (4.0 - a / b) * u[3]);
        DoubleExponential::new(c1, c2, a, b)
            .map(|_| {
                DoubleExponential::new(
                    T::from_f64(c1),
                    T::from_f64(c2),
                    T::from_f64(a),
                    T::from_f64(b),
                )
            })
            .unwrap()
            .unwrap_or_else(|_| Preset::Dry.curve())
    }

    fn config_strategy() -> impl Strategy<Value = (DeConfig<f64>, Vec<[f64; 4]>)> {
        (
            (4_usize..=64, 1_u32..=80, 0.05_f64..1.5, any::<u64>()),
            (0.0_f64..1.0, 0.05_f64..20.0, any::<bool>(), 0_u8..4),
            (
                0.0_f64..0.2,
                prop::collection::vec(prop::array::uniform4(0.0_f64..1.0), 1..5),
            ),
        )
            .prop_map(
                |((population, generations, f0, seed), (lo, width, warm, stop), (ws, curves))| {
                    let lo = if lo < 0.2 { 0.0 } else { lo };
                    let config = DeConfig {
                        population,
                        generations,
                        f0,
                        bounds: [lo, lo + width],
                        seed,
                        warm_start: warm,
                        spread_tolerance: [None, Some(1e-9), Some(1e-5), Some(1e-2)][stop as usize],
                        warm_spread: ws,
                        ..DeConfig::default()
                    };
                    (config, curves)
                },
            )
    }

    fn in_precision<T: Float>(c: &DeConfig<f64>) -> DeConfig<T> {
        DeConfig {
            population: c.population,
            generations: c.generations,
            crossover: T::from_f64(c.crossover),
            f0: T::from_f64(c.f0),
            bounds: c.bounds.map(T::from_f64),
            seed: c.seed,
            warm_start: c.warm_start,
            spread_tolerance: c.spread_tolerance.map(T::from_f64),
            warm_spread: T::from_f64(c.warm_spread),
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

        /// Random populations, generation counts, F0, bounds (some from 0,
        /// where μ's exponent is 0), seeds, warm starts, early stops and
        /// curves (some whose e^(−b v) underflows, taking the scalar
        /// exponential's slow path in some lanes): the same bits, f64 and
        /// f32.
        #[test]
        fn lanes_equal_the_scalar_search((config, curves) in config_strategy()) {
            let c64: Vec<DoubleExponential<f64>> = curves.iter().map(|&u| curve(u)).collect();
            let c32: Vec<DoubleExponential<f32>> = curves.iter().map(|&u| curve(u)).collect();
            compare(in_precision::<f64>(&config), &c64);
            compare(in_precision::<f32>(&config), &c32);
        }
    }

    #[test]
    fn lanes_equal_the_scalar_search_at_the_paper_and_fast_settings() {
        // Every preset, 6 seeds, the paper's DE and the fast one (warm
        // start, early stop) over 30 drifting curves.
        let mut total = 0;
        for (p, preset) in Preset::ALL.into_iter().enumerate() {
            for seed in 0..6_u64 {
                let paper = DeConfig {
                    seed: seed * 7919 + 1,
                    ..DeConfig::paper()
                };
                total += compare::<f64>(paper, &[preset.curve()]);
                total += compare::<f32>(in_precision(&paper), &[preset.curve()]);
                let fast = DeConfig {
                    seed,
                    ..DeConfig::fast()
                };
                let beta = preset.params().to_array();
                let drift: Vec<[f64; 4]> = (0..30)
                    .map(|k| {
                        let s = 1.0 + 0.01 * ((k * 7 + p + seed as usize) % 11) as f64 - 0.05;
                        [beta[0] * s, beta[1] * s, beta[2] * s, beta[3] / s]
                    })
                    .collect();
                let c64: Vec<_> = drift
                    .iter()
                    .map(|b| DoubleExponential::from_array(*b).unwrap())
                    .collect();
                let c32: Vec<_> = drift
                    .iter()
                    .map(|b| DoubleExponential::from_array(b.map(|x| x as f32)).unwrap())
                    .collect();
                total += compare(fast, &c64);
                total += compare(in_precision::<f32>(&fast), &c32);
            }
        }
        assert!(total > 2_000_000, "{total} evaluations compared");
    }

    #[test]
    fn the_search_is_the_lane_search_here() {
        // What `search` runs on this target gives the scalar bits too.
        let mut a = DifferentialEvolution::<f64>::new(DeConfig::paper()).unwrap();
        let mut b = a.clone();
        let curve = Preset::Wet.curve();
        let (ra, rb) = (a.search(&curve), b.search_scalar(&curve));
        assert_same(&a, &b, &ra, &rb);
    }
}

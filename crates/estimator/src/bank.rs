//! A bank of linear RLS filters over a grid of curve shapes (a, b): the
//! estimator behind [`RlsVariant::Bank`](crate::RlsVariant::Bank).
//!
//! For fixed rates (a, b) the double exponential is linear in (c1, c2), and
//! the exponentially weighted least-squares problem (14) has an exact
//! recursive solution: the linear variant. The bank runs that exact
//! recursion for every (a, b) of a grid at once, as sufficient statistics
//! (the information matrix S = Σ λ^(n−i) φφᵀ, the vector t = Σ λ^(n−i) φ μ̂
//! and Σ λ^(n−i) μ̂², shared), so each candidate's best (c1, c2) and its
//! weighted cost J are exact at every period. The estimate is the candidate
//! of least cost, refined between grid points: one Newton step on a
//! quadratic fitted to the costs of its 3 × 3 neighbours gives the shape,
//! and the peak (v*, μ*) is extrapolated from the neighbours' peaks to that
//! step (see `refine`).
//!
//! Because the search over (a, b) is global on the grid, the bank has no
//! local minima and cannot diverge; the extended RLS over all of β
//! ([`RlsVariant::Full`](crate::RlsVariant::Full)) takes hundreds of samples
//! to cross the model's sloppy valleys after a change of surface (measured in
//! this crate's tests), the bank a window's worth.
//!
//! Grid: rates ρ_k = ρ_lo·q^k (k = 0, 1, … while ρ_k ≤ ρ_hi) and candidates
//! (a, b) = (ρ_i, ρ_(i+m)) for m in [m_lo, m_hi] (so b/a = q^m), which needs
//! only one exponential per rate and sample.

use antislip_adhesion::{AdhesionCurve, DoubleExponential, Real};

use crate::error::{ConfigError, check};
use crate::float::{Float, c};

use crate::projection::Projection;
use crate::rls::RlsConfig;
use crate::sample::Sample;

/// Most rates of the grid.
pub const BANK_RATES: usize = 40;
/// Most ratio steps m of the grid.
pub const BANK_RATIOS: usize = 8;

/// The shape grid of the bank.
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
pub struct BankConfig<T> {
    /// [ρ_lo, ρ_hi], the range of the rates a and b \[s/m\]; default
    /// [0.08, 8] (with c1 = c2 and b/a ≈ 2.2 the peak then lies between
    /// about 0.1 and 8 m/s).
    pub rate_range: [T; 2],
    /// q, the ratio between neighbouring rates \[–\], > 1.01; default 1.125
    /// (40 rates over the default range, the most the grid holds).
    pub rate_step: T,
    /// [m_lo, m_hi]: b/a = q^m for m in this range, at most 8 values;
    /// default [4, 9] (b/a from 1.60 to 2.89; Table 1 has 2.22). q^m_lo must
    /// be at least `projection.rate_ratio`.
    pub ratio_steps: [u32; 2],
    /// Hysteresis of the choice \[–\], in [0, 1]: once the bank has seen
    /// one memory's worth of samples (⌈1/(1 − λ)⌉ since it started; the
    /// change detector's resets do not restart this), it leaves the
    /// candidate it chose last only for one whose data misfit (the cost
    /// without the ridge) is below `switch_ratio` times the chosen one's,
    /// less a floor of 1e-9 of the weighted Σ μ̂² against rounding, or by
    /// the `switch_tolerance` rule below. Samples held at one slip (the
    /// controller at the optimum) fit many (a, b) about equally well;
    /// without hysteresis the least-cost choice flips among them every
    /// period and the optimum with it. 1 disables the hysteresis; default
    /// 0.01 (in the simulator's paper scenario A, ideal measurement, this
    /// keeps the fit of each surface, where 1 lets the optimum wander by
    /// ±0.3 m/s). With measurement noise every candidate's misfit sits on
    /// the noise floor, so the ratio test rarely fires after the warm-up.
    pub switch_ratio: T,
    /// The second way out of the hysteresis \[–\], ≥ 0: when the chosen
    /// candidate's RMS misfit per sample, √(J/N_eff), exceeds this, a
    /// candidate with at most half its misfit replaces it (a choice frozen
    /// by the ratio test but no longer fitting, e.g. after a change of
    /// surface that the old shape fits only roughly). Default 0.002, the
    /// measurement noise this crate is tested with.
    pub switch_tolerance: T,
    /// Ridge ρ \[–\], > 0 and finite, added to every candidate's
    /// information matrix S: each candidate minimises
    /// Σ λ^(n−i) (μ̂ − φᵀc)² + ρ‖c‖² ((14) for a fixed shape). Default
    /// 2e-6 in both precisions (the bank computes in f64 whatever `T`): the
    /// smallest pull that keeps S + ρI invertible. A larger ridge pulls
    /// (c1, c2) towards 0 along the model's sloppy valley while the samples
    /// sit at one slip (the controller at the optimum): ρ = 2e-3, the value
    /// 2/trace_bound gave f32 before this field existed, walked the f32
    /// estimate of the optimum from 1.2 to 0.93 m/s within 1 s on the paper
    /// scenario's dry rail. The reported covariance (S + ρI)⁻¹ is scaled
    /// down to `trace_bound` when its trace exceeds it.
    pub ridge: T,
    /// Weight w \[–\], ≥ 0 and finite, of a pseudo-sample μ(0) = 0 at zero
    /// slip that never fades, in units of one sample (the bank's samples
    /// weigh Σ λ^(n−i) ≈ 20 with λ = 0.95): each candidate minimises its
    /// cost plus w (c1 − c2)². No creep force at zero creep: SPEC §3.1's
    /// physical curves have c1 = c2 (every preset does), and a candidate
    /// that fits with c1 ≠ c2 puts a step of c1 − c2 at zero slip. Without
    /// it, samples along a short stretch of slip, or taken while the surface
    /// changes gradually, let (c1, c2) run along the sloppy valley to a shape
    /// with c2 ≫ c1 and its peak far out, which the slip then held there
    /// cannot contradict (the simulator's `adhesion-drop-recovery.toml`:
    /// c = [3.3, 7.9], optimum 3.58 m/s, true 1.21). Default 100, five
    /// memories' worth: c1 = c2 to about 1e-3 of c in practice while
    /// S + R stays well conditioned in f64. 0 disables it.
    pub origin_weight: T,
}

impl<T: Real> Default for BankConfig<T> {
    fn default() -> Self {
        Self {
            rate_range: [c(0.08), c(8.0)],
            rate_step: c(1.125),
            ratio_steps: [4, 9],
            switch_ratio: c(0.01),
            switch_tolerance: c(0.002),
            ridge: c(2e-6),
            origin_weight: c(100.0),
        }
    }
}

impl<T: Real> BankConfig<T> {
    /// Number of rates of the grid (0 if the range is invalid).
    pub fn rates(&self) -> usize {
        let [lo, hi] = self.rate_range.map(Real::to_f64);
        let q = self.rate_step.to_f64();
        if !(lo > 0.0 && hi > lo && q > 1.0) {
            return 0;
        }
        (libm::floor(libm::log(hi / lo) / libm::log(q) + 1e-9) as usize) + 1
    }

    pub(crate) fn validate(&self, projection: &Projection<T>) -> Result<(), ConfigError> {
        let [lo, hi] = self.rate_range.map(Real::to_f64);
        check::positive("rls.bank.rate_range[0]", lo)?;
        check::finite("rls.bank.rate_range[1]", hi)?;
        check::relation(hi > lo, "rls.bank.rate_range[0] < rls.bank.rate_range[1]")?;
        let q = check::range(
            "rls.bank.rate_step",
            self.rate_step.to_f64(),
            "> 1.01",
            |q| q > 1.01,
        )?;
        check::count(
            "rls.bank.rate_range",
            self.rates(),
            3,
            BANK_RATES,
            "spanning 3 to 40 rates of rate_step",
        )?;
        check::range(
            "rls.bank.switch_ratio",
            self.switch_ratio.to_f64(),
            "in [0, 1]",
            |r| (0.0..=1.0).contains(&r),
        )?;
        check::range(
            "rls.bank.switch_tolerance",
            self.switch_tolerance.to_f64(),
            "≥ 0",
            |x| x >= 0.0,
        )?;
        check::range(
            "rls.bank.ridge",
            self.ridge.to_f64(),
            "> 0 and finite",
            |x| x > 0.0 && x.is_finite(),
        )?;
        check::range(
            "rls.bank.origin_weight",
            self.origin_weight.to_f64(),
            "≥ 0 and finite",
            |x| x >= 0.0 && x.is_finite(),
        )?;
        let [m_lo, m_hi] = self.ratio_steps;
        check::count(
            "rls.bank.ratio_steps[0]",
            m_lo as usize,
            1,
            64,
            "in [1, 64]",
        )?;
        check::relation(
            m_hi >= m_lo,
            "rls.bank.ratio_steps[0] ≤ rls.bank.ratio_steps[1]",
        )?;
        check::count(
            "rls.bank.ratio_steps",
            (m_hi - m_lo + 1) as usize,
            1,
            BANK_RATIOS,
            "at most 8 values",
        )?;
        check::relation(
            (m_hi as usize) < self.rates(),
            "rls.bank: ratio_steps[1] < the number of rates",
        )?;
        check::relation(
            libm::pow(q, f64::from(m_lo)) >= projection.rate_ratio.to_f64(),
            "rls.bank: rate_step^ratio_steps[0] ≥ rls.projection.rate_ratio",
        )?;
        check::relation(
            lo >= projection.rate_range[0].to_f64() && hi <= projection.rate_range[1].to_f64(),
            "rls.bank.rate_range inside rls.projection.rate_range",
        )?;
        Ok(())
    }
}

/// Slip velocities \[m/s\] at or below which a sample is at zero slip: the
/// bank accepts it but learns nothing from it (every curve has μ(0) = 0,
/// which the origin pseudo-sample already holds).
const ZERO_SLIP: f64 = 1e-9;

/// Samples kept for the change detector's replay (the most
/// `change_samples` may be).
pub(crate) const RECENT: usize = 8;

/// Sufficient statistics of one candidate: S = [[s11, s12], [s12, s22]], t.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Stats<T> {
    s11: T,
    s12: T,
    s22: T,
    t1: T,
    t2: T,
}

/// The bank's estimate at one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BankEstimate<T> {
    /// Refined β = [c1, c2, a, b], projected.
    pub beta: [T; 4],
    /// Weighted cost of the best grid candidate.
    pub cost: T,
    /// (S + R)⁻¹ of the best grid candidate: its (c1, c2) covariance per
    /// unit noise variance.
    pub covariance: [[T; 2]; 2],
}

/// What one sample did to the bank.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum BankUpdate<T> {
    /// A sample at zero slip: accepted, not learnt from.
    Ignored,
    /// Learnt from; `change`: the change detector fired (the past was
    /// forgotten and the samples that signalled it replayed); `estimate`:
    /// the new choice, `None` if no candidate was finite.
    Learnt {
        change: bool,
        estimate: Option<BankEstimate<T>>,
    },
}

/// The change detector's state: the last accepted samples and the current
/// streak of large prior errors.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ChangeDetector<T> {
    /// The last accepted samples, newest at `(head + RECENT − 1) % RECENT`.
    recent: [Sample<T>; RECENT],
    head: usize,
    /// Consecutive accepted samples with |ξ| > change_threshold.
    streak: u32,
    /// Changes detected since construction or [`Bank::reset_all`].
    changes: u32,
}

/// The bank's state: what [`Bank::update`] mutates.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BankState<T> {
    yy: f64,
    stats: [[Stats<f64>; BANK_RATIOS]; BANK_RATES],
    cost: [[f64; BANK_RATIOS]; BANK_RATES],
    /// The data part of `cost` (without the ridge's pull).
    misfit: [[f64; BANK_RATIOS]; BANK_RATES],
    coeff: [[[f64; 2]; BANK_RATIOS]; BANK_RATES],
    exps: [f64; BANK_RATES],
    /// The candidate chosen last, kept unless another is clearly better.
    selected: Option<(usize, usize)>,
    /// Updates since construction or a full reset (the change detector's
    /// `forget` keeps it).
    seen: u32,
    /// N_eff = Σ λ^(n−i), the weight of the samples.
    weight: f64,
    detector: ChangeDetector<T>,
}

impl<T: Float> BankState<T> {
    /// Forgets every sample and the choice (not the change detector).
    pub(crate) fn reset(&mut self) {
        self.forget();
        self.selected = None;
        self.seen = 0;
    }

    /// [`reset`](Self::reset), and the change detector's streak and count.
    pub(crate) fn reset_all(&mut self) {
        self.reset();
        self.detector.streak = 0;
        self.detector.changes = 0;
    }

    /// Forgets every sample and the coefficients the ridge pulls towards,
    /// but keeps the choice (the change detector: a new surface often keeps
    /// the old shape, Table 1 changes only the scale).
    fn forget(&mut self) {
        self.yy = 0.0;
        self.weight = 0.0;
        self.stats = [[Stats::default(); BANK_RATIOS]; BANK_RATES];
        self.coeff = [[[0.0; 2]; BANK_RATIOS]; BANK_RATES];
    }

    /// Changes of surface detected since construction or
    /// [`reset_all`](Self::reset_all).
    pub(crate) fn changes(&self) -> u32 {
        self.detector.changes
    }
}

/// The bank's configuration, validated, and the values derived from it
/// once (the grid, the change detector's settings, the projection in
/// `f64`). Its arithmetic is `f64` whatever `T`: a candidate's cost is a
/// difference of sums of squares (Σ μ̂² − cᵀt), which loses too many digits
/// in `f32` to rank candidates whose costs differ by 1e-7 of it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Bank<T> {
    rates: [f64; BANK_RATES],
    ln_step: f64,
    rate_lo: f64,
    n_rates: usize,
    m_lo: usize,
    n_ratios: usize,
    lambda: f64,
    /// Ridge ρ added to every S (bounds tr (S + ρI)⁻¹ by 2/ρ).
    ridge: f64,
    /// Weight w of the pseudo-sample μ(0) = 0: w·[[1, −1], [−1, 1]] added
    /// to every S.
    origin_weight: f64,
    /// Updates that make the warm-up of the hysteresis.
    warm_up: u32,
    /// switch_tolerance².
    switch_tolerance_sq: f64,
    switch_ratio: f64,
    /// The change detector: `change_samples` consecutive |ξ| above
    /// `change_threshold` (0 disables).
    change_threshold: T,
    change_samples: u32,
    projection: Projection<f64>,
}

impl<T: Float> Bank<T> {
    /// The grid and settings of `config.bank`, with the forgetting factor,
    /// the change detector and the projection of `config` (validated).
    pub(crate) fn new(config: &RlsConfig<T>) -> Self {
        let (bank, lambda) = (&config.bank, config.forgetting);
        let n_rates = bank.rates().min(BANK_RATES);
        let lo = bank.rate_range[0].to_f64();
        let q = bank.rate_step.to_f64();
        let mut rates = [0.0; BANK_RATES];
        for (k, r) in rates.iter_mut().take(n_rates).enumerate() {
            *r = lo * libm::pow(q, k as f64);
        }
        let [m_lo, m_hi] = bank.ratio_steps;
        Self {
            rates,
            ln_step: libm::log(q),
            rate_lo: lo,
            n_rates,
            m_lo: m_lo as usize,
            n_ratios: ((m_hi - m_lo) as usize + 1).min(BANK_RATIOS),
            lambda: lambda.to_f64(),
            ridge: bank.ridge.to_f64(),
            origin_weight: bank.origin_weight.to_f64(),
            warm_up: libm::ceil(1.0 / (1.0 - lambda.to_f64()).max(1e-6)).min(1e6) as u32,
            switch_tolerance_sq: bank.switch_tolerance.to_f64() * bank.switch_tolerance.to_f64(),
            switch_ratio: bank.switch_ratio.to_f64(),
            change_threshold: config.change_threshold,
            change_samples: config.change_samples,
            projection: config.projection.to_f64(),
        }
    }

    /// The state before any sample.
    pub(crate) fn initial_state(&self) -> BankState<T> {
        BankState {
            yy: 0.0,
            stats: [[Stats::default(); BANK_RATIOS]; BANK_RATES],
            cost: [[f64::INFINITY; BANK_RATIOS]; BANK_RATES],
            misfit: [[f64::INFINITY; BANK_RATIOS]; BANK_RATES],
            coeff: [[[0.0; 2]; BANK_RATIOS]; BANK_RATES],
            exps: [0.0; BANK_RATES],
            selected: None,
            seen: 0,
            weight: 0.0,
            detector: ChangeDetector {
                recent: [Sample::default(); RECENT],
                head: 0,
                streak: 0,
                changes: 0,
            },
        }
    }

    /// Candidates (i, j) exist for i + m_lo + j < n_rates.
    #[inline]
    fn ratios_at(&self, i: usize) -> usize {
        self.n_rates
            .saturating_sub(i + self.m_lo + 1)
            .min(self.n_ratios)
    }

    /// One accepted sample with its prior error ξ against the current
    /// estimate: the change detector, then every candidate's update, then a
    /// new choice.
    pub(crate) fn update(
        &self,
        state: &mut BankState<T>,
        sample: Sample<T>,
        prior_error: T,
    ) -> BankUpdate<T> {
        // At zero slip every curve gives μ = 0, which the bank's origin
        // pseudo-sample already holds: the sample says nothing about the
        // shape, and in the statistics it only let the first fit of a run
        // from rest take any shape (the grid's first, optimum 9.8 m/s, for
        // one period). Accepted, not used.
        if sample.slip_velocity.abs() <= c::<T>(ZERO_SLIP) {
            return BankUpdate::Ignored;
        }
        // Change detection, on accepted samples only.
        let d = &mut state.detector;
        d.recent[d.head] = sample;
        d.head = (d.head + 1) % RECENT;
        let threshold = self.change_threshold;
        d.streak = if threshold > T::ZERO && prior_error.abs() > threshold {
            d.streak + 1
        } else {
            0
        };
        let change = d.streak >= self.change_samples;
        if change {
            d.streak = 0;
            d.changes = d.changes.saturating_add(1);
            // Forget the past (not the choice), replay the samples that
            // signalled the change.
            state.forget();
            for k in (1..=self.change_samples as usize).rev() {
                let s = state.detector.recent[(state.detector.head + RECENT - k) % RECENT];
                self.learn(state, s.slip_velocity, s.mu);
            }
        } else {
            self.learn(state, sample.slip_velocity, sample.mu);
        }
        let settled = state.detector.streak == 0;
        BankUpdate::Learnt {
            change,
            estimate: self.estimate(state, settled),
        }
    }

    /// Adds one sample (v̂_s \[m/s\], μ̂ \[–\]) to every candidate.
    fn learn(&self, state: &mut BankState<T>, slip: T, mu: T) {
        let (slip, mu) = (slip.to_f64(), mu.to_f64());
        let v = slip.abs();
        let y = if slip < 0.0 { -mu } else { mu }; // odd curve: fit (|v|, sign·μ)
        for k in 0..self.n_rates {
            state.exps[k] = Real::exp(-self.rates[k] * v);
        }
        let l = self.lambda;
        state.yy = l * state.yy + y * y;
        state.weight = l * state.weight + 1.0;
        state.seen = state.seen.saturating_add(1);
        for i in 0..self.n_rates {
            let p = state.exps[i];
            let (py, pp) = (p * y, p * p);
            for j in 0..self.ratios_at(i) {
                let q = -state.exps[i + self.m_lo + j];
                let s = &mut state.stats[i][j];
                s.s11 = l * s.s11 + pp;
                s.s12 = l * s.s12 + p * q;
                s.s22 = l * s.s22 + q * q;
                s.t1 = l * s.t1 + py;
                s.t2 = l * s.t2 + q * y;
            }
        }
    }

    /// The least-cost candidate, refined; `None` if no candidate is finite.
    /// `settled`: no large prior error is pending (the change detector's
    /// streak is empty), so a poor fit of the kept candidate is not a change
    /// of surface the detector is about to handle.
    fn estimate(&self, state: &mut BankState<T>, settled: bool) -> Option<BankEstimate<T>> {
        let projection = &self.projection;
        // Regularised cost J(c) = Σλ^(n−i)(μ̂ − φᵀc)² + ρ‖c − c_prev‖²,
        // with the constant ridge ρ that bounds the covariance, towards the
        // candidate's own previous coefficients: where the samples say
        // nothing (the slip held at one point, so S is rank one and fading
        // with λ), c stays where it was instead of sliding to the
        // minimum-norm fit (a ridge towards 0 made the held-slip estimate
        // degenerate within 4 s). No prior towards β₀: in the model's
        // sloppy valley any lasting pull on c chooses the shape (a prior at
        // dry's c = 1 makes a wet fit pick b → a). The pseudo-sample
        // μ(0) = 0 of weight w adds w (c1 − c2)² to the cost, in the data
        // part (it is a measurement: no creep force at zero creep), so the
        // hysteresis compares it too.
        let (r1, r2) = (self.ridge, self.ridge);
        let w0 = self.origin_weight;
        let mut best: Option<(usize, usize)> = None;
        let mut best_cost = f64::INFINITY;
        for i in 0..self.n_rates {
            let a = self.rates[i];
            for j in 0..self.ratios_at(i) {
                let b = self.rates[i + self.m_lo + j];
                let s = state.stats[i][j];
                let [p1, p2] = state.coeff[i][j];
                let [a11, a12, a22, det] = self.regularised(&s);
                let (u1, u2) = (s.t1 + r1 * p1, s.t2 + r2 * p2);
                let c1 = (a22 * u1 - a12 * u2) / det;
                let c2 = (a11 * u2 - a12 * u1) / det;
                let mut beta = [c1, c2, a, b];
                projection.apply(&mut beta);
                let [c1, c2, _, _] = beta;
                // Data misfit only (the hysteresis compares these).
                let cost = state.yy - 2.0 * (c1 * s.t1 + c2 * s.t2)
                    + c1 * c1 * s.s11
                    + 2.0 * c1 * c2 * s.s12
                    + c2 * c2 * s.s22
                    + w0 * (c1 - c2) * (c1 - c2);
                let penalty = r1 * (c1 - p1) * (c1 - p1) + r2 * (c2 - p2) * (c2 - p2);
                state.cost[i][j] = cost + penalty;
                state.misfit[i][j] = cost;
                state.coeff[i][j] = [c1, c2];
                if cost + penalty < best_cost {
                    best_cost = cost + penalty;
                    best = Some((i, j));
                }
            }
        }
        let (mut i, mut j) = best?;
        // Hysteresis: keep the last choice unless the best is clearly better.
        // The ratio compares the data misfits, without the ridge's ρ‖c‖²
        // (which would put a floor under every cost).
        if let Some((si, sj)) = state.selected.filter(|_| state.seen >= self.warm_up) {
            let kept = state.misfit[si][sj];
            let fresh = state.misfit[i][j];
            // Leave it when clearly beaten, or when it fits badly in absolute
            // terms (RMS misfit per sample above switch_tolerance) and
            // another fits at least twice as well.
            let clearly = fresh < self.switch_ratio * kept - 1e-9 * state.yy;
            let poor =
                settled && kept > self.switch_tolerance_sq * state.weight && fresh < 0.5 * kept;
            if kept.is_finite() && !clearly && !poor {
                (i, j) = (si, sj);
                best_cost = state.cost[si][sj];
            }
        }
        state.selected = Some((i, j));
        let beta = self.refine(state, i, j).map(T::from_f64);
        let [a11, a12, a22, det] = self.regularised(&state.stats[i][j]);
        let covariance = [[a22 / det, -a12 / det], [-a12 / det, a11 / det]];
        Some(BankEstimate {
            beta,
            cost: T::from_f64(best_cost),
            covariance: covariance.map(|row| row.map(T::from_f64)),
        })
    }

    /// A candidate's S + R, with R the ridge ρI and the origin
    /// pseudo-sample w·[[1, −1], [−1, 1]]: [a11, a12, a22, det].
    #[inline]
    fn regularised(&self, s: &Stats<f64>) -> [f64; 4] {
        let (r, w0) = (self.ridge, self.origin_weight);
        let (a11, a12, a22) = (s.s11 + r + w0, s.s12 - w0, s.s22 + r + w0);
        [a11, a12, a22, a11 * a22 - a12 * a12]
    }

    /// Cost of candidate (i + di, j + dj), if it exists.
    #[inline]
    fn cost_at(
        &self,
        state: &BankState<T>,
        i: usize,
        j: usize,
        di: isize,
        dj: isize,
    ) -> Option<f64> {
        let i = i.checked_add_signed(di)?;
        let j = j.checked_add_signed(dj)?;
        (i < self.n_rates && j < self.ratios_at(i)).then(|| state.cost[i][j])
    }

    /// One Newton step on the quadratic through the 3 × 3 costs around the
    /// best candidate (i, j), clamped to half a cell for the shape; c1, c2
    /// bilinear between the candidates around the refined point. Then the
    /// peak: the neighbours' peaks (v*, μ*) are extrapolated linearly to the
    /// unclamped step, and the shape is scaled and stretched to peak there.
    ///
    /// Why the peak: with c1 = c2 held by the origin pseudo-sample, v* =
    /// ln(b/a)/(b − a) depends on (a, b) alone, and the cost is far from
    /// quadratic over a cell of the sloppy valley: the Newton step runs
    /// 2–5 cells along it (wet-moving: (−2.0, +3.6), the truth at
    /// (+0.8, −1.2)), so clamped it misses the valley floor (v* 3.4 % off;
    /// free c1 ≠ c2 used to absorb this). Along the valley v* hardly
    /// changes, so the neighbours' peaks, nearly linear in (i, j), read at
    /// the unclamped step give the optimum to 0.05 % there. Tried and
    /// worse: a bilinear peak at the clamped step (3.6 %), the quadratic's
    /// minimum over the half-cell box (3.8 % on dry).
    fn refine(&self, state: &BankState<T>, i: usize, j: usize) -> [f64; 4] {
        let j0 = state.cost[i][j];
        let axis = |di: isize, dj: isize| -> Option<(f64, f64)> {
            let plus = self.cost_at(state, i, j, di, dj)?;
            let minus = self.cost_at(state, i, j, -di, -dj)?;
            Some(((plus - minus) * 0.5, plus - 2.0 * j0 + minus))
        };
        let (gi, hi) = axis(1, 0).unwrap_or((0.0, 0.0));
        let (gj, hj) = axis(0, 1).unwrap_or((0.0, 0.0));
        let hij = match (
            self.cost_at(state, i, j, 1, 1),
            self.cost_at(state, i, j, 1, -1),
            self.cost_at(state, i, j, -1, 1),
            self.cost_at(state, i, j, -1, -1),
        ) {
            (Some(pp), Some(pm), Some(mp), Some(mm)) => (pp - pm - mp + mm) * 0.25,
            _ => 0.0,
        };
        let det = hi * hj - hij * hij;
        let (di, dj) = if hi > 0.0 && hj > 0.0 && det > 0.0 {
            ((hij * gj - hj * gi) / det, (hij * gi - hi * gj) / det)
        } else {
            (
                if hi > 0.0 { -gi / hi } else { 0.0 },
                if hj > 0.0 { -gj / hj } else { 0.0 },
            )
        };
        let step_i = if di.is_finite() { di } else { 0.0 };
        let step_j = if dj.is_finite() { dj } else { 0.0 };
        let (di, dj) = (step_i.clamp(-0.5, 0.5), step_j.clamp(-0.5, 0.5));
        // Bilinear c between (i, j), (i + si, j), (i, j + sj), (i + si, j + sj).
        let si: isize = if di < 0.0 { -1 } else { 1 };
        let sj: isize = if dj < 0.0 { -1 } else { 1 };
        let at = |a: isize, b: isize| -> Option<[f64; 2]> {
            let ii = i.checked_add_signed(a)?;
            let jj = j.checked_add_signed(b)?;
            (ii < self.n_rates && jj < self.ratios_at(ii)).then(|| state.coeff[ii][jj])
        };
        let c00 = state.coeff[i][j];
        let (wi, wj) = (di.abs(), dj.abs());
        let (c10, c01, c11) = (at(si, 0), at(0, sj), at(si, sj));
        let (wi, wj) = (
            if c10.is_some() { wi } else { 0.0 },
            if c01.is_some() { wj } else { 0.0 },
        );
        let c10 = c10.unwrap_or(c00);
        let c01 = c01.unwrap_or(c00);
        let c11 = c11.unwrap_or(c00);
        let mut coeffs = [0.0; 2];
        for (k, x) in coeffs.iter_mut().enumerate() {
            *x = (1.0 - wi) * (1.0 - wj) * c00[k]
                + wi * (1.0 - wj) * c10[k]
                + (1.0 - wi) * wj * c01[k]
                + wi * wj * c11[k];
        }
        let di = if wi > 0.0 { di } else { 0.0 };
        let dj = if wj > 0.0 { dj } else { 0.0 };
        let ki = i as f64 + di;
        let km = (i + self.m_lo + j) as f64 + di + dj;
        let a = self.rate_lo * Real::exp(ki * self.ln_step);
        let b = self.rate_lo * Real::exp(km * self.ln_step);
        let mut beta = [coeffs[0], coeffs[1], a, b];
        // The peak: the 3 × 3 candidates' peaks (v*, μ*) are smooth and
        // nearly linear in (i, j), so it is extrapolated linearly to the
        // unclamped Newton step; the refined shape (b/a, c2/c1) is then
        // scaled and stretched to put its peak there.
        if let Some(p00) = self.peak_at(state, i, j, 0, 0) {
            let grad = |di: isize, dj: isize| -> (f64, f64) {
                match (
                    self.peak_at(state, i, j, di, dj),
                    self.peak_at(state, i, j, -di, -dj),
                ) {
                    (Some(p), Some(m)) => ((p.0 - m.0) * 0.5, (p.1 - m.1) * 0.5),
                    (Some(p), None) => (p.0 - p00.0, p.1 - p00.1),
                    (None, Some(m)) => (p00.0 - m.0, p00.1 - m.1),
                    (None, None) => (0.0, 0.0),
                }
            };
            let (gvi, gmi) = grad(1, 0);
            let (gvj, gmj) = grad(0, 1);
            // At most a quarter cell's change along both axes: noise-free,
            // the correction from the best candidate's peak needs at most
            // 0.11 of it (a model of 40 shapes, b/a in [1.8, 2.7]); with
            // noise the Newton step is noisy, and half a cell let the
            // noisy test's dry v* err by 8 % (a quarter: 3.5 %, an eighth:
            // 1.3 % but too near the 0.11).
            let (dv, dm) = (
                0.25 * (gvi.abs() + gvj.abs()),
                0.25 * (gmi.abs() + gmj.abs()),
            );
            let v_star = p00.0 + (gvi * step_i + gvj * step_j).clamp(-dv, dv);
            let mu_star = p00.1 + (gmi * step_i + gmj * step_j).clamp(-dm, dm);
            let [c1, c2, a, b] = beta;
            let (r, k) = (b / a, c2 / c1);
            let lr = libm::log(r * k);
            if v_star > 0.0 && mu_star > 0.0 && r > 1.0 && lr > 0.0 && lr.is_finite() {
                let a = lr / (v_star * (r - 1.0));
                let b = r * a;
                let c1 = mu_star / (Real::exp(-a * v_star) - k * Real::exp(-b * v_star));
                let fitted = [c1, k * c1, a, b];
                if fitted.iter().all(|x| x.is_finite() && *x > 0.0) {
                    beta = fitted;
                }
            }
        }
        self.projection.apply(&mut beta);
        beta
    }

    /// The peak of candidate (i + di, j + dj), if it exists and has one.
    fn peak_at(
        &self,
        state: &BankState<T>,
        i: usize,
        j: usize,
        di: isize,
        dj: isize,
    ) -> Option<(f64, f64)> {
        let ii = i.checked_add_signed(di)?;
        let jj = j.checked_add_signed(dj)?;
        if ii >= self.n_rates || jj >= self.ratios_at(ii) {
            return None;
        }
        let [c1, c2] = state.coeff[ii][jj];
        Self::peak_of(c1, c2, self.rates[ii], self.rates[ii + self.m_lo + jj])
    }

    /// The peak (v*, μ*) of c1 e^(−a v) − c2 e^(−b v), if the parameters are
    /// a physical curve ([`DoubleExponential::new`]) and the peak is finite
    /// and positive.
    fn peak_of(c1: f64, c2: f64, a: f64, b: f64) -> Option<(f64, f64)> {
        let peak = DoubleExponential::new(c1, c2, a, b).ok()?.peak();
        let (v, mu) = (peak.slip_velocity, peak.mu);
        (v.is_finite() && mu.is_finite() && mu > 0.0).then_some((v, mu))
    }
}

//! The control loop of the firmware, shared with the host so that both run
//! the same generic code over the same input table (`inputs.rs`, recorded by
//! the simulator) and fold every output's bits into FNV-1a checksums.
//!
//! One *pipeline* walks the table: every 16 ms estimation period one RLS
//! update on the period's sample, one search of the updated curve, then the
//! period's 16 STSMC updates (1 ms each) tracking the found optimum. Each
//! stage is timed with a caller-supplied [`Clock`] (SysTick on the target, a
//! zero clock on the host).
#![no_std]
#![forbid(unsafe_code)]

pub mod inputs;

/// The parts the loop runs, re-exported for the firmware's size report.
pub mod parts {
    pub use antislip_controller::Controller;
    pub use antislip_estimator::{OnlineEstimator, Rls, Searcher};
}

use antislip_adhesion::{AdhesionCurve, Real};
use antislip_controller::{Controller, ControllerConfig, ControllerInput};
use antislip_estimator::{
    BracketConfig, ClosedFormConfig, DeConfig, EstimatorConfig, OnlineEstimator, OptimumSearch,
    Rls, RlsConfig, RlsVariant, Sample, Searcher, SearcherConfig,
};

/// Standard gravity [m/s²], for F̂_a = μ(v_s; β̂)·m·g.
const G: f64 = 9.81;

/// The precisions the loop runs in: `f32` and `f64`.
pub trait Fp: antislip_estimator::Float + num_traits::Float {
    /// `"f32"` or `"f64"`.
    const NAME: &'static str;
    /// The IEEE bits, zero-extended.
    fn bits(self) -> u64;
    /// libm's e^x (`expf` or `exp`) as one function call, for the kernel
    /// timing.
    fn libm_exp(self) -> Self;
}

impl Fp for f32 {
    const NAME: &'static str = "f32";
    fn bits(self) -> u64 {
        u64::from(self.to_bits())
    }
    #[inline(never)]
    fn libm_exp(self) -> Self {
        libm::expf(self)
    }
}

impl Fp for f64 {
    const NAME: &'static str = "f64";
    fn bits(self) -> u64 {
        self.to_bits()
    }
    #[inline(never)]
    fn libm_exp(self) -> Self {
        libm::exp(self)
    }
}

/// FNV-1a, 64-bit, over the little-endian bytes of each folded word.
#[derive(Debug, Clone, Copy)]
pub struct Fnv(pub u64);

impl Default for Fnv {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    /// Folds one 64-bit word.
    pub fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    /// Folds a float's bits.
    pub fn float<T: Fp>(&mut self, x: T) {
        self.word(x.bits());
    }
}

/// A monotonic tick counter.
pub trait Clock {
    /// Ticks since an arbitrary origin.
    fn now(&mut self) -> u64;
}

/// The host's clock: always 0 (the host reports checksums only).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoClock;

impl Clock for NoClock {
    fn now(&mut self) -> u64 {
        0
    }
}

/// Timing of one stage over a pipeline, in clock ticks.
#[derive(Debug, Clone, Copy, Default)]
pub struct Stat {
    /// Calls timed.
    pub calls: u64,
    /// Sum of the ticks.
    pub total: u64,
    /// Largest single call.
    pub max: u64,
    /// The first call (a cold DE start; otherwise like the others).
    pub first: u64,
}

impl Stat {
    fn add(&mut self, ticks: u64) {
        if self.calls == 0 {
            self.first = ticks;
        }
        self.calls += 1;
        self.total += ticks;
        self.max = self.max.max(ticks);
    }
    /// Mean per call, after `scale` (ticks to instructions); 0 without calls.
    pub fn mean_scaled(&self, scale: impl Fn(u64) -> u64) -> u64 {
        (scale(self.total) + self.calls / 2)
            .checked_div(self.calls)
            .unwrap_or(0)
    }
}

/// What one pipeline produced.
#[derive(Debug, Clone, Copy, Default)]
pub struct Summary {
    /// FNV-1a of every output's bits, in order.
    pub checksum: u64,
    /// Estimation periods run.
    pub periods: usize,
    /// Searcher evaluations of μ, summed.
    pub evaluations: u64,
    /// One RLS update.
    pub rls: Stat,
    /// One search.
    pub search: Stat,
    /// One STSMC update (1 ms).
    pub control: Stat,
    /// One whole estimation period: RLS + search + 16 STSMC updates (the
    /// sum of the timed stages of the period; the table reads, the F̂_a
    /// evaluation and the checksum folding between them are not counted).
    pub period: Stat,
    /// The last period's estimated optimal slip [m/s], as f64.
    pub last_optimum: f64,
}

/// The pipelines, by name. All but [`Pipeline::ClosedFormBank`] and
/// [`Pipeline::Online`] use the paper's extended RLS of all four parameters
/// ([`RlsVariant::Full`]); those two use the crate's default RLS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pipeline {
    /// RLS + closed-form peak.
    ClosedForm,
    /// The default RLS (`RlsConfig::default()`) + closed-form peak.
    ClosedFormBank,
    /// RLS + golden-section search.
    Golden,
    /// RLS + Brent.
    Brent,
    /// RLS + the paper's DE (Table 2: 50 members, 300 generations).
    DePaper,
    /// RLS + warm-started DE (`DeConfig::fast()`).
    DeWarm,
    /// The user-facing `OnlineEstimator` (RLS, warm DE, health) + STSMC.
    Online,
}

impl Pipeline {
    /// Every pipeline, in report order.
    pub const ALL: [Pipeline; 7] = [
        Pipeline::ClosedForm,
        Pipeline::ClosedFormBank,
        Pipeline::Golden,
        Pipeline::Brent,
        Pipeline::DePaper,
        Pipeline::DeWarm,
        Pipeline::Online,
    ];

    /// The report name.
    pub const fn name(self) -> &'static str {
        match self {
            Pipeline::ClosedForm => "closed-form",
            Pipeline::ClosedFormBank => "closed-form-default-rls",
            Pipeline::Golden => "golden",
            Pipeline::Brent => "brent",
            Pipeline::DePaper => "de-paper",
            Pipeline::DeWarm => "de-warm",
            Pipeline::Online => "online-de-warm",
        }
    }

    /// Estimation periods this pipeline runs: the whole table (375 periods,
    /// 6 s), except the DE pipelines, which run the first
    /// [`DE_PAPER_PERIODS`] or [`DE_WARM_PERIODS`] periods to keep the
    /// emulated run short.
    pub fn periods(self) -> usize {
        let n = match self {
            Pipeline::DePaper => DE_PAPER_PERIODS,
            Pipeline::DeWarm | Pipeline::Online => DE_WARM_PERIODS,
            _ => inputs::SAMPLES.len(),
        };
        n.min(inputs::SAMPLES.len())
    }

    fn rls<T: Fp>(self) -> RlsConfig<T> {
        match self {
            Pipeline::ClosedFormBank | Pipeline::Online => RlsConfig::default(),
            _ => RlsConfig {
                variant: RlsVariant::Full,
                ..RlsConfig::default()
            },
        }
    }

    fn searcher<T: Fp>(self) -> SearcherConfig<T> {
        match self {
            Pipeline::ClosedForm | Pipeline::ClosedFormBank => {
                SearcherConfig::ClosedForm(ClosedFormConfig::default())
            }
            Pipeline::Golden => SearcherConfig::GoldenSection(BracketConfig::default()),
            Pipeline::Brent => SearcherConfig::Brent(BracketConfig::default()),
            Pipeline::DePaper => SearcherConfig::DifferentialEvolution(DeConfig::paper()),
            Pipeline::DeWarm | Pipeline::Online => {
                SearcherConfig::DifferentialEvolution(DeConfig::fast())
            }
        }
    }
}

/// Periods the paper's DE pipeline runs (0.38 s).
pub const DE_PAPER_PERIODS: usize = 24;
/// Periods the warm-started DE pipelines run (2 s: the dry segment).
pub const DE_WARM_PERIODS: usize = 125;

fn t<T: Fp>(x: f64) -> T {
    <T as Real>::from_f64(x)
}

/// Runs `pipeline` in precision `T` over the input table.
///
/// # Panics
/// If a default configuration fails validation (it does not).
pub fn run<T: Fp>(pipeline: Pipeline, clock: &mut impl Clock) -> Summary {
    let periods = pipeline.periods();
    let searcher_config = pipeline.searcher::<T>();
    let controller_config = ControllerConfig::<T>::default();
    let weight = controller_config.plant.mass * t::<T>(G);
    let mut controller = Controller::new(controller_config).expect("controller config");
    let mut fnv = Fnv::default();
    let mut sum = Summary {
        periods,
        ..Summary::default()
    };

    enum Estimation<T: Fp> {
        Parts(Rls<T>, Searcher<T>),
        Online(OnlineEstimator<T>),
    }
    let mut estimation = match pipeline {
        Pipeline::Online => Estimation::Online(
            OnlineEstimator::new(EstimatorConfig {
                searcher: searcher_config,
                rls: pipeline.rls(),
                ..EstimatorConfig::default()
            })
            .expect("estimator config"),
        ),
        _ => Estimation::Parts(
            Rls::new(pipeline.rls()).expect("rls config"),
            Searcher::new(&searcher_config).expect("searcher config"),
        ),
    };

    for (i, s) in inputs::SAMPLES[..periods].iter().enumerate() {
        let sample = Sample::new(t::<T>(s[0]), t::<T>(s[1]));
        let mut period_ticks = 0;
        let (curve, reference) = match &mut estimation {
            Estimation::Parts(rls, searcher) => {
                let t0 = clock.now();
                let d = rls.update(sample);
                let t1 = clock.now();
                let curve = rls.curve();
                let r = searcher.search(&curve);
                let t2 = clock.now();
                sum.rls.add(t1 - t0);
                sum.search.add(t2 - t1);
                period_ticks += t2 - t0;
                fnv.word(u64::from(d.status.is_accepted()));
                fnv.float(d.prior_error);
                fnv.float(d.gain_norm);
                fnv.float(d.covariance_trace);
                for p in rls.parameters() {
                    fnv.float(p);
                }
                fnv.float(r.slip_velocity);
                fnv.float(r.mu);
                fnv.word(u64::from(r.evaluations));
                fnv.word(u64::from(r.iterations));
                fnv.float(r.spread);
                sum.evaluations += u64::from(r.evaluations);
                (curve, r.slip_velocity)
            }
            Estimation::Online(est) => {
                let t0 = clock.now();
                let o = est.update(sample);
                let t1 = clock.now();
                sum.search.add(t1 - t0);
                period_ticks += t1 - t0;
                for p in o.parameters {
                    fnv.float(p);
                }
                fnv.float(o.optimal_slip);
                fnv.float(o.peak_mu);
                fnv.word(u64::from(o.health.insufficient_excitation));
                fnv.word(u64::from(o.health.covariance_at_bound));
                fnv.word(u64::from(o.health.rejected_samples));
                fnv.float(o.rls.prior_error);
                fnv.float(o.rls.covariance_trace);
                sum.evaluations += u64::from(o.search.evaluations);
                (est.rls().curve(), o.optimal_slip)
            }
        };
        sum.last_optimum = Real::to_f64(reference);
        for row in &inputs::CONTROL[i * inputs::EVERY..(i + 1) * inputs::EVERY] {
            let slip = t::<T>(row[0]);
            let input = ControllerInput {
                slip_velocity: slip,
                reference,
                reference_rate: t::<T>(0.0),
                adhesion_force: curve.mu(slip) * weight,
                resistance_force: t::<T>(row[3]),
                demand_torque: t::<T>(row[4]),
                vehicle_speed: t::<T>(row[1]),
                wheel_speed: t::<T>(row[2]),
            };
            let t0 = clock.now();
            let out = controller.update(&input);
            let t1 = clock.now();
            sum.control.add(t1 - t0);
            period_ticks += t1 - t0;
            let d = out.diagnostics;
            fnv.float(out.torque);
            fnv.float(d.sliding_variable);
            fnv.float(d.desired_rate);
            fnv.float(d.switching_term);
            fnv.float(d.controller_torque);
            fnv.word(d.limit as u64);
            fnv.word(u64::from(d.fallback));
        }
        sum.period.add(period_ticks);
    }
    sum.checksum = fnv.0;
    sum
}

/// Timing of the searchers' kernels: `calls` calls of e^x and `calls`
/// evaluations of μ on the paper's dry curve, over v_s ∈ [0, 10) m/s.
#[derive(Debug, Clone, Copy, Default)]
pub struct Kernels {
    /// Calls of each kernel.
    pub calls: u32,
    /// Ticks for all the e^x calls (of −v_s), each a function call, with
    /// the timing loop's own few instructions.
    pub exp: u64,
    /// Ticks for all the μ evaluations, likewise.
    pub mu: u64,
    /// Ticks for as many calls of libm's `expf` (f32) or `exp` (f64), for
    /// comparison with `exp` (f32's `Real::exp` is this project's kernel).
    pub libm_exp: u64,
}

/// e^x as one function call (as μ below: both timed the same way).
#[inline(never)]
fn exp_call<T: Fp>(x: T) -> T {
    Real::exp(x)
}

/// μ as one function call, not inlined into the timing loop.
#[inline(never)]
fn mu_call<T: Fp>(curve: &antislip_adhesion::DoubleExponential<T>, v: T) -> T {
    curve.mu(v)
}

/// Times the kernels every searcher spends its evaluations on (the paper's
/// DE: 15 050 μ evaluations, two e^x each, per period).
pub fn kernels<T: Fp>(clock: &mut impl Clock, calls: u32) -> Kernels {
    let curve = antislip_adhesion::Preset::Dry.curve::<T>();
    let step = t::<T>(10.0 / f64::from(calls));
    let mut acc = t::<T>(0.0);
    let mut x = t::<T>(0.0);
    let t0 = clock.now();
    for _ in 0..calls {
        acc += exp_call(core::hint::black_box(-x));
        x += step;
    }
    let t1 = clock.now();
    x = t::<T>(0.0);
    for _ in 0..calls {
        acc += mu_call(&curve, core::hint::black_box(x));
        x += step;
    }
    let t2 = clock.now();
    x = t::<T>(0.0);
    for _ in 0..calls {
        acc += T::libm_exp(core::hint::black_box(-x));
        x += step;
    }
    let t3 = clock.now();
    core::hint::black_box(acc);
    Kernels {
        calls,
        exp: t1 - t0,
        mu: t2 - t1,
        libm_exp: t3 - t2,
    }
}

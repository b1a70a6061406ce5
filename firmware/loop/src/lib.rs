//! The control loop of the firmware, shared with the host so that both run
//! the same generic code over the same input table and fold every output's
//! bits into FNV-1a checksums.
//!
//! What runs is the anti-slip unit (`antislip-wsp`), the code the simulator
//! runs, fed what the simulator fed it on paper scenario A: every control
//! period's input (wheel speed, vehicle speed, demand, resistance) and, on
//! estimation periods, the oracle's ideal sample (`inputs.rs`, recorded by
//! `tools/gen-inputs` through the simulator's own code path). One
//! *pipeline* is one unit configuration walking the table: 16 unit updates
//! of 1 ms per 16 ms estimation period, the first of which runs the
//! estimator inside. Each update is timed with a caller-supplied [`Clock`]
//! (SysTick on the target, a zero clock on the host).
//!
//! The table also holds the checksum of the simulator's own unit outputs
//! over the first [`inputs::SIMULATOR_PERIODS`] estimation periods: the f64
//! default pipeline must reproduce it ([`Summary::simulator_checksum`]), so
//! a match on the MCU proves that it computes exactly what the simulator
//! computed.
#![no_std]
#![forbid(unsafe_code)]

#[rustfmt::skip]
pub mod inputs;

/// The parts the loop runs, re-exported for the firmware's size report.
pub mod parts {
    pub use antislip_controller::Controller;
    pub use antislip_estimator::{BankRls, OnlineEstimator, RecursiveRls, Rls, Searcher};
    pub use antislip_wsp::AntiSlipUnit;
}

use core::hint::black_box;

use antislip_adhesion::{AdhesionCurve, Real};
use antislip_controller::{ActiveLimit, FallbackCause, RuleState};
use antislip_estimator::{
    BracketConfig, ClosedFormConfig, DeConfig, Rejection, Rls, RlsConfig, RlsVariant, Sample,
    SearcherConfig, UpdateStatus,
};
use antislip_wsp::{
    AntiSlipUnit, EstimationStep, MeasurementSide, Oracle, UnitConfig, UnitInput, UnitOutput,
};

/// The precisions the loop runs in: `f32` and `f64`.
pub trait Fp: antislip_wsp::Scalar {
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
    /// Folds a flag.
    pub fn flag(&mut self, b: bool) {
        self.word(u64::from(b));
    }
}

/// Folds every output of one unit period into `fnv`, in a fixed order:
/// the torque, the measured slip, the reference's target, value and rate,
/// F̂_a, the optimum and the exact peak, β̂, what the estimator did (and,
/// when it ran, its whole output: β̂, v̂_s*, μ̂*, health, RLS diagnostics,
/// search result), every controller diagnostic and the health flags. One flipped bit anywhere changes the checksum.
pub fn fold<T: Fp>(fnv: &mut Fnv, out: &UnitOutput<T>) {
    for x in [
        out.torque_n_m,
        out.slip_velocity_m_s,
        out.target_m_s,
        out.reference_m_s,
        out.reference_rate_m_s2,
        out.adhesion_force_n,
        out.optimum_m_s,
        out.peak.slip_velocity,
        out.peak.mu,
    ] {
        fnv.float(x);
    }
    for p in out.parameters {
        fnv.float(p);
    }
    match &out.estimation {
        EstimationStep::Skipped => fnv.word(0),
        EstimationStep::NoSample => fnv.word(1),
        EstimationStep::Updated { sample, .. } => {
            fnv.word(2);
            fnv.float(sample.slip_velocity);
            fnv.float(sample.mu);
        }
    }
    if let Some(e) = out.estimation.output() {
        for p in e.parameters {
            fnv.float(p);
        }
        fnv.float(e.optimal_slip);
        fnv.float(e.peak_mu);
        fnv.flag(e.health.insufficient_excitation);
        fnv.flag(e.health.covariance_at_bound);
        fnv.word(u64::from(e.health.rejected_samples));
        let r = &e.rls;
        fnv.word(match r.status {
            UpdateStatus::Accepted => 0,
            UpdateStatus::NoSample => 1,
            UpdateStatus::Rejected(why) => {
                2 + match why {
                    Rejection::NotFinite => 0,
                    Rejection::SlipOutOfRange => 1,
                    Rejection::MuOutOfRange => 2,
                    Rejection::PriorErrorTooLarge => 3,
                    Rejection::Numerical => 4,
                }
            }
        });
        fnv.float(r.prior_error);
        fnv.float(r.gain_norm);
        fnv.float(r.covariance_trace);
        fnv.flag(r.covariance_clipped);
        fnv.flag(r.projected);
        fnv.flag(r.change_detected);
        fnv.word(u64::from(r.accepted));
        fnv.word(u64::from(r.rejected));
        let s = &e.search;
        fnv.float(s.slip_velocity);
        fnv.float(s.mu);
        fnv.word(u64::from(s.evaluations));
        fnv.word(u64::from(s.iterations));
        fnv.flag(s.converged);
        fnv.float(s.spread);
    }
    let d = &out.controller;
    for x in [
        d.sliding_variable,
        d.reference,
        d.desired_rate,
        d.switching_term,
        d.disturbance_estimate,
        d.controller_torque,
        d.demand_torque,
        d.commanded_torque,
        d.release_time,
        d.wheel_deceleration,
    ] {
        fnv.float(x);
    }
    fnv.flag(d.reference_limited);
    fnv.flag(d.cut_out);
    fnv.word(match d.limit {
        ActiveLimit::None => 0,
        ActiveLimit::Demand => 1,
        ActiveLimit::Upper => 2,
        ActiveLimit::Lower => 3,
    });
    fnv.flag(d.fallback);
    fnv.word(match d.fallback_cause {
        None => 0,
        Some(FallbackCause::SlipVelocity) => 1,
        Some(FallbackCause::Reference) => 2,
        Some(FallbackCause::ReferenceRate) => 3,
        Some(FallbackCause::AdhesionForce) => 4,
        Some(FallbackCause::ResistanceForce) => 5,
        Some(FallbackCause::DemandTorque) => 6,
        Some(FallbackCause::VehicleSpeed) => 7,
        Some(FallbackCause::WheelSpeed) => 8,
        Some(FallbackCause::Overflow) => 9,
    });
    fnv.flag(d.failsafe);
    fnv.word(match d.rule_state {
        None => 0,
        Some(RuleState::Apply) => 1,
        Some(RuleState::Hold) => 2,
        Some(RuleState::Release) => 3,
    });
    let h = &out.health;
    fnv.flag(h.fallback);
    fnv.flag(h.failsafe);
    fnv.flag(h.cut_out);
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
    /// FNV-1a of every output's bits, in order ([`fold`]).
    pub checksum: u64,
    /// The checksum after the first [`inputs::SIMULATOR_PERIODS`]
    /// estimation periods, when the pipeline ran that many.
    pub simulator_checksum: Option<u64>,
    /// Estimation periods run.
    pub periods: usize,
    /// Searcher evaluations of μ, summed.
    pub evaluations: u64,
    /// One unit update that ran the estimator (the first of each period).
    pub estimation: Stat,
    /// One unit update that did not (the other 15 of each period).
    pub control: Stat,
    /// One whole 16 ms estimation period: its 16 unit updates (the table
    /// reads and the checksum folding between them are not counted).
    pub period: Stat,
    /// The last period's estimated optimal slip [m/s], as f64.
    pub last_optimum: f64,
}

/// The pipelines: unit configurations, by their estimator. "bank" is the
/// estimator's default RLS ([`RlsVariant::Bank`]), "paper RLS" the paper's
/// extended RLS of all four parameters ([`RlsVariant::Full`]). Every
/// pipeline is otherwise the default unit with the ideal measurement side
/// (the samples come from the table), as the simulator ran scenario A.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pipeline {
    /// The default unit: bank + the paper's DE (Table 2: 50 × 300). What
    /// the simulator runs on scenario A.
    BankDePaper,
    /// Bank + warm-started DE (`DeConfig::fast()`).
    BankDeWarm,
    /// Bank + closed-form peak.
    BankClosedForm,
    /// Paper RLS + the paper's DE.
    PaperDePaper,
    /// Paper RLS + warm-started DE.
    PaperDeWarm,
    /// Paper RLS + closed-form peak.
    PaperClosedForm,
    /// Paper RLS + golden-section search.
    PaperGolden,
    /// Paper RLS + Brent.
    PaperBrent,
}

impl Pipeline {
    /// Every pipeline, in report order.
    pub const ALL: [Pipeline; 8] = [
        Pipeline::BankDePaper,
        Pipeline::BankDeWarm,
        Pipeline::BankClosedForm,
        Pipeline::PaperDePaper,
        Pipeline::PaperDeWarm,
        Pipeline::PaperClosedForm,
        Pipeline::PaperGolden,
        Pipeline::PaperBrent,
    ];

    /// The report name (in `counts.json`).
    pub const fn name(self) -> &'static str {
        match self {
            Pipeline::BankDePaper => "bank + paper DE",
            Pipeline::BankDeWarm => "bank + warm DE",
            Pipeline::BankClosedForm => "bank + closed form",
            Pipeline::PaperDePaper => "paper RLS + paper DE",
            Pipeline::PaperDeWarm => "paper RLS + warm DE",
            Pipeline::PaperClosedForm => "paper RLS + closed form",
            Pipeline::PaperGolden => "paper RLS + golden section",
            Pipeline::PaperBrent => "paper RLS + Brent",
        }
    }

    /// The name without spaces (in the checksum lines).
    pub const fn slug(self) -> &'static str {
        match self {
            Pipeline::BankDePaper => "bank-de-paper",
            Pipeline::BankDeWarm => "bank-de-warm",
            Pipeline::BankClosedForm => "bank-closed-form",
            Pipeline::PaperDePaper => "paper-de-paper",
            Pipeline::PaperDeWarm => "paper-de-warm",
            Pipeline::PaperClosedForm => "paper-closed-form",
            Pipeline::PaperGolden => "paper-golden",
            Pipeline::PaperBrent => "paper-brent",
        }
    }

    /// Estimation periods this pipeline runs in precision `T`: the whole
    /// table (375 periods, 6 s), except in f64 the paper's DE (the first
    /// [`inputs::SIMULATOR_PERIODS`], 0.38 s: 92 M instructions a period)
    /// and the warm DE (the first 125, 2 s: the dry segment), to keep the
    /// emulated run short.
    pub fn periods<T: Fp>(self) -> usize {
        let all = inputs::SAMPLES.len();
        if T::NAME == "f32" {
            return all;
        }
        match self {
            Pipeline::BankDePaper | Pipeline::PaperDePaper => inputs::SIMULATOR_PERIODS.min(all),
            Pipeline::BankDeWarm | Pipeline::PaperDeWarm => 125.min(all),
            _ => all,
        }
    }

    /// The unit's configuration.
    pub fn config<T: Fp>(self) -> UnitConfig<T> {
        let mut config = UnitConfig::<T>::default();
        config.estimator.measurement.side = MeasurementSide::Ideal;
        config.estimator.rls = match self {
            Pipeline::BankDePaper | Pipeline::BankDeWarm | Pipeline::BankClosedForm => {
                RlsConfig::default()
            }
            _ => RlsConfig::of_variant(RlsVariant::Full),
        };
        config.estimator.searcher = match self {
            Pipeline::BankDePaper | Pipeline::PaperDePaper => {
                SearcherConfig::DifferentialEvolution(DeConfig::paper())
            }
            Pipeline::BankDeWarm | Pipeline::PaperDeWarm => {
                SearcherConfig::DifferentialEvolution(DeConfig::fast())
            }
            Pipeline::BankClosedForm | Pipeline::PaperClosedForm => {
                SearcherConfig::ClosedForm(ClosedFormConfig::default())
            }
            Pipeline::PaperGolden => SearcherConfig::GoldenSection(BracketConfig::default()),
            Pipeline::PaperBrent => SearcherConfig::Brent(BracketConfig::default()),
        };
        config
    }
}

/// The budget of one 16 ms estimation period on a 168 MHz Cortex-M4F
/// (an STM32F4-class MCU): 2 688 000 cycles.
pub const BUDGET_INSTRUCTIONS: u64 = 2_688_000;

/// The line the host and the firmware both print for one pipeline:
/// `checksum <precision> <slug> 0x… periods … evaluations … optimum …`.
pub struct ChecksumLine<'a> {
    precision: &'static str,
    slug: &'static str,
    summary: &'a Summary,
}

/// The checksum line of `pipeline`'s `summary` in precision `T`.
pub fn checksum_line<T: Fp>(pipeline: Pipeline, summary: &Summary) -> ChecksumLine<'_> {
    ChecksumLine {
        precision: T::NAME,
        slug: pipeline.slug(),
        summary,
    }
}

impl core::fmt::Display for ChecksumLine<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = self.summary;
        write!(
            f,
            "checksum {} {} 0x{:016x} periods {} evaluations {} optimum {:?}",
            self.precision, self.slug, s.checksum, s.periods, s.evaluations, s.last_optimum
        )
    }
}

/// The line that says whether the f64 default pipeline reproduced the
/// simulator's own outputs: `simulator f64 bank-de-paper periods 24 table
/// 0x… unit 0x… match` (or `MISMATCH`).
pub struct SimulatorLine(Option<u64>);

/// The simulator line of the f64 default pipeline's `summary`.
pub fn simulator_line(summary: &Summary) -> SimulatorLine {
    SimulatorLine(summary.simulator_checksum)
}

impl core::fmt::Display for SimulatorLine {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let unit = self.0.unwrap_or(0);
        write!(
            f,
            "simulator f64 {} periods {} table 0x{:016x} unit 0x{unit:016x} {}",
            Pipeline::BankDePaper.slug(),
            inputs::SIMULATOR_PERIODS,
            inputs::SIMULATOR_CHECKSUM,
            if self.0 == Some(inputs::SIMULATOR_CHECKSUM) {
                "match"
            } else {
                "MISMATCH"
            }
        )
    }
}

/// The line of the RLS bank's checksum: `checksum <precision> bank-update
/// 0x… periods …`.
pub struct BankLine {
    precision: &'static str,
    checksum: u64,
    periods: u64,
}

/// The bank line of [`bank_update`]'s result in precision `T`.
pub fn bank_line<T: Fp>(stat: &Stat, checksum: u64) -> BankLine {
    BankLine {
        precision: T::NAME,
        checksum,
        periods: stat.calls,
    }
}

impl core::fmt::Display for BankLine {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "checksum {} bank-update 0x{:016x} periods {}",
            self.precision, self.checksum, self.periods
        )
    }
}

/// The recorded oracle: the table's ideal sample on an estimation period.
struct Table<T>(Option<Sample<T>>);

impl<T: Copy> Oracle<T> for Table<T> {
    fn ideal_sample(&mut self) -> Option<Sample<T>> {
        self.0
    }
}

fn t<T: Fp>(x: f64) -> T {
    <T as Real>::from_f64(x)
}

/// Runs `pipeline` in precision `T` over the input table.
///
/// # Panics
/// If a pipeline's configuration fails validation (none does).
pub fn run<T: Fp>(pipeline: Pipeline, clock: &mut impl Clock) -> Summary {
    let periods = pipeline.periods::<T>();
    let mut unit = AntiSlipUnit::new(pipeline.config::<T>()).expect("unit config");
    assert_eq!(unit.estimation_every() as usize, inputs::EVERY);
    let mut fnv = Fnv::default();
    let mut sum = Summary {
        periods,
        ..Summary::default()
    };
    for (i, s) in inputs::SAMPLES[..periods].iter().enumerate() {
        let rows = &inputs::CONTROL[i * inputs::EVERY..(i + 1) * inputs::EVERY];
        let mut period_ticks = 0;
        for (j, row) in rows.iter().enumerate() {
            // Through `black_box`, so that the optimiser cannot fold the
            // table's f64 → T conversions into the unit (in f32 it turned a
            // comparison of the vehicle speed into a software f64 one inside
            // the timed update): the unit sees values as from its sensors.
            let input = black_box(UnitInput {
                wheel_speed_rad_s: t::<T>(row[0]),
                vehicle_speed_m_s: t::<T>(row[1]),
                vehicle_speed_bound_m_s: None,
                demand_torque_n_m: t::<T>(row[2]),
                applied_torque_n_m: None,
                resistance_force_n: t::<T>(row[3]),
            });
            let mut oracle = Table(black_box(
                (j == 0).then(|| Sample::new(t::<T>(s[0]), t::<T>(s[1]))),
            ));
            let t0 = clock.now();
            let out = unit.update_with(&input, &mut oracle);
            let t1 = clock.now();
            if out.estimation.is_estimation_period() {
                sum.estimation.add(t1 - t0);
                if let Some(e) = out.estimation.output() {
                    sum.evaluations += u64::from(e.search.evaluations);
                }
            } else {
                sum.control.add(t1 - t0);
            }
            period_ticks += t1 - t0;
            fold(&mut fnv, &out);
            sum.last_optimum = Real::to_f64(out.optimum_m_s);
        }
        sum.period.add(period_ticks);
        if i + 1 == inputs::SIMULATOR_PERIODS {
            sum.simulator_checksum = Some(fnv.0);
        }
    }
    sum.checksum = fnv.0;
    sum
}

/// One RLS bank update ([`RlsConfig::default`]) per estimation period over
/// the table's samples, each timed, its diagnostics and β folded into a
/// checksum: the bank's cost on its own.
///
/// # Panics
/// If the default RLS configuration fails validation (it does not).
pub fn bank_update<T: Fp>(clock: &mut impl Clock) -> (Stat, u64) {
    let mut rls = Rls::new(RlsConfig::<T>::default()).expect("rls config");
    let mut stat = Stat::default();
    let mut fnv = Fnv::default();
    for s in &inputs::SAMPLES {
        let sample = black_box(Sample::new(t::<T>(s[0]), t::<T>(s[1])));
        let t0 = clock.now();
        let d = rls.update(sample);
        let t1 = clock.now();
        stat.add(t1 - t0);
        fnv.flag(d.status.is_accepted());
        fnv.float(d.prior_error);
        fnv.float(d.gain_norm);
        fnv.float(d.covariance_trace);
        for p in rls.parameters() {
            fnv.float(p);
        }
    }
    (stat, fnv.0)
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
        acc += exp_call(black_box(-x));
        x += step;
    }
    let t1 = clock.now();
    x = t::<T>(0.0);
    for _ in 0..calls {
        acc += mu_call(&curve, black_box(x));
        x += step;
    }
    let t2 = clock.now();
    x = t::<T>(0.0);
    for _ in 0..calls {
        acc += T::libm_exp(black_box(-x));
        x += step;
    }
    let t3 = clock.now();
    black_box(acc);
    Kernels {
        calls,
        exp: t1 - t0,
        mu: t2 - t1,
        libm_exp: t3 - t2,
    }
}

/// The car row's axle count.
pub const CAR_AXLES: usize = 4;

/// The car row's car (`antislip-car`): four of the paper's wheelsets
/// (8000 kg, 240 kg·m², 0.5 m) on two bogies, 32 t, each axle's unit the
/// "paper RLS + closed form" pipeline with the wheel-side measurement (the
/// car unit has no oracle: its samples come from its own tacho and
/// command), the Kalman reference-speed estimator on the four tachos.
pub fn car_config<T: Fp>() -> antislip_car::CarConfig<T, CAR_AXLES> {
    let mut unit = Pipeline::PaperClosedForm.config::<T>();
    unit.estimator.measurement.side = MeasurementSide::Wheel;
    let mass = t::<T>(32_000.0);
    let mut car = antislip_car::CarConfig::<T, CAR_AXLES>::uniform(
        CAR_AXLES,
        mass,
        t(9.81),
        antislip_car::RunningResistance::osrd_commuter_share(mass),
        antislip_car::AxleNominal::default(),
        unit,
    );
    car.axles[2].bogie = 1;
    car.axles[3].bogie = 1;
    car.reference_speed = Some(antislip_reference_speed::ReferenceSpeedConfig {
        period_s: unit.controller.period,
        gravity_m_s2: car.gravity_m_s2,
        axle_count: CAR_AXLES,
        ..antislip_reference_speed::ReferenceSpeedConfig::default()
    });
    car
}

/// What the car row produced.
#[derive(Debug, Clone, Copy, Default)]
pub struct CarSummary {
    /// FNV-1a of every period's torque commands, speed estimate, bound and
    /// health, and every unit's output ([`fold`]).
    pub checksum: u64,
    /// Estimation periods run (16 car updates each).
    pub periods: usize,
    /// One car update.
    pub update: Stat,
    /// One whole 16 ms period: its 16 car updates.
    pub period: Stat,
    /// Unit periods whose estimator ran on a sample, over all axles.
    pub samples: u64,
    /// Axle periods whose command was below 90 % of its demand (anti-slip
    /// control acting).
    pub reduced: u64,
    /// The last period's speed estimate v̂ [m/s], as f64.
    pub last_speed_m_s: f64,
}

/// The accelerometer reading of control period `k` [m/s²]: the table's
/// vehicle speed differenced over the 1 ms period (0 on the first).
fn acceleration(k: usize) -> f64 {
    if k == 0 {
        0.0
    } else {
        (inputs::CONTROL[k][1] - inputs::CONTROL[k - 1][1]) / 1e-3
    }
}

/// Runs the four-axle car unit ([`car_config`]) in precision `T` over the
/// input table: every 1 ms the table's wheel speed ω on each axle i scaled
/// by (1 − 0.002·i) (so the axles differ), an accelerometer reading the
/// table's v̇ ([`acceleration`]; the Kalman estimator fuses it with the four
/// tachos), the table's demand torque on every axle, its resistance as the
/// curve resistance W. Open loop: the commands do not move the recorded
/// wheels, so this measures the cost and the bits, not the control.
///
/// # Panics
/// If the car's configuration fails validation (it does not).
pub fn run_car<T: Fp>(clock: &mut impl Clock) -> CarSummary {
    use antislip_car::{BrakeDemand, CarInput, CarUnit};
    let mut car = CarUnit::new(car_config::<T>()).expect("car config");
    let mut fnv = Fnv::default();
    let mut sum = CarSummary {
        periods: inputs::SAMPLES.len(),
        ..CarSummary::default()
    };
    for i in 0..sum.periods {
        let rows = &inputs::CONTROL[i * inputs::EVERY..(i + 1) * inputs::EVERY];
        let mut period_ticks = 0;
        for (j, row) in rows.iter().enumerate() {
            let k = i * inputs::EVERY + j;
            let input = black_box(CarInput::<T, CAR_AXLES> {
                time_s: t::<T>(k as f64 * 1e-3),
                wheel_speeds_rad_s: core::array::from_fn(|a| {
                    t::<T>(row[0] * (1.0 - 0.002 * a as f64))
                }),
                acceleration_m_s2: Some(t::<T>(acceleration(k))),
                demand: BrakeDemand::AxleTorque(t::<T>(row[2])),
                curve_resistance_n: t::<T>(row[3]),
                ..CarInput::default()
            });
            let t0 = clock.now();
            let out = car.update(&input);
            let t1 = clock.now();
            sum.update.add(t1 - t0);
            period_ticks += t1 - t0;
            for a in 0..CAR_AXLES {
                sum.samples += u64::from(out.units[a].estimation.sample().is_some());
                sum.reduced +=
                    u64::from(out.torque_commands_n_m[a] < t::<T>(0.9) * out.demand_torques_n_m[a]);
                fnv.float(out.torque_commands_n_m[a]);
                fnv.float(out.demand_torques_n_m[a]);
                fold(&mut fnv, &out.units[a]);
            }
            sum.last_speed_m_s = Real::to_f64(out.speed_m_s);
            fnv.float(out.speed_m_s);
            fnv.float(out.speed_bound_m_s.unwrap_or_else(T::nan));
            let h = out.health;
            for m in [
                h.tacho_faults,
                h.frozen_tachos,
                h.released,
                h.fallback,
                h.failsafe,
            ] {
                fnv.word(u64::from(m));
            }
            fnv.word(u64::from(h.cut_out) | u64::from(h.speed) << 8);
        }
        sum.period.add(period_ticks);
    }
    sum.checksum = fnv.0;
    sum
}

/// The car row's checksum line: `checksum <precision> car-4-paper-closed-form
/// 0x… periods … samples … reduced … speed …`.
pub struct CarLine {
    precision: &'static str,
    summary: CarSummary,
}

/// The car line of [`run_car`]'s result in precision `T`.
pub fn car_line<T: Fp>(summary: &CarSummary) -> CarLine {
    CarLine {
        precision: T::NAME,
        summary: *summary,
    }
}

impl core::fmt::Display for CarLine {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "checksum {} car-4-paper-closed-form 0x{:016x} periods {} samples {} reduced {} speed {:?}",
            self.precision,
            self.summary.checksum,
            self.summary.periods,
            self.summary.samples,
            self.summary.reduced,
            self.summary.last_speed_m_s
        )
    }
}

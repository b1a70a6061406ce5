//! The closed loop: the vehicle (RK4 at dt), sensors, the reference-speed
//! estimator and one anti-slip unit per axle (each running its estimator
//! every estimation period and its controller every control period), the
//! brake actuation (ideal, or valves and cylinders stepped every dt),
//! zero-order hold in between (model §7, §9, §10, §11).

use std::sync::OnceLock;

use antislip_adhesion::{AdhesionCurve, DoubleExponential, Peak};
use antislip_car::{
    CarHealth, CarInput, CarOutput, CarUnit, Sequential, UnitRunner, axles_flagged,
};
use antislip_controller::ActiveLimit;
use antislip_estimator::{MeasurementSide, UpdateStatus};
use antislip_reference_speed::{AxleFlags, Health};
use antislip_wsp::{EstimationStep, UnitConfig, UnitOutput};

use crate::actuation::Brakes;
use crate::cleaning::RailCleaning;
use crate::ideal::{IDEAL_GUARD_PERIODS, IdealBrake};
use crate::metrics::{
    Accumulator, Convergence, FitError, Metrics, SPEED_ERROR_BAND_M_S, WheelCondition,
};
use crate::oracle::{IdealNoise, OracleAnswers, SimOracle};
use crate::record::{
    ControllerSample, EstimatorSample, PlantSample, Recorder, SensorSample, SpeedSample,
    TrackSample, UnitPeriod, VehicleSample,
};
use crate::scenario::{AdhesionFeedforward, ReferenceSource, Scenario, whole_multiple};
use crate::sensors::{Measured, Sensors};
use crate::track::{Surface, SurfaceCursor, TrackCursor, dry_rail};
use crate::vehicle::{AxleContact, Grade, MAX_AXLES, Vehicle, VehicleInput, VehicleState};

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// The vehicle speed fell to the stop speed.
    Standstill,
    /// The time limit was reached.
    TimeLimit,
}

impl StopReason {
    /// Every reason.
    pub const ALL: [Self; 2] = [Self::Standstill, Self::TimeLimit];

    /// Its one spelling: in tables, JSON, Parquet and Python alike.
    pub const fn name(self) -> &'static str {
        match self {
            StopReason::Standstill => "standstill",
            StopReason::TimeLimit => "time-limit",
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunResult {
    /// Why the run ended.
    pub stop_reason: StopReason,
    /// The metrics of model §7.1 (and §10 for the speed estimate).
    pub metrics: Metrics,
    /// Gain-check and configuration warnings, for a user to read.
    pub warnings: Vec<String>,
    /// Simulated time at the end \[s\].
    pub final_time_s: f64,
    /// The metrics an outside brake control did not report the inputs of
    /// (their names in [`Metrics`], `axles[].x` for every axle's): 0 in
    /// `metrics`, and a warning says so. Empty for the in-process run.
    pub absent_metrics: Vec<String>,
}

/// Runs `scenario` to its end, giving every sample to `recorder`.
pub fn run(scenario: &Scenario, recorder: &mut impl Recorder) -> RunResult {
    run_with_progress(scenario, recorder, &mut |_| {})
}

/// As [`run`], calling `progress` with the fraction of the time limit done
/// (about 100 times a run).
pub fn run_with_progress(
    scenario: &Scenario,
    recorder: &mut impl Recorder,
    progress: &mut dyn FnMut(f64),
) -> RunResult {
    let mut plant = CarPlant::new(scenario);
    // Validated with the scenario: this cannot fail here. Boxed: a unit
    // per axle slot is ≈ 0.3 MB, more than a thread's stack should carry
    // beside the run.
    let mut car = Box::new(
        CarUnit::new(scenario.car)
            .unwrap_or_else(|e| unreachable!("validated car brake control: {e}")),
    );
    let max_steps = plant.fixed.max_steps;
    let mut last_progress = 0u64;
    loop {
        if plant.at_control_period() {
            let _period = plant
                .control_in_process(&mut car, recorder)
                .unwrap_or_else(|e| unreachable!("the run's own loop: {e}"));
            if plant.stopped().is_some() {
                break;
            }
            let percent = plant.steps() * 100 / max_steps.max(1);
            if percent > last_progress {
                last_progress = percent;
                progress(percent as f64 / 100.0);
            }
        }
        plant
            .step()
            .unwrap_or_else(|e| unreachable!("the run's own loop: {e}"));
    }
    progress(1.0);
    plant.finish()
}

/// One axle's share of the run.
struct Axle {
    cursor: SurfaceCursor,
    acc: Accumulator,
    convergence: Vec<Convergence>,
    fit_error: Vec<FitError>,
    segment: usize,
    /// What its wheels see (the surface and the cleaning gain) this period.
    contact: AxleContact,
    in_band_since: Option<f64>,
    rejected_total: u64,
    /// Its ideal-sample noise stream (the oracle's).
    noise: IdealNoise,
}

/// The simulated car without its brake control (issue 22's plant API):
/// the vehicle (RK4 at dt), the rail and its cleaning, the sensors with
/// their faults, the brake actuation, the log and the metrics. A brake
/// control closes the loop from outside, once per control period h:
///
/// ```text
/// while plant.stopped().is_none() {
///     let input = plant.sense();                        // what the car's WSP reads at t
///     let reply = my_controller(&input);                // torque commands (and reports)
///     plant.actuate(Reply::Outside(&reply), &mut rec)?; // the period's log and metrics
///     if plant.stopped().is_some() { break; }
///     for _ in 0..plant.steps_per_period() { plant.step()?; }
/// }
/// let result = plant.finish();
/// ```
///
/// [`run`] is that loop with the simulator's own [`CarUnit`] and its
/// oracles ([`CarPlant::control_in_process`]), so an outside run and the
/// in-process run go through the same code.
pub struct CarPlant<'a> {
    scenario: &'a Scenario,
    vehicle: Vehicle,
    state: VehicleState,
    /// v̇ of the last plant step [m/s²].
    acceleration: f64,
    sensors: Sensors,
    axles: Vec<Axle>,
    /// Between the units' commands and the axles' brake torques.
    brakes: Brakes,
    cleaning: RailCleaning,
    cursor: TrackCursor,
    ideal: IdealBrake,
    fixed: Fixed,
    /// What the vehicle runs on between control periods.
    input: VehicleInput,
    totals: CarTotals,
    /// Plant steps done (t = step·dt).
    step: u64,
    /// The control period sensed and not yet actuated.
    pending: Option<Pending>,
    /// The control period last actuated (its step), so that each period
    /// is actuated once before the plant steps on.
    actuated_step: Option<u64>,
    stopped: Option<StopReason>,
    /// Each axle's estimated curve β̂ from the latest reply that reported
    /// it (for the fit error).
    curves: [Option<DoubleExponential<f64>>; MAX_AXLES],
    /// What some reply did not report (the metrics it would feed are absent).
    unreported: Unreported,
    /// `recorder.start` was called.
    started: bool,
}

/// One control period between [`CarPlant::sense`] and [`CarPlant::actuate`].
#[derive(Debug, Clone, Copy)]
struct Pending {
    t: f64,
    measured: Measured,
    track: crate::track::TrackState,
    grade: Grade,
    peaks: [Peak<f64>; MAX_AXLES],
    input: CarInput<f64>,
}

/// Which reports some reply lacked over the run.
#[derive(Debug, Clone, Copy, Default)]
struct Unreported {
    speed: bool,
    reference: bool,
    fallback: bool,
    estimate: bool,
}

/// The brake control's answer to one [`CarPlant::sense`].
#[derive(Debug, Clone, Copy)]
pub enum Reply<'r> {
    /// The simulator's own car unit: everything for the log and every
    /// metric.
    Unit(&'r CarOutput<f64>),
    /// An outside controller: torque commands and what it reports.
    Outside(&'r OutsideReply),
}

/// What an outside brake control answers one control period: the
/// commands the actuation takes, and optionally what the metrics of the
/// controller's side need. A metric whose input some period did not report
/// is absent from the run ([`RunResult::absent_metrics`]), never made up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutsideReply {
    /// T_cmd,i \[N·m\]: each axle's brake torque command (finite, ≥ 0; the
    /// first `axles` are read).
    pub torque_commands_n_m: [f64; MAX_AXLES],
    /// T_demand,i \[N·m\]: what the demand asks of each axle (finite, ≥ 0):
    /// the pneumatic actuation's distributor pressure follows it.
    pub demand_torques_n_m: [f64; MAX_AXLES],
    /// v̂ \[m/s\]: the vehicle speed the controller used (feeds the
    /// speed-estimate metrics).
    pub speed_m_s: Option<f64>,
    /// v̄ \[m/s\]: its upper bound of v (logged only).
    pub speed_bound_m_s: Option<f64>,
    /// The car's health bits (logged only: the tacho faults).
    pub health: Option<CarHealth>,
    /// Per axle, what its unit reports.
    pub axles: [AxleReport; MAX_AXLES],
}

/// What an outside controller reports of one axle in one period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxleReport {
    /// v_s,ref \[m/s\]: the slip reference its law tracked (after the
    /// low-speed limit); feeds the errors to the reference.
    pub reference_m_s: Option<f64>,
    /// Its controller fell back to a safe torque this period; feeds
    /// `controller_fallbacks`.
    pub fallback: Option<bool>,
    /// Its adhesion estimate; feeds the estimate errors, the convergence,
    /// the fit error and the rejected samples.
    pub estimate: Option<EstimateReport>,
}

/// One axle's adhesion estimate as an outside controller reports it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimateReport {
    /// This period was an estimation period (the estimator's turn, with or
    /// without a sample): the estimate is scored in such periods only.
    pub estimation_period: bool,
    /// v̂_s* \[m/s\]: the estimated optimal slip velocity.
    pub optimum_m_s: f64,
    /// μ̂* \[–\]: the estimated peak adhesion.
    pub peak_mu: f64,
    /// β̂ = \[c1 \[–\], c2 \[–\], a \[s/m\], b \[s/m\]\]: the estimated
    /// double-exponential curve (eq. (4)).
    pub parameters: [f64; 4],
    /// The estimator's rejected samples so far, when its RLS ran this
    /// period (`None`: unchanged).
    pub rejected_samples: Option<u64>,
}

impl OutsideReply {
    /// Commands `torques` with demands `demands` \[N·m\] and nothing
    /// reported.
    pub fn commands(torques: [f64; MAX_AXLES], demands: [f64; MAX_AXLES]) -> Self {
        Self {
            torque_commands_n_m: torques,
            demand_torques_n_m: demands,
            speed_m_s: None,
            speed_bound_m_s: None,
            health: None,
            axles: [AxleReport::default(); MAX_AXLES],
        }
    }

    /// Everything antislip's car unit reports in `out`: an outside run fed
    /// this gives the in-process run's metrics bit for bit.
    pub fn from_car_output(out: &CarOutput<f64>) -> Self {
        let mut axles = [AxleReport::default(); MAX_AXLES];
        for (report, unit) in axles.iter_mut().zip(&out.units) {
            *report = AxleReport {
                reference_m_s: Some(unit.controller.reference),
                fallback: Some(unit.controller.fallback),
                estimate: Some(EstimateReport {
                    estimation_period: unit.estimation.is_estimation_period(),
                    optimum_m_s: unit.optimum_m_s,
                    peak_mu: unit.peak.mu,
                    parameters: unit.parameters,
                    rejected_samples: match &unit.estimation {
                        EstimationStep::Updated { output, .. } => {
                            Some(u64::from(output.rls.rejected))
                        }
                        _ => None,
                    },
                }),
            };
        }
        Self {
            torque_commands_n_m: out.torque_commands_n_m,
            demand_torques_n_m: out.demand_torques_n_m,
            speed_m_s: Some(out.speed_m_s),
            speed_bound_m_s: out.speed_bound_m_s,
            health: Some(out.health),
            axles,
        }
    }
}

/// A misuse of the [`CarPlant`] or a reply it cannot take.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantError {
    /// `actuate` without a `sense` of the period before it.
    NotSensed {
        /// The plant's time \[s\].
        time_s: f64,
    },
    /// `step` at a control period not yet sensed and actuated.
    NotActuated {
        /// The plant's time \[s\].
        time_s: f64,
    },
    /// The run has ended (`stopped` is `Some`).
    Stopped {
        /// Why.
        reason: StopReason,
    },
    /// A command or demand not finite or negative.
    BadCommand {
        /// `"torque_commands_n_m"` or `"demand_torques_n_m"`.
        what: &'static str,
        /// The axle (0 = the leading one).
        axle: usize,
        /// The value \[N·m\].
        value: f64,
    },
    /// The scenario needs the plant's truth in the brake control (an
    /// oracle), which an outside controller does not have.
    Oracle {
        /// The scenario key that asks for it.
        key: &'static str,
        /// Its value.
        value: &'static str,
    },
}

impl std::fmt::Display for PlantError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NotSensed { time_s } => write!(
                f,
                "actuate at t = {time_s} s without a sense of that control period"
            ),
            Self::NotActuated { time_s } => write!(
                f,
                "step at t = {time_s} s: the control period there was not sensed and actuated"
            ),
            Self::Stopped { reason } => write!(f, "the run has ended ({reason})"),
            Self::BadCommand { what, axle, value } => write!(
                f,
                "{what}[{axle}] = {value} N·m: a brake torque must be finite and >= 0"
            ),
            Self::Oracle { key, value } => write!(
                f,
                "{key} = \"{value}\" gives the brake control the plant's truth (an oracle): \
                 an outside controller cannot have it; use the default"
            ),
        }
    }
}

impl std::error::Error for PlantError {}

/// The environment variable that sets how many threads run one car's
/// units at once, the calling thread included: 1 runs them one after the
/// other. Unset (or not a positive integer): the machine's cores. Read
/// once, when the first car runs.
pub const UNIT_THREADS_VAR: &str = "ANTISLIP_UNIT_THREADS";

/// The threads that run a car's units beside the calling thread on its
/// estimation periods ([`UNIT_THREADS_VAR`] − 1, by default one fewer than
/// the machine's cores), with the process that built them; `None` for one
/// thread. A caller that is itself a rayon pool's thread (a sweep's, a
/// suite's) runs its units one after the other: that pool already fills
/// the cores with runs. In a process forked after the pool was built (its
/// threads did not survive the fork) the units run one after the other.
fn unit_pool() -> Option<&'static rayon::ThreadPool> {
    static POOL: OnceLock<Option<(rayon::ThreadPool, u32)>> = OnceLock::new();
    let (pool, pid) = POOL
        .get_or_init(|| {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let threads = std::env::var(UNIT_THREADS_VAR)
                .ok()
                .and_then(|v| v.trim().parse::<usize>().ok())
                .filter(|&n| n > 0)
                .unwrap_or(cores);
            if threads < 2 {
                return None;
            }
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads - 1)
                .thread_name(|i| format!("antislip-units-{i}"))
                .build()
                .ok()?;
            Some((pool, std::process::id()))
        })
        .as_ref()?;
    (*pid == std::process::id()).then_some(pool)
}

/// The simulator's [`UnitRunner`]: on the periods whose estimators run
/// (the optimum search is most of a run's time), a car's units at once on
/// [`unit_pool`]'s threads and this one, one chunk of units per thread;
/// otherwise, and inside a rayon pool, one after the other. Each unit has
/// its own input and oracle, so the bits are the same either way.
struct UnitPool;

impl UnitRunner for UnitPool {
    fn for_each<A: Send, B: Send>(
        &self,
        a: &mut [A],
        b: &mut [B],
        heavy: bool,
        step: &(dyn Fn(usize, &mut A, &mut B) + Sync),
    ) {
        let pool = match (heavy, rayon::current_thread_index()) {
            (true, None) => unit_pool(),
            _ => None,
        };
        let n = a.len();
        let threads = pool.map_or(1, |p| p.current_num_threads() + 1).min(n);
        let Some(pool) = pool.filter(|_| threads > 1) else {
            return Sequential.for_each(a, b, heavy, step);
        };
        let per_chunk = n.div_ceil(threads);
        let chunk = move |k: usize, a: &mut [A], b: &mut [B]| {
            for (j, (a, b)) in a.iter_mut().zip(b).enumerate() {
                step(k * per_chunk + j, a, b);
            }
        };
        pool.in_place_scope(|scope| {
            let mut chunks = a
                .chunks_mut(per_chunk)
                .zip(b.chunks_mut(per_chunk))
                .enumerate();
            let first = chunks.next();
            for (k, (a, b)) in chunks {
                scope.spawn(move |_| chunk(k, a, b));
            }
            if let Some((k, (a, b))) = first {
                chunk(k, a, b);
            }
        });
    }
}

/// What stays the same over a run.
struct Fixed {
    /// dt [s]: the plant's step.
    dt: f64,
    /// h [s]: the control period.
    h: f64,
    steps_per_control: u64,
    max_steps: u64,
    /// [m/s]: the run ends at or below this speed.
    stop_speed: f64,
    /// The number of axles.
    n: usize,
    /// The car's length [m] and weight M·g [N].
    length: f64,
    weight: f64,
    /// [m/s]: the units' cut-out speed (for the lock-above-cut-out metric).
    cut_out_speed: f64,
    /// Each axle's distance behind the leading one [m].
    offsets: Vec<f64>,
    /// Where the gradient acts: the car's middle, between its end axles [m].
    middle: f64,
    cleaning_on: bool,
    dry: Surface,
}

impl Fixed {
    fn new(scenario: &Scenario, vehicle: &Vehicle) -> Self {
        let raw = &scenario.settings;
        let dt = raw.simulation.dt_s;
        let h = raw.controller.period;
        let offsets: Vec<f64> = vehicle.params.axles.iter().map(|a| a.offset_m).collect();
        Self {
            dt,
            h,
            steps_per_control: whole_multiple(h, dt).unwrap_or(1),
            max_steps: (raw.simulation.duration_s / dt).round() as u64,
            stop_speed: raw.simulation.stop_speed_m_s,
            n: vehicle.axles(),
            length: vehicle.params.length_m,
            weight: vehicle.weight(),
            cut_out_speed: raw.controller.low_speed.cut_out_speed,
            middle: offsets.last().copied().unwrap_or(0.0) / 2.0,
            offsets,
            cleaning_on: raw.cleaning.is_on(),
            dry: dry_rail(),
        }
    }
}

/// The car's totals over the run beside the axles' accumulators.
#[derive(Debug, Default)]
struct CarTotals {
    /// Control periods with some wheel locked, and of those above the
    /// cut-out speed.
    lock: u64,
    lock_above_cut_out: u64,
    /// The speed estimate's error: periods, Σe², max |e|, periods off by
    /// more than 1 km/h.
    speed_error: (u64, f64, f64, u64),
}

impl<'a> CarPlant<'a> {
    /// The car of `scenario` at its initial state, t = 0, before the first
    /// control period.
    pub fn new(scenario: &'a Scenario) -> Self {
        let raw = &scenario.settings;
        let vehicle = scenario.vehicle.clone();
        let init = raw.initial;
        let n = vehicle.axles();
        let mut state = VehicleState {
            position: init.position_m,
            speed: init.speed_m_s,
            ..VehicleState::default()
        };
        for i in 0..n {
            state.wheel_speeds[i] = (init.speed_m_s - init.slip_m_s) / vehicle.radius(i);
        }
        let dt = raw.simulation.dt_s;
        let mut sensors = Sensors::new(raw.sensors, n, vehicle.params.gravity_m_s2, dt, raw.seed);
        sensors.observe(0.0, dt, &state, 0.0, Grade::LEVEL.sin);
        let noise = (raw.sensors.ideal_slip_noise_m_s, raw.sensors.ideal_mu_noise);
        let fixed = Fixed::new(scenario, &vehicle);
        let axles = (0..n)
            .map(|i| {
                let mut cursor = SurfaceCursor::default();
                let (segment, surface) =
                    scenario
                        .track
                        .surface_at(&mut cursor, 0.0, state.position - fixed.offsets[i]);
                Axle {
                    cursor,
                    acc: Accumulator::default(),
                    convergence: Vec::new(),
                    fit_error: Vec::new(),
                    segment,
                    contact: AxleContact::plain(surface),
                    in_band_since: None,
                    rejected_total: 0,
                    noise: IdealNoise::new(raw.seed, i, noise),
                }
            })
            .collect();
        let brakes = Brakes::new(&scenario.actuation, raw.actuator, &vehicle)
            .unwrap_or_else(|e| unreachable!("validated actuation: {e}"));
        let input = VehicleInput {
            brake_torques: [0.0; MAX_AXLES],
            axles: [AxleContact::plain(fixed.dry); MAX_AXLES],
            curve_resistance: 0.0,
            grade: Grade::LEVEL,
            deceleration: 0.0,
        };
        Self {
            scenario,
            state,
            acceleration: 0.0,
            sensors,
            axles,
            brakes,
            cleaning: RailCleaning::new(raw.cleaning, init.position_m - 1000.0),
            cursor: scenario.track.cursor(),
            ideal: IdealBrake::new(scenario),
            vehicle,
            fixed,
            input,
            totals: CarTotals::default(),
            step: 0,
            pending: None,
            actuated_step: None,
            stopped: None,
            curves: [None; MAX_AXLES],
            unreported: Unreported::default(),
            started: false,
        }
    }

    /// As [`new`](Self::new), for a brake control outside the simulator:
    /// refused when the scenario gives the brake control the plant's truth
    /// (`reference.source = "true-optimum"`, `reference.adhesion_feedforward
    /// = "true-curve"`, `estimator.measurement.side = "ideal"`), which
    /// only the in-process run can.
    ///
    /// # Errors
    /// [`PlantError::Oracle`] naming the key.
    pub fn outside(scenario: &'a Scenario) -> Result<Self, PlantError> {
        let raw = &scenario.settings;
        if raw.reference.source == ReferenceSource::TrueOptimum {
            return Err(PlantError::Oracle {
                key: "reference.source",
                value: "true-optimum",
            });
        }
        if raw.reference.adhesion_feedforward == AdhesionFeedforward::TrueCurve {
            return Err(PlantError::Oracle {
                key: "reference.adhesion_feedforward",
                value: "true-curve",
            });
        }
        let n = scenario.vehicle.axles();
        if scenario.car.units[..n]
            .iter()
            .any(|u| u.estimator.measurement.side == MeasurementSide::Ideal)
        {
            return Err(PlantError::Oracle {
                key: "estimator.measurement.side",
                value: "ideal",
            });
        }
        Ok(Self::new(scenario))
    }

    /// The scenario this car runs.
    pub fn scenario(&self) -> &'a Scenario {
        self.scenario
    }

    /// The number of axles.
    pub fn axles(&self) -> usize {
        self.fixed.n
    }

    /// dt \[s\]: the plant's step.
    pub fn dt_s(&self) -> f64 {
        self.fixed.dt
    }

    /// h \[s\]: the control period.
    pub fn period_s(&self) -> f64 {
        self.fixed.h
    }

    /// h/dt: plant steps per control period.
    pub fn steps_per_period(&self) -> u64 {
        self.fixed.steps_per_control
    }

    /// t \[s\]: the plant's time now (steps·dt).
    pub fn time_s(&self) -> f64 {
        self.step as f64 * self.fixed.dt
    }

    /// Plant steps done so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Whether a control period starts now (every
    /// [`steps_per_period`](Self::steps_per_period) steps, t = 0 included).
    pub fn at_control_period(&self) -> bool {
        self.step.is_multiple_of(self.fixed.steps_per_control)
    }

    /// The true vehicle state now (speed \[m/s\], position \[m\], wheel
    /// speeds \[rad/s\]): the truth for plotting, never the brake control's.
    pub fn truth(&self) -> &VehicleState {
        &self.state
    }

    /// True slip velocity v − r_i·ω_i of axle `i` now \[m/s\].
    pub fn true_slip_m_s(&self, i: usize) -> f64 {
        self.state.slip_velocity(i, self.vehicle.radius(i))
    }

    /// Brake torque on axle `i` now \[N·m\] (after the actuation).
    pub fn applied_torque_n_m(&self, i: usize) -> f64 {
        self.brakes.applied(i)
    }

    /// Cylinder gauge pressure of axle `i` \[Pa\] (0 with ideal actuation).
    pub fn cylinder_pressure_pa(&self, i: usize) -> f64 {
        self.brakes.valve_sample(i).0
    }

    /// `Some(reason)` once the run has ended (standstill or the time
    /// limit), after the control period that ended it was actuated.
    pub fn stopped(&self) -> Option<StopReason> {
        self.stopped
    }

    fn begin(&mut self, recorder: &mut impl Recorder) {
        if !self.started {
            self.started = true;
            recorder.start(self.fixed.n);
        }
    }

    /// At a control period's start: what the car's WSP electronics reads
    /// now (the tachos with their faults and noise, the accelerometer, the
    /// ground speed, the demand, W, the measured brake torques). Reads the
    /// sensors once per period: a second call before
    /// [`actuate`](Self::actuate) gives the same reading. Called between
    /// periods it reads at the plant's time all the same (the in-process
    /// run calls it at the period's start only).
    pub fn sense(&mut self) -> CarInput<f64> {
        if let Some(p) = &self.pending {
            return p.input;
        }
        let t = self.time_s();
        let f = &self.fixed;
        let (length, weight, middle, n) = (f.length, f.weight, f.middle, f.n);
        let track =
            self.scenario
                .track
                .state(&mut self.cursor, t, self.state.position, length, weight);
        let grade =
            Grade::from_rise_over_run(self.scenario.track.grade_at(self.state.position - middle));
        for i in 0..n {
            let error = self.vehicle.params.axles[i].radius_error;
            let error = self.scenario.faults.radius_error(i, t, error);
            self.vehicle.set_radius_error(i, error);
        }
        let measured = self.sensors.read(t, &self.scenario.faults);
        let peaks = self.update_contacts(t);
        let mut input = CarInput::<f64> {
            time_s: t,
            wheel_speeds_rad_s: measured.wheel_speeds,
            acceleration_m_s2: measured.acceleration,
            ground_speed_m_s: measured.ground_speed,
            gradient: None,
            vehicle_speed_m_s: Some(measured.speed),
            demand: self.scenario.brake_demand(t),
            curve_resistance_n: track.curve_resistance,
            applied_torques_n_m: [None; MAX_AXLES],
        };
        for i in 0..n {
            input.applied_torques_n_m[i] = self.brakes.measured_torque(i);
        }
        self.pending = Some(Pending {
            t,
            measured,
            track,
            grade,
            peaks,
            input,
        });
        input
    }

    /// What [`run`] does each control period: [`sense`](Self::sense), the
    /// simulator's own car unit `car` with its oracles (the plant's truth
    /// where the scenario gives it), then [`actuate`](Self::actuate) with
    /// its whole output. Returns that output.
    ///
    /// # Errors
    /// As [`actuate`](Self::actuate) (after the end of the run).
    pub fn control_in_process(
        &mut self,
        car: &mut CarUnit<f64>,
        recorder: &mut impl Recorder,
    ) -> Result<CarOutput<f64>, PlantError> {
        if let Some(reason) = self.stopped {
            return Err(PlantError::Stopped { reason });
        }
        self.begin(recorder);
        let car_input = self.sense();
        let Some(p) = self.pending else {
            unreachable!("sense leaves the period pending")
        };
        let raw = &self.scenario.settings;
        let n = self.fixed.n;
        // Each unit's oracle (the true curve it reads at the speed
        // the unit is given).
        let true_optimum_on = raw.reference.source == ReferenceSource::TrueOptimum;
        let true_curve_on = raw.reference.adhesion_feedforward == AdhesionFeedforward::TrueCurve;
        let (sensors, vehicle) = (&self.sensors, &self.vehicle);
        let mut oracles: Vec<SimOracle<'_>> = self.axles[..n]
            .iter_mut()
            .enumerate()
            .map(|(i, axle)| SimOracle {
                sensors,
                contact: &axle.contact,
                axle: i,
                radius: vehicle.radius(i),
                noise: &mut axle.noise,
                true_optimum: true_optimum_on.then_some(p.peaks[i].slip_velocity),
                true_curve: true_curve_on,
                answers: OracleAnswers::default(),
            })
            .collect();
        let out = car.update_with(&car_input, &mut oracles, &UnitPool);
        let answers: Vec<OracleAnswers> = oracles.iter().map(|o| o.answers).collect();
        drop(oracles);
        self.record_speed(p.t, &out, &p.measured, recorder);
        for (i, answers) in answers.iter().enumerate() {
            recorder.unit(
                p.t,
                i,
                &UnitPeriod {
                    input: out.unit_inputs[i],
                    oracle: *answers,
                    output: out.units[i],
                },
            );
        }
        self.actuate(Reply::Unit(&out), recorder)?;
        Ok(out)
    }

    /// The brake control's answer to the last [`sense`](Self::sense): the
    /// actuation takes the commands (held until the next period), the log
    /// and the metrics record the period, and the run ends here at
    /// standstill or at the time limit ([`stopped`](Self::stopped)).
    ///
    /// # Errors
    /// [`PlantError::NotSensed`] without a `sense` before it,
    /// [`PlantError::Stopped`] after the end, [`PlantError::BadCommand`]
    /// for a torque not finite or negative (nothing is changed then).
    pub fn actuate(
        &mut self,
        reply: Reply<'_>,
        recorder: &mut impl Recorder,
    ) -> Result<(), PlantError> {
        if let Some(reason) = self.stopped {
            return Err(PlantError::Stopped { reason });
        }
        let Some(p) = self.pending else {
            return Err(PlantError::NotSensed {
                time_s: self.time_s(),
            });
        };
        let (report, unit) = match reply {
            Reply::Unit(out) => (OutsideReply::from_car_output(out), Some(out)),
            Reply::Outside(r) => (*r, None),
        };
        let n = self.fixed.n;
        for (what, values) in [
            ("torque_commands_n_m", &report.torque_commands_n_m),
            ("demand_torques_n_m", &report.demand_torques_n_m),
        ] {
            if let Some((axle, &value)) = values[..n]
                .iter()
                .enumerate()
                .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
            {
                return Err(PlantError::BadCommand { what, axle, value });
            }
        }
        self.begin(recorder);
        self.pending = None;
        self.actuated_step = Some(self.step);
        self.control_period(&p, &report, unit, recorder);
        let f = &self.fixed;
        if self.state.speed <= f.stop_speed {
            self.stopped = Some(StopReason::Standstill);
        } else if self.step >= f.max_steps {
            self.stopped = Some(StopReason::TimeLimit);
        }
        Ok(())
    }

    /// One plant step dt: the actuation (valves and cylinders every dt),
    /// the vehicle's RK4 step, the sensors' sampling.
    ///
    /// # Errors
    /// [`PlantError::Stopped`] after the end; [`PlantError::NotActuated`]
    /// at a control period not yet actuated.
    pub fn step(&mut self) -> Result<(), PlantError> {
        if let Some(reason) = self.stopped {
            return Err(PlantError::Stopped { reason });
        }
        if self.at_control_period() && self.actuated_step != Some(self.step) {
            return Err(PlantError::NotActuated {
                time_s: self.time_s(),
            });
        }
        let f = &self.fixed;
        let (dt, n) = (f.dt, f.n);
        self.brakes.step(dt, &mut self.input.brake_torques[..n]);
        let before = self.state.speed;
        self.state = self.vehicle.step(&self.state, &self.input, dt);
        self.acceleration = (self.state.speed - before) / dt;
        // The load transfer of the next step uses this step's v̇ (model §9).
        self.input.deceleration = -self.acceleration;
        self.step += 1;
        self.sensors.observe(
            self.step as f64 * dt,
            dt,
            &self.state,
            self.acceleration,
            self.input.grade.sin,
        );
        Ok(())
    }

    /// The actuation's commands, then the plant's side of the period `p`
    /// for the log and the metrics (model §7.1).
    fn control_period(
        &mut self,
        p: &Pending,
        reply: &OutsideReply,
        unit: Option<&CarOutput<f64>>,
        recorder: &mut impl Recorder,
    ) {
        let t = p.t;
        let n = self.fixed.n;
        self.brakes.control(
            t,
            &reply.torque_commands_n_m[..n],
            &reply.demand_torques_n_m[..n],
            &self.scenario.faults,
        );
        // The plant's side of this period: what the axles run on, and the
        // forces now (with the lock and standstill rules) for the log and
        // the metrics.
        for i in 0..n {
            self.input.axles[i] = self.axles[i].contact;
        }
        self.input.curve_resistance = p.track.curve_resistance;
        self.input.grade = p.grade;
        let forces = self.vehicle.forces(&self.state, &self.input);
        let (adhesion_total, any_locked) = self.plant_side(p, reply, unit, &forces, recorder);
        let totals = &mut self.totals;
        totals.lock += u64::from(any_locked.0);
        totals.lock_above_cut_out += u64::from(any_locked.1);
        let speed = reply.speed_m_s;
        let error = speed.map(|v| v - self.state.speed);
        if let Some(error) = error {
            let e = &mut totals.speed_error;
            e.0 += 1;
            e.1 += error * error;
            e.2 = e.2.max(error.abs());
            e.3 += u64::from(error.abs() > SPEED_ERROR_BAND_M_S);
        } else {
            self.unreported.speed = true;
        }
        let (weight, middle) = (self.fixed.weight, self.fixed.middle);
        let track = &p.track;
        recorder.vehicle(
            t,
            &VehicleSample {
                position_m: self.state.position,
                speed_m_s: self.state.speed,
                acceleration_m_s2: self.acceleration,
                grade: self.scenario.track.grade_at(self.state.position - middle),
                adhesion_force_n: adhesion_total,
                running_resistance_n: self.vehicle.resistance.force(self.state.speed),
                curve_resistance_n: if self.state.speed > 0.0 {
                    track.curve_resistance
                } else {
                    0.0
                },
                gravity_force_n: weight * p.grade.sin,
                // Not reported by an outside controller: 0 in the log.
                speed_estimate_m_s: speed.unwrap_or(0.0),
                speed_error_m_s: error.unwrap_or(0.0),
            },
        );
        let lead = &self.axles[0];
        recorder.track(
            t,
            &TrackSample {
                segment: lead.segment as u32,
                transition_weight: lead.contact.surface.weight,
                curve_radius_m: track.curve_radius.unwrap_or(0.0),
                curve_resistance_n: track.curve_resistance,
            },
        );
        self.ideal
            .advance(self.scenario, self.fixed.h, self.fixed.stop_speed);
    }

    /// The rail each axle's wheels see at `t` [s] (the surface, lifted
    /// where the axles ahead cleaned it), closing a segment an axle left;
    /// each rail's true peak, the truth of the metrics and the estimator's
    /// score, which the oracle measures.
    fn update_contacts(&mut self, t: f64) -> [Peak<f64>; MAX_AXLES] {
        let f = &self.fixed;
        let (n, cleaning_on, dry) = (f.n, f.cleaning_on, f.dry);
        let mut peaks = [Peak::<f64>::default(); MAX_AXLES];
        for (i, peak) in peaks.iter_mut().enumerate().take(n) {
            let x = self.state.position - self.fixed.offsets[i];
            let (segment, surface) = {
                let axle = &mut self.axles[i];
                self.scenario.track.surface_at(&mut axle.cursor, t, x)
            };
            if segment != self.axles[i].segment {
                self.close_segment(i, t, segment);
            }
            let gain = if cleaning_on {
                self.cleaning.gain_for(i, x)
            } else {
                1.0
            };
            let contact = AxleContact {
                surface,
                gain,
                cap: cleaning_on.then_some(dry),
            };
            self.axles[i].contact = contact;
            *peak = contact.peak(self.state.speed);
        }
        peaks
    }

    /// Logs the car's reference speed of this period (nothing without an
    /// estimator).
    fn record_speed(
        &self,
        t: f64,
        car: &CarOutput<f64>,
        measured: &Measured,
        recorder: &mut impl Recorder,
    ) {
        let Some(out) = &car.reference_speed else {
            return;
        };
        let mask = |flag: AxleFlags| axles_flagged(out, flag, self.vehicle.axles());
        recorder.speed(
            t,
            &SpeedSample {
                speed_m_s: out.speed_m_s,
                variance_m2_s2: out.variance_m2_s2,
                bias_m_s2: out.bias_m_s2,
                axles_used: out.axles_used,
                axles_sliding: mask(AxleFlags::SLIDING),
                tacho_faults: mask(AxleFlags::FAILED),
                ground_speed_used: out.ground_speed_used,
                health: out.health.bits(),
                dead_reckoning: out.health.contains(Health::DEAD_RECKONING),
                accelerometer_m_s2: measured.acceleration.unwrap_or(0.0),
                ground_speed_m_s: measured.ground_speed.unwrap_or(0.0),
            },
        );
    }

    /// The plant's side axle by axle: the estimate's score, the metrics,
    /// the rail cleaning and the log. Returns the car's adhesion force \[N\]
    /// and whether any wheel is locked (above the cut-out).
    fn plant_side(
        &mut self,
        p: &Pending,
        reply: &OutsideReply,
        unit: Option<&CarOutput<f64>>,
        forces: &crate::vehicle::VehicleForces,
        recorder: &mut impl Recorder,
    ) -> (f64, (bool, bool)) {
        let t = p.t;
        let f = &self.fixed;
        let (n, h, stop_speed, cut_out_speed, cleaning_on) =
            (f.n, f.h, f.stop_speed, f.cut_out_speed, f.cleaning_on);
        let mut adhesion_total = 0.0;
        let mut any_locked = (false, false);
        for i in 0..n {
            let (report, true_peak) = (reply.axles[i], p.peaks[i]);
            let unit_out = unit.map(|u| &u.units[i]);
            match report.estimate {
                Some(estimate) => {
                    if let Ok(curve) = DoubleExponential::from_array(estimate.parameters) {
                        self.curves[i] = Some(curve);
                    }
                    if estimate.estimation_period {
                        self.record_estimate(i, t, &estimate, unit_out, true_peak, recorder);
                    }
                }
                None => self.unreported.estimate = true,
            }

            let x = self.state.position - self.fixed.offsets[i];
            let (segment, contact) = (self.axles[i].segment, self.axles[i].contact);
            let (surface, gain) = (contact.surface, contact.gain);
            let radius = self.vehicle.radius(i);
            let slip = self.state.slip_velocity(i, radius);
            let a = forces.axles[i];
            let (normal, mu, adhesion) = (a.normal_load, a.mu, a.adhesion);
            adhesion_total += adhesion;
            if cleaning_on {
                self.cleaning.deposit(x, i, (adhesion * slip).abs() * h);
            }
            let wheel = self.state.wheel_speeds[i];
            let locked = self.state.speed > stop_speed && wheel * radius < 0.05 * self.state.speed;
            let above_cut_out = self.state.speed > cut_out_speed;
            let braking = t >= self.scenario.settings.demand.start_s();
            any_locked.0 |= locked;
            any_locked.1 |= locked && above_cut_out;
            let applied = self.brakes.applied(i);
            let (cylinder_pressure, valve, valve_lockout) = self.brakes.valve_sample(i);
            // The reference the law tracked (after its low-speed limit);
            // unreported, the slip itself (the metrics are absent then).
            let reference = report.reference_m_s.unwrap_or_else(|| {
                self.unreported.reference = true;
                slip
            });
            let fallback = report.fallback.unwrap_or_else(|| {
                self.unreported.fallback = true;
                false
            });
            self.axles[i].acc.control(
                t,
                h,
                slip,
                true_peak.slip_velocity,
                reference,
                applied,
                mu,
                true_peak.mu,
                WheelCondition {
                    locked,
                    above_cut_out,
                    braking,
                },
                fallback,
            );
            recorder.plant(
                t,
                i,
                &PlantSample {
                    position_m: x,
                    speed_m_s: self.state.speed,
                    wheel_speed_rad_s: wheel,
                    slip_m_s: slip,
                    slip_ratio: if self.state.speed > 0.0 {
                        slip / self.state.speed
                    } else {
                        0.0
                    },
                    mu,
                    adhesion_force_n: adhesion,
                    normal_load_n: normal,
                    surface_segment: segment as u32,
                    transition_weight: surface.weight,
                    cleaning_gain: gain,
                    applied_torque_n_m: applied,
                    true_optimal_slip_m_s: true_peak.slip_velocity,
                    true_peak_mu: true_peak.mu,
                    wheel_locked: locked,
                    cylinder_pressure_pa: cylinder_pressure,
                },
            );
            let tacho_faults = reply.health.map_or(0, |h| h.tacho_faults);
            // An outside controller's measured slip: v̂ − r̂·ω̃ when it
            // reported v̂ (0 otherwise).
            let measured_slip = match (unit_out, reply.speed_m_s) {
                (Some(out), _) => out.slip_velocity_m_s,
                (None, Some(v)) => {
                    v - self.scenario.car.axles[i].radius_m * p.measured.wheel_speeds[i]
                }
                (None, None) => 0.0,
            };
            recorder.sensors(
                t,
                i,
                &SensorSample {
                    speed_m_s: reply.speed_m_s.unwrap_or(0.0),
                    wheel_speed_rad_s: p.measured.wheel_speeds[i],
                    slip_m_s: measured_slip,
                    tacho_failed: tacho_faults & (1 << i) != 0,
                    follows_axle: unit
                        .map_or(0, |car| car.follows[i].map_or(0, |k| u32::from(k) + 1)),
                },
            );
            let sample = match unit_out {
                Some(out) => controller_sample(out),
                None => ControllerSample {
                    reference_m_s: report.reference_m_s.unwrap_or(0.0),
                    demand_torque_n_m: reply.demand_torques_n_m[i],
                    command_torque_n_m: reply.torque_commands_n_m[i],
                    fallback,
                    ..ControllerSample::default()
                },
            };
            recorder.controller(
                t,
                i,
                &ControllerSample {
                    valve,
                    valve_lockout,
                    ..sample
                },
            );
        }
        (adhesion_total, any_locked)
    }

    /// The metrics at the end of the run: the results of every control
    /// period actuated, at the time of the last.
    pub fn finish(mut self) -> RunResult {
        let t = self.actuated_step.map_or(0.0, |k| k as f64 * self.fixed.dt);
        let stop_reason = self.stopped.unwrap_or(StopReason::TimeLimit);
        let (n, h, stop_speed) = (self.fixed.n, self.fixed.h, self.fixed.stop_speed);
        let raw = &self.scenario.settings;
        let totals = std::mem::take(&mut self.totals);
        let (car_lock, car_lock_above_cut_out, speed_error) =
            (totals.lock, totals.lock_above_cut_out, totals.speed_error);
        for i in 0..n {
            let contact = self.axles[i].contact;
            let segment = self.axles[i].segment;
            let fit = self
                .estimated_curve(i)
                .map(|curve| self.fit_error(segment, &curve, &contact));
            let axle = &mut self.axles[i];
            axle.fit_error.extend(fit);
            close_convergence(&mut axle.convergence, axle.in_band_since);
        }
        // Finish the ideal brake's stop if the real one stopped first.
        if stop_reason == StopReason::Standstill {
            let mut guard = 0;
            while self.ideal.stopped_at().is_none() && guard < IDEAL_GUARD_PERIODS {
                self.ideal.advance(self.scenario, h, stop_speed);
                guard += 1;
            }
        }
        let accumulators: Vec<Accumulator> = self.axles.iter().map(|a| a.acc.clone()).collect();
        let mut metrics =
            Accumulator::pooled(&accumulators, car_lock, car_lock_above_cut_out).finish(t);
        let lead = &self.axles[0];
        metrics.convergence = lead.convergence.clone();
        metrics.fit_error = lead.fit_error.clone();
        metrics.rejected_samples = self.axles.iter().map(|a| a.rejected_total).sum();
        metrics.distance_m = self.state.position - raw.initial.position_m;
        metrics.final_speed_m_s = self.state.speed;
        let (count, squares, max, off) = speed_error;
        if count > 0 {
            metrics.speed_estimate_rms_error_m_s = (squares / count as f64).sqrt();
        }
        metrics.speed_estimate_max_error_m_s = max;
        metrics.speed_estimate_off_by_1kmh_s = off as f64 * h;
        metrics.axles = accumulators.iter().map(|a| a.axle_metrics(t)).collect();
        for (i, axle) in metrics.axles.iter_mut().enumerate() {
            let v = self.brakes.axle_totals(i);
            axle.valve_switchings = v.switchings;
            axle.vented_air_normal_litres = v.vented_air_nl;
            axle.watchdog_trips = v.watchdog_trips;
            let braking_s = t - self.scenario.settings.demand.start_s();
            if braking_s > 0.0 {
                axle.valve_switchings_per_s = v.switchings as f64 / braking_s;
            }
        }
        metrics.valve_switchings_per_axle_per_s = metrics
            .axles
            .iter()
            .map(|a| a.valve_switchings_per_s)
            .fold(0.0, f64::max);
        let car = self.brakes.car_totals();
        metrics.valve_switchings = car.switchings;
        metrics.vented_air_normal_litres = car.vented_air_nl;
        metrics.watchdog_trips = car.watchdog_trips;
        if stop_reason == StopReason::Standstill {
            metrics.stopping_distance_m = Some(metrics.distance_m);
            metrics.stopping_time_s = Some(t);
            if let Some(d_ideal) = self.ideal.stopped_at() {
                metrics.ideal_stopping_distance_m = Some(d_ideal);
                metrics.stopping_distance_extension =
                    Some((metrics.distance_m - d_ideal) / d_ideal);
            }
        }
        let absent_metrics = absent(&mut metrics, self.unreported);
        let mut warnings = self.scenario.warnings();
        warnings.extend(self.cursor.warnings().iter().cloned());
        if !absent_metrics.is_empty() {
            warnings.push(format!(
                "the brake control did not report everything its metrics need: {} absent (0 in the metrics)",
                absent_metrics.join(", ")
            ));
        }
        RunResult {
            stop_reason,
            metrics,
            warnings,
            final_time_s: t,
            absent_metrics,
        }
    }

    /// Axle `i`'s estimated curve β̂ now: the latest reported (`None`
    /// before any reply reported one).
    fn estimated_curve(&self, i: usize) -> Option<DoubleExponential<f64>> {
        self.curves[i]
    }

    /// The surface under axle `i` changed to `segment` at `t`: the fit
    /// error of the segment it left, and the settling after the change.
    fn close_segment(&mut self, i: usize, t: f64, segment: usize) {
        let (left, contact) = (self.axles[i].segment, self.axles[i].contact);
        let fit = self
            .estimated_curve(i)
            .map(|curve| self.fit_error(left, &curve, &contact));
        let axle = &mut self.axles[i];
        axle.fit_error.extend(fit);
        close_convergence(&mut axle.convergence, axle.in_band_since);
        axle.convergence.push(Convergence {
            change_time_s: t,
            segment,
            settle_time_s: None,
        });
        axle.in_band_since = None;
        axle.segment = segment;
    }

    /// Logs axle `i`'s estimation period and scores its estimate (`out`:
    /// the unit's whole output, when it is the simulator's own).
    fn record_estimate(
        &mut self,
        i: usize,
        t: f64,
        estimate: &EstimateReport,
        out: Option<&UnitOutput<f64>>,
        true_peak: antislip_adhesion::Peak<f64>,
        recorder: &mut impl Recorder,
    ) {
        let axle = &mut self.axles[i];
        let mut record = EstimatorSample {
            true_optimal_slip_m_s: true_peak.slip_velocity,
            true_peak_mu: true_peak.mu,
            ..EstimatorSample::default()
        };
        if let Some(rejected) = estimate.rejected_samples {
            axle.rejected_total = rejected;
        }
        // While the measurement filter settles there is no sample: the
        // estimate and the reference stay as they were.
        if let Some(EstimationStep::Updated { sample, output: e }) = out.map(|o| &o.estimation) {
            record.has_sample = true;
            record.sample_slip_m_s = sample.slip_velocity;
            record.sample_mu = sample.mu;
            record.prior_error = e.rls.prior_error;
            record.gain_norm = e.rls.gain_norm;
            record.covariance_trace = e.rls.covariance_trace;
            record.accepted = e.rls.status == UpdateStatus::Accepted;
            record.evaluations = e.search.evaluations;
            record.healthy = e.health.is_healthy();
        }
        let [c1, c2, a, b] = estimate.parameters;
        let optimum = estimate.optimum_m_s;
        record.c1 = c1;
        record.c2 = c2;
        record.a = a;
        record.b = b;
        record.optimal_slip_m_s = optimum;
        record.peak_mu = estimate.peak_mu;
        record.rejected_total = axle.rejected_total;
        axle.acc.estimate(
            optimum - true_peak.slip_velocity,
            estimate.peak_mu - true_peak.mu,
        );
        let within =
            (optimum - true_peak.slip_velocity).abs() <= 0.05 * true_peak.slip_velocity.abs();
        axle.in_band_since = match (within, axle.in_band_since) {
            (true, None) => Some(t),
            (true, since) => since,
            (false, _) => None,
        };
        recorder.estimator(t, i, &record);
    }

    /// Mean of (μ̂ − μ)² over v_s ∈ [0, v_s*] at 200 points (model §7.1), μ
    /// the curve the axle's wheels see (with the cleaning gain).
    fn fit_error(
        &self,
        segment: usize,
        estimate: &DoubleExponential<f64>,
        contact: &AxleContact,
    ) -> FitError {
        let speed = self.state.speed;
        let peak = contact.peak(speed).slip_velocity.max(1e-3);
        let n = 200;
        let mut sum = 0.0;
        for i in 0..n {
            let v = peak * f64::from(i) / f64::from(n - 1);
            let e = estimate.mu(v) - contact.mu(v, speed);
            sum += e * e;
        }
        FitError {
            segment,
            surface: self.scenario.track.surfaces[segment].name.clone(),
            mean_squared_error: sum / f64::from(n),
        }
    }
}

/// Zeroes the metrics whose inputs the brake control did not report (`u`)
/// and names them, in [`Metrics`]' field order (`axles[].x`: every axle's).
fn absent(m: &mut Metrics, u: Unreported) -> Vec<String> {
    let mut names: Vec<&str> = Vec::new();
    if u.reference {
        m.rms_error_to_reference_m_s = 0.0;
        m.max_error_to_reference_m_s = 0.0;
        m.tracking_rms_error_to_reference_m_s = 0.0;
        names.extend([
            "tracking_rms_error_to_reference_m_s",
            "rms_error_to_reference_m_s",
            "max_error_to_reference_m_s",
        ]);
    }
    if u.estimate {
        m.rms_optimum_estimate_error_m_s = 0.0;
        m.rms_peak_estimate_error = 0.0;
        m.convergence.clear();
        m.fit_error.clear();
        names.extend([
            "rms_optimum_estimate_error_m_s",
            "rms_peak_estimate_error",
            "convergence",
            "fit_error",
        ]);
    }
    if u.fallback {
        m.controller_fallbacks = 0;
        names.push("controller_fallbacks");
    }
    if u.estimate {
        m.rejected_samples = 0;
        names.push("rejected_samples");
    }
    if u.speed {
        m.speed_estimate_rms_error_m_s = 0.0;
        m.speed_estimate_max_error_m_s = 0.0;
        m.speed_estimate_off_by_1kmh_s = 0.0;
        names.extend([
            "speed_estimate_rms_error_m_s",
            "speed_estimate_max_error_m_s",
            "speed_estimate_off_by_1kmh_s",
        ]);
    }
    for axle in &mut m.axles {
        if u.estimate {
            axle.rms_optimum_estimate_error_m_s = 0.0;
        }
        if u.fallback {
            axle.controller_fallbacks = 0;
        }
    }
    if u.estimate {
        names.push("axles[].rms_optimum_estimate_error_m_s");
    }
    if u.fallback {
        names.push("axles[].controller_fallbacks");
    }
    names.into_iter().map(String::from).collect()
}

/// The controller's part of a unit's output, as logged.
fn controller_sample(out: &UnitOutput<f64>) -> ControllerSample {
    let d = &out.controller;
    ControllerSample {
        s_m_s: d.sliding_variable,
        desired_s_dot_m_s2: d.desired_rate,
        u_sw_m_s2: d.switching_term,
        reference_m_s: d.reference,
        control_torque_n_m: d.controller_torque,
        demand_torque_n_m: d.demand_torque,
        command_torque_n_m: d.commanded_torque,
        limit: match d.limit {
            ActiveLimit::None => 0,
            ActiveLimit::Demand => 1,
            ActiveLimit::Upper => 2,
            ActiveLimit::Lower => 3,
        },
        fallback: d.fallback,
        failsafe: d.failsafe,
        reference_limited: d.reference_limited,
        cut_out: d.cut_out,
        valve: 0,
        valve_lockout: false,
    }
}

/// The anti-slip unit of axle `i` of `scenario` (its car's
/// [`Scenario::car`]'s unit `i`).
pub fn unit_config(scenario: &Scenario, i: usize) -> UnitConfig<f64> {
    scenario.car.units[i]
}

fn close_convergence(convergence: &mut [Convergence], in_band_since: Option<f64>) {
    if let (Some(last), Some(since)) = (convergence.last_mut(), in_band_since) {
        last.settle_time_s = Some((since - last.change_time_s).max(0.0));
    }
}

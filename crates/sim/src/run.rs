//! The closed loop: the vehicle (RK4 at dt), sensors, the reference-speed
//! estimator and one anti-slip unit per axle (each running its estimator
//! every estimation period and its controller every control period), the
//! brake actuation (ideal, or valves and cylinders stepped every dt),
//! zero-order hold in between (model §7, §9, §10, §11).

use std::sync::OnceLock;

use antislip_adhesion::{AdhesionCurve, DoubleExponential, Peak, Preset};
use antislip_car::{
    AxleNominal, BrakeDemand, CarConfig, CarInput, CarOutput, CarUnit, Sequential, UnitRunner,
    axles_flagged,
};
use antislip_controller::{ActiveLimit, ReferenceShaperConfig};
use antislip_estimator::UpdateStatus;
use antislip_reference_speed::{AxleFlags, Health};
use antislip_wsp::{EstimationStep, UnitConfig, UnitOutput};

use crate::actuation::Brakes;
use crate::cleaning::RailCleaning;
use crate::ideal::{IDEAL_GUARD_PERIODS, IdealBrake};
use crate::metrics::{Accumulator, Convergence, FitError, Metrics, WheelCondition};
use crate::oracle::{IdealNoise, OracleAnswers, SimOracle};
use crate::record::{
    ControllerSample, EstimatorSample, PlantSample, Recorder, SensorSample, SpeedSample,
    TrackSample, UnitPeriod, VehicleSample,
};
use crate::scenario::{
    AdhesionFeedforward, Demand, NominalGiven, RawScenario, ReferenceSource, Scenario,
    whole_multiple,
};
use crate::sensors::{Measured, Sensors};
use crate::track::{Surface, SurfaceCursor, SurfaceModel, TrackCursor};
use crate::vehicle::{AxleContact, Bogie, Grade, MAX_AXLES, Vehicle, VehicleInput, VehicleState};

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// The vehicle speed fell to the stop speed.
    Standstill,
    /// The time limit was reached.
    TimeLimit,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StopReason::Standstill => "standstill",
            StopReason::TimeLimit => "time limit",
        })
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
    Simulation::new(scenario).run(recorder, progress)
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

struct Simulation<'a> {
    scenario: &'a Scenario,
    vehicle: Vehicle,
    state: VehicleState,
    /// v̇ of the last plant step [m/s²].
    acceleration: f64,
    sensors: Sensors,
    axles: Vec<Axle>,
    /// Between the units' commands and the axles' brake torques.
    brakes: Brakes,
    /// The car's brake control: every brake decision of the run (boxed: a
    /// unit per axle slot is ≈ 0.3 MB, more than a thread's stack should
    /// carry beside the run).
    car: Box<CarUnit<f64>>,
    cleaning: RailCleaning,
    cursor: TrackCursor,
    ideal: IdealBrake,
}

/// The dry rail, the curve the cleaning effect may not lift μ above.
pub(crate) fn dry_rail() -> Surface {
    Surface {
        previous: None,
        current: SurfaceModel::DoubleExponential(Preset::Dry.curve()),
        weight: 1.0,
    }
}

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

impl<'a> Simulation<'a> {
    fn new(scenario: &'a Scenario) -> Self {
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
        let axles = (0..n)
            .map(|i| Axle {
                cursor: SurfaceCursor::default(),
                acc: Accumulator::default(),
                convergence: Vec::new(),
                fit_error: Vec::new(),
                segment: 0,
                contact: AxleContact::plain(dry_rail()),
                in_band_since: None,
                rejected_total: 0,
                noise: IdealNoise::new(raw.seed, i, noise),
            })
            .collect();
        // Validated with the scenario: this cannot fail here.
        let car = Box::new(
            CarUnit::new(scenario.car)
                .unwrap_or_else(|e| unreachable!("validated car brake control: {e}")),
        );
        let brakes = Brakes::new(&scenario.actuation, raw.actuator, &vehicle)
            .unwrap_or_else(|e| unreachable!("validated actuation: {e}"));
        Self {
            scenario,
            state,
            acceleration: 0.0,
            sensors,
            axles,
            brakes,
            car,
            cleaning: RailCleaning::new(raw.cleaning, init.position_m - 1000.0),
            cursor: scenario.track.cursor(),
            ideal: IdealBrake::new(scenario),
            vehicle,
        }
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

    fn run(mut self, recorder: &mut impl Recorder, progress: &mut dyn FnMut(f64)) -> RunResult {
        let f = Fixed::new(self.scenario, &self.vehicle);
        recorder.start(f.n);
        let mut input = VehicleInput {
            brake_torques: [0.0; MAX_AXLES],
            axles: [AxleContact::plain(f.dry); MAX_AXLES],
            curve_resistance: 0.0,
            grade: Grade::LEVEL,
            deceleration: 0.0,
        };
        for (i, axle) in self.axles.iter_mut().enumerate() {
            let (segment, surface) = self.scenario.track.surface_at(
                &mut axle.cursor,
                0.0,
                self.state.position - f.offsets[i],
            );
            axle.segment = segment;
            axle.contact = AxleContact::plain(surface);
        }
        let mut totals = CarTotals::default();
        let (mut step, mut last_progress, mut stop_reason) = (0u64, 0u64, StopReason::TimeLimit);
        let mut t;
        loop {
            t = step as f64 * f.dt;
            if step.is_multiple_of(f.steps_per_control) {
                self.control_period(t, &f, &mut input, &mut totals, recorder);
                if self.state.speed <= f.stop_speed {
                    stop_reason = StopReason::Standstill;
                    break;
                }
                if step >= f.max_steps {
                    break;
                }
                let percent = step * 100 / f.max_steps.max(1);
                if percent > last_progress {
                    last_progress = percent;
                    progress(percent as f64 / 100.0);
                }
            }
            self.brakes.step(f.dt, &mut input.brake_torques[..f.n]);
            let before = self.state.speed;
            self.state = self.vehicle.step(&self.state, &input, f.dt);
            self.acceleration = (self.state.speed - before) / f.dt;
            // The load transfer of the next step uses this step's v̇ (model §9).
            input.deceleration = -self.acceleration;
            step += 1;
            self.sensors.observe(
                step as f64 * f.dt,
                f.dt,
                &self.state,
                self.acceleration,
                input.grade.sin,
            );
        }
        progress(1.0);
        self.finish(t, stop_reason, &f, totals)
    }

    /// One control period at `t` [s]: the rail under each axle, the
    /// sensors, the car's brake control, the actuation's commands, then the
    /// plant's side for the log and the metrics.
    fn control_period(
        &mut self,
        t: f64,
        f: &Fixed,
        input: &mut VehicleInput,
        totals: &mut CarTotals,
        recorder: &mut impl Recorder,
    ) {
        let track =
            self.scenario
                .track
                .state(&mut self.cursor, t, self.state.position, f.length, f.weight);
        let grade =
            Grade::from_rise_over_run(self.scenario.track.grade_at(self.state.position - f.middle));
        for i in 0..f.n {
            let error = self.vehicle.params.axles[i].radius_error;
            let error = self.scenario.faults.radius_error(i, t, error);
            self.vehicle.set_radius_error(i, error);
        }
        let measured = self.sensors.read(t, &self.scenario.faults);
        let peaks = self.update_contacts(t, f);
        let car = self.brake_control(t, &measured, &track, &peaks, recorder);
        let n = f.n;
        self.brakes.control(
            t,
            &car.torque_commands_n_m[..n],
            &car.demand_torques_n_m[..n],
            &self.scenario.faults,
        );
        // The plant's side of this period: what the axles run on, and the
        // forces now (with the lock and standstill rules) for the log and
        // the metrics.
        for i in 0..n {
            input.axles[i] = self.axles[i].contact;
        }
        input.curve_resistance = track.curve_resistance;
        input.grade = grade;
        let forces = self.vehicle.forces(&self.state, input);
        let (adhesion_total, any_locked) =
            self.plant_side(t, f, &car, &measured, &peaks, &forces, recorder);
        totals.lock += u64::from(any_locked.0);
        totals.lock_above_cut_out += u64::from(any_locked.1);
        let speed = car.speed_m_s;
        let error = speed - self.state.speed;
        let e = &mut totals.speed_error;
        e.0 += 1;
        e.1 += error * error;
        e.2 = e.2.max(error.abs());
        e.3 += u64::from(error.abs() > 0.28);
        let (weight, middle) = (f.weight, f.middle);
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
                gravity_force_n: weight * grade.sin,
                speed_estimate_m_s: speed,
                speed_error_m_s: error,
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
        self.ideal.advance(self.scenario, f.h, f.stop_speed);
    }

    /// The rail each axle's wheels see at `t` [s] (the surface, lifted
    /// where the axles ahead cleaned it), closing a segment an axle left;
    /// each rail's true peak, the truth of the metrics and the estimator's
    /// score, which the oracle measures.
    fn update_contacts(&mut self, t: f64, f: &Fixed) -> [Peak<f64>; MAX_AXLES] {
        let (n, offsets, cleaning_on, dry) = (f.n, &f.offsets, f.cleaning_on, f.dry);
        let mut peaks = [Peak::<f64>::default(); MAX_AXLES];
        for (i, offset) in offsets.iter().enumerate().take(n) {
            let x = self.state.position - offset;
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
            peaks[i] = contact.peak(self.state.speed);
        }
        peaks
    }

    /// The car's brake control this period: its inputs (what the car's
    /// electronics has), each unit's oracle, one update; its log.
    fn brake_control(
        &mut self,
        t: f64,
        measured: &Measured,
        track: &crate::track::TrackState,
        peaks: &[Peak<f64>; MAX_AXLES],
        recorder: &mut impl Recorder,
    ) -> CarOutput<f64> {
        let raw = &self.scenario.settings;
        let n = self.vehicle.axles();
        let mut car_input = CarInput::<f64> {
            time_s: t,
            wheel_speeds_rad_s: measured.wheel_speeds,
            acceleration_m_s2: measured.acceleration,
            ground_speed_m_s: measured.ground_speed,
            gradient: None,
            vehicle_speed_m_s: Some(measured.speed),
            demand: brake_demand(self.scenario, t),
            curve_resistance_n: track.curve_resistance,
            applied_torques_n_m: [None; MAX_AXLES],
        };
        for i in 0..n {
            car_input.applied_torques_n_m[i] = self.brakes.measured_torque(i);
        }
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
                true_optimum: true_optimum_on.then_some(peaks[i].slip_velocity),
                true_curve: true_curve_on,
                answers: OracleAnswers::default(),
            })
            .collect();
        let car = self.car.update_with(&car_input, &mut oracles, &UnitPool);
        let answers: Vec<OracleAnswers> = oracles.iter().map(|o| o.answers).collect();
        drop(oracles);
        self.record_speed(t, &car, measured, recorder);
        for (i, answers) in answers.iter().enumerate() {
            recorder.unit(
                t,
                i,
                &UnitPeriod {
                    input: car.unit_inputs[i],
                    oracle: *answers,
                    output: car.units[i],
                },
            );
        }
        car
    }

    /// The plant's side of axle by axle: the estimate's score, the metrics,
    /// the rail cleaning and the log. Returns the car's adhesion force [N]
    /// and whether any wheel is locked (above the cut-out).
    #[allow(clippy::too_many_arguments)] // the period's parts, each named
    fn plant_side(
        &mut self,
        t: f64,
        f: &Fixed,
        car: &CarOutput<f64>,
        measured: &Measured,
        peaks: &[Peak<f64>; MAX_AXLES],
        forces: &crate::vehicle::VehicleForces,
        recorder: &mut impl Recorder,
    ) -> (f64, (bool, bool)) {
        let (n, h, stop_speed, cut_out_speed, cleaning_on) =
            (f.n, f.h, f.stop_speed, f.cut_out_speed, f.cleaning_on);
        let offsets = &f.offsets;
        let (outs, speed) = (&car.units, car.speed_m_s);
        let mut adhesion_total = 0.0;
        let mut any_locked = (false, false);
        for (i, offset) in offsets.iter().enumerate().take(n) {
            let (out, true_peak) = (outs[i], peaks[i]);
            if out.estimation.is_estimation_period() {
                self.record_estimate(i, t, &out, true_peak, recorder);
            }

            let x = self.state.position - offset;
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
            let d = out.controller;
            // The reference the law tracked (after its low-speed limit).
            let reference = d.reference;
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
                d.fallback,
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
            recorder.sensors(
                t,
                i,
                &SensorSample {
                    speed_m_s: speed,
                    wheel_speed_rad_s: measured.wheel_speeds[i],
                    slip_m_s: out.slip_velocity_m_s,
                    tacho_failed: car.health.tacho_faults & (1 << i) != 0,
                    follows_axle: car.follows[i].map_or(0, |k| u32::from(k) + 1),
                },
            );
            recorder.controller(
                t,
                i,
                &ControllerSample {
                    valve,
                    valve_lockout,
                    ..controller_sample(&out)
                },
            );
        }
        (adhesion_total, any_locked)
    }

    /// The metrics at the end of the run at `t` [s].
    fn finish(
        mut self,
        t: f64,
        stop_reason: StopReason,
        f: &Fixed,
        totals: CarTotals,
    ) -> RunResult {
        let (n, h, stop_speed) = (f.n, f.h, f.stop_speed);
        let raw = &self.scenario.settings;
        let (car_lock, car_lock_above_cut_out, speed_error) =
            (totals.lock, totals.lock_above_cut_out, totals.speed_error);
        for i in 0..n {
            let contact = self.axles[i].contact;
            let segment = self.axles[i].segment;
            let fit = self.fit_error(segment, &self.estimated_curve(i), &contact);
            let axle = &mut self.axles[i];
            axle.fit_error.push(fit);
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
        }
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
        let mut warnings = self.scenario.warnings();
        warnings.extend(self.cursor.warnings().iter().cloned());
        RunResult {
            stop_reason,
            metrics,
            warnings,
            final_time_s: t,
        }
    }

    /// Axle `i`'s estimated curve β̂ now (every axle of the car has a unit).
    fn estimated_curve(&self, i: usize) -> DoubleExponential<f64> {
        self.car
            .unit(i)
            .map_or_else(|| Preset::Dry.curve(), |unit| unit.curve())
    }

    /// The surface under axle `i` changed to `segment` at `t`: the fit
    /// error of the segment it left, and the settling after the change.
    fn close_segment(&mut self, i: usize, t: f64, segment: usize) {
        let (left, contact) = (self.axles[i].segment, self.axles[i].contact);
        let fit = self.fit_error(left, &self.estimated_curve(i), &contact);
        let axle = &mut self.axles[i];
        axle.fit_error.push(fit);
        close_convergence(&mut axle.convergence, axle.in_band_since);
        axle.convergence.push(Convergence {
            change_time_s: t,
            segment,
            settle_time_s: None,
        });
        axle.in_band_since = None;
        axle.segment = segment;
    }

    /// Logs axle `i`'s estimation period and scores its estimate.
    fn record_estimate(
        &mut self,
        i: usize,
        t: f64,
        out: &UnitOutput<f64>,
        true_peak: antislip_adhesion::Peak<f64>,
        recorder: &mut impl Recorder,
    ) {
        let axle = &mut self.axles[i];
        let mut record = EstimatorSample {
            true_optimal_slip_m_s: true_peak.slip_velocity,
            true_peak_mu: true_peak.mu,
            ..EstimatorSample::default()
        };
        // While the measurement filter settles there is no sample: the
        // estimate and the reference stay as they were.
        if let EstimationStep::Updated { sample, output: e } = &out.estimation {
            axle.rejected_total = u64::from(e.rls.rejected);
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
        let [c1, c2, a, b] = out.parameters;
        let estimate = out.optimum_m_s;
        record.c1 = c1;
        record.c2 = c2;
        record.a = a;
        record.b = b;
        record.optimal_slip_m_s = estimate;
        record.peak_mu = out.peak.mu;
        record.rejected_total = axle.rejected_total;
        axle.acc.estimate(
            estimate - true_peak.slip_velocity,
            out.peak.mu - true_peak.mu,
        );
        let within =
            (estimate - true_peak.slip_velocity).abs() <= 0.05 * true_peak.slip_velocity.abs();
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

/// What the demand of `scenario` asks for at time `t` [s]: nothing before
/// it starts.
pub(crate) fn brake_demand(scenario: &Scenario, t: f64) -> BrakeDemand<f64> {
    if t < scenario.settings.demand.start_s() {
        return BrakeDemand::Released;
    }
    match scenario.demand {
        Demand::Maximum => BrakeDemand::Maximum,
        Demand::Torque(t) => BrakeDemand::AxleTorque(t),
        Demand::Force(force) => BrakeDemand::Force(force),
        Demand::Deceleration(a) => BrakeDemand::Deceleration(a),
    }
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

/// The car's brake control for the settings `raw`, the vehicle `v` and the
/// nominal keys the document sets (`given`): the scenario's estimator,
/// reference-shaper and controller settings for every axle, the reference
/// shaper at the control period, and the nominal model of each axle (its
/// static share of the car's mass, its inertia, the nominal radius r̂, g)
/// wherever the scenario does not set the nominal model itself; the car's
/// nominal mass, g and running resistance, each axle's bogie and load
/// share, and the reference-speed estimator. `[nominal]` sets the car's
/// mass, r̂, the axles' inertia and g where it differs from the vehicle.
pub(crate) fn car_config(raw: &RawScenario, v: &Vehicle, given: NominalGiven) -> CarConfig<f64> {
    let n = v.axles();
    let nominal = raw.nominal;
    let mass = nominal.mass_kg.unwrap_or(v.mass());
    let gravity = nominal.gravity_m_s2.unwrap_or(v.params.gravity_m_s2);
    let radius = nominal.wheel_radius_m.unwrap_or(v.params.wheel_radius_m);
    // The running resistance as given, or (left out) the OSRD share of the
    // nominal mass, as the plant's is of the vehicle's.
    let resistance = match (given.resistance, nominal.mass_kg, &raw.vehicle) {
        (false, Some(mass), Some(_)) => antislip_car::RunningResistance::osrd_commuter_share(mass),
        _ => v.resistance,
    };
    let mut car = CarConfig::<f64>::uniform(
        n,
        mass,
        gravity,
        resistance,
        AxleNominal::default(),
        UnitConfig {
            estimator: raw.estimator,
            reference: ReferenceShaperConfig {
                period: raw.controller.period,
                rate_limit: raw.reference.rate_limit_m_s2,
                time_constant: raw.reference.time_constant_s,
            },
            controller: raw.controller,
            front_end: raw.front_end,
        },
    );
    car.reference_speed = raw.speed_estimator;
    car.diameter_calibration = raw.diameter_calibration;
    for i in 0..n {
        let inertia = nominal.axle_inertia_kg_m2.unwrap_or(v.inertia(i));
        car.axles[i] = AxleNominal {
            bogie: match v.params.axles[i].bogie {
                Bogie::Front => 0,
                Bogie::Rear => 1,
            },
            load_share: v.share(i),
            inertia_kg_m2: inertia,
            radius_m: radius,
        };
        let unit = &mut car.units[i];
        let axle_mass = mass * v.share(i);
        let controller = &mut unit.controller;
        if !given.controller_mass {
            controller.plant.mass = axle_mass;
        }
        if !given.controller_inertia {
            controller.plant.inertia = inertia;
        }
        if !given.controller_radius {
            controller.plant.radius = radius;
        }
        let m = &mut unit.estimator.measurement;
        if !given.measurement_mass {
            m.mass = axle_mass;
        }
        if !given.measurement_inertia {
            m.inertia = inertia;
        }
        if !given.measurement_radius {
            m.radius = radius;
        }
        if !given.measurement_gravity {
            m.gravity = gravity;
        }
    }
    car
}

fn close_convergence(convergence: &mut [Convergence], in_band_since: Option<f64>) {
    if let (Some(last), Some(since)) = (convergence.last_mut(), in_band_since) {
        last.settle_time_s = Some((since - last.change_time_s).max(0.0));
    }
}

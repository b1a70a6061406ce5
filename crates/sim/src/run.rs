//! The closed loop: plant (RK4 at dt), sensors, estimator (every
//! estimation period) and controller (every control period), zero-order
//! hold in between (SPEC §7).

use antislip_adhesion::{AdhesionCurve, DoubleExponential};
use antislip_controller::{ActiveLimit, ReferenceShaperConfig};
use antislip_estimator::UpdateStatus;
use antislip_wsp::{AntiSlipUnit, EstimationStep, UnitConfig, UnitInput};

use crate::metrics::{Accumulator, Convergence, FitError, Lock, Metrics};
use crate::oracle::SimOracle;
use crate::plant::{Plant, PlantInput, PlantState};
use crate::record::{
    ControllerSample, EstimatorSample, PlantSample, Recorder, SensorSample, TrackSample, UnitPeriod,
};
use crate::scenario::{AdhesionFeedforward, Demand, ReferenceSource, Scenario, whole_multiple};
use crate::sensors::{Actuator, Sensors};
use crate::track::{Surface, TrackCursor};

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
    /// The metrics of SPEC §7.1.
    pub metrics: Metrics,
    /// Gain-check and configuration warnings, for a user to read.
    pub warnings: Vec<String>,
    /// Simulated time at the end [s].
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

/// The ideal brake of SPEC §7.1: a point mass decelerated by the full
/// adhesion peak and the resistances, on the same track.
///
/// Its clock counts control periods (t = k·h): accumulating `t += h` drifts
/// (after 2000 periods of 1 ms it read just under 2 s, so a surface change
/// at 2 s reached it one period late and the stopping distance came out
/// 0.12 m short on paper scenario A).
struct IdealBrake {
    position: f64,
    speed: f64,
    periods: u64,
    cursor: TrackCursor,
    stopped_at: Option<f64>,
}

struct Simulation<'a> {
    scenario: &'a Scenario,
    plant: Plant,
    state: PlantState,
    sensors: Sensors,
    actuator: Actuator,
    /// The axle's anti-slip unit: measurement, estimator, reference shaper
    /// and controller (the paper's Figure 4).
    unit: AntiSlipUnit<f64>,
    cursor: TrackCursor,
    ideal: IdealBrake,
}

impl<'a> Simulation<'a> {
    fn new(scenario: &'a Scenario) -> Self {
        let raw = &scenario.settings;
        let w = raw.wheelset;
        let init = raw.initial;
        let state = PlantState {
            position: init.position_m,
            speed: init.speed_m_s,
            wheel_speed: (init.speed_m_s - init.slip_m_s) / w.radius_m,
        };
        let dt = raw.simulation.dt_s;
        // Validated in `Scenario::from_raw`: this cannot fail here.
        let unit = AntiSlipUnit::new(unit_config(scenario))
            .unwrap_or_else(|e| unreachable!("validated anti-slip unit: {e}"));
        let mut sensors = Sensors::new(raw.sensors, dt, raw.seed);
        sensors.observe(0.0, dt, &state);
        Self {
            scenario,
            plant: Plant {
                wheelset: w,
                resistance: raw.resistance,
            },
            state,
            sensors,
            actuator: Actuator::new(raw.actuator, 0.0),
            unit,
            cursor: scenario.track.cursor(),
            ideal: IdealBrake {
                position: init.position_m,
                speed: init.speed_m_s,
                periods: 0,
                cursor: scenario.track.cursor(),
                stopped_at: None,
            },
        }
    }

    /// The brake torque the demand asks for at measured speed `speed` [m/s]
    /// with curve resistance `curve` [N].
    fn demand_torque(&self, speed: f64, curve: f64) -> f64 {
        let w = &self.plant.wheelset;
        match self.scenario.demand {
            Demand::Maximum => self.scenario.settings.controller.torque_max,
            Demand::Torque(t) => t,
            Demand::Force(force) => {
                force * w.radius_m + w.inertia_kg_m2 * (force / w.mass_kg) / w.radius_m
            }
            Demand::Deceleration(a) => {
                let force = w.mass_kg * a - self.plant.resistance.force(speed) - curve;
                (force * w.radius_m + w.inertia_kg_m2 * a / w.radius_m).max(0.0)
            }
        }
    }

    fn run(mut self, recorder: &mut impl Recorder, progress: &mut dyn FnMut(f64)) -> RunResult {
        let raw = &self.scenario.settings;
        let dt = raw.simulation.dt_s;
        let h = raw.controller.period;
        let steps_per_control = whole_multiple(h, dt).unwrap_or(1);
        let max_steps = (raw.simulation.duration_s / dt).round() as u64;
        let stop_speed = raw.simulation.stop_speed_m_s;
        let w = self.plant.wheelset;
        let weight = w.normal_load();
        let cut_out_speed = raw.controller.low_speed.cut_out_speed;
        let noise = (raw.sensors.ideal_slip_noise_m_s, raw.sensors.ideal_mu_noise);

        let mut acc = Accumulator::default();
        let mut command = 0.0;
        let mut convergence: Vec<Convergence> = Vec::new();
        let mut fit_error: Vec<FitError> = Vec::new();
        let mut last_segment = 0usize;
        let mut in_band_since: Option<f64> = None;
        let mut rejected_total = 0u64;
        let mut last_progress = 0u64;
        let mut stop_reason = StopReason::TimeLimit;
        let mut step: u64 = 0;
        let mut t;
        let mut track = self.scenario.track.state(
            &mut self.cursor,
            0.0,
            self.state.position,
            w.train_length_m,
            weight,
        );
        let mut last_surface = track.surface;

        loop {
            t = step as f64 * dt;
            if step.is_multiple_of(steps_per_control) {
                track = self.scenario.track.state(
                    &mut self.cursor,
                    t,
                    self.state.position,
                    w.train_length_m,
                    weight,
                );
                if track.segment != last_segment {
                    fit_error.push(self.fit_error(last_segment, &self.unit.curve(), &last_surface));
                    close_convergence(&mut convergence, in_band_since);
                    convergence.push(Convergence {
                        change_time_s: t,
                        segment: track.segment,
                        settle_time_s: None,
                    });
                    in_band_since = None;
                    last_segment = track.segment;
                }
                last_surface = track.surface;
                let true_peak = track.surface.peak(self.state.speed);
                let measured = self.sensors.read(t);
                let resistance =
                    self.plant.resistance.force(measured.speed) + track.curve_resistance;
                let input = UnitInput {
                    wheel_speed_rad_s: measured.wheel_speed,
                    vehicle_speed_m_s: measured.speed,
                    demand_torque_n_m: self.demand_torque(measured.speed, track.curve_resistance),
                    applied_torque_n_m: None,
                    resistance_force_n: resistance,
                };
                let mut oracle = SimOracle {
                    sensors: &mut self.sensors,
                    surface: &track.surface,
                    radius: w.radius_m,
                    noise,
                    true_optimum: (raw.reference.source == ReferenceSource::TrueOptimum)
                        .then_some(true_peak.slip_velocity),
                    true_curve_at: (raw.reference.adhesion_feedforward
                        == AdhesionFeedforward::TrueCurve)
                        .then_some(measured.speed),
                    answers: Default::default(),
                };
                let out = self.unit.update_with(&input, &mut oracle);
                recorder.unit(
                    t,
                    &UnitPeriod {
                        input,
                        oracle: oracle.answers,
                        output: out,
                    },
                );
                command = out.torque_n_m;
                let measured_slip = out.slip_velocity_m_s;

                if out.estimation.is_estimation_period() {
                    let mut record = EstimatorSample {
                        true_optimal_slip_m_s: true_peak.slip_velocity,
                        true_peak_mu: true_peak.mu,
                        ..EstimatorSample::default()
                    };
                    // While the measurement filter settles there is no sample:
                    // the estimate and the reference stay as they were.
                    if let EstimationStep::Updated { sample, output: e } = &out.estimation {
                        rejected_total = u64::from(e.rls.rejected);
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
                    record.rejected_total = rejected_total;
                    acc.estimate(
                        estimate - true_peak.slip_velocity,
                        out.peak.mu - true_peak.mu,
                    );
                    let within = (estimate - true_peak.slip_velocity).abs()
                        <= 0.05 * true_peak.slip_velocity.abs();
                    in_band_since = match (within, in_band_since) {
                        (true, None) => Some(t),
                        (true, since) => since,
                        (false, _) => None,
                    };
                    recorder.estimator(t, &record);
                }

                let d = out.controller;
                // The reference the law tracked (after its low-speed limit).
                let reference = d.reference;

                let forces = self.plant.forces(
                    &self.state,
                    &PlantInput {
                        brake_torque: self.actuator.applied(),
                        curve_resistance: track.curve_resistance,
                        surface: &track.surface,
                    },
                );
                let slip = self.state.slip_velocity(w.radius_m);
                let locked = self.state.speed > stop_speed
                    && self.state.wheel_speed * w.radius_m < 0.05 * self.state.speed;
                acc.control(
                    t,
                    h,
                    slip,
                    true_peak.slip_velocity,
                    reference,
                    self.actuator.applied(),
                    forces.mu,
                    true_peak.mu,
                    Lock {
                        locked,
                        above_cut_out: self.state.speed > cut_out_speed,
                    },
                    d.fallback,
                );
                recorder.plant(
                    t,
                    &PlantSample {
                        position_m: self.state.position,
                        speed_m_s: self.state.speed,
                        wheel_speed_rad_s: self.state.wheel_speed,
                        slip_m_s: slip,
                        slip_ratio: if self.state.speed > 0.0 {
                            slip / self.state.speed
                        } else {
                            0.0
                        },
                        mu: forces.mu,
                        adhesion_force_n: forces.adhesion,
                        running_resistance_n: forces.running_resistance,
                        curve_resistance_n: forces.curve_resistance,
                        applied_torque_n_m: self.actuator.applied(),
                        true_optimal_slip_m_s: true_peak.slip_velocity,
                        true_peak_mu: true_peak.mu,
                        wheel_locked: locked,
                    },
                );
                recorder.sensors(
                    t,
                    &SensorSample {
                        speed_m_s: measured.speed,
                        wheel_speed_rad_s: measured.wheel_speed,
                        slip_m_s: measured_slip,
                    },
                );
                recorder.controller(
                    t,
                    &ControllerSample {
                        s_m_s: d.sliding_variable,
                        desired_s_dot_m_s2: d.desired_rate,
                        u_sw_m_s2: d.switching_term,
                        reference_m_s: reference,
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
                    },
                );
                recorder.track(
                    t,
                    &TrackSample {
                        segment: track.segment as u32,
                        transition_weight: track.surface.weight,
                        curve_radius_m: track.curve_radius.unwrap_or(0.0),
                        curve_resistance_n: track.curve_resistance,
                    },
                );
                self.advance_ideal(h, weight, stop_speed);

                if self.state.speed <= stop_speed {
                    stop_reason = StopReason::Standstill;
                    break;
                }
                if step >= max_steps {
                    break;
                }
                let percent = step * 100 / max_steps.max(1);
                if percent > last_progress {
                    last_progress = percent;
                    progress(percent as f64 / 100.0);
                }
            }
            let applied = self.actuator.update(command, dt);
            self.state = self.plant.step(
                &self.state,
                &PlantInput {
                    brake_torque: applied,
                    curve_resistance: track.curve_resistance,
                    surface: &track.surface,
                },
                dt,
            );
            step += 1;
            self.sensors.observe(step as f64 * dt, dt, &self.state);
        }
        progress(1.0);

        fit_error.push(self.fit_error(last_segment, &self.unit.curve(), &last_surface));
        close_convergence(&mut convergence, in_band_since);
        // Finish the ideal brake's stop if the real one stopped first.
        if stop_reason == StopReason::Standstill {
            let mut guard = 0;
            while self.ideal.stopped_at.is_none() && guard < 10_000_000 {
                self.advance_ideal(h, weight, stop_speed);
                guard += 1;
            }
        }
        let mut metrics = acc.finish(t);
        metrics.convergence = convergence;
        metrics.fit_error = fit_error;
        metrics.rejected_samples = rejected_total;
        metrics.distance_m = self.state.position - raw.initial.position_m;
        metrics.final_speed_m_s = self.state.speed;
        if stop_reason == StopReason::Standstill {
            metrics.stopping_distance_m = Some(metrics.distance_m);
            metrics.stopping_time_s = Some(t);
            if let Some(d_ideal) = self.ideal.stopped_at {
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

    /// Mean of (μ̂ − μ)² over v_s ∈ [0, v_s*] at 200 points (SPEC §7.1).
    fn fit_error(
        &self,
        segment: usize,
        estimate: &DoubleExponential<f64>,
        surface: &Surface,
    ) -> FitError {
        let speed = self.state.speed;
        let peak = surface.peak(speed).slip_velocity.max(1e-3);
        let n = 200;
        let mut sum = 0.0;
        for i in 0..n {
            let v = peak * f64::from(i) / f64::from(n - 1);
            let e = estimate.mu(v) - surface.mu(v, speed);
            sum += e * e;
        }
        FitError {
            segment,
            surface: self.scenario.track.surfaces[segment].name.clone(),
            mean_squared_error: sum / f64::from(n),
        }
    }

    /// Advances the ideal brake by one control period `h` [s], exactly for a
    /// deceleration held over the period (evaluated at its start): with
    /// d = (μ*·m·g + f + W)/m, x += v·h − d·h²/2 and v −= d·h, and the stop
    /// at the stop speed placed inside the period where v reaches it. On a
    /// track whose surfaces change at whole periods and without resistance
    /// this is the exact piecewise-constant-deceleration stop.
    fn advance_ideal(&mut self, h: f64, weight: f64, stop_speed: f64) {
        let ideal = &mut self.ideal;
        if ideal.stopped_at.is_some() {
            return;
        }
        let w = &self.plant.wheelset;
        let time = ideal.periods as f64 * h;
        let state = self.scenario.track.state(
            &mut ideal.cursor,
            time,
            ideal.position,
            w.train_length_m,
            weight,
        );
        let peak = state.surface.peak(ideal.speed).mu;
        let force =
            peak * weight + self.plant.resistance.force(ideal.speed) + state.curve_resistance;
        let deceleration = force / w.mass_kg;
        let next = ideal.speed - deceleration * h;
        if next <= stop_speed && deceleration > 0.0 {
            let tau = ((ideal.speed - stop_speed) / deceleration).clamp(0.0, h);
            ideal.position += ideal.speed * tau - 0.5 * deceleration * tau * tau;
            ideal.speed = stop_speed;
            ideal.stopped_at = Some(ideal.position - self.scenario.settings.initial.position_m);
        } else {
            ideal.position += ideal.speed * h - 0.5 * deceleration * h * h;
            ideal.speed = next;
        }
        ideal.periods += 1;
    }
}

/// The anti-slip unit of `scenario`: its estimator and controller tables,
/// and the reference shaper (`[reference]`) at the control period.
pub fn unit_config(scenario: &Scenario) -> UnitConfig<f64> {
    let raw = &scenario.settings;
    UnitConfig {
        estimator: raw.estimator,
        reference: ReferenceShaperConfig {
            period: raw.controller.period,
            rate_limit: raw.reference.rate_limit_m_s2,
            time_constant: raw.reference.time_constant_s,
        },
        controller: raw.controller,
    }
}

fn close_convergence(convergence: &mut [Convergence], in_band_since: Option<f64>) {
    if let (Some(last), Some(since)) = (convergence.last_mut(), in_band_since) {
        last.settle_time_s = Some((since - last.change_time_s).max(0.0));
    }
}

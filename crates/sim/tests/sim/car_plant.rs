//! The plant API (`CarPlant`, issue 22): an outside loop driving the
//! simulated car reproduces `run`, and a controller that reports nothing
//! gets the plant's metrics with the controller's own absent.

use antislip_car::CarUnit;
use antislip_sim::{
    CarPlant, MemoryRecorder, Metrics, NullRecorder, OutsideReply, PlantError, Reply, RunResult,
    Scenario, StopReason, run,
};

use crate::common::scenario;

/// The loop of the plant API's documentation, with `control` answering
/// each period.
fn drive(
    plant: &mut CarPlant<'_>,
    recorder: &mut MemoryRecorder,
    mut control: impl FnMut(&mut CarPlant<'_>, &mut MemoryRecorder),
) {
    while plant.stopped().is_none() {
        control(plant, recorder);
        if plant.stopped().is_some() {
            break;
        }
        for _ in 0..plant.steps_per_period() {
            plant.step().expect("a step after the period was actuated");
        }
    }
}

/// `run` of `s`, with its log.
fn reference(s: &Scenario) -> (RunResult, MemoryRecorder) {
    let mut log = MemoryRecorder::default();
    let result = run(s, &mut log);
    (result, log)
}

/// The car unit `Scenario::car` describes.
fn car(s: &Scenario) -> Box<CarUnit<f64>> {
    Box::new(CarUnit::new(*s.car()).expect("a validated car"))
}

/// Every plant-side log stream (what an outside controller cannot change)
/// of `a` and `b` are equal.
fn assert_plant_logs_equal(a: &MemoryRecorder, b: &MemoryRecorder) {
    assert_eq!(a.axles.len(), b.axles.len());
    assert_eq!(a.track, b.track);
    for (x, y) in a.axles.iter().zip(&b.axles) {
        assert_eq!(x.plant, y.plant);
        assert!(!x.plant.is_empty());
    }
    let pos = |r: &MemoryRecorder| -> Vec<(f64, f64, f64, f64)> {
        r.vehicle
            .iter()
            .map(|(t, v)| (*t, v.position_m, v.speed_m_s, v.adhesion_force_n))
            .collect()
    };
    assert_eq!(pos(a), pos(b));
}

/// The in-process path through the API (the simulator's car unit and its
/// oracles, `control_in_process`) driven by an outside loop gives `run`'s
/// result and log exactly: shipped scenarios with the ideal measurement
/// (an oracle), with valves and cylinders, with a tacho fault.
#[test]
fn an_outside_loop_with_the_unit_reproduces_run() {
    for s in [
        scenario("paper-curves", &[]),
        scenario(
            "metro-4-low-adhesion-pneumatic",
            &[("simulation.duration_s", "12.0")],
        ),
        scenario(
            "metro-4-tacho-dropout-kalman",
            &[("simulation.duration_s", "20.0")],
        ),
    ] {
        let (expected, expected_log) = reference(&s);
        let mut plant = CarPlant::new(&s);
        let mut unit = car(&s);
        let mut log = MemoryRecorder::default();
        drive(&mut plant, &mut log, |p, rec| {
            let _out = p.control_in_process(&mut unit, rec).expect("a period");
        });
        let result = plant.finish();
        assert_eq!(result, expected, "{}", s.settings().name);
        assert!(result.absent_metrics.is_empty());
        assert_eq!(log.vehicle, expected_log.vehicle);
        assert_eq!(log.speed, expected_log.speed);
        assert_eq!(log.track, expected_log.track);
        assert_eq!(log.axles.len(), expected_log.axles.len());
        for (a, b) in log.axles.iter().zip(&expected_log.axles) {
            assert_eq!(a.plant, b.plant);
            assert_eq!(a.sensors, b.sensors);
            assert_eq!(a.estimator, b.estimator);
            assert_eq!(a.controller, b.controller);
        }
    }
}

/// The scenarios of the outside runs: shipped ones with the wheel-side
/// measurement (the ideal one is an oracle an outside controller cannot
/// have), shortened.
fn outside_scenarios() -> Vec<Scenario> {
    vec![
        scenario("noisy-sensors-16ms", &[]),
        scenario(
            "metro-4-low-adhesion-pneumatic",
            &[
                ("simulation.duration_s", "12.0"),
                ("estimator.measurement.side", "\"wheel\""),
            ],
        ),
        scenario(
            "metro-4-tacho-dropout-kalman",
            &[
                ("simulation.duration_s", "20.0"),
                ("estimator.measurement.side", "\"wheel\""),
            ],
        ),
    ]
}

/// antislip's car unit as an outside controller (no oracle, one unit
/// after the other), reporting everything it has through `OutsideReply`:
/// every metric equals the in-process run's bit for bit, and the plant's
/// log too.
#[test]
fn an_outside_unit_reporting_everything_reproduces_run() {
    for s in outside_scenarios() {
        let (expected, expected_log) = reference(&s);
        let mut plant = CarPlant::outside(&s).expect("no oracle");
        let mut unit = car(&s);
        let mut log = MemoryRecorder::default();
        let mut periods = 0u64;
        drive(&mut plant, &mut log, |p, rec| {
            let input = p.sense();
            let out = unit.update(&input);
            let reply = OutsideReply::from_car_output(&out);
            p.actuate(Reply::Outside(&reply), rec).expect("a period");
            periods += 1;
        });
        let result = plant.finish();
        assert_eq!(result, expected, "{}", s.settings().name);
        assert!(periods > 100, "{periods} periods");
        assert_plant_logs_equal(&log, &expected_log);
    }
}

/// A controller that answers with commands only (the car unit's torques,
/// nothing reported): the plant's metrics are equal, the controller's own
/// are absent — 0, named in `absent_metrics` and in a warning.
#[test]
fn an_outside_controller_reporting_nothing_gets_the_plant_metrics_only() {
    for s in outside_scenarios() {
        let (expected, _) = reference(&s);
        let mut plant = CarPlant::outside(&s).expect("no oracle");
        let mut unit = car(&s);
        let mut log = MemoryRecorder::default();
        drive(&mut plant, &mut log, |p, rec| {
            let input = p.sense();
            let out = unit.update(&input);
            let reply = OutsideReply::commands(out.torque_commands_n_m, out.demand_torques_n_m);
            p.actuate(Reply::Outside(&reply), rec).expect("a period");
        });
        let result = plant.finish();
        let name = &s.settings().name;
        assert_eq!(result.stop_reason, expected.stop_reason, "{name}");
        assert_eq!(result.final_time_s, expected.final_time_s, "{name}");
        let (m, e) = (&result.metrics, &expected.metrics);
        // The plant's metrics: equal.
        let plant_side = |m: &Metrics| {
            (
                (
                    m.duration_s,
                    m.rms_error_to_optimum_m_s,
                    m.max_error_to_optimum_m_s,
                    m.tracking_rms_error_to_optimum_m_s,
                    m.tracking_start_s,
                    m.torque_total_variation_n_m,
                    m.torque_increment_sign_changes,
                ),
                (
                    m.adhesion_utilisation,
                    m.stopping_distance_m,
                    m.ideal_stopping_distance_m,
                    m.wheel_lock_time_s,
                    m.wheel_lock_time_above_cut_out_s,
                    m.max_slip_m_s,
                ),
            )
        };
        assert_eq!(plant_side(m), plant_side(e), "{name}");
        assert_eq!(
            (m.distance_m, m.final_speed_m_s, m.valve_switchings),
            (e.distance_m, e.final_speed_m_s, e.valve_switchings)
        );
        assert_eq!(m.vented_air_normal_litres, e.vented_air_normal_litres);
        for (a, b) in m.axles.iter().zip(&e.axles) {
            assert_eq!(a.adhesion_utilisation, b.adhesion_utilisation);
            assert_eq!(a.max_slip_m_s, b.max_slip_m_s);
            assert_eq!(a.rms_error_to_optimum_m_s, b.rms_error_to_optimum_m_s);
        }
        // The controller's: absent, and said so.
        let absent: Vec<&str> = result.absent_metrics.iter().map(String::as_str).collect();
        for key in [
            "rms_error_to_reference_m_s",
            "rms_optimum_estimate_error_m_s",
            "fit_error",
            "convergence",
            "controller_fallbacks",
            "rejected_samples",
            "speed_estimate_rms_error_m_s",
            "axles[].rms_optimum_estimate_error_m_s",
        ] {
            assert!(absent.contains(&key), "{name}: {key} not in {absent:?}");
        }
        assert_eq!(m.rms_error_to_reference_m_s, 0.0);
        assert_eq!(m.speed_estimate_rms_error_m_s, 0.0);
        assert!(m.fit_error.is_empty() && m.convergence.is_empty());
        // In-process they are there (so the test shows something went).
        assert!(e.rms_error_to_reference_m_s > 0.0 && e.speed_estimate_rms_error_m_s > 0.0);
        assert!(!e.fit_error.is_empty());
        assert!(
            result
                .warnings
                .iter()
                .any(|w| w.contains("did not report") && w.contains("fit_error")),
            "{:?}",
            result.warnings
        );
    }
}

/// Misuse and bad replies are errors that name what is wrong, never a
/// panic or a NaN in the plant.
#[test]
fn misuse_and_bad_replies_are_clear_errors() {
    let s = scenario("noisy-sensors-16ms", &[("simulation.duration_s", "0.1")]);
    let mut plant = CarPlant::outside(&s).expect("no oracle");
    let mut rec = NullRecorder;
    let reply = OutsideReply::commands([0.0; 8], [0.0; 8]);
    assert_eq!(
        plant.actuate(Reply::Outside(&reply), &mut rec),
        Err(PlantError::NotSensed { time_s: 0.0 })
    );
    assert_eq!(plant.step(), Err(PlantError::NotActuated { time_s: 0.0 }));
    let first = plant.sense();
    assert_eq!(
        plant.sense(),
        first,
        "a second sense gives the same reading"
    );
    let mut bad = reply;
    bad.torque_commands_n_m[0] = f64::NAN;
    let err = plant.actuate(Reply::Outside(&bad), &mut rec).unwrap_err();
    assert!(matches!(
        err,
        PlantError::BadCommand {
            what: "torque_commands_n_m",
            axle: 0,
            ..
        }
    ));
    assert!(
        err.to_string().contains("torque_commands_n_m[0] = NaN"),
        "{err}"
    );
    bad = reply;
    bad.demand_torques_n_m[0] = -1.0;
    assert!(plant.actuate(Reply::Outside(&bad), &mut rec).is_err());
    // Still pending: the good reply goes through.
    plant
        .actuate(Reply::Outside(&reply), &mut rec)
        .expect("sensed");
    let mut steps = 0;
    while plant.stopped().is_none() {
        for _ in 0..plant.steps_per_period() {
            plant.step().expect("actuated");
            steps += 1;
        }
        let _ = plant.sense();
        plant
            .actuate(Reply::Outside(&reply), &mut rec)
            .expect("sensed");
    }
    assert_eq!(plant.stopped(), Some(StopReason::TimeLimit));
    assert_eq!(steps as f64 * plant.dt_s(), plant.time_s());
    // The run ends at the first control period at or after the 0.1 s
    // limit (h = 16 ms: the 7th, 0.112 s), as `run` does.
    let (t, h) = (plant.time_s(), plant.period_s());
    assert!(t >= 0.1 - 1e-12 && t < 0.1 + h, "{t}");
    assert!(((t / h).round() * h - t).abs() < 1e-12, "{t}");
    assert_eq!(
        plant.step(),
        Err(PlantError::Stopped {
            reason: StopReason::TimeLimit
        })
    );
    let dt = plant.dt_s();
    let result = plant.finish();
    assert_eq!(result.final_time_s, steps as f64 * dt);
    assert_eq!(result.stop_reason, StopReason::TimeLimit);
}

/// A scenario that gives the brake control the plant's truth is refused
/// for an outside controller, naming the key.
#[test]
fn oracles_are_refused_for_an_outside_controller() {
    for (overrides, key) in [
        (
            &[("estimator.measurement.side", "\"ideal\"")][..],
            "estimator.measurement.side",
        ),
        (
            &[("reference.source", "\"true-optimum\"")][..],
            "reference.source",
        ),
        (
            &[("reference.adhesion_feedforward", "\"true-curve\"")][..],
            "reference.adhesion_feedforward",
        ),
    ] {
        let s = scenario("noisy-sensors-16ms", overrides);
        let err = CarPlant::outside(&s).err().expect("refused");
        assert!(matches!(err, PlantError::Oracle { key: k, .. } if k == key));
        assert!(err.to_string().starts_with(key), "{err}");
        assert!(err.to_string().contains("outside controller"), "{err}");
    }
}

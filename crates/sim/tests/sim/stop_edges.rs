//! Correctness at the edges of a stop (issue 12): curves that overlap in
//! time, the ideal brake's clock, a sliding wheel's friction, the end of a
//! stop, and the ideal-knowledge loop. Each test failed before its fix.

use antislip_adhesion::{AdhesionCurve, Preset};
use antislip_sim::{
    MemoryRecorder, Metrics, NullRecorder, Scenario, StopReason, curve_resistance, run,
};

use crate::common::scenario;

fn from_text(text: &str) -> Scenario {
    Scenario::from_toml(text, "<test>").unwrap_or_else(|e| panic!("{e}"))
}

fn metrics(s: &Scenario) -> Metrics {
    run(s, &mut NullRecorder).metrics
}

const WEIGHT: f64 = 8000.0 * 9.81;

/// Paper scenario B as it shipped before issue 12: two 300 m curves entered
/// at 2 s and 4 s, so the second is entered 27 m into the first one's arc.
const OLD_SCENARIO_B: &str = r#"
[simulation]
duration_s = 6.0
[[track.surface]]
start_s = 0.0
preset = "dry"
[[track.surface]]
start_s = 2.0
preset = "wet"
[[track.surface]]
start_s = 4.0
preset = "ice"
[estimator.measurement]
side = "ideal"
[[track.curve]]
start_s = 2.0
radius_m = 800.0
length_m = 300.0
[[track.curve]]
start_s = 4.0
radius_m = 400.0
length_m = 300.0
"#;

#[test]
fn a_new_curve_ends_the_previous_one_so_the_resistance_matches_the_radius() {
    let s = from_text(OLD_SCENARIO_B);
    let mut log = MemoryRecorder::default();
    let result = run(&s, &mut log);
    let w800 = curve_resistance(800.0, 300.0, 136.0, WEIGHT);
    let w400 = curve_resistance(400.0, 300.0, 136.0, WEIGHT);
    assert!((w400 - 117.72).abs() < 1e-9, "{w400}");
    for (t, sample) in &log.track {
        let (radius, resistance) = if *t < 2.0 {
            (0.0, 0.0)
        } else if *t < 4.0 {
            (800.0, w800)
        } else {
            // Before the fix both curves acted: 176.6 N with R = 400 m logged.
            (400.0, w400)
        };
        assert_eq!(sample.curve_radius_m, radius, "t = {t}");
        assert_eq!(sample.curve_resistance_n, resistance, "t = {t}");
    }
    // The second curve starts inside the first one's arc: impossible, and said.
    let overlap: Vec<_> = result
        .warnings
        .iter()
        .filter(|w| w.contains("overlap in position"))
        .collect();
    assert_eq!(overlap.len(), 1, "{:?}", result.warnings);
    assert!(
        overlap[0].contains("track.curve[1]") && overlap[0].contains("track.curve[0]"),
        "names both curves: {}",
        overlap[0]
    );
}

#[test]
fn position_started_curves_follow_the_same_rule() {
    // Adjacent curves by position: the head enters the second where the
    // first arc ends; the tail is still on the first, which the second ends.
    let text = OLD_SCENARIO_B
        .replace(
            "start_s = 2.0\nradius_m = 800.0\nlength_m = 300.0",
            "start_m = 30.0\nradius_m = 800.0\nlength_m = 20.0",
        )
        .replace(
            "start_s = 4.0\nradius_m = 400.0",
            "start_m = 50.0\nradius_m = 400.0",
        );
    let s = from_text(&text);
    let mut log = MemoryRecorder::default();
    let result = run(&s, &mut log);
    let w800 = curve_resistance(800.0, 20.0, 136.0, WEIGHT);
    let w400 = curve_resistance(400.0, 300.0, 136.0, WEIGHT);
    for ((t, track), (_, plant)) in log.track.iter().zip(&log.axles[0].plant) {
        let x = plant.position_m;
        let expected = if x < 30.0 {
            0.0
        } else if x < 50.0 {
            w800
        } else {
            w400
        };
        assert_eq!(track.curve_resistance_n, expected, "t = {t}, x = {x}");
    }
    assert!(
        !result.warnings.iter().any(|w| w.contains("overlap")),
        "{:?}",
        result.warnings
    );
}

#[test]
fn the_shipped_scenario_b_is_geometrically_possible() {
    let s = scenario("paper-curves", &[]);
    let mut log = MemoryRecorder::default();
    let result = run(&s, &mut log);
    assert!(
        !result.warnings.iter().any(|w| w.contains("overlap")),
        "{:?}",
        result.warnings
    );
    let w800 = curve_resistance(800.0, 27.0, 136.0, WEIGHT);
    assert!((w800 - 11.69).abs() < 0.01, "{w800}");
    let at = |time: f64| {
        log.track
            .iter()
            .find(|(t, _)| (*t - time).abs() < 1e-9)
            .map(|(_, s)| (s.curve_radius_m, s.curve_resistance_n))
            .expect("sample")
    };
    assert_eq!(at(3.0), (800.0, w800));
    assert_eq!(
        at(5.0),
        (400.0, curve_resistance(400.0, 300.0, 136.0, WEIGHT))
    );
}

/// Dry → wet → ice at 2 s and 4 s without running resistance: the ideal
/// brake decelerates at μ*·g, piecewise constant, so its stop has a closed
/// form.
#[test]
fn the_ideal_stop_is_the_exact_piecewise_constant_deceleration_stop() {
    let s = scenario(
        "paper-straight",
        &[
            ("simulation.duration_s", "120"),
            ("resistance.constant_n", "0"),
            ("resistance.linear_n_per_m_s", "0"),
            ("resistance.quadratic_n_per_m2_s2", "0"),
        ],
    );
    let m = metrics(&s);
    let g = 9.81;
    let [d1, d2, d3] =
        [Preset::Dry, Preset::Wet, Preset::Ice].map(|p| p.curve::<f64>().peak().mu * g);
    let (v0, stop) = (20.0, 0.1);
    let v2 = v0 - 2.0 * d1;
    let v4 = v2 - 2.0 * d2;
    let x2 = v0 * 2.0 - d1 * 2.0;
    let x4 = x2 + v2 * 2.0 - d2 * 2.0;
    let exact = x4 + (v4 * v4 - stop * stop) / (2.0 * d3);
    let ideal = m.ideal_stopping_distance_m.expect("the run stopped");
    // Before the fix (clock accumulated `time += h`, semi-implicit Euler):
    // 0.1 m short.
    assert!(
        (ideal - exact).abs() < 1e-9 * exact,
        "ideal {ideal} m, exact {exact} m"
    );
    let d = m.stopping_distance_m.expect("stopped");
    assert_eq!(m.stopping_distance_extension, Some((d - ideal) / ideal));
}

#[test]
fn the_default_ideal_stop_of_scenario_a_is_335_94_m() {
    // The issue's exact answer for the same model (with resistance).
    let m = metrics(&scenario(
        "paper-straight",
        &[("simulation.duration_s", "120")],
    ));
    let ideal = m.ideal_stopping_distance_m.expect("stopped");
    assert!((ideal - 335.94).abs() < 0.005, "{ideal}");
}

#[test]
fn a_sliding_wheel_keeps_the_floor_friction() {
    let s = scenario("no-anti-slip-ice", &[]);
    let mut log = MemoryRecorder::default();
    let m = run(&s, &mut log).metrics;
    let ice = Preset::Ice.curve::<f64>().peak().mu;
    // Locked from 1.81 s (the scenario's comment says so).
    let first_lock = log.axles[0]
        .plant
        .iter()
        .find(|(_, p)| p.wheel_locked)
        .map(|(t, _)| *t)
        .expect("the wheel locks");
    assert!((first_lock - 1.81).abs() < 0.005, "{first_lock}");
    assert!((m.wheel_lock_time_s - (4.0 - first_lock)).abs() < 0.01);
    let (_, end) = log.axles[0].plant.last().expect("samples");
    // Before the fix μ(14 m/s) = 5e-5: no friction while sliding.
    assert!(
        (end.mu - 0.4 * ice).abs() < 0.005 * ice,
        "μ {} against the floor {}",
        end.mu,
        0.4 * ice
    );
    // The car decelerates at (A·μ*·m·g + f)/m while the wheel slides: the
    // speed change over the last second against the forces (momentum).
    let window: Vec<_> = log.vehicle.iter().filter(|(t, _)| *t >= 3.0).collect();
    let (t0, p0) = window[0];
    let (t1, p1) = window[window.len() - 1];
    let mean_force: f64 = window
        .iter()
        .map(|(_, v)| v.adhesion_force_n + v.running_resistance_n)
        .sum::<f64>()
        / window.len() as f64;
    let deceleration = (p0.speed_m_s - p1.speed_m_s) / (t1 - t0);
    assert!(
        (deceleration - mean_force / 8000.0).abs() < 1e-3 * deceleration,
        "{deceleration} vs {}",
        mean_force / 8000.0
    );
    assert!(
        deceleration > 0.12,
        "{deceleration} m/s² (0.018 without a floor)"
    );
}

#[test]
fn with_a_floor_the_baselines_stop_in_a_realistic_distance() {
    // No anti-slip on ice to standstill: the sliding car stops within
    // about twice the ideal distance (without the floor: never, within 200 s).
    let none = metrics(&scenario(
        "no-anti-slip-ice",
        &[("simulation.duration_s", "200")],
    ));
    let extension = none.stopping_distance_extension.expect("stops");
    assert!((0.8..1.5).contains(&extension), "{extension}");
    // The rule-based WSP releases the wheel and it spins up again: no lock
    // above the cut-out, and a far shorter stop than without protection.
    let rule = metrics(&scenario(
        "no-anti-slip-ice",
        &[
            ("simulation.duration_s", "200"),
            ("controller.kind", "rule-based"),
        ],
    ));
    assert_eq!(rule.wheel_lock_time_above_cut_out_s, 0.0);
    assert!(rule.stopping_distance_extension.expect("stops") < 0.2);
}

#[test]
fn no_law_locks_the_wheel_above_the_cut_out_when_scenario_a_runs_to_standstill() {
    for (kind, discretisation) in [
        ("stsmc", "implicit"),
        ("stsmc", "explicit"),
        ("smc", "implicit"),
        ("smc", "explicit"),
        ("rule-based", "implicit"),
    ] {
        let s = scenario(
            "paper-straight",
            &[
                ("simulation.duration_s", "120"),
                ("controller.kind", kind),
                ("controller.discretisation", discretisation),
            ],
        );
        let result = run(&s, &mut NullRecorder);
        assert_eq!(
            result.stop_reason,
            StopReason::Standstill,
            "{kind} {discretisation}"
        );
        let m = result.metrics;
        assert!(
            m.wheel_lock_time_above_cut_out_s < 0.5,
            "{kind} {discretisation}: locked {} s above the cut-out",
            m.wheel_lock_time_above_cut_out_s
        );
        // Below the cut-out the demand applies and the wheel may lock: that
        // is counted in the total only.
        assert!(m.wheel_lock_time_s >= m.wheel_lock_time_above_cut_out_s);
    }
    // The paper-faithful setting (no low-speed rule) locks the wheel for the
    // last seconds of the stop, as every law did before the rule.
    let faithful = metrics(&scenario(
        "paper-straight",
        &[
            ("simulation.duration_s", "120"),
            ("controller.low_speed.cut_out_speed_m_s", "0"),
            ("controller.low_speed.max_slip_ratio", "1"),
        ],
    ));
    assert!(
        faithful.wheel_lock_time_s > 4.0,
        "{}",
        faithful.wheel_lock_time_s
    );
}

#[test]
fn the_ideal_knowledge_loop_tracks_the_optimum_best() {
    let tracking = |source: &str, feedforward: &str| {
        metrics(&scenario(
            "paper-straight",
            &[
                ("reference.source", source),
                ("reference.adhesion_feedforward", feedforward),
            ],
        ))
        .tracking_rms_error_to_optimum_m_s
    };
    let estimated = tracking("estimator", "estimated-curve");
    let ideal_reference = tracking("true-optimum", "estimated-curve");
    let ideal_knowledge = tracking("true-optimum", "true-curve");
    // Measured: 0.0048, 0.0018, 0.0012 m/s.
    assert!(
        ideal_reference < 0.5 * estimated,
        "{ideal_reference} {estimated}"
    );
    assert!(
        ideal_knowledge < 0.8 * ideal_reference,
        "{ideal_knowledge} {ideal_reference}"
    );
}

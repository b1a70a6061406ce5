//! Pneumatic brake actuation in the closed loop (model §11): the 4-axle car
//! stops on valves; the vented air, the valve switchings and the watchdog
//! recounted from the log against the metrics; bogie valves; the ideal
//! actuation unchanged.

use std::sync::OnceLock;

use antislip_adhesion::Real;

use antislip_sim::{Actuation, MemoryRecorder, NullRecorder, RunResult, Scenario, StopReason, run};

use crate::common::{path, scenario};

/// The shipped file `name` with `extra` TOML appended.
fn with_text(name: &str, extra: &str) -> Scenario {
    let text = std::fs::read_to_string(path(name)).expect("readable");
    Scenario::from_toml(&format!("{text}\n{extra}\n"), &format!("{name}+extra"))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn run_logged(s: &Scenario) -> (RunResult, MemoryRecorder) {
    let mut log = MemoryRecorder::default();
    let result = run(s, &mut log);
    (result, log)
}

/// The shipped per-axle pneumatic scenario, run once for every test.
fn per_axle() -> &'static (RunResult, MemoryRecorder) {
    static RUN: OnceLock<(RunResult, MemoryRecorder)> = OnceLock::new();
    RUN.get_or_init(|| run_logged(&scenario("metro-4-low-adhesion-pneumatic", &[])))
}

/// The shipped bogie-valve scenario, run once.
fn per_bogie() -> &'static (RunResult, MemoryRecorder) {
    static RUN: OnceLock<(RunResult, MemoryRecorder)> = OnceLock::new();
    RUN.get_or_init(|| run_logged(&scenario("metro-4-low-adhesion-pneumatic-bogie", &[])))
}

fn pneumatic(s: &Scenario) -> antislip_sim::PneumaticActuation {
    match s.actuation() {
        Actuation::Pneumatic(p) => *p,
        Actuation::Ideal => panic!("{} is not pneumatic", s.name()),
    }
}

const APPLY: u8 = 0;
const HOLD: u8 = 1;
const VENT: u8 = 2;

#[test]
fn the_pneumatic_scenarios_are_the_kalman_car_with_valves() {
    let kalman = scenario("metro-4-low-adhesion-kalman", &[]);
    for (name, valves_per) in [
        ("metro-4-low-adhesion-pneumatic", "axle"),
        ("metro-4-low-adhesion-pneumatic-bogie", "bogie"),
    ] {
        let shipped = scenario(name, &[]);
        let built = with_text(
            "metro-4-low-adhesion-kalman",
            &format!("[actuation]\nkind = \"pneumatic\"\nvalves_per = \"{valves_per}\""),
        );
        let strip = |s: &Scenario| {
            let mut settings = s.settings().clone();
            settings.name.clear();
            settings.description.clear();
            toml::to_string(&settings).expect("serialisable")
        };
        assert_eq!(strip(&shipped), strip(&built), "{name}");
        assert_ne!(strip(&shipped), strip(&kalman), "{name}");
        // every default resolved and shown
        let a = shipped.settings().actuation;
        assert!(a.band_n_m.is_some() && a.cylinder.is_some(), "{a:?}");
    }
}

#[test]
fn pneumatic_valves_stop_the_metro_car_and_lock_no_wheel_while_the_wsp_is_active() {
    let (result, log) = per_axle();
    let m = &result.metrics;
    assert_eq!(result.stop_reason, StopReason::Standstill, "{m:#?}");
    assert_eq!(m.watchdog_trips, 0);
    // The valves work: every axle modulates (and vents air) on this rail.
    for (i, a) in m.axles.iter().enumerate() {
        assert!(a.valve_switchings > 100, "axle {}: {a:?}", i + 1);
        assert!(a.vented_air_normal_litres > 10.0, "axle {}: {a:?}", i + 1);
    }
    let extension = m.stopping_distance_extension.expect("stopped");
    assert!(
        extension.is_finite() && extension > 0.0 && extension < 0.05,
        "{extension}"
    );
    // No wheel locks above the cut-out speed (1 m/s), neither while its
    // unit controls the slip nor at the end of the stop: the units cut out
    // on the reference-speed estimator's upper bound of v (v̂ + 3·σ_v), so
    // the dead-reckoned v̂ running low there no longer cuts them out while
    // the car still runs above the cut-out.
    let cut_out = s_cut_out(&scenario("metro-4-low-adhesion-pneumatic", &[]));
    for (i, axle) in log.axles.iter().enumerate() {
        for ((t, p), (_, c)) in axle.plant.iter().zip(&axle.controller) {
            assert!(
                !(p.wheel_locked && p.speed_m_s > cut_out),
                "axle {} locked at {t} s, v = {} m/s, unit cut out: {}",
                i + 1,
                p.speed_m_s,
                c.cut_out
            );
        }
    }
    assert_eq!(m.wheel_lock_time_above_cut_out_s, 0.0, "{m:#?}");
}

fn s_cut_out(s: &Scenario) -> f64 {
    s.controller().low_speed.cut_out_speed
}

#[test]
fn bogie_valves_on_identical_axles_give_the_per_axle_stop_with_half_the_valves() {
    // The two axles of each bogie of this car see the same rail, load and
    // sensors, so their commands are equal: a shared valve gives each the
    // same pressure as its own valve would, bit for bit.
    let ((a, log_a), (b, log_b)) = (per_axle(), per_bogie());
    for (i, (x, y)) in log_a.axles.iter().zip(&log_b.axles).enumerate() {
        assert_eq!(
            format!("{:?}", x.plant),
            format!("{:?}", y.plant),
            "axle {}",
            i + 1
        );
    }
    assert_eq!(a.metrics.stopping_distance_m, b.metrics.stopping_distance_m);
    assert_eq!(
        a.metrics.vented_air_normal_litres,
        b.metrics.vented_air_normal_litres
    );
    assert_eq!(a.metrics.valve_switchings, 2 * b.metrics.valve_switchings);
}

/// Checks the logged pressures of every axle against model §11's closed
/// form over each control period (hold: the same bits; vent and apply: the
/// exponentials, with p_c from the logged demand), and returns each axle's
/// vented air recounted from the log: Σ over vent periods of
/// 1000·V·(p_k − p_(k+1))/p_n, p_n = 101 325 Pa.
fn recount_vented_air(s: &Scenario, log: &MemoryRecorder, axles_per_valve: usize) -> Vec<f64> {
    let p = pneumatic(s);
    let c = p.modulator.cylinder;
    let h = s.controller().period;
    let mut air = Vec::new();
    for (i, axle) in log.axles.iter().enumerate() {
        let first_on_valve = i - i % axles_per_valve;
        let mut total = 0.0;
        for k in 0..axle.plant.len() - 1 {
            let (p0, p1) = (
                axle.plant[k].1.cylinder_pressure_pa,
                axle.plant[k + 1].1.cylinder_pressure_pa,
            );
            let valve = axle.controller[k].1.valve;
            // p_c: the smallest demand of the axles on the valve
            let demand = (first_on_valve..first_on_valve + axles_per_valve)
                .map(|j| log.axles[j].controller[k].1.demand_torque_n_m)
                .fold(f64::INFINITY, f64::min);
            let p_c = if demand > 0.0 {
                (c.return_spring_pressure_pa + demand / c.rigging_gain_n_m_per_pa)
                    .min(c.max_pressure_pa)
            } else {
                0.0
            };
            let expected = match valve {
                APPLY => p_c + (p0 - p_c) * Real::exp(-h / c.fill_time_constant_s),
                HOLD => p0,
                VENT => p0 * Real::exp(-h / c.vent_time_constant_s),
                other => panic!("valve code {other}"),
            };
            if valve == HOLD {
                assert_eq!(p1.to_bits(), p0.to_bits(), "axle {} period {k}", i + 1);
            }
            assert!(
                (p1 - expected).abs() < 1e-6,
                "axle {} period {k}: {p1} Pa, closed form {expected} Pa (valve {valve})",
                i + 1
            );
            if valve == VENT {
                total += 1000.0 * c.volume_m3 * (p0 - p1) / 101_325.0;
            }
        }
        air.push(total);
    }
    air
}

#[test]
fn vented_air_is_the_closed_form_over_the_logged_pressures() {
    for (name, (result, log), per) in [
        ("metro-4-low-adhesion-pneumatic", per_axle(), 1),
        ("metro-4-low-adhesion-pneumatic-bogie", per_bogie(), 2),
    ] {
        let s = scenario(name, &[]);
        let air = recount_vented_air(&s, log, per);
        let m = &result.metrics;
        for (i, (a, &recounted)) in m.axles.iter().zip(&air).enumerate() {
            let metric = a.vented_air_normal_litres;
            assert!(
                (metric - recounted).abs() <= 1e-9 * recounted.max(1.0),
                "{name} axle {}: metric {metric} NL, from the log {recounted} NL",
                i + 1
            );
        }
        let total: f64 = air.iter().sum();
        assert!(
            (m.vented_air_normal_litres - total).abs() <= 1e-9 * total,
            "{name}: {} NL against {total} NL",
            m.vented_air_normal_litres
        );
        assert!(total > 1.0, "{name}: {total} NL");
    }
}

/// Valve state changes in one axle's log, counting from the reset state
/// (apply).
fn logged_switchings(log: &MemoryRecorder, i: usize) -> u64 {
    let mut last = APPLY;
    let mut count = 0;
    for (_, c) in &log.axles[i].controller {
        count += u64::from(c.valve != last);
        last = c.valve;
    }
    count
}

#[test]
fn valve_switchings_are_the_logged_state_changes() {
    let (result, log) = per_axle();
    let m = &result.metrics;
    let mut total = 0;
    for (i, a) in m.axles.iter().enumerate() {
        assert_eq!(
            a.valve_switchings,
            logged_switchings(log, i),
            "axle {}",
            i + 1
        );
        total += a.valve_switchings;
    }
    assert_eq!(m.valve_switchings, total);
}

#[test]
fn bogie_valves_give_both_axles_of_a_bogie_the_same_state_and_pressure() {
    let (result, log) = per_bogie();
    let m = &result.metrics;
    assert_eq!(result.stop_reason, StopReason::Standstill, "{m:#?}");
    let mut bogies_differ = false;
    for k in 0..log.axles[0].plant.len() {
        let valve = |i: usize| log.axles[i].controller[k].1.valve;
        let pressure = |i: usize| log.axles[i].plant[k].1.cylinder_pressure_pa.to_bits();
        for (a, b) in [(0, 1), (2, 3)] {
            assert_eq!(
                valve(a),
                valve(b),
                "period {k}, axles {} and {}",
                a + 1,
                b + 1
            );
            assert_eq!(pressure(a), pressure(b), "period {k}");
        }
        bogies_differ |= valve(0) != valve(2);
    }
    // Two valve units, not one: the bogies do not always agree.
    assert!(bogies_differ);
    for (a, b) in [(0, 1), (2, 3)] {
        assert_eq!(m.axles[a].valve_switchings, m.axles[b].valve_switchings);
        assert_eq!(m.axles[a].valve_switchings, logged_switchings(log, a));
    }
    // The car counts each valve unit once.
    assert_eq!(
        m.valve_switchings,
        m.axles[0].valve_switchings + m.axles[2].valve_switchings
    );
    assert!(m.axles[0].valve_switchings > 10, "{:?}", m.axles[0]);
}

#[test]
fn a_stuck_release_command_trips_the_watchdog_after_exactly_the_failsafe_time() {
    let start_s = 6.0;
    let s = with_text(
        "metro-4-low-adhesion-pneumatic",
        &format!("[[faults]]\nkind = \"stuck-release-command\"\naxle = 2\nstart_s = {start_s}"),
    );
    let p = pneumatic(&s);
    let h = s.controller().period;
    let failsafe = (p.modulator.failsafe_time_s / h).round() as usize; // 7000
    let dwell = (p.modulator.minimum_dwell_s / h).round() as usize; // 10
    let (result, log) = run_logged(&s);
    let axle = &log.axles[1].controller;
    let fault = axle
        .iter()
        .position(|(t, _)| *t >= start_s)
        .expect("the fault starts inside the run");
    let vent = (fault..axle.len())
        .find(|&k| axle[k].1.valve == VENT)
        .expect("the stuck command vents");
    assert!(
        vent - fault < dwell,
        "vent from period {vent}, fault at {fault}"
    );
    // The vent may have begun before the fault (the unit was releasing):
    // the watchdog counts from the start of the run of vent periods.
    let mut first = vent;
    while axle[first - 1].1.valve == VENT {
        first -= 1;
    }
    // Vent for exactly the fail-safe time, then apply, locked out to the end.
    for (k, (t, c)) in axle.iter().enumerate().take(first + failsafe).skip(first) {
        assert_eq!(c.valve, VENT, "period {k} (t = {t} s)");
        assert!(!c.valve_lockout);
    }
    let trip = first + failsafe;
    assert!(trip < axle.len(), "the run ended before the watchdog");
    for (k, (_, c)) in axle.iter().enumerate().skip(trip) {
        assert_eq!(c.valve, APPLY, "period {k}");
        assert!(c.valve_lockout, "period {k}");
    }
    let m = &result.metrics;
    assert_eq!(m.axles[1].watchdog_trips, 1);
    assert_eq!(m.watchdog_trips, 1);
    for i in [0, 2, 3] {
        assert_eq!(m.axles[i].watchdog_trips, 0, "axle {}", i + 1);
        assert!(
            log.axles[i]
                .controller
                .iter()
                .all(|(_, c)| !c.valve_lockout)
        );
    }
    // The vented cylinder was empty when the watchdog ended the vent.
    assert!(log.axles[1].plant[trip].1.cylinder_pressure_pa < 1.0);
}

#[test]
fn without_the_watchdog_a_stuck_release_command_vents_to_the_end() {
    let s = with_text(
        "metro-4-low-adhesion-pneumatic",
        "[[faults]]\nkind = \"stuck-release-command\"\naxle = 2\nstart_s = 6.0",
    );
    let s = s
        .with_overrides(&[
            antislip_sim::Override::from_cli("actuation.failsafe_time_s=inf").expect("valid"),
        ])
        .unwrap_or_else(|e| panic!("{e}"));
    let (result, log) = run_logged(&s);
    assert_eq!(result.metrics.watchdog_trips, 0);
    let last = log.axles[1].controller.last().expect("samples").1;
    assert_eq!(last.valve, VENT);
    assert!(
        log.axles[1]
            .plant
            .last()
            .expect("samples")
            .1
            .cylinder_pressure_pa
            < 1.0
    );
}

#[test]
fn ideal_actuation_is_the_default_and_unchanged() {
    let default = scenario("paper-straight", &[]);
    assert_eq!(*default.actuation(), Actuation::Ideal);
    let explicit = with_text("paper-straight", "[actuation]\nkind = \"ideal\"");
    let (a, log_a) = run_logged(&default);
    let (b, log_b) = run_logged(&explicit);
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    assert_eq!(format!("{:?}", log_a.axles), format!("{:?}", log_b.axles));
    // No valves, no air, no watchdog.
    let m = &a.metrics;
    assert_eq!((m.valve_switchings, m.watchdog_trips), (0, 0));
    assert_eq!(m.vented_air_normal_litres, 0.0);
    for (plant, controller) in log_a.axles[0].plant.iter().zip(&log_a.axles[0].controller) {
        assert_eq!(plant.1.cylinder_pressure_pa, 0.0);
        assert_eq!(
            (controller.1.valve, controller.1.valve_lockout),
            (APPLY, false)
        );
    }
    // The numbers of the simulator before actuation existed (commit
    // 4375933, `antislip run scenarios/paper-straight.toml --json`), bit
    // for bit.
    assert_eq!(m.distance_m.to_bits(), PAPER_STRAIGHT_DISTANCE_M.to_bits());
    assert_eq!(
        m.rms_error_to_optimum_m_s.to_bits(),
        PAPER_STRAIGHT_RMS_ERROR_TO_OPTIMUM_M_S.to_bits()
    );
    assert_eq!(
        m.torque_total_variation_n_m.to_bits(),
        PAPER_STRAIGHT_TORQUE_TOTAL_VARIATION_N_M.to_bits()
    );
}

// Printed by serde_json (shortest round trip), so these are the bits.
const PAPER_STRAIGHT_DISTANCE_M: f64 = 86.41105511968851;
const PAPER_STRAIGHT_RMS_ERROR_TO_OPTIMUM_M_S: f64 = 0.07030410423418727;
const PAPER_STRAIGHT_TORQUE_TOTAL_VARIATION_N_M: f64 = 46490.48365459992;

#[test]
fn bad_actuation_tables_name_the_line_the_key_and_the_range() {
    let base = std::fs::read_to_string(path("metro-4-low-adhesion-kalman")).expect("readable");
    let error = |extra: &str| {
        let text = format!("{base}\n{extra}\n");
        let e = Scenario::from_toml(&text, "bad.toml")
            .expect_err("must be refused")
            .to_string();
        let line = base.lines().count() + 2;
        (e, line)
    };
    let (e, _) = error("[actuation]\nkind = \"pneumatic\"\nband_n_m = -1.0");
    assert!(e.starts_with("bad.toml:"), "{e}");
    assert!(e.contains("actuation.band_n_m"), "{e}");
    assert!(e.contains(">= 0"), "{e}");
    let (e, line) = error("[actuation]\nband_n_m = 300.0");
    assert!(e.starts_with(&format!("bad.toml:{}:", line + 1)), "{e}");
    assert!(
        e.contains("actuation.band_n_m") && e.contains("kind"),
        "{e}"
    );
    let (e, _) = error("[actuation]\nkind = \"pneumatic\"\nband = 300.0");
    assert!(e.contains("unknown field `band`"), "{e}");
    let (e, _) = error("[actuation]\nkind = \"valves\"");
    assert!(
        e.contains("actuation.kind") && e.contains("pneumatic"),
        "{e}"
    );
    let (e, _) = error(
        "[actuation]\nkind = \"pneumatic\"\n[actuation.cylinder]\nreturn_spring_pressure_pa = 5e5",
    );
    assert!(
        e.contains("actuation.cylinder.return_spring_pressure_pa") && e.contains("max_pressure_pa"),
        "{e}"
    );
    let (e, _) = error("[actuation]\nkind = \"pneumatic\"\n[actuation.cylinder]\nvolume_m3 = 0.0");
    assert!(
        e.contains("actuation.cylinder.volume_m3") && e.contains("> 0"),
        "{e}"
    );
    let (e, _) = error("[actuation]\nkind = \"pneumatic\"\nminimum_dwell_s = 8.0");
    assert!(
        e.contains("actuation.minimum_dwell_s") && e.contains("failsafe_time_s"),
        "{e}"
    );
    let (e, _) = error("[actuation]\nkind = \"pneumatic\"\n[actuator]\ntime_constant_s = 0.02");
    assert!(
        e.contains("`actuator`") && e.contains("remove [actuator]"),
        "{e}"
    );
    let (e, _) = error("[actuation]\nkind = \"pneumatic\"\ncylinder = [1.0, 2.0]");
    assert!(
        e.contains("actuation.cylinder") && e.contains("table"),
        "{e}"
    );
    let (e, _) = error("[[faults]]\nkind = \"stuck-release-command\"\naxle = 5\nstart_s = 1.0");
    assert!(e.contains("faults[0].axle") && e.contains("1 to 4"), "{e}");
    // Partial tables take the pneumatic crate's defaults for the rest.
    let text = format!(
        "{base}\n[actuation]\nkind = \"pneumatic\"\nvalves_per = \"bogie\"\n[actuation.cylinder]\nvolume_m3 = 0.004\n"
    );
    let s = Scenario::from_toml(&text, "partial.toml").unwrap_or_else(|e| panic!("{e}"));
    let p = pneumatic(&s);
    assert_eq!(p.modulator.cylinder.volume_m3, 0.004);
    assert_eq!(p.modulator.cylinder.vent_time_constant_s, 0.1);
    assert_eq!(p.modulator.band_n_m, 200.0);
    assert_eq!(p.modulator.period_s, s.controller().period);
    assert_eq!(p.valves(s.vehicle()), vec![vec![0, 1], vec![2, 3]]);
    // A one-axle scenario takes valves too (and the default rest).
    let one = with_text("paper-straight", "[actuation]\nkind = \"pneumatic\"");
    let r = run(&one, &mut NullRecorder);
    assert!(r.metrics.valve_switchings > 0, "{:?}", r.metrics);
}

#[test]
fn the_model_pressure_source_follows_the_cylinder_it_models() {
    // The modulator's own model is the plant's cylinder stepped once per
    // period instead of at every plant step: the same pressures to
    // rounding, so the same valve decisions and the same run.
    let transducer = with_text("paper-straight", "[actuation]\nkind = \"pneumatic\"");
    let model = with_text(
        "paper-straight",
        "[actuation]\nkind = \"pneumatic\"\npressure_source = \"model\"",
    );
    let ((a, log_a), (b, log_b)) = (run_logged(&transducer), run_logged(&model));
    let (pa, pb) = (&log_a.axles[0], &log_b.axles[0]);
    assert_eq!(pa.plant.len(), pb.plant.len());
    let mut largest: f64 = 0.0;
    for (k, (x, y)) in pa.plant.iter().zip(&pb.plant).enumerate() {
        assert_eq!(
            pa.controller[k].1.valve, pb.controller[k].1.valve,
            "period {k}"
        );
        largest = largest.max((x.1.cylinder_pressure_pa - y.1.cylinder_pressure_pa).abs());
    }
    assert!(largest < 1e-6, "{largest} Pa");
    assert!(a.metrics.valve_switchings > 10);
    assert_eq!(a.metrics.valve_switchings, b.metrics.valve_switchings);
}

#[test]
fn a_stuck_release_command_releases_the_ideal_actuator_for_good() {
    let s = with_text(
        "paper-straight",
        "[[faults]]\nkind = \"stuck-release-command\"\naxle = 1\nstart_s = 1.0",
    );
    let (result, log) = run_logged(&s);
    let mut braked_before = false;
    for ((t, p), (_, c)) in log.axles[0].plant.iter().zip(&log.axles[0].controller) {
        if *t < 1.0 {
            braked_before |= p.applied_torque_n_m > 1000.0;
        } else if *t >= 1.0 + 1e-9 {
            // the unit keeps asking for torque; none reaches the axle
            assert_eq!(p.applied_torque_n_m, 0.0, "t = {t} s");
            assert!(c.command_torque_n_m > 0.0, "t = {t} s");
        }
    }
    assert!(braked_before);
    assert_eq!(result.metrics.watchdog_trips, 0);
}

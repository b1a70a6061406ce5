//! Closed-loop runs: determinism, the paper's scenario A comparison, and
//! every shipped scenario.

use antislip_sim::{MemoryRecorder, Metrics, NullRecorder, Scenario, StopReason, run};

use crate::common::scenario;

fn metrics(s: &Scenario) -> Metrics {
    run(s, &mut NullRecorder).metrics
}

#[test]
fn every_shipped_scenario_parses_and_runs() {
    let dir = format!("{}/../../scenarios", env!("CARGO_MANIFEST_DIR"));
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
            let result = run(&s, &mut NullRecorder);
            assert!(result.final_time_s > 0.0, "{}", path.display());
            assert!(
                result.metrics.rms_error_to_optimum_m_s.is_finite(),
                "{}",
                path.display()
            );
            count += 1;
        }
    }
    assert!(count >= 6, "found {count} scenarios");
}

#[test]
fn same_scenario_and_seed_give_the_same_bits_and_another_seed_other_noise() {
    let a = scenario("noisy-sensors-16ms", &[]);
    let mut first = MemoryRecorder::default();
    let mut second = MemoryRecorder::default();
    let r1 = run(&a, &mut first);
    let r2 = run(&a, &mut second);
    assert_eq!(format!("{:?}", r1), format!("{:?}", r2));
    assert_eq!(format!("{:?}", first.axles), format!("{:?}", second.axles));
    assert_eq!(
        format!("{:?}", first.vehicle),
        format!("{:?}", second.vehicle)
    );
    assert_eq!(format!("{:?}", first.track), format!("{:?}", second.track));

    let b = scenario("noisy-sensors-16ms", &[("seed", "8")]);
    let mut third = MemoryRecorder::default();
    run(&b, &mut third);
    let differ = first.axles[0]
        .sensors
        .iter()
        .zip(&third.axles[0].sensors)
        .filter(|(x, y)| x.1.speed_m_s != y.1.speed_m_s)
        .count();
    assert!(
        differ > first.axles[0].sensors.len() / 2,
        "another seed changes the noise ({differ} samples differ)"
    );
}

/// The paper's comparison (model §6), at its scenario A. Over the tracking
/// phase (after the approach, which the torque limit sets), implicit STSMC
/// holds its reference more closely than explicit SMC, with at least 100×
/// less torque total variation; explicit STSMC with the paper's gains
/// (k1 = 2000) holds it worse than explicit SMC. The estimated optimum
/// settles within 5 % of the truth in under 0.5 s after each change of
/// surface (the paper's claim).
#[test]
fn paper_scenario_a_implicit_stsmc_beats_explicit_smc_and_explicit_stsmc_does_worse() {
    let run_with = |kind: &str, discretisation: &str| {
        metrics(&scenario(
            "paper-straight",
            &[
                ("controller.kind", kind),
                ("controller.discretisation", discretisation),
            ],
        ))
    };
    let implicit_st = run_with("stsmc", "implicit");
    let explicit_smc = run_with("smc", "explicit");
    let explicit_st = run_with("stsmc", "explicit");
    for (name, m) in [
        ("implicit STSMC", &implicit_st),
        ("explicit SMC", &explicit_smc),
        ("explicit STSMC", &explicit_st),
    ] {
        eprintln!(
            "{name}: tracking RMS to reference {:.5} m/s, to the true optimum {:.5} m/s, RMS to the optimum {:.5} m/s, torque TV {:.0} N·m/s",
            m.tracking_rms_error_to_reference_m_s,
            m.tracking_rms_error_to_optimum_m_s,
            m.rms_error_to_optimum_m_s,
            m.torque_total_variation_per_s
        );
    }
    assert!(
        implicit_st.tracking_rms_error_to_reference_m_s
            < explicit_smc.tracking_rms_error_to_reference_m_s,
        "implicit STSMC holds its reference better"
    );
    assert!(
        implicit_st.torque_total_variation_per_s * 100.0
            <= explicit_smc.torque_total_variation_per_s,
        "TV: implicit STSMC {} vs explicit SMC {}",
        implicit_st.torque_total_variation_per_s,
        explicit_smc.torque_total_variation_per_s
    );
    assert!(
        explicit_st.tracking_rms_error_to_reference_m_s
            > explicit_smc.tracking_rms_error_to_reference_m_s,
        "explicit STSMC with k1 = 2000 holds its reference worse than explicit SMC"
    );
    assert!(
        explicit_st.torque_increment_sign_changes > 1000,
        "explicit STSMC chatters"
    );
    assert_eq!(implicit_st.convergence.len(), 2);
    for c in &implicit_st.convergence {
        let settle = c.settle_time_s.expect("the estimate settles");
        assert!(
            settle < 0.5,
            "settled {settle} s after the change at {} s",
            c.change_time_s
        );
    }
    assert_eq!(implicit_st.wheel_lock_time_s, 0.0);
    assert!(implicit_st.adhesion_utilisation > 0.98);
}

/// model §6's prototype setting: scenario A with the true optimum as the
/// (shaped) reference, so only the control laws differ. Implicit STSMC
/// tracks the true optimum with a smaller RMS error than explicit SMC and at
/// least 100× less torque total variation; explicit STSMC with the paper's
/// gains does worse than explicit SMC on both.
#[test]
fn with_an_ideal_reference_implicit_stsmc_tracks_the_true_optimum_best() {
    let run_with = |kind: &str, discretisation: &str| {
        metrics(&scenario(
            "paper-straight",
            &[
                ("reference.source", "true-optimum"),
                ("controller.kind", kind),
                ("controller.discretisation", discretisation),
            ],
        ))
    };
    let implicit_st = run_with("stsmc", "implicit");
    let explicit_smc = run_with("smc", "explicit");
    let explicit_st = run_with("stsmc", "explicit");
    assert!(implicit_st.rms_error_to_optimum_m_s < explicit_smc.rms_error_to_optimum_m_s);
    assert!(
        implicit_st.tracking_rms_error_to_optimum_m_s * 2.0
            < explicit_smc.tracking_rms_error_to_optimum_m_s
    );
    assert!(
        implicit_st.torque_total_variation_per_s * 100.0
            <= explicit_smc.torque_total_variation_per_s
    );
    assert!(explicit_st.rms_error_to_optimum_m_s > explicit_smc.rms_error_to_optimum_m_s);
    assert!(
        explicit_st.tracking_rms_error_to_optimum_m_s
            > explicit_smc.tracking_rms_error_to_optimum_m_s
    );
    assert!(explicit_st.torque_total_variation_per_s > explicit_smc.torque_total_variation_per_s);
}

#[test]
fn without_anti_slip_the_wheel_locks_on_ice_and_with_it_it_does_not() {
    let none = metrics(&scenario("no-anti-slip-ice", &[]));
    assert!(
        none.wheel_lock_time_s > 2.0,
        "locked {} s",
        none.wheel_lock_time_s
    );
    let protected = metrics(&scenario(
        "no-anti-slip-ice",
        &[("controller.kind", "stsmc")],
    ));
    assert_eq!(protected.wheel_lock_time_s, 0.0);
    assert!(protected.max_slip_m_s < 3.0);
}

#[test]
fn the_low_adhesion_stop_reaches_standstill_and_reports_the_extension() {
    let s = scenario("low-adhesion-stop-80kmh", &[]);
    let result = run(&s, &mut NullRecorder);
    assert_eq!(result.stop_reason, StopReason::Standstill);
    let m = result.metrics;
    let d = m.stopping_distance_m.unwrap();
    let ideal = m.ideal_stopping_distance_m.unwrap();
    assert!(
        d >= ideal * 0.99,
        "no brake beats the ideal one: {d} vs {ideal}"
    );
    let extension = m.stopping_distance_extension.unwrap();
    assert!(extension < 0.5, "extension {extension}");
}

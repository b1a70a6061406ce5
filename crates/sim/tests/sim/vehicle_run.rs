//! The four-axle car in closed loop (issue 14), checked against
//! independent truths from its log: the momentum balance of the body and of
//! every axle, the normal loads against the weight, the paper's strategy on
//! low adhesion with the Kalman reference speed, and every sensor fault of
//! model §10 (the car keeps braking and no axle locks above the cut-out, or
//! the estimator says it fell back).

use antislip_sim::{
    ControllerSample, EstimatorSample, MemoryRecorder, NullRecorder, PlantSample, Recorder,
    RunResult, Scenario, SensorSample, SpeedSample, StopReason, TrackSample, UnitPeriod,
    VehicleSample, run,
};

use crate::common::scenario;

/// The low-adhesion car from 12 m/s with the closed-form optimum search
/// (the same pipeline otherwise; fast enough for a debug-build test).
fn short_stop(extra: &[(&str, &str)]) -> Scenario {
    let mut o = vec![
        ("initial.speed_m_s", "12.0"),
        ("estimator.searcher.kind", "\"closed-form\""),
    ];
    o.extend_from_slice(extra);
    scenario("metro-4-low-adhesion-kalman", &o)
}

fn trapezoid(samples: &[(f64, f64)]) -> f64 {
    samples
        .windows(2)
        .map(|w| 0.5 * (w[1].0 - w[0].0) * (w[0].1 + w[1].1))
        .sum()
}

#[test]
fn momentum_of_the_body_and_of_each_axle_balance_over_a_logged_run() {
    // 3 % downhill, ideal speed, a curve: every force of (model §9) acts.
    let s = short_stop(&[
        ("speed_estimator.kind", "\"ideal\""),
        ("track.gradient", "[{ start_m = 0.0, grade = -0.03 }]"),
        ("simulation.duration_s", "12.0"),
    ]);
    let mut log = MemoryRecorder::default();
    run(&s, &mut log);
    let mass = s.vehicle().mass();
    let forces: Vec<(f64, f64)> = log
        .vehicle
        .iter()
        .map(|(t, v)| {
            (
                *t,
                v.adhesion_force_n
                    + v.running_resistance_n
                    + v.curve_resistance_n
                    + v.gravity_force_n,
            )
        })
        .collect();
    let (first, last) = (log.vehicle[0].1, log.vehicle.last().expect("samples").1);
    let impulse = trapezoid(&forces);
    let momentum = mass * (last.speed_m_s - first.speed_m_s);
    let rel = (momentum + impulse).abs() / impulse.abs();
    assert!(
        rel < 1e-3,
        "M·Δv = {momentum} N·s, −∫ΣF dt = {} N·s",
        -impulse
    );
    // Each axle: J·Δω = ∫(F_a·r − T_b) dt.
    for (i, axle) in log.axles.iter().enumerate() {
        let r = s.vehicle().radius(i);
        let spin: Vec<(f64, f64)> = axle
            .plant
            .iter()
            .map(|(t, p)| (*t, p.adhesion_force_n * r - p.applied_torque_n_m))
            .collect();
        let (w0, w1) = (
            axle.plant[0].1.wheel_speed_rad_s,
            axle.plant.last().expect("samples").1.wheel_speed_rad_s,
        );
        let angular = s.vehicle().inertia(i) * (w1 - w0);
        let integral = trapezoid(&spin);
        let scale = trapezoid(
            &axle
                .plant
                .iter()
                .map(|(t, p)| (*t, p.applied_torque_n_m.abs()))
                .collect::<Vec<_>>(),
        );
        assert!(
            (angular - integral).abs() < 1e-3 * scale,
            "axle {}: J·Δω = {angular}, ∫(F_a·r − T_b) dt = {integral}",
            i + 1
        );
    }
}

#[test]
fn the_normal_loads_sum_to_the_weight_on_a_gradient_at_every_sample() {
    let s = short_stop(&[
        (
            "track.gradient",
            "[{ start_m = 0.0, grade = 0.0 }, { start_m = 40.0, grade = -0.03 }]",
        ),
        ("simulation.duration_s", "10.0"),
    ]);
    let mut log = MemoryRecorder::default();
    run(&s, &mut log);
    let weight = s.vehicle().weight();
    let mut on_the_gradient = 0;
    for (k, (_, v)) in log.vehicle.iter().enumerate() {
        let cos = 1.0 / (1.0 + v.grade * v.grade).sqrt();
        let sum: f64 = log.axles.iter().map(|a| a.plant[k].1.normal_load_n).sum();
        assert!(
            (sum - weight * cos).abs() < 1e-9 * weight,
            "sample {k}: ΣN = {sum} N, M·g·cos θ = {} N",
            weight * cos
        );
        if v.grade != 0.0 {
            on_the_gradient += 1;
        }
    }
    assert!(on_the_gradient > 100, "the car reached the gradient");
}

fn assert_keeps_braking_without_lock(name: &str, r: &RunResult, max_lock_above_cut_out_s: f64) {
    let m = &r.metrics;
    assert_eq!(r.stop_reason, StopReason::Standstill, "{name}: stops");
    assert!(
        m.wheel_lock_time_above_cut_out_s <= max_lock_above_cut_out_s,
        "{name}: locked {} s above the cut-out",
        m.wheel_lock_time_above_cut_out_s
    );
    let ext = m.stopping_distance_extension.expect("a stop");
    assert!(
        ext < 0.25,
        "{name}: the stop is {:.1} % longer",
        100.0 * ext
    );
}

/// Lock time above the cut-out allowed at the end of a stop: none. Every
/// axle slides for the whole stop and v̂ dead-reckons on the accelerometer,
/// some 0.05–0.1 m/s low at the 1 m/s cut-out; the units decide the
/// cut-out on the estimator's upper bound v̂ + 3·σ_v, so they keep
/// releasing until the car is below it (deciding on v̂ they cut out early
/// and the wheels locked up to 0.11 s above the cut-out).
const END_OF_STOP_LOCK_S: f64 = 0.0;

#[test]
fn the_paper_strategy_with_the_kalman_speed_uses_nine_tenths_of_the_adhesion() {
    // Issue 14: every axle out of lock above the cut-out. At the end of the
    // stop every axle slides and v̂ dead-reckons 0.094 m/s low (σ_v =
    // 0.071 m/s at the 1 m/s cut-out); deciding the cut-out on v̂ cut
    // every unit out at v = 1.094 m/s and the wheels locked 0.108 s above
    // it. The units now cut out on v̂ + 3·σ_v (at v = 0.88 m/s).
    let s = scenario("metro-4-low-adhesion-kalman", &[]);
    let r = run(&s, &mut NullRecorder);
    assert_keeps_braking_without_lock("kalman", &r, 0.0);
    for (i, a) in r.metrics.axles.iter().enumerate() {
        assert_eq!(
            a.wheel_lock_time_above_cut_out_s,
            0.0,
            "axle {} locked above the cut-out",
            i + 1
        );
    }
    assert!(
        r.metrics.adhesion_utilisation >= 0.9,
        "utilisation {}",
        r.metrics.adhesion_utilisation
    );
    assert!(r.metrics.speed_estimate_max_error_m_s < 0.5);
    assert_eq!(r.metrics.axles.len(), 4);
    for (i, a) in r.metrics.axles.iter().enumerate() {
        assert!(
            a.adhesion_utilisation >= 0.9,
            "axle {}: {}",
            i + 1,
            a.adhesion_utilisation
        );
    }
}

#[test]
fn every_sensor_fault_keeps_the_car_braking_without_a_lock() {
    let faults = [
        (
            "tacho of axle 2 reads 0",
            r#"[{ kind = "tacho-dropout", axle = 2, start_s = 7.0 }]"#,
        ),
        (
            "axle 3 radius 1.5 % small",
            r#"[{ kind = "wheel-radius", axle = 3, start_s = 0.0, error = -0.015 }]"#,
        ),
        // Learnt while the axles roll (the brake is applied at 5 s).
        (
            "accelerometer bias 0.1 m/s²",
            r#"[{ kind = "accelerometer-bias", start_s = 1.0, bias_m_s2 = 0.1 }]"#,
        ),
    ];
    for (name, fault) in faults {
        let s = short_stop(&[("faults", fault)]);
        let r = run(&s, &mut NullRecorder);
        assert_keeps_braking_without_lock(name, &r, END_OF_STOP_LOCK_S);
    }
    // The radius fault acts on the plant: while the car coasts, axle 3's
    // tacho reads v/(r̂·(1 − 0.015)).
    let s = short_stop(&[(
        "faults",
        r#"[{ kind = "wheel-radius", axle = 3, start_s = 0.0, error = -0.015 }]"#,
    )]);
    let mut log = MemoryRecorder::default();
    run(&s, &mut log);
    let r_hat = s.vehicle().params.wheel_radius_m;
    let (_, coasting) = log.axles[2].plant[2000];
    let ratio = coasting.wheel_speed_rad_s * r_hat / coasting.speed_m_s;
    // (to the coasting creep, 2e-4 of v)
    assert!((ratio - 1.0 / 0.985).abs() < 1e-3, "ω·r̂/v = {ratio}");

    // A tacho that holds its last reading: the frozen rule flags it after
    // about 1 s, by when its unit (seeing a slip that only falls) has
    // locked the wheel; from then on the axle follows its bogie partner's
    // command, which does not release a wheel locked on a rail whose
    // sliding friction is below it. Measured and left as a finding: the car
    // stops, the fault is flagged, the other three axles do not lock.
    let s = short_stop(&[(
        "faults",
        r#"[{ kind = "tacho-dropout", axle = 1, start_s = 7.0, mode = "hold" }]"#,
    )]);
    let mut log = MemoryRecorder::default();
    let r = run(&s, &mut log);
    assert_eq!(r.stop_reason, StopReason::Standstill);
    let flagged = log.axles[0]
        .sensors
        .iter()
        .find(|(_, s)| s.tacho_failed)
        .map(|(t, _)| *t)
        .expect("the held tacho is flagged");
    assert!((7.0..8.5).contains(&flagged), "flagged at {flagged} s");
    assert!(
        log.axles[0]
            .sensors
            .iter()
            .all(|(t, s)| (*t < flagged) == (s.follows_axle == 0))
    );
    assert!(
        log.axles[0]
            .sensors
            .iter()
            .filter(|(t, _)| *t >= flagged)
            .all(|(_, s)| s.follows_axle == 2)
    );
    for (i, a) in r.metrics.axles.iter().enumerate().skip(1) {
        assert!(
            a.wheel_lock_time_above_cut_out_s <= END_OF_STOP_LOCK_S,
            "axle {}: locked {} s",
            i + 1,
            a.wheel_lock_time_above_cut_out_s
        );
    }

    // An accelerometer that sticks while every axle slides leaves nothing to
    // estimate v with: the filter falls back to its ramp and says so in its
    // health flags. The ramp falls at 0.8 times the deceleration last
    // trusted, over-estimating v: the units brake less and no axle locks
    // (the d_max ramp, before, under-estimated v and locked the axles for
    // 18.4 s above the cut-out). A bias that changes mid-slide is still a
    // finding (unobservable then; 0.05 m/s² locks 1.6 s).
    let s = short_stop(&[(
        "faults",
        r#"[{ kind = "accelerometer-stuck", start_s = 7.0 }]"#,
    )]);
    let mut log = MemoryRecorder::default();
    let r = run(&s, &mut log);
    assert_eq!(r.stop_reason, StopReason::Standstill);
    let ramp = antislip_reference_speed::Health::FALLBACK_RAMP.bits();
    let first = log
        .speed
        .iter()
        .find(|(_, s)| s.health & ramp != 0)
        .map(|(t, _)| *t)
        .expect("the stuck accelerometer is reported");
    assert!((7.0..8.0).contains(&first), "fallback from {first} s");
    assert_keeps_braking_without_lock("accelerometer stuck", &r, END_OF_STOP_LOCK_S);

    // A ground-speed sensor (radar) that drops out mid-stop.
    let s = short_stop(&[
        ("sensors.ground_speed", "true"),
        (
            "faults",
            r#"[{ kind = "ground-speed-dropout", start_s = 7.0, end_s = 9.0 }]"#,
        ),
    ]);
    let r = run(&s, &mut NullRecorder);
    assert_keeps_braking_without_lock("ground speed drops out", &r, END_OF_STOP_LOCK_S);
}

/// Every sample a run gives its recorder, the units' inputs, oracle answers
/// and outputs included, printed in the order given: floats print in their
/// shortest round-trip form, so equal text is equal bits.
#[derive(Default)]
struct PrintedLog(String);

impl PrintedLog {
    fn line(&mut self, what: impl std::fmt::Debug) {
        self.0.push_str(&format!("{what:?}\n"));
    }
}

impl Recorder for PrintedLog {
    fn start(&mut self, axles: usize) {
        self.line(axles);
    }
    fn unit(&mut self, t: f64, axle: usize, period: &UnitPeriod) {
        self.line((t, axle, period));
    }
    fn vehicle(&mut self, t: f64, sample: &VehicleSample) {
        self.line((t, sample));
    }
    fn speed(&mut self, t: f64, sample: &SpeedSample) {
        self.line((t, sample));
    }
    fn plant(&mut self, t: f64, axle: usize, sample: &PlantSample) {
        self.line((t, axle, sample));
    }
    fn sensors(&mut self, t: f64, axle: usize, sample: &SensorSample) {
        self.line((t, axle, sample));
    }
    fn estimator(&mut self, t: f64, axle: usize, sample: &EstimatorSample) {
        self.line((t, axle, sample));
    }
    fn controller(&mut self, t: f64, axle: usize, sample: &ControllerSample) {
        self.line((t, axle, sample));
    }
    fn track(&mut self, t: f64, sample: &TrackSample) {
        self.line((t, sample));
    }
}

/// The run's result and its whole log, printed.
fn printed_run(s: &Scenario) -> String {
    let mut log = PrintedLog::default();
    let result = run(s, &mut log);
    format!("{result:?}\n{}", log.0)
}

/// The same inside a one-thread rayon pool: a rayon pool's thread runs a
/// car's units one after the other.
fn printed_run_one_after_the_other(s: &Scenario) -> String {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool")
        .install(|| printed_run(s))
}

/// The pinned bits of the noisy short stop (see the test).
const PINNED_DISTANCE_M: f64 = 103.04821757589633;
const PINNED_FINAL_SPEED_M_S: f64 = 9.627132274630565;

#[test]
fn the_units_run_at_once_to_the_one_thread_result_bit_for_bit() {
    // On the estimation periods a plain `run` runs the four units at once
    // (this thread and the simulator's pool of cores − 1 threads; on one
    // core, one after the other), the ideal sample's noise drawn in axle
    // order before them. With noise on both the ideal sample and the
    // tachos, a tacho dropout that makes an axle follow its partner, the
    // wheel-side measurement (no ideal sample) and the paper's DE, the log
    // is the one-thread log to the last bit, also with two runs at once
    // sharing the pool.
    let noisy = [
        ("sensors.ideal_slip_noise_m_s", "0.02"),
        ("sensors.ideal_mu_noise", "0.002"),
        ("sensors.wheel_speed_noise_rad_s", "0.05"),
        ("simulation.duration_s", "9.0"),
    ];
    let dropout = (
        "faults",
        "[{ kind = \"tacho-dropout\", axle = 2, start_s = 6.0, mode = \"zero\" }]",
    );
    let wheel_side = ("estimator.measurement.side", "\"wheel\"");
    let paper_de = scenario(
        "metro-4-low-adhesion-kalman",
        &[
            ("initial.speed_m_s", "12.0"),
            noisy[0],
            noisy[1],
            noisy[2],
            ("simulation.duration_s", "6.5"),
        ],
    );
    let cases = [
        (short_stop(&noisy), true),
        (
            short_stop(&[noisy[0], noisy[1], noisy[2], noisy[3], dropout]),
            true,
        ),
        (short_stop(&[noisy[2], noisy[3], wheel_side]), false),
        (paper_de, true),
    ];
    for (s, ideal_side) in &cases {
        let one = printed_run_one_after_the_other(s);
        // The log shows the ideal samples the oracle gave, or none.
        assert_eq!(one.contains("ideal_sample: Some"), *ideal_side);
        assert_eq!(one, printed_run(s));
        let (a, b) = std::thread::scope(|scope| {
            let a = scope.spawn(|| printed_run(s));
            let b = scope.spawn(|| printed_run(s));
            (a.join().expect("a run"), b.join().expect("a run"))
        });
        assert!(one == a && one == b);
    }
    // The dropout: the estimator flagged axle 2's tacho (1-based; bit 1), so the
    // axle followed its partner.
    let mut log = MemoryRecorder::default();
    run(&cases[1].0, &mut log);
    assert!(log.speed.iter().any(|(_, s)| s.tacho_faults & 0b10 != 0));

    // And these bits (this run's, pinned; `antislip run` runs the same code): the
    // sequential build before the units ran at once (c215e78^) gave
    // 103.36796197906138 m and 9.923823674227368 m/s; since then the ideal
    // sample's noise is drawn by each axle's own stream (3f37167) and
    // issue 23's speed bound changed the estimate.
    let r = run(&cases[0].0, &mut NullRecorder);
    assert_eq!(r.metrics.distance_m.to_bits(), PINNED_DISTANCE_M.to_bits());
    assert_eq!(
        r.metrics.final_speed_m_s.to_bits(),
        PINNED_FINAL_SPEED_M_S.to_bits()
    );
}

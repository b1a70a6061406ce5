//! The unit's schedule (multi-rate), its oracle, its configuration errors
//! and its reset.

use crate::common;

use antislip_controller::ControllerKind;
use antislip_estimator::{Measurement, MeasurementInput, SearcherConfig};
use antislip_wsp::{
    AdhesionCurve, AntiSlipUnit, ConfigError, EstimationStep, MeasurementSide, NoOracle, Oracle,
    Sample, Scalar, UnitConfig, UnitInput,
};
use common::{closed_loop, lit};

fn input<T: Scalar>(k: usize) -> UnitInput<T> {
    let v = 20.0 - 0.002 * k as f64;
    let slip = 0.2 + 0.5 * (k as f64 * 0.01).sin().abs();
    UnitInput {
        wheel_speed_rad_s: lit((v - slip) / 0.5),
        vehicle_speed_m_s: lit(v),
        vehicle_speed_bound_m_s: None,
        demand_torque_n_m: lit(12_000.0),
        applied_torque_n_m: None,
        resistance_force_n: lit(180.0),
    }
}

/// Counts what the unit asks, and answers with a fixed sample.
#[derive(Default)]
struct Counting {
    /// (period, method) in call order.
    calls: Vec<(usize, &'static str)>,
    period: usize,
    optimum: Option<f64>,
    mu: Option<f64>,
}

impl<T: Scalar> Oracle<T> for Counting {
    fn ideal_sample(&mut self) -> Option<Sample<T>> {
        self.calls.push((self.period, "ideal_sample"));
        let v = 0.3 + 0.05 * (self.period % 40) as f64;
        let curve = antislip_adhesion::Preset::Wet.curve::<f64>();
        Some(Sample::new(lit(v), lit(curve.mu(v))))
    }
    fn true_optimum(&mut self) -> Option<T> {
        self.calls.push((self.period, "true_optimum"));
        self.optimum.map(lit)
    }
    fn true_mu(&mut self, _: T, _: T) -> Option<T> {
        self.calls.push((self.period, "true_mu"));
        self.mu.map(lit)
    }
}

fn closed_form<T: Scalar>() -> UnitConfig<T> {
    let mut c = UnitConfig::<T>::default();
    c.estimator.searcher = SearcherConfig::ClosedForm(Default::default());
    c
}

#[test]
fn the_estimator_runs_on_the_first_period_and_every_nth_after() {
    for (control, estimation, n) in [
        (1e-3, 16e-3, 16),
        (1e-3, 1e-3, 1),
        (2e-3, 6e-3, 3),
        (5e-4, 16e-3, 32),
    ] {
        let mut config = closed_form::<f64>().with_periods(control, estimation);
        config.estimator.measurement.side = MeasurementSide::Ideal;
        config.estimator.excitation_window = 64.0 * estimation;
        config.estimator.measurement.cutoff_frequency = 0.25 / estimation;
        let mut unit = AntiSlipUnit::new(config).unwrap();
        assert_eq!(unit.estimation_every(), n);
        let mut oracle = Counting::default();
        let mut accepted = 0;
        for k in 0..10 * n as usize + 3 {
            oracle.period = k;
            let out = unit.update_with(&input(k), &mut oracle);
            let due = k % n as usize == 0;
            assert_eq!(
                out.estimation.is_estimation_period(),
                due,
                "n = {n}, k = {k}"
            );
            assert_eq!(
                matches!(out.estimation, EstimationStep::Updated { .. }),
                due
            );
            assert_eq!(out.estimation.output().is_some(), due);
            // The RLS counts its samples: exactly one more on each due period.
            let now = unit.estimate().rls.accepted;
            assert_eq!(now, accepted + u32::from(due), "n = {n}, k = {k}");
            accepted = now;
        }
        let asked: Vec<usize> = oracle
            .calls
            .iter()
            .filter(|c| c.1 == "ideal_sample")
            .map(|c| c.0)
            .collect();
        let expected: Vec<usize> = (0..10 * n as usize + 3).step_by(n as usize).collect();
        assert_eq!(asked, expected, "n = {n}");
    }
}

#[test]
fn f32_periods_are_whole_multiples_too() {
    let unit = AntiSlipUnit::new(UnitConfig::<f32>::default()).unwrap();
    assert_eq!(unit.estimation_every(), 16);
    let c = UnitConfig::<f32>::default().with_periods(0.001, 0.01);
    assert_eq!(AntiSlipUnit::new(c).unwrap().estimation_every(), 10);
}

#[test]
fn the_oracle_is_asked_in_order_and_only_for_the_ideal_side() {
    for side in [
        MeasurementSide::Ideal,
        MeasurementSide::Wheel,
        MeasurementSide::Body,
    ] {
        let mut config = closed_form::<f64>();
        config.estimator.measurement.side = side;
        let mut unit = AntiSlipUnit::new(config).unwrap();
        let mut oracle = Counting::default();
        for k in 0..40 {
            oracle.period = k;
            let _ = unit.update_with(&input(k), &mut oracle);
        }
        let mut expected = Vec::new();
        for k in 0..40 {
            if side == MeasurementSide::Ideal && k % 16 == 0 {
                expected.push((k, "ideal_sample"));
            }
            expected.push((k, "true_optimum"));
            expected.push((k, "true_mu"));
        }
        assert_eq!(oracle.calls, expected, "{side:?}");
    }
}

#[test]
fn an_oracles_answers_replace_the_estimates() {
    let config = closed_form::<f64>();
    let weight = config.estimator.measurement.mass * config.estimator.measurement.gravity;
    let mut unit = AntiSlipUnit::new(config).unwrap();
    let mut oracle = Counting {
        optimum: Some(0.75),
        mu: Some(0.123),
        ..Counting::default()
    };
    let out = unit.update_with(&input(0), &mut oracle);
    assert_eq!(out.target_m_s, 0.75);
    assert_ne!(out.optimum_m_s, 0.75);
    assert_eq!(out.adhesion_force_n, 0.123 * weight);
    // Without answers: the estimate and the estimated curve.
    let mut unit = AntiSlipUnit::new(config).unwrap();
    let out = unit.update_with(&input(0), &mut NoOracle);
    assert_eq!(out.target_m_s, out.optimum_m_s);
    assert_eq!(
        out.adhesion_force_n,
        unit.curve().mu(out.slip_velocity_m_s) * weight
    );
    // Before any sample the target is the exact peak of β₀ (dry).
    let dry = antislip_adhesion::Preset::Dry.curve::<f64>().peak();
    assert_eq!(out.optimum_m_s, dry.slip_velocity);
    assert_eq!(out.peak, dry);
}

#[test]
fn the_applied_torque_feeds_the_wheel_side_measurement() {
    // With a measured applied torque the wheel-side samples are those of a
    // measurement fed that torque; without one, the unit's last command.
    for applied in [Some(4321.0), None] {
        let config = closed_form::<f64>();
        let mut unit = AntiSlipUnit::new(config).unwrap();
        let mut measurement = Measurement::new(config.estimator.measurement).unwrap();
        let mut last_command = 0.0;
        let mut samples = 0;
        for k in 0..400 {
            let i = UnitInput {
                applied_torque_n_m: applied,
                ..input::<f64>(k)
            };
            let out = unit.update(&i);
            if k % 16 == 0 {
                let expected = measurement.update(&MeasurementInput {
                    vehicle_speed: i.vehicle_speed_m_s,
                    wheel_speed: i.wheel_speed_rad_s,
                    brake_torque: applied.unwrap_or(last_command),
                    resistance_force: i.resistance_force_n,
                });
                assert_eq!(out.estimation.sample(), expected, "k = {k}");
                samples += usize::from(expected.is_some());
            }
            last_command = out.torque_n_m;
        }
        assert!(samples > 10);
    }
}

#[test]
fn reset_gives_a_fresh_unit() {
    let mut config = UnitConfig::<f64>::default();
    config.estimator.measurement.side = MeasurementSide::Wheel;
    let mut fresh = AntiSlipUnit::new(config).unwrap();
    let mut used = AntiSlipUnit::new(config).unwrap();
    for k in 0..123 {
        let _ = used.update(&input(k));
    }
    used.reset();
    assert_eq!(used, fresh);
    for k in 0..100 {
        assert_eq!(used.update(&input(k)), fresh.update(&input(k)), "k = {k}");
    }
}

#[test]
fn config_errors_name_the_key_and_the_range() {
    let d = UnitConfig::<f64>::default();
    let message = |c: UnitConfig<f64>| {
        let e = AntiSlipUnit::new(c).unwrap_err();
        assert_eq!(c.validate(), Err(e));
        e.to_string()
    };
    type Change = fn(&mut UnitConfig<f64>);
    let cases: [(Change, &[&str]); 11] = [
        (
            |c| c.front_end.time_constant_s = -1.0,
            &["`front_end.time_constant_s` = -1", "> 0 [s]"],
        ),
        (
            |c| c.front_end.innovation_gate_rad_s = -0.5,
            &["`front_end.innovation_gate_rad_s` = -0.5", "> 0 [rad/s]"],
        ),
        (
            |c| c.front_end.fast_time_constant_s = 2.0,
            &[
                "`front_end.fast_time_constant_s` = 2",
                "(0, front_end.time_constant_s]",
            ],
        ),
        (
            |c| c.estimator.rls.common_mut().forgetting = 2.0,
            &["`estimator.rls.forgetting` = 2", "(0, 1]"],
        ),
        (
            |c| c.controller.period = -1e-3,
            &["`controller.period_s` = -0.001", "> 0"],
        ),
        (
            |c| c.controller.stsmc.k1 = f64::NAN,
            &["`controller.stsmc.k1_sqrt_m_per_s`", "finite"],
        ),
        (
            |c| c.reference.rate_limit = -1.0,
            &["`reference.rate_limit_m_s2` = -1", ">= 0"],
        ),
        (
            |c| c.reference.period = 2e-3,
            &[
                "`reference.period_s` = 0.002",
                "equal to `controller.period_s` = 0.001",
            ],
        ),
        (
            |c| *c = c.with_periods(1e-3, 15.5e-3),
            &[
                "`estimator.period_s` = 0.0155",
                "whole multiple (≥ 1) of `controller.period_s` = 0.001",
            ],
        ),
        (
            |c| *c = c.with_periods(16e-3, 8e-3),
            &["`estimator.period_s` = 0.008", "whole multiple"],
        ),
        (
            |c| c.estimator.measurement.period = 0.01,
            &["measurement.period_s == period_s"],
        ),
    ];
    for (change, expected) in cases {
        let mut c = d;
        change(&mut c);
        let m = message(c);
        for part in expected {
            assert!(m.contains(part), "{m:?} should contain {part:?}");
        }
    }
    let c = UnitConfig::<f32>::default().with_nominal_axle(1e30, 240.0, 0.5, 1e10);
    let e = AntiSlipUnit::new(c).unwrap_err();
    assert!(matches!(
        e,
        ConfigError::Relation {
            parameter: "estimator.measurement.gravity_m_s2",
            ..
        }
    ));
}

#[test]
fn the_nominal_axle_and_the_periods_are_set_everywhere() {
    let c = UnitConfig::<f64>::default()
        .with_nominal_axle(7000.0, 200.0, 0.45, 9.80665)
        .with_periods(2e-3, 20e-3);
    assert_eq!(
        (
            c.controller.plant.mass,
            c.controller.plant.inertia,
            c.controller.plant.radius
        ),
        (7000.0, 200.0, 0.45)
    );
    let m = c.estimator.measurement;
    assert_eq!(
        (m.mass, m.inertia, m.radius, m.gravity),
        (7000.0, 200.0, 0.45, 9.80665)
    );
    assert_eq!((c.controller.period, c.reference.period), (2e-3, 2e-3));
    assert_eq!((c.estimator.period, m.period), (20e-3, 20e-3));
    let mut unit = AntiSlipUnit::new(c).unwrap();
    assert_eq!(unit.estimation_every(), 10);
    // The measured slip uses r̂ = 0.45 m; F̂_a uses m·g = 7000 · 9.80665.
    let out = unit.update(&UnitInput {
        wheel_speed_rad_s: 40.0,
        vehicle_speed_m_s: 19.0,
        vehicle_speed_bound_m_s: None,
        demand_torque_n_m: 10_000.0,
        applied_torque_n_m: None,
        resistance_force_n: 0.0,
    });
    assert_eq!(out.slip_velocity_m_s, 19.0 - 0.45 * 40.0);
    assert_eq!(
        out.adhesion_force_n,
        unit.curve().mu(out.slip_velocity_m_s) * (7000.0 * 9.80665)
    );
}

#[test]
fn every_law_runs_in_the_unit() {
    for kind in ControllerKind::ALL {
        let mut config = closed_form::<f64>();
        config.estimator.measurement.side = MeasurementSide::Ideal;
        config.controller.kind = kind;
        let log = closed_loop(config, 600);
        assert!(log.iter().all(|p| p.output.torque_n_m.is_finite()));
        assert!(log.iter().all(
            |p| p.output.controller.rule_state.is_some() == (kind == ControllerKind::RuleBased)
        ));
    }
}

#[test]
fn the_front_end_feeds_the_sliding_laws_and_the_observer_and_not_the_others() {
    // A reading with a ±0.1 rad/s alternating error on a smooth trace: with
    // the front end on, the laws that read ω̂ get a speed that differs from
    // the raw reading; the rule-based and extremum-seeking laws keep the
    // raw tacho (their thresholds and dithers are set for it).
    let observed = [
        ControllerKind::Smc,
        ControllerKind::SuperTwisting,
        ControllerKind::DisturbanceObserver,
    ];
    for kind in [
        ControllerKind::Smc,
        ControllerKind::SuperTwisting,
        ControllerKind::DisturbanceObserver,
        ControllerKind::RuleBased,
        ControllerKind::PerturbationEs,
        ControllerKind::SlidingModeEs,
    ] {
        let mut config = closed_form::<f64>();
        config.controller.kind = kind;
        config.front_end.enabled = true;
        let mut unit = AntiSlipUnit::new(config).unwrap();
        let mut largest_difference: f64 = 0.0;
        for k in 0..200 {
            let mut reading = input::<f64>(k);
            let noise = if k % 2 == 0 { 0.1 } else { -0.1 };
            reading.wheel_speed_rad_s += noise;
            let out = unit.update(&reading);
            largest_difference =
                largest_difference.max((out.wheel_speed_rad_s - reading.wheel_speed_rad_s).abs());
        }
        if observed.contains(&kind) {
            assert!(largest_difference > 0.05, "{kind:?}: {largest_difference}");
        } else {
            assert_eq!(largest_difference, 0.0, "{kind:?}");
        }
    }
}

/// Seeded standard normal numbers: SplitMix64 and Box–Muller (libm).
struct Normal(u64);

impl Normal {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn sample(&mut self) -> f64 {
        let (a, b) = (self.unit(), self.unit());
        libm::sqrt(-2.0 * libm::log(a)) * libm::cos(2.0 * core::f64::consts::PI * b)
    }
}

/// What the unit hands the measurement with and without
/// `estimator.measurement.average_over_period`, on a wheelset braking at a
/// constant adhesion force μ·m·g (μ = 0.15) and a constant slip of 1 m/s
/// under the deceleration it allows (v̇ = −1.2 m/s², T_b applied and
/// measured: T_b = μ·m·g·r − J·ω̇), every channel a ramp, with white tacho
/// noise of σ rad/s on ω̃ in every control period. Returns the samples
/// (v̂_s, μ̂) of the settled estimation periods.
fn unit_samples<T: Scalar>(average: bool, sigma: f64, periods: usize) -> Vec<(f64, f64)> {
    let mut config = closed_form::<T>();
    config.estimator.measurement.side = MeasurementSide::Wheel;
    config.estimator.measurement.average_over_period = average;
    let mut unit = AntiSlipUnit::new(config).expect("a valid unit");
    let (mu, slip, decel) = (0.15, 1.0, 1.2);
    let torque = mu * 8000.0 * 9.81 * 0.5 + 240.0 * decel / 0.5;
    let mut noise = Normal(0x5eed);
    let mut samples = Vec::new();
    for k in 0..16 * periods {
        let t = 1e-3 * k as f64;
        // Slow enough to stay above the cut-out for the whole run.
        let v = 80.0 - decel * t;
        let out = unit.update(&UnitInput {
            wheel_speed_rad_s: lit((v - slip) / 0.5 + sigma * noise.sample()),
            vehicle_speed_m_s: lit(v),
            vehicle_speed_bound_m_s: None,
            demand_torque_n_m: lit(torque),
            applied_torque_n_m: Some(lit(torque)),
            resistance_force_n: lit(8000.0 * decel - mu * 8000.0 * 9.81),
        });
        if let (Some(s), true) = (out.estimation.sample(), k >= 16 * 60) {
            samples.push((common::wide(s.slip_velocity), common::wide(s.mu)));
        }
    }
    samples
}

/// Without noise the unit's samples are the truth, exactly, with and
/// without the period mean (every channel a ramp: model §4's delay is the
/// same on all, and the slip and μ are constant); f32 to 2e-4 (ω ≈ 158
/// rad/s in f32 carries 1e-5 rad/s of rounding into v − r·ω).
#[test]
fn the_period_mean_keeps_the_balance_exact() {
    for average in [false, true] {
        let s64 = unit_samples::<f64>(average, 0.0, 200);
        let s32 = unit_samples::<f32>(average, 0.0, 200);
        assert_eq!((s64.len(), s32.len()), (140, 140), "average {average}");
        for (s, tol) in [(s64, 1e-9), (s32, 2e-4)] {
            for &(vs, mu) in &s {
                assert!(
                    (vs - 1.0).abs() < 10.0 * tol && (mu - 0.15).abs() < tol,
                    "average {average}: ({vs}, {mu})"
                );
            }
        }
    }
}

/// The tacho's white noise reaches μ̂ through J·ω̇̂/(r·m·g), a linear filter
/// of the samples the measurement is fed every 16 ms: a reading of
/// variance σ², or the mean of 16 with σ²/16 (and, the windows not
/// overlapping, still white at 16 ms). So the standard deviation of μ̂
/// drops by √16 = 4 with the mean. Over 4 000 settled periods (the filter
/// correlates about 3 neighbours, ≈ 1 300 independent ones: 2 % standard
/// error on each σ) the ratio is 4 within 12 %.
#[test]
fn the_period_mean_cuts_the_tacho_noise_in_mu_by_sqrt_n() {
    let spread = |s: &[(f64, f64)]| {
        let n = s.len() as f64;
        let mean = s.iter().map(|p| p.1).sum::<f64>() / n;
        libm::sqrt(s.iter().map(|p| (p.1 - mean) * (p.1 - mean)).sum::<f64>() / (n - 1.0))
    };
    let point = spread(&unit_samples::<f64>(false, 0.02, 4060));
    let mean = spread(&unit_samples::<f64>(true, 0.02, 4060));
    let ratio = point / mean;
    println!("σ(μ̂): reading {point:.3e}, period mean {mean:.3e}, ratio {ratio:.3}");
    assert!((ratio / 4.0 - 1.0).abs() < 0.12, "{ratio}");
}

/// With the period mean the schedule is unchanged (the estimator on the
/// first period and every N-th, `estimates_next` and `estimation_every`
/// say so), and each estimation period's sample is, bit for bit, that of a
/// `Measurement` fed by hand the `PeriodMean` of the readings since the
/// last estimation period, this one included (the first period's alone),
/// non-finite readings left out; `reset` starts the mean afresh.
#[test]
fn the_period_mean_is_of_the_readings_since_the_last_estimation_period() {
    for (control, estimation, n) in [(1e-3, 16e-3, 16usize), (1e-3, 1e-3, 1), (2e-3, 6e-3, 3)] {
        let mut config = closed_form::<f64>().with_periods(control, estimation);
        config.estimator.measurement.side = MeasurementSide::Wheel;
        config.estimator.measurement.average_over_period = true;
        config.estimator.measurement.cutoff_frequency = 0.25 / estimation;
        config.estimator.excitation_window = 64.0 * estimation;
        let mut unit = AntiSlipUnit::new(config).unwrap();
        assert_eq!(unit.estimation_every(), n as u32);
        let mut by_hand = Measurement::new(config.estimator.measurement).unwrap();
        let mut mean = antislip_estimator::PeriodMean::<f64>::new();
        let mut noise = Normal(7);
        let mut samples = 0;
        for round in 0..2 {
            for k in 0..40 * n + 5 {
                let mut inp = input::<f64>(k);
                inp.wheel_speed_rad_s += 0.05 * noise.sample();
                inp.applied_torque_n_m = Some(9000.0 + 500.0 * noise.sample());
                if k % 7 == 3 {
                    inp.vehicle_speed_m_s = f64::NAN;
                }
                let due = k % n == 0;
                assert_eq!(unit.estimates_next(), due, "n = {n}, k = {k}");
                let out = unit.update(&inp);
                assert_eq!(
                    out.estimation.is_estimation_period(),
                    due,
                    "n = {n}, k = {k}"
                );
                mean.add(&MeasurementInput {
                    vehicle_speed: inp.vehicle_speed_m_s,
                    wheel_speed: inp.wheel_speed_rad_s,
                    brake_torque: inp.applied_torque_n_m.unwrap(),
                    resistance_force: inp.resistance_force_n,
                });
                if due {
                    let want = mean.take().and_then(|m| by_hand.update(&m));
                    assert_eq!(out.estimation.sample(), want, "n = {n}, k = {k}");
                    samples += usize::from(want.is_some());
                }
            }
            unit.reset();
            by_hand.reset();
            mean.reset();
            assert!(unit.estimates_next(), "round {round}");
        }
        assert!(samples > 40, "n = {n}: {samples}");
    }
}

//! The discretisations on the surrogate ṡ = (r/J)·T − Φ with a known
//! constant Φ, integrated exactly between control updates (model §6, issue 4).

use crate::common;

use antislip_controller::{
    Controller, ControllerKind, Discretisation, explicit_smc_chattering,
    explicit_super_twisting_chattering,
};
use common::{Surrogate, surrogate_config};

fn sign_changes(xs: &[f64]) -> usize {
    xs.windows(2).filter(|w| w[0] * w[1] < 0.0).count()
}

#[test]
fn explicit_smc_enters_the_band_and_chatters_inside_it() {
    let config = surrogate_config(ControllerKind::Smc, Discretisation::Explicit);
    let band = explicit_smc_chattering(config.period, &config.smc); // h·γ2 = 0.012 m/s
    let mut c = Controller::new(config).expect("valid config");
    let mut plant = Surrogate::new(&config, 0.5, 0.0);
    let run = plant.run(&mut c, 3000);
    let s: Vec<f64> = run.iter().map(|(s, _)| *s).collect();
    let entry = s
        .iter()
        .position(|x| x.abs() <= band)
        .expect("never entered the band");
    // reaching from 0.5 m/s under γ1 = 36, γ2 = 12 takes about 25 ms
    assert!(entry > 5 && entry < 60, "entered at period {entry}");
    let inside = &s[entry..];
    assert!(inside.iter().all(|x| x.abs() <= band * (1.0 + 1e-9)));
    // chatters: s changes sign every period, on the 2-cycle |s| = h·γ2/(2 − h·γ1)
    let tail = &s[s.len() - 1000..];
    assert!(sign_changes(tail) >= 990, "{}", sign_changes(tail));
    let amplitude = tail.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let cycle = band / (2.0 - config.period * config.smc.gamma1);
    assert!(
        (amplitude - cycle).abs() < 1e-6 * band,
        "{amplitude} vs {cycle}"
    );
    // and so does the torque, by (J/r)·2γ2 per period
    let torques: Vec<f64> = run[run.len() - 1000..]
        .iter()
        .map(|(_, o)| o.torque)
        .collect();
    let swing = torques
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    assert!(swing > 480.0 * 2.0 * 12.0 * 0.9, "{swing}");
}

/// Runs `n` periods and returns the first period with |s| < `tol` and the
/// (s, torque) of the last 1000.
fn settle(kind: ControllerKind, s0: f64, disturbance: f64, n: usize) -> (usize, Vec<(f64, f64)>) {
    let config = surrogate_config(kind, Discretisation::Implicit);
    let mut c = Controller::new(config).expect("valid config");
    let mut plant = Surrogate::new(&config, s0, disturbance);
    let run = plant.run(&mut c, n);
    let target = -config.period * disturbance;
    let reach = run
        .iter()
        .position(|(s, _)| (s - target).abs() < 1e-12)
        .expect("never settled");
    let tail = run[n - 1000..]
        .iter()
        .map(|(s, o)| (*s, o.torque))
        .collect();
    (reach, tail)
}

fn assert_held(tail: &[(f64, f64)], target: f64) {
    let t0 = tail[0].1;
    for &(s, t) in tail {
        assert!((s - target).abs() < 1e-12, "s = {s}, target {target}");
        assert!((t - t0).abs() <= 1e-9 * t0, "torque moved: {t} vs {t0}");
    }
}

#[test]
fn implicit_smc_reaches_zero_in_finite_steps_and_holds_it_with_constant_torque() {
    for s0 in [0.5, -0.8, 0.005] {
        let (reach, tail) = settle(ControllerKind::Smc, s0, 0.0, 3000);
        // (s − h·γ2·sign s)/(1 + h·γ1) from 0.5 reaches the band in ~25 periods
        assert!(reach < 40, "s0 = {s0}: reached at {reach}");
        assert_held(&tail, 0.0);
    }
}

#[test]
fn implicit_super_twisting_reaches_zero_in_finite_steps_and_holds_it_with_constant_torque() {
    for s0 in [0.5, -0.8, 1e-4] {
        let (reach, tail) = settle(ControllerKind::SuperTwisting, s0, 0.0, 3000);
        assert!(reach < 20, "s0 = {s0}: reached at {reach}");
        assert_held(&tail, 0.0);
    }
}

/// With an unknown constant disturbance d (Φ = Φ̂ + d), the implicit laws
/// still stop chattering: they settle on s = −h·d (the one-period delay of
/// the disturbance) with a constant torque.
#[test]
fn implicit_laws_hold_a_constant_offset_under_an_unknown_disturbance() {
    for kind in [ControllerKind::Smc, ControllerKind::SuperTwisting] {
        for d in [2.0, -5.0] {
            let (_, tail) = settle(kind, 0.3, d, 20_000);
            assert_held(&tail, -1e-3 * d);
        }
    }
}

#[test]
fn explicit_super_twisting_oscillates_with_amplitude_h_k1_over_2_squared() {
    for h in [1e-3, 5e-4, 2e-4] {
        let mut config = surrogate_config(ControllerKind::SuperTwisting, Discretisation::Explicit);
        config.period = h;
        let predicted = explicit_super_twisting_chattering(h, &config.stsmc); // (h·k1/2)²
        let mut c = Controller::new(config).expect("valid config");
        let mut plant = Surrogate::new(&config, 0.3, 0.0);
        let run = plant.run(&mut c, 4000);
        let tail: Vec<f64> = run[3000..].iter().map(|(s, _)| *s).collect();
        let amplitude = tail.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        assert!(
            (amplitude - predicted).abs() < 0.05 * predicted,
            "h = {h}: amplitude {amplitude}, predicted {predicted}"
        );
        assert!(sign_changes(&tail) >= 990);
    }
}

#[test]
fn f32_implicit_super_twisting_also_settles() {
    use antislip_controller::{ControllerConfig, ControllerInput};
    let config = ControllerConfig::<f32> {
        torque_max: 1e9,
        ..ControllerConfig::default()
    };
    let mut c = Controller::new(config).expect("valid config");
    let (fa, r, m, j) = (3.0e6_f32, 0.5_f32, 8000.0_f32, 240.0_f32);
    let phi = fa * (1.0 / m) + fa * (r * r / j);
    let mut s = 0.5_f32;
    let mut torques = Vec::new();
    for _ in 0..2000 {
        let out = c.update(&ControllerInput {
            slip_velocity: s,
            adhesion_force: fa,
            demand_torque: 1e9,
            vehicle_speed: 20.0,
            wheel_speed: 40.0,
            ..Default::default()
        });
        s += 1e-3 * (r / j * out.torque - phi);
        torques.push(out.torque);
    }
    assert!(s.abs() < 1e-5, "{s}");
    let tail = &torques[1000..];
    let (lo, hi) = tail
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), &t| (l.min(t), h.max(t)));
    assert!(hi - lo <= 1e-5 * hi, "{lo}..{hi}");
}

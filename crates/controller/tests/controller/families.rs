//! The other strategy families (issue 24), each against its own property:
//! the extremum seekers find the true peak of a static curve on a one-wheel
//! plant; the disturbance observer settles on the plant's F_a and lags it
//! as a first-order filter (63.2 % at τ); the threshold law's full phases
//! follow their table on scripted wheel-speed traces.

use crate::common;

use antislip_controller::{
    Controller, ControllerConfig, ControllerInput, ControllerKind, Discretisation, LawDiagnostics,
    RulePhase, RulePhases, RuleState,
};
use common::{G, Rational, Wheelset};
use proptest::prelude::*;

/// The paper's wet peak (Table 1) at its optimum, as a rational curve
/// μ = 2μ*·v·v*/(v² + v*²) whose peak is known in closed form.
const WET: Rational = Rational {
    peak: 0.0830,
    optimum: 1.2099,
};

struct Closed {
    slip: Vec<f64>,
    mu: Vec<f64>,
    centre: Vec<f64>,
    omega_min: f64,
}

/// `config` on the one-wheel plant from 30 m/s, demand "maximum" (the
/// emergency brake: the law decides), RK4 with 10 substeps per period.
fn closed_loop(config: ControllerConfig<f64>, seconds: f64, demand: f64) -> Closed {
    let mut c = Controller::new(config).expect("valid config");
    let mut plant = Wheelset::new(&config, 30.0, WET);
    let periods = (seconds / config.period) as usize;
    let dt = config.period / 10.0;
    let mut out = Closed {
        slip: Vec::new(),
        mu: Vec::new(),
        centre: Vec::new(),
        omega_min: f64::MAX,
    };
    for _ in 0..periods {
        let o = c.update(&plant.input(0.0, demand));
        for _ in 0..10 {
            plant.step(o.torque, dt);
        }
        out.slip.push(plant.slip());
        out.mu.push(WET.mu(plant.slip()));
        out.centre.push(c.law_diagnostics().seeking_centre());
        out.omega_min = out.omega_min.min(plant.omega);
    }
    out
}

fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

#[test]
fn perturbation_es_converges_to_the_true_peak() {
    // From θ̂ = 0.3 m/s (μ = 0.47 μ*), dither 0.1 m/s at 10 Hz: the
    // averaged law θ̇ = k·(a/2)·μ'(θ) converges near the peak at the rate
    // k·(a/2)·|μ''| = 300·0.05·μ*/v*² = 0.85 /s. Within 8 s the centre is on
    // the optimum to 2 % and the mean adhesion over the last second is within
    // the dither's own loss (½·|μ''|·a²/2 = 0.17 % of μ*) plus 0.3 %.
    let mut config =
        ControllerConfig::with_kind(ControllerKind::PerturbationEs, Discretisation::Implicit);
    config.perturbation_es.initial_slip_velocity = 0.3;
    let r = closed_loop(config, 8.0, f64::INFINITY);
    let last = r.slip.len() - 1000;
    let centre = mean(&r.centre[last..]);
    let mu = mean(&r.mu[last..]);
    println!(
        "perturbation ES: centre {centre:.4} m/s, mean μ/μ* {:.5}",
        mu / WET.peak
    );
    assert!(
        (centre - WET.optimum).abs() < 0.02 * WET.optimum,
        "{centre}"
    );
    assert!(mu > (1.0 - 0.0017 - 0.003) * WET.peak, "{mu}");
    // the tracked slip oscillates about the centre with the dither's amplitude
    let (lo, hi) = r.slip[last..]
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!((hi - lo - 0.2).abs() < 0.02, "{lo}..{hi}");
    // it was far from the peak at the start: the seeking did the work
    assert!(r.mu[200] < 0.6 * WET.peak, "{}", r.mu[200]);
}

#[test]
fn perturbation_es_without_gain_stays_where_it_started() {
    let mut config =
        ControllerConfig::with_kind(ControllerKind::PerturbationEs, Discretisation::Implicit);
    config.perturbation_es.initial_slip_velocity = 0.5;
    config.perturbation_es.gain = 0.0;
    let r = closed_loop(config, 2.0, f64::INFINITY);
    assert!(r.centre.iter().all(|&c| c == 0.5));
}

#[test]
fn sliding_mode_es_converges_to_the_true_peak() {
    // From 0.3 m/s: J climbs the ramp at ρ = 0.02 /s from μ(0.3) = 0.039 to
    // the peak 0.083 in ≈ 2.2 s; there the reference oscillates in the band
    // |μ'| < ρ/k = 0.01 s/m, |v_s − v*| < 0.01/|μ''| = 0.18 m/s, which costs
    // at most ½·|μ''|·0.18² = 1.1 % of μ*.
    let mut config =
        ControllerConfig::with_kind(ControllerKind::SlidingModeEs, Discretisation::Implicit);
    config.sliding_mode_es.initial_slip_velocity = 0.3;
    let r = closed_loop(config, 6.0, f64::INFINITY);
    let last = r.slip.len() - 2000;
    let mu = mean(&r.mu[last..]);
    let slip = mean(&r.slip[last..]);
    let worst = r.mu[last..].iter().fold(f64::MAX, |m, &x| m.min(x));
    println!(
        "sliding-mode ES: mean slip {slip:.4} m/s, mean μ/μ* {:.5}, worst {:.5}",
        mu / WET.peak,
        worst / WET.peak
    );
    assert!((slip - WET.optimum).abs() < 0.18, "{slip}");
    assert!(worst > (1.0 - 0.011 - 0.002) * WET.peak, "{worst}");
    // after the climb (2.2 s at ρ, plus margin) it is near the peak already
    assert!(r.mu[3500] > 0.98 * WET.peak, "{}", r.mu[3500]);
    assert!(r.mu[200] < 0.6 * WET.peak, "{}", r.mu[200]);
}

#[test]
fn both_seekers_follow_a_moved_optimum() {
    // The same law on a rail whose optimum is 2.0 m/s (not a default's
    // neighbour): it finds that one.
    let curve = Rational {
        peak: 0.05,
        optimum: 2.0,
    };
    for kind in [
        ControllerKind::PerturbationEs,
        ControllerKind::SlidingModeEs,
    ] {
        let config = ControllerConfig::with_kind(kind, Discretisation::Implicit);
        let mut c = Controller::new(config).expect("valid");
        let mut plant = Wheelset::new(&config, 30.0, curve);
        let mut slips = Vec::new();
        for _ in 0..12_000 {
            let o = c.update(&plant.input(0.0, f64::INFINITY));
            for _ in 0..10 {
                plant.step(o.torque, config.period / 10.0);
            }
            slips.push(plant.slip());
        }
        let slip = mean(&slips[10_000..]);
        println!("{kind}: mean slip {slip:.4} m/s on an optimum of 2.0 m/s");
        assert!((slip - 2.0).abs() < 0.3, "{kind}: {slip}");
        let mu = curve.mu(slip);
        assert!(mu > 0.98 * curve.peak, "{kind}: {mu}");
    }
}

/// A wheel on a roller at constant v: J ω̇ = F_a·r − T_b with a scripted
/// F_a(t), integrated exactly for the held torque and force over `substeps`.
fn observe(
    config: &ControllerConfig<f64>,
    force: impl Fn(f64) -> f64,
    demand: f64,
    seconds: f64,
) -> Vec<(f64, f64)> {
    let mut c = Controller::new(*config).expect("valid");
    let (j, r, h) = (config.plant.inertia, config.plant.radius, config.period);
    let v = 20.0;
    let mut omega = v / r;
    let mut out = Vec::new();
    let n = (seconds / h).round() as usize;
    for k in 0..n {
        let t = k as f64 * h;
        let fa = force(t);
        let o = c.update(&ControllerInput {
            slip_velocity: v - r * omega,
            reference: 1.0,
            reference_rate: 0.0,
            adhesion_force: 0.0,
            resistance_force: 0.0,
            demand_torque: demand,
            vehicle_speed: v,
            vehicle_speed_bound: None,
            wheel_speed: omega,
        });
        out.push((fa, c.law_diagnostics().observer_force()));
        omega += h * (fa * r - o.torque) / j;
    }
    out
}

#[test]
fn the_observer_equals_the_plant_force_in_steady_state_and_lags_by_tau() {
    let mut config = ControllerConfig::with_kind(
        ControllerKind::DisturbanceObserver,
        Discretisation::Implicit,
    );
    config.period = 1e-4;
    let tau = config.observer.time_constant;
    let (f1, f2, t0) = (15_000.0, 25_000.0, 0.5);
    // demand 5 kN·m, below F_a·r: the law applies it and the wheel spins
    // up; the observer sees the torque and ω only
    let trace = observe(&config, |t| if t < t0 { f1 } else { f2 }, 5000.0, 0.8);
    let at = |t: f64| trace[(t / config.period).round() as usize].1;
    // steady state before the step: F̂_a = F_a to 0.3 % (the discrete
    // filter's ramp lag is τ − h/2, not τ: an error of h/(2τ) on J·ω̇)
    let before = at(t0 - 1e-3);
    assert!((before - f1).abs() < 0.003 * f1, "{before}");
    // first-order step response: 63.2 % of the step at τ, 86.5 % at 2τ
    let fraction = |t: f64| (at(t0 + t) - f1) / (f2 - f1);
    let one = fraction(tau);
    let two = fraction(2.0 * tau);
    println!("observer step response: {one:.4} at τ, {two:.4} at 2τ");
    assert!((one - (1.0 - libm::exp(-1.0))).abs() < 0.01, "{one}");
    assert!((two - (1.0 - libm::exp(-2.0))).abs() < 0.01, "{two}");
    let after = at(0.8 - config.period);
    assert!((after - f2).abs() < 0.003 * f2, "{after}");
}

#[test]
fn the_observer_law_keeps_the_wheel_near_the_peak_past_it() {
    // demand 8 kN·m, twice the wet holding torque: without the law the
    // wheel locks (closed_loop.rs); with it the wheel keeps turning and the
    // mean adhesion over the last 2 s is most of the peak.
    let config = ControllerConfig::with_kind(
        ControllerKind::DisturbanceObserver,
        Discretisation::Implicit,
    );
    let r = closed_loop(config, 4.0, 8000.0);
    let mu = mean(&r.mu[2000..]);
    println!(
        "observer law: mean μ/μ* {:.4}, ω_min {:.2}",
        mu / WET.peak,
        r.omega_min
    );
    assert!(r.omega_min > 30.0, "{}", r.omega_min);
    assert!(mu > 0.95 * WET.peak, "{mu}");
    let max_slip = r.slip[500..].iter().fold(0.0_f64, |m, &x| m.max(x));
    assert!(max_slip < 3.0 * WET.optimum, "{max_slip}");
}

#[test]
fn the_observer_law_releases_a_wheel_the_brake_holds_locked() {
    // The wheel locked under the full demand at 20 m/s while the law was
    // cut out (the speed estimate was below the cut-out for 0.2 s; the
    // observer ran all along and reads F̂_a·r = T_b: a held wheel does not
    // accelerate). Once the law acts, the slip (the whole speed) is beyond
    // the low-speed limit: the torque must fall below F_a·r, the wheel turn
    // again and come back to the curve's peak.
    let config = ControllerConfig::with_kind(
        ControllerKind::DisturbanceObserver,
        Discretisation::Implicit,
    );
    let mut c = Controller::new(config).expect("valid config");
    let mut plant = Wheelset::new(&config, 20.0, WET);
    plant.omega = 0.0;
    let demand = 8000.0;
    let h = config.period;
    let dt = h / 10.0;
    let mut locked_after = 0.0;
    let mut omega_end = 0.0;
    let periods = (3.0 / h) as usize;
    let engage = (0.2 / h) as usize;
    for k in 0..periods {
        let mut input = plant.input(0.0, demand);
        if k < engage {
            input.vehicle_speed = 0.5; // below the cut-out: the demand applies
        }
        let o = c.update(&input);
        if k < engage {
            assert_eq!(o.torque, demand, "cut out: the demand applies");
        }
        for _ in 0..10 {
            plant.step(o.torque, dt);
        }
        if k >= engage && plant.omega == 0.0 {
            locked_after += h;
        }
        omega_end = plant.omega;
    }
    println!(
        "held wheel: locked {locked_after:.3} s after the law engaged, ω_end {omega_end:.2} rad/s"
    );
    // The limit F̂_a·r·(1 − ρ) and the observer's filter (α = 1 − e^(−h/τ)
    // per period) make F̂_a·r fall by the factor 1 − α·ρ each period while
    // the wheel is held, from T_b = 8 kN·m to below F_a·r of the locked
    // wheel (μ(20 m/s) ≈ 0.01 on this curve): ln(8000/(F_a·r))/(α·ρ)
    // periods, plus one period for the torque to act.
    let (tau, rho) = (config.observer.time_constant, config.observer.lock_release);
    let alpha = 1.0 - libm::exp(-h / tau);
    let held_torque = WET.mu(20.0) * config.plant.mass * common::G * config.plant.radius;
    let expected = libm::log(demand / held_torque) / (alpha * rho) * h;
    println!("expected release of the held wheel: {expected:.3} s");
    assert!(
        locked_after <= expected * 1.1 + 2.0 * h,
        "{locked_after} vs {expected}"
    );
    assert!(
        locked_after > 0.0,
        "the wheel was held locked when the law engaged"
    );
    // and it turns for the rest of the 3 s
    assert!(omega_end > 0.0, "{omega_end}");
}

#[test]
fn the_observer_lock_release_must_lie_in_its_range() {
    let mut config = ControllerConfig::<f64>::with_kind(
        ControllerKind::DisturbanceObserver,
        Discretisation::Implicit,
    );
    for bad in [0.0, -0.5, 1.5] {
        config.observer.lock_release = bad;
        let e = Controller::new(config).expect_err("must be refused");
        let text = e.to_string();
        assert!(
            text.contains("observer.lock_release") && text.contains("(0, 1]"),
            "{bad}: {text}"
        );
    }
    config.observer.lock_release = f64::NAN;
    let e = Controller::new(config).expect_err("NaN must be refused");
    assert!(e.to_string().contains("observer.lock_release"), "{e}");
    for good in [1e-3, 0.5, 1.0] {
        config.observer.lock_release = good;
        assert!(Controller::new(config).is_ok(), "{good}");
    }
}

#[test]
fn the_observer_margin_must_let_the_wheel_readhere() {
    let mut config = ControllerConfig::<f64>::with_kind(
        ControllerKind::DisturbanceObserver,
        Discretisation::Implicit,
    );
    config.observer.margin = 0.12; // = J/(m r²) of the paper's axle
    let e = Controller::new(config).expect_err("must be refused");
    assert!(e.to_string().contains("observer.margin"), "{e}");
    // other laws do not care about it
    config.kind = ControllerKind::SuperTwisting;
    assert!(Controller::new(config).is_ok());
}

/// The full threshold phases on a scripted slip trace at v = 20 m/s: each
/// segment (duration [s], slip rate dv_s/dt [m/s²]; at constant v the
/// wheel's circumferential deceleration is dv_s/dt).
fn scripted(config: &ControllerConfig<f64>, segments: &[(f64, f64)]) -> Vec<(f64, RulePhase, f64)> {
    let mut c = Controller::new(*config).expect("valid");
    let (r, h, v) = (config.plant.radius, config.period, 20.0);
    let mut slip = 0.0;
    let mut t = 0.0;
    let mut out = Vec::new();
    for &(duration, rate) in segments {
        for _ in 0..(duration / h).round() as usize {
            let o = c.update(&ControllerInput {
                slip_velocity: slip,
                reference: 1.0,
                reference_rate: 0.0,
                adhesion_force: 0.0,
                resistance_force: 0.0,
                demand_torque: SCRIPT_DEMAND,
                vehicle_speed: v,
                vehicle_speed_bound: None,
                wheel_speed: (v - slip) / r,
            });
            let phase = c
                .law_diagnostics()
                .rule_phase()
                .expect("full phases report their phase");
            assert_eq!(o.diagnostics.rule_state, Some(phase.action()));
            out.push((t, phase, o.torque));
            slip += rate * h;
            t += h;
        }
    }
    out
}

/// The scripted traces' demand [N·m]: above what the phases reach, so the
/// demand never ends a phase.
const SCRIPT_DEMAND: f64 = 16_000.0;

fn full() -> ControllerConfig<f64> {
    let mut config =
        ControllerConfig::with_kind(ControllerKind::RuleBased, Discretisation::Implicit);
    config.rule_based.phases = RulePhases::Full;
    config
}

/// (first time, phase) of each run of equal phases.
fn runs(trace: &[(f64, RulePhase, f64)]) -> Vec<(f64, RulePhase)> {
    let mut out: Vec<(f64, RulePhase)> = Vec::new();
    for &(t, p, _) in trace {
        if out.last().is_none_or(|&(_, q)| q != p) {
            out.push((t, p));
        }
    }
    out
}

#[test]
fn the_full_threshold_phases_follow_their_table() {
    use RulePhase::*;
    let config = full();
    // a = 4 m/s² (−a), +a = 0.5, +A = 2, λ1 = min(1.5 m/s, 0.3·20) = 1.5
    let trace = scripted(
        &config,
        &[
            (0.2, 0.0),  // rolling: apply
            (0.3, 6.0),  // decelerating at 6 > a: hold, then past λ1: vent
            (0.2, -1.0), // spinning up at 1 > +a: hold
            (0.2, -4.0), // at 4 > +A: fast re-apply
            (0.2, -1.0), // below +A: hold
            (0.2, 0.0),  // below +a, slip 0.6 < λ1: pulsed re-apply
            (0.2, 6.0),  // −a again: vent
        ],
    );
    let r = runs(&trace);
    let phases: Vec<_> = r.iter().map(|&(_, p)| p).collect();
    assert_eq!(
        phases,
        [
            Apply,
            HoldDeceleration,
            Release,
            HoldAcceleration,
            FastReapply,
            HoldAcceleration,
            Pulse,
            Release
        ],
        "{r:?}"
    );
    // Each transition where its threshold is crossed, through the 10 ms
    // deceleration filter d = d_∞ + (d_0 − d_∞)·e^(−t/τ):
    let expected = [
        0.0,
        0.2 + 0.01 * libm::log(3.0),  // 6(1 − e^(−t/τ)) > 4
        0.2 + 1.5 / 6.0,              // slip > 1.5 at 6 m/s²
        0.5 + 0.01 * libm::log(14.0), // 1 − 7e^(−t/τ) > 0.5
        0.7 + 0.01 * libm::log(1.5),  // 4 − 3e^(−t/τ) > 2
        0.9 + 0.01 * libm::log(3.0),  // 1 + 3e^(−t/τ) ≤ 2
        1.1 + 0.01 * libm::log(2.0),  // e^(−t/τ) ≤ 0.5
        1.3 + 0.01 * libm::log(3.0),  // 6(1 − e^(−t/τ)) > 4
    ];
    for (&(t, p), &e) in r.iter().zip(&expected) {
        assert!(
            (t - e).abs() <= 2.5e-3,
            "{p}: at {t:.4} s, expected {e:.4} s"
        );
    }
    // the torque in each phase: +T_max·h/1 s, held, −T_max·h/0.25 s,
    // +T_max·h/0.25 s, and pulses of 20 ms filling, 80 ms holding
    let step = |i: usize| trace[i].2 - trace[i - 1].2;
    for i in 1..trace.len() {
        let (prev, now) = (trace[i - 1].1, trace[i].1);
        if prev != now || trace[i].2 == 0.0 || trace[i].2 == SCRIPT_DEMAND {
            continue;
        }
        let d = step(i);
        let want = match now {
            Apply => 17.0,
            HoldDeceleration | HoldAcceleration => 0.0,
            Release => -68.0,
            FastReapply => 68.0,
            Pulse => d, // checked below
        };
        assert!((d - want).abs() < 1e-9, "{now} at {}: step {d}", trace[i].0);
    }
    let pulse: Vec<f64> = trace
        .windows(2)
        .filter(|w| w[0].1 == Pulse && w[1].1 == Pulse)
        .map(|w| w[1].2 - w[0].2)
        .collect();
    // the first pulse period fills, then 19 more fills, 80 holds, 20 fills…
    let fills = pulse.iter().filter(|&&d| d > 0.0).count();
    let holds = pulse.iter().filter(|&&d| d == 0.0).count();
    assert!(pulse.len() > 150, "{}", pulse.len());
    assert!(
        (fills as f64 / pulse.len() as f64 - 0.2).abs() < 0.05,
        "{fills} fills, {holds} holds"
    );
    assert!(pulse[..19].iter().all(|&d| d == 17.0) && pulse[19..99].iter().all(|&d| d == 0.0));
}

#[test]
fn the_venting_timer_locks_the_dump_valve_until_the_slip_recovers() {
    use RulePhase::*;
    let config = full();
    let trace = scripted(&config, &[(0.2, 0.0), (3.0, 6.0), (0.5, -30.0), (0.5, 0.0)]);
    let vent: Vec<_> = trace.iter().filter(|x| x.1 == Release).collect();
    // one venting phase of exactly 1.5 s (1500 periods), then never again
    // while the slip stays above λ1
    assert_eq!(vent.len(), 1500, "{}", vent.len());
    let end = vent.last().expect("vented").0;
    let after: Vec<_> = trace.iter().filter(|x| x.0 > end && x.0 < 3.2).collect();
    assert!(after.iter().all(|x| x.1 != Release));
    assert!(after.iter().any(|x| x.1 == Pulse), "re-applies in pulses");
    // torque rises again while locked out
    assert!(after.last().expect("some").2 > after[0].2);
}

/// When the fail-safe re-arms (the demand removed), the full phases start
/// again from phase 1 in that very period: a law that tripped the fail-safe
/// while venting does not carry its venting phase into the next brake
/// application. (It did: the reset was written to the stored state after
/// the period's copy was taken, and the copy overwrote it.)
#[test]
fn the_full_phases_restart_from_apply_when_the_failsafe_re_arms() {
    use RulePhase::*;
    let mut config = full();
    config.failsafe_release_time = 0.5;
    config.rule_based.max_release_time = f64::INFINITY;
    let mut c = Controller::new(config).expect("valid");
    let (r, v) = (config.plant.radius, 20.0);
    let input = |slip: f64, demand: f64| ControllerInput {
        slip_velocity: slip,
        demand_torque: demand,
        vehicle_speed: v,
        wheel_speed: (v - slip) / r,
        ..Default::default()
    };
    let phase = |c: &Controller<f64>| c.law_diagnostics().rule_phase().expect("full phases");
    // a stuck slip of 3 m/s > λ1 = 1.5 m/s: vent, and the fail-safe trips
    // after 0.5 s of released brake
    let mut tripped = false;
    for _ in 0..1000 {
        let o = c.update(&input(3.0, SCRIPT_DEMAND));
        if o.diagnostics.failsafe {
            tripped = true;
            break;
        }
        assert_eq!(phase(&c), Release);
    }
    assert!(tripped, "the fail-safe trips");
    assert_eq!(phase(&c), Release, "latched: the law does not run");
    // the demand removed, the slip gone: the fail-safe re-arms and the law
    // is back in phase 1 (from phase 3, no slip would have gone on to 4)
    let o = c.update(&input(0.0, 0.0));
    assert!(!o.diagnostics.failsafe);
    assert_eq!(phase(&c), Apply, "phase 1 from the re-arming period");
    // the next application rises at the normal rate T_max·h/1 s = 17 N·m
    // per period, not in the pulses of phase 7 (20 ms filling, 80 ms holding)
    let mut last = o.torque;
    for k in 0..100 {
        let o = c.update(&input(0.0, SCRIPT_DEMAND));
        assert_eq!(phase(&c), Apply, "period {k}");
        assert!(
            (o.torque - last - 17.0).abs() < 1e-9,
            "period {k}: {} after {last}",
            o.torque
        );
        last = o.torque;
    }
}

#[test]
fn simple_phases_are_the_default_and_report_no_phase() {
    let config =
        ControllerConfig::<f64>::with_kind(ControllerKind::RuleBased, Discretisation::Implicit);
    assert_eq!(config.rule_based.phases, RulePhases::Simple);
    let mut c = Controller::new(config).expect("valid");
    let o = c.update(&ControllerInput {
        slip_velocity: 2.0,
        demand_torque: 5000.0,
        vehicle_speed: 20.0,
        wheel_speed: 36.0,
        ..Default::default()
    });
    assert_eq!(c.law_diagnostics(), LawDiagnostics::Paper);
    assert_eq!(c.law_diagnostics().rule_phase(), None);
    assert_eq!(o.diagnostics.rule_state, Some(RuleState::Release));
}

fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -50.0..50.0_f64,
        2 => -3e4..3e4_f64,
        1 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The invariants of `properties.rs` for the full threshold phases and
    /// the new laws with random (valid) settings of their own.
    #[test]
    fn new_laws_keep_the_torque_finite_bounded_and_below_the_demand(
        which in 0..4_usize,
        gain in 0.0..2000.0_f64,
        margin in 0.0..0.11_f64,
        tau in 1e-3..0.5_f64,
        inputs in prop::collection::vec(
            (any_value(), any_value(), any_value(), any_value(), any_value(), any_value()),
            1..80,
        ),
    ) {
        let mut config = match which {
            0 => full(),
            1 => ControllerConfig::with_kind(ControllerKind::PerturbationEs, Discretisation::Explicit),
            2 => ControllerConfig::with_kind(ControllerKind::SlidingModeEs, Discretisation::Implicit),
            _ => ControllerConfig::with_kind(ControllerKind::DisturbanceObserver, Discretisation::Implicit),
        };
        config.perturbation_es.gain = gain;
        config.sliding_mode_es.reference_speed = 0.1 + gain;
        config.observer.margin = margin;
        config.observer.time_constant = tau;
        config.rule_based.max_release_time = tau;
        let mut c = Controller::new(config).expect("valid");
        for &(vs, fa, d, v, w, rf) in &inputs {
            let out = c.update(&ControllerInput {
                slip_velocity: vs,
                reference: 1.0,
                reference_rate: 0.0,
                adhesion_force: fa * 100.0,
                resistance_force: rf,
                demand_torque: d * 1000.0,
                vehicle_speed: v,
                vehicle_speed_bound: None,
                wheel_speed: w,
            });
            let t = out.torque;
            prop_assert!(t.is_finite() && (0.0..=config.torque_max).contains(&t), "{t}");
            if !d.is_nan() {
                prop_assert!(t <= (d * 1000.0).max(0.0), "{t} above {d}");
            }
            prop_assert!(c.law_diagnostics().seeking_centre().is_finite());
        }
    }
}

#[test]
fn f32_runs_the_new_laws() {
    for kind in [
        ControllerKind::PerturbationEs,
        ControllerKind::SlidingModeEs,
        ControllerKind::DisturbanceObserver,
    ] {
        let mut c = Controller::new(ControllerConfig::<f32>::with_kind(
            kind,
            Discretisation::Implicit,
        ))
        .expect("valid");
        for k in 0..2000 {
            let vs = 0.5 + 0.001 * k as f32;
            let t = c
                .update(&ControllerInput {
                    slip_velocity: vs,
                    reference: 1.0,
                    reference_rate: 0.0,
                    adhesion_force: 0.08 * 8000.0 * G as f32,
                    resistance_force: 0.0,
                    demand_torque: 8000.0,
                    vehicle_speed: 20.0,
                    vehicle_speed_bound: None,
                    wheel_speed: (20.0 - vs) / 0.5,
                })
                .torque;
            assert!(t.is_finite() && (0.0..=8000.0).contains(&t), "{kind}: {t}");
        }
    }
}

#[test]
fn the_seeker_reads_the_configured_gravity() {
    // J = F̂_a/(m·g) enters the perturbation seeker linearly, so g and the
    // gain doubled is the same law bit for bit (halving by a power of two
    // is exact), and g doubled alone is another one.
    let mut config =
        ControllerConfig::with_kind(ControllerKind::PerturbationEs, Discretisation::Implicit);
    config.perturbation_es.initial_slip_velocity = 0.3;
    let base = closed_loop(config, 2.0, f64::INFINITY);
    config.plant.gravity *= 2.0;
    let alone = closed_loop(config, 2.0, f64::INFINITY);
    config.perturbation_es.gain *= 2.0;
    let both = closed_loop(config, 2.0, f64::INFINITY);
    assert_eq!(base.centre, both.centre);
    assert_eq!(base.slip, both.slip);
    assert_ne!(base.centre, alone.centre);
    // and a g that is not a weight is refused, by its key
    config.plant.gravity = 0.0;
    let e = Controller::new(config).expect_err("g = 0");
    assert!(e.to_string().contains("plant.gravity_m_s2"), "{e}");
}

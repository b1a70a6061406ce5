//! Every controller on the corrected wheelset (model §2) with an adhesion
//! peak below the demand: the no-anti-slip baseline locks the wheel, the
//! others do not, and the implicit laws do not chatter.

use crate::common;

use antislip_controller::{Controller, ControllerConfig, ControllerKind, Discretisation};
use common::{Rational, Wheelset, total_variation};

/// The wet surface's peak (paper Table 1) at the paper's optimum.
const WET: Rational = Rational {
    peak: 0.0830,
    optimum: 1.2099,
};
const DEMAND: f64 = 8000.0; // > the wet holding torque ≈ 3650 N·m

struct Run {
    slip: Vec<f64>,
    torque: Vec<f64>,
    omega_min: f64,
    v_end: f64,
}

fn run(kind: ControllerKind, discretisation: Discretisation, seconds: f64) -> Run {
    run_with(kind, discretisation, seconds, DEMAND)
}

fn run_with(
    kind: ControllerKind,
    discretisation: Discretisation,
    seconds: f64,
    demand: f64,
) -> Run {
    let config = ControllerConfig::<f64>::with_kind(kind, discretisation);
    let mut c = Controller::new(config).expect("valid config");
    let mut plant = Wheelset::new(&config, 20.0, WET);
    let periods = (seconds / config.period) as usize;
    let substeps = 10;
    let dt = config.period / substeps as f64;
    let mut out = Run {
        slip: Vec::new(),
        torque: Vec::new(),
        omega_min: f64::MAX,
        v_end: 0.0,
    };
    for _ in 0..periods {
        let o = c.update(&plant.input(WET.optimum, demand));
        for _ in 0..substeps {
            plant.step(o.torque, dt);
        }
        out.slip.push(plant.slip());
        out.torque.push(o.torque);
        out.omega_min = out.omega_min.min(plant.omega);
    }
    out.v_end = plant.v;
    out
}

fn rms(xs: &[f64], target: f64) -> f64 {
    (xs.iter().map(|x| (x - target) * (x - target)).sum::<f64>() / xs.len() as f64).sqrt()
}

#[test]
fn no_anti_slip_locks_the_wheel() {
    let r = run(ControllerKind::None, Discretisation::Implicit, 2.0);
    assert_eq!(r.omega_min, 0.0);
    assert!(r.torque.iter().all(|&t| t == DEMAND));
}

#[test]
fn sliding_laws_track_the_optimum() {
    for (kind, disc, tol) in [
        (ControllerKind::Smc, Discretisation::Implicit, 1e-3),
        (
            ControllerKind::SuperTwisting,
            Discretisation::Implicit,
            1e-3,
        ),
        (ControllerKind::Smc, Discretisation::Explicit, 2e-2),
    ] {
        let r = run(kind, disc, 2.0);
        let tail = &r.slip[500..];
        let e = rms(tail, WET.optimum);
        assert!(e < tol, "{kind} {disc}: rms {e}");
        assert!(r.omega_min > 30.0, "{kind} {disc}");
    }
}

#[test]
fn implicit_laws_do_not_chatter_and_explicit_super_twisting_is_worst() {
    let measure = |kind, disc| {
        // emergency brake: demand "maximum", bounded by T_max only
        let r = run_with(kind, disc, 2.0, f64::INFINITY);
        // N·m per second over the last 1.5 s, and the slip's rms error
        (
            total_variation(&r.torque[500..]) / 1.5,
            rms(&r.slip[500..], WET.optimum),
        )
    };
    let (tv_est, e_est) = measure(ControllerKind::SuperTwisting, Discretisation::Explicit);
    let (tv_esmc, e_esmc) = measure(ControllerKind::Smc, Discretisation::Explicit);
    let (tv_ist, e_ist) = measure(ControllerKind::SuperTwisting, Discretisation::Implicit);
    let (tv_ismc, e_ismc) = measure(ControllerKind::Smc, Discretisation::Implicit);
    println!("torque total variation [N·m/s] / slip rms error [m/s]:");
    println!("  explicit STSMC {tv_est:.4e} / {e_est:.4e}");
    println!("  explicit SMC   {tv_esmc:.4e} / {e_esmc:.4e}");
    println!("  implicit SMC   {tv_ismc:.4e} / {e_ismc:.4e}");
    println!("  implicit STSMC {tv_ist:.4e} / {e_ist:.4e}");
    // Both explicit laws degenerate into pulse trains cut at 0 whose mean is
    // the holding torque T_hold ≈ 3.65 kN·m: pulses of (J/r)·2γ2 ≈ 9.5 kN·m
    // (SMC) or of T_max (super-twisting at k1 = 2000, whose unsaturated
    // swing (J/r)·2k1·√|s| is far beyond it). The total variation of such a
    // train is ≈ 2·T_hold/h whatever the pulse height, so it is the same for
    // both; the slip error shows that super-twisting is the worse (model §6).
    assert!(tv_est > 0.9 * 2.0 * 3650.0 / 1e-3 && tv_esmc > 0.9 * 2.0 * 3650.0 / 1e-3);
    assert!(e_est > 2.0 * e_esmc);
    // The implicit laws settle to a constant torque: no variation at all
    // once settled (the plant's Φ is constant at the optimum's flat peak).
    assert!(tv_ist < 1e-6 * tv_est, "{tv_ist}");
    assert!(tv_ismc < 1e-6 * tv_esmc, "{tv_ismc}");
}

#[test]
fn rule_based_keeps_the_wheel_turning() {
    let r = run(ControllerKind::RuleBased, Discretisation::Implicit, 3.0);
    assert!(r.omega_min > 0.0, "wheel locked");
    let max_slip = r.slip[200..].iter().fold(0.0_f64, |m, &x| m.max(x));
    assert!(max_slip < 4.0, "max slip {max_slip}");
    // it brakes: the vehicle lost speed at a reasonable fraction of μ*·g
    let decel = (20.0 - r.v_end) / 3.0;
    assert!(decel > 0.5 * WET.peak * common::G, "decel {decel}");
}

//! The plant against independent expectations: a separate integration of
//! the same equations, RK4's order, momentum balance, wheel lock.

// std's exp is the independent reference here, against the crate's libm.
#![allow(clippy::disallowed_methods)]

use antislip_adhesion::Preset;
use antislip_sim::{
    Plant, PlantInput, PlantState, RunningResistance, Surface, SurfaceModel, WheelsetParams,
};

fn dry_surface() -> Surface {
    Surface {
        previous: None,
        current: SurfaceModel::DoubleExponential(Preset::Dry.curve()),
        weight: 1.0,
    }
}

fn plant() -> Plant {
    Plant {
        wheelset: WheelsetParams::default(),
        resistance: RunningResistance::default(),
    }
}

/// An independent transcription of model §2 for a rolling wheel (no lock),
/// with std's exp and its own RK4.
fn reference_derivative(s: [f64; 3], torque: f64, w_res: f64) -> [f64; 3] {
    let (m, j, r, g) = (8000.0, 240.0, 0.5, 9.81);
    let res = RunningResistance::default();
    let vs = s[1] - r * s[2];
    let mu = (-0.54 * vs).exp() - (-1.2 * vs).exp();
    let fa = mu * m * g;
    let f = res.constant_n + res.linear_n_per_m_s * s[1] + res.quadratic_n_per_m2_s2 * s[1] * s[1];
    [s[1], -(fa + f + w_res) / m, (fa * r - torque) / j]
}

fn reference_run(s0: [f64; 3], torque: f64, w_res: f64, dt: f64, steps: usize) -> [f64; 3] {
    let mut s = s0;
    let add =
        |a: [f64; 3], k: f64, b: [f64; 3]| [a[0] + k * b[0], a[1] + k * b[1], a[2] + k * b[2]];
    for _ in 0..steps {
        let k1 = reference_derivative(s, torque, w_res);
        let k2 = reference_derivative(add(s, dt / 2.0, k1), torque, w_res);
        let k3 = reference_derivative(add(s, dt / 2.0, k2), torque, w_res);
        let k4 = reference_derivative(add(s, dt, k3), torque, w_res);
        for i in 0..3 {
            s[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    s
}

fn run(
    plant: &Plant,
    s0: PlantState,
    torque: f64,
    w_res: f64,
    dt: f64,
    steps: usize,
) -> PlantState {
    let surface = dry_surface();
    let input = PlantInput {
        brake_torque: torque,
        curve_resistance: w_res,
        surface: &surface,
    };
    (0..steps).fold(s0, |s, _| plant.step(&s, &input, dt))
}

const START: PlantState = PlantState {
    position: 0.0,
    speed: 20.0,
    wheel_speed: 39.0,
};

#[test]
fn constant_torque_matches_an_independent_integration_at_a_tenth_of_the_step() {
    let p = plant();
    // 9000 N·m is below the dry adhesion limit: the wheel keeps rolling.
    let (torque, w_res) = (9000.0, 58.86);
    let ours = run(&p, START, torque, w_res, 1e-4, 20_000);
    let reference = reference_run([0.0, 20.0, 39.0], torque, w_res, 1e-5, 200_000);
    assert!(
        (ours.position - reference[0]).abs() < 1e-8,
        "{} vs {}",
        ours.position,
        reference[0]
    );
    assert!(
        (ours.speed - reference[1]).abs() < 1e-9,
        "{} vs {}",
        ours.speed,
        reference[1]
    );
    assert!(
        (ours.wheel_speed - reference[2]).abs() < 1e-8,
        "{} vs {}",
        ours.wheel_speed,
        reference[2]
    );
    assert!(
        ours.wheel_speed > 0.0 && ours.slip_velocity(0.5) < 1.2,
        "stays rolling"
    );
}

#[test]
fn rk4_error_falls_about_sixteen_times_when_dt_halves() {
    let p = plant();
    // The first 0.2 s: the wheel's transient (time constant about
    // J/(r²·m·g·dμ/dv_s) ≈ 19 ms) dominates, so the steps below resolve it
    // coarsely enough for RK4's error to stand well above rounding.
    let truth = reference_run([0.0, 20.0, 39.0], 9000.0, 0.0, 1e-6, 200_000);
    let err = |dt: f64| {
        let steps = (0.2 / dt).round() as usize;
        let s = run(&p, START, 9000.0, 0.0, dt, steps);
        (s.wheel_speed - truth[2]).abs() + (s.speed - truth[1]).abs()
    };
    // Steps coarse enough that RK4's error stands well above rounding.
    let (e1, e2, e3) = (err(4e-3), err(2e-3), err(1e-3));
    for (coarse, fine) in [(e1, e2), (e2, e3)] {
        let ratio = coarse / fine;
        assert!(
            (11.0..22.0).contains(&ratio),
            "error ratio {ratio} ({coarse:e} / {fine:e})"
        );
    }
}

#[test]
fn momentum_lost_equals_the_integral_of_the_forces() {
    let p = plant();
    let surface = dry_surface();
    let torque = 8000.0;
    let w_res = 100.0;
    let input = PlantInput {
        brake_torque: torque,
        curve_resistance: w_res,
        surface: &surface,
    };
    let dt = 1e-4;
    let mut s = START;
    let (mut impulse_body, mut impulse_wheel) = (0.0, 0.0);
    let net = |st: &PlantState| {
        let f = p.forces(st, &input);
        (
            f.adhesion + f.running_resistance + f.curve_resistance,
            f.adhesion * 0.5 - torque,
        )
    };
    for _ in 0..30_000 {
        let (b0, w0) = net(&s);
        let next = p.step(&s, &input, dt);
        let (b1, w1) = net(&next);
        // Trapezoid in time: second order, ample at this step for 1e-6.
        impulse_body += 0.5 * dt * (b0 + b1);
        impulse_wheel += 0.5 * dt * (w0 + w1);
        s = next;
    }
    let lost = 8000.0 * (START.speed - s.speed);
    assert!(
        (lost - impulse_body).abs() < 1e-6 * lost,
        "{lost} vs {impulse_body}"
    );
    let spun = 240.0 * (s.wheel_speed - START.wheel_speed);
    assert!(
        (spun - impulse_wheel).abs() < 1e-6 * spun.abs().max(1.0),
        "{spun} vs {impulse_wheel}"
    );
}

#[test]
fn torque_above_the_adhesion_limit_locks_the_wheel_and_release_unlocks_it() {
    let p = plant();
    // Polach wet rail: unlike the double exponential, a sliding wheel keeps
    // μ0·A of adhesion, which spins it up again on release.
    let surface = Surface {
        previous: None,
        current: SurfaceModel::Polach(
            antislip_adhesion::Polach::new(antislip_adhesion::PolachParams::WET).unwrap(),
        ),
        weight: 1.0,
    };
    let dt = 1e-4;
    let mut s = START;
    // Above the peak holding torque 0.243·m·g·r ≈ 9.5 kN·m.
    let heavy = PlantInput {
        brake_torque: 15_000.0,
        curve_resistance: 0.0,
        surface: &surface,
    };
    let mut locked_at = None;
    for k in 0..20_000 {
        s = p.step(&s, &heavy, dt);
        assert!(s.wheel_speed >= 0.0, "ω went negative at step {k}");
        if s.wheel_speed == 0.0 && locked_at.is_none() {
            locked_at = Some(k);
        }
    }
    let locked_at = locked_at.expect("the wheel locks under 15 kN·m");
    assert!(
        locked_at < 15_000,
        "locks within 1.5 s, at step {locked_at}"
    );
    assert_eq!(s.wheel_speed, 0.0, "stays locked");
    assert!(s.speed > 0.0);
    // Release: adhesion spins the wheel back up towards the vehicle speed.
    let released = PlantInput {
        brake_torque: 0.0,
        curve_resistance: 0.0,
        surface: &surface,
    };
    for _ in 0..50_000 {
        s = p.step(&s, &released, dt);
    }
    assert!(s.wheel_speed > 0.0);
    assert!(
        s.slip_velocity(0.5) < 0.05,
        "rolls again: slip {}",
        s.slip_velocity(0.5)
    );
}

#[test]
fn resistance_never_pushes_the_vehicle_backwards() {
    let p = plant();
    let s = PlantState {
        position: 0.0,
        speed: 0.0,
        wheel_speed: 0.0,
    };
    let surface = dry_surface();
    let input = PlantInput {
        brake_torque: 1000.0,
        curve_resistance: 500.0,
        surface: &surface,
    };
    let next = p.step(&s, &input, 1e-3);
    assert_eq!(next.speed, 0.0);
    assert_eq!(next.wheel_speed, 0.0);
    assert_eq!(next.position, 0.0);
}

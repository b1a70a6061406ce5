//! The brake cylinder against closed forms computed independently of the
//! crate (e and ln 2 from `core`'s constants, not from libm).

use core::f64::consts::{E, LN_2};

use antislip_pneumatic::{
    BrakeCylinder, BrakeCylinderConfig, CylinderInput, NORMAL_PRESSURE_PA, ValveState,
};

fn config() -> BrakeCylinderConfig<f64> {
    BrakeCylinderConfig::default()
}

fn step(c: &mut BrakeCylinder<f64>, valve: ValveState, demand: f64, dt: f64) -> f64 {
    c.update(&CylinderInput {
        valve,
        demand_pressure_pa: demand,
        duration_s: dt,
    })
    .pressure_pa
}

/// `|a − b| ≤ tol`, with a message.
fn close(a: f64, b: f64, tol: f64) {
    assert!(
        (a - b).abs() <= tol,
        "{a} vs {b} (diff {}, tol {tol})",
        a - b
    );
}

#[test]
fn vent_follows_the_exponential() {
    let cfg = config();
    let tv = cfg.vent_time_constant_s;
    let p1 = 350_000.0;
    // one time constant leaves 1/e, τ·ln 2 leaves one half, 3τ leaves 1/e³
    close(
        cfg.pressure_after(p1, ValveState::Vent, 0.0, tv),
        p1 / E,
        1e-9,
    );
    close(
        cfg.pressure_after(p1, ValveState::Vent, 0.0, tv * LN_2),
        p1 / 2.0,
        1e-9,
    );
    close(
        cfg.pressure_after(p1, ValveState::Vent, 0.0, 3.0 * tv),
        p1 / (E * E * E),
        1e-9,
    );
    // the demand pressure plays no part in venting
    close(
        cfg.pressure_after(p1, ValveState::Vent, 380_000.0, tv),
        p1 / E,
        1e-9,
    );
}

#[test]
fn apply_follows_the_exponential_both_ways() {
    let cfg = config();
    let ta = cfg.fill_time_constant_s;
    for (p, pc) in [
        (0.0, 380_000.0),
        (50_000.0, 200_000.0),
        (300_000.0, 100_000.0),
    ] {
        close(
            cfg.pressure_after(p, ValveState::Apply, pc, ta),
            pc + (p - pc) / E,
            1e-9,
        );
        close(
            cfg.pressure_after(p, ValveState::Apply, pc, ta * LN_2),
            (p + pc) / 2.0,
            1e-9,
        );
    }
    // 3 τ_a = 1 s: 95.0 % of a step, the default's reading of EN 14531's rise time
    let p = cfg.pressure_after(0.0, ValveState::Apply, 380_000.0, 1.0);
    close(p / 380_000.0, 1.0 - 1.0 / (E * E * E), 1e-12);
    assert!((p / 380_000.0 - 0.950).abs() < 1e-3);
}

#[test]
fn hold_keeps_the_pressure() {
    let cfg = config();
    for dt in [0.0, 1e-3, 5.0, f64::INFINITY] {
        assert_eq!(
            cfg.pressure_after(123_456.0, ValveState::Hold, 380_000.0, dt),
            123_456.0
        );
    }
}

#[test]
fn many_small_steps_equal_one_large_step() {
    let cfg = config();
    for (valve, p0, pc) in [
        (ValveState::Apply, 0.0, 380_000.0),
        (ValveState::Apply, 380_000.0, 120_000.0),
        (ValveState::Vent, 380_000.0, 380_000.0),
    ] {
        let mut c = BrakeCylinder::with_pressure(cfg, p0).unwrap();
        let n = 1000;
        let h = 1e-3;
        let mut euler = p0;
        let tau = if valve == ValveState::Apply {
            cfg.fill_time_constant_s
        } else {
            cfg.vent_time_constant_s
        };
        let target = if valve == ValveState::Apply { pc } else { 0.0 };
        for _ in 0..n {
            step(&mut c, valve, pc, h);
            euler += h * (target - euler) / tau;
        }
        let one = cfg.pressure_after(p0, valve, pc, n as f64 * h);
        let exact_gap = (c.pressure_pa() - one).abs();
        let euler_gap = (euler - one).abs();
        // to rounding: 1000 steps of a 4e5 Pa value
        assert!(exact_gap < 1e-7, "{valve}: {exact_gap} Pa");
        // where a first-order integrator at the same step is visibly off
        assert!(
            euler_gap > 1e4 * exact_gap.max(1e-10),
            "{valve}: {euler_gap}"
        );
    }
}

#[test]
fn uneven_steps_compose_too() {
    let cfg = config();
    let mut c = BrakeCylinder::new(cfg).unwrap();
    // 0.1 + 0.25 + 0.05 + 0.6 + 1e-4·1000 = 1.1 s of apply in uneven pieces
    for dt in [0.1, 0.25, 0.05, 0.6] {
        step(&mut c, ValveState::Apply, 380_000.0, dt);
    }
    for _ in 0..1000 {
        step(&mut c, ValveState::Apply, 380_000.0, 1e-4);
    }
    let one = cfg.pressure_after(0.0, ValveState::Apply, 380_000.0, 1.1);
    close(c.pressure_pa(), one, 1e-7);
}

#[test]
fn torque_is_the_rigging_gain_above_the_return_spring() {
    let cfg = config();
    let mut c = BrakeCylinder::new(cfg).unwrap();
    let out = c.update(&CylinderInput {
        valve: ValveState::Apply,
        demand_pressure_pa: 380_000.0,
        duration_s: f64::INFINITY,
    });
    assert_eq!(out.pressure_pa, 380_000.0);
    close(out.torque_n_m, 17_000.0, 1e-9);
    // vent until just below the return spring: no torque left
    let t_zero = cfg.vent_time_constant_s * libm::log(380_000.0 / 40_000.0) + 1e-6;
    let out = c.update(&CylinderInput {
        valve: ValveState::Vent,
        demand_pressure_pa: 380_000.0,
        duration_s: t_zero,
    });
    assert!(out.pressure_pa < 40_000.0 && out.pressure_pa > 39_990.0);
    assert_eq!(out.torque_n_m, 0.0);
    assert_eq!(c.torque_n_m(), 0.0);
}

#[test]
fn vented_air_matches_the_closed_form_for_a_known_sequence() {
    let cfg = config();
    let (ta, tv, p_max) = (
        cfg.fill_time_constant_s,
        cfg.vent_time_constant_s,
        cfg.max_pressure_pa,
    );
    let mut c = BrakeCylinder::with_pressure(cfg, p_max).unwrap();
    let mut air = 0.0;
    let mut run = |c: &mut BrakeCylinder<f64>, valve, seconds: f64| {
        // in 0.5 ms steps: the count telescopes, so step size must not matter
        let n = (seconds / 5e-4).round() as usize;
        let dt = seconds / n as f64;
        for _ in 0..n {
            air += c
                .update(&CylinderInput {
                    valve,
                    demand_pressure_pa: p_max,
                    duration_s: dt,
                })
                .vented_air_nl;
        }
    };
    run(&mut c, ValveState::Vent, tv); // p_max → p_max/e
    run(&mut c, ValveState::Hold, 0.3);
    run(&mut c, ValveState::Apply, ta); // → p_max + (p_max/e − p_max)/e
    run(&mut c, ValveState::Vent, tv * LN_2); // → one half of that
    run(&mut c, ValveState::Apply, 0.05);
    let p1 = p_max;
    let p2 = p_max / E;
    let p3 = p_max + (p2 - p_max) / E;
    let p4 = p3 / 2.0;
    // p_n = 101 325 Pa (DIN 1343), written out rather than the crate's constant
    let expected = 1000.0 * cfg.volume_m3 * ((p1 - p2) + (p3 - p4)) / 101_325.0;
    assert_eq!(NORMAL_PRESSURE_PA, 101_325.0);
    close(air, expected, 1e-9 * expected);
    // 2.5 L × (2.402 + 1.458) bar / 1.01325 bar
    assert!((expected - 9.524).abs() < 0.001, "{expected}");
    // and the per-step figure is the same formula as the config's
    close(
        cfg.vented_air_nl(p1, p2) + cfg.vented_air_nl(p3, p4),
        expected,
        1e-12,
    );
    assert_eq!(cfg.vented_air_nl(p2, p1), 0.0);
}

#[test]
fn bad_inputs_are_flagged_and_harmless() {
    let cfg = config();
    let mut c = BrakeCylinder::with_pressure(cfg, 200_000.0).unwrap();
    for (valve, demand, dt) in [
        (ValveState::Apply, f64::NAN, 0.01),
        (ValveState::Apply, 380_000.0, f64::NAN),
        (ValveState::Vent, 0.0, -1.0),
        (ValveState::Vent, 0.0, f64::NEG_INFINITY),
    ] {
        let out = c.update(&CylinderInput {
            valve,
            demand_pressure_pa: demand,
            duration_s: dt,
        });
        assert!(out.invalid_input);
        assert_eq!(out.pressure_pa, 200_000.0);
        assert_eq!(out.vented_air_nl, 0.0);
    }
    // out-of-range demands are clamped, not flagged
    let out = c.update(&CylinderInput {
        valve: ValveState::Apply,
        demand_pressure_pa: 1e12,
        duration_s: f64::INFINITY,
    });
    assert!(!out.invalid_input);
    assert_eq!(out.pressure_pa, 380_000.0);
    let out = c.update(&CylinderInput {
        valve: ValveState::Apply,
        demand_pressure_pa: -5.0,
        duration_s: f64::INFINITY,
    });
    assert_eq!(out.pressure_pa, 0.0);
    c.reset();
    assert_eq!(c.pressure_pa(), 200_000.0);
    // the pure function clamps the starting pressure too
    assert_eq!(cfg.pressure_after(-3.0, ValveState::Hold, 0.0, 1.0), 0.0);
    assert_eq!(
        cfg.pressure_after(f64::NAN, ValveState::Hold, 0.0, 1.0),
        0.0
    );
    assert_eq!(
        cfg.pressure_after(1e9, ValveState::Hold, 0.0, 1.0),
        380_000.0
    );
}

#[test]
fn f32_follows_f64() {
    let c64 = BrakeCylinderConfig::<f64>::default();
    let c32 = BrakeCylinderConfig::<f32>::default();
    let mut a = BrakeCylinder::new(c64).unwrap();
    let mut b = BrakeCylinder::new(c32).unwrap();
    let plan = [
        (ValveState::Apply, 0.7),
        (ValveState::Hold, 0.2),
        (ValveState::Vent, 0.15),
        (ValveState::Apply, 0.3),
        (ValveState::Vent, 0.5),
    ];
    let (mut air64, mut air32) = (0.0_f64, 0.0_f32);
    let mut worst = 0.0_f64;
    for (valve, seconds) in plan {
        for _ in 0..(seconds * 1000.0) as usize {
            let x = a.update(&CylinderInput {
                valve,
                demand_pressure_pa: 380_000.0,
                duration_s: 1e-3,
            });
            let y = b.update(&CylinderInput {
                valve,
                demand_pressure_pa: 380_000.0_f32,
                duration_s: 1e-3_f32,
            });
            air64 += x.vented_air_nl;
            air32 += y.vented_air_nl;
            worst = worst.max((x.pressure_pa - f64::from(y.pressure_pa)).abs());
        }
    }
    // f32 carries 24 bits (ulp 0.03 Pa at 3.8 bar): 1850 steps of rounding
    // stay within 2 Pa (measured 0.74 Pa)
    assert!(worst < 2.0, "{worst} Pa");
    assert!(
        (air64 - f64::from(air32)).abs() < 1e-4 * air64,
        "{air64} {air32}"
    );
}

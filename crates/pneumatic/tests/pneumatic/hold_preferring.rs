//! The hold-preferring modulator (model §11.4) in closed loop with the
//! brake cylinder it drives: it holds through a noisy command, releases in
//! model-timed doubling steps, re-applies under its ceiling, keeps the dwell
//! (so the switching rate is at most 1/minimum_dwell_s), never vents while
//! the command is above the applied torque by the band, and its watchdog
//! still fires.

use antislip_pneumatic::{
    BrakeCylinder, CylinderInput, HoldPreferringConfig, ModulatorInput, ModulatorKind,
    ModulatorOutput, PressureSource, Scalar, ValveCause, ValveModulator, ValveModulatorConfig,
    ValveState,
};
use proptest::prelude::*;

/// p_c of the full brake [Pa].
const FULL: f64 = 380_000.0;

fn config<T: Scalar>() -> ValveModulatorConfig<T> {
    ValveModulatorConfig {
        kind: ModulatorKind::HoldPreferring,
        ..Default::default()
    }
}

/// A modulator and its cylinder, the plant stepped exactly over each period
/// with the valve state just chosen.
struct Loop<T> {
    modulator: ValveModulator<T>,
    plant: BrakeCylinder<T>,
    period: T,
    plant_air: T,
}

impl<T: Scalar> Loop<T> {
    fn new(config: ValveModulatorConfig<T>) -> Self {
        Self {
            modulator: ValveModulator::new(config).expect("valid config"),
            plant: BrakeCylinder::new(config.cylinder).expect("valid cylinder"),
            period: config.period_s,
            plant_air: T::zero(),
        }
    }

    fn period(&mut self, command: T, demand: T) -> ModulatorOutput<T> {
        let out = self.modulator.update(&ModulatorInput {
            torque_command_n_m: command,
            demand_pressure_pa: demand,
            cylinder_pressure_pa: self.plant.pressure_pa(),
        });
        let step = self.plant.update(&CylinderInput {
            valve: out.valve,
            demand_pressure_pa: demand,
            duration_s: self.period,
        });
        self.plant_air = self.plant_air + step.vented_air_nl;
        out
    }
}

/// A deterministic uniform noise in [−1, 1] (xorshift), so the test needs no
/// random crate.
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

#[test]
fn a_noisy_command_is_held_without_venting() {
    // T_cmd = 4000 N·m ± 500 N·m of white noise (uniform, σ = 289 N·m),
    // full demand. The filter (τ_f = 0.3 s, h = 1 ms, α = 1 − e^(−h/τ_f))
    // leaves σ·√(α/(2 − α)) ≈ 289·0.041 ≈ 12 N·m of it: far inside the 200 N·m
    // band, so once the fill has reached the level the valve holds and
    // never vents. The band modulator vents on the same command.
    let mut noise = Noise(0x2545_f491_4f6c_dd1d);
    let commands: Vec<f64> = (0..10_000).map(|_| 4000.0 + 500.0 * noise.next()).collect();
    let mut hold = Loop::new(config::<f64>());
    let mut band = Loop::new(ValveModulatorConfig::<f64>::default());
    let mut last = ModulatorOutput::default();
    for &c in &commands {
        last = hold.period(c, FULL);
        let _ = band.period(c, FULL);
    }
    assert_eq!(hold.plant_air, 0.0, "the hold-preferring modulator vented");
    assert!(band.plant_air > 1.0, "band vented {} NL", band.plant_air);
    // it fills towards the filtered command and stops below it, no lower
    // than the band and one dwell's fill (≤ 400 N·m here) under it
    let torque = hold.plant.torque_n_m();
    assert!(
        (4000.0 - 200.0 - 400.0..=4000.0 + 100.0).contains(&torque),
        "{torque}"
    );
    assert_eq!(last.valve, ValveState::Hold);
    // few switchings: one fill, then holds (and corrective fills only)
    assert!(
        last.counters.switchings < 20,
        "{} switchings",
        last.counters.switchings
    );
}

#[test]
fn a_release_is_made_of_model_timed_doubling_steps() {
    // Held at a 12 kN·m command, then the command drops to 2 kN·m (a
    // mild release, not full): vent steps of 300, 600, 1200 … N·m, each
    // ending at its target to within one period's vent (the model's
    // e^(−h/τ_v)), or after the minimum dwell, followed by a 60 ms hold.
    let c = config::<f64>();
    let cyl = c.cylinder;
    let mut l = Loop::new(c);
    for _ in 0..3000 {
        let _ = l.period(12_000.0, FULL);
    }
    let start = l.plant.torque_n_m();
    assert!((start - 12_000.0).abs() < 200.0, "{start}");
    let mut steps = Vec::new(); // (torque at the start, at the end, periods)
    let mut in_vent = 0;
    let mut from = start;
    for _ in 0..2000 {
        let before = l.plant.torque_n_m();
        let out = l.period(2000.0, FULL);
        if out.valve == ValveState::Vent {
            if in_vent == 0 {
                from = before;
            }
            in_vent += 1;
        } else if in_vent > 0 {
            steps.push((from, before, in_vent));
            in_vent = 0;
        }
    }
    assert!(steps.len() >= 3, "{steps:?}");
    let dwell = l.modulator.dwell_periods();
    for (k, &(from, to, n)) in steps.iter().enumerate().take(3) {
        let target = from - 300.0 * f64::from(1u32 << k);
        // the torque after one more period of venting from `to`
        let p = cyl.pressure_for_torque(to);
        let one_more = cyl.torque(p * (-c.period_s / cyl.vent_time_constant_s).exp_libm());
        if n > dwell {
            assert!(
                to >= target - 1e-6 && one_more < target,
                "step {k}: {from} → {to}, {n}"
            );
        } else {
            assert_eq!(n, dwell, "step {k}");
            assert!(to <= target + 1e-6 || n == dwell, "step {k}");
        }
    }
    // it does not release below the command by more than a step's overshoot
    assert!(
        l.plant.torque_n_m() >= 2000.0 - 800.0,
        "{}",
        l.plant.torque_n_m()
    );
}

#[test]
fn the_reapplication_stays_under_its_ceiling_and_reaches_the_demand() {
    // A release from T_s to T_e, then the law asks for the whole demand
    // (T_demand = 17 kN·m): the applied torque never exceeds
    // T_e + f·(T_s − T_e) + r_c·τ_d/ln 2·(2^(τ/τ_d) − 1) by more than one
    // minimum dwell of filling, and reaches the demand once the ceiling
    // has (closed form: τ = τ_d·log2(1 + ln 2·(T_demand − base)/(r_c·τ_d))).
    let c = config::<f64>();
    let hp = c.hold_preferring;
    let cyl = c.cylinder;
    let mut l = Loop::new(c);
    for _ in 0..3000 {
        let _ = l.period(8000.0, FULL);
    }
    let t_s = l.plant.torque_n_m();
    // release: the law asks for 6 kN·m until the torque is below it
    let mut periods = 0;
    while l.plant.torque_n_m() > 6000.0 - 100.0 && periods < 5000 {
        let _ = l.period(6000.0 - 800.0, FULL);
        periods += 1;
    }
    // let the hold run out with the command at the torque (no direction)
    for _ in 0..100 {
        let t = l.plant.torque_n_m();
        let _ = l.period(t, FULL);
    }
    let t_e = l.plant.torque_n_m();
    assert!(t_e < t_s - 500.0, "{t_s} → {t_e}");
    let base = t_e + hp.reapply_fraction * (t_s - t_e);
    let dwell_fill = cyl.max_torque() * (1.0 - (-0.01 / cyl.fill_time_constant_s).exp_libm());
    let ln2 = core::f64::consts::LN_2;
    let ceiling = |tau: f64| {
        base + hp.reapply_rate_n_m_per_s * hp.reapply_doubling_time_s / ln2
            * ((tau / hp.reapply_doubling_time_s * ln2).exp_libm() - 1.0)
    };
    let demand = cyl.max_torque();
    let tau_full = hp.reapply_doubling_time_s
        * (1.0 + ln2 * (demand - base) / (hp.reapply_rate_n_m_per_s * hp.reapply_doubling_time_s))
            .log2();
    let mut reached = None;
    for k in 0..20_000 {
        let _ = l.period(f64::INFINITY, FULL);
        let tau = f64::from(k + 1) * c.period_s;
        let t = l.plant.torque_n_m();
        assert!(
            t <= ceiling(tau) + dwell_fill + c.band_n_m,
            "τ = {tau}: {t} above the ceiling {}",
            ceiling(tau)
        );
        if reached.is_none() && t > demand - 2.0 * c.band_n_m {
            reached = Some(tau);
        }
    }
    let reached = reached.expect("the demand is reached");
    // the fast part is immediate, the creep takes the closed form's time
    // (to within the 3·τ_a the cylinder needs to follow the last stretch)
    assert!(
        reached >= tau_full - 1.0 && reached <= tau_full + 3.0 * cyl.fill_time_constant_s + 0.5,
        "reached at {reached} s, closed form {tau_full} s"
    );
}

#[test]
fn a_stuck_release_command_still_trips_the_watchdog() {
    // A command stuck at 0 from a full cylinder: the doubling steps reach
    // zero torque, then the valve vents continuously, and the watchdog
    // trips after the fail-safe time (7 s) and locks out (apply).
    for source in [PressureSource::Transducer, PressureSource::Model] {
        let c = ValveModulatorConfig {
            pressure_source: source,
            ..config::<f64>()
        };
        let mut l = Loop::new(c);
        for _ in 0..3000 {
            let _ = l.period(f64::INFINITY, FULL);
        }
        let mut tripped_at = None;
        for k in 0..10_000 {
            let out = l.period(0.0, FULL);
            if out.watchdog_tripped {
                tripped_at = Some(f64::from(k) * c.period_s);
                assert_eq!(out.valve, ValveState::Apply);
                assert_eq!(out.cause, ValveCause::Watchdog);
                break;
            }
        }
        let t = tripped_at.expect("the watchdog trips");
        // 7 s of continuous venting after the filter has followed the
        // command down (τ_f = 0.3 s: T_f falls from 17 kN·m below the
        // applied torque in about τ_f·ln(17/0.2) ≈ 1.3 s) and the doubling
        // steps have emptied the cylinder (< 1 s)
        assert!((7.0..9.5).contains(&t), "{source}: tripped at {t} s");
        let out = l.period(0.0, FULL);
        assert!(out.lockout);
        assert_eq!(out.valve, ValveState::Apply);
    }
}

/// A closed loop on random commands: the invariants of model §11.4.
fn check<T: Scalar>(
    config: ValveModulatorConfig<T>,
    commands: &[(T, u16)],
    demand: T,
) -> Result<(), TestCaseError> {
    let mut l = Loop::new(config);
    let dwell = l.modulator.dwell_periods();
    let b = config.band_n_m;
    let mut periods: u32 = 0;
    let mut in_state = dwell;
    let mut previous = ValveState::Apply;
    for &(command, repeat) in commands {
        for _ in 0..repeat {
            let applied = l.plant.torque_n_m();
            let out = l.period(command, demand);
            periods += 1;
            // never vents while the command is above the applied torque by
            // the band (but a vent lasts its dwell)
            if out.valve == ValveState::Vent && out.cause != ValveCause::Dwell {
                prop_assert!(
                    command <= applied + b,
                    "vented with T_cmd {command:?} > T_b {applied:?} + b"
                );
            }
            if out.switched && out.cause != ValveCause::Watchdog {
                prop_assert!(in_state >= dwell, "switched after {in_state} < {dwell}");
            }
            in_state = if out.switched { 1 } else { in_state + 1 };
            prop_assert_eq!(out.switched, out.valve != previous);
            previous = out.valve;
            // the switching bound: at most one change per dwell (+ the first)
            prop_assert!(out.counters.switchings <= periods / dwell + 1);
            prop_assert!(out.applied_torque_n_m.is_finite());
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn invariants_hold_for_random_commands_f64(
        commands in prop::collection::vec((-2_000.0..20_000.0_f64, 1_u16..400), 1..40),
        demand in 0.0..400_000.0_f64,
        dwell in prop_oneof![Just(0.001), Just(0.01), Just(0.02)],
        step in 50.0..2_000.0_f64,
        hold in 0.0..0.2_f64,
        fraction in 0.0..=1.0_f64,
        filter in 0.0..0.1_f64,
    ) {
        let config = ValveModulatorConfig {
            minimum_dwell_s: dwell,
            hold_preferring: HoldPreferringConfig {
                release_step_n_m: step,
                release_hold_s: hold,
                reapply_fraction: fraction,
                command_filter_time_constant_s: filter,
                ..Default::default()
            },
            ..config::<f64>()
        };
        check(config, &commands, demand)?;
    }

    #[test]
    fn invariants_hold_for_random_commands_f32(
        commands in prop::collection::vec((-2_000.0..20_000.0_f32, 1_u16..400), 1..40),
        demand in 0.0..400_000.0_f32,
    ) {
        check(config::<f32>(), &commands, demand)?;
    }
}

#[test]
fn hold_preferring_parameters_are_validated() {
    let bad = [
        HoldPreferringConfig {
            release_step_n_m: 0.0,
            ..Default::default()
        },
        HoldPreferringConfig {
            reapply_fraction: 1.5,
            ..Default::default()
        },
        HoldPreferringConfig {
            reapply_rate_n_m_per_s: -1.0,
            ..Default::default()
        },
        HoldPreferringConfig {
            release_hold_s: f64::NAN,
            ..Default::default()
        },
    ];
    let names = [
        "hold_preferring.release_step_n_m",
        "hold_preferring.reapply_fraction",
        "hold_preferring.reapply_rate_n_m_per_s",
        "hold_preferring.release_hold_s",
    ];
    for (hp, name) in bad.into_iter().zip(names) {
        let c = ValveModulatorConfig {
            hold_preferring: hp,
            ..config::<f64>()
        };
        let e = ValveModulator::new(c).expect_err(name);
        assert!(e.to_string().contains(name), "{e}");
    }
    assert_eq!(ModulatorKind::HoldPreferring.to_string(), "hold-preferring");
}

/// Held at `level`, then the law asks for `release` for `seconds` (longer
/// than the release's steps, so the filtered command is still on its way
/// down when the steps end), then for the whole demand. Returns T_s (the
/// torque held before the release), T_e (when the law asks for more) and
/// the torque 0.5 s later [N·m].
fn slow_release<T: Scalar>(level: f64, release: f64, seconds: f64) -> (T, T, T) {
    let c = config::<T>();
    let mut l = Loop::new(c);
    let full = T::from(FULL).expect("representable");
    let periods = |s: f64| (s / 1e-3).round() as u32;
    for _ in 0..periods(3.0) {
        let _ = l.period(T::from(level).expect("representable"), full);
    }
    let t_s = l.plant.torque_n_m();
    for _ in 0..periods(seconds) {
        let _ = l.period(T::from(release).expect("representable"), full);
    }
    let t_e = l.plant.torque_n_m();
    for _ in 0..periods(0.5) {
        let _ = l.period(T::infinity(), full);
    }
    (t_s, t_e, l.plant.torque_n_m())
}

fn a_slow_release_keeps_its_start<T: Scalar>() {
    // A release whose command stays low for longer than its vent steps
    // take (0.8–1 s: the filter, τ_f = 0.3 s, is still above the applied
    // torque when the steps have ended) is one release: when the law asks
    // for more again the fast re-application goes to
    // T_e + f·(T_s − T_e), T_s the torque the release began at (model
    // §11.4), to within the band and one dwell of filling, plus the creep's
    // r_c·τ_d/ln 2·(2^(0.5/τ_d) − 1) ≈ 26 N·m over the 0.5 s. (Before the
    // fix the release ended on the filter's lag, and the vent that followed
    // started a second release whose T_s was the first one's end: the
    // re-application stopped short by f times the first release's depth.)
    let c = config::<f64>();
    let hp = c.hold_preferring;
    let cyl = c.cylinder;
    let dwell_fill = cyl.max_torque() * (1.0 - (-0.01 / cyl.fill_time_constant_s).exp_libm());
    let creep = hp.reapply_rate_n_m_per_s * hp.reapply_doubling_time_s / core::f64::consts::LN_2
        * ((0.5 / hp.reapply_doubling_time_s * core::f64::consts::LN_2).exp_libm() - 1.0);
    for (level, release, seconds) in [
        (4000.0, 0.0, 0.8),
        (4000.0, 1000.0, 0.8),
        (8000.0, 2000.0, 1.0),
        (6000.0, 3000.0, 1.0),
    ] {
        let (t_s, t_e, after) = slow_release::<T>(level, release, seconds);
        let (t_s, t_e, after) = (
            t_s.to_f64().expect("finite"),
            t_e.to_f64().expect("finite"),
            after.to_f64().expect("finite"),
        );
        assert!(t_e < t_s - 1000.0, "{level}: {t_s} → {t_e}");
        let base = t_e + hp.reapply_fraction * (t_s - t_e);
        assert!(
            after >= base - c.band_n_m - dwell_fill
                && after <= base + creep + c.band_n_m + dwell_fill,
            "{level}/{release}: T_s {t_s}, T_e {t_e}: {after} after 0.5 s, base {base}"
        );
    }
}

#[test]
fn a_slow_release_keeps_its_start_f64() {
    a_slow_release_keeps_its_start::<f64>();
}

#[test]
fn a_slow_release_keeps_its_start_f32() {
    a_slow_release_keeps_its_start::<f32>();
}

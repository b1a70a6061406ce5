//! Invariants for any input, finite or not: every output finite and in its
//! range, faults apply at once, no unforced state shorter than the dwell,
//! no vent longer than the fail-safe time.

use antislip_pneumatic::{
    BrakeCylinder, BrakeCylinderConfig, CylinderInput, ModulatorInput, PressureSource, Scalar,
    ValveCause, ValveModulator, ValveModulatorConfig, ValveState,
};
use proptest::prelude::*;

fn value_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1e3..2e4_f64,
        4 => -1e4..4e5_f64,
        1 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => Just(f64::MAX),
        1 => Just(-f64::MAX),
    ]
}

fn value_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -1e3..2e4_f32,
        4 => -1e4..4e5_f32,
        1 => any::<f32>(),
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(f32::MAX),
    ]
}

fn valve() -> impl Strategy<Value = ValveState> {
    prop::sample::select(ValveState::ALL.to_vec())
}

fn source() -> impl Strategy<Value = PressureSource> {
    prop::sample::select(vec![PressureSource::Transducer, PressureSource::Model])
}

macro_rules! input_strategy {
    ($v:expr) => {
        ($v, $v, $v).prop_map(|(a, b, c)| ModulatorInput {
            torque_command_n_m: a,
            demand_pressure_pa: b,
            cylinder_pressure_pa: c,
        })
    };
}

/// Runs `inputs` (each repeated `repeat` times, so states can last) and
/// checks every invariant.
fn check<T: Scalar>(
    config: ValveModulatorConfig<T>,
    inputs: &[ModulatorInput<T>],
    repeat: usize,
) -> Result<(), TestCaseError> {
    let mut m = ValveModulator::new(config).expect("valid config");
    let cyl = config.cylinder;
    let dwell = m.dwell_periods();
    let failsafe = m.failsafe_periods();
    let mut previous = ValveState::Apply;
    let mut in_state = dwell; // free to switch at the start, as documented
    let mut air = T::zero();
    let mut switchings = 0;
    let mut trips = 0;
    for input in inputs.iter().flat_map(|i| core::iter::repeat_n(i, repeat)) {
        let out = m.update(input);
        let finite = [
            out.cylinder_pressure_pa,
            out.applied_torque_n_m,
            out.demand_pressure_pa,
            out.counters.vented_air_nl,
        ];
        prop_assert!(finite.iter().all(|x| x.is_finite()), "{out:?}");
        prop_assert!(out.applied_torque_n_m >= T::zero());
        prop_assert!(
            out.demand_pressure_pa >= T::zero() && out.demand_pressure_pa <= cyl.max_pressure_pa
        );
        prop_assert!(out.counters.vented_air_nl >= air, "vented air fell");
        air = out.counters.vented_air_nl;
        prop_assert!(out.counters.switchings >= switchings);
        switchings = out.counters.switchings;
        prop_assert!(out.counters.watchdog_trips >= trips);
        trips = out.counters.watchdog_trips;

        prop_assert_eq!(out.switched, out.valve != previous);
        let bad_command =
            input.torque_command_n_m.is_nan() || input.torque_command_n_m == T::neg_infinity();
        if bad_command {
            prop_assert!(out.fault.is_some());
        }
        if out.fault.is_some() {
            prop_assert_eq!(out.valve, ValveState::Apply);
            prop_assert_eq!(out.cause, ValveCause::Fault);
        }
        if out.lockout || out.watchdog_tripped {
            prop_assert_eq!(out.valve, ValveState::Apply);
        }
        prop_assert_eq!(out.vent_periods > 0, out.valve == ValveState::Vent);
        if let Some(n) = failsafe {
            prop_assert!(out.vent_periods <= n);
        }
        // an unforced change of state only after the dwell
        let forced = matches!(
            out.cause,
            ValveCause::Fault | ValveCause::Watchdog | ValveCause::Lockout
        );
        if out.switched && !forced {
            prop_assert!(in_state >= dwell, "left a state after {in_state} < {dwell}");
        }
        in_state = if out.switched {
            1
        } else {
            in_state.saturating_add(1)
        };
        previous = out.valve;
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn modulator_outputs_are_valid_f64(
        source in source(),
        band in 0.0..2_000.0_f64,
        dwell in prop_oneof![Just(0.0), Just(0.003), Just(0.01)],
        failsafe in prop_oneof![Just(0.01), Just(0.05), Just(7.0), Just(f64::INFINITY)],
        repeat in 1_usize..8,
        inputs in prop::collection::vec(input_strategy!(value_f64()), 1..60),
    ) {
        let config = ValveModulatorConfig {
            band_n_m: band,
            minimum_dwell_s: dwell,
            failsafe_time_s: failsafe,
            pressure_source: source,
            ..Default::default()
        };
        check(config, &inputs, repeat)?;
    }

    #[test]
    fn modulator_outputs_are_valid_f32(
        source in source(),
        band in 0.0..2_000.0_f32,
        failsafe in prop_oneof![Just(0.01_f32), Just(7.0), Just(f32::INFINITY)],
        repeat in 1_usize..8,
        inputs in prop::collection::vec(input_strategy!(value_f32()), 1..60),
    ) {
        let config = ValveModulatorConfig {
            band_n_m: band,
            failsafe_time_s: failsafe,
            pressure_source: source,
            ..Default::default()
        };
        check(config, &inputs, repeat)?;
    }

    #[test]
    fn cylinder_stays_in_range_f64(
        p0 in 0.0..380_000.0_f64,
        steps in prop::collection::vec((valve(), value_f64(), value_f64()), 1..80),
    ) {
        let cfg = BrakeCylinderConfig::<f64>::default();
        let mut c = BrakeCylinder::with_pressure(cfg, p0).expect("in range");
        for (valve, demand, dt) in steps {
            let before = c.pressure_pa();
            let out = c.update(&CylinderInput { valve, demand_pressure_pa: demand, duration_s: dt });
            prop_assert!(out.pressure_pa >= 0.0 && out.pressure_pa <= cfg.max_pressure_pa);
            prop_assert!(out.torque_n_m >= 0.0 && out.torque_n_m <= cfg.max_torque());
            prop_assert!(out.vented_air_nl.is_finite() && out.vented_air_nl >= 0.0);
            let bad = demand.is_nan() || dt.is_nan() || dt < 0.0;
            prop_assert_eq!(out.invalid_input, bad);
            match valve {
                ValveState::Hold => prop_assert_eq!(out.pressure_pa, before),
                // venting never raises the pressure
                ValveState::Vent => prop_assert!(out.pressure_pa <= before),
                // applying moves towards the (clamped) demand, never past it
                ValveState::Apply if !bad => {
                    let pc = demand.clamp(0.0, cfg.max_pressure_pa);
                    let (lo, hi) = if pc < before { (pc, before) } else { (before, pc) };
                    prop_assert!(out.pressure_pa >= lo && out.pressure_pa <= hi);
                }
                ValveState::Apply => prop_assert_eq!(out.pressure_pa, before),
            }
            if valve != ValveState::Vent {
                prop_assert_eq!(out.vented_air_nl, 0.0);
            }
        }
    }

    #[test]
    fn cylinder_stays_in_range_f32(
        steps in prop::collection::vec((valve(), value_f32(), value_f32()), 1..80),
    ) {
        let cfg = BrakeCylinderConfig::<f32>::default();
        let mut c = BrakeCylinder::new(cfg).expect("valid");
        for (valve, demand, dt) in steps {
            let out = c.update(&CylinderInput { valve, demand_pressure_pa: demand, duration_s: dt });
            prop_assert!(out.pressure_pa >= 0.0 && out.pressure_pa <= cfg.max_pressure_pa);
            prop_assert!(out.torque_n_m.is_finite() && out.vented_air_nl.is_finite());
        }
    }

    /// Exactness: any split of a duration gives the one-step pressure to
    /// rounding.
    #[test]
    fn any_split_of_a_step_gives_the_same_pressure(
        valve in valve(),
        p0 in 0.0..380_000.0_f64,
        demand in 0.0..380_000.0_f64,
        pieces in prop::collection::vec(1e-5..0.05_f64, 1..200),
    ) {
        let cfg = BrakeCylinderConfig::<f64>::default();
        let mut c = BrakeCylinder::with_pressure(cfg, p0).expect("in range");
        let mut total = 0.0;
        for dt in &pieces {
            let _ = c.update(&CylinderInput { valve, demand_pressure_pa: demand, duration_s: *dt });
            total += dt;
        }
        let one = cfg.pressure_after(p0, valve, demand, total);
        // ≈ 2 ulp of 3.8 bar per piece
        let tol = 1.2e-10 * pieces.len() as f64;
        prop_assert!((c.pressure_pa() - one).abs() <= tol, "{} vs {one}", c.pressure_pa());
    }
}

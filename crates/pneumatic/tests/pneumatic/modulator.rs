//! The valve modulator in closed loop with the brake cylinder it drives.

use antislip_pneumatic::{
    BrakeCylinder, BrakeCylinderConfig, CylinderInput, ModulatorFault, ModulatorInput,
    ModulatorOutput, PressureSource, Scalar, ValveCause, ValveModulator, ValveModulatorConfig,
    ValveState, shared_valve_command,
};

/// A modulator and the cylinder (plant) it drives, the plant stepped exactly
/// over each period with the valve state just chosen.
struct Loop<T> {
    modulator: ValveModulator<T>,
    plant: BrakeCylinder<T>,
    period: T,
    /// Air vented by the plant [NL].
    plant_air: T,
}

impl<T: Scalar> Loop<T> {
    fn new(config: ValveModulatorConfig<T>, initial_pressure: T) -> Self {
        Self {
            modulator: ValveModulator::new(config).expect("valid modulator config"),
            plant: BrakeCylinder::with_pressure(config.cylinder, initial_pressure)
                .expect("valid cylinder"),
            period: config.period_s,
            plant_air: T::zero(),
        }
    }

    /// One period: the modulator reads the plant, the plant follows the valve.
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

fn config(source: PressureSource) -> ValveModulatorConfig<f64> {
    ValveModulatorConfig {
        pressure_source: source,
        ..Default::default()
    }
}

const FULL: f64 = 380_000.0;
const SOURCES: [PressureSource; 2] = [PressureSource::Transducer, PressureSource::Model];

#[test]
fn a_constant_command_is_held_within_the_band() {
    for source in SOURCES {
        let c = config(source);
        let b = c.band_n_m;
        // from a vented cylinder (fills, then holds) and from a full one
        // (the model starts vented, so only the transducer starts full)
        let starts: &[f64] = match source {
            PressureSource::Transducer => &[0.0, FULL],
            PressureSource::Model => &[0.0],
        };
        for &p0 in starts {
            for command in [2_000.0, 5_000.0, 8_000.0, 12_500.0, 16_000.0] {
                let mut l = Loop::new(c, p0);
                let mut settled_switchings = None;
                for k in 0..5000 {
                    let out = l.period(command, FULL);
                    if k == 1500 {
                        settled_switchings = Some(out.counters.switchings);
                    }
                    if k >= 1500 {
                        let t = l.plant.torque_n_m();
                        assert!(
                            (t - command).abs() <= b,
                            "{source} from {p0} Pa, {command} N·m: {t} N·m at period {k}"
                        );
                        assert_eq!(out.valve, ValveState::Hold);
                        assert_eq!(out.cause, ValveCause::Band);
                    }
                }
                let out = l.period(command, FULL);
                // none after settling; before, the fewest that reach the band
                // (from vented: apply → hold; from full: apply → vent →
                // hold), or one more when the vent's 10-period dwell
                // overshoots the band (from full to 16 kN·m: 10 periods of
                // venting take ≈ 1.8 kN·m off) and apply brings it back
                let n = out.counters.switchings;
                assert_eq!(settled_switchings, Some(n));
                let fewest = if p0 == 0.0 { 1 } else { 2 };
                assert!(
                    n == fewest || (p0 > 0.0 && n == 3),
                    "{source} {p0} {command}: {n}"
                );
                assert_eq!(out.counters.watchdog_trips, 0);
            }
        }
    }
}

/// A command that varies every few periods, from a seeded generator.
fn wandering_command(k: usize, state: &mut u64) -> f64 {
    if k.is_multiple_of(7) {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
    }
    let u = (*state >> 11) as f64 / (1u64 << 53) as f64;
    3_000.0 + 10_000.0 * u
}

/// Lengths of the runs of equal valve states (the first and last runs left
/// out: they are cut by the window).
fn run_lengths(valves: &[ValveState]) -> Vec<usize> {
    let mut runs = Vec::new();
    let mut length = 1;
    for w in valves.windows(2) {
        if w[1] == w[0] {
            length += 1;
        } else {
            runs.push(length);
            length = 1;
        }
    }
    runs.into_iter().skip(1).collect()
}

#[test]
fn no_state_is_shorter_than_the_minimum_dwell() {
    for source in SOURCES {
        let mut lengths = Vec::new();
        for dwell in [0.0, 0.01] {
            let c = ValveModulatorConfig {
                minimum_dwell_s: dwell,
                ..config(source)
            };
            let mut l = Loop::new(c, 0.0);
            let mut seed = 42;
            let mut valves = Vec::new();
            let mut dwell_causes = 0;
            for k in 0..20_000 {
                let out = l.period(wandering_command(k, &mut seed), FULL);
                valves.push(out.valve);
                dwell_causes += usize::from(out.cause == ValveCause::Dwell);
                assert_eq!(out.fault, None);
                assert_eq!(out.counters.watchdog_trips, 0);
            }
            let runs = run_lengths(&valves);
            let dwell_periods = l.modulator.dwell_periods() as usize;
            let shortest = runs.iter().copied().min().unwrap();
            assert!(runs.len() > 100, "{source}: only {} runs", runs.len());
            assert!(shortest >= dwell_periods, "{source}: a run of {shortest}");
            if dwell > 0.0 {
                // the dwell binds: some states last exactly the dwell, kept
                // there by it
                assert_eq!(dwell_periods, 10);
                assert_eq!(shortest, dwell_periods, "{source}");
                assert!(dwell_causes > 0, "{source}");
            } else {
                assert_eq!(dwell_causes, 0);
            }
            lengths.push(shortest);
        }
        // without a dwell some states are shorter than 10 periods
        assert!(lengths[0] < 10, "{source}: {lengths:?}");
    }
}

/// Under a stuck-release command the valve vents exactly `n` periods, then
/// the watchdog forces apply.
fn check_watchdog<T: Scalar>(config: ValveModulatorConfig<T>, expected_periods: u32) {
    let c = |x: f64| T::from(x).expect("representable");
    let full = config.cylinder.max_pressure_pa;
    let mut l = Loop::new(config, full);
    let n = l.modulator.failsafe_periods().expect("a watchdog");
    assert_eq!(n, expected_periods);
    for k in 0..n {
        let out = l.period(c(0.0), full);
        assert_eq!(out.valve, ValveState::Vent, "period {k}");
        assert!(
            !out.watchdog_tripped && !out.lockout,
            "tripped early at {k}"
        );
        assert_eq!(out.vent_periods, k + 1);
    }
    let out = l.period(c(0.0), full);
    assert_eq!(out.valve, ValveState::Apply);
    assert_eq!(out.cause, ValveCause::Watchdog);
    assert!(out.watchdog_tripped && out.lockout && out.switched);
    assert_eq!(out.counters.watchdog_trips, 1);
    assert_eq!(out.vent_periods, 0);
    // locked out: apply while the command still asks for release, the brake
    // comes back (the cylinder fills towards the demand)
    for _ in 0..3000 {
        let out = l.period(c(0.0), full);
        assert_eq!(
            (out.valve, out.cause),
            (ValveState::Apply, ValveCause::Lockout)
        );
        assert!(!out.watchdog_tripped);
    }
    assert!(l.plant.torque_n_m() > c(0.99) * config.cylinder.max_torque());
    assert_eq!(
        l.modulator
            .update(&ModulatorInput {
                torque_command_n_m: c(0.0),
                demand_pressure_pa: full,
                cylinder_pressure_pa: l.plant.pressure_pa(),
            })
            .counters
            .watchdog_trips,
        1
    );
    // releasing the demand re-arms it; the next stuck release trips again
    // after another n periods
    let out = l.period(c(0.0), c(0.0));
    assert!(!out.lockout);
    assert_eq!(out.cause, ValveCause::PassThrough);
    for k in 0..n {
        let out = l.period(c(0.0), full);
        assert_eq!(out.valve, ValveState::Vent, "second run, period {k}");
    }
    let out = l.period(c(0.0), full);
    assert!(out.watchdog_tripped);
    assert_eq!(out.counters.watchdog_trips, 2);
}

#[test]
fn the_watchdog_trips_after_exactly_the_failsafe_time() {
    for source in SOURCES {
        check_watchdog(config(source), 7000);
        check_watchdog(
            ValveModulatorConfig::<f32> {
                pressure_source: source,
                ..Default::default()
            },
            7000,
        );
        // 7 s at 16 ms is 437.5 periods: never longer than 7 s, so 437
        check_watchdog(
            ValveModulatorConfig {
                period_s: 0.016,
                minimum_dwell_s: 0.016,
                ..config(source)
            },
            437,
        );
        check_watchdog(
            ValveModulatorConfig {
                failsafe_time_s: 0.5,
                ..config(source)
            },
            500,
        );
    }
}

#[test]
fn an_interrupted_vent_restarts_the_count() {
    let mut l = Loop::new(config(PressureSource::Transducer), FULL);
    for _ in 0..6990 {
        assert_eq!(l.period(0.0, FULL).valve, ValveState::Vent);
    }
    // the unit asks for torque again for a moment: the vent ends
    let mut out = l.period(5_000.0, FULL);
    assert_ne!(out.valve, ValveState::Vent);
    for _ in 0..20 {
        out = l.period(5_000.0, FULL);
    }
    assert_eq!(out.vent_periods, 0);
    // a new stuck release may vent another 7000 periods
    for k in 0..7000 {
        let out = l.period(0.0, FULL);
        assert_eq!(out.valve, ValveState::Vent, "{k}");
    }
    assert!(l.period(0.0, FULL).watchdog_tripped);
}

#[test]
fn no_demand_never_vents_and_never_trips() {
    for source in SOURCES {
        let mut l = Loop::new(config(source), 0.0);
        for _ in 0..10_000 {
            let out = l.period(0.0, 0.0);
            assert_eq!(
                (out.valve, out.cause),
                (ValveState::Apply, ValveCause::PassThrough)
            );
        }
        // a command at the demand passes it through, too
        for _ in 0..2_000 {
            let out = l.period(17_000.0, FULL);
            assert_eq!(
                (out.valve, out.cause),
                (ValveState::Apply, ValveCause::PassThrough)
            );
        }
        let out = l.period(f64::INFINITY, FULL);
        assert_eq!(out.valve, ValveState::Apply);
        assert_eq!(out.fault, None);
        assert_eq!(out.counters.switchings, 0);
        assert_eq!(out.counters.vented_air_nl, 0.0);
        assert!(l.plant.torque_n_m() > 16_900.0);
    }
}

#[test]
fn faults_apply_at_once_and_are_flagged() {
    let mut l = Loop::new(config(PressureSource::Transducer), FULL);
    // start a vent, so the dwell would keep it
    assert_eq!(l.period(0.0, FULL).valve, ValveState::Vent);
    let out = l.period(f64::NAN, FULL);
    assert_eq!(
        (out.valve, out.cause),
        (ValveState::Apply, ValveCause::Fault)
    );
    assert_eq!(out.fault, Some(ModulatorFault::TorqueCommand));
    assert_eq!(out.counters.fault_periods, 1);
    let out = l.period(f64::NEG_INFINITY, FULL);
    assert_eq!(out.fault, Some(ModulatorFault::TorqueCommand));
    let out = l.period(5_000.0, f64::NAN);
    assert_eq!(out.fault, Some(ModulatorFault::DemandPressure));
    assert_eq!(out.demand_pressure_pa, FULL); // the last usable demand
    let out = l.modulator.update(&ModulatorInput {
        torque_command_n_m: 5_000.0,
        demand_pressure_pa: FULL,
        cylinder_pressure_pa: f64::INFINITY,
    });
    assert_eq!(out.fault, Some(ModulatorFault::CylinderPressure));
    assert_eq!(out.valve, ValveState::Apply);
    assert!(out.cylinder_pressure_pa.is_finite());
    assert_eq!(out.counters.fault_periods, 4);
    // the model ignores the reading: no fault
    let mut m = ValveModulator::new(config(PressureSource::Model)).unwrap();
    let out = m.update(&ModulatorInput {
        torque_command_n_m: 5_000.0,
        demand_pressure_pa: FULL,
        cylinder_pressure_pa: f64::NAN,
    });
    assert_eq!(out.fault, None);
}

#[test]
fn vented_air_counted_by_the_modulator_equals_the_plants() {
    for source in SOURCES {
        let mut l = Loop::new(config(source), 0.0);
        let mut seed = 7;
        let mut out = l.period(0.0, FULL);
        for k in 0..10_000 {
            let command = if k < 1000 {
                16_000.0
            } else {
                wandering_command(k, &mut seed)
            };
            out = l.period(command, FULL);
        }
        // the last period is counted at the next update: close it with hold
        let last = l.modulator.update(&ModulatorInput {
            torque_command_n_m: 1e9,
            demand_pressure_pa: FULL,
            cylinder_pressure_pa: l.plant.pressure_pa(),
        });
        assert!(out.counters.vented_air_nl > 1.0, "{source}");
        let (a, b) = (last.counters.vented_air_nl, l.plant_air);
        assert!((a - b).abs() < 1e-9 * b, "{source}: {a} vs {b}");
    }
}

#[test]
fn a_known_vent_sequence_vents_the_closed_form() {
    // stuck release from full for 0.2 s, then the unit holds 1 kN·m... the
    // cylinder vents from p_max to where the torque is below the command
    // plus the band, then holds: V·(p_max − p_hold)/p_n.
    let c = config(PressureSource::Model);
    let cyl = c.cylinder;
    let mut l = Loop::new(c, 0.0);
    for _ in 0..3000 {
        let _ = l.period(17_000.0, FULL); // fill (pass-through)
    }
    let p1 = l.plant.pressure_pa();
    assert!(p1 > 0.999 * FULL);
    let mut out = l.period(5_000.0, FULL);
    for _ in 0..500 {
        out = l.period(5_000.0, FULL);
    }
    assert_eq!(out.valve, ValveState::Hold);
    let p2 = l.plant.pressure_pa();
    let expected = 1000.0 * cyl.volume_m3 * (p1 - p2) / antislip_pneumatic::NORMAL_PRESSURE_PA;
    assert!((l.plant_air - expected).abs() < 1e-9 * expected);
    assert!((out.counters.vented_air_nl - expected).abs() < 1e-9 * expected);
    // held within the band above the command
    assert!(cyl.torque(p2) <= 5_000.0 + c.band_n_m && cyl.torque(p2) >= 5_000.0 - c.band_n_m);
}

#[test]
fn a_bogie_valve_follows_the_axle_that_must_release() {
    let c = config(PressureSource::Transducer);
    let cyl = BrakeCylinderConfig {
        volume_m3: 2.0 * c.cylinder.volume_m3,
        ..c.cylinder
    };
    let c = ValveModulatorConfig { cylinder: cyl, ..c };
    let mut l = Loop::new(c, 0.0);
    for _ in 0..3000 {
        let command = shared_valve_command(&[11_000.0, 6_000.0]);
        let _ = l.period(command, FULL);
    }
    // both axles get the shared pressure's torque: the sliding axle's 6 kN·m
    assert!((l.plant.torque_n_m() - 6_000.0).abs() <= c.band_n_m);
}

#[test]
fn f32_and_f64_make_the_same_valve_decisions() {
    let c64 = config(PressureSource::Transducer);
    let c32 = ValveModulatorConfig::<f32>::default();
    let mut a = Loop::new(c64, 0.0);
    let mut b = Loop::new(c32, 0.0);
    let mut same = 0;
    let total = 6000;
    for k in 0..total {
        // piecewise-constant commands away from the band's edges
        let command = [8_000.0, 3_000.0, 0.0, 12_000.0, 17_000.0, 6_000.0][k / 1000];
        let x = a.period(command, FULL);
        let y = b.period(command as f32, FULL as f32);
        same += usize::from(x.valve == y.valve);
        assert!((x.applied_torque_n_m - f64::from(y.applied_torque_n_m)).abs() < 60.0);
    }
    assert_eq!(same, total);
}

#[test]
fn reset_forgets_everything() {
    let mut l = Loop::new(config(PressureSource::Model), 0.0);
    let fresh: Vec<_> = {
        let mut m = ValveModulator::new(config(PressureSource::Model)).unwrap();
        (0..50)
            .map(|k| {
                m.update(&ModulatorInput {
                    torque_command_n_m: if k < 30 { 9_000.0 } else { 0.0 },
                    demand_pressure_pa: FULL,
                    cylinder_pressure_pa: 0.0,
                })
            })
            .collect()
    };
    for _ in 0..8000 {
        let _ = l.period(0.0, FULL); // vent, trip, lock out
    }
    l.modulator.reset();
    for (k, expected) in fresh.iter().enumerate() {
        let out = l.modulator.update(&ModulatorInput {
            torque_command_n_m: if k < 30 { 9_000.0 } else { 0.0 },
            demand_pressure_pa: FULL,
            cylinder_pressure_pa: 0.0,
        });
        assert_eq!(&out, expected, "period {k}");
    }
}

#[test]
fn the_model_pressure_is_the_cylinders_after_every_period() {
    // With the model source and a plant of the same cylinder, the model
    // follows the plant (one exact step each): what the brake control
    // reports as its applied torque between updates.
    let mut l = Loop::new(config(PressureSource::Model), 0.0);
    let mut seed = 3;
    let mut max_gap: f64 = 0.0;
    for k in 0..5000 {
        let command = if k < 800 {
            12_000.0
        } else {
            wandering_command(k, &mut seed)
        };
        let _ = l.period(command, FULL);
        max_gap = max_gap.max((l.modulator.model_pressure_pa() - l.plant.pressure_pa()).abs());
    }
    assert!(max_gap == 0.0, "{max_gap} Pa");
    assert!(l.plant.pressure_pa() > 0.0);
    // with the transducer the model is not stepped
    let mut t = Loop::new(config(PressureSource::Transducer), 0.0);
    let _ = t.period(12_000.0, FULL);
    let _ = t.period(12_000.0, FULL);
    assert_eq!(t.modulator.model_pressure_pa(), 0.0);
    assert!(t.plant.pressure_pa() > 0.0);
}

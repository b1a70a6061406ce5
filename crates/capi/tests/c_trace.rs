//! The C example `examples/c/car_trace.c`, linked with this crate's host
//! staticlib, drives the car unit through a sensor trace recorded from a
//! real simulation, and its outputs equal the Rust `CarUnit`'s bit for bit.
//!
//! The trace: `scenarios/metro-4-tacho-dropout-kalman.toml` (four axles,
//! Kalman reference speed with an accelerometer, axle 2's tacho reading 0
//! from 15 s), its first 20 s (5 s coasting, 15 s braking at 1.2 m/s²
//! demand on a μ* = 0.06 rail), with the wheel-side adhesion measurement
//! instead of the file's ideal one: the ideal side asks the simulator's
//! oracle for its samples, which a car unit outside the simulator has not;
//! with the wheel side the unit runs on its inputs alone, so replaying the
//! recorded inputs must reproduce the simulation's own units exactly (the
//! first test checks that the trace is complete so).
//!
//! The C program is compiled here with the system C compiler (`$CC`, else
//! `cc`; C99, `-Wall -Wextra -pedantic -Werror`) against the committed
//! header and the staticlib cargo built for this test.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use antislip_car::{BrakeDemand, CarInput, CarOutput, CarUnit, MAX_AXLES};
use antislip_sim::{
    Demand, Recorder, Scenario, SensorSample, SpeedSample, TrackSample, UnitPeriod, VehicleSample,
};

const SCENARIO: &str = "metro-4-tacho-dropout-kalman.toml";
const DURATION_S: f64 = 20.0;

#[path = "support/compile_c.rs"]
mod compile_c;

use compile_c::repository_root as root;

/// The scenario's text with the wheel-side measurement and 20 s.
fn scenario_text() -> String {
    let text = std::fs::read_to_string(root().join("scenarios").join(SCENARIO))
        .expect("the shipped scenario reads");
    assert!(text.contains("side = \"ideal\"") && text.contains("duration_s = 90.0"));
    text.replace("side = \"ideal\"", "side = \"wheel\"")
        .replace("duration_s = 90.0", &format!("duration_s = {DURATION_S:?}"))
}

/// Every period's samples, as the simulator reports them.
#[derive(Default)]
struct Trace {
    units: Vec<(f64, usize, UnitPeriod)>,
    sensors: Vec<(f64, usize, SensorSample)>,
    speed: Vec<(f64, SpeedSample)>,
    vehicle: Vec<(f64, VehicleSample)>,
    track: Vec<(f64, TrackSample)>,
}

impl Recorder for Trace {
    fn unit(&mut self, t: f64, axle: usize, period: &UnitPeriod) {
        self.units.push((t, axle, *period));
    }
    fn sensors(&mut self, t: f64, axle: usize, sample: &SensorSample) {
        self.sensors.push((t, axle, *sample));
    }
    fn speed(&mut self, t: f64, sample: &SpeedSample) {
        self.speed.push((t, *sample));
    }
    fn vehicle(&mut self, t: f64, sample: &VehicleSample) {
        self.vehicle.push((t, *sample));
    }
    fn track(&mut self, t: f64, sample: &TrackSample) {
        self.track.push((t, *sample));
    }
}

/// One period's car input as the simulator gave it, and what its units
/// were given and gave.
struct Period {
    input: CarInput<f64>,
    units: Vec<UnitPeriod>,
}

/// Runs the simulation and rebuilds each period's `CarInput` from what it
/// reports: the tachos (the sensors stream), the accelerometer (fitted and
/// reading in this scenario), the curve resistance, the demand at t, each
/// unit's applied torque (`None`: ideal actuation) and the ideal speed
/// source the simulator also passes.
fn record(scenario: &Scenario) -> Vec<Period> {
    let mut trace = Trace::default();
    let _ = antislip_sim::run(scenario, &mut trace);
    let n = scenario.car().axle_count;
    let periods = trace.track.len();
    assert!(periods > 10_000, "{periods} periods");
    assert_eq!(trace.units.len(), periods * n);
    assert_eq!(trace.sensors.len(), periods * n);
    assert_eq!(trace.speed.len(), periods);
    assert_eq!(trace.vehicle.len(), periods);
    let settings = scenario.settings();
    assert!(settings.sensors.accelerometer && !settings.sensors.ground_speed);
    let start = settings.demand.start_s();
    (0..periods)
        .map(|k| {
            let t = trace.track[k].0;
            let mut input = CarInput::<f64> {
                time_s: t,
                acceleration_m_s2: Some(trace.speed[k].1.accelerometer_m_s2),
                ground_speed_m_s: None,
                gradient: None,
                vehicle_speed_m_s: Some(trace.vehicle[k].1.speed_m_s),
                demand: if t < start {
                    BrakeDemand::Released
                } else {
                    match scenario.demand() {
                        Demand::Maximum => BrakeDemand::Maximum,
                        Demand::Torque(x) => BrakeDemand::AxleTorque(x),
                        Demand::Force(x) => BrakeDemand::Force(x),
                        Demand::Deceleration(x) => BrakeDemand::Deceleration(x),
                    }
                },
                curve_resistance_n: trace.track[k].1.curve_resistance_n,
                ..CarInput::default()
            };
            let mut units = Vec::with_capacity(n);
            for i in 0..n {
                let (ts, axle, sensor) = trace.sensors[k * n + i];
                let (tu, axle_u, unit) = trace.units[k * n + i];
                assert_eq!((ts, axle, tu, axle_u), (t, i, t, i));
                input.wheel_speeds_rad_s[i] = sensor.wheel_speed_rad_s;
                input.applied_torques_n_m[i] = unit.input.applied_torque_n_m;
                units.push(unit);
            }
            Period { input, units }
        })
        .collect()
}

fn hex(x: f64) -> String {
    format!("{:016x}", x.to_bits())
}

fn parse_hex(token: &str) -> f64 {
    f64::from_bits(u64::from_str_radix(token, 16).expect("hex bits"))
}

/// The trace file the C program reads (its format: examples/c/car_trace.c).
fn trace_file(periods: &[Period]) -> String {
    let mut s = String::from("# antislip car trace v1: recorded by crates/capi/tests/c_trace.rs\n");
    for p in periods {
        let i = &p.input;
        let (kind, value) = match i.demand {
            BrakeDemand::Released => (0, f64::NAN),
            BrakeDemand::Maximum => (1, f64::NAN),
            BrakeDemand::AxleTorque(x) => (2, x),
            BrakeDemand::Force(x) => (3, x),
            BrakeDemand::Deceleration(x) => (4, x),
            _ => unreachable!("the trace has only these demands"),
        };
        let opt = |o: Option<f64>| (o.is_some() as u8, o.unwrap_or(f64::NAN));
        let (has_acc, acc) = opt(i.acceleration_m_s2);
        let (has_gs, gs) = opt(i.ground_speed_m_s);
        let (has_grad, grad) = opt(i.gradient);
        let (has_vs, vs) = opt(i.vehicle_speed_m_s);
        let mut mask = 0u8;
        let mut fields = vec![hex(i.time_s)];
        fields.extend(i.wheel_speeds_rad_s.iter().map(|&w| hex(w)));
        for (k, t) in i.applied_torques_n_m.iter().enumerate() {
            mask |= (t.is_some() as u8) << k;
            fields.push(hex(t.unwrap_or(f64::NAN)));
        }
        fields.extend([acc, gs, grad, vs, value, i.curve_resistance_n].map(hex));
        fields.extend([kind, mask, has_acc, has_gs, has_grad, has_vs].map(|x| x.to_string()));
        writeln!(s, "{}", fields.join(" ")).expect("writes");
    }
    s
}

/// The trace file read back into `CarInput`s (independently of the C
/// structs' conversion), so the Rust side runs on exactly the file's bits.
fn parse_trace(text: &str) -> Vec<CarInput<f64>> {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .map(|line| {
            let t: Vec<&str> = line.split_whitespace().collect();
            assert_eq!(t.len(), 1 + 2 * MAX_AXLES + 6 + 6);
            let f = |k: usize| parse_hex(t[k]);
            let d = |k: usize| t[k].parse::<u8>().expect("decimal");
            let base = 1 + 2 * MAX_AXLES;
            let flag = |k: usize, v: f64| (d(k) != 0).then_some(v);
            let value = f(base + 4);
            let mask = d(base + 7);
            CarInput {
                time_s: f(0),
                wheel_speeds_rad_s: core::array::from_fn(|i| f(1 + i)),
                applied_torques_n_m: core::array::from_fn(|i| {
                    (mask & (1 << i) != 0).then(|| f(1 + MAX_AXLES + i))
                }),
                acceleration_m_s2: flag(base + 8, f(base)),
                ground_speed_m_s: flag(base + 9, f(base + 1)),
                gradient: flag(base + 10, f(base + 2)),
                vehicle_speed_m_s: flag(base + 11, f(base + 3)),
                demand: match d(base + 6) {
                    0 => BrakeDemand::Released,
                    1 => BrakeDemand::Maximum,
                    2 => BrakeDemand::AxleTorque(value),
                    3 => BrakeDemand::Force(value),
                    4 => BrakeDemand::Deceleration(value),
                    k => panic!("demand kind {k}"),
                },
                curve_resistance_n: f(base + 5),
            }
        })
        .collect()
}

/// The line the C program writes for one period, from the Rust output.
fn expected_line(out: &CarOutput<f64>, n: usize) -> String {
    let mut s = String::new();
    let mut bits = |x: f64| write!(s, " {}", hex(x)).expect("writes");
    for i in 0..n {
        bits(out.torque_commands_n_m[i]);
    }
    for i in 0..n {
        bits(out.demand_torques_n_m[i]);
    }
    for i in 0..n {
        bits(out.units[i].torque_n_m);
    }
    let speed = out.reference_speed.as_ref();
    bits(out.speed_m_s);
    bits(out.speed_bound_m_s.unwrap_or(f64::NAN));
    bits(speed.map_or(f64::NAN, |s| s.variance_m2_s2));
    bits(speed.map_or(f64::NAN, |s| s.bias_m_s2));
    for i in 0..n {
        bits(out.radius_ratios[i]);
    }
    for i in 0..n {
        write!(s, " {}", out.follows[i].unwrap_or(255)).expect("writes");
    }
    let h = &out.health;
    write!(
        s,
        " {} {} {} {} {} {} {} {} {} {} {}",
        h.speed,
        h.tacho_faults,
        h.frozen_tachos,
        h.released,
        h.fallback,
        h.failsafe,
        h.cut_out,
        h.calibrating,
        speed.map_or(0, |s| s.axles_used),
        speed.map_or(0, |s| u8::from(s.ground_speed_used)),
        u8::from(speed.is_some()),
    )
    .expect("writes");
    for u in &out.units[..n] {
        for x in [
            u.torque_n_m,
            u.slip_velocity_m_s,
            u.target_m_s,
            u.reference_m_s,
            u.adhesion_force_n,
            u.optimum_m_s,
            u.peak.mu,
            u.controller.sliding_variable,
        ] {
            write!(s, " {}", hex(x)).expect("writes");
        }
        let estimation = match u.estimation {
            antislip_wsp::EstimationStep::Skipped => 0,
            antislip_wsp::EstimationStep::NoSample => 1,
            antislip_wsp::EstimationStep::Updated { .. } => 2,
        };
        let limit = match u.controller.limit {
            antislip_wsp::ActiveLimit::None => 0,
            antislip_wsp::ActiveLimit::Demand => 1,
            antislip_wsp::ActiveLimit::Upper => 2,
            antislip_wsp::ActiveLimit::Lower => 3,
        };
        write!(
            s,
            " {estimation} {limit} {} {} {}",
            u8::from(u.health.fallback),
            u8::from(u.health.failsafe),
            u8::from(u.health.cut_out)
        )
        .expect("writes");
    }
    s
}

/// The C program, compiled here against the staticlib cargo built for
/// this test (`compile_c`).
fn c_program(dir: &Path) -> PathBuf {
    compile_c::compile_example("car_trace", dir)
}

#[test]
fn c_example_equals_the_rust_car_unit_bit_for_bit() {
    let text = scenario_text();
    let scenario = Scenario::from_toml(&text, SCENARIO).expect("the scenario validates");
    let periods = record(&scenario);
    let n = scenario.car().axle_count;
    assert_eq!(n, 4);

    // The trace is complete: replaying it through a fresh Rust car unit
    // gives every unit exactly what the simulation's gave it, and the same
    // outputs.
    let file = trace_file(&periods);
    let inputs = parse_trace(&file);
    assert_eq!(inputs.len(), periods.len());
    let mut car = CarUnit::new(*scenario.car()).expect("the car builds");
    let mut expected = Vec::with_capacity(inputs.len());
    let mut follows_seen = false;
    let mut estimated = [0usize; 4];
    let mut reduced = 0usize;
    for (k, (input, period)) in inputs.iter().zip(&periods).enumerate() {
        let out = car.update(input);
        for i in 0..n {
            assert_eq!(
                out.unit_inputs[i], period.units[i].input,
                "period {k}, axle {i}: input"
            );
            assert_eq!(
                out.units[i], period.units[i].output,
                "period {k}, axle {i}: output"
            );
        }
        follows_seen |= out.follows[1].is_some();
        for (i, count) in estimated.iter_mut().enumerate().take(n) {
            *count += usize::from(out.units[i].estimation.sample().is_some());
            reduced += usize::from(
                out.torque_commands_n_m[i] < 0.9 * out.demand_torques_n_m[i]
                    && out.health.cut_out == 0,
            );
        }
        expected.push(expected_line(&out, n));
    }
    assert!(
        follows_seen,
        "axle 2's dropped tacho is found and it follows"
    );
    // Not a trivial trace: every unit's estimator ran on samples, and
    // anti-slip control cut the demand by more than 10 % in many periods.
    assert!(
        estimated.iter().all(|&k| k > 100),
        "samples per axle: {estimated:?}"
    );
    assert!(
        reduced > 1000,
        "{reduced} axle-periods with the command cut"
    );

    // The C program over the same file.
    let dir = std::env::temp_dir().join(format!("antislip-capi-trace-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (scenario_path, trace_path) = (dir.join("scenario.toml"), dir.join("trace.txt"));
    std::fs::write(&scenario_path, &text).expect("writes");
    std::fs::write(&trace_path, &file).expect("writes");
    let bin = c_program(&dir);
    let run = Command::new(&bin)
        .arg(&scenario_path)
        .arg(&trace_path)
        .output()
        .expect("the C program runs");
    assert!(
        run.status.success(),
        "car_trace failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stdout = String::from_utf8(run.stdout).expect("ASCII");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), expected.len(), "one output line per period");
    for (k, (c, rust)) in lines.iter().zip(&expected).enumerate() {
        assert_eq!(*c, rust.as_str(), "period {k} (t = {} s)", inputs[k].time_s);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

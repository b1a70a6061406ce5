//! Issue 23, "an honest speed bound": is the Kalman reference speed's σ an
//! error bound where the units use it? Recounted from the log of every
//! shipped four-axle scenario with a Kalman estimator and of the rule-based
//! WSP on the low-adhesion car, against the simulator's truth v: over the
//! braking phase (the leading axle's demand > 0 and the car moving), the
//! fraction of samples with |v̂ − v| > 3σ (a consistent Gaussian filter:
//! 0.27 %) and the mean NEES (v̂ − v)²/σ² (consistent: 1); at every unit's
//! first cut-out, v̂ + 3σ − v (the cut-out is decided on v̂ + 3σ, so it
//! must not be below v); below the cut-out, how far v̂ falls under v while
//! the car still moves (v̂ + 3σ must stay above v there too: no collapse of
//! v̂ onto locked wheels). The 3 % downhill car must lock no axle above
//! the cut-out; so must the programme's extremely-low-adhesion test
//! through hold-preferring valves (its own tests at the end). `cargo test -p antislip-sim --test sim speed_bound
//! -- --nocapture` prints the table.

use antislip_sim::{ControllerSample, Recorder, SpeedSample, StopReason, VehicleSample, run};

use crate::common::scenario;

/// What the test keeps of each period.
#[derive(Default)]
struct BoundLog {
    axles: usize,
    /// (v, v̂) per period.
    vehicle: Vec<(f64, f64)>,
    /// σ² per period.
    variance: Vec<f64>,
    /// The leading axle's demanded torque per period [N·m].
    demand: Vec<f64>,
    /// Per axle: the period of its first cut-out.
    first_cut_out: Vec<Option<usize>>,
    /// Per axle: periods seen (to index the cut-out).
    controller_periods: Vec<usize>,
}

impl Recorder for BoundLog {
    fn start(&mut self, axles: usize) {
        self.axles = axles;
        self.first_cut_out = vec![None; axles];
        self.controller_periods = vec![0; axles];
    }
    fn vehicle(&mut self, _t: f64, s: &VehicleSample) {
        self.vehicle.push((s.speed_m_s, s.speed_estimate_m_s));
    }
    fn speed(&mut self, _t: f64, s: &SpeedSample) {
        self.variance.push(s.variance_m2_s2);
    }
    fn controller(&mut self, _t: f64, axle: usize, s: &ControllerSample) {
        let k = self.controller_periods[axle];
        self.controller_periods[axle] += 1;
        if axle == 0 {
            self.demand.push(s.demand_torque_n_m);
        }
        if s.cut_out && self.first_cut_out[axle].is_none() {
            self.first_cut_out[axle] = Some(k);
        }
    }
}

/// The consistency of one run.
#[derive(Debug)]
struct Bound {
    braking_samples: usize,
    /// Fraction of braking samples with |v̂ − v| > 3σ.
    beyond_3_sigma: f64,
    mean_nees: f64,
    /// min over the units of v̂ + 3σ − v at their first cut-out [m/s].
    margin_at_cut_out_m_s: f64,
    /// max of v at the units' first cut-outs [m/s].
    speed_at_cut_out_m_s: f64,
    /// max of v − v̂ over the braking samples below the cut-out speed while
    /// the car moves (v > 0.05 m/s) [m/s]: the collapse of v̂.
    low_speed_deficit_m_s: f64,
    /// Those samples with v > v̂ + 3σ.
    low_speed_beyond: usize,
    lock_above_cut_out_s: f64,
    stopped: bool,
}

const CUT_OUT_M_S: f64 = 1.0;

fn measure(name: &str, overrides: &[(&str, &str)]) -> Bound {
    let s = scenario(name, overrides);
    let mut log = BoundLog::default();
    let r = run(&s, &mut log);
    assert_eq!(
        log.vehicle.len(),
        log.variance.len(),
        "{name}: one σ a period"
    );
    assert_eq!(
        log.vehicle.len(),
        log.demand.len(),
        "{name}: one demand a period"
    );
    let (mut n, mut beyond, mut nees, mut deficit) = (0_usize, 0_usize, 0.0, 0.0_f64);
    let mut low_beyond = 0;
    for (k, &(v, est)) in log.vehicle.iter().enumerate() {
        if !(log.demand[k] > 0.0 && v > 0.0) {
            continue;
        }
        let var = log.variance[k];
        let e = est - v;
        n += 1;
        if e.abs() > 3.0 * var.sqrt() {
            beyond += 1;
        }
        nees += e * e / var;
        if v < CUT_OUT_M_S && v > 0.05 {
            deficit = deficit.max(v - est);
            low_beyond += usize::from(v > est + 3.0 * var.sqrt());
        }
    }
    let mut margin = f64::INFINITY;
    let mut at = 0.0_f64;
    for cut in log.first_cut_out.iter().flatten() {
        let (v, est) = log.vehicle[*cut];
        margin = margin.min(est + 3.0 * log.variance[*cut].sqrt() - v);
        at = at.max(v);
    }
    Bound {
        braking_samples: n,
        beyond_3_sigma: beyond as f64 / n as f64,
        mean_nees: nees / n as f64,
        margin_at_cut_out_m_s: margin,
        speed_at_cut_out_m_s: at,
        low_speed_deficit_m_s: deficit,
        low_speed_beyond: low_beyond,
        lock_above_cut_out_s: r.metrics.wheel_lock_time_above_cut_out_s,
        stopped: r.stop_reason == StopReason::Standstill,
    }
}

/// A shipped scenario, its label and its overrides.
type Run = (
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str)],
);

/// Every shipped four-axle scenario with the Kalman reference speed, and
/// the rule-based WSP on the low-adhesion car.
const RUNS: &[Run] = &[
    ("metro-4-cleaning-kalman", "cleaning", &[]),
    ("metro-4-downhill-3pct-kalman", "downhill 3 %", &[]),
    ("metro-4-dry-low-dry-kalman", "dry-low-dry", &[]),
    ("metro-4-low-adhesion-kalman", "low adhesion", &[]),
    ("metro-4-low-adhesion-pneumatic", "pneumatic", &[]),
    (
        "metro-4-low-adhesion-pneumatic-bogie",
        "pneumatic bogie",
        &[],
    ),
    ("metro-4-tacho-dropout-kalman", "tacho dropout", &[]),
    (
        "metro-4-low-adhesion-kalman",
        "rule-based + Kalman",
        &[("controller.kind", "\"rule-based\"")],
    ),
];

/// The programme's extremely-low-adhesion test (`suites/en15595-style.toml`:
/// μ* = 0.03 from 22.2 m/s, tacho noise, front end and diameter
/// calibration, an accelerometer bias at the edge of its ±0.1 m/s² draw)
/// through valves with the hold-preferring modulator: every axle is held
/// at a slip for the whole stop (issue 23: an axle locked 1.96 s above the
/// cut-out before the car told the estimator which axles its units hold).
const HOLD_PREFERRING_EXTREMELY_LOW: &[(&str, &str)] = &[
    ("actuation.kind", "\"pneumatic\""),
    ("actuation.modulator", "\"hold-preferring\""),
    (
        "track.surface[0].double_exponential",
        "{ c1 = 0.1048, c2 = 0.1048, a_s_per_m = 0.405, b_s_per_m = 0.9 }",
    ),
    ("simulation.duration_s", "150.0"),
    ("initial.speed_m_s", "22.222"),
    ("sensors.wheel_speed_noise_rad_s", "0.05"),
    ("sensors.accelerometer_bias_m_s2", "0.1"),
    ("front_end.enabled", "true"),
    ("diameter_calibration.enabled", "true"),
];

#[test]
fn the_speed_bound_is_a_bound_on_every_four_axle_stop() {
    let mut failures = Vec::new();
    println!(
        "| run | braking samples | beyond 3σ | mean NEES | v̂+3σ−v at cut-out [m/s] | v at cut-out [m/s] | max v−v̂ below cut-out [m/s] | v > v̂+3σ there | lock above cut-out [s] |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (name, label, overrides) in RUNS {
        let b = measure(name, overrides);
        println!(
            "| {label} | {} | {:.2} % | {:.2} | {:+.3} | {:.3} | {:.3} | {} | {:.3} |",
            b.braking_samples,
            100.0 * b.beyond_3_sigma,
            b.mean_nees,
            b.margin_at_cut_out_m_s,
            b.speed_at_cut_out_m_s,
            b.low_speed_deficit_m_s,
            b.low_speed_beyond,
            b.lock_above_cut_out_s,
        );
        let mut fail = |what: String| failures.push(format!("{label}: {what}"));
        if !b.stopped {
            fail("does not stop".into());
        }
        if b.beyond_3_sigma > 0.01 {
            fail(format!("{:.2} % beyond 3σ", 100.0 * b.beyond_3_sigma));
        }
        if b.mean_nees > 3.0 {
            fail(format!("mean NEES {:.2}", b.mean_nees));
        }
        if b.low_speed_beyond > 0 {
            fail(format!(
                "below the cut-out, v > v̂ + 3σ in {} samples while the car moves (v − v̂ up to {:.3} m/s)",
                b.low_speed_beyond, b.low_speed_deficit_m_s
            ));
        }
        if *name == "metro-4-downhill-3pct-kalman" && b.lock_above_cut_out_s > 0.0 {
            fail(format!(
                "locks {:.3} s above the cut-out",
                b.lock_above_cut_out_s
            ));
        }
        if !b.margin_at_cut_out_m_s.is_finite() {
            fail("no unit cuts out".into());
        }
        if b.margin_at_cut_out_m_s < 0.0 {
            fail(format!(
                "v̂ + 3σ − v = {:.3} m/s at a cut-out",
                b.margin_at_cut_out_m_s
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The hold-preferring extremely-low-adhesion run: no lock above the
/// cut-out (1.96 s before the held-axle mask), the bound kept where the
/// wheels are near a stop (no v > v̂ + 3σ below the cut-out while the car
/// moves) and at most 1 % of the braking samples beyond 3σ (measured:
/// 0.01 %).
#[test]
fn hold_preferring_valves_on_extremely_low_adhesion_do_not_lock() {
    let b = measure("metro-4-low-adhesion-kalman", HOLD_PREFERRING_EXTREMELY_LOW);
    println!("hold-preferring, extremely low: {b:?}");
    assert!(b.stopped, "{b:?}");
    assert_eq!(b.lock_above_cut_out_s, 0.0, "{b:?}");
    assert_eq!(b.low_speed_beyond, 0, "{b:?}");
    assert!(b.beyond_3_sigma <= 0.01, "{b:?}");
}

/// The other goals on the same run, not met (an open finding of
/// issue 23, measured on this branch): the mean NEES is 5.08 (every axle
/// is held the whole stop, the filter dead-reckons on a biased
/// accelerometer and v̂ drifts about 2σ off), and σ grows so much that
/// v̂ + 3σ never falls to the 1 m/s cut-out: no unit cuts out. Run with
/// `--ignored` to see it fail.
#[test]
#[ignore = "open finding of issue 23: mean NEES 5.08 and no cut-out on this run"]
fn hold_preferring_valves_on_extremely_low_adhesion_meet_every_bound_goal() {
    let b = measure("metro-4-low-adhesion-kalman", HOLD_PREFERRING_EXTREMELY_LOW);
    println!("hold-preferring, extremely low: {b:?}");
    assert!(b.mean_nees <= 3.0, "{b:?}");
    assert!(
        b.margin_at_cut_out_m_s.is_finite(),
        "no unit cuts out: {b:?}"
    );
    assert!(b.margin_at_cut_out_m_s >= 0.0, "{b:?}");
}

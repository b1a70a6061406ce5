//! Issue 14's edges of the car (model §7.1, §9): the ideal car stop on a
//! rail that changes under the axles, the cleaning effect in the metrics and
//! the ideal stop, and standstill on a gradient. Each test failed before
//! its fix.

use antislip_adhesion::{AdhesionCurve, DoubleExponential, SlidingFloor};
use antislip_sim::{
    MemoryRecorder, NullRecorder, Scenario, StopReason, ideal_stopping_distance, run,
};

use crate::common::scenario;

fn from_text(text: &str) -> Scenario {
    Scenario::from_toml(text, "<test>").unwrap_or_else(|e| panic!("{e}"))
}

/// The low-adhesion rail of the metro-4 scenarios: peak μ* = 0.06 at
/// 1.61 m/s, sliding floor 0.4.
const LOW: &str = "double_exponential = { c1 = 0.2096, c2 = 0.2096, a_s_per_m = 0.405, b_s_per_m = 0.9 }\nsliding_floor = 0.4";

fn low_peak() -> f64 {
    let c = DoubleExponential::new(0.2096_f64, 0.2096, 0.405, 0.9).expect("valid");
    SlidingFloor::new(c, 0.4).expect("valid").peak().mu
}

/// The metro car at 80 km/h, coasting 5 s and then asked for 1.2 m/s², on
/// a dry rail with a low-adhesion stretch from 200 m to 300 m (by position:
/// it reaches the four axles one after another), without running
/// resistance.
fn dry_low_dry() -> String {
    format!(
        r#"
[simulation]
duration_s = 90.0
[initial]
speed_m_s = 22.222
[vehicle]
preset = "metro-4"
[resistance]
constant_n = 0.0
linear_n_per_m_s = 0.0
quadratic_n_per_m2_s2 = 0.0
[demand]
kind = "deceleration"
deceleration_m_s2 = 1.2
start_s = 5.0
[[track.surface]]
start_m = 0.0
preset = "dry"
[[track.surface]]
start_m = 200.0
{LOW}
[[track.surface]]
start_m = 300.0
preset = "dry"
"#
    )
}

/// The ideal car stop by its closed form: v² falls by 2·d·Δx over each
/// stretch of constant deceleration d, the stretches bounded by the
/// positions where an axle enters or leaves the low-adhesion rail. On each,
/// an axle on the dry rail gives its demand (the dry peak, 0.29, exceeds
/// 1.2 m/s²): its share of M·a plus, while the car decelerates at d < a,
/// the part J·(a − d)/r² of its wheel-inertia torque J·a/r that its wheel
/// no longer needs; an axle on the low rail gives μ*·N_i(d), its load with
/// the transfer M·d·h/L_p shared by its bogie. M·d = Σ F_i(d) is linear in
/// d.
#[test]
fn the_ideal_car_brakes_at_the_demand_where_the_rail_gives_more() {
    let s = from_text(&dry_low_dry());
    let v = s.vehicle();
    let p = &v.params;
    let (m, g, a) = (p.mass_kg, p.gravity_m_s2, 1.2);
    let r = p.wheel_radius_m;
    let mu = low_peak();
    let offsets: Vec<f64> = p.axles.iter().map(|x| x.offset_m).collect();
    let front = [1.0, 1.0, -1.0, -1.0];
    let j = p.axles[0].inertia_kg_m2;
    let deceleration = |x: f64| {
        let (mut lhs, mut rhs) = (m, 0.0);
        for (i, d_i) in offsets.iter().enumerate() {
            let on_low = (200.0..300.0).contains(&(x - d_i));
            if on_low {
                // μ*·(M·g/4 ± M·d·h/(2·L_p))
                rhs += mu * m * g / 4.0;
                lhs -= mu * front[i] * m * p.cog_height_m / (2.0 * p.bogie_pivot_distance_m);
            } else {
                // M·a/4 + J·(a − d)/r²
                rhs += m * a / 4.0 + j * a / (r * r);
                lhs += j / (r * r);
            }
        }
        rhs / lhs
    };
    let (v0, stop) = (22.222, 0.1);
    let mut x = v0 * 5.0; // coasting, no resistance
    let mut v2 = v0 * v0;
    let mut breaks: Vec<f64> = offsets
        .iter()
        .flat_map(|d| [200.0 + d, 300.0 + d])
        .collect();
    breaks.sort_by(f64::total_cmp);
    breaks.push(f64::INFINITY);
    let mut exact = None;
    for b in breaks {
        let d = deceleration(0.5 * (x + b.min(x + 1e3)));
        let to_stop = (v2 - stop * stop) / (2.0 * d);
        if x + to_stop <= b {
            exact = Some(x + to_stop);
            break;
        }
        v2 -= 2.0 * d * (b - x);
        x = b;
    }
    let exact = exact.expect("the closed form stops");
    // The low stretch is reached: the stop is longer than on a dry rail.
    let all_dry = v0 * 5.0 + (v0 * v0 - stop * stop) / (2.0 * a);
    assert!(exact > all_dry + 5.0, "{exact} vs {all_dry}");
    let ideal = ideal_stopping_distance(&s).expect("the ideal car stops");
    // Before the fix: 197.3 m, every axle at the dry peak (2.8 m/s²) before
    // the low stretch was reached.
    assert!(
        (ideal - exact).abs() < 0.02,
        "ideal {ideal} m, closed form {exact} m"
    );
}

/// The ideal car's wheels turn with it: while it coasts down a 3 % grade
/// they spin up, and their inertia J_i/r_i² adds to the car's, so it
/// accelerates at −g·sin θ·M/(M + Σ J_i/r_i²), as the real car does; then
/// every axle brakes at the wet rail's peak, d = g·(μ*·cos θ + sin θ)
/// (Σ N_i = M·g·cos θ). Before the fix the ideal car coasted without its
/// wheels (8 % lighter than the car) and braked from a higher speed: the
/// real car stopped 2 % shorter than the ideal one after 30 s of coasting.
#[test]
fn the_ideal_car_s_wheels_spin_up_while_it_coasts_downhill() {
    let s = from_text(
        r#"
[simulation]
duration_s = 200.0
[initial]
speed_m_s = 20.0
position_m = 100.0
[vehicle]
preset = "metro-4"
[resistance]
constant_n = 0.0
linear_n_per_m_s = 0.0
quadratic_n_per_m2_s2 = 0.0
[demand]
kind = "deceleration"
deceleration_m_s2 = 1.2
start_s = 30.0
[[track.surface]]
start_s = 0.0
preset = "wet-moving"
sliding_floor = 0.4
[[track.gradient]]
start_m = 0.0
grade = -0.03
"#,
    );
    let p = &s.vehicle().params;
    let (m, g) = (p.mass_kg, p.gravity_m_s2);
    let (sin, cos) = (
        -0.03 / (1.0_f64 + 0.0009).sqrt(),
        1.0 / (1.0_f64 + 0.0009).sqrt(),
    );
    let turning: f64 = p
        .axles
        .iter()
        .map(|a| a.inertia_kg_m2 / (p.wheel_radius_m * p.wheel_radius_m))
        .sum();
    let coast = -g * sin * m / (m + turning);
    let (v0, t0, stop) = (20.0, 30.0, 0.1);
    let v1 = v0 + coast * t0;
    let x1 = v0 * t0 + 0.5 * coast * t0 * t0;
    let mu = antislip_adhesion::Preset::WetMoving
        .curve::<f64>()
        .peak()
        .mu;
    let d = g * (mu * cos + sin);
    let exact = x1 + (v1 * v1 - stop * stop) / (2.0 * d);
    let ideal = ideal_stopping_distance(&s).expect("stops");
    assert!(
        (ideal - exact).abs() < 0.01,
        "ideal {ideal} m, closed form {exact} m"
    );
}

/// On a rail that gives less than the demand everywhere, the ideal is the
/// adhesion limit: the demand changes nothing (the shipped low-adhesion
/// scenario).
#[test]
fn where_the_rail_gives_less_the_ideal_car_is_at_the_adhesion_limit() {
    let base = scenario(
        "metro-4-low-adhesion-kalman",
        &[("initial.speed_m_s", "6.0")],
    );
    let strong = scenario(
        "metro-4-low-adhesion-kalman",
        &[
            ("initial.speed_m_s", "6.0"),
            ("demand.deceleration_m_s2", "3.0"),
        ],
    );
    let (a, b) = (
        ideal_stopping_distance(&base).expect("stops"),
        ideal_stopping_distance(&strong).expect("stops"),
    );
    assert_eq!(a, b);
}

/// The cleaning effect on (g_max = 0.5): the metrics' μ* is the peak of the
/// rail the wheel sees (cleaned), so no axle uses more than all of it; an
/// axle's own work does not clean its rail, so the leading axle's gain
/// stays 1; and the ideal car, whose own axles clean the rail for the ones
/// behind them, stops shorter than without cleaning.
#[test]
fn with_cleaning_the_utilisation_stays_below_one_and_the_ideal_stop_shortens() {
    let overrides = [
        ("initial.speed_m_s", "12.0"),
        ("estimator.searcher.kind", "\"closed-form\""),
        ("speed_estimator.kind", "\"ideal\""),
    ];
    let plain = scenario("metro-4-low-adhesion-kalman", &overrides);
    let mut with = overrides.to_vec();
    with.push(("cleaning.gain_max", "0.5"));
    let cleaned = scenario("metro-4-low-adhesion-kalman", &with);
    let mut log = MemoryRecorder::default();
    let r = run(&cleaned, &mut log);
    assert_eq!(r.stop_reason, StopReason::Standstill);
    let m = &r.metrics;
    // Before the fix: 1.31 (μ* of the uncleaned rail).
    for (i, axle) in m.axles.iter().enumerate() {
        assert!(
            axle.adhesion_utilisation <= 1.0 + 1e-9,
            "axle {}: {}",
            i + 1,
            axle.adhesion_utilisation
        );
    }
    // No axle ahead of the leading one: its rail is never cleaned (before
    // the fix it read back its own work and reached the full gain 1.5).
    assert!(
        log.axles[0]
            .plant
            .iter()
            .all(|(_, p)| p.cleaning_gain == 1.0)
    );
    // The rail was cleaned where the rear axles ran: their μ* rose.
    let rear = &log.axles[3].plant;
    let raised = rear
        .iter()
        .filter(|(_, p)| p.cleaning_gain > 1.05 && p.true_peak_mu > 1.04 * low_peak())
        .count();
    assert!(raised > rear.len() / 2, "{raised} of {}", rear.len());
    let (ideal_plain, ideal_cleaned) = (
        ideal_stopping_distance(&plain).expect("stops"),
        ideal_stopping_distance(&cleaned).expect("stops"),
    );
    assert!(
        ideal_cleaned < 0.97 * ideal_plain,
        "{ideal_cleaned} m with cleaning, {ideal_plain} m without"
    );
    assert_eq!(m.ideal_stopping_distance_m, Some(ideal_cleaned));
    let extension = m.stopping_distance_extension.expect("stopped");
    assert!(extension > 0.0, "{extension}");
}

/// A 3 % downhill on a wet rail: below the 1 m/s cut-out the brake locks
/// the wheels; the locked contact keeps the rail's peak (the standstill
/// rule), which exceeds the gradient's pull, so the car stops. Before the
/// fix μ(v_s = v) → 0 as v → 0 and the car crept at 0.19 m/s to the time
/// limit.
#[test]
fn a_car_braked_on_a_downhill_stops() {
    let s = scenario(
        "metro-4-low-adhesion-kalman",
        &[
            ("initial.speed_m_s", "4.0"),
            ("estimator.searcher.kind", "\"closed-form\""),
            ("speed_estimator.kind", "\"ideal\""),
            ("track.surface", r#"[{ start_s = 0.0, preset = "wet" }]"#),
            ("track.gradient", "[{ start_m = 0.0, grade = -0.03 }]"),
            ("simulation.duration_s", "40.0"),
        ],
    );
    let r = run(&s, &mut NullRecorder);
    assert_eq!(
        r.stop_reason,
        StopReason::Standstill,
        "final speed {} m/s",
        r.metrics.final_speed_m_s
    );
    assert!(r.metrics.stopping_distance_extension.expect("stops") < 0.25);
}

/// A tacho that holds its last value (axle 2, from 7 s, on the
/// low-adhesion car from 12 m/s): the unit sees no slip, applies its demand
/// and the wheel locks before the estimator's frozen rule flags the tacho;
/// following axle 1's command afterwards does not turn it again. The
/// recovery release frees the axle until its wheel has spun up, then it
/// follows axle 1. Before the release: axle 2 locked 14.7 s above the
/// cut-out and the stop 8.0 % longer than the ideal (1.9 % without the
/// fault); with it 0.29 s and 5.7 % (the release itself costs a quarter of
/// the car's brake for 3.6 s).
#[test]
fn an_axle_whose_tacho_froze_is_released_until_its_wheel_turns_again() {
    let s = scenario(
        "metro-4-low-adhesion-kalman",
        &[
            ("initial.speed_m_s", "12.0"),
            ("estimator.searcher.kind", "\"closed-form\""),
            (
                "faults",
                r#"[{ kind = "tacho-dropout", axle = 2, start_s = 7.0, mode = "hold" }]"#,
            ),
        ],
    );
    let mut log = MemoryRecorder::default();
    let r = run(&s, &mut log);
    assert_eq!(r.stop_reason, StopReason::Standstill);
    let m = &r.metrics;
    let axle2 = m.axles[1].wheel_lock_time_above_cut_out_s;
    assert!(axle2 < 2.0, "axle 2 locked {axle2} s above the cut-out");
    let extension = m.stopping_distance_extension.expect("stopped");
    assert!(extension < 0.07, "{extension}");
    // The tacho was flagged with the wheel locked (slip = v), the axle
    // released (0 torque), and its wheel turned again (slip under 2 m/s,
    // after 1.8 s) before the brake came back (3.6 s: the release counts on
    // the sliding floor alone); then it follows axle 1.
    let plant = &log.axles[1].plant;
    let sensors = &log.axles[1].sensors;
    let flagged = sensors
        .iter()
        .position(|(_, s)| s.tacho_failed)
        .expect("the frozen tacho is flagged");
    let at_flag = plant[flagged].1;
    assert!(at_flag.wheel_locked, "locked behind the held reading");
    assert!(plant[flagged + 5].1.applied_torque_n_m < 1.0, "released");
    let after = &plant[flagged + 5..];
    let reapplied = after
        .iter()
        .position(|(_, p)| p.applied_torque_n_m > 1.0)
        .expect("braked again");
    assert!(
        after[..reapplied].iter().any(|(_, p)| p.slip_m_s < 2.0),
        "the wheel turned again while released"
    );
    assert!(sensors[flagged..].iter().all(|(_, s)| s.follows_axle == 1));
}

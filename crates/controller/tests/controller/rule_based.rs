//! The rule-based wheel-slide-protection baseline.

use antislip_controller::{
    ActiveLimit, Controller, ControllerConfig, ControllerInput, ControllerKind, Discretisation,
    RuleState,
};

const H: f64 = 1e-3;
const R: f64 = 0.5;
const DEMAND: f64 = 4000.0;

/// A scripted slide: the vehicle decelerates at 1 m/s², the slip velocity
/// follows `slip(t)`, the wheel speed is (v − v_s)/r.
fn scripted(t: f64, slip: f64) -> ControllerInput<f64> {
    let v = 20.0 - t;
    ControllerInput {
        slip_velocity: slip,
        reference: 1.2,
        reference_rate: 0.0,
        adhesion_force: 0.0,
        resistance_force: 0.0,
        demand_torque: DEMAND,
        vehicle_speed: v,
        vehicle_speed_bound: None,
        wheel_speed: (v - slip) / R,
    }
}

fn slip_profile(t: f64) -> f64 {
    if t < 0.5 {
        0.2
    } else if t < 0.7 {
        0.2 + (t - 0.5) / 0.2 * 1.8 // excursion to 2 m/s
    } else if t < 1.1 {
        2.0 - (t - 0.7) / 0.4 * 1.7 // recovery to 0.3 m/s
    } else {
        0.3
    }
}

#[test]
fn releases_on_a_slip_excursion_and_reapplies_after_recovery() {
    let config =
        ControllerConfig::<f64>::with_kind(ControllerKind::RuleBased, Discretisation::Implicit);
    let mut c = Controller::new(config).expect("valid config");
    let mut states = Vec::new();
    let mut log = Vec::new();
    for k in 0..2500 {
        let t = k as f64 * H;
        let out = c.update(&scripted(t, slip_profile(t)));
        let state = out
            .diagnostics
            .rule_state
            .expect("rule-based reports its state");
        if states.last() != Some(&state) {
            states.push(state);
        }
        log.push((t, state, out.torque));
    }
    assert_eq!(
        states,
        [
            RuleState::Apply,
            RuleState::Release,
            RuleState::Hold,
            RuleState::Apply
        ],
        "state sequence"
    );
    // the demand was reached before the excursion
    let at = |time: f64| log.iter().find(|(t, _, _)| *t >= time).unwrap();
    assert_eq!(at(0.49).2, DEMAND);
    // release started during the excursion and vented the brake
    let release = log
        .iter()
        .find(|(_, s, _)| *s == RuleState::Release)
        .unwrap();
    assert!(
        release.0 > 0.5 && release.0 < 0.6,
        "released at {}",
        release.0
    );
    let min = log.iter().map(|(_, _, t)| *t).fold(f64::MAX, f64::min);
    assert_eq!(min, 0.0);
    // hold keeps the torque
    let held: Vec<f64> = log
        .iter()
        .filter(|(_, s, _)| *s == RuleState::Hold)
        .map(|x| x.2)
        .collect();
    assert!(held.windows(2).all(|w| w[0] == w[1]));
    // re-applied after recovery, back to the demand at the re-apply rate
    let reapply = log
        .iter()
        .rev()
        .find(|(_, s, _)| *s != RuleState::Apply)
        .unwrap()
        .0;
    assert!(reapply > 0.7 && reapply < 1.1, "re-applied at {reapply}");
    assert_eq!(log.last().unwrap().2, DEMAND);
}

#[test]
fn a_deceleration_spike_alone_releases() {
    let config =
        ControllerConfig::<f64>::with_kind(ControllerKind::RuleBased, Discretisation::Implicit);
    let mut c = Controller::new(config).expect("valid config");
    let mut i = scripted(0.0, 0.2);
    for _ in 0..300 {
        let _ = c.update(&i);
    }
    // the wheel decelerates at 8 m/s² beyond the vehicle, slip still small
    let mut released = false;
    for _ in 0..30 {
        i.wheel_speed -= 8.0 * H / R;
        i.slip_velocity = i.vehicle_speed - R * i.wheel_speed;
        let out = c.update(&i);
        released |= out.diagnostics.rule_state == Some(RuleState::Release);
    }
    assert!(released);
    assert!(i.slip_velocity < 1.5);
}

#[test]
fn inhibited_below_min_speed() {
    let config =
        ControllerConfig::<f64>::with_kind(ControllerKind::RuleBased, Discretisation::Implicit);
    let mut c = Controller::new(config).expect("valid config");
    let mut last = None;
    for _ in 0..1000 {
        let out = c.update(&ControllerInput {
            vehicle_speed: 0.5,
            wheel_speed: 0.0, // locked
            slip_velocity: 0.5,
            ..scripted(0.0, 0.5)
        });
        assert_eq!(out.diagnostics.rule_state, Some(RuleState::Apply));
        last = Some(out);
    }
    let last = last.unwrap();
    assert_eq!(last.torque, DEMAND);
    assert_eq!(last.diagnostics.limit, ActiveLimit::Demand);
}

//! The car unit against closed forms and properties: the demand shared by
//! the nominal model, the configuration's ranges, the tacho-fault
//! fallback, and a finite command in its limits whatever it is fed.

use antislip_car::{
    AxleNominal, BrakeDemand, CarConfig, CarConfigError, CarInput, CarUnit, MAX_AXLES,
    RunningResistance, Sequential, UnitRunner,
};
use antislip_reference_speed::{EstimatorKind, ReferenceSpeedConfig};
use antislip_wsp::UnitConfig;
use proptest::prelude::*;

mod calibration;

const MASS: f64 = 32_000.0;
const G: f64 = 9.81;

/// A four-axle car: two bogies of two axles, unequal shares (front 0.3 +
/// 0.3, rear 0.2 + 0.2), the paper's axle, no reference-speed estimator.
pub(crate) fn four_axles() -> CarConfig<f64, 4> {
    let mut c = CarConfig::<f64, 4>::uniform(
        4,
        MASS,
        G,
        RunningResistance::osrd_commuter_share(MASS),
        AxleNominal::default(),
        UnitConfig::default(),
    );
    for (i, a) in c.axles.iter_mut().enumerate() {
        a.bogie = u8::from(i >= 2);
        a.load_share = if i < 2 { 0.3 } else { 0.2 };
        a.inertia_kg_m2 = 200.0 + 10.0 * i as f64;
        a.radius_m = 0.46;
    }
    c
}

#[test]
fn the_demand_is_shared_by_the_nominal_model() {
    let c = four_axles();
    let (v, curve) = (15.0, 250.0);
    let f = RunningResistance::osrd_commuter_share(MASS).force(v);
    // f(v) = (3003 + 129.2·v + 8.59·v²)·M/390 t, by hand.
    let by_hand = (3003.0 + 129.2 * v + 8.59 * v * v) * MASS / 390_000.0;
    assert!((f - by_hand).abs() < 1e-9 * by_hand);
    for i in 0..4 {
        let (w, j, r) = (c.axles[i].load_share, c.axles[i].inertia_kg_m2, 0.46);
        // A force F: w·F·r + J·(F/M)/r.
        let force = 40_000.0;
        let t = c.demand_torque(i, BrakeDemand::Force(force), v, curve);
        assert!((t - (w * force * r + j * force / MASS / r)).abs() < 1e-9 * t);
        // A deceleration a: F = M·a − f − W, then the same, with F/M = a.
        let a = 1.2;
        let t = c.demand_torque(i, BrakeDemand::Deceleration(a), v, curve);
        let expected = w * (MASS * a - by_hand - curve) * r + j * a / r;
        assert!((t - expected).abs() < 1e-6 * expected, "{t} vs {expected}");
        // Never below 0 (a deceleration the resistance alone exceeds).
        let t = c.demand_torque(i, BrakeDemand::Deceleration(1e-3), v, 1e6);
        assert_eq!(t, 0.0);
        assert_eq!(
            c.demand_torque(i, BrakeDemand::AxleTorque(5000.0), v, curve),
            5000.0
        );
        assert_eq!(c.demand_torque(i, BrakeDemand::Maximum, v, curve), 17_000.0);
        assert_eq!(c.demand_torque(i, BrakeDemand::Released, v, curve), 0.0);
    }
}

#[test]
fn invalid_configurations_name_their_key() {
    let ok = four_axles();
    assert!(CarUnit::new(ok).is_ok());
    let refuse = |change: &dyn Fn(&mut CarConfig<f64, 4>)| {
        let mut c = ok;
        change(&mut c);
        CarUnit::new(c).expect_err("refused").to_string()
    };
    assert!(refuse(&|c| c.axle_count = 0).contains("axle_count = 0: must be in 1..=4"));
    assert!(refuse(&|c| c.axle_count = 5).contains("1..=4"));
    assert!(refuse(&|c| c.mass_kg = f64::NAN).contains("mass_kg"));
    assert!(refuse(&|c| c.gravity_m_s2 = -1.0).contains("gravity_m_s2"));
    assert!(refuse(&|c| c.recovery_floor_ratio = 1.5).contains("recovery_floor_ratio"));
    assert!(
        refuse(&|c| c.resistance.linear_n_per_m_s = -1.0).contains("resistance.linear_n_per_m_s")
    );
    assert!(refuse(&|c| c.axles[2].radius_m = 0.0).contains("axle 3's radius_m"));
    assert!(
        refuse(&|c| c.axles[0].inertia_kg_m2 = f64::INFINITY).contains("axle 1's inertia_kg_m2")
    );
    assert!(refuse(&|c| c.axles[1].load_share = 0.35).contains("load_share (sum)"));
    assert!(refuse(&|c| c.units[3].controller.period = 2e-3).contains("axle 4"));
    assert!(refuse(&|c| c.units[1].controller.torque_max = -5.0).contains("axle 2's unit"));
    let speed = ReferenceSpeedConfig::<f64> {
        axle_count: 4,
        ..ReferenceSpeedConfig::default()
    };
    assert!(
        refuse(&|c| c.reference_speed = Some(ReferenceSpeedConfig {
            axle_count: 3,
            ..speed
        }))
        .contains("reference_speed.axle_count")
    );
    assert!(
        refuse(&|c| c.reference_speed = Some(ReferenceSpeedConfig {
            period_s: 2e-3,
            ..speed
        }))
        .contains("reference_speed.period_s")
    );
    // g is the car's: a reference-speed estimator with another g is refused.
    assert!(
        refuse(&|c| c.reference_speed = Some(ReferenceSpeedConfig {
            gravity_m_s2: 9.80665,
            ..speed
        }))
        .contains("reference_speed.gravity_m_s2")
    );
    let e = CarUnit::new(CarConfig::<f64, 4> {
        axle_count: 9,
        ..ok
    })
    .unwrap_err();
    assert_eq!(e, CarConfigError::AxleCount { count: 9, slots: 4 });
}

/// Rolling readings at `v` [m/s] on the car's nominal radius.
fn rolling(c: &CarConfig<f64, 4>, v: f64, t: f64, demand: BrakeDemand<f64>) -> CarInput<f64, 4> {
    let mut input = CarInput::<f64, 4> {
        time_s: t,
        vehicle_speed_m_s: Some(v),
        demand,
        ..CarInput::default()
    };
    for (w, a) in input.wheel_speeds_rad_s.iter_mut().zip(c.axles()) {
        *w = v / a.radius_m;
    }
    input
}

/// The four-axle car with the fastest-axle reference speed (whose
/// low-reading rule flags a tacho that drops to 0) and unequal shares
/// inside the rear bogie (0.25 and 0.15), to see the follower's scaling.
fn rear_bogie_shares_unequal() -> CarConfig<f64, 4> {
    let mut c = four_axles();
    c.axles[2].load_share = 0.25;
    c.axles[3].load_share = 0.15;
    c.reference_speed = Some(ReferenceSpeedConfig {
        kind: EstimatorKind::FastestAxle,
        axle_count: 4,
        ..ReferenceSpeedConfig::default()
    });
    c
}

#[test]
fn a_failed_tacho_follows_its_bogie_partner_scaled_by_the_load_shares() {
    // The fastest-axle reference speed flags a tacho that drops out to 0
    // while the others read the car's speed (the low-reading rule); its
    // axle then takes its bogie partner's command times w_i/w_k.
    let c = rear_bogie_shares_unequal();
    let mut car = CarUnit::new(c).expect("valid");
    let mut flagged = false;
    for k in 0..3000 {
        let t = f64::from(k) * 1e-3;
        let mut input = rolling(&c, 20.0 - 0.5 * t, t, BrakeDemand::Deceleration(0.5));
        // Axle 4's tacho drops out to 0 at 0.5 s.
        if t >= 0.5 {
            input.wheel_speeds_rad_s[3] = 0.0;
        }
        let out = car.update(&input);
        if out.health.tacho_faults & 0b1000 != 0 {
            flagged = true;
            assert_eq!(out.follows[3], Some(2), "the healthy axle of its bogie");
            let expected = out.units[2].torque_n_m * 0.15 / 0.25;
            assert_eq!(out.torque_commands_n_m[3], expected);
        } else {
            assert_eq!(out.follows[3], None);
            assert_eq!(out.torque_commands_n_m[3], out.units[3].torque_n_m);
        }
        // The healthy axles keep their own units' commands.
        for i in 0..3 {
            assert_eq!(out.follows[i], None);
            assert_eq!(out.torque_commands_n_m[i], out.units[i].torque_n_m);
        }
    }
    assert!(flagged, "the dropout is flagged");
}

#[test]
fn a_failed_tacho_follows_the_torque_its_partner_holds_where_it_is_measured() {
    // Behind valves the partner's command is the law's wish and its
    // measured applied torque what its wheel carries: the axle whose tacho
    // failed takes the applied torque, scaled by w_i/w_k; an applied
    // torque that is not finite is ignored (the command, as without a
    // measurement).
    let c = rear_bogie_shares_unequal();
    let mut car = CarUnit::new(c).expect("valid");
    let (mut below, mut above, mut nan) = (0, 0, 0);
    for k in 0..3000_u32 {
        let t = f64::from(k) * 1e-3;
        let mut input = rolling(&c, 20.0 - 0.5 * t, t, BrakeDemand::Deceleration(0.5));
        if t >= 0.5 {
            input.wheel_speeds_rad_s[3] = 0.0;
        }
        // the partner's measured torque: 0 to 12 kN·m in a saw tooth
        // (around its command), NaN every 11th period
        let applied = if k % 11 == 0 {
            f64::NAN
        } else {
            12_000.0 * f64::from(k % 97) / 96.0
        };
        input.applied_torques_n_m[2] = Some(applied);
        let out = car.update(&input);
        if out.health.tacho_faults & 0b1000 == 0 {
            continue;
        }
        let command = out.units[2].torque_n_m;
        let partner = if applied.is_nan() {
            nan += 1;
            command
        } else {
            if applied < command {
                below += 1;
            } else {
                above += 1;
            }
            applied
        };
        assert_eq!(out.torque_commands_n_m[3], partner * 0.15 / 0.25, "k = {k}");
        // the healthy axles keep their own units' commands
        for i in 0..3 {
            assert_eq!(out.torque_commands_n_m[i], out.units[i].torque_n_m);
        }
    }
    // both sides of the command, so neither min nor max would pass
    assert!(
        below > 100 && above > 100 && nan > 10,
        "{below} {above} {nan}"
    );
}

#[test]
fn without_a_speed_the_units_fall_back_and_say_so() {
    let c = four_axles();
    let mut car = CarUnit::new(c).expect("valid");
    let mut input = rolling(&c, 20.0, 0.0, BrakeDemand::Maximum);
    input.vehicle_speed_m_s = None;
    let out = car.update(&input);
    assert!(out.speed_m_s.is_nan(), "no speed, and it says so");
    assert_eq!(out.health.fallback, 0b1111);
    for (t, d) in out.torque_commands_n_m.iter().zip(out.demand_torques_n_m) {
        assert!(t.is_finite() && (0.0..=17_000.0).contains(t) && *t <= d);
    }
}

#[test]
fn reset_returns_to_the_state_of_new() {
    let c = four_axles();
    let mut car = CarUnit::new(c).expect("valid");
    let fresh = car.clone();
    for k in 0..50 {
        let _ = car.update(&rolling(
            &c,
            20.0,
            f64::from(k) * 1e-3,
            BrakeDemand::Maximum,
        ));
    }
    assert_ne!(car, fresh);
    car.reset();
    assert_eq!(car, fresh);
}

/// A runner that runs the units last to first: the car's output may not
/// depend on the order (each unit has its own input and oracle).
struct Backwards;

impl UnitRunner for Backwards {
    fn for_each<A: Send, B: Send>(
        &self,
        a: &mut [A],
        b: &mut [B],
        _heavy: bool,
        step: &(dyn Fn(usize, &mut A, &mut B) + Sync),
    ) {
        for (i, (a, b)) in a.iter_mut().zip(b.iter_mut()).enumerate().rev() {
            step(i, a, b);
        }
    }
}

#[test]
fn the_order_the_units_run_in_changes_no_bit() {
    let c = four_axles();
    let (mut one, mut two) = (
        CarUnit::new(c).expect("valid"),
        CarUnit::new(c).expect("valid"),
    );
    let mut oracles = [antislip_wsp::NoOracle; 4];
    for k in 0..200 {
        let t = f64::from(k) * 1e-3;
        let mut input = rolling(&c, 20.0, t, BrakeDemand::Maximum);
        input.wheel_speeds_rad_s[1] *= 0.95; // axle 2 slides
        let a = one.update_with(&input, &mut oracles, &Sequential);
        let b = two.update_with(&input, &mut oracles, &Backwards);
        assert_eq!(a, b);
    }
}

fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -50.0..150.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1e300),
        1 => Just(-0.0),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever the tachos, the accelerometer, the demand and the speed
    /// read, every command is finite and in [0, T_max·w_i/w_k] (a follower
    /// takes its partner's command scaled by the shares; here ≤ T_max·1.5),
    /// with a Kalman reference speed.
    #[test]
    fn every_command_is_finite_and_in_its_limits(
        readings in proptest::collection::vec(
            (proptest::array::uniform4(any_value()), any_value(), any_value(), any_value()),
            1..120,
        ),
    ) {
        let mut c = four_axles();
        c.reference_speed = Some(ReferenceSpeedConfig { axle_count: 4, ..ReferenceSpeedConfig::default() });
        let mut car = CarUnit::new(c).expect("valid");
        for (k, (wheels, accel, demand, speed)) in readings.into_iter().enumerate() {
            let input = CarInput::<f64, 4> {
                time_s: k as f64 * 1e-3,
                wheel_speeds_rad_s: wheels,
                acceleration_m_s2: Some(accel),
                vehicle_speed_m_s: Some(speed),
                demand: BrakeDemand::AxleTorque(demand * 200.0),
                ..CarInput::default()
            };
            let out = car.update(&input);
            for t in out.torque_commands_n_m {
                prop_assert!(t.is_finite() && (0.0..=17_000.0 * 1.5).contains(&t), "{t}");
            }
            prop_assert!(out.speed_m_s.is_finite());
            prop_assert!(out.speed_bound_m_s.is_some_and(|b| b.is_finite() && b >= out.speed_m_s));
        }
    }
}

#[test]
fn the_slot_count_bounds_the_axles() {
    assert_eq!(MAX_AXLES, 8);
    let c = CarConfig::<f32, 8>::uniform(
        8,
        64_000.0,
        9.81,
        RunningResistance::osrd_commuter_share(64_000.0),
        AxleNominal::default(),
        UnitConfig::default(),
    );
    assert!(CarUnit::new(c).is_ok());
    let shares: f32 = c.axles().iter().map(|a| a.load_share).sum();
    assert!((shares - 1.0).abs() < 1e-6);
}

#[test]
fn a_unit_holds_its_axle_when_it_commands_less_than_the_demand_or_its_rule_holds() {
    use antislip_car::unit_holds;
    use antislip_wsp::{RuleState, UnitOutput};
    let out = |torque: f64, demand: f64, rule: Option<RuleState>, cut_out: bool| {
        let mut o = UnitOutput::<f64> {
            torque_n_m: torque,
            ..UnitOutput::default()
        };
        o.controller.demand_torque = demand;
        o.controller.commanded_torque = torque;
        o.controller.rule_state = rule;
        o.health.cut_out = cut_out;
        o
    };
    // the demand applies: not held (also within the 1 N·m / 1 % margin)
    assert!(!unit_holds(&out(8000.0, 8000.0, None, false)));
    assert!(!unit_holds(&out(7930.0, 8000.0, None, false)));
    assert!(!unit_holds(&out(0.5, 1.2, None, false)));
    assert!(!unit_holds(&out(0.0, 0.0, None, false)));
    // limited below the demand by more than max(1 N·m, 1 %): held
    assert!(unit_holds(&out(7900.0, 8000.0, None, false)));
    assert!(unit_holds(&out(0.0, 1.5, None, false)));
    // the rule-based law's hold and release hold, apply at the demand not
    assert!(unit_holds(&out(
        8000.0,
        8000.0,
        Some(RuleState::Hold),
        false
    )));
    assert!(unit_holds(&out(
        8000.0,
        8000.0,
        Some(RuleState::Release),
        false
    )));
    assert!(!unit_holds(&out(
        8000.0,
        8000.0,
        Some(RuleState::Apply),
        false
    )));
    assert!(unit_holds(&out(
        4000.0,
        8000.0,
        Some(RuleState::Apply),
        false
    )));
    // cut out: the demand applies whatever the law's state
    assert!(!unit_holds(&out(
        4000.0,
        8000.0,
        Some(RuleState::Hold),
        true
    )));
}

#[test]
fn the_estimator_is_told_which_axles_the_units_held_last_period() {
    use antislip_car::unit_holds;
    use antislip_reference_speed::AxleFlags;
    // The Kalman reference speed, the car's radii the units' r̂ (0.5 m);
    // after 1 s of rolling, axles 0 and 3 read 2.5 m/s below the car (they
    // slide, less than the tacho rule's 3 m/s) under the full demand: their
    // units limit the torque. Every period the estimator's HELD flags are the
    // units' holds of the period before (the estimator runs first).
    let mut c = four_axles();
    c.reference_speed = Some(ReferenceSpeedConfig::default());
    for a in &mut c.axles {
        a.radius_m = 0.5;
    }
    let mut car = CarUnit::new(c).expect("valid");
    let mut before = [false; 4];
    let (mut held_periods, mut free_periods) = (0, 0);
    for k in 0..3000 {
        let t = f64::from(k) * 1e-3;
        let v = 20.0 - 0.5 * t;
        let mut input = rolling(&c, v, t, BrakeDemand::Maximum);
        input.vehicle_speed_m_s = None;
        input.acceleration_m_s2 = Some(-0.5 + 1e-6 * f64::from(k % 7));
        if t >= 1.0 {
            for i in [0, 3] {
                input.wheel_speeds_rad_s[i] = (v - 2.5) / c.axles[i].radius_m;
            }
        }
        let out = car.update(&input);
        let speed = out.reference_speed.expect("an estimator");
        for (i, was_held) in before.iter_mut().enumerate() {
            let flagged = speed.axle_flags[i].contains(AxleFlags::HELD);
            assert_eq!(flagged, *was_held, "k = {k}, axle {i}");
            if flagged {
                held_periods += 1;
                assert!(
                    !speed.axle_used(i),
                    "k = {k}: a held axle below v̂ is left out"
                );
            } else {
                free_periods += 1;
            }
            *was_held = unit_holds(&out.units[i]);
        }
    }
    // the sliding axles are held most of the time, the rolling ones never
    assert!(held_periods > 2000, "{held_periods}");
    assert!(free_periods > 6000, "{free_periods}");
}

#[test]
fn behind_valves_an_axle_stays_held_until_its_measured_torque_is_back_at_the_demand() {
    use antislip_car::unit_holds;
    use antislip_reference_speed::AxleFlags;
    // As above, axle 0 alone slides 2.5 m/s below the car from 1 to 2 s.
    // Its measured torque: half its demand until 0.5 s (the cylinder
    // fills: no WSP has acted, so not held), the demand until 1 s, half the
    // demand from 1 to 2.5 s (the valve holds the cylinder from the slide
    // on, and still after the unit is back at the demand), the demand
    // after.
    let mut c = four_axles();
    c.reference_speed = Some(ReferenceSpeedConfig::default());
    for a in &mut c.axles {
        a.radius_m = 0.5;
    }
    let mut car = CarUnit::new(c).expect("valid");
    let mut unit_held_before = false;
    let (mut latched, mut slid) = (0, 0);
    for k in 0..4000 {
        let t = f64::from(k) * 1e-3;
        let v = 20.0 - 0.5 * t;
        let mut input = rolling(&c, v, t, BrakeDemand::Maximum);
        input.vehicle_speed_m_s = None;
        input.acceleration_m_s2 = Some(-0.5 + 1e-6 * f64::from(k % 7));
        if (1.0..2.0).contains(&t) {
            input.wheel_speeds_rad_s[0] = (v - 2.5) / c.axles[0].radius_m;
        }
        let half = t < 0.5 || (1.0..2.5).contains(&t);
        input.applied_torques_n_m[0] = Some(if half { 8_500.0 } else { 17_000.0 });
        let out = car.update(&input);
        let held =
            out.reference_speed.expect("an estimator").axle_flags[0].contains(AxleFlags::HELD);
        if !(1.0..2.5).contains(&t) {
            assert_eq!(held, unit_held_before, "t = {t}: only the unit's own hold");
        }
        if (1.0..2.0).contains(&t) && held {
            slid += 1;
        }
        if (1.1..2.5).contains(&t) {
            // the measured torque is below the demand after a hold: held
            assert!(held, "t = {t}");
            latched += usize::from(!unit_held_before);
        }
        unit_held_before = unit_holds(&out.units[0]);
    }
    assert!(slid > 500, "{slid}");
    assert!(
        latched > 200,
        "held by the latch alone in {latched} periods"
    );
}

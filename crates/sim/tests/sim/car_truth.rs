//! The car's brake control knows only its nominal model: whatever the
//! simulated car's mass, wheel radii, axle inertias and load transfer, a
//! scenario that states its `[nominal]` model gives the car unit the same
//! configuration, and the same readings give the same commands.

use antislip_car::{BrakeDemand, CarInput, CarUnit};
use antislip_sim::{NullRecorder, run};
use proptest::prelude::*;

use crate::common::scenario;

/// The metro stop, shortened, its brake control's model stated, with the
/// true car changed by `truth` (key, TOML value).
fn with_truth(truth: &[(String, String)], nominal: bool) -> antislip_sim::Scenario {
    let mut overrides: Vec<(&str, &str)> = vec![("simulation.duration_s", "10.0")];
    if nominal {
        overrides.extend([
            ("nominal.mass_kg", "62000.0"),
            ("nominal.wheel_radius_m", "0.43"),
            ("nominal.axle_inertia_kg_m2", "110.0"),
            ("nominal.gravity_m_s2", "9.81"),
        ]);
    }
    overrides.extend(truth.iter().map(|(k, v)| (k.as_str(), v.as_str())));
    scenario("metro-4-low-adhesion-kalman", &overrides)
}

/// A true car: mass, centre-of-gravity height (the load transfer), each
/// axle's radius error and inertia.
fn true_car() -> impl Strategy<Value = Vec<(String, String)>> {
    (
        50_000.0..80_000.0f64,
        0.5..2.0f64,
        proptest::array::uniform4(-0.03..0.03f64),
        proptest::array::uniform4(60.0..200.0f64),
    )
        .prop_map(|(mass, cog, errors, inertias)| {
            let axles: Vec<String> = [0.0, 2.5, 15.0, 17.5]
                .iter()
                .enumerate()
                .map(|(i, offset)| {
                    format!(
                        "{{ offset_m = {offset}, bogie = \"{}\", radius_error = {}, inertia_kg_m2 = {} }}",
                        if i < 2 { "front" } else { "rear" },
                        errors[i],
                        inertias[i]
                    )
                })
                .collect();
            vec![
                ("vehicle.mass_kg".into(), format!("{mass}")),
                ("vehicle.cog_height_m".into(), format!("{cog}")),
                ("vehicle.axles".into(), format!("[{}]", axles.join(", "))),
            ]
        })
}

/// The same readings, period after period: a car sliding into the low
/// adhesion at 20 m/s.
fn readings(k: u32) -> CarInput<f64> {
    let t = f64::from(k) * 1e-3;
    let v = 20.0 - 0.8 * t;
    let mut input = CarInput::<f64> {
        time_s: t,
        acceleration_m_s2: Some(-0.8),
        demand: BrakeDemand::Deceleration(1.2),
        ..CarInput::default()
    };
    for i in 0..4 {
        input.wheel_speeds_rad_s[i] = (v - 0.3 * (i as f64 + 1.0) * t.min(1.0)) / 0.43;
    }
    input
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn the_brake_control_never_sees_the_true_car(a in true_car(), b in true_car()) {
        let (sa, sb) = (with_truth(&a, true), with_truth(&b, true));
        prop_assert_eq!(sa.car(), sb.car());
        // Boxed: a car unit of eight axle slots is ≈ 0.3 MB.
        let mut ca = Box::new(CarUnit::new(*sa.car()).expect("valid"));
        let mut cb = Box::new(CarUnit::new(*sb.car()).expect("valid"));
        for k in 0..400 {
            prop_assert_eq!(ca.update(&readings(k)), cb.update(&readings(k)));
        }
        // Without `[nominal]` the model follows the vehicle: the test can
        // tell the difference (the two true cars differ in mass).
        let (na, nb) = (with_truth(&a, false), with_truth(&b, false));
        prop_assert_ne!(na.car(), nb.car());
    }
}

#[test]
fn the_model_mismatch_scenario_runs_and_its_car_keeps_its_model() {
    let s = scenario(
        "metro-4-model-mismatch-kalman",
        &[("simulation.duration_s", "20.0")],
    );
    let car = s.car();
    assert_eq!(car.mass_kg, 62_000.0);
    assert!(car.axles().iter().all(|a| a.radius_m == 0.43));
    // The controllers' and measurements' axle models follow the nominal
    // car: 62 t shared over four equal axles.
    for u in &car.units[..4] {
        assert_eq!(u.controller.plant.mass, 15_500.0);
        assert_eq!(u.estimator.measurement.mass, 15_500.0);
        assert_eq!(u.controller.plant.radius, 0.43);
    }
    // The heavier car gets the 62 t car's force: it decelerates less than
    // the matched car under the same demand (before either slides much).
    let matched = scenario(
        "metro-4-low-adhesion-kalman",
        &[("simulation.duration_s", "20.0")],
    );
    let (m, t) = (run(&s, &mut NullRecorder), run(&matched, &mut NullRecorder));
    assert!(
        m.metrics.final_speed_m_s > t.metrics.final_speed_m_s,
        "{} vs {}",
        m.metrics.final_speed_m_s,
        t.metrics.final_speed_m_s
    );
    assert!(m.metrics.final_speed_m_s.is_finite() && m.metrics.distance_m > 0.0);
}

#[test]
fn the_nominal_gravity_reaches_every_part_of_the_brake_control() {
    // g stated once, in `[nominal]`: the car, its reference-speed estimator,
    // every axle's controller (its seekers' m·g) and measurement model.
    let s = scenario(
        "metro-4-low-adhesion-kalman",
        &[("nominal.gravity_m_s2", "9.80665")],
    );
    let car = s.car();
    assert_eq!(car.gravity_m_s2, 9.80665);
    assert_eq!(
        car.reference_speed.expect("a Kalman car").gravity_m_s2,
        9.80665
    );
    for unit in &car.units[..car.axle_count] {
        assert_eq!(unit.controller.plant.gravity, 9.80665);
        assert_eq!(unit.estimator.measurement.gravity, 9.80665);
    }
}

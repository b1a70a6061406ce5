//! The wheel-diameter calibration against its closed form and its
//! properties: it learns a coasting axle's true radius ratio within the
//! distance its first-order law states, it is frozen while an axle slides
//! or the WSP is active, and it never leaves its bound.

use antislip_car::{BrakeDemand, CarConfig, CarInput, CarUnit, DiameterCalibrationConfig};
use proptest::prelude::*;

use crate::four_axles;

const H: f64 = 1e-3;
/// e^−5, the error left after five distance constants.
const E5: f64 = 0.006_737_946_999_085_467;

fn calibrating(bound: f64) -> CarConfig<f64, 4> {
    let mut c = four_axles();
    c.diameter_calibration = DiameterCalibrationConfig {
        enabled: true,
        bound,
        slide_tolerance: bound + 0.02,
        ..DiameterCalibrationConfig::default()
    };
    c
}

/// The tachos of a car at `v` [m/s] whose wheels have the true radii
/// `r_true` (all axles rolling), the nominal r̂ = 0.46 m.
fn coasting(v: f64, r_true: [f64; 4], t: f64, demand: BrakeDemand<f64>) -> CarInput<f64, 4> {
    CarInput {
        time_s: t,
        wheel_speeds_rad_s: r_true.map(|r| v / r),
        vehicle_speed_m_s: Some(v),
        demand,
        ..CarInput::default()
    }
}

#[test]
fn a_coasting_car_learns_each_axles_ratio_within_the_stated_distance() {
    // Axle 1 is 3 % large, axle 3 2 % small; the median of the others
    // stays at the truth, so k_i → r_i/r̂ with the error e^(−s/λ): after
    // s = 5λ = 100 m (5 s at 20 m/s), at most e^−5 = 0.67 % of it left
    // (one period's gain v·h/λ taken as exp: within 1e-4 of the bound).
    let c = calibrating(0.05);
    let lambda = c.diameter_calibration.distance_constant_m;
    let mut car = CarUnit::new(c).unwrap();
    let r = [0.46, 0.46 * 1.03, 0.46, 0.46 * 0.98];
    let v = 20.0;
    let periods = (5.0 * lambda / v / H).round() as usize;
    let mut out = None;
    for k in 0..periods {
        out = Some(car.update(&coasting(v, r, k as f64 * H, BrakeDemand::Released)));
    }
    let out = out.unwrap();
    for (i, r) in r.iter().enumerate() {
        let truth = r / 0.46;
        let left = (out.radius_ratios[i] - truth).abs();
        let allowed = (1.0 - truth).abs() * E5 + 1e-4;
        assert!(
            left <= allowed,
            "axle {i}: k = {}, truth {truth}",
            out.radius_ratios[i]
        );
    }
    assert_eq!(out.health.calibrating, 0b1111);
    // The corrected tacho: every unit now reads the true rim speed.
    for (i, input) in out.unit_inputs.iter().enumerate() {
        let rim = 0.46 * input.wheel_speed_rad_s;
        assert!(
            (rim - v).abs() < 0.01 * (1.0 - r[i] / 0.46).abs() * v + 1e-6,
            "{i}: {rim}"
        );
    }
}

#[test]
fn it_is_frozen_while_an_axle_slides_or_the_demand_is_not_light() {
    let c = calibrating(0.05);
    let mut car = CarUnit::new(c).unwrap();
    let r = [0.46, 0.46 * 1.03, 0.46, 0.46];
    for k in 0..500 {
        let _ = car.update(&coasting(20.0, r, k as f64 * H, BrakeDemand::Released));
    }
    let learnt = car
        .update(&coasting(20.0, r, 0.5, BrakeDemand::Released))
        .radius_ratios;
    // Axle 0 slides by 20 %: nothing learns, every ratio is held.
    for k in 0..2000 {
        let mut input = coasting(20.0, r, 0.5 + k as f64 * H, BrakeDemand::Released);
        input.wheel_speeds_rad_s[0] *= 0.8;
        let out = car.update(&input);
        assert_eq!(out.health.calibrating, 0);
        assert_eq!(out.radius_ratios, learnt, "period {k}");
    }
    // A service brake demand (1.2 m/s² > 0.3): frozen too.
    for k in 0..2000 {
        let input = coasting(20.0, r, 2.5 + k as f64 * H, BrakeDemand::Deceleration(1.2));
        let out = car.update(&input);
        assert_eq!(out.health.calibrating, 0);
        assert_eq!(out.radius_ratios, learnt);
    }
    // Off: k = 1 and the tachos pass unchanged, bit for bit.
    let mut off = CarUnit::new(crate::four_axles()).unwrap();
    let input = coasting(20.0, r, 0.0, BrakeDemand::Released);
    let out = off.update(&input);
    assert_eq!(out.radius_ratios, [1.0; 4]);
    for i in 0..4 {
        assert_eq!(
            out.unit_inputs[i].wheel_speed_rad_s,
            input.wheel_speeds_rad_s[i]
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Whatever the tachos read (any speeds, NaN, negative, sliding or
    /// not), every ratio stays within 1 ± b and finite.
    #[test]
    fn the_ratio_never_leaves_its_bound(
        bound in 0.01f64..0.2,
        readings in prop::collection::vec(prop::array::uniform4(
            prop_oneof![Just(f64::NAN), Just(-5.0), Just(0.0), 0.0f64..120.0]), 1..300),
        ground in prop::option::of(0.0f64..40.0),
    ) {
        let mut car = CarUnit::new(calibrating(bound)).unwrap();
        for (k, w) in readings.iter().enumerate() {
            let input = CarInput {
                time_s: k as f64 * H,
                wheel_speeds_rad_s: *w,
                vehicle_speed_m_s: Some(20.0),
                ground_speed_m_s: ground,
                ..CarInput::default()
            };
            let out = car.update(&input);
            for k in out.radius_ratios {
                prop_assert!(k.is_finite() && (k - 1.0).abs() <= bound * (1.0 + 1e-12), "{k}");
            }
        }
    }

    /// On a coasting trace with any true ratio inside the bound on one
    /// axle, any speed in 5–40 m/s: after 5λ of distance the error is at
    /// most e^−5 of the initial one (+1e-4).
    #[test]
    fn it_converges_to_the_true_ratio(
        ratio in 0.95f64..1.05,
        axle in 0usize..4,
        v in 5.0f64..40.0,
    ) {
        let c = calibrating(0.05);
        let lambda = c.diameter_calibration.distance_constant_m;
        let mut car = CarUnit::new(c).unwrap();
        let mut r = [0.46; 4];
        r[axle] *= ratio;
        let periods = (5.0 * lambda / v / H).ceil() as usize;
        let mut k_last = [1.0; 4];
        for k in 0..periods {
            k_last = car.update(&coasting(v, r, k as f64 * H, BrakeDemand::Released)).radius_ratios;
        }
        let left = (k_last[axle] - ratio).abs();
        prop_assert!(left <= (ratio - 1.0).abs() * E5 + 1e-4, "k = {}, truth {ratio}", k_last[axle]);
    }
}

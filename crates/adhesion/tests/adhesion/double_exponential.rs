//! Double-exponential curve: closed-form peak, Table 1, derivatives,
//! validation, non-finite input.

// std's `ln` serves as an independent reference to the crate's libm.
#![allow(clippy::disallowed_methods)]

use antislip_adhesion::{AdhesionCurve, DoubleExponential, ParameterError, Preset, numeric_peak};
use proptest::prelude::*;

/// A valid parameter set drawn over a wide physical range.
fn valid_params() -> impl Strategy<Value = (f64, f64, f64, f64)> {
    (0.02..2.0_f64, 0.02..2.0_f64, 0.05..3.0_f64, 1.05..6.0_f64).prop_filter_map(
        "rising at zero",
        |(c1, c2, a, ratio)| {
            let b = a * ratio;
            // A peak inside [0, 20] m/s keeps the dense scan meaningful.
            let peak = (c2 * b / (c1 * a)).ln() / (b - a);
            (c2 * b > 1.05 * c1 * a && peak > 0.01 && peak < 18.0).then_some((c1, c2, a, b))
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The closed-form peak agrees with a dense scan of 200,001 points.
    #[test]
    fn closed_form_peak_matches_dense_scan((c1, c2, a, b) in valid_params()) {
        let curve = DoubleExponential::new(c1, c2, a, b).unwrap();
        let peak = curve.peak();
        let (mut best_v, mut best_mu) = (0.0, f64::MIN);
        for i in 0..=200_000 {
            let v = 20.0 * f64::from(i) / 200_000.0;
            let mu = curve.mu(v);
            if mu > best_mu { best_v = v; best_mu = mu; }
        }
        // The scan's grid is 1e-4 m/s: the closed form is at least as high,
        // and no farther than one cell (plus the flatness of the peak).
        prop_assert!(peak.mu >= best_mu - 1e-12, "closed form {} below scan {}", peak.mu, best_mu);
        let curvature = -(curve.slope(peak.slip_velocity + 1e-4) - curve.slope(peak.slip_velocity - 1e-4)) / 2e-4;
        // Half a grid cell from the peak, μ drops by at most curvature·cell²/8.
        prop_assert!(peak.mu - best_mu <= curvature * 1e-8 / 8.0 + 1e-12);
        let cell = 1e-4 + (2e-8 / curvature.max(1e-12)).sqrt();
        prop_assert!((peak.slip_velocity - best_v).abs() <= cell, "{} vs {}", peak.slip_velocity, best_v);
        // And it is a stationary point.
        prop_assert!(curve.slope(peak.slip_velocity).abs() < 1e-12);
        // The generic numeric peak finder agrees with the closed form.
        let numeric = numeric_peak(&curve, 0.0, 20.0);
        prop_assert!((numeric.slip_velocity - peak.slip_velocity).abs() < 1e-5 * (1.0 + peak.slip_velocity));
    }

    /// The slope and the gradient ∂μ/∂β agree with central finite differences.
    #[test]
    fn slope_and_gradient_match_central_differences((c1, c2, a, b) in valid_params(), v in -8.0..8.0_f64) {
        prop_assume!(v.abs() > 1e-3);
        let curve = DoubleExponential::new(c1, c2, a, b).unwrap();
        let h = 1e-6;
        let fd = (curve.mu(v + h) - curve.mu(v - h)) / (2.0 * h);
        prop_assert!((curve.slope(v) - fd).abs() < 1e-7, "slope {} vs {}", curve.slope(v), fd);

        let beta = curve.to_array();
        let grad = curve.parameter_gradient(v);
        for k in 0..4 {
            let mut plus = beta;
            let mut minus = beta;
            plus[k] += h;
            minus[k] -= h;
            // The perturbed sets stay valid: the strategy keeps a 5 % margin.
            let fd = (DoubleExponential::from_array(plus).unwrap().mu(v)
                - DoubleExponential::from_array(minus).unwrap().mu(v)) / (2.0 * h);
            prop_assert!((grad[k] - fd).abs() < 1e-6 * (1.0 + fd.abs()), "∂μ/∂β[{}] {} vs {}", k, grad[k], fd);
        }
    }

    /// Odd and bounded by c1 + c2, for any valid set and slip.
    #[test]
    fn odd_and_bounded((c1, c2, a, b) in valid_params(), v in -100.0..100.0_f64) {
        let curve = DoubleExponential::new(c1, c2, a, b).unwrap();
        prop_assert_eq!(curve.mu(-v), -curve.mu(v));
        prop_assert!(curve.mu(v).abs() <= c1 + c2);
        prop_assert_eq!(curve.slope(-v), curve.slope(v));
    }

    /// f32 follows f64 to single precision.
    #[test]
    fn f32_tracks_f64((c1, c2, a, b) in valid_params(), v in 0.0..10.0_f64) {
        let c64 = DoubleExponential::new(c1, c2, a, b).unwrap();
        let Ok(c32) = DoubleExponential::new(c1 as f32, c2 as f32, a as f32, b as f32) else {
            return Ok(()); // rounding may break the 5 % margin only in principle
        };
        prop_assert!((f64::from(c32.mu(v as f32)) - c64.mu(v)).abs() < 2e-6 * (c1 + c2));
    }
}

#[test]
fn table_1_peaks_match_the_paper() {
    for (preset, mu_star) in [
        (Preset::Dry, 0.2862),
        (Preset::Wet, 0.0830),
        (Preset::Ice, 0.0286),
    ] {
        let peak = preset.curve::<f64>().peak();
        assert!(
            (peak.slip_velocity - 1.2099).abs() < 5e-5,
            "{preset}: {}",
            peak.slip_velocity
        );
        assert!((peak.mu - mu_star).abs() < 5e-5, "{preset}: {}", peak.mu);
        // Closed form: ln(1.2/0.54)/0.66.
        assert!((peak.slip_velocity - (1.2_f64 / 0.54).ln() / 0.66).abs() < 1e-15);
    }
}

#[test]
fn moving_presets_keep_the_peaks_and_move_the_optimum() {
    let expected = [
        (Preset::DryMoving, 1.2099, 0.2862),
        (Preset::WetMoving, 1.2099 / 0.75, 0.0830),
        (Preset::IceMoving, 1.2099 / 0.5, 0.0286),
    ];
    for (preset, v_star, mu_star) in expected {
        let peak = preset.curve::<f64>().peak();
        assert!(
            (peak.slip_velocity - v_star).abs() < 2e-4,
            "{preset}: {}",
            peak.slip_velocity
        );
        assert!((peak.mu - mu_star).abs() < 5e-5, "{preset}: {}", peak.mu);
    }
}

#[test]
fn every_preset_is_valid_and_named() {
    for preset in Preset::ALL {
        let p = preset.params();
        assert!(
            DoubleExponential::<f64>::new(p.c1, p.c2, p.a, p.b).is_ok(),
            "{preset}"
        );
        assert!(DoubleExponential::<f32>::from_params(p).is_ok(), "{preset}");
        assert_eq!(Preset::from_name(preset.name()), Some(preset));
        assert_eq!(
            DoubleExponential::<f64>::from_params(p).unwrap().params(),
            p
        );
    }
    assert_eq!(Preset::from_name("snow"), None);
}

#[test]
fn invalid_parameters_are_refused_naming_the_parameter() {
    type Case = ((f64, f64, f64, f64), &'static str);
    let cases: [Case; 10] = [
        ((0.0, 1.0, 0.5, 1.0), "`c1`"),
        ((-1.0, 1.0, 0.5, 1.0), "`c1`"),
        ((1.0, 0.0, 0.5, 1.0), "`c2`"),
        ((1.0, 1.0, -0.5, 1.0), "`a`"),
        ((f64::NAN, 1.0, 0.5, 1.0), "`c1`"),
        ((1.0, f64::INFINITY, 0.5, 1.0), "`c2`"),
        ((1.0, 1.0, 0.5, f64::NAN), "`b`"),
        ((1.0, 1.0, 1.2, 0.54), "a < b"),
        ((1.0, 1.0, 0.5, 0.5), "a < b"),
        ((1.0, 0.1, 0.5, 1.0), "c2·b > c1·a"),
    ];
    for ((c1, c2, a, b), named) in cases {
        let err = DoubleExponential::new(c1, c2, a, b).unwrap_err();
        let message = err.to_string();
        assert!(message.contains(named), "{message:?} should name {named}");
    }
    assert_eq!(
        DoubleExponential::new(-1.0, 1.0, 0.5, 1.0).unwrap_err(),
        ParameterError::OutOfRange {
            parameter: "c1",
            value: -1.0,
            range: "> 0"
        }
    );
    assert_eq!(
        DoubleExponential::new(-1.0, 1.0, 0.5, 1.0)
            .unwrap_err()
            .to_string(),
        "parameter `c1` = -1 is out of range: it must be > 0"
    );
}

#[test]
fn non_finite_slip_behaves_as_documented() {
    let dry = Preset::Dry.curve::<f64>();
    assert!(dry.mu(f64::NAN).is_nan());
    assert!(dry.slope(f64::NAN).is_nan());
    assert_eq!(dry.mu(f64::INFINITY), 0.0);
    assert_eq!(dry.mu(f64::NEG_INFINITY), 0.0);
    assert_eq!(dry.slope(f64::INFINITY), 0.0);
    assert_eq!(dry.slope(f64::NEG_INFINITY), 0.0);
    let ice = Preset::Ice.curve::<f32>();
    assert!(ice.mu(f32::NAN).is_nan());
    assert_eq!(ice.mu(f32::INFINITY), 0.0);
}

#[test]
fn table_1_starts_at_zero_adhesion() {
    for preset in [Preset::Dry, Preset::Wet, Preset::Ice] {
        assert_eq!(preset.curve::<f64>().mu(0.0), 0.0);
    }
}

//! Polach model against an independent computation (a plain Python
//! transcription of the formulas in the crate docs, run once; its output is
//! quoted below) and against the model's own properties.

use antislip_adhesion::{AdhesionCurve, ParameterError, Polach, PolachParams};
use proptest::prelude::*;

/// (params, vehicle speed [m/s], μ at w = 0.01, 0.1, 0.5, 1, 3 m/s, dense-scan peak (w, μ)).
/// The scan used a 1e-5 m/s grid over (0, 10] m/s.
type Golden = (PolachParams, f64, [f64; 5], (f64, f64));
const GOLDEN: [Golden; 4] = [
    (
        PolachParams::DRY,
        5.0,
        [
            0.29070898861312,
            0.476643210826378,
            0.455909535968926,
            0.397913034275394,
            0.274049610960067,
        ],
        (0.18039, 0.487102708953),
    ),
    (
        PolachParams::DRY,
        20.0,
        [
            0.103539950619528,
            0.373574218475358,
            0.430751944796498,
            0.388365859618039,
            0.272552848760108,
        ],
        (0.36428, 0.435544762578),
    ),
    (
        PolachParams::WET,
        5.0,
        [
            0.10490079694292,
            0.229382680550977,
            0.268830509050142,
            0.261069822092799,
            0.217377784774434,
        ],
        (0.48659, 0.268841527007),
    ),
    (
        PolachParams::WET,
        20.0,
        [
            0.0302768511691624,
            0.165274137033506,
            0.231225838348054,
            0.242667609284985,
            0.213161474626993,
        ],
        (0.99051, 0.242669897995),
    ),
];

#[test]
fn values_and_peak_match_the_independent_computation() {
    for (params, speed, values, (w_star, mu_star)) in GOLDEN {
        let curve = Polach::<f64>::new(params).unwrap().at_speed(speed);
        for (w, expected) in [0.01, 0.1, 0.5, 1.0, 3.0].into_iter().zip(values) {
            assert!(
                (curve.mu(w) - expected).abs() < 1e-13,
                "V={speed} w={w}: {} vs {expected}",
                curve.mu(w)
            );
        }
        let peak = curve.peak();
        assert!(
            (peak.mu - mu_star).abs() < 1e-9,
            "V={speed}: μ* {} vs {mu_star}",
            peak.mu
        );
        assert!(
            (peak.slip_velocity - w_star).abs() < 2e-5,
            "V={speed}: w* {} vs {w_star}",
            peak.slip_velocity
        );
    }
}

#[test]
fn open_rails_mapping_reproduces_polach_sets() {
    let close = |x: PolachParams, y: PolachParams| {
        (x.decay - y.decay).abs() < 1e-12
            && (x.k_adhesion - y.k_adhesion).abs() < 1e-12
            && (x.k_slip - y.k_slip).abs() < 1e-12
            && x.ratio_infinite == y.ratio_infinite
    };
    assert!(close(PolachParams::from_mu0(0.55), PolachParams::DRY));
    assert!(close(PolachParams::from_mu0(0.30), PolachParams::WET));
    // Floors hold on very low adhesion.
    let low = PolachParams::from_mu0(0.05);
    assert_eq!((low.decay, low.k_adhesion, low.k_slip), (0.2, 0.3, 0.1));
}

#[test]
fn invalid_parameters_name_the_parameter() {
    let bad = |f: fn(&mut PolachParams)| {
        let mut p = PolachParams::DRY;
        f(&mut p);
        Polach::<f64>::new(p).unwrap_err()
    };
    assert!(bad(|p| p.mu0 = 0.0).to_string().contains("`mu0`"));
    assert!(
        bad(|p| p.ratio_infinite = 1.5)
            .to_string()
            .contains("in [0, 1]")
    );
    assert!(bad(|p| p.decay = -0.1).to_string().contains("`decay`"));
    assert!(
        bad(|p| p.k_slip = f64::NAN)
            .to_string()
            .contains("`k_slip`")
    );
    assert_eq!(
        bad(|p| p.stiffness = -1.0),
        ParameterError::OutOfRange {
            parameter: "stiffness",
            value: -1.0,
            range: "> 0"
        }
    );
}

#[test]
fn non_finite_and_standstill_behave_as_documented() {
    let model = Polach::<f64>::new(PolachParams::DRY).unwrap();
    let curve = model.at_speed(20.0);
    assert!(curve.mu(f64::NAN).is_nan());
    // μ(∞) = μ0·A (the bracket tends to π/2).
    assert!((curve.mu(f64::INFINITY) - 0.55 * 0.4).abs() < 1e-15);
    assert_eq!(curve.mu(f64::NEG_INFINITY), -curve.mu(f64::INFINITY));
    assert_eq!(curve.slope(f64::INFINITY), 0.0);
    // Standstill and NaN speed are taken at the minimum speed: finite curve.
    for speed in [0.0, -3.0, f64::NAN] {
        let c = model.at_speed(speed);
        assert_eq!(c.speed(), antislip_adhesion::MIN_SPEED);
        assert!(c.mu(0.5).is_finite());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// The analytic slope matches central differences, the curve is odd and
    /// bounded by μ0 (the bracket is below 1/2 + π/2 ≤ π/2·1.32).
    #[test]
    fn slope_matches_differences_and_curve_is_odd(mu0 in 0.05..0.6_f64, speed in 0.5..40.0_f64, w in 0.001..8.0_f64) {
        let curve = Polach::<f64>::new(PolachParams::from_mu0(mu0)).unwrap().at_speed(speed);
        let h = 1e-6 * (1.0 + w);
        let fd = (curve.mu(w + h) - curve.mu(w - h)) / (2.0 * h);
        prop_assert!((curve.slope(w) - fd).abs() < 1e-5 * (1.0 + fd.abs()), "{} vs {}", curve.slope(w), fd);
        prop_assert_eq!(curve.mu(-w), -curve.mu(w));
        prop_assert!(curve.mu(w) > 0.0 && curve.mu(w) < 1.32 * mu0);
    }
}

//! The online estimator: the paper's 0.5 s claim after a change of surface,
//! the health flags, the measured path.
// Index loops read as the matrix formulas they check.
#![allow(clippy::needless_range_loop)]

use crate::common;

use antislip_estimator::{
    AdhesionCurve, CommonConfig, EstimatorConfig, Float, MeasurementInput, OnlineEstimator, Preset,
    RecursiveRlsConfig, RlsConfig, RlsVariant, Sample, SearcherConfig, SearcherKind,
};
use common::{name, rel, sample, triangle};

const H: f64 = 0.016;

/// Runs `estimator` on ideal samples of `before` for `switch` periods, then
/// of `after`, the slip following `excitation(k)`; returns the time [s]
/// after the switch at which the estimated optimum entered the 5 % band of
/// the new truth for good (checked up to 2 s after the switch), and the
/// worst relative error over the last second before the switch.
fn settle<T: Float>(
    estimator: &mut OnlineEstimator<T>,
    before: Preset,
    after: Preset,
    switch: usize,
    excitation: impl Fn(usize) -> f64,
) -> (Option<f64>, f64) {
    let mut entered = None;
    let mut before_worst: f64 = 0.0;
    for k in 0..switch + 125 {
        let truth = if k < switch { before } else { after }.curve::<f64>();
        let v_star = truth.peak().slip_velocity;
        let v = excitation(k);
        let out = estimator.update(sample::<T>(v, truth.mu(v)));
        let e = rel(out.optimal_slip.to_f64(), v_star);
        if k < switch {
            if k + 62 >= switch {
                before_worst = before_worst.max(e);
            }
        } else if e < 0.05 {
            entered.get_or_insert((k + 1 - switch) as f64 * H);
        } else {
            entered = None;
        }
    }
    (entered, before_worst)
}

/// The paper's claim (§5, Figure 6): after a change of surface the
/// estimated optimum is within 5 % of the new one in under 0.5 s. Here
/// with the moving-optimum presets (dry-moving v* = 1.21 m/s → wet-moving
/// 1.61 m/s → ice-moving 2.42 m/s) and Table 1's (dry → wet → ice, one
/// optimum, three peaks), default estimator (bank, λ = 0.95, change
/// detection, the paper's DE), in both precisions with the same limits.
///
/// Excitation assumed: the slip sweeps a triangle between 0.1 and 3.5 m/s
/// every 16 samples (0.256 s), ideal (noise-free) samples every 16 ms. The
/// sweep must pass the peak: from the rising part alone the optimum is an
/// extrapolation (see the RLS tests).
fn optimum_follows_a_change_of_surface_within_half_a_second<T: Float>() {
    let excitation = |k| triangle(k, 16, 0.1, 3.5);
    for (before, after) in [
        (Preset::DryMoving, Preset::WetMoving),
        (Preset::WetMoving, Preset::IceMoving),
        (Preset::IceMoving, Preset::DryMoving),
        (Preset::Dry, Preset::Wet),
        (Preset::Wet, Preset::Ice),
    ] {
        let mut estimator =
            OnlineEstimator::<T>::new(EstimatorConfig::default()).expect("default config");
        let (time, before_worst) = settle(&mut estimator, before, after, 125, excitation);
        println!(
            "{} {before} → {after}: within 5 % after {time:?} s (before: {before_worst:.3})",
            name::<T>()
        );
        assert!(before_worst < 0.05, "{before}: {before_worst}");
        let time = time.unwrap_or(f64::INFINITY);
        assert!(time < 0.5, "{} {before} → {after}: {time} s", name::<T>());
    }
}

#[test]
fn optimum_follows_a_change_of_surface_within_half_a_second_f64() {
    optimum_follows_a_change_of_surface_within_half_a_second::<f64>();
}

#[test]
fn optimum_follows_a_change_of_surface_within_half_a_second_f32() {
    optimum_follows_a_change_of_surface_within_half_a_second::<f32>();
}

/// The same step, through every searcher (the search never limits the
/// convergence: they agree to 1e-6 on the bank's curve).
#[test]
fn every_searcher_gives_the_same_optimum() {
    let excitation = |k| triangle(k, 16, 0.1, 3.5);
    let mut outputs = Vec::new();
    for kind in [
        SearcherKind::DifferentialEvolution,
        SearcherKind::GoldenSection,
        SearcherKind::Brent,
        SearcherKind::ClosedForm,
    ] {
        let mut estimator = OnlineEstimator::<f64>::new(EstimatorConfig {
            searcher: SearcherConfig::of_kind(kind),
            ..EstimatorConfig::default()
        })
        .unwrap();
        let (time, _) = settle(
            &mut estimator,
            Preset::DryMoving,
            Preset::WetMoving,
            125,
            excitation,
        );
        assert!(time.unwrap() < 0.5);
        outputs.push(*estimator.output());
    }
    for out in &outputs {
        assert_eq!(out.parameters, outputs[0].parameters);
        assert!((out.optimal_slip - outputs[0].optimal_slip).abs() < 1e-6);
    }
}

/// The extended RLS (model §5.1 as written) on the same step is far slower:
/// documented here, not a requirement (the crate README explains why).
#[test]
fn extended_rls_is_slow_on_the_same_step() {
    let mut estimator = OnlineEstimator::<f64>::new(EstimatorConfig {
        rls: RlsConfig::of_variant(RlsVariant::Full),
        searcher: SearcherConfig::of_kind(SearcherKind::ClosedForm),
        ..EstimatorConfig::default()
    })
    .unwrap();
    let (time, _) = settle(
        &mut estimator,
        Preset::DryMoving,
        Preset::WetMoving,
        125,
        |k| triangle(k, 16, 0.1, 3.5),
    );
    println!("extended RLS, dry-moving → wet-moving: {time:?} s");
    assert!(time.is_none_or(|t| t > 0.5));
}

#[test]
fn health_flags() {
    let dry = Preset::Dry.curve::<f64>();
    // Slip held still: too little excitation.
    let mut estimator = OnlineEstimator::new(EstimatorConfig::default()).unwrap();
    assert!(estimator.output().health.insufficient_excitation);
    assert_eq!(estimator.window_len(), 31);
    let mut out = estimator.update(Sample::new(1.0, dry.mu(1.0)));
    for _ in 0..100 {
        out = estimator.update(Sample::new(1.0, dry.mu(1.0)));
    }
    assert!(out.health.insufficient_excitation && !out.health.is_healthy());
    // A sweep: healthy.
    for k in 0..100 {
        let v = triangle(k, 16, 0.1, 3.0);
        out = estimator.update(Sample::new(v, dry.mu(v)));
    }
    assert!(out.health.is_healthy(), "{:?}", out.health);
    // Rejected samples are counted over the window, then forgotten.
    for _ in 0..3 {
        out = estimator.update(Sample::new(f64::NAN, 0.1));
    }
    assert_eq!(out.health.rejected_samples, 3);
    assert!(!out.rls.status.is_accepted());
    for k in 0..40 {
        let v = triangle(k, 16, 0.1, 3.0);
        out = estimator.update(Sample::new(v, dry.mu(v)));
    }
    assert_eq!(out.health.rejected_samples, 0);
    // The extended RLS at a held slip: the covariance reaches its bound.
    let mut full = OnlineEstimator::new(EstimatorConfig {
        rls: RlsConfig::Full(RecursiveRlsConfig {
            common: CommonConfig {
                trace_bound: 100.0,
                ..CommonConfig::default()
            },
            ..RecursiveRlsConfig::default()
        }),
        ..EstimatorConfig::default()
    })
    .unwrap();
    for _ in 0..500 {
        out = full.update(Sample::new(1.0, dry.mu(1.0)));
    }
    assert!(out.health.covariance_at_bound && out.health.insufficient_excitation);
}

/// The measured path: wheel-side reconstruction from a plant-consistent
/// trajectory (slip sweeping 0.2–3 m/s at 0.25 Hz on the dry curve, the train
/// braking at the adhesion it gets), then the estimator on its samples, in
/// both precisions with the same limits.
fn measured_path_finds_the_optimum<T: Float>() {
    let curve = Preset::Dry.curve::<f64>();
    let mut estimator =
        OnlineEstimator::<T>::new(EstimatorConfig::default()).expect("default config");
    let (m, j, r, g) = (8000.0, 240.0, 0.5, 9.81);
    let w = 0.5 * core::f64::consts::PI;
    let mut out = *estimator.output();
    let mut settled = 0;
    for k in 0..800 {
        let t = H * k as f64;
        let (vs, dvs) = (1.6 - 1.4 * libm::cos(w * t), 1.4 * w * libm::sin(w * t));
        let dv = -0.25 * g;
        let v = 30.0 + dv * t;
        let force = curve.mu(vs) * m * g;
        let input = MeasurementInput {
            vehicle_speed: T::from_f64(v),
            wheel_speed: T::from_f64((v - vs) / r),
            brake_torque: T::from_f64(force * r - j * (dv - dvs) / r),
            resistance_force: T::from_f64(-m * dv - force),
        };
        out = estimator.update_measured(&input);
        if k < 12 {
            assert_eq!(out.rls.status, antislip_estimator::UpdateStatus::NoSample);
        } else if k > 250 {
            settled = settled.max((rel(out.optimal_slip.to_f64(), 1.2099) * 1e4) as u32);
        }
    }
    println!(
        "{} measured path: worst error after 4 s {:.2} %",
        name::<T>(),
        f64::from(settled) / 100.0
    );
    assert!(rel(out.optimal_slip.to_f64(), 1.2099) < 0.05, "{out:?}");
    assert!(settled < 500, "{} {settled}", name::<T>());
}

#[test]
fn measured_path_finds_the_optimum_f64() {
    measured_path_finds_the_optimum::<f64>();
}

#[test]
fn measured_path_finds_the_optimum_f32() {
    measured_path_finds_the_optimum::<f32>();
}

#[test]
fn invalid_estimator_configs_are_refused() {
    let bad = EstimatorConfig {
        period: 0.01,
        ..EstimatorConfig::<f64>::default()
    };
    let e = OnlineEstimator::new(bad).unwrap_err().to_string();
    assert!(e.contains("measurement.period_s == period_s"), "{e}");
    let bad = EstimatorConfig {
        excitation_window: 2.0,
        ..EstimatorConfig::<f64>::default()
    };
    assert!(
        OnlineEstimator::new(bad)
            .unwrap_err()
            .to_string()
            .contains("excitation_window")
    );
}

/// The estimator's refusals are the core crates' one parameter error
/// (`antislip_numeric::ParameterError` with the estimator's owner word): a
/// range error names its key, a relation its requirement and its reason,
/// and the initial estimate the curve's own error under `rls.initial`.
#[test]
fn the_estimators_errors_are_the_shared_parameter_error() {
    use antislip_estimator::{ConfigError, InitialEstimate};
    let mut c = EstimatorConfig::<f64>::default();
    c.rls.common_mut().forgetting = 1.5;
    let e = c.validate().unwrap_err();
    assert_eq!(e.key(), Some("rls.forgetting"));
    assert!(
        e.to_string()
            .starts_with("estimator parameter `rls.forgetting` = 1.5 is out of range: it must be"),
        "{e}"
    );
    let mut c = EstimatorConfig::<f64>::default();
    c.rls.common_mut().mu_range = [0.5, 0.1];
    let e = c.validate().unwrap_err();
    assert_eq!(e.key(), None);
    assert_eq!(
        e.to_string(),
        "estimator parameters must satisfy rls.mu_range[0] < rls.mu_range[1] (the samples accepted lie between the two)"
    );
    let mut c = EstimatorConfig::<f64>::default();
    c.rls.common_mut().initial = InitialEstimate::Parameters([1.0, f64::NAN, 0.5, 1.0]);
    let e = c.validate().unwrap_err();
    assert!(matches!(e, ConfigError::InitialEstimate(_)), "{e:?}");
    assert_eq!(e.key(), Some("rls.initial"));
    assert!(
        e.to_string().starts_with("estimator initial estimate: "),
        "{e}"
    );
}

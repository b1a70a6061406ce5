//! RLS: recovery of the presets, the linear variant's exactness, noise,
//! rejection, the one-sided option, the covariance bound.
// Index loops read as the matrix formulas they check.
#![allow(clippy::needless_range_loop)]

use crate::common;

use antislip_estimator::{
    AdhesionCurve, BankRlsConfig, CommonConfig, DoubleExponential, Float, InitialEstimate, Preset,
    RecursiveRlsConfig, Rejection, Rls, RlsConfig, RlsVariant, Sample, UpdateStatus,
};
use common::{Gauss, name, positive_definite, rel, sample, triangle};

/// The preset to start from: dry for every other surface, wet-moving for
/// the dry ones (so no run starts at its truth).
fn start_for(preset: Preset) -> Preset {
    match preset {
        Preset::Dry | Preset::DryMoving => Preset::WetMoving,
        _ => Preset::Dry,
    }
}

/// Full extended RLS, noise-free, slip sweeping the rising part only
/// (triangle over [0.05, v*], 32 samples a cycle), 5000 samples (80 s).
/// Settings for this test: λ = 0.95, trace bound 1e6 (the rising part's
/// information has eigenvalues down to ~1e-8, so the poorly seen directions
/// need a large P to converge), the default projection (b ≥ 1.5 a keeps the
/// fit out of the degenerate valley b → a). Documented tolerance: every
/// parameter within 1e-8 relative.
#[test]
fn full_rls_recovers_every_preset_from_the_rising_part() {
    for preset in Preset::ALL {
        let truth = preset.curve::<f64>();
        let v_star = truth.peak().slip_velocity;
        let config = RlsConfig::Full(RecursiveRlsConfig {
            common: CommonConfig {
                forgetting: 0.95,
                trace_bound: 1e6,
                initial: InitialEstimate::Preset(start_for(preset)),
                ..CommonConfig::default()
            },
            ..RecursiveRlsConfig::default()
        });
        let mut rls = Rls::new(config).unwrap();
        for k in 0..5000 {
            let v = triangle(k, 32, 0.05, v_star);
            let d = rls.update(Sample::new(v, truth.mu(v)));
            assert_eq!(d.status, UpdateStatus::Accepted);
        }
        let (beta, want) = (rls.parameters(), truth.to_array());
        for i in 0..4 {
            assert!(
                rel(beta[i], want[i]) < 1e-8,
                "{preset}: β = {beta:?}, want {want:?}"
            );
        }
        assert!(rel(rls.curve().peak().slip_velocity, v_star) < 1e-9);
        let worst = (0..4).map(|i| rel(beta[i], want[i])).fold(0.0, f64::max);
        println!("{preset}: extended RLS worst relative parameter error {worst:.1e}");
    }
}

/// The linear variant (a, b fixed at Table 1's 0.54, 1.2) recovers Table 1's
/// c1, c2 to 1e-9 from noise-free samples of the rising part, default
/// settings otherwise (λ = 0.9), 500 samples.
#[test]
fn linear_rls_recovers_table_1_to_1e9() {
    for preset in [Preset::Dry, Preset::Wet, Preset::Ice] {
        let truth = preset.curve::<f64>();
        let config = RlsConfig::Linear(RecursiveRlsConfig {
            common: CommonConfig {
                initial: InitialEstimate::Preset(if preset == Preset::Dry {
                    Preset::Ice
                } else {
                    Preset::Dry
                }),
                ..CommonConfig::default()
            },
            ..RecursiveRlsConfig::default()
        });
        let mut rls = Rls::new(config).unwrap();
        for k in 0..500 {
            let v = triangle(k, 32, 0.05, 1.21);
            let _ = rls.update(Sample::new(v, truth.mu(v)));
        }
        let beta = rls.parameters();
        assert!((beta[0] - truth.c1()).abs() < 1e-9, "{preset}: {beta:?}");
        assert!((beta[1] - truth.c2()).abs() < 1e-9, "{preset}: {beta:?}");
        assert_eq!(&beta[2..], &[0.54, 1.2]);
        let p = rls.covariance();
        assert!(positive_definite(&p, 2));
        assert_eq!(p[2], [0.0; 4]);
    }
}

/// The bank (default variant), noise-free, slip sweeping [0.05, 2 v*]:
/// the optimum within 1 % for every preset after 200 samples (measured:
/// 0.05–0.29 %, the grid refinement's error), in both precisions.
fn bank_finds_every_optimum_noise_free<T: Float>() {
    for preset in Preset::ALL {
        let truth = preset.curve::<f64>();
        let v_star = truth.peak().slip_velocity;
        let mut rls = Rls::<T>::new(RlsConfig::default()).expect("default config");
        for k in 0..200 {
            let v = triangle(k, 32, 0.05, 2.0 * v_star);
            let _ = rls.update(sample::<T>(v, truth.mu(v)));
        }
        let found = rls.curve().peak().slip_velocity.to_f64();
        println!(
            "{} {preset}: bank v* relative error {:.2e}",
            name::<T>(),
            rel(found, v_star)
        );
        assert!(
            rel(found, v_star) < 0.01,
            "{} {preset}: v* {found} vs {v_star}",
            name::<T>()
        );
    }
}

#[test]
fn bank_finds_every_optimum_noise_free_f64() {
    bank_finds_every_optimum_noise_free::<f64>();
}

#[test]
fn bank_finds_every_optimum_noise_free_f32() {
    bank_finds_every_optimum_noise_free::<f32>();
}

/// With noise (σ of μ̂ = 0.002, Gaussian, seeded) the estimated optimum
/// stays within 5 % of the true one, at every sample from the third to the
/// tenth second, for every preset, in both precisions (the same noise).
/// Excitation: slip sweeping [0.05, 2 v*] (a triangle of 32 samples,
/// 0.51 s). Settings: the default bank with λ = 0.995 (memory 3.2 s; the
/// default 0.95 trades noise for speed, and the ice curves' peak, 0.029, is
/// only 14 σ above zero).
fn noisy_optimum_within_5_percent<T: Float>() {
    for (n, preset) in Preset::ALL.into_iter().enumerate() {
        let truth = preset.curve::<f64>();
        let v_star = truth.peak().slip_velocity;
        let mut config = RlsConfig::default();
        config.common_mut().forgetting = T::from_f64(0.995);
        let mut rls = Rls::<T>::new(config).expect("valid config");
        let mut noise = Gauss::new(100 + n as u64);
        let mut worst: f64 = 0.0;
        for k in 0..625 {
            let v = triangle(k, 32, 0.05, 2.0 * v_star);
            let _ = rls.update(sample::<T>(v, truth.mu(v) + 0.002 * noise.sample()));
            if k >= 188 {
                worst = worst.max(rel(rls.curve().peak().slip_velocity.to_f64(), v_star));
            }
        }
        println!(
            "{} {preset}: worst relative error of v* with noise {worst:.4}",
            name::<T>()
        );
        assert!(
            worst < 0.05,
            "{} {preset}: worst relative error {worst}",
            name::<T>()
        );
    }
}

#[test]
fn noisy_optimum_within_5_percent_f64() {
    noisy_optimum_within_5_percent::<f64>();
}

#[test]
fn noisy_optimum_within_5_percent_f32() {
    noisy_optimum_within_5_percent::<f32>();
}

#[test]
fn bad_samples_are_rejected_counted_and_harmless() {
    for variant in [RlsVariant::Full, RlsVariant::Linear, RlsVariant::Bank] {
        let mut rls = Rls::<f64>::new(RlsConfig::of_variant(variant)).unwrap();
        assert_eq!(rls.variant(), variant);
        let truth = Preset::Wet.curve::<f64>();
        for k in 0..50 {
            let v = triangle(k, 16, 0.1, 2.0);
            let _ = rls.update(Sample::new(v, truth.mu(v)));
        }
        let (beta, p) = (rls.parameters(), rls.covariance());
        let cases = [
            (Sample::new(f64::NAN, 0.1), Rejection::NotFinite),
            (Sample::new(1.0, f64::INFINITY), Rejection::NotFinite),
            (Sample::new(-0.5, 0.1), Rejection::SlipOutOfRange),
            (Sample::new(50.0, 0.1), Rejection::SlipOutOfRange),
            (Sample::new(1.0, 3.0), Rejection::MuOutOfRange),
            (Sample::new(1.0, -0.5), Rejection::MuOutOfRange),
            (Sample::new(1.0, 0.9), Rejection::PriorErrorTooLarge),
        ];
        for (i, (sample, reason)) in cases.into_iter().enumerate() {
            let d = rls.update(sample);
            assert_eq!(
                d.status,
                UpdateStatus::Rejected(reason),
                "{variant:?} {sample:?}"
            );
            assert_eq!(d.rejected, i as u32 + 1);
            assert_eq!(rls.parameters(), beta);
            assert_eq!(rls.covariance(), p);
        }
        let counts = rls.rejections();
        assert_eq!(counts.not_finite, 2);
        assert_eq!(counts.slip_out_of_range, 2);
        assert_eq!(counts.mu_out_of_range, 2);
        assert_eq!(counts.prior_error_too_large, 1);
        assert_eq!(counts.total(), 7);
        assert_eq!(rls.accepted(), 50);
    }
}

/// The paper's one-sided prior error (18): after dry → wet (adhesion
/// drops, every prior error is negative) the estimate cannot move at all;
/// with the two-sided error (default) it follows.
#[test]
fn one_sided_error_cannot_follow_a_drop() {
    let wet = Preset::Wet.curve::<f64>();
    for (one_sided, moved) in [(true, false), (false, true)] {
        let mut rls = Rls::new(RlsConfig::Full(RecursiveRlsConfig {
            one_sided_error: one_sided,
            ..RecursiveRlsConfig::default()
        }))
        .unwrap();
        for k in 0..200 {
            let v = triangle(k, 32, 0.05, 2.5);
            let _ = rls.update(Sample::new(v, wet.mu(v)));
        }
        let peak = rls.curve().peak().mu;
        assert_eq!(peak < 0.2, moved, "one-sided {one_sided}: peak {peak}");
    }
}

/// A slip held still (no excitation) with λ < 1: P grows until the trace
/// bound holds it, and stays symmetric positive definite.
#[test]
fn covariance_stops_at_the_trace_bound_without_excitation() {
    let dry = Preset::Dry.curve::<f64>();
    let mut rls = Rls::new(RlsConfig::Full(RecursiveRlsConfig {
        common: CommonConfig {
            trace_bound: 50.0,
            ..CommonConfig::default()
        },
        ..RecursiveRlsConfig::default()
    }))
    .unwrap();
    let mut clipped = 0;
    for _ in 0..2000 {
        let d = rls.update(Sample::new(1.2, dry.mu(1.2)));
        clipped += usize::from(d.covariance_clipped);
        assert!(d.covariance_trace <= 50.0 * (1.0 + 1e-12));
    }
    assert!(clipped > 1900, "clipped {clipped}");
    let p = rls.covariance();
    assert!(positive_definite(&p, 4));
    for i in 0..4 {
        for j in 0..4 {
            assert_eq!(p[i][j], p[j][i]);
        }
    }
    // β never left the truth: the samples agree with it.
    assert_eq!(rls.parameters(), dry.to_array());
}

/// Projection: any finite β lands in the physical set, and a physical β is
/// left alone.
#[test]
fn projection_makes_any_finite_beta_physical() {
    let projection = antislip_estimator::Projection::<f64>::default();
    let mut gauss = Gauss::new(5);
    for _ in 0..10_000 {
        let mut beta = [0.0; 4].map(|_| gauss.sample() * 20.0);
        projection.apply(&mut beta);
        assert!(projection.contains(&beta), "{beta:?}");
        assert!(DoubleExponential::from_array(beta).is_ok());
        let again = beta;
        assert!(!projection.apply(&mut beta) || beta == again);
    }
    for preset in Preset::ALL {
        let mut beta = preset.curve::<f64>().to_array();
        assert!(!projection.apply(&mut beta), "{preset}");
    }
}

#[test]
fn invalid_configs_name_the_parameter() {
    let bad = [
        (
            {
                let mut c = RlsConfig::default();
                c.common_mut().forgetting = 1.5;
                c
            },
            "rls.forgetting",
        ),
        (
            {
                let mut c = RlsConfig::of_variant(RlsVariant::Full);
                c.common_mut().trace_bound = -1.0;
                c
            },
            "rls.trace_bound",
        ),
        (
            {
                let mut c = RlsConfig::default();
                c.common_mut().initial = InitialEstimate::Parameters([1.0, 1.0, 1.2, 0.54]);
                c
            },
            "initial",
        ),
        (
            RlsConfig::Linear(RecursiveRlsConfig {
                regularisation: [1.0, 0.0, 1.0, 1.0],
                ..RecursiveRlsConfig::default()
            }),
            "rls.regularisation[1]",
        ),
        (
            RlsConfig::Bank(BankRlsConfig {
                bank: antislip_estimator::BankConfig {
                    ridge: 0.0,
                    ..Default::default()
                },
                ..BankRlsConfig::default()
            }),
            "rls.bank.ridge",
        ),
        (
            RlsConfig::Bank(BankRlsConfig {
                change_samples: 9,
                ..BankRlsConfig::default()
            }),
            "rls.change_samples",
        ),
    ];
    for (config, name) in bad {
        let err = Rls::<f64>::new(config).unwrap_err();
        let text = err.to_string();
        assert!(text.contains(name), "{text}");
    }
}

/// Samples held at one slip (the controller at the optimum, no noise) say
/// nothing about the shape, so they must not move the estimate, in either
/// precision, for 6.4 s (400 periods, 20 memories of λ = 0.95). Two faults
/// this caught: the f32 bank's ridge came from the f32 trace bound (2e-3
/// against f64's 2e-6; the f32 optimum walked from 1.21 to below 1 m/s
/// within a second), and the ridge pulled towards c = 0 (the f64 optimum
/// fell to 0.003 m/s after 4 s, as the fading information let the
/// minimum-norm fit take over). The f32 bank computes in f32 with the same
/// formulation, so its estimate must also follow the f64 one (measured:
/// 2.9e-4 m/s apart at worst, after 5 s of held slip, when the shape's
/// information has faded by 1e-7; 3.0e-4 when the f32 bank computed in
/// f64).
#[test]
fn held_slip_keeps_the_estimate_in_both_precisions() {
    let truth = Preset::Dry.curve::<f64>();
    let v_star = truth.peak().slip_velocity;
    let mut rls64 = Rls::<f64>::new(RlsConfig::default()).unwrap();
    let mut rls32 = Rls::<f32>::new(RlsConfig::default()).unwrap();
    let mut worst = 0.0_f64;
    for k in 0..400 {
        // An approach from zero slip, then the slip held at the optimum.
        let v = if k < 8 {
            v_star * f64::from(k) / 8.0
        } else {
            v_star
        };
        let mu = truth.mu(v);
        let _ = rls64.update(Sample::new(v, mu));
        let _ = rls32.update(Sample::new(v as f32, mu as f32));
        if k >= 8 {
            let a = rls64.curve().peak().slip_velocity;
            let b = f64::from(rls32.curve().peak().slip_velocity);
            worst = worst.max((a - b).abs());
            // Both hold the optimum: the held samples cannot move it.
            assert!((a - v_star).abs() < 0.02 * v_star, "f64 optimum {a} at {k}");
            assert!((b - v_star).abs() < 0.02 * v_star, "f32 optimum {b} at {k}");
        }
    }
    println!("held slip: f32 and f64 optima at most {worst:.1e} m/s apart");
    assert!(worst < 1e-3, "f32 and f64 optima {worst} m/s apart");
}

/// A run from rest starts with a sample at zero slip. Every curve has
/// μ(0) = 0, so it says nothing about the shape: the bank keeps β₀ (it
/// used to take the grid's first shape, optimum 9.8 m/s, for one period).
#[test]
fn a_sample_at_zero_slip_leaves_the_initial_estimate() {
    let mut rls = Rls::<f64>::new(RlsConfig::default()).unwrap();
    let start = rls.parameters();
    let d = rls.update(Sample::new(0.0, 0.0));
    assert_eq!(d.status, UpdateStatus::Accepted);
    assert_eq!(rls.parameters(), start);
    let v = rls.curve().peak().slip_velocity;
    assert!(
        (v - Preset::Dry.curve::<f64>().peak().slip_velocity).abs() < 1e-12,
        "{v}"
    );
    // The next sample is learnt from as usual.
    let truth = Preset::Wet.curve::<f64>();
    let d = rls.update(Sample::new(0.4, truth.mu(0.4)));
    assert_eq!(d.status, UpdateStatus::Accepted);
    assert_ne!(rls.parameters(), start);
}

/// The largest grid the bank holds (40 rates, ratio steps 1 to 8: 276
/// candidates) runs in both precisions, and its estimate stays physical.
fn largest_grid_runs<T: Float>() {
    let mut config = BankRlsConfig::<T>::default();
    config.common.projection.rate_ratio = T::from_f64(1.1);
    config.bank.ratio_steps = [1, 8];
    assert_eq!(config.bank.rates(), antislip_estimator::BANK_RATES);
    let projection = config.common.projection;
    let mut rls = Rls::new(RlsConfig::Bank(config)).expect("the largest grid is valid");
    let truth = Preset::WetMoving.curve::<f64>();
    for k in 0..300 {
        let v = triangle(k, 32, 0.05, 3.2);
        let d = rls.update(sample::<T>(v, truth.mu(v)));
        assert_eq!(d.status, UpdateStatus::Accepted, "{}", name::<T>());
        assert!(projection.contains(&rls.parameters()), "{}", name::<T>());
    }
    let found = rls.curve().peak().slip_velocity.to_f64();
    assert!(rel(found, 1.6131) < 0.05, "{}: {found}", name::<T>());
}

#[test]
fn largest_grid_runs_in_both_precisions() {
    largest_grid_runs::<f64>();
    largest_grid_runs::<f32>();
}

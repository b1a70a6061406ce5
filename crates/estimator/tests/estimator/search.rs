//! Optimum searchers: DE against the closed form, determinism, (22), the
//! warm-started DE, golden-section, Brent, bounds.
// Index loops read as the matrix formulas they check.
#![allow(clippy::needless_range_loop)]

use crate::common;

use antislip_estimator::{
    AdhesionCurve, BracketConfig, Brent, ClosedForm, ClosedFormConfig, DeConfig,
    DifferentialEvolution, DoubleExponential, GoldenSection, OptimumSearch, Preset, Searcher,
    SearcherConfig, SearcherKind, mutation_factor,
};
use common::Gauss;

/// A random valid parameter set whose peak lies in [0.05, 9] m/s and is
/// not flatter than |μ''(v*)| ≥ 1e-3 (so the optimum is defined to 1e-6
/// in f64): c1 ∈ [0.05, 1.5], c2/c1 ∈ [1, 1.3], a ∈ [0.05, 3], b/a ∈
/// [1.3, 5].
fn random_curve(g: &mut Gauss) -> DoubleExponential<f64> {
    loop {
        let c1 = g.uniform(0.05, 1.5);
        let c2 = c1 * g.uniform(1.0, 1.3);
        let a = g.uniform(0.05, 3.0);
        let b = a * g.uniform(1.3, 5.0);
        let Ok(curve) = DoubleExponential::new(c1, c2, a, b) else {
            continue;
        };
        let v = curve.peak().slip_velocity;
        let curvature = c1 * a * a * Real::exp(-a * v) - c2 * b * b * Real::exp(-b * v);
        if (0.05..=9.0).contains(&v) && curvature.abs() >= 1e-3 {
            return curve;
        }
    }
}

use antislip_estimator::Real;

#[test]
fn paper_de_finds_the_closed_form_optimum_to_1e6() {
    let mut g = Gauss::new(2020);
    let mut de = DifferentialEvolution::new(DeConfig::paper()).unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let curve = random_curve(&mut g);
        let truth = curve.peak();
        let found = de.search(&curve);
        assert_eq!(found.evaluations, 50 * 301);
        assert_eq!(found.iterations, 300);
        worst = worst.max((found.slip_velocity - truth.slip_velocity).abs());
        assert!(
            (found.slip_velocity - truth.slip_velocity).abs() < 1e-6,
            "{curve:?}: {} vs {}",
            found.slip_velocity,
            truth.slip_velocity
        );
        assert!(found.mu <= truth.mu + 1e-15 && truth.mu - found.mu < 1e-12);
    }
    println!("worst |Δv*| of the paper DE over 200 random curves: {worst:.2e} m/s");
}

#[test]
fn same_seed_same_bits_other_seed_other_bits() {
    let curve = Preset::WetMoving.curve::<f64>();
    let run = |seed: u64| {
        let mut de = DifferentialEvolution::new(DeConfig {
            seed,
            ..DeConfig::paper()
        })
        .unwrap();
        let a = de.search(&curve);
        let b = de.search(&curve); // the stream continues
        let population: Vec<u64> = de.population().iter().map(|x| x.to_bits()).collect();
        (
            a.slip_velocity.to_bits(),
            b.slip_velocity.to_bits(),
            population,
        )
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7).2, run(8).2);
    // Reset restarts the stream.
    let mut de = DifferentialEvolution::new(DeConfig::paper()).unwrap();
    let first = de.search(&curve);
    de.reset();
    assert_eq!(de.search(&curve), first);
}

/// Golden bits: the paper DE with the default seed (2020) on the dry curve.
/// The generator is integer-only and μ uses libm, so these bits are the same
/// on every platform (the firmware checks them on a Cortex-M4F); if they
/// change, the algorithm changed.
#[test]
fn paper_de_golden_bits() {
    let mut de = DifferentialEvolution::new(DeConfig::paper()).unwrap();
    let found = de.search(&Preset::Dry.curve::<f64>());
    let closed = Preset::Dry.curve::<f64>().peak().slip_velocity;
    assert!((found.slip_velocity - closed).abs() < 1e-7);
    println!(
        "golden: {:#018x} {:#018x}",
        found.slip_velocity.to_bits(),
        found.mu.to_bits()
    );
    assert_eq!(found.slip_velocity.to_bits(), GOLDEN_SLIP);
    assert_eq!(found.mu.to_bits(), GOLDEN_MU);
}
const GOLDEN_SLIP: u64 = 0x3ff3_5b96_4bb3_9427;
const GOLDEN_MU: u64 = 0x3fd2_50a5_4a1e_d3c8;

#[test]
fn mutation_factor_matches_equation_22() {
    for f0 in [0.3, 0.5, 0.9_f64] {
        for gm in [1_u32, 10, 300, 1000] {
            let want_first = 2.0 * f0;
            let want_last = f0 * libm::pow(2.0, Real::exp(1.0 - f64::from(gm)));
            assert!((mutation_factor(f0, 1, gm) - want_first).abs() <= 4.0 * f64::EPSILON);
            assert!((mutation_factor(f0, gm, gm) - want_last).abs() <= 4.0 * f64::EPSILON);
            // Monotone non-increasing in between.
            let mut last = f64::INFINITY;
            for g in 1..=gm {
                let f = mutation_factor(f0, g, gm);
                assert!(f <= last && f >= f0);
                last = f;
            }
        }
    }
    // At the paper's G_m = 300: F(300) = F0·2^(e^(−299)), F0 to the last bit.
    assert_eq!(mutation_factor(0.5_f64, 300, 300), 0.5);
}

/// The fast DE (warm start, early stop, 16 members) on a curve that drifts
/// as an RLS estimate does (the optimum moves up to ±2 % between periods,
/// with a surface change every 100 periods): the same 1e-6 accuracy as the
/// paper's DE, with a tenth of its evaluations or less.
#[test]
fn warm_early_stopped_de_keeps_the_accuracy() {
    let mut g = Gauss::new(3);
    let mut de = DifferentialEvolution::new(DeConfig::fast()).unwrap();
    let mut evaluations = 0_u64;
    let mut curve = Preset::Dry.curve::<f64>();
    let mut worst: f64 = 0.0;
    let periods = 1000;
    for k in 0..periods {
        if k % 100 == 0 {
            curve = random_curve(&mut g);
        }
        let beta = curve.to_array();
        let wiggle = [
            g.uniform(-0.01, 0.01),
            g.uniform(-0.01, 0.01),
            g.uniform(-0.01, 0.01),
        ];
        let next = DoubleExponential::new(
            beta[0] * (1.0 + wiggle[0]),
            beta[1],
            beta[2] * (1.0 + wiggle[1]),
            beta[3] * (1.0 + wiggle[2]),
        );
        if let Ok(next) = next
            && (0.05..=9.0).contains(&next.peak().slip_velocity)
        {
            curve = next;
        }
        let found = de.search(&curve);
        evaluations += u64::from(found.evaluations);
        let truth = curve.peak().slip_velocity;
        worst = worst.max((found.slip_velocity - truth).abs());
        assert!(
            (found.slip_velocity - truth).abs() < 1e-6,
            "period {k}: {} vs {truth} ({found:?})",
            found.slip_velocity
        );
    }
    let mean = evaluations as f64 / f64::from(periods);
    println!("fast DE: {mean:.0} evaluations per search on average, worst |Δv*| {worst:.1e} m/s");
    assert!(mean < 1505.0, "{mean}");
}

#[test]
fn bracketing_searchers_and_closed_form_agree() {
    let mut g = Gauss::new(11);
    let mut golden = GoldenSection::new(BracketConfig::default()).unwrap();
    let mut brent = Brent::new(BracketConfig::default()).unwrap();
    let mut closed = ClosedForm::new(ClosedFormConfig::default()).unwrap();
    for _ in 0..1000 {
        let curve = random_curve(&mut g);
        let truth = curve.peak();
        for (name, found) in [
            ("golden", golden.search(&curve)),
            ("brent", brent.search(&curve)),
            ("closed", closed.search(&curve)),
        ] {
            assert!(
                (found.slip_velocity - truth.slip_velocity).abs() < 1e-6,
                "{name}: {} vs {}",
                found.slip_velocity,
                truth.slip_velocity
            );
            assert!(found.converged, "{name}");
            assert!((found.mu - curve.mu(found.slip_velocity)).abs() < 1e-15);
        }
        assert!(brent.search(&curve).evaluations < golden.search(&curve).evaluations);
    }
}

/// A peak outside the bounds: every searcher returns (close to) the nearer
/// bound, never a point outside.
#[test]
fn optimum_beyond_the_bounds_gives_the_bound() {
    let curve = Preset::Dry.curve::<f64>(); // v* = 1.21
    for bounds in [[0.01, 0.5], [2.0, 10.0]] {
        let want = if bounds[1] < 1.21 {
            bounds[1]
        } else {
            bounds[0]
        };
        let configs = [
            SearcherConfig::DifferentialEvolution(DeConfig {
                bounds,
                ..DeConfig::paper()
            }),
            SearcherConfig::GoldenSection(BracketConfig {
                bounds,
                ..BracketConfig::default()
            }),
            SearcherConfig::Brent(BracketConfig {
                bounds,
                ..BracketConfig::default()
            }),
            SearcherConfig::ClosedForm(ClosedFormConfig { bounds }),
        ];
        for config in configs {
            let mut searcher = Searcher::new(&config).unwrap();
            let found = searcher.search(&curve);
            assert!(
                (bounds[0]..=bounds[1]).contains(&found.slip_velocity),
                "{:?}",
                config.kind()
            );
            assert!(
                (found.slip_velocity - want).abs() < 1e-6,
                "{:?}: {} vs {want}",
                config.kind(),
                found.slip_velocity
            );
        }
    }
}

#[test]
fn searcher_kinds_and_configs_line_up() {
    for kind in [
        SearcherKind::DifferentialEvolution,
        SearcherKind::GoldenSection,
        SearcherKind::Brent,
        SearcherKind::ClosedForm,
    ] {
        let config = SearcherConfig::<f64>::of_kind(kind);
        assert_eq!(config.kind(), kind);
        let searcher = Searcher::new(&config).unwrap();
        assert_eq!(searcher.kind(), kind);
    }
    assert_eq!(SearcherKind::ClosedForm.name(), "closed-form");
    assert!(
        DifferentialEvolution::<f64>::new(DeConfig {
            population: 65,
            ..DeConfig::paper()
        })
        .unwrap_err()
        .to_string()
        .contains("searcher.population")
    );
    assert!(
        DifferentialEvolution::<f64>::new(DeConfig {
            crossover: 1.5,
            ..DeConfig::paper()
        })
        .is_err()
    );
    assert!(
        GoldenSection::<f64>::new(BracketConfig {
            bounds: [1.0, 1.0],
            ..BracketConfig::default()
        })
        .is_err()
    );
}

/// f32: every searcher within the f32 resolution of a smooth peak.
#[test]
fn f32_searchers_find_the_wet_optimum() {
    let curve = Preset::WetMoving.curve::<f32>();
    let truth = curve.peak().slip_velocity;
    for kind in [
        SearcherKind::DifferentialEvolution,
        SearcherKind::GoldenSection,
        SearcherKind::Brent,
        SearcherKind::ClosedForm,
    ] {
        let mut s = Searcher::<f32>::new(&SearcherConfig::of_kind(kind)).unwrap();
        let found = s.search(&curve);
        assert!(
            (found.slip_velocity - truth).abs() < 2e-3,
            "{kind:?}: {}",
            found.slip_velocity
        );
    }
}

//! The configs as a TOML `[estimator]` table fills them (feature `serde`).

use antislip_estimator::{
    EstimatorConfig, InitialEstimate, MeasurementSide, OnlineEstimator, Preset, RlsVariant,
    SearcherConfig, SearcherKind,
};

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    estimator: EstimatorConfig<f64>,
}

fn parse(text: &str) -> Result<EstimatorConfig<f64>, toml::de::Error> {
    toml::from_str::<File>(text).map(|f| f.estimator)
}

#[test]
fn empty_table_is_the_default() {
    assert_eq!(parse("[estimator]\n").unwrap(), EstimatorConfig::default());
}

#[test]
fn full_table() {
    let config = parse(
        r#"
        [estimator]
        period_s = 0.016
        excitation_window_s = 0.4
        min_slip_spread_m_s = 0.2

        [estimator.measurement]
        side = "body"
        cutoff_frequency_hz = 4.0
        average_over_period = true

        [estimator.rls]
        variant = "full"
        forgetting = 0.97
        initial = "wet-moving"
        slip_range_m_s = [0.0, 8.0]
        projection = { rate_ratio = 1.3 }

        [estimator.searcher]
        kind = "de"
        warm_start = true
        spread_tolerance_m_s = 1e-7
        population = 16
        "#,
    )
    .unwrap();
    assert_eq!(config.measurement.side, MeasurementSide::Body);
    assert_eq!(config.measurement.cutoff_frequency, 4.0);
    assert!(config.measurement.average_over_period);
    assert_eq!(config.measurement.mass, 8000.0);
    assert_eq!(config.rls.variant, RlsVariant::Full);
    assert_eq!(
        config.rls.initial,
        InitialEstimate::Preset(Preset::WetMoving)
    );
    assert_eq!(config.rls.projection.rate_ratio, 1.3);
    assert_eq!(config.rls.projection.rise_ratio, 1.01);
    let SearcherConfig::DifferentialEvolution(de) = config.searcher else {
        panic!("{:?}", config.searcher);
    };
    assert!(de.warm_start && de.population == 16 && de.spread_tolerance == Some(1e-7));
    assert_eq!(de.generations, 300);
    OnlineEstimator::new(config).unwrap();
}

#[test]
fn explicit_initial_and_other_searchers() {
    let config = parse(
        r#"
        [estimator.rls]
        initial = [0.5, 0.5, 0.4, 1.0]
        variant = "bank"
        bank = { rate_step = 1.2, ratio_steps = [3, 5] }
        [estimator.searcher]
        kind = "brent"
        tolerance_m_s = 1e-9
        "#,
    )
    .unwrap();
    assert_eq!(
        config.rls.initial,
        InitialEstimate::Parameters([0.5, 0.5, 0.4, 1.0])
    );
    assert_eq!(config.searcher.kind(), SearcherKind::Brent);
    OnlineEstimator::new(config).unwrap();
    for (kind, name) in [
        ("golden", SearcherKind::GoldenSection),
        ("closed-form", SearcherKind::ClosedForm),
    ] {
        let c = parse(&format!("[estimator.searcher]\nkind = \"{kind}\"\n")).unwrap();
        assert_eq!(c.searcher.kind(), name);
    }
}

#[test]
fn unknown_fields_are_errors() {
    for text in [
        "[estimator]\nperiood = 0.016\n",
        "[estimator.rls]\nforgeting = 0.9\n",
        "[estimator.measurement]\ncutoff = 5.0\n",
        "[estimator.searcher]\nkind = \"de\"\npopulaton = 10\n",
        "[estimator.searcher]\nkind = \"newton\"\n",
        "[estimator.rls]\ninitial = \"sand\"\n",
    ] {
        let e = parse(text).unwrap_err();
        println!("{e}");
    }
}

/// `average_over_period` takes a boolean and nothing else; left out, it is
/// off (the paper's sampling).
#[test]
fn average_over_period_is_a_boolean() {
    assert!(
        !parse("[estimator.measurement]\n")
            .unwrap()
            .measurement
            .average_over_period
    );
    for text in ["1", "\"yes\"", "1.0"] {
        let e = parse(&format!(
            "[estimator.measurement]\naverage_over_period = {text}\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("bool"), "{text}: {e}");
    }
}

#[test]
fn outputs_serialise() {
    let mut estimator = OnlineEstimator::<f64>::new(EstimatorConfig::default()).unwrap();
    let out = estimator.update(antislip_estimator::Sample::new(1.0, 0.2));
    let text = toml::to_string(&out).unwrap();
    assert!(text.contains("optimal_slip") && text.contains("[rls]") && text.contains("status"));
}

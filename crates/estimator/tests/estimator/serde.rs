//! The configs as a TOML `[estimator]` table fills them (feature `serde`).

use antislip_estimator::{
    EstimatorConfig, InitialEstimate, MeasurementSide, OnlineEstimator, Preset, RlsConfig,
    RlsVariant, SearcherConfig, SearcherKind,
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
    assert_eq!(config.rls.variant(), RlsVariant::Full);
    assert_eq!(
        config.rls.common().initial,
        InitialEstimate::Preset(Preset::WetMoving)
    );
    assert_eq!(config.rls.common().projection.rate_ratio, 1.3);
    assert_eq!(config.rls.common().projection.rise_ratio, 1.01);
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
        config.rls.common().initial,
        InitialEstimate::Parameters([0.5, 0.5, 0.4, 1.0])
    );
    let RlsConfig::Bank(bank) = config.rls else {
        panic!("{:?}", config.rls);
    };
    assert_eq!((bank.bank.rate_step, bank.bank.ratio_steps), (1.2, [3, 5]));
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

/// Every key of today's flat `[estimator.rls]` table loads into its
/// variant's configuration, without `variant` the bank's.
#[test]
fn flat_keys_fill_each_variant() {
    let common = "forgetting = 0.97\ninitial = \"wet\"\ntrace_bound = 500.0\n\
                  covariance_floor = 1e-4\nslip_range_m_s = [0.0, 8.0]\n\
                  mu_range = [-0.2, 0.9]\nmax_prior_error = 0.4\n\
                  projection = { rate_ratio = 1.3 }\n";
    let bank = parse(&format!(
        "[estimator.rls]\n{common}change_threshold = 0.03\nchange_samples = 4\n\
         bank = {{ ridge = 1e-5 }}\n"
    ))
    .unwrap()
    .rls;
    let RlsConfig::Bank(b) = bank else {
        panic!("{bank:?}");
    };
    assert_eq!(
        (b.change_threshold, b.change_samples, b.bank.ridge),
        (0.03, 4, 1e-5)
    );
    assert_eq!(b.bank.rate_step, 1.125);
    for (name, variant) in [("full", RlsVariant::Full), ("linear", RlsVariant::Linear)] {
        let rls = parse(&format!(
            "[estimator.rls]\nvariant = \"{name}\"\n{common}\
             regularisation = [1.0, 2.0, 3.0, 4.0]\none_sided_error = true\n"
        ))
        .unwrap()
        .rls;
        assert_eq!(rls.variant(), variant);
        let (RlsConfig::Full(r) | RlsConfig::Linear(r)) = rls else {
            panic!("{rls:?}");
        };
        assert_eq!(r.regularisation, [1.0, 2.0, 3.0, 4.0]);
        assert!(r.one_sided_error);
        // The shared keys, the same in both variants.
        assert_eq!(r.common, b.common);
    }
    let c = b.common;
    assert_eq!(
        (
            c.forgetting,
            c.trace_bound,
            c.covariance_floor,
            c.max_prior_error
        ),
        (0.97, 500.0, 1e-4, 0.4)
    );
    assert_eq!((c.slip_range, c.mu_range), ([0.0, 8.0], [-0.2, 0.9]));
    assert_eq!(c.initial, InitialEstimate::Preset(Preset::Wet));
    assert_eq!(c.projection.rate_ratio, 1.3);
}

/// A key of another variant is an error naming the key and the variant it
/// belongs to.
#[test]
fn keys_of_another_variant_are_errors() {
    for (text, key, belongs) in [
        (
            "variant = \"full\"\nchange_threshold = 0.1\n",
            "change_threshold",
            "\"bank\"",
        ),
        (
            "variant = \"linear\"\nchange_samples = 2\n",
            "change_samples",
            "\"bank\"",
        ),
        (
            "variant = \"full\"\nbank = { ridge = 1e-5 }\n",
            "bank",
            "\"bank\"",
        ),
        (
            "regularisation = [1.0, 1.0, 1.0, 1.0]\n",
            "regularisation",
            "\"full\"",
        ),
        (
            "variant = \"bank\"\none_sided_error = true\n",
            "one_sided_error",
            "\"linear\"",
        ),
    ] {
        let e = parse(&format!("[estimator.rls]\n{text}"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("`{key}` is not a setting of variant")) && e.contains(belongs),
            "{e}"
        );
    }
}

/// Each variant written as TOML reads back as itself, with only its own
/// keys written.
#[test]
fn each_variant_round_trips_with_its_own_keys() {
    for variant in [RlsVariant::Full, RlsVariant::Linear, RlsVariant::Bank] {
        let mut rls = RlsConfig::<f64>::of_variant(variant);
        rls.common_mut().forgetting = 0.9;
        rls.common_mut().initial = InitialEstimate::Parameters([0.5, 0.5, 0.4, 1.0]);
        match &mut rls {
            RlsConfig::Full(r) | RlsConfig::Linear(r) => r.regularisation[2] = 3.0,
            RlsConfig::Bank(b) => b.bank.ridge = 1e-5,
        }
        let config = EstimatorConfig {
            rls,
            ..EstimatorConfig::default()
        };
        let text = toml::to_string(&config).unwrap();
        let back: EstimatorConfig<f64> = toml::from_str(&text).unwrap();
        assert_eq!(back, config, "{text}");
        let bank_keys = ["change_threshold", "change_samples", "[rls.bank]"];
        let recursive_keys = ["regularisation", "one_sided_error"];
        let (own, other) = if variant == RlsVariant::Bank {
            (bank_keys.as_slice(), recursive_keys.as_slice())
        } else {
            (recursive_keys.as_slice(), bank_keys.as_slice())
        };
        assert!(
            text.contains(&format!("variant = \"{}\"", variant.name())),
            "{text}"
        );
        assert!(own.iter().all(|k| text.contains(k)), "{text}");
        assert!(!other.iter().any(|k| text.contains(k)), "{text}");
    }
}

//! A TOML `[reference_speed]` table fills the configuration (feature
//! `serde`): unknown keys are refused, missing ones keep their defaults,
//! and every key that is a quantity carries its SI unit.

use antislip_reference_speed::{
    EstimatorKind, Health, ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedInput,
    ReferenceSpeedOutput,
};

#[derive(Debug, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
struct File<T: num_traits::Float> {
    #[serde(bound(deserialize = "T: num_traits::Float + serde::Deserialize<'de>"))]
    reference_speed: ReferenceSpeedConfig<T>,
}

#[test]
fn a_partial_table_keeps_the_defaults() {
    let file: File<f64> = toml::from_str(
        r#"
        [reference_speed]
        kind = "fastest-axle"
        axle_count = 2
        d_max_m_s2 = 2.5
        [reference_speed.tacho]
        frozen_time_s = inf
        [reference_speed.kalman]
        axle_noise_m_s = 0.1
        "#,
    )
    .expect("parses");
    let c = file.reference_speed;
    let d = ReferenceSpeedConfig::<f64>::default();
    assert_eq!(c.kind, EstimatorKind::FastestAxle);
    assert_eq!((c.axle_count, c.d_max_m_s2), (2, 2.5));
    assert_eq!(c.tacho.frozen_time_s, f64::INFINITY);
    assert_eq!(c.tacho.low_reading_m_s, d.tacho.low_reading_m_s);
    assert_eq!(c.kalman.axle_noise_m_s, 0.1);
    assert_eq!(c.kalman.gate_sigma, d.kalman.gate_sigma);
    assert_eq!((c.period_s, c.a_max_m_s2), (d.period_s, d.a_max_m_s2));
    assert!(ReferenceSpeed::new(c).is_ok());
}

#[test]
fn unknown_keys_and_names_are_refused_by_name() {
    for (text, key) in [
        ("[reference_speed]\nd_max = 2.0\n", "d_max"),
        ("[reference_speed.kalman]\naxle_noise = 0.1\n", "axle_noise"),
        (
            "[reference_speed.tacho]\nfrozen_time = 0.1\n",
            "frozen_time",
        ),
        ("[reference_speed]\nkind = \"ideal\"\n", "ideal"),
    ] {
        let err = toml::from_str::<File<f64>>(text).expect_err(key);
        assert!(err.to_string().contains(key), "{err}");
    }
}

#[test]
fn the_default_round_trips_in_both_precisions() {
    let c = ReferenceSpeedConfig::<f64>::default();
    let text = toml::to_string(&File { reference_speed: c }).expect("serialises");
    assert!(text.contains("kind = \"kalman\""), "{text}");
    let back: File<f64> = toml::from_str(&text).expect("parses");
    assert_eq!(back.reference_speed, c);
    let c = ReferenceSpeedConfig::<f32>::with_kind(EstimatorKind::FastestAxle, 8);
    let text = toml::to_string(&File { reference_speed: c }).expect("serialises");
    let back: File<f32> = toml::from_str(&text).expect("parses");
    assert_eq!(back.reference_speed, c);
}

/// Every leaf key of the configuration, with the unit its name ends in.
#[test]
fn every_quantity_key_carries_its_unit() {
    let c = ReferenceSpeedConfig::<f64>::default();
    let table: toml::Table =
        toml::from_str(&toml::to_string(&c).expect("serialises")).expect("parses");
    // SI suffixes, and σ for quantities counted in standard deviations
    let units = [
        "_s",
        "_m_s",
        "_m_s2",
        "_m2_s3",
        "_m_s2_per_sqrt_s",
        "_m_s2_per_sqrt_m",
        "_sigma",
    ];
    let dimensionless = [
        "kind",
        "axle_count",
        "gate_fraction",
        "rejoin_fraction",
        "fallback_deceleration_ratio",
    ];
    let mut leaves = Vec::new();
    fn walk(prefix: &str, t: &toml::Table, out: &mut Vec<String>) {
        for (k, v) in t {
            match v {
                toml::Value::Table(inner) => walk(&format!("{prefix}{k}."), inner, out),
                _ => out.push(format!("{prefix}{k}")),
            }
        }
    }
    walk("", &table, &mut leaves);
    for key in &leaves {
        let leaf = key.rsplit('.').next().expect("a name");
        assert!(
            dimensionless.contains(&leaf) || units.iter().any(|u| leaf.ends_with(u)),
            "`{key}` has no unit suffix"
        );
    }
    // 37 float parameters (each tested in tests/config.rs) + kind + axle_count
    assert_eq!(leaves.len(), 39, "{leaves:?}");
}

#[test]
fn inputs_and_outputs_serialise() {
    let input = ReferenceSpeedInput {
        acceleration_m_s2: Some(-1.0),
        gradient: Some(0.03),
        held_axles: 0b10,
        ..ReferenceSpeedInput::axles(&[10.0, 10.1])
    };
    let text = toml::to_string(&input).expect("serialises");
    let back: ReferenceSpeedInput<f64> = toml::from_str(&text).expect("parses");
    assert_eq!(back.held_axles, 0b10);
    // written before the field existed: none held
    let old = text.replace("held_axles = 2\n", "");
    assert_ne!(old, text);
    let back_old: ReferenceSpeedInput<f64> = toml::from_str(&old).expect("parses");
    assert_eq!(back_old.held_axles, 0);
    assert_eq!(back.acceleration_m_s2, Some(-1.0));
    assert_eq!(back.gradient, Some(0.03));
    assert_eq!(back.ground_speed_m_s, None);
    assert_eq!(&back.axle_speeds_m_s[..2], &[10.0, 10.1]);
    assert!(back.axle_speeds_m_s[2..].iter().all(|v| v.is_nan()));

    let mut e = ReferenceSpeed::new(ReferenceSpeedConfig::<f64>::default()).expect("valid");
    let out = e.update(&input);
    let text = toml::to_string(&out).expect("serialises");
    assert!(
        text.contains("speed_m_s") && text.contains("variance_m2_s2"),
        "{text}"
    );
    // flags are logged as integers
    let back: ReferenceSpeedOutput<f64> = toml::from_str(&text).expect("parses");
    assert_eq!(back, out);
    let value: toml::Table = toml::from_str(&text).expect("parses");
    let health = u16::try_from(value["health"].as_integer().expect("an integer")).expect("u16");
    assert_eq!(Health::from_bits_truncate(health), out.health);
}

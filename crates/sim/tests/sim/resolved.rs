//! `Scenario::resolved_toml` (`antislip check --resolved`): every shipped
//! scenario, written with its defaults filled in and read back, gives the
//! same settings, the same car brake control and the same axle units.

use antislip_sim::{Scenario, unit_config};

fn shipped() -> Vec<std::path::PathBuf> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .expect("the scenarios directory")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_shipped_scenario_reads_back_from_its_resolved_toml_as_itself() {
    let files = shipped();
    assert!(files.len() >= 15, "the shipped scenarios: {files:?}");
    for file in files {
        let original = Scenario::from_file(&file).expect("a shipped scenario is valid");
        let text = original.resolved_toml().expect("writes as TOML");
        let again = Scenario::from_toml(&text, "resolved.toml")
            .unwrap_or_else(|e| panic!("{}: the resolved TOML does not load: {e}", file.display()));
        let settings = |s: &Scenario| toml::Table::try_from(s.settings()).expect("a table");
        assert_eq!(settings(&again), settings(&original), "{}", file.display());
        assert_eq!(
            again.car(),
            original.car(),
            "{}: the car unit",
            file.display()
        );
        for i in 0..original.car().axle_count {
            assert_eq!(
                unit_config(&again, i),
                unit_config(&original, i),
                "{}: axle {i}'s unit",
                file.display()
            );
        }
        // Resolving is idempotent: nothing is left to fill in.
        assert_eq!(
            again.resolved_toml().expect("writes"),
            text,
            "{}",
            file.display()
        );
    }
}

#[test]
fn keys_that_follow_other_settings_are_left_out_and_named() {
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/metro-4-low-adhesion-kalman.toml"
    );
    let text = Scenario::from_file(file)
        .expect("valid")
        .resolved_toml()
        .expect("writes");
    let doc: toml::Table = text.parse().expect("TOML");
    assert!(
        doc.get("wheelset").is_none(),
        "[wheelset] is not read beside [vehicle]"
    );
    assert!(doc["controller"]["plant"].get("mass_kg").is_none());
    assert!(text.contains("#   controller.plant.mass_kg: each axle of [vehicle]"));
    // A key the file sets is written, even where it could follow.
    assert!(doc["vehicle"].get("mass_kg").is_some());
}

#[test]
fn an_acknowledged_warning_is_not_printed_but_listed_and_a_wrong_code_is_refused() {
    let base = "[track]\nsurface = [{ preset = \"dry\", start_s = 0.0 }]\n";
    let plain = Scenario::from_toml(base, "plain.toml").expect("valid");
    assert_eq!(plain.warnings().len(), 1, "the paper's k2 = 1.5 fails (48)");
    assert!(
        plain.warnings()[0].contains("Δ = 0.01189 m/s³"),
        "{:?}",
        plain.warnings()
    );
    assert!(plain.acknowledged_warnings().is_empty());
    let acknowledged = format!("acknowledged_warnings = [\"condition-48\"]\n{base}");
    let acknowledged = Scenario::from_toml(&acknowledged, "ack.toml").expect("valid");
    assert!(acknowledged.warnings().is_empty());
    assert_eq!(acknowledged.acknowledged_warnings(), plain.warnings());
    let wrong = format!("acknowledged_warnings = [\"condition-84\"]\n{base}");
    let e = Scenario::from_toml(&wrong, "wrong.toml")
        .expect_err("an unknown code")
        .to_string();
    assert!(
        e.contains("wrong.toml:1") && e.contains("acknowledged_warnings[0]"),
        "{e}"
    );
    assert!(e.contains("\"condition-48\", \"smc-chattering\""), "{e}");
}

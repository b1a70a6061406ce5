//! The shipped Foxglove layouts plot only fields the log has: the paper's
//! layout those of a one-axle run without a reference-speed estimator (so
//! it works on every log), the vehicle layout those of a four-axle run with
//! one.

use std::collections::BTreeSet;

use antislip_cli::log::Topic;
use serde_json::Value;

fn leaves(node: &Value, config: &Value, out: &mut Vec<String>) {
    match node {
        Value::String(id) => {
            out.push(id.clone());
            if id.starts_with("Tab!") {
                for tab in config[id]["tabs"].as_array().expect("a Tab panel has tabs") {
                    leaves(&tab["layout"], config, out);
                }
            }
        }
        Value::Object(split) => {
            assert!(matches!(
                split["direction"].as_str(),
                Some("row" | "column")
            ));
            leaves(&split["first"], config, out);
            leaves(&split["second"], config, out);
        }
        other => panic!("not a layout node: {other}"),
    }
}

/// What a layout plots: each Plot panel's paths (with its x-axis path).
struct Layout {
    plots: Vec<(String, Vec<String>)>,
}

/// Reads `layouts/{name}` and checks it against the topics of a run with
/// `axles` axles (and `/speed` if `speed`): every plotted path is a field
/// of a topic's schema, every raw-messages panel shows a topic, every
/// configured panel is placed. The first violation is the error.
fn check_layout(name: &str, axles: usize, speed: bool) -> Result<Layout, String> {
    let path = format!("{}/../../layouts/{name}", env!("CARGO_MANIFEST_DIR"));
    let layout: Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("a layout of JSON objects"))
            .expect("a layout of JSON objects");
    let config = &layout["configById"];
    let mut ids = Vec::new();
    leaves(&layout["layout"], config, &mut ids);
    let run = Topic::of_run(axles, speed);
    let known: BTreeSet<String> = run
        .iter()
        .flat_map(|t| {
            let schema = t.schema();
            let fields: Vec<String> = schema["properties"]
                .as_object()
                .expect("a layout of JSON objects")
                .keys()
                .map(|f| format!("{}.{f}", t.name()))
                .collect();
            fields
        })
        .collect();
    let topics: BTreeSet<String> = run.iter().map(|t| t.name()).collect();
    let mut plots = Vec::new();
    for id in &ids {
        let panel = config
            .get(id)
            .ok_or_else(|| format!("{name}: {id} has no config"))?;
        if id.starts_with("Plot!") {
            let mut paths: Vec<String> = panel["paths"]
                .as_array()
                .expect("a layout of JSON objects")
                .iter()
                .map(|p| {
                    p["value"]
                        .as_str()
                        .expect("a layout of JSON objects")
                        .to_owned()
                })
                .collect();
            if let Some(x) = panel["xAxisPath"]["value"].as_str() {
                paths.push(x.to_owned());
            }
            if let Some(p) = paths.iter().find(|p| !known.contains(*p)) {
                return Err(format!(
                    "{name}: {id} plots `{p}`, which the log does not have"
                ));
            }
            plots.push((id.clone(), paths));
        } else if id.starts_with("RawMessages!") {
            let topic = panel["topicPath"]
                .as_str()
                .expect("a layout of JSON objects");
            if !topics.contains(topic) {
                return Err(format!(
                    "{name}: {id} shows `{topic}`, which the log does not have"
                ));
            }
        }
    }
    // Every configured panel is placed somewhere.
    if let Some(id) = config
        .as_object()
        .expect("a layout of JSON objects")
        .keys()
        .find(|id| !ids.contains(*id))
    {
        return Err(format!("{name}: {id} is configured but not in the layout"));
    }
    Ok(Layout { plots })
}

#[test]
fn the_paper_layout_plots_fields_of_every_log() {
    let layout = check_layout("antislip-paper.json", 1, false).unwrap();
    assert!(
        layout.plots.len() >= 6,
        "the paper's figures need at least six plots, found {}",
        layout.plots.len()
    );
}

#[test]
fn the_vehicle_layout_shows_every_axle_and_the_speed_estimate() {
    let layout = check_layout("antislip-vehicle.json", 4, true).unwrap();
    let together = |fields: &[String]| {
        layout
            .plots
            .iter()
            .any(|(_, paths)| fields.iter().all(|f| paths.contains(f)))
    };
    // Slip and torque: all four axles side by side in one plot each.
    for field in ["plant.slip_m_s", "plant.applied_torque_n_m"] {
        let fields: Vec<String> = (1..=4).map(|i| format!("/axle{i}/{field}")).collect();
        assert!(together(&fields), "no plot shows {field} of axles 1–4");
    }
    // v̂ against v.
    assert!(together(&[
        "/vehicle.speed_m_s".to_owned(),
        "/vehicle.speed_estimate_m_s".to_owned()
    ]));
    // The check can fail: the layout needs its fourth axle and `/speed`.
    let err = check_layout("antislip-vehicle.json", 3, true)
        .err()
        .unwrap();
    assert!(err.contains("/axle4/"), "{err}");
    let err = check_layout("antislip-vehicle.json", 4, false)
        .err()
        .unwrap();
    assert!(err.contains("/speed"), "{err}");
    // And the paper's layout is of the leading axle only.
    assert!(check_layout("antislip-paper.json", 4, true).is_ok());
}

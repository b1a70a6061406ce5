//! What several modules of the simulator's tests use: the shipped scenario
//! files, read with `--set`-style overrides.

use antislip_sim::{Override, Scenario};

/// The path of the shipped scenario `name` (`scenarios/{name}.toml`).
pub fn path(name: &str) -> String {
    format!("{}/../../scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

/// The shipped scenario `name` with `overrides` (key, TOML value) applied,
/// as `antislip run --set key=value` would.
pub fn scenario(name: &str, overrides: &[(&str, &str)]) -> Scenario {
    let overrides: Vec<Override> = overrides
        .iter()
        .map(|(k, v)| Override::from_key_value(k, v, format!("--set {k}={v}")).expect("a key"))
        .collect();
    Scenario::from_file_with_overrides(path(name), &overrides).unwrap_or_else(|e| panic!("{e}"))
}

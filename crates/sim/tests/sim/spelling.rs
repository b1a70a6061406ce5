//! One spelling of each name a user reads or writes: the controller kinds,
//! the discretisations and the stop reasons are spelt the same by their
//! `Display` (CLI tables), their serde form (TOML, JSON; the sweep table's spelling is tested in antislip-sweep)
//! and, for what a user writes, `FromStr` (`--set controller.kind=…`).

use std::str::FromStr;

use antislip_controller::{ControllerKind, Discretisation};
use antislip_sim::{Scenario, StopReason};

/// `value` as serde writes it (a TOML string).
fn serde_name(value: impl serde::Serialize) -> String {
    match toml::Value::try_from(value).expect("serialises") {
        toml::Value::String(s) => s,
        other => panic!("not a string: {other:?}"),
    }
}

#[test]
fn every_controller_kind_and_discretisation_has_one_spelling() {
    for kind in ControllerKind::ALL {
        let name = kind.name();
        assert_eq!(kind.to_string(), name);
        assert_eq!(serde_name(kind), name);
        assert_eq!(ControllerKind::from_str(name).ok(), Some(kind));
        // A scenario that writes it runs that kind and names it so.
        let text = format!(
            "[controller]\nkind = \"{name}\"\n[track]\nsurface = [{{ preset = \"dry\", start_s = 0.0 }}]\n"
        );
        let scenario = Scenario::from_toml(&text, "k.toml").expect("valid");
        assert_eq!(scenario.controller().kind.to_string(), name);
    }
    for d in [Discretisation::Explicit, Discretisation::Implicit] {
        assert_eq!(d.to_string(), d.name());
        assert_eq!(serde_name(d), d.name());
        assert_eq!(Discretisation::from_str(d.name()).ok(), Some(d));
    }
}

#[test]
fn every_stop_reason_has_one_spelling() {
    for reason in StopReason::ALL {
        let name = reason.name();
        assert_eq!(reason.to_string(), name, "the CLI's tables");
        assert_eq!(
            serde_json::to_value(reason).unwrap(),
            name,
            "JSON and Python"
        );
    }
}

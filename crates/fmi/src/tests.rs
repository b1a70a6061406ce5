//! The FMU's C functions called as an importer would: the state machine,
//! the errors (never a panic), and one controller–car loop against `run`.
#![allow(unsafe_code)] // calling the C ABI under test
#![allow(clippy::unwrap_used)]

use std::ffi::{CString, c_int, c_uint, c_void};

use antislip_sim::{NullRecorder, Scenario, run};

use crate::ffi::*;
use crate::{CONFIG_FILE, FmuConfig, Part, SCENARIO_FILE, guid, model_description, variables};

const ERROR: c_int = 3;

fn scenario_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/noisy-sensors-16ms.toml"
    ))
    .unwrap()
}

/// A resources directory for `part` (the text shortened to `duration` s).
fn resources(part: Part, text: &str, duration: &str) -> (tempfile::TempDir, String, String) {
    let dir = tempfile::tempdir().unwrap();
    let overrides = vec![("simulation.duration_s".to_owned(), duration.to_owned())];
    let id = guid(part, text, &overrides);
    let config = FmuConfig {
        part,
        guid: id.clone(),
        overrides,
    };
    std::fs::write(
        dir.path().join(CONFIG_FILE),
        toml::to_string(&config).unwrap(),
    )
    .unwrap();
    std::fs::write(dir.path().join(SCENARIO_FILE), text).unwrap();
    // A space, percent-encoded, as importers write file URIs.
    let uri = format!("file://{}", dir.path().display()).replace(' ', "%20");
    (dir, id, uri)
}

fn instantiate(guid: &str, uri: &str) -> *mut c_void {
    let (name, guid, uri) = (
        CString::new("test").unwrap(),
        CString::new(guid).unwrap(),
        CString::new(uri).unwrap(),
    );
    unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            1,
            guid.as_ptr(),
            uri.as_ptr(),
            std::ptr::null(),
            0,
            0,
        )
    }
}

fn vr(part: Part, name: &str) -> c_uint {
    variables(part, 1)
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("{name}"))
        .value_reference
}

#[test]
fn value_references_are_unique_and_the_description_lists_every_variable() {
    for part in [Part::Controller, Part::Car] {
        let vars = variables(part, 4);
        for (i, v) in vars.iter().enumerate() {
            assert_eq!(v.value_reference as usize, i);
        }
        let mut names: Vec<&str> = vars.iter().map(|v| v.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), vars.len(), "{part:?}: a name twice");
        let xml = model_description(part, "x", 4, 0.016, 1e-4, 6.0, "{g}");
        assert_eq!(xml.matches("<ScalarVariable ").count(), vars.len());
        assert!(xml.contains(r#"stepSize="0.001""#));
        assert!(xml.contains(&format!(r#"modelIdentifier="{}""#, part.model_identifier())));
    }
    // The two sides connect by name: every controller input is a car output.
    let car = variables(Part::Car, 2);
    for v in variables(Part::Controller, 2) {
        if v.causality == crate::Causality::Input {
            let other = car.iter().find(|c| c.name == v.name).unwrap();
            assert_eq!(other.causality, crate::Causality::Output, "{}", v.name);
            assert_eq!(other.kind, v.kind);
        }
    }
}

#[test]
fn the_guid_depends_on_the_part_the_text_and_the_overrides() {
    let a = guid(Part::Car, "x", &[]);
    assert_eq!(a, guid(Part::Car, "x", &[]));
    assert_ne!(a, guid(Part::Controller, "x", &[]));
    assert_ne!(a, guid(Part::Car, "y", &[]));
    assert_ne!(a, guid(Part::Car, "x", &[("seed".into(), "1".into())]));
    assert_eq!(a.len(), 38);
}

#[test]
fn errors_are_statuses_never_panics() {
    let text = scenario_text();
    let (_dir, id, uri) = resources(Part::Car, &text, "0.1");
    // Another FMU's GUID, a non-file URI, model exchange: no instance.
    assert!(instantiate("{wrong}", &uri).is_null());
    assert!(instantiate(&id, "http://example.invalid/").is_null());
    let c = instantiate(&id, &uri);
    assert!(!c.is_null());
    unsafe {
        // Null component, stepping before initialisation, outputs set.
        assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 1e-3, 1), ERROR);
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 1), ERROR);
        assert_eq!(fmi2Reset(c), 0);
        let stopped = vr(Part::Car, "stopped");
        let one: c_int = 1;
        assert_eq!(fmi2SetBoolean(c, &stopped, 1, &one), ERROR);
        assert_eq!(fmi2Reset(c), 0);
        // A valueReference of the wrong type or out of range.
        let mut x = 0.0;
        assert_eq!(fmi2GetReal(c, &stopped, 1, &mut x), ERROR);
        let far: c_uint = 1_000_000;
        assert_eq!(fmi2GetReal(c, &far, 1, &mut x), ERROR);
        assert_eq!(fmi2GetReal(c, &far, 1, std::ptr::null_mut()), ERROR);
        assert_eq!(fmi2Reset(c), 0);
        // Unsupported functions.
        let mut state = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut state), ERROR);
        assert_eq!(fmi2CancelStep(c), ERROR);
        assert_eq!(fmi2Reset(c), 0);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        // A step that does not divide the 16 ms control period.
        assert_eq!(fmi2DoStep(c, 0.0, 3e-3, 1), ERROR);
        fmi2FreeInstance(c);
    }
}

/// The controller and the car FMU in lock-step through the C functions
/// give `run`'s metrics exactly.
#[test]
fn a_lock_step_loop_through_the_c_functions_reproduces_run() {
    let text = scenario_text();
    let (_d1, g1, u1) = resources(Part::Controller, &text, "1.0");
    let (_d2, g2, u2) = resources(Part::Car, &text, "1.0");
    let results = tempfile::NamedTempFile::new().unwrap();
    let (ctrl, car) = (instantiate(&g1, &u1), instantiate(&g2, &u2));
    assert!(!ctrl.is_null() && !car.is_null());
    let cv = variables(Part::Controller, 1);
    let kv = variables(Part::Car, 1);
    unsafe {
        for name in [
            "reports_speed",
            "reports_reference",
            "reports_fallback",
            "reports_estimate",
        ] {
            let (r, one) = (vr(Part::Car, name), 1);
            assert_eq!(fmi2SetBoolean(car, &r, 1, &one), 0);
        }
        let path = CString::new(results.path().to_str().unwrap()).unwrap();
        let (r, p) = (vr(Part::Car, "results_path"), path.as_ptr());
        assert_eq!(fmi2SetString(car, &r, 1, &p), 0);
        for c in [ctrl, car] {
            assert_eq!(fmi2EnterInitializationMode(c), 0);
            assert_eq!(fmi2ExitInitializationMode(c), 0);
        }
        // Copies `from`'s outputs into `to`'s inputs of the same names.
        let copy =
            |from: *mut c_void, fv: &[crate::Variable], to: *mut c_void, tv: &[crate::Variable]| {
                for v in tv.iter().filter(|v| v.causality == crate::Causality::Input) {
                    let src = fv
                        .iter()
                        .find(|s| s.name == v.name)
                        .unwrap()
                        .value_reference;
                    let dst = v.value_reference;
                    match v.kind {
                        crate::Type::Real => {
                            let mut x = 0.0;
                            assert_eq!(fmi2GetReal(from, &src, 1, &mut x), 0);
                            assert_eq!(fmi2SetReal(to, &dst, 1, &x), 0);
                        }
                        crate::Type::Integer => {
                            let mut x = 0;
                            assert_eq!(fmi2GetInteger(from, &src, 1, &mut x), 0);
                            assert_eq!(fmi2SetInteger(to, &dst, 1, &x), 0);
                        }
                        crate::Type::Boolean => {
                            let mut x = 0;
                            assert_eq!(fmi2GetBoolean(from, &src, 1, &mut x), 0);
                            assert_eq!(fmi2SetBoolean(to, &dst, 1, &x), 0);
                        }
                        crate::Type::String => {}
                    }
                }
            };
        let stopped = vr(Part::Car, "stopped");
        let mut k = 0u32;
        loop {
            let mut s = 0;
            assert_eq!(fmi2GetBoolean(car, &stopped, 1, &mut s), 0);
            if s != 0 {
                break;
            }
            let t = f64::from(k) * 1e-3;
            copy(car, &kv, ctrl, &cv);
            assert_eq!(fmi2DoStep(ctrl, t, 1e-3, 1), 0);
            copy(ctrl, &cv, car, &kv);
            assert_eq!(fmi2DoStep(car, t, 1e-3, 1), 0);
            k += 1;
            assert!(k < 10_000);
        }
        for c in [ctrl, car] {
            assert_eq!(fmi2Terminate(c), 0);
            fmi2FreeInstance(c);
        }
    }
    // Compared as text: serde_json prints every f64 exactly (ryu), while its
    // parser (without `float_roundtrip`) may round the last bit.
    let got = std::fs::read_to_string(results.path()).unwrap();
    let scenario = Scenario::from_toml_with_overrides(
        &text,
        "x",
        &[
            antislip_sim::Override::from_key_value("simulation.duration_s", "1.0", "x".into())
                .unwrap(),
        ],
    )
    .unwrap();
    let expected = serde_json::to_string_pretty(&run(&scenario, &mut NullRecorder)).unwrap() + "\n";
    assert_eq!(got, expected);
    assert!(got.contains("\"absent_metrics\": []"), "{got}");
}

//! The C structs that mirror Rust health types by hand cannot drift from
//! them: `AntislipCarHealth` mirrors `CarHealth`, and the health part of
//! `AntislipAxleOutput` (`fallback`, `failsafe`, `cut_out`,
//! `estimator_health`, `rejected_samples`) mirrors `UnitHealth` and the
//! estimator's `Health`.
//!
//! Each Rust struct is destructured without `..`, so a field added to it
//! stops this test from compiling until the mirror (and this list) has it
//! too; each field, set alone to a value no other field has, arrives in
//! the C field of its name and nowhere else.

use antislip_capi::{
    ANTISLIP_ESTIMATOR_COVARIANCE_AT_BOUND, ANTISLIP_ESTIMATOR_INSUFFICIENT_EXCITATION,
    AntislipAxleOutput, AntislipCarHealth,
};
use antislip_car::CarHealth;
use antislip_wsp::{Health, UnitHealth, UnitOutput};

/// Every field of a `CarHealth`, by name (exhaustive: no `..`).
fn car_fields(h: &CarHealth) -> Vec<(&'static str, u16)> {
    let CarHealth {
        tacho_faults,
        frozen_tachos,
        released,
        fallback,
        failsafe,
        cut_out,
        calibrating,
        speed,
    } = *h;
    vec![
        ("tacho_faults", u16::from(tacho_faults)),
        ("frozen_tachos", u16::from(frozen_tachos)),
        ("released", u16::from(released)),
        ("fallback", u16::from(fallback)),
        ("failsafe", u16::from(failsafe)),
        ("cut_out", u16::from(cut_out)),
        ("calibrating", u16::from(calibrating)),
        ("speed", speed),
    ]
}

/// Every field of an `AntislipCarHealth`, by name (exhaustive).
fn c_car_fields(h: &AntislipCarHealth) -> Vec<(&'static str, u16)> {
    let AntislipCarHealth {
        speed,
        tacho_faults,
        frozen_tachos,
        released,
        fallback,
        failsafe,
        cut_out,
        calibrating,
    } = *h;
    vec![
        ("tacho_faults", u16::from(tacho_faults)),
        ("frozen_tachos", u16::from(frozen_tachos)),
        ("released", u16::from(released)),
        ("fallback", u16::from(fallback)),
        ("failsafe", u16::from(failsafe)),
        ("cut_out", u16::from(cut_out)),
        ("calibrating", u16::from(calibrating)),
        ("speed", speed),
    ]
}

/// A `CarHealth` with only field `k` (in [`car_fields`]' order) set to `v`.
fn car_with(k: usize, v: u16) -> CarHealth {
    let b = v as u8;
    let mut h = CarHealth::default();
    match k {
        0 => h.tacho_faults = b,
        1 => h.frozen_tachos = b,
        2 => h.released = b,
        3 => h.fallback = b,
        4 => h.failsafe = b,
        5 => h.cut_out = b,
        6 => h.calibrating = b,
        _ => h.speed = v,
    }
    h
}

#[test]
fn the_car_health_mirror_has_every_field_under_its_name() {
    let n = car_fields(&CarHealth::default()).len();
    assert_eq!(n, c_car_fields(&AntislipCarHealth::default()).len());
    // A u16 and a u8 per mask, rounded up to the u16's alignment: no
    // field the list above lacks.
    assert_eq!(
        core::mem::size_of::<AntislipCarHealth>(),
        (2 + (n - 1)).next_multiple_of(2)
    );
    for k in 0..n {
        // 0x1A5 for the u16 (a value no u8 could carry), 0xA5 for a mask.
        let v = if k == n - 1 { 0x1A5 } else { 0xA5 };
        let rust = car_with(k, v);
        let rust_fields = car_fields(&rust);
        assert_eq!(rust_fields[k].1, v, "car_with sets field {k}");
        let c = c_car_fields(&AntislipCarHealth::from(rust));
        assert_eq!(c, rust_fields, "field {}", rust_fields[k].0);
    }
}

/// The unit health as the C axle output carries it, by name.
fn unit_fields(h: &UnitHealth) -> Vec<(&'static str, u32)> {
    let UnitHealth {
        estimator:
            Health {
                insufficient_excitation,
                covariance_at_bound,
                rejected_samples,
            },
        fallback,
        failsafe,
        cut_out,
    } = *h;
    let mut health = 0;
    if insufficient_excitation {
        health |= u32::from(ANTISLIP_ESTIMATOR_INSUFFICIENT_EXCITATION);
    }
    if covariance_at_bound {
        health |= u32::from(ANTISLIP_ESTIMATOR_COVARIANCE_AT_BOUND);
    }
    vec![
        ("estimator_health", health),
        ("rejected_samples", rejected_samples),
        ("fallback", u32::from(fallback)),
        ("failsafe", u32::from(failsafe)),
        ("cut_out", u32::from(cut_out)),
    ]
}

fn c_unit_fields(a: &AntislipAxleOutput<f64>) -> Vec<(&'static str, u32)> {
    vec![
        ("estimator_health", u32::from(a.estimator_health)),
        ("rejected_samples", a.rejected_samples),
        ("fallback", u32::from(a.fallback)),
        ("failsafe", u32::from(a.failsafe)),
        ("cut_out", u32::from(a.cut_out)),
    ]
}

#[test]
fn the_unit_health_mirror_has_every_field_under_its_name() {
    assert_ne!(
        ANTISLIP_ESTIMATOR_INSUFFICIENT_EXCITATION,
        ANTISLIP_ESTIMATOR_COVARIANCE_AT_BOUND
    );
    let each: [fn(&mut UnitHealth); 6] = [
        |h| h.estimator.insufficient_excitation = true,
        |h| h.estimator.covariance_at_bound = true,
        |h| h.estimator.rejected_samples = 0x0123_4567,
        |h| h.fallback = true,
        |h| h.failsafe = true,
        |h| h.cut_out = true,
    ];
    for (k, set) in each.iter().enumerate() {
        let mut out = UnitOutput::<f64>::default();
        set(&mut out.health);
        assert_ne!(
            out.health,
            UnitHealth::default(),
            "setter {k} sets something"
        );
        let c = AntislipAxleOutput::from_rust(&out);
        assert_eq!(c_unit_fields(&c), unit_fields(&out.health), "setter {k}");
    }
}

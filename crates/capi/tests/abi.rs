//! The C ABI called as C calls it (through the exported functions and the
//! `#[repr(C)]` structs), against the Rust units built independently from
//! the same numbers: outputs equal bit for bit over random input
//! sequences; every error path returns its code and a message naming the
//! field; placement and reset behave.
#![allow(unsafe_code)]
// The structs are filled field by field after their default, as C does.
#![allow(clippy::field_reassign_with_default)]

use core::ffi::{CStr, c_void};
use std::ptr;

use antislip_capi::*;
use antislip_car::{
    AxleNominal, BrakeDemand, CarConfig, CarInput, CarOutput, CarUnit, RunningResistance,
};
use antislip_reference_speed::{EstimatorKind, ReferenceSpeedConfig};
use antislip_wsp::{AntiSlipUnit, MeasurementSide, UnitConfig, UnitInput, UnitOutput};
use proptest::prelude::*;

fn last_error() -> String {
    // SAFETY: the library returns a NUL-terminated string valid until the
    // next failing call on this thread.
    unsafe { CStr::from_ptr(antislip_last_error_message()) }
        .to_string_lossy()
        .into_owned()
}

/// Runs `f` on a thread with a 32 MiB stack: a Rust `CarUnit` (≈ 0.3 MB)
/// and its construction's temporaries sit on the stack of the test that
/// compares against one.
fn big_stack<R: Send + 'static>(f: impl FnOnce() -> R + Send + 'static) -> R {
    std::thread::Builder::new()
        .stack_size(32 << 20)
        .spawn(f)
        .expect("spawns")
        .join()
        .unwrap_or_else(|e| std::panic::resume_unwind(e))
}

fn bits_eq(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

/// The default C car config's Rust equivalent, written out from the
/// documented defaults (four Table 3 wheelsets, two bogies, 32 t, Kalman).
fn default_rust_car() -> CarConfig<f64> {
    let mut car = CarConfig::<f64>::uniform(
        4,
        32_000.0,
        9.81,
        RunningResistance::osrd_commuter_share(32_000.0),
        AxleNominal::default(),
        UnitConfig::default(),
    );
    car.axles[2].bogie = 1;
    car.axles[3].bogie = 1;
    car.reference_speed = Some(ReferenceSpeedConfig {
        kind: EstimatorKind::Kalman,
        period_s: 1e-3,
        axle_count: 4,
        ..ReferenceSpeedConfig::default()
    });
    car
}

/// A two-axle car of other numbers, set field by field in C and in Rust.
fn custom() -> (AntislipCarConfigF64, CarConfig<f64>) {
    let mut c = AntislipCarConfigF64::default();
    c.axle_count = 2;
    c.mass_kg = 20_000.0;
    c.gravity_m_s2 = 9.8;
    c.resistance_constant_n = 150.0;
    c.resistance_linear_n_per_m_s = 3.0;
    c.resistance_quadratic_n_per_m2_s2 = 0.4;
    c.control_period_s = 2e-3;
    c.estimation_period_s = 16e-3;
    c.torque_max_n_m = 12_000.0;
    c.cut_out_speed_m_s = 1.5;
    c.recovery_floor_ratio = 0.3;
    c.axle_load_share[..2].copy_from_slice(&[0.6, 0.4]);
    c.axle_inertia_kg_m2[..2].copy_from_slice(&[200.0, 180.0]);
    c.axle_radius_m[..2].copy_from_slice(&[0.43, 0.42]);
    c.axle_bogie[..2].copy_from_slice(&[0, 0]);
    c.reference_speed = ANTISLIP_REFERENCE_SPEED_NONE;
    c.measurement_side = ANTISLIP_MEASUREMENT_BODY;

    let mut r = CarConfig::<f64>::uniform(
        2,
        20_000.0,
        9.8,
        RunningResistance {
            constant_n: 150.0,
            linear_n_per_m_s: 3.0,
            quadratic_n_per_m2_s2: 0.4,
        },
        AxleNominal::default(),
        UnitConfig::default(),
    );
    r.recovery_floor_ratio = 0.3;
    for (i, (share, inertia, radius)) in [(0.6, 200.0, 0.43), (0.4, 180.0, 0.42)]
        .into_iter()
        .enumerate()
    {
        r.axles[i] = AxleNominal {
            bogie: 0,
            load_share: share,
            inertia_kg_m2: inertia,
            radius_m: radius,
        };
        let mut unit = UnitConfig::<f64>::default()
            .with_nominal_axle(20_000.0 * share, inertia, radius, 9.8)
            .with_periods(2e-3, 16e-3);
        unit.estimator.measurement.side = MeasurementSide::Body;
        unit.controller.torque_max = 12_000.0;
        unit.controller.low_speed.cut_out_speed = 1.5;
        r.units[i] = unit;
    }
    (c, r)
}

/// One period's input, drawn: tachos around a rolling wheel at v (some
/// NaN), each `Option` present or not, every demand kind.
fn input_strategy() -> impl Strategy<Value = CarInput<f64>> {
    (
        0.0..30.0f64,
        proptest::collection::vec((-3.0..1.0f64, 0..12u8), 8),
        proptest::collection::vec(proptest::option::of(0.0..15_000.0f64), 8),
        proptest::option::of(-2.0..1.0f64),
        proptest::option::of(0.0..30.0f64),
        proptest::option::of(-0.04..0.04f64),
        proptest::option::of(0.0..30.0f64),
        (0..5u8, 0.0..20_000.0f64),
        0.0..500.0f64,
    )
        .prop_map(
            |(v, slips, applied, acc, ground, grad, speed, demand, curve)| {
                let mut wheel = [f64::NAN; 8];
                for (w, (slip, nan)) in wheel.iter_mut().zip(&slips) {
                    *w = if *nan == 0 {
                        f64::NAN
                    } else {
                        (v - slip.max(-v)).max(0.0) / 0.5
                    };
                }
                CarInput {
                    time_s: 0.0,
                    wheel_speeds_rad_s: wheel,
                    acceleration_m_s2: acc,
                    ground_speed_m_s: ground,
                    gradient: grad,
                    vehicle_speed_m_s: speed,
                    demand: match demand.0 {
                        0 => BrakeDemand::Released,
                        1 => BrakeDemand::Maximum,
                        2 => BrakeDemand::AxleTorque(demand.1),
                        3 => BrakeDemand::Force(demand.1 * 5.0),
                        _ => BrakeDemand::Deceleration(demand.1 / 10_000.0),
                    },
                    curve_resistance_n: curve,
                    applied_torques_n_m: core::array::from_fn(|i| applied[i]),
                }
            },
        )
}

/// The C input for a Rust input, written out field by field here (not
/// through the library's own conversion).
fn c_input(i: &CarInput<f64>) -> AntislipCarInputF64 {
    let mut c = AntislipCarInputF64::default();
    c.time_s = i.time_s;
    c.wheel_speeds_rad_s = i.wheel_speeds_rad_s;
    let put = |o: Option<f64>, has: &mut u8, v: &mut f64| {
        if let Some(x) = o {
            *has = 1;
            *v = x;
        }
    };
    put(
        i.acceleration_m_s2,
        &mut c.has_acceleration,
        &mut c.acceleration_m_s2,
    );
    put(
        i.ground_speed_m_s,
        &mut c.has_ground_speed,
        &mut c.ground_speed_m_s,
    );
    put(i.gradient, &mut c.has_gradient, &mut c.gradient);
    put(
        i.vehicle_speed_m_s,
        &mut c.has_vehicle_speed,
        &mut c.vehicle_speed_m_s,
    );
    (c.demand_kind, c.demand_value) = match i.demand {
        BrakeDemand::Released => (ANTISLIP_DEMAND_RELEASED, 0.0),
        BrakeDemand::Maximum => (ANTISLIP_DEMAND_MAXIMUM, 0.0),
        BrakeDemand::AxleTorque(x) => (ANTISLIP_DEMAND_AXLE_TORQUE, x),
        BrakeDemand::Force(x) => (ANTISLIP_DEMAND_FORCE, x),
        BrakeDemand::Deceleration(x) => (ANTISLIP_DEMAND_DECELERATION, x),
        _ => unreachable!(),
    };
    c.curve_resistance_n = i.curve_resistance_n;
    for (k, t) in i.applied_torques_n_m.iter().enumerate() {
        if let Some(t) = t {
            c.applied_torques_mask |= 1 << k;
            c.applied_torques_n_m[k] = *t;
        }
    }
    c
}

/// The C output equals the Rust output in every field it carries.
fn assert_car_eq(c: &AntislipCarOutputF64, r: &CarOutput<f64>, n: usize, k: usize) {
    for i in 0..n {
        assert!(
            bits_eq(c.torque_commands_n_m[i], r.torque_commands_n_m[i]),
            "period {k}"
        );
        assert!(
            bits_eq(c.demand_torques_n_m[i], r.demand_torques_n_m[i]),
            "period {k}"
        );
        assert!(
            bits_eq(c.unit_torques_n_m[i], r.units[i].torque_n_m),
            "period {k}"
        );
        assert_eq!(c.follows[i], r.follows[i].unwrap_or(ANTISLIP_FOLLOWS_NONE));
    }
    assert!(bits_eq(c.speed_m_s, r.speed_m_s), "period {k}");
    assert!(bits_eq(
        c.speed_bound_m_s,
        r.speed_bound_m_s.unwrap_or(f64::NAN)
    ));
    let s = r.reference_speed.as_ref();
    assert_eq!(c.has_reference_speed, u8::from(s.is_some()));
    assert!(bits_eq(
        c.speed_variance_m2_s2,
        s.map_or(f64::NAN, |s| s.variance_m2_s2)
    ));
    assert!(bits_eq(c.bias_m_s2, s.map_or(f64::NAN, |s| s.bias_m_s2)));
    assert_eq!(c.axles_used, s.map_or(0, |s| s.axles_used));
    let h = &r.health;
    let ch = &c.health;
    assert_eq!(
        (ch.speed, ch.tacho_faults, ch.frozen_tachos, ch.released),
        (h.speed, h.tacho_faults, h.frozen_tachos, h.released)
    );
    assert_eq!(
        (ch.fallback, ch.failsafe, ch.cut_out),
        (h.fallback, h.failsafe, h.cut_out)
    );
}

fn assert_axle_eq(c: &AntislipAxleOutputF64, r: &UnitOutput<f64>) {
    let pairs = [
        (c.torque_n_m, r.torque_n_m),
        (c.slip_velocity_m_s, r.slip_velocity_m_s),
        (c.target_m_s, r.target_m_s),
        (c.reference_m_s, r.reference_m_s),
        (c.reference_rate_m_s2, r.reference_rate_m_s2),
        (c.adhesion_force_n, r.adhesion_force_n),
        (c.optimum_m_s, r.optimum_m_s),
        (c.peak_slip_velocity_m_s, r.peak.slip_velocity),
        (c.peak_mu, r.peak.mu),
        (c.sliding_variable_m_s, r.controller.sliding_variable),
        (c.limited_reference_m_s, r.controller.reference),
        (c.controller_torque_n_m, r.controller.controller_torque),
        (c.controller_demand_torque_n_m, r.controller.demand_torque),
    ];
    for (k, (a, b)) in pairs.into_iter().enumerate() {
        assert!(bits_eq(a, b), "axle field {k}: {a} != {b}");
    }
    for (a, b) in c.parameters.iter().zip(&r.parameters) {
        assert!(bits_eq(*a, *b));
    }
    let sample = r.estimation.sample();
    assert_eq!(
        c.estimation == ANTISLIP_ESTIMATION_UPDATED,
        sample.is_some()
    );
    assert_eq!(
        c.estimation == ANTISLIP_ESTIMATION_SKIPPED,
        !r.estimation.is_estimation_period()
    );
    assert!(bits_eq(c.sample_mu, sample.map_or(f64::NAN, |s| s.mu)));
    assert_eq!(c.fallback != 0, r.health.fallback);
    assert_eq!(c.failsafe != 0, r.health.failsafe);
    assert_eq!(c.cut_out != 0, r.health.cut_out);
    assert_eq!(c.rejected_samples, r.health.estimator.rejected_samples);
    assert_eq!(
        c.rls_rejected_samples,
        r.estimation.output().map_or(0, |o| o.rls.rejected)
    );
}

/// Runs `inputs` through a C handle of `config` and a Rust car of `rust`,
/// comparing every period (and each axle's unit through axle_output).
fn compare_car(config: &AntislipCarConfigF64, rust: CarConfig<f64>, inputs: &[CarInput<f64>]) {
    let mut handle = ptr::null_mut();
    // SAFETY: valid pointers to live values.
    let status = unsafe { antislip_car_f64_new(config, &mut handle) };
    assert_eq!(status, AntislipStatus::Ok, "{}", last_error());
    let mut car = CarUnit::new(rust).expect("the Rust car builds");
    let n = rust.axle_count;
    // SAFETY: a live handle.
    assert_eq!(unsafe { antislip_car_f64_axle_count(handle) } as usize, n);
    assert!(bits_eq(
        // SAFETY: a live handle.
        unsafe { antislip_car_f64_period_s(handle) },
        rust.period_s()
    ));
    for (k, input) in inputs.iter().enumerate() {
        let mut input = *input;
        input.time_s = k as f64 * rust.period_s();
        let c_in = c_input(&input);
        let mut out = AntislipCarOutputF64::default_for_test();
        // SAFETY: a live handle and valid pointers.
        let status = unsafe { antislip_car_f64_update(handle, &c_in, &mut out) };
        assert_eq!(status, AntislipStatus::Ok);
        let r = car.update(&input);
        assert_car_eq(&out, &r, n, k);
        for i in 0..n {
            let mut axle = AntislipAxleOutputF64::default_for_test();
            // SAFETY: as above.
            let status = unsafe { antislip_car_f64_axle_output(handle, i as u32, &mut axle) };
            assert_eq!(status, AntislipStatus::Ok);
            assert_axle_eq(&axle, &r.units[i]);
        }
    }
    // SAFETY: the handle `new` made, freed once.
    unsafe { antislip_car_f64_free(handle) };
}

/// Zeroed output structs to write into (plain data: all-zero is valid).
trait Zeroed: Sized {
    fn default_for_test() -> Self {
        // SAFETY: every field is an integer, a float or an array of them.
        unsafe { std::mem::zeroed() }
    }
}
impl Zeroed for AntislipCarOutputF64 {}
impl Zeroed for AntislipCarOutputF32 {}
impl Zeroed for AntislipAxleOutputF64 {}
impl Zeroed for AntislipAxleOutputF32 {}

/// A braking sequence: rolling at 20 m/s, then wheels that slip more and
/// more (so anti-slip control acts), drawn around `base`.
fn braking(base: &[CarInput<f64>], periods: usize) -> Vec<CarInput<f64>> {
    (0..periods)
        .map(|k| {
            let mut i = base[k % base.len()];
            let v = 20.0 - 0.001 * k as f64;
            for (a, w) in i.wheel_speeds_rad_s.iter_mut().enumerate() {
                if w.is_finite() {
                    let slip = (k as f64 * 0.002 * (1.0 + a as f64 * 0.1)).min(4.0);
                    *w = (v - slip) / 0.5;
                }
            }
            if k % 7 != 0 {
                i.demand = BrakeDemand::Deceleration(1.2);
            }
            i
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    /// The default C config is the documented default car; random inputs.
    #[test]
    fn default_car_equals_rust(base in proptest::collection::vec(input_strategy(), 1..40)) {
        let mut c = AntislipCarConfigF64::default();
        // SAFETY: a valid pointer.
        prop_assert_eq!(unsafe { antislip_car_f64_config_default(&mut c) }, AntislipStatus::Ok);
        big_stack(move || compare_car(&c, default_rust_car(), &braking(&base, 600)));
    }

    /// A non-default C config (2 axles, body side, given speed, 2 ms).
    #[test]
    fn custom_car_equals_rust(base in proptest::collection::vec(input_strategy(), 1..40)) {
        big_stack(move || {
            let (c, r) = custom();
            compare_car(&c, r, &braking(&base, 400));
        });
    }

    /// The axle unit, f64, from its default config, on random inputs.
    #[test]
    fn axle_f64_equals_rust(inputs in proptest::collection::vec(
        (0.0..30.0f64, -2.0..3.0f64, proptest::option::of(0.0..40.0f64), 0.0..20_000.0f64,
         proptest::option::of(0.0..17_000.0f64), 0.0..400.0f64, 0..20u8), 1..300)) {
        let mut c = AntislipAxleConfigF64::default();
        // SAFETY: a valid pointer.
        prop_assert_eq!(unsafe { antislip_axle_f64_config_default(&mut c) }, AntislipStatus::Ok);
        let mut handle = ptr::null_mut();
        // SAFETY: valid pointers.
        prop_assert_eq!(unsafe { antislip_axle_f64_new(&c, &mut handle) }, AntislipStatus::Ok);
        let mut unit = AntiSlipUnit::new(UnitConfig::<f64>::default()).expect("builds");
        for (v, slip, bound, demand, applied, resistance, nan) in inputs {
            let input = UnitInput {
                wheel_speed_rad_s: if nan == 0 { f64::NAN } else { (v - slip) / 0.5 },
                vehicle_speed_m_s: v,
                vehicle_speed_bound_m_s: bound,
                demand_torque_n_m: if nan == 1 { f64::INFINITY } else { demand },
                applied_torque_n_m: applied,
                resistance_force_n: resistance,
            };
            let c_in = AntislipAxleInputF64 {
                wheel_speed_rad_s: input.wheel_speed_rad_s,
                vehicle_speed_m_s: v,
                vehicle_speed_bound_m_s: bound.unwrap_or(f64::NAN),
                demand_torque_n_m: input.demand_torque_n_m,
                applied_torque_n_m: applied.unwrap_or(0.0),
                resistance_force_n: resistance,
                has_vehicle_speed_bound: u8::from(bound.is_some()),
                has_applied_torque: u8::from(applied.is_some()) * 7,
            };
            let mut out = AntislipAxleOutputF64::default_for_test();
            // SAFETY: valid pointers.
            prop_assert_eq!(unsafe { antislip_axle_f64_update(handle, &c_in, &mut out) }, AntislipStatus::Ok);
            assert_axle_eq(&out, &unit.update(&input));
        }
        // SAFETY: freed once.
        unsafe { antislip_axle_f64_free(handle) };
    }
}

/// The f32 car from its default C config equals the Rust f32 car built
/// from the same defaults, and the f32 axle unit the Rust f32 unit.
#[test]
fn f32_units_equal_rust() {
    big_stack(f32_units);
}

fn f32_units() {
    let mut c = AntislipCarConfigF32::default();
    // SAFETY: valid pointers throughout; handles freed once.
    unsafe {
        assert_eq!(antislip_car_f32_config_default(&mut c), AntislipStatus::Ok);
        let mut handle = ptr::null_mut();
        assert_eq!(antislip_car_f32_new(&c, &mut handle), AntislipStatus::Ok);
        let d = default_rust_car();
        let mut rust = CarConfig::<f32>::uniform(
            4,
            32_000.0,
            9.81,
            RunningResistance::osrd_commuter_share(32_000.0),
            AxleNominal::default(),
            UnitConfig::default(),
        );
        rust.axles[2].bogie = 1;
        rust.axles[3].bogie = 1;
        rust.reference_speed = Some(ReferenceSpeedConfig {
            kind: EstimatorKind::Kalman,
            period_s: 1e-3,
            axle_count: 4,
            ..ReferenceSpeedConfig::default()
        });
        assert_eq!(d.axle_count, rust.axle_count);
        let mut car = CarUnit::new(rust).expect("builds");
        for k in 0..3000u16 {
            let v = 20.0 - f32::from(k) * 0.002;
            let slip = (f32::from(k) * 0.002).min(3.0);
            let mut input = CarInput::<f32> {
                time_s: f32::from(k) * 1e-3,
                acceleration_m_s2: Some(-1.0),
                demand: BrakeDemand::Deceleration(1.2),
                ..CarInput::default()
            };
            for (a, w) in input.wheel_speeds_rad_s[..4].iter_mut().enumerate() {
                *w = (v - slip * (1.0 + a as f32 * 0.1)) / 0.5;
            }
            let mut c_in = AntislipCarInputF32::default();
            assert_eq!(
                antislip_car_f32_input_default(&mut c_in),
                AntislipStatus::Ok
            );
            c_in.time_s = input.time_s;
            c_in.wheel_speeds_rad_s = input.wheel_speeds_rad_s;
            c_in.acceleration_m_s2 = -1.0;
            c_in.has_acceleration = 1;
            c_in.demand_kind = ANTISLIP_DEMAND_DECELERATION;
            c_in.demand_value = 1.2;
            let mut out = AntislipCarOutputF32::default_for_test();
            assert_eq!(
                antislip_car_f32_update(handle, &c_in, &mut out),
                AntislipStatus::Ok
            );
            let r = car.update(&input);
            for i in 0..4 {
                assert_eq!(
                    out.torque_commands_n_m[i].to_bits(),
                    r.torque_commands_n_m[i].to_bits()
                );
                let mut axle = AntislipAxleOutputF32::default_for_test();
                assert_eq!(
                    antislip_car_f32_axle_output(handle, i as u32, &mut axle),
                    AntislipStatus::Ok
                );
                assert_eq!(axle.peak_mu.to_bits(), r.units[i].peak.mu.to_bits());
                assert_eq!(
                    axle.slip_velocity_m_s.to_bits(),
                    r.units[i].slip_velocity_m_s.to_bits()
                );
            }
            assert_eq!(out.speed_m_s.to_bits(), r.speed_m_s.to_bits());
        }
        antislip_car_f32_free(handle);

        let mut a = AntislipAxleConfigF32::default();
        assert_eq!(antislip_axle_f32_config_default(&mut a), AntislipStatus::Ok);
        let mut axle = ptr::null_mut();
        assert_eq!(antislip_axle_f32_new(&a, &mut axle), AntislipStatus::Ok);
        let mut unit = AntiSlipUnit::new(UnitConfig::<f32>::default()).expect("builds");
        for k in 0..2000u16 {
            let v = 20.0f32;
            let slip = (f32::from(k) * 0.003).min(4.0);
            let input = UnitInput {
                wheel_speed_rad_s: (v - slip) / 0.5,
                vehicle_speed_m_s: v,
                vehicle_speed_bound_m_s: None,
                demand_torque_n_m: 15_000.0,
                applied_torque_n_m: None,
                resistance_force_n: 180.0,
            };
            let c_in = AntislipAxleInputF32 {
                wheel_speed_rad_s: input.wheel_speed_rad_s,
                vehicle_speed_m_s: v,
                vehicle_speed_bound_m_s: f32::NAN,
                demand_torque_n_m: 15_000.0,
                applied_torque_n_m: f32::NAN,
                resistance_force_n: 180.0,
                has_vehicle_speed_bound: 0,
                has_applied_torque: 0,
            };
            let mut out = AntislipAxleOutputF32::default_for_test();
            assert_eq!(
                antislip_axle_f32_update(axle, &c_in, &mut out),
                AntislipStatus::Ok
            );
            let r = unit.update(&input);
            assert_eq!(
                out.torque_n_m.to_bits(),
                r.torque_n_m.to_bits(),
                "period {k}"
            );
            assert_eq!(
                out.optimum_m_s.to_bits(),
                r.optimum_m_s.to_bits(),
                "period {k}"
            );
        }
        antislip_axle_f32_free(axle);
    }
}

/// Reset forgets everything: the same inputs after a reset give the same
/// bits as after create; before any update there is no output.
#[test]
fn reset_repeats_the_first_run() {
    let mut c = AntislipCarConfigF64::default();
    let base: Vec<CarInput<f64>> = vec![CarInput {
        wheel_speeds_rad_s: [40.0; 8],
        acceleration_m_s2: Some(-0.5),
        ..CarInput::default()
    }];
    let inputs = braking(&base, 500);
    // SAFETY: valid pointers; the handle freed once.
    unsafe {
        assert_eq!(antislip_car_f64_config_default(&mut c), AntislipStatus::Ok);
        let mut h = ptr::null_mut();
        assert_eq!(antislip_car_f64_new(&c, &mut h), AntislipStatus::Ok);
        let mut out = AntislipCarOutputF64::default_for_test();
        assert_eq!(
            antislip_car_f64_output(h, &mut out),
            AntislipStatus::NotUpdated
        );
        let run = |h: *mut AntislipCarF64| -> Vec<u64> {
            inputs
                .iter()
                .flat_map(|i| {
                    let mut out = AntislipCarOutputF64::default_for_test();
                    assert_eq!(
                        antislip_car_f64_update(h, &c_input(i), &mut out),
                        AntislipStatus::Ok
                    );
                    out.torque_commands_n_m.map(f64::to_bits)
                })
                .collect()
        };
        let first = run(h);
        let mut last = AntislipCarOutputF64::default_for_test();
        assert_eq!(antislip_car_f64_output(h, &mut last), AntislipStatus::Ok);
        assert_eq!(
            last.torque_commands_n_m.map(f64::to_bits)[..],
            first[first.len() - 8..]
        );
        assert_eq!(antislip_car_f64_reset(h), AntislipStatus::Ok);
        assert_eq!(
            antislip_car_f64_output(h, &mut out),
            AntislipStatus::NotUpdated
        );
        assert_eq!(run(h), first);
        assert!(
            first.iter().any(|&b| f64::from_bits(b) > 0.0),
            "the car brakes"
        );
        antislip_car_f64_free(h);
    }
}

/// `*_init` places a handle in caller memory: too small or misaligned
/// memory is refused; the placed car runs as a boxed one.
#[test]
fn init_places_the_handle_in_caller_memory() {
    let size = antislip_car_f64_size();
    let align = antislip_car_f64_align();
    assert!(size > 1000 && align.is_power_of_two());
    let words = size.div_ceil(8) + 2;
    let mut memory = vec![0u64; words];
    let mut c = AntislipCarConfigF64::default();
    // SAFETY: `memory` is live and at least `size` bytes; pointers valid.
    unsafe {
        assert_eq!(antislip_car_f64_config_default(&mut c), AntislipStatus::Ok);
        let base = memory.as_mut_ptr().cast::<c_void>();
        let mut h = ptr::null_mut();
        assert_eq!(
            antislip_car_f64_init(base, size - 1, &c, &mut h),
            AntislipStatus::Memory
        );
        assert!(h.is_null());
        assert!(
            last_error().contains(&format!("need at least {size} bytes")),
            "{}",
            last_error()
        );
        if align > 1 {
            let odd = base.cast::<u8>().add(1).cast::<c_void>();
            assert_eq!(
                antislip_car_f64_init(odd, size, &c, &mut h),
                AntislipStatus::Memory
            );
        }
        assert_eq!(
            antislip_car_f64_init(base, size, &c, &mut h),
            AntislipStatus::Ok
        );
        assert_eq!(h.cast::<c_void>(), base);
        let mut boxed = ptr::null_mut();
        assert_eq!(antislip_car_f64_new(&c, &mut boxed), AntislipStatus::Ok);
        for k in 0..300 {
            let mut i = CarInput::<f64> {
                time_s: f64::from(k) * 1e-3,
                wheel_speeds_rad_s: [39.0; 8],
                demand: BrakeDemand::Maximum,
                ..CarInput::default()
            };
            i.wheel_speeds_rad_s[0] = 38.0 - f64::from(k) * 0.01;
            let (mut a, mut b) = (
                AntislipCarOutputF64::default_for_test(),
                AntislipCarOutputF64::default_for_test(),
            );
            assert_eq!(
                antislip_car_f64_update(h, &c_input(&i), &mut a),
                AntislipStatus::Ok
            );
            assert_eq!(
                antislip_car_f64_update(boxed, &c_input(&i), &mut b),
                AntislipStatus::Ok
            );
            assert_eq!(
                a.torque_commands_n_m.map(f64::to_bits),
                b.torque_commands_n_m.map(f64::to_bits)
            );
        }
        antislip_car_f64_free(boxed);
        // The placed handle is simply forgotten with its memory.
    }
    // The other handles' sizes are consistent too.
    assert!(antislip_car_f32_size() < size && antislip_axle_f64_size() < size);
    assert!(antislip_axle_f32_size() <= antislip_axle_f64_size());
    for a in [
        antislip_car_f32_align(),
        antislip_axle_f64_align(),
        antislip_axle_f32_align(),
    ] {
        assert!(a.is_power_of_two());
    }
}

/// Every error path: its code, nothing written, a message naming the field.
#[test]
fn errors_are_codes_with_messages() {
    // SAFETY: the pointers are valid or deliberately NULL.
    unsafe {
        let mut h: *mut AntislipCarF64 = ptr::null_mut();
        assert_eq!(
            antislip_car_f64_new(ptr::null(), &mut h),
            AntislipStatus::NullPointer
        );
        assert!(h.is_null());
        let c = AntislipCarConfigF64::default();
        assert_eq!(
            antislip_car_f64_new(&c, ptr::null_mut()),
            AntislipStatus::NullPointer
        );
        assert_eq!(
            antislip_car_f64_config_default(ptr::null_mut()),
            AntislipStatus::NullPointer
        );
        assert_eq!(
            antislip_car_f64_reset(ptr::null_mut()),
            AntislipStatus::NullPointer
        );
        assert_eq!(
            antislip_car_f64_update(ptr::null_mut(), ptr::null(), ptr::null_mut()),
            AntislipStatus::NullPointer
        );
        assert_eq!(antislip_car_f64_axle_count(ptr::null()), 0);
        assert!(antislip_car_f64_period_s(ptr::null()).is_nan());
        antislip_car_f64_free(ptr::null_mut());

        let refused = |c: AntislipCarConfigF64, status: AntislipStatus, words: &[&str]| {
            let mut h = ptr::null_mut();
            assert_eq!(antislip_car_f64_new(&c, &mut h), status);
            assert!(h.is_null());
            let message = last_error();
            for w in words {
                assert!(message.contains(w), "{message:?} lacks {w:?}");
            }
        };
        let mut bad = c;
        bad.struct_size -= 8;
        refused(
            bad,
            AntislipStatus::StructSize,
            &["struct_size", "config_default"],
        );
        for count in [0, 9] {
            let mut bad = c;
            bad.axle_count = count;
            refused(bad, AntislipStatus::InvalidConfig, &["axle_count", "1..=8"]);
        }
        let mut bad = c;
        bad.mass_kg = -1.0;
        refused(
            bad,
            AntislipStatus::InvalidConfig,
            &["mass_kg", "-1", "> 0"],
        );
        let mut bad = c;
        bad.axle_load_share[0] = 0.5;
        refused(bad, AntislipStatus::InvalidConfig, &["load_share"]);
        let mut bad = c;
        bad.control_period_s = f64::NAN;
        refused(bad, AntislipStatus::InvalidConfig, &["period"]);
        let mut bad = c;
        bad.estimation_period_s = 24.5e-3;
        refused(
            bad,
            AntislipStatus::InvalidConfig,
            &["estimator.period_s", "whole multiple"],
        );
        let mut bad = c;
        bad.reference_speed = 3;
        refused(
            bad,
            AntislipStatus::InvalidArgument,
            &["reference_speed = 3"],
        );
        let mut bad = c;
        bad.measurement_side = 2;
        refused(
            bad,
            AntislipStatus::InvalidArgument,
            &["measurement_side = 2"],
        );

        // Update with an unknown demand kind writes nothing.
        assert_eq!(antislip_car_f64_new(&c, &mut h), AntislipStatus::Ok);
        let mut input = AntislipCarInputF64::default();
        input.demand_kind = 7;
        let mut out = AntislipCarOutputF64::default_for_test();
        out.speed_m_s = 123.0;
        assert_eq!(
            antislip_car_f64_update(h, &input, &mut out),
            AntislipStatus::InvalidArgument
        );
        assert_eq!(out.speed_m_s, 123.0);
        assert!(last_error().contains("demand_kind = 7"));
        let mut axle = AntislipAxleOutputF64::default_for_test();
        assert_eq!(
            antislip_car_f64_axle_output(h, 0, &mut axle),
            AntislipStatus::NotUpdated
        );
        input.demand_kind = ANTISLIP_DEMAND_RELEASED;
        assert_eq!(
            antislip_car_f64_update(h, &input, ptr::null_mut()),
            AntislipStatus::Ok
        );
        assert_eq!(
            antislip_car_f64_axle_output(h, 3, &mut axle),
            AntislipStatus::Ok
        );
        assert_eq!(
            antislip_car_f64_axle_output(h, 4, &mut axle),
            AntislipStatus::InvalidArgument
        );
        assert!(last_error().contains("axle = 4"));
        antislip_car_f64_free(h);

        // The axle unit refuses a bad config by its key path.
        let mut a = AntislipAxleConfigF64::default();
        a.radius_m = 0.0;
        let mut u = ptr::null_mut();
        assert_eq!(
            antislip_axle_f64_new(&a, &mut u),
            AntislipStatus::InvalidConfig
        );
        assert!(last_error().contains("radius"), "{}", last_error());
        assert!(u.is_null());

        // Scenario text: a TOML error names the line; not UTF-8 is refused.
        h = ptr::null_mut();
        let text = "name = \"x\"\n[controller]\nperiod_s = -1.0\n";
        assert_eq!(
            antislip_car_f64_from_scenario(text.as_ptr().cast(), text.len(), &mut h),
            AntislipStatus::Scenario
        );
        let message = last_error();
        assert!(
            message.contains("period_s") && message.contains(":3"),
            "{message}"
        );
        let bytes = [b'n', 0xff, b'\n'];
        assert_eq!(
            antislip_car_f64_from_scenario(bytes.as_ptr().cast(), 3, &mut h),
            AntislipStatus::Scenario
        );
        assert!(last_error().contains("not UTF-8"));
        assert_eq!(
            antislip_car_f64_from_scenario(ptr::null(), 0, &mut h),
            AntislipStatus::NullPointer
        );
        assert!(h.is_null());
    }
}

/// A scenario's car and axle units, created from its text, are the
/// scenario's own `car()` (same outputs as a Rust car unit of it).
#[test]
fn scenario_text_gives_the_scenarios_car() {
    big_stack(scenario_car);
}

fn scenario_car() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/metro-4-low-adhesion-pneumatic.toml"
    );
    let text = std::fs::read_to_string(path).expect("reads");
    let scenario = antislip_sim::Scenario::from_toml(&text, "s").expect("validates");
    let mut car = CarUnit::new(*scenario.car()).expect("builds");
    // SAFETY: valid pointers; handles freed once.
    unsafe {
        let mut h = ptr::null_mut();
        assert_eq!(
            antislip_car_f64_from_scenario(text.as_ptr().cast(), text.len(), &mut h),
            AntislipStatus::Ok,
            "{}",
            last_error()
        );
        assert_eq!(antislip_car_f64_axle_count(h), 4);
        for k in 0..400 {
            let i = CarInput::<f64> {
                time_s: f64::from(k) * 1e-3,
                wheel_speeds_rad_s: [51.0, 50.0, 49.0, 48.0, 0.0, 0.0, 0.0, 0.0],
                acceleration_m_s2: Some(-1.0),
                vehicle_speed_m_s: Some(22.0),
                demand: BrakeDemand::Deceleration(1.2),
                ..CarInput::default()
            };
            let mut out = AntislipCarOutputF64::default_for_test();
            assert_eq!(
                antislip_car_f64_update(h, &c_input(&i), &mut out),
                AntislipStatus::Ok
            );
            assert_car_eq(&out, &car.update(&i), 4, k as usize);
        }
        antislip_car_f64_free(h);

        let mut u = ptr::null_mut();
        assert_eq!(
            antislip_axle_f64_from_scenario(text.as_ptr().cast(), text.len(), 2, &mut u),
            AntislipStatus::Ok
        );
        let mut unit = AntiSlipUnit::new(scenario.car().units[2]).expect("builds");
        for k in 0..100 {
            let input = UnitInput {
                wheel_speed_rad_s: 50.0 - f64::from(k) * 0.01,
                vehicle_speed_m_s: 22.0,
                vehicle_speed_bound_m_s: Some(22.5),
                demand_torque_n_m: 9_000.0,
                applied_torque_n_m: Some(8_000.0),
                resistance_force_n: 300.0,
            };
            let mut out = AntislipAxleOutputF64::default_for_test();
            let c_in = AntislipAxleInputF64 {
                wheel_speed_rad_s: input.wheel_speed_rad_s,
                vehicle_speed_m_s: 22.0,
                vehicle_speed_bound_m_s: 22.5,
                demand_torque_n_m: 9_000.0,
                applied_torque_n_m: 8_000.0,
                resistance_force_n: 300.0,
                has_vehicle_speed_bound: 1,
                has_applied_torque: 1,
            };
            assert_eq!(
                antislip_axle_f64_update(u, &c_in, &mut out),
                AntislipStatus::Ok
            );
            assert_axle_eq(&out, &unit.update(&input));
        }
        assert_eq!(
            antislip_axle_f64_from_scenario(text.as_ptr().cast(), text.len(), 4, &mut u),
            AntislipStatus::InvalidArgument
        );
        antislip_axle_f64_free(u);
    }
}

/// Every status has its own message; an unknown code says so.
#[test]
fn every_status_has_a_message() {
    let mut seen = std::collections::HashSet::new();
    for s in AntislipStatus::ALL {
        // SAFETY: static NUL-terminated strings.
        let m = unsafe { CStr::from_ptr(antislip_status_message(s as i32)) };
        assert!(!m.to_bytes().is_empty());
        assert!(seen.insert(m.to_owned()), "{s:?}'s message is not unique");
    }
    // SAFETY: as above.
    let unknown = unsafe { CStr::from_ptr(antislip_status_message(99)) };
    assert_eq!(unknown.to_str(), Ok("unknown status"));
    // SAFETY: as above.
    let version = unsafe { CStr::from_ptr(antislip_version()) };
    assert_eq!(version.to_str(), Ok(env!("CARGO_PKG_VERSION")));
}

/// Creating a car needs less than 2 MiB of stack (the README's figure): a
/// thread with exactly that much creates, updates and frees each kind.
#[test]
fn create_fits_a_two_mib_stack() {
    std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(|| {
            // SAFETY: valid pointers; handles freed once.
            unsafe {
                let c = AntislipCarConfigF64::default();
                let mut h = ptr::null_mut();
                assert_eq!(antislip_car_f64_new(&c, &mut h), AntislipStatus::Ok);
                let i = AntislipCarInputF64::default();
                assert_eq!(
                    antislip_car_f64_update(h, &i, ptr::null_mut()),
                    AntislipStatus::Ok
                );
                antislip_car_f64_free(h);
                let c = AntislipCarConfigF32::default();
                let mut h = ptr::null_mut();
                assert_eq!(antislip_car_f32_new(&c, &mut h), AntislipStatus::Ok);
                antislip_car_f32_free(h);
            }
        })
        .expect("spawns")
        .join()
        .expect("no stack overflow");
}

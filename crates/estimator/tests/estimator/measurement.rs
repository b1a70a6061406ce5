//! Measurement: wheel-side and body-side reconstruction of μ from analytic
//! trajectories, the filter, bad input, the ideal pass-through.
// Index loops read as the matrix formulas they check.
#![allow(clippy::needless_range_loop)]

use antislip_estimator::{
    AdhesionCurve, Measurement, MeasurementConfig, MeasurementInput, MeasurementSide, Preset, Real,
};

const M: f64 = 8000.0;
const J: f64 = 240.0;
const R: f64 = 0.5;
const G: f64 = 9.81;

/// The inputs of a braking wheelset whose slip follows `slip(t)` while the
/// vehicle speed follows `speed(t)` (both analytic, with derivatives), on
/// the curve `curve`: ω = (v − v_s)/r, T_b = F_a r − J ω̇ (6), f + W =
/// −m v̇ − F_a (5).
fn inputs(
    t: f64,
    curve: &impl AdhesionCurve<f64>,
    speed: impl Fn(f64) -> (f64, f64),
    slip: impl Fn(f64) -> (f64, f64),
) -> (MeasurementInput<f64>, f64, f64) {
    let (v, dv) = speed(t);
    let (vs, dvs) = slip(t);
    let mu = curve.mu(vs);
    let force = mu * M * G;
    let (w, dw) = ((v - vs) / R, (dv - dvs) / R);
    (
        MeasurementInput {
            vehicle_speed: v,
            wheel_speed: w,
            brake_torque: force * R - J * dw,
            resistance_force: -M * dv - force,
        },
        vs,
        mu,
    )
}

fn config(side: MeasurementSide) -> MeasurementConfig<f64> {
    MeasurementConfig {
        side,
        ..MeasurementConfig::default()
    }
}

/// Constant slip and a constant deceleration: every input is a ramp, which
/// the ramp-invariant filter differentiates exactly, so both sides recover
/// μ (and v_s) to rounding once the filter has settled.
#[test]
fn constant_slip_is_reconstructed_exactly() {
    let dry = Preset::Dry.curve::<f64>();
    for side in [MeasurementSide::Wheel, MeasurementSide::Body] {
        for vs0 in [0.3, 1.2, 3.0] {
            let mut m = Measurement::new(config(side)).unwrap();
            let settle = m.settling_samples() as usize;
            assert_eq!(settle, 12);
            let dv = -dry.mu(vs0) * G; // the deceleration adhesion allows
            for k in 0..100 {
                let t = 0.016 * k as f64;
                let (input, vs, mu) = inputs(t, &dry, |t| (25.0 + dv * t, dv), |_| (vs0, 0.0));
                let out = m.update(&input);
                if k < settle {
                    assert!(out.is_none(), "sample {k}");
                } else if k > 60 {
                    let s = out.unwrap();
                    assert!((s.slip_velocity - vs).abs() < 1e-9, "{side:?} {k}: {s:?}");
                    assert!((s.mu - mu).abs() < 1e-9, "{side:?} {k}: {s:?} vs μ {mu}");
                }
            }
        }
    }
}

/// A slip swinging 0.5 ± 0.4 m/s at 0.5 Hz while the train brakes: the
/// filtered pairs (v̂_s, μ̂) stay on the curve within 2e-3 (the filter delays
/// slip and adhesion alike), and match the true μ 2/ω_c = 64 ms earlier
/// within 5e-3. Both sides agree to 1e-6 (the inputs are consistent).
#[test]
fn moving_slip_is_reconstructed_on_the_curve() {
    let wet = Preset::WetMoving.curve::<f64>();
    let w = core::f64::consts::PI; // 0.5 Hz
    let slip = |t: f64| (0.9 + 0.6 * libm::sin(w * t), 0.6 * w * libm::cos(w * t));
    let speed = |t: f64| (25.0 - 0.8 * t, -0.8);
    let mut wheel = Measurement::new(config(MeasurementSide::Wheel)).unwrap();
    let mut body = Measurement::new(config(MeasurementSide::Body)).unwrap();
    let delay = 2.0 / (2.0 * core::f64::consts::PI * 5.0);
    let (mut on_curve, mut delayed, mut sides): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for k in 0..400 {
        let t = 0.016 * k as f64;
        let (input, _, _) = inputs(t, &wet, speed, slip);
        let (a, b) = (wheel.update(&input), body.update(&input));
        if k < 60 {
            continue;
        }
        let (a, b) = (a.unwrap(), b.unwrap());
        on_curve = on_curve.max((a.mu - wet.mu(a.slip_velocity)).abs());
        delayed = delayed.max((a.mu - wet.mu(slip(t - delay).0)).abs());
        sides = sides
            .max((a.mu - b.mu).abs())
            .max((a.slip_velocity - b.slip_velocity).abs());
    }
    println!("on curve {on_curve:.2e}, against the delayed truth {delayed:.2e}, sides {sides:.2e}");
    assert!(on_curve < 2e-3, "{on_curve}");
    assert!(delayed < 5e-3, "{delayed}");
    assert!(sides < 1e-6, "{sides}");
}

/// The filter's DC gain is 1 and a ramp's derivative is exact; checked
/// through the filtered channels.
#[test]
fn filter_has_unit_gain_and_exact_ramp_derivative() {
    for cutoff in [0.5, 5.0, 31.25] {
        let mut m = Measurement::new(MeasurementConfig {
            cutoff_frequency: cutoff,
            ..MeasurementConfig::default()
        })
        .unwrap();
        for k in 0..2000 {
            let t = 0.016 * k as f64;
            let _ = m.update(&MeasurementInput {
                vehicle_speed: 3.0 + 2.0 * t,
                wheel_speed: 7.0,
                brake_torque: 1000.0,
                resistance_force: -5.0 * t,
            });
        }
        let f = m.filtered();
        let t = 0.016 * 1999.0;
        let lag = 2.0 / (2.0 * core::f64::consts::PI * cutoff);
        assert!((f[0][1] - 2.0).abs() < 1e-9, "{cutoff}: {f:?}");
        assert!(
            (f[0][0] - (3.0 + 2.0 * (t - lag))).abs() < 1e-7,
            "{cutoff}: {f:?}"
        );
        assert!((f[1][0] - 7.0).abs() < 1e-9 && f[1][1].abs() < 1e-9);
        assert!((f[2][0] - 1000.0).abs() < 1e-7);
        assert!((f[3][1] + 5.0).abs() < 1e-9);
    }
    // A tiny ω_c·h (series branch of the coefficients) works too.
    let mut m = Measurement::new(MeasurementConfig {
        cutoff_frequency: 1.0,
        period: 1e-4,
        ..MeasurementConfig::default()
    })
    .unwrap();
    for k in 0..200_000 {
        let t = 1e-4 * k as f64;
        let _ = m.update(&MeasurementInput {
            vehicle_speed: 2.0 * t,
            ..MeasurementInput::default()
        });
    }
    assert!((m.filtered()[0][1] - 2.0).abs() < 1e-8);
}

#[test]
fn bad_input_is_skipped_and_ideal_passes_through() {
    let mut m = Measurement::<f64>::new(config(MeasurementSide::Wheel)).unwrap();
    let good = MeasurementInput {
        vehicle_speed: 20.0,
        wheel_speed: 39.0,
        brake_torque: 5000.0,
        resistance_force: 0.0,
    };
    for _ in 0..20 {
        let _ = m.update(&good);
    }
    let state = m.filtered();
    let bad = MeasurementInput {
        wheel_speed: f64::NAN,
        ..good
    };
    assert_eq!(m.update(&bad), None);
    assert_eq!(m.rejected(), 1);
    assert_eq!(m.filtered(), state);
    assert!(m.update(&good).is_some());

    let mut ideal = Measurement::<f64>::new(config(MeasurementSide::Ideal)).unwrap();
    for _ in 0..50 {
        assert_eq!(ideal.update(&good), None);
    }
    let s = ideal.ideal(1.2, 0.28).unwrap();
    assert_eq!((s.slip_velocity, s.mu), (1.2, 0.28));
    assert_eq!(ideal.ideal(f64::NAN, 0.28), None);
}

#[test]
fn invalid_measurement_configs_are_refused() {
    for (config, name) in [
        (
            MeasurementConfig {
                cutoff_frequency: 40.0, // above Nyquist at 16 ms
                ..MeasurementConfig::default()
            },
            "measurement.cutoff_frequency",
        ),
        (
            MeasurementConfig {
                period: 0.0,
                ..MeasurementConfig::default()
            },
            "measurement.period",
        ),
        (
            MeasurementConfig {
                inertia: f64::NAN,
                ..MeasurementConfig::default()
            },
            "measurement.inertia",
        ),
    ] {
        let e = Measurement::new(config).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
}

/// f32 reconstructs the constant-slip case to f32 precision.
#[test]
fn f32_wheel_side() {
    let mut m = Measurement::<f32>::new(MeasurementConfig::default()).unwrap();
    let (mu, vs, dv) = (0.2_f32, 1.0_f32, -0.2_f32 * 9.81);
    let mut last = None;
    for k in 0..100 {
        let v = 20.0 + dv * 0.016 * k as f32;
        last = m.update(&MeasurementInput {
            vehicle_speed: v,
            wheel_speed: (v - vs) / 0.5,
            brake_torque: mu * 8000.0 * 9.81 * 0.5 - 240.0 * dv / 0.5,
            resistance_force: 0.0,
        });
    }
    let s = last.unwrap();
    assert!(
        (s.mu - mu).abs() < 1e-4 && (s.slip_velocity - vs).abs() < 1e-3,
        "{s:?}"
    );
    let _ = Real::abs(1.0_f32);
}

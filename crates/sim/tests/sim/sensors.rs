//! Sensors and actuator against closed forms.

// std's exp is an independent reference to the crate's libm here.
#![allow(clippy::disallowed_methods)]

use antislip_sim::{Actuator, ActuatorConfig, Faults, SensorConfig, Sensors, VehicleState};

fn state(speed: f64, wheel_speed: f64) -> VehicleState {
    let mut s = VehicleState {
        speed,
        ..VehicleState::default()
    };
    s.wheel_speeds[0] = wheel_speed;
    s
}

fn feed(sensors: &mut Sensors, omega: impl Fn(f64) -> f64, until: f64, dt: f64) {
    let steps = (until / dt).round() as usize;
    for k in 1..=steps {
        let t = k as f64 * dt;
        let w = omega(t);
        sensors.observe(t, dt, &state(0.5 * w, w), 0.0, 0.0);
    }
}

#[test]
fn tacho_reads_a_constant_wheel_speed_to_the_timer_resolution() {
    let config = SensorConfig {
        pulses_per_revolution: 120,
        ..SensorConfig::default()
    };
    let mut s = Sensors::new(config, 1, 9.81, 1e-4, 1);
    feed(&mut s, |_| 40.0, 1.0, 1e-4);
    let read = s.read(1.0, &Faults::default()).wheel_speeds[0];
    // One edge every 2π/(120·40) = 1.31 ms; a 1 µs timer gives about 1e-3
    // relative error per interval, averaged over the window.
    assert!((read - 40.0).abs() < 40.0 * 2e-3, "{read}");
}

#[test]
fn tacho_reports_zero_for_a_locked_wheel_and_follows_a_ramp_with_half_a_window_of_lag() {
    let config = SensorConfig {
        pulses_per_revolution: 120,
        ..SensorConfig::default()
    };
    let mut s = Sensors::new(config, 1, 9.81, 1e-4, 1);
    // ω falls linearly from 40 rad/s at 20 rad/s².
    feed(&mut s, |t| 40.0 - 20.0 * t, 1.0, 1e-4);
    let read = s.read(1.0, &Faults::default()).wheel_speeds[0];
    let expected = 40.0 - 20.0 * (1.0 - 0.008); // mid-window
    assert!((read - expected).abs() < 0.1, "{read} vs {expected}");
    let mut locked = Sensors::new(config, 1, 9.81, 1e-4, 1);
    feed(&mut locked, |_| 0.0, 0.5, 1e-4);
    assert_eq!(locked.read(0.5, &Faults::default()).wheel_speeds[0], 0.0);
}

#[test]
fn noise_has_the_configured_standard_deviation_and_a_seed_repeats_it() {
    let config = SensorConfig {
        speed_noise_m_s: 0.05,
        ..SensorConfig::default()
    };
    let mut a = Sensors::new(config, 1, 9.81, 1e-3, 42);
    let mut b = Sensors::new(config, 1, 9.81, 1e-3, 42);
    let truth = state(10.0, 20.0);
    a.observe(0.0, 1e-3, &truth, 0.0, 0.0);
    b.observe(0.0, 1e-3, &truth, 0.0, 0.0);
    let n = 20_000;
    let (mut sum, mut sq) = (0.0, 0.0);
    for _ in 0..n {
        let x = a.read(0.0, &Faults::default()).speed;
        assert_eq!(x, b.read(0.0, &Faults::default()).speed);
        sum += x - 10.0;
        sq += (x - 10.0) * (x - 10.0);
    }
    let mean = sum / f64::from(n);
    let std = (sq / f64::from(n) - mean * mean).sqrt();
    assert!(mean.abs() < 4.0 * 0.05 / f64::from(n).sqrt(), "mean {mean}");
    assert!((std - 0.05).abs() < 0.05 * 0.03, "std {std}");
}

#[test]
fn delay_returns_the_state_of_that_long_ago() {
    let config = SensorConfig {
        delay_s: 0.002,
        ..SensorConfig::default()
    };
    let dt = 1e-4;
    let mut s = Sensors::new(config, 1, 9.81, dt, 1);
    feed(&mut s, |t| 10.0 * t, 0.1, dt);
    // ω(t) = 10·t: 2 ms ago it was 10·0.098.
    assert!(
        (s.read(0.1, &Faults::default()).wheel_speeds[0] - 0.98).abs() < 1e-9,
        "{}",
        s.read(0.1, &Faults::default()).wheel_speeds[0]
    );
}

#[test]
fn actuator_lag_follows_the_exponential_and_the_rate_limit_caps_the_slope() {
    let mut lag = Actuator::new(
        ActuatorConfig {
            time_constant_s: 0.02,
            rate_limit_n_m_per_s: 0.0,
        },
        0.0,
    );
    let dt = 1e-4;
    let mut applied = 0.0;
    for _ in 0..200 {
        applied = lag.update(1000.0, dt);
    }
    // After 20 ms = one time constant: 1 − e^(−1).
    assert!(
        (applied - 1000.0 * (1.0 - (-1.0_f64).exp())).abs() < 1e-9,
        "{applied}"
    );
    let mut rate = Actuator::new(
        ActuatorConfig {
            time_constant_s: 0.0,
            rate_limit_n_m_per_s: 5000.0,
        },
        0.0,
    );
    for _ in 0..1000 {
        applied = rate.update(1000.0, dt);
    }
    // 0.1 s at 5000 N·m/s = 500 N·m.
    assert!((applied - 500.0).abs() < 1e-9, "{applied}");
}

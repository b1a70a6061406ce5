//! The measurement front end and the wheel-diameter calibration (model
//! §13) on the programme's low-adhesion car: a noisy tacho no longer makes
//! the implicit STSMC chatter, and a ±3 % wheel-radius error on the leading
//! axle neither locks a wheel above the cut-out nor moves the stop by more
//! than one point of extension.

use antislip_sim::{NullRecorder, run};

use crate::common::scenario;

const CAR: &str = "metro-4-low-adhesion-kalman";
const NOISE: (&str, &str) = ("sensors.wheel_speed_noise_rad_s", "0.05");
const FRONT_END: (&str, &str) = ("front_end.enabled", "true");
const CALIBRATION: (&str, &str) = ("diameter_calibration.enabled", "true");

#[test]
fn the_front_end_keeps_the_noisy_torque_variation_within_3x_the_noiseless() {
    // The goal: total variation ≤ 3× the noiseless run's (without
    // the front end), the RMS tracking error to the true optimum ≤ +50 %.
    let clean = run(&scenario(CAR, &[]), &mut NullRecorder).metrics;
    let noisy = run(&scenario(CAR, &[NOISE]), &mut NullRecorder).metrics;
    let filtered = run(&scenario(CAR, &[NOISE, FRONT_END]), &mut NullRecorder).metrics;
    let tv = |m: &antislip_sim::Metrics| m.torque_total_variation_per_s;
    // Without it the noise multiplies the variation by over 100.
    assert!(
        tv(&noisy) > 100.0 * tv(&clean),
        "{} vs {}",
        tv(&noisy),
        tv(&clean)
    );
    assert!(
        tv(&filtered) <= 3.0 * tv(&clean),
        "{} vs {}",
        tv(&filtered),
        tv(&clean)
    );
    assert!(
        filtered.tracking_rms_error_to_optimum_m_s <= 1.5 * clean.tracking_rms_error_to_optimum_m_s,
        "{} vs {}",
        filtered.tracking_rms_error_to_optimum_m_s,
        clean.tracking_rms_error_to_optimum_m_s
    );
    assert_eq!(filtered.wheel_lock_time_above_cut_out_s, 0.0);
}

#[test]
fn a_calibrated_car_tolerates_a_3_percent_radius_error() {
    let base = [NOISE, FRONT_END, CALIBRATION];
    let reference = run(&scenario(CAR, &base), &mut NullRecorder).metrics;
    let ext = |m: &antislip_sim::Metrics| m.stopping_distance_extension.expect("stops");
    for error in ["-0.03", "0.03"] {
        let fault =
            format!("[{{ kind = \"wheel-radius\", axle = 1, start_s = 0.0, error = {error} }}]");
        let mut set = base.to_vec();
        set.push(("faults", fault.as_str()));
        let m = run(&scenario(CAR, &set), &mut NullRecorder).metrics;
        assert_eq!(m.wheel_lock_time_above_cut_out_s, 0.0, "error {error}");
        assert!(
            (ext(&m) - ext(&reference)).abs() <= 0.01,
            "error {error}: extension {} vs {} without the error",
            ext(&m),
            ext(&reference)
        );
    }
}

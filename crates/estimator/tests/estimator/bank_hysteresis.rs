//! The bank's hysteresis must not stop a real change of surface from moving
//! the estimate. (That it keeps the estimate from flipping while the slip is
//! held at the optimum is shown in closed loop, by the simulator's paper
//! scenario test: settling within 0.5 s after each change.)

use crate::common;

use antislip_estimator::{AdhesionCurve, BankRlsConfig, Float, Preset, Rls, RlsConfig};
use common::{name, sample};

/// A triangle wave in [−1, 1] with a period of 20 samples.
fn wobble(k: u32) -> f64 {
    let phase = f64::from(k % 20) / 10.0;
    if phase < 1.0 {
        2.0 * phase - 1.0
    } else {
        3.0 - 2.0 * phase
    }
}

/// Feeds `n` noise-free samples of `preset` at slips `centre` ± 0.01 m/s;
/// returns the range of the estimated optimum over the last `tail` samples.
fn hold<T: Float>(rls: &mut Rls<T>, preset: Preset, centre: f64, n: u32, tail: u32) -> (f64, f64) {
    let curve = preset.curve::<f64>();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..n {
        let v = centre + 0.01 * wobble(k);
        let _ = rls.update(sample::<T>(v, curve.mu(v)));
        if k + tail >= n {
            let optimum = rls.curve().peak().slip_velocity.to_f64();
            lo = lo.min(optimum);
            hi = hi.max(optimum);
        }
    }
    (lo, hi)
}

fn bank<T: Float>(switch_ratio: f64) -> Rls<T> {
    let mut config = BankRlsConfig::<T>::default();
    config.bank.switch_ratio = T::from_f64(switch_ratio);
    Rls::new(RlsConfig::Bank(config)).expect("the default config is valid")
}

/// Dry-moving → ice-moving (optimum 1.21 → 2.42 m/s), sampled across the
/// new curve's rising part as a controller's search would; in both
/// precisions with the same limit.
fn a_real_change_of_the_optimum_still_moves_the_estimate<T: Float>() {
    let mut rls = bank::<T>(0.01);
    let dry = Preset::DryMoving.curve::<f64>();
    for k in 0..=40 {
        let v = 0.03 * f64::from(k);
        let _ = rls.update(sample::<T>(v, dry.mu(v)));
    }
    hold(&mut rls, Preset::DryMoving, 1.21, 60, 1);
    let mut last = 0.0;
    for centre in [0.6, 1.0, 1.4, 1.8, 2.2] {
        last = hold(&mut rls, Preset::IceMoving, centre, 20, 1).1;
    }
    assert!(
        (last - 2.4198).abs() < 0.05 * 2.4198,
        "{}: estimated optimum {last} m/s, truth 2.42",
        name::<T>()
    );
}

#[test]
fn a_real_change_of_the_optimum_still_moves_the_estimate_f64() {
    a_real_change_of_the_optimum_still_moves_the_estimate::<f64>();
}

#[test]
fn a_real_change_of_the_optimum_still_moves_the_estimate_f32() {
    a_real_change_of_the_optimum_still_moves_the_estimate::<f32>();
}

//! Cost of one period, `ReferenceSpeed::update`, with four axles: the
//! Kalman filter and the fastest axle, in f64 and f32.

use std::hint::black_box;

use antislip_reference_speed::{
    EstimatorKind, ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedInput,
};
use criterion::{Criterion, criterion_group, criterion_main};
use num_traits::Float;

/// 256 periods of a car braking at 1 m/s² whose axle 2 slides every 64
/// periods, with an accelerometer and, half the time, a ground speed, cycled
/// so no branch is always taken.
fn inputs<T: Float>() -> Vec<ReferenceSpeedInput<T>> {
    let c = |x: f64| T::from(x).unwrap_or_else(T::nan);
    (0..256)
        .map(|k| {
            let v = 20.0 - 1e-3 * k as f64;
            let wobble = |i: usize| 0.05 * ((k * 7 + i * 13) as f64 * 0.37).sin();
            let slide = if (k / 64) % 2 == 1 { 1.5 } else { 0.0 };
            let axles = [
                c(v + wobble(0)),
                c(v + wobble(1)),
                c(v - slide + wobble(2)),
                c(v + wobble(3)),
            ];
            ReferenceSpeedInput {
                acceleration_m_s2: Some(c(-1.0 + 0.1 * wobble(4))),
                ground_speed_m_s: (k % 2 == 0).then(|| c(v + wobble(5))),
                ..ReferenceSpeedInput::axles(&axles)
            }
        })
        .collect()
}

fn bench_one<T: Float>(c: &mut Criterion, name: &str, kind: EstimatorKind) {
    let mut estimator = ReferenceSpeed::new(ReferenceSpeedConfig::<T>::with_kind(kind, 4))
        .unwrap_or_else(|e| panic!("{e}"));
    let inputs = inputs::<T>();
    let mut k = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) & 255;
            black_box(estimator.update(black_box(&inputs[k])))
        })
    });
}

fn update(c: &mut Criterion) {
    bench_one::<f64>(c, "update/f64/kalman-4-axles", EstimatorKind::Kalman);
    bench_one::<f32>(c, "update/f32/kalman-4-axles", EstimatorKind::Kalman);
    bench_one::<f64>(
        c,
        "update/f64/fastest-axle-4-axles",
        EstimatorKind::FastestAxle,
    );
    bench_one::<f32>(
        c,
        "update/f32/fastest-axle-4-axles",
        EstimatorKind::FastestAxle,
    );
}

criterion_group!(benches, update);
criterion_main!(benches);

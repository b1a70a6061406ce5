//! Cost of one control period, `Controller::update`, for every law.

use std::hint::black_box;

use antislip_controller::{
    Controller, ControllerConfig, ControllerInput, ControllerKind, Discretisation,
};
use criterion::{Criterion, criterion_group, criterion_main};
use num_traits::Float;

/// 64 inputs around the optimum, cycled so no branch is always taken.
fn inputs<T: Float>() -> Vec<ControllerInput<T>> {
    let c = |x: f64| T::from(x).unwrap_or_else(T::nan);
    (0..64)
        .map(|k| {
            let slip = 1.2 + 0.05 * ((k as f64) * 0.7).sin() + if k % 16 == 0 { 1.0 } else { 0.0 };
            ControllerInput {
                slip_velocity: c(slip),
                reference: c(1.2099),
                reference_rate: c(0.0),
                adhesion_force: c(0.08 * 8000.0 * 9.81),
                resistance_force: c(120.0),
                demand_torque: c(8000.0),
                vehicle_speed: c(20.0 - 0.001 * k as f64),
                vehicle_speed_bound: None,
                wheel_speed: c((20.0 - slip) / 0.5),
            }
        })
        .collect()
}

fn bench_one<T: Float>(c: &mut Criterion, name: &str, kind: ControllerKind, d: Discretisation) {
    let mut controller = Controller::new(ControllerConfig::<T>::with_kind(kind, d))
        .unwrap_or_else(|e| panic!("{e}"));
    let inputs = inputs::<T>();
    let mut k = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            black_box(controller.update(black_box(&inputs[k])))
        })
    });
}

fn update(c: &mut Criterion) {
    use ControllerKind as K;
    use Discretisation as D;
    bench_one::<f64>(c, "update/f64/none", K::None, D::Implicit);
    bench_one::<f64>(c, "update/f64/smc-explicit", K::Smc, D::Explicit);
    bench_one::<f64>(c, "update/f64/smc-implicit", K::Smc, D::Implicit);
    bench_one::<f64>(
        c,
        "update/f64/stsmc-explicit",
        K::SuperTwisting,
        D::Explicit,
    );
    bench_one::<f64>(
        c,
        "update/f64/stsmc-implicit",
        K::SuperTwisting,
        D::Implicit,
    );
    bench_one::<f64>(c, "update/f64/rule-based", K::RuleBased, D::Implicit);
    bench_one::<f32>(
        c,
        "update/f32/stsmc-implicit",
        K::SuperTwisting,
        D::Implicit,
    );
    bench_one::<f32>(c, "update/f32/rule-based", K::RuleBased, D::Implicit);
}

criterion_group!(benches, update);
criterion_main!(benches);

//! Cost of one period: `ValveModulator::update` (both pressure sources) and
//! `BrakeCylinder::update`, f64 and f32.

use std::hint::black_box;

use antislip_pneumatic::{
    BrakeCylinder, CylinderInput, ModulatorInput, PressureSource, Scalar, ValveModulator,
    ValveModulatorConfig, ValveState,
};
use criterion::{Criterion, criterion_group, criterion_main};

/// 64 inputs that cross the band both ways, cycled so no branch is always
/// taken.
fn inputs<T: Scalar>() -> Vec<ModulatorInput<T>> {
    let c = |x: f64| T::from(x).unwrap_or_else(T::nan);
    (0..64)
        .map(|k| {
            let phase = (k as f64) * 0.7;
            ModulatorInput {
                torque_command_n_m: c(8_000.0 + 3_000.0 * phase.sin()),
                demand_pressure_pa: c(380_000.0),
                cylinder_pressure_pa: c(200_000.0 + 60_000.0 * (phase + 1.0).sin()),
            }
        })
        .collect()
}

fn bench_modulator<T: Scalar>(c: &mut Criterion, name: &str, source: PressureSource) {
    let config = ValveModulatorConfig::<T> {
        pressure_source: source,
        ..Default::default()
    };
    let mut modulator = ValveModulator::new(config).unwrap_or_else(|e| panic!("{e}"));
    let inputs = inputs::<T>();
    let mut k = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            black_box(modulator.update(black_box(&inputs[k])))
        })
    });
}

fn bench_cylinder<T: Scalar>(c: &mut Criterion, name: &str) {
    let config = ValveModulatorConfig::<T>::default();
    let mut cylinder = BrakeCylinder::new(config.cylinder).unwrap_or_else(|e| panic!("{e}"));
    let states = [
        ValveState::Apply,
        ValveState::Vent,
        ValveState::Hold,
        ValveState::Vent,
    ];
    let demand = config.cylinder.max_pressure_pa;
    let mut k = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) & 3;
            black_box(cylinder.update(black_box(&CylinderInput {
                valve: states[k],
                demand_pressure_pa: demand,
                duration_s: config.period_s,
            })))
        })
    });
}

fn update(c: &mut Criterion) {
    bench_modulator::<f64>(c, "modulator/f64/transducer", PressureSource::Transducer);
    bench_modulator::<f64>(c, "modulator/f64/model", PressureSource::Model);
    bench_modulator::<f32>(c, "modulator/f32/transducer", PressureSource::Transducer);
    bench_modulator::<f32>(c, "modulator/f32/model", PressureSource::Model);
    bench_cylinder::<f64>(c, "cylinder/f64");
    bench_cylinder::<f32>(c, "cylinder/f32");
}

criterion_group!(benches, update);
criterion_main!(benches);

//! One anti-slip unit update at controller rate (1 ms), f64 and f32: a
//! control-only period, a period that runs the estimator (RLS + search),
//! and the mean over a whole 16 ms estimation period (1 of each 16 updates
//! runs the estimator). The unit is first run 0.5 s on a recorded slip
//! sweep so that its estimator and controller are in a working state; each
//! measured update starts from a clone of that state, taken outside the
//! timing.

use std::hint::black_box;

use antislip_adhesion::Preset;
use antislip_estimator::SearcherConfig;
use antislip_wsp::{
    AdhesionCurve, AntiSlipUnit, MeasurementSide, Oracle, Sample, Scalar, UnitConfig, UnitInput,
};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

/// 16 inputs of one estimation period, and the ideal samples, on a slip
/// sweep over wet rail.
fn inputs<T: Scalar>(k: usize) -> (UnitInput<T>, Sample<T>) {
    let wet = Preset::Wet.curve::<f64>();
    let v = 20.0 - 1e-3 * k as f64;
    let slip = 0.4 + 1.6 * (0.5 + 0.5 * (k as f64 * 0.013).sin());
    (
        UnitInput {
            wheel_speed_rad_s: T::from_f64((v - slip) / 0.5),
            vehicle_speed_m_s: T::from_f64(v),
            vehicle_speed_bound_m_s: None,
            demand_torque_n_m: T::INFINITY,
            applied_torque_n_m: None,
            resistance_force_n: T::from_f64(180.0),
        },
        Sample::new(T::from_f64(slip), T::from_f64(wet.mu(slip))),
    )
}

struct Ideal<T>(Sample<T>);

impl<T: Copy> Oracle<T> for Ideal<T> {
    fn ideal_sample(&mut self) -> Option<Sample<T>> {
        Some(self.0)
    }
}

/// A unit warmed up for 496 periods (31 estimation periods): the next call
/// is an estimation period.
fn warm<T: Scalar>(config: UnitConfig<T>) -> AntiSlipUnit<T> {
    let mut unit = AntiSlipUnit::new(config).expect("valid config");
    for k in 0..496 {
        let (input, sample) = inputs::<T>(k);
        let _ = unit.update_with(&input, &mut Ideal(sample));
    }
    unit
}

fn bench<T: Scalar>(c: &mut Criterion, precision: &str, searcher: &str, config: UnitConfig<T>) {
    let at_estimation = warm(config);
    let mut at_control = at_estimation.clone();
    let (input, sample) = inputs::<T>(496);
    let _ = at_control.update_with(&input, &mut Ideal(sample));
    let (control_input, _) = inputs::<T>(497);
    let period: Vec<_> = (496..512).map(inputs::<T>).collect();
    let mut group = c.benchmark_group(format!("unit update {precision}, {searcher}"));
    group.bench_function("control period", |b| {
        b.iter_batched_ref(
            || at_control.clone(),
            |unit| black_box(unit.update(black_box(&control_input))),
            BatchSize::SmallInput,
        )
    });
    group.bench_function("estimation period", |b| {
        b.iter_batched_ref(
            || at_estimation.clone(),
            |unit| black_box(unit.update_with(black_box(&input), &mut Ideal(sample))),
            BatchSize::SmallInput,
        )
    });
    group.bench_function("16 updates (one estimation period)", |b| {
        b.iter_batched_ref(
            || at_estimation.clone(),
            |unit| {
                for (input, sample) in &period {
                    let _ = black_box(unit.update_with(black_box(input), &mut Ideal(*sample)));
                }
            },
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

fn configs<T: Scalar>() -> [(&'static str, UnitConfig<T>); 2] {
    let mut default = UnitConfig::<T>::default();
    default.estimator.measurement.side = MeasurementSide::Ideal;
    let mut closed_form = default;
    closed_form.estimator.searcher = SearcherConfig::ClosedForm(Default::default());
    [
        ("bank + paper DE (default)", default),
        ("bank + closed form", closed_form),
    ]
}

fn units(c: &mut Criterion) {
    for (name, config) in configs::<f64>() {
        bench(c, "f64", name, config);
    }
    for (name, config) in configs::<f32>() {
        bench(c, "f32", name, config);
    }
}

criterion_group!(benches, units);
criterion_main!(benches);

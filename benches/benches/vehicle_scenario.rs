//! Issue 14's performance goal, end to end in the library, without
//! logging: the 4-axle metro car stopping from 80 km/h on low adhesion with
//! the paper's DE on every axle and the Kalman reference speed
//! (`scenarios/metro-4-low-adhesion-kalman.toml`, about 60 s simulated, goal
//! < 2 s) side by side with the paper's single-wheelset scenario A
//! (`scenarios/paper-straight.toml`, 6 s simulated), in one run.
//!
//! `cargo bench -p antislip-benches --bench vehicle_scenario`.

use std::hint::black_box;

use antislip_sim::{NullRecorder, Scenario, run};
use criterion::{Criterion, criterion_group, criterion_main};

fn scenario(file: &str) -> Scenario {
    let path = format!("{}/../scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn vehicle_scenario(c: &mut Criterion) {
    let cases = [
        (
            "metro-4 low adhesion, Kalman (paper DE x 4 axles)",
            "metro-4-low-adhesion-kalman.toml",
        ),
        (
            "paper-straight, scenario A (paper DE x 1)",
            "paper-straight.toml",
        ),
    ];
    let scenarios: Vec<(&str, Scenario)> = cases
        .iter()
        .map(|&(name, file)| (name, scenario(file)))
        .collect();
    for (name, s) in &scenarios {
        let result = run(s, &mut NullRecorder);
        println!(
            "{name}: {:.1} s simulated, {:?}",
            result.final_time_s, result.stop_reason
        );
    }
    let mut group = c.benchmark_group("4-axle stop vs scenario A");
    group.sample_size(10);
    for (name, s) in &scenarios {
        group.bench_function(*name, |b| b.iter(|| run(black_box(s), &mut NullRecorder)));
    }
    group.finish();
}

criterion_group!(benches, vehicle_scenario);
criterion_main!(benches);

//! Issue 14's performance goal, end to end in the library, without
//! logging: the 4-axle metro car stopping from 80 km/h on low adhesion with
//! the paper's DE on every axle and the Kalman reference speed
//! (`scenarios/metro-4-low-adhesion-kalman.toml`, 44.6 s simulated, goal
//! < 2 s) side by side with the paper's single-wheelset scenario A
//! (`scenarios/paper-straight.toml`, 6 s simulated), in one run. The car's
//! stop twice: as `antislip run` runs it (on the estimation periods its
//! four units at once, on the machine's cores: the calling thread and the
//! simulator's pool of one fewer threads) and with the units one after the
//! other (inside a one-thread rayon pool); the results are the same bits.
//!
//! `cargo bench -p antislip-benches --bench vehicle_scenario`.
//!
//! `… --bench vehicle_scenario -- --calls K CASE` runs only CASE K times,
//! without criterion, for a processor-time measurement that other processes
//! on the same cores do not inflate (`/usr/bin/time -f %U`, or `perf
//! record`): CASE is `car` (the units at once), `car-one-thread` (the units
//! one after the other) or `a` (scenario A).

use std::hint::black_box;

use antislip_sim::{NullRecorder, Scenario, run};
use criterion::{Criterion, criterion_group};

fn scenario(file: &str) -> Scenario {
    let path = format!("{}/../scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// `--calls K CASE`: runs CASE K times and returns true (see the module's
/// documentation); false without `--calls`.
fn calls_only() -> bool {
    let argv: Vec<String> = std::env::args().collect();
    let Some(p) = argv.iter().position(|a| a == "--calls") else {
        return false;
    };
    let usage = |why: &str| -> ! {
        eprintln!(
            "vehicle_scenario: {why}; usage: --calls K CASE (CASE: car, car-one-thread or a)"
        );
        std::process::exit(2)
    };
    let calls: u32 = match argv.get(p + 1).map(|k| k.parse()) {
        Some(Ok(k)) => k,
        _ => usage("K must be a count of runs"),
    };
    let case = argv.get(p + 2).map_or("", String::as_str);
    let file = match case {
        "car" | "car-one-thread" => "metro-4-low-adhesion-kalman.toml",
        "a" => "paper-straight.toml",
        _ => usage(&format!("no case {case:?}")),
    };
    let s = scenario(file);
    // Inside a rayon pool (of one thread) the units run one after the
    // other, as in the criterion case; outside, as `antislip run` runs them.
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    for _ in 0..calls {
        if case == "car-one-thread" {
            black_box(one_thread.install(|| run(black_box(&s), &mut NullRecorder)));
        } else {
            black_box(run(black_box(&s), &mut NullRecorder));
        }
    }
    true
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
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    println!(
        "cores: {} (the car's units at once: this thread and {} more)",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        std::thread::available_parallelism().map_or(0, |n| n.get() - 1),
    );
    let mut group = c.benchmark_group("4-axle stop vs scenario A");
    group.sample_size(10);
    for (name, s) in &scenarios {
        group.bench_function(*name, |b| b.iter(|| run(black_box(s), &mut NullRecorder)));
    }
    let (name, car) = &scenarios[0];
    group.bench_function(format!("{name}, units one after the other"), |b| {
        b.iter(|| one_thread.install(|| run(black_box(car), &mut NullRecorder)))
    });
    group.finish();
}

criterion_group!(benches, vehicle_scenario);

fn main() {
    if calls_only() {
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}

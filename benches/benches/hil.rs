//! Issue 22's performance goal: the four-axle 80 km/h stop
//! (`scenarios/metro-4-low-adhesion-kalman.toml`, with the wheel-side
//! measurement: an outside controller has no oracle) in lock-step over UDP
//! on 127.0.0.1 costs at most 1 s of wall time more than the in-process
//! run. Side by side in one run: `antislip run`'s loop, the bench with the
//! car unit behind the frame map in the same process (Loopback: the
//! frames' cost alone), and the bench over UDP with the controller
//! (`antislip_hil::serve`, what `antislip ecu` runs) on another thread,
//! twice: both sockets blocking in the kernel (`Udp::with_spin(0)`: each
//! reply waits for a thread wake-up, as before the poll) and polling
//! first (the default, `antislip_hil::transport::DEFAULT_SPIN`).
//!
//! `cargo bench -p antislip-benches --bench hil`.

use std::hint::black_box;
use std::thread;
use std::time::{Duration, Instant};

use antislip_hil::transport::DEFAULT_SPIN;
use antislip_hil::{BenchConfig, Ecu, Loopback, Udp, bench_scenario, serve};
use antislip_sim::{NullRecorder, Override, Scenario, run};
use criterion::{Criterion, criterion_group, criterion_main};

fn scenario() -> Scenario {
    let path = format!(
        "{}/../scenarios/metro-4-low-adhesion-kalman.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let side = Override::from_cli("estimator.measurement.side=wheel").expect("an override");
    Scenario::from_file_with_overrides(&path, &[side]).unwrap_or_else(|e| panic!("{e}"))
}

/// One lock-step run over UDP, both sockets polling for `spin` before
/// they block.
fn over_udp(s: &Scenario, config: &BenchConfig, spin: Duration) -> f64 {
    let mut server = Udp::listen(0).expect("a free port").with_spin(spin);
    let port = server.local_port().expect("bound");
    let car = *s.car();
    let controller = thread::spawn(move || {
        let mut ecu = Ecu::new(car).expect("a valid car");
        serve(&mut ecu, &mut server, Some(Duration::from_secs(30))).expect("serves")
    });
    let mut link = Udp::connect(port).expect("a socket").with_spin(spin);
    let (result, _) = bench_scenario(s, &mut link, config, &mut NullRecorder).expect("runs");
    controller.join().expect("the controller");
    result.final_time_s
}

fn hil(c: &mut Criterion) {
    let s = scenario();
    let config = BenchConfig::default();
    let reference = run(&s, &mut NullRecorder);
    let mut link = Loopback::new(Ecu::new(*s.car()).expect("a valid car"));
    let (local, _) = bench_scenario(&s, &mut link, &config, &mut NullRecorder).expect("runs");
    assert_eq!(local.metrics, reference.metrics, "the bench equals the run");
    println!(
        "{}: {:.1} s simulated, {:?}",
        s.name(),
        reference.final_time_s,
        reference.stop_reason
    );
    // Interleaved side by side (a shared machine's load drifts over the
    // minutes criterion's groups take one after the other): each round
    // times one in-process run and one lock-step UDP run back to back.
    for round in 1..=3 {
        let t = Instant::now();
        black_box(run(&s, &mut NullRecorder));
        let local = t.elapsed().as_secs_f64();
        let t = Instant::now();
        black_box(over_udp(&s, &config, Duration::ZERO));
        let blocking = t.elapsed().as_secs_f64();
        let t = Instant::now();
        black_box(over_udp(&s, &config, DEFAULT_SPIN));
        let udp = t.elapsed().as_secs_f64();
        println!(
            "round {round}: in-process {local:.3} s, lock-step UDP blocking {blocking:.3} s ({:+.3} s), polling {udp:.3} s ({:+.3} s)",
            blocking - local,
            udp - local
        );
    }
    let mut group = c.benchmark_group("4-axle 80 km/h stop: in-process vs lock-step HiL");
    group.sample_size(10);
    group.bench_function("in-process (antislip run)", |b| {
        b.iter(|| run(black_box(&s), &mut NullRecorder))
    });
    group.bench_function("bench, loopback (frames, no UDP)", |b| {
        b.iter(|| {
            let mut link = Loopback::new(Ecu::new(*s.car()).expect("a valid car"));
            bench_scenario(black_box(&s), &mut link, &config, &mut NullRecorder).expect("runs")
        })
    });
    group.bench_function(
        "bench, lock-step over UDP, blocking (controller thread)",
        |b| b.iter(|| over_udp(black_box(&s), &config, Duration::ZERO)),
    );
    group.bench_function(
        "bench, lock-step over UDP, polling (controller thread)",
        |b| b.iter(|| over_udp(black_box(&s), &config, DEFAULT_SPIN)),
    );
    group.finish();
}

criterion_group!(benches, hil);
criterion_main!(benches);

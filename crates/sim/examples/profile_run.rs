//! Runs a scenario file N times without logging and prints the mean wall time:
//! `cargo run --release -p antislip-sim --example profile_run -- FILE [N] [key=value …]`.
mod common;

fn main() {
    let args = common::Args::from_env();
    let n: u32 = args.number(0, 10);
    let scenario = args.scenario();
    let start = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(antislip_sim::run(
            &scenario,
            &mut antislip_sim::NullRecorder,
        ));
    }
    println!(
        "{:.3} ms per run",
        start.elapsed().as_secs_f64() * 1e3 / f64::from(n)
    );
}

//! Prints every estimator period of a scenario run in a time window:
//! `cargo run --release -p antislip-sim --example trace_estimator -- FILE FROM TO [key=value …]`.
fn main() {
    let mut args = std::env::args().skip(1);
    let file = args
        .next()
        .unwrap_or_else(|| "scenarios/paper-straight.toml".into());
    let from: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let to: f64 = args
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or(f64::INFINITY);
    let overrides: Vec<(String, String)> = args
        .filter_map(|a| a.split_once('=').map(|(k, v)| (k.to_owned(), v.to_owned())))
        .collect();
    let scenario = antislip_sim::Scenario::from_file_with_overrides(&file, &overrides)
        .unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        });
    let mut log = antislip_sim::MemoryRecorder::default();
    antislip_sim::run(&scenario, &mut log);
    let mut k = 0;
    for (t, e) in log.estimator.iter().filter(|(t, _)| *t >= from && *t < to) {
        while k + 1 < log.plant.len() && log.plant[k + 1].0 <= *t {
            k += 1;
        }
        let x = log.plant.get(k).map_or(f64::NAN, |p| p.1.position_m);
        println!(
            "{t:.3} x={x:6.2} vs={:.4} mu={:.5} xi={:+.5} c=[{:.4},{:.4}] a={:.4} b={:.4} opt={:.3} pk={:.4} true=({:.3},{:.4})",
            e.sample_slip_m_s,
            e.sample_mu,
            e.prior_error,
            e.c1,
            e.c2,
            e.a,
            e.b,
            e.optimal_slip_m_s,
            e.peak_mu,
            e.true_optimal_slip_m_s,
            e.true_peak_mu
        );
    }
}

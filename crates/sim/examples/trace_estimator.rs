//! Prints every estimator period of a scenario run in a time window:
//! `cargo run --release -p antislip-sim --example trace_estimator -- FILE FROM TO [key=value …]`.
mod common;

fn main() {
    let args = common::Args::from_env();
    let from: f64 = args.number(0, 0.0);
    let to: f64 = args.number(1, f64::INFINITY);
    let scenario = args.scenario();
    let mut log = antislip_sim::MemoryRecorder::default();
    antislip_sim::run(&scenario, &mut log);
    let mut k = 0;
    for (t, e) in log.axles[0]
        .estimator
        .iter()
        .filter(|(t, _)| *t >= from && *t < to)
    {
        while k + 1 < log.axles[0].plant.len() && log.axles[0].plant[k + 1].0 <= *t {
            k += 1;
        }
        let x = log.axles[0]
            .plant
            .get(k)
            .map_or(f64::NAN, |p| p.1.position_m);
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

//! Prints, per 0.25 s window of a scenario run, the brake torque's total
//! variation and the range of the slip reference and its estimate (for
//! inspecting where chattering comes from):
//! `cargo run --release -p antislip-sim --example dump_estimator -- FILE [key=value …]`.
mod common;

fn main() {
    let scenario = common::Args::from_env().scenario();
    let mut log = antislip_sim::MemoryRecorder::default();
    antislip_sim::run(&scenario, &mut log);
    if let Ok(at) = std::env::var("PEEK") {
        let at: f64 = at.parse().unwrap_or(2.3);
        for ((t, p), (_, c)) in log.axles[0]
            .plant
            .iter()
            .zip(&log.axles[0].controller)
            .filter(|(p, _)| p.0 >= at && p.0 < at + 0.05)
        {
            println!(
                "{t:.3} T={:8.1} cmd={:8.1} ctrl={:8.1} s={:+.5} u={:+.3} usw={:+.4} ref={:.4} slip={:.4} lim={}",
                p.applied_torque_n_m,
                c.command_torque_n_m,
                c.control_torque_n_m,
                c.s_m_s,
                c.desired_s_dot_m_s2,
                c.u_sw_m_s2,
                c.reference_m_s,
                p.slip_m_s,
                c.limit
            );
        }
        return;
    }
    let window = 0.25;
    let mut start = 0.0;
    while start < log.axles[0].plant.last().map_or(0.0, |p| p.0) {
        let end = start + window;
        let plant: Vec<_> = log.axles[0]
            .plant
            .iter()
            .filter(|(t, _)| *t >= start && *t < end)
            .collect();
        let ctrl: Vec<_> = log.axles[0]
            .controller
            .iter()
            .filter(|(t, _)| *t >= start && *t < end)
            .collect();
        let est: Vec<_> = log.axles[0]
            .estimator
            .iter()
            .filter(|(t, _)| *t >= start && *t < end)
            .collect();
        let tv: f64 = plant
            .windows(2)
            .map(|w| (w[1].1.applied_torque_n_m - w[0].1.applied_torque_n_m).abs())
            .sum();
        let range = |xs: &mut dyn Iterator<Item = f64>| {
            xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            })
        };
        let r = range(&mut ctrl.iter().map(|c| c.1.reference_m_s));
        let e = range(&mut est.iter().map(|c| c.1.optimal_slip_m_s));
        let s = range(&mut plant.iter().map(|p| p.1.slip_m_s));
        println!(
            "{start:5.2}-{end:5.2} s: torque TV {tv:9.0} N·m  ref [{:.3}, {:.3}]  estimate [{:.3}, {:.3}]  slip [{:.3}, {:.3}]",
            r.0, r.1, e.0, e.1, s.0, s.1
        );
        start = end;
    }
}

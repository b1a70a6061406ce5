//! Prints the reference-speed estimate against the truth every STEP
//! seconds of a run (issue 23): t, v, v̂ − v, σ_v, b̂, the axles used and
//! sliding, dead reckoning, the leading unit's cut-out, and each axle's
//! true slip: `cargo run -p antislip-sim --example speed_trace -- FILE
//! [STEP_S (0: the summary only)] [FROM_S] [TO_S] [key=value …]`.

mod common;

fn main() {
    let args = common::Args::from_env();
    let step: f64 = args.number(0, 0.5);
    let from: f64 = args.number(1, 0.0);
    let to: f64 = args.number(2, f64::INFINITY);
    let scenario = args.scenario();
    let mut log = antislip_sim::MemoryRecorder::default();
    let result = antislip_sim::run(&scenario, &mut log);
    let mut next = if step > 0.0 { from } else { f64::INFINITY };
    // The summary of the speed_bound test: braking samples (leading
    // demand > 0, v > 0).
    let (mut n, mut beyond, mut nees) = (0_usize, 0_usize, 0.0);
    let mut margin = f64::INFINITY;
    for (k, ((_, v), (_, s))) in log.vehicle.iter().zip(&log.speed).enumerate() {
        let c = log.axles[0].controller[k].1;
        let e = v.speed_estimate_m_s - v.speed_m_s;
        if c.demand_torque_n_m > 0.0 && v.speed_m_s > 0.0 {
            n += 1;
            beyond += usize::from(e.abs() > 3.0 * s.variance_m2_s2.sqrt());
            nees += e * e / s.variance_m2_s2;
        }
        for a in &log.axles {
            if a.controller[k].1.cut_out && (k == 0 || !a.controller[k - 1].1.cut_out) {
                margin = margin.min(e + 3.0 * s.variance_m2_s2.sqrt());
            }
        }
    }
    println!(
        "braking {n}: beyond 3σ {:.2} %, mean NEES {:.2}, v̂+3σ−v at cut-outs {margin:+.3}",
        100.0 * beyond as f64 / n as f64,
        nees / n as f64
    );
    for (k, ((t, v), (_, s))) in log.vehicle.iter().zip(&log.speed).enumerate() {
        if *t + 1e-9 < next || *t > to {
            continue;
        }
        next = *t + step;
        let slips: Vec<String> = log
            .axles
            .iter()
            .map(|a| format!("{:+.3}", a.plant[k].1.slip_m_s))
            .collect();
        let c = log.axles[0].controller[k].1;
        println!(
            "t {t:7.3} v {:7.3} e {:+.4} σ {:.4} z {:+6.1} b {:+.4} a {:+.3} used {:04b} slid {:04b} dr {} cut {} dem {:5.0} slip [{}]",
            v.speed_m_s,
            v.speed_estimate_m_s - v.speed_m_s,
            s.variance_m2_s2.sqrt(),
            (v.speed_estimate_m_s - v.speed_m_s) / s.variance_m2_s2.sqrt(),
            s.bias_m_s2,
            s.accelerometer_m_s2,
            s.axles_used,
            s.axles_sliding,
            u8::from(s.dead_reckoning),
            u8::from(c.cut_out),
            c.demand_torque_n_m,
            slips.join(" "),
        );
    }
    println!(
        "{:?} {:.3} s, lock above cut-out {:.3} s",
        result.stop_reason, result.final_time_s, result.metrics.wheel_lock_time_above_cut_out_s
    );
}

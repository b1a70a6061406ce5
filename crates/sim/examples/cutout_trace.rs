//! Prints, for each axle, the true speed v, the reference-speed estimate v̂,
//! its σ (√P_vv), the wheel's circumferential speed r·ω and the unit's
//! cut-out and lock flags around the moment the unit cuts out and the
//! moment the wheel first locks above the cut-out speed (issue 14):
//! `cargo run --release -p antislip-sim --example cutout_trace -- FILE
//! [CUT_OUT_M_S] [WINDOW_S] [key=value …]`.

mod common;

fn main() {
    let args = common::Args::from_env();
    let cut_out: f64 = args.number(0, 1.0);
    let window: f64 = args.number(1, 0.05);
    let scenario = args.scenario();
    let mut log = antislip_sim::MemoryRecorder::default();
    let result = antislip_sim::run(&scenario, &mut log);
    let sigma = |k: usize| {
        log.speed
            .get(k)
            .map_or(0.0, |(_, s)| s.variance_m2_s2.max(0.0).sqrt())
    };
    for (i, axle) in log.axles.iter().enumerate() {
        let first_cut = axle.controller.iter().position(|(_, c)| c.cut_out);
        let first_lock = axle
            .plant
            .iter()
            .position(|(_, p)| p.wheel_locked && p.speed_m_s > cut_out);
        let lock_above = axle
            .plant
            .iter()
            .filter(|(_, p)| p.wheel_locked && p.speed_m_s > cut_out)
            .count();
        println!(
            "axle {}: cut out at {:?} s, first lock above {cut_out} m/s at {:?} s, {lock_above} periods locked above",
            i + 1,
            first_cut.map(|k| axle.controller[k].0),
            first_lock.map(|k| axle.plant[k].0),
        );
        for (name, moment) in [("cut-out", first_cut), ("lock", first_lock)] {
            let Some(k0) = moment else { continue };
            let t0 = axle.plant[k0].0;
            println!("  around the {name} (t0 = {t0:.3} s):");
            for (k, (t, p)) in axle.plant.iter().enumerate() {
                if (*t - t0).abs() > window + 1e-9 || k % 5 != 0 && k != k0 {
                    continue;
                }
                let (_, v) = log.vehicle[k];
                let (_, c) = axle.controller[k];
                println!(
                    "    t {t:8.3} v {:6.3} v̂ {:6.3} v̂−v {:+6.3} σ {:6.4} rω {:6.3} T {:6.0}/{:6.0} cut {} lock {}",
                    p.speed_m_s,
                    v.speed_estimate_m_s,
                    v.speed_estimate_m_s - p.speed_m_s,
                    sigma(k),
                    p.speed_m_s - p.slip_m_s,
                    c.command_torque_n_m,
                    c.demand_torque_n_m,
                    u8::from(c.cut_out),
                    u8::from(p.wheel_locked),
                );
            }
        }
    }
    println!(
        "{:?} {:.3} s, lock above cut-out {:.3} s",
        result.stop_reason, result.final_time_s, result.metrics.wheel_lock_time_above_cut_out_s
    );
}

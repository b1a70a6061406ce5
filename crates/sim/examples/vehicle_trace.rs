//! Prints the vehicle and the reference-speed estimate of a run at a given
//! interval: `cargo run --release -p antislip-sim --example vehicle_trace --
//! FILE [EVERY_S] [key=value …]`.

mod common;

fn main() {
    let args = common::Args::from_env();
    let every: f64 = args.number(0, 0.5);
    let scenario = args.scenario();
    let mut log = antislip_sim::MemoryRecorder::default();
    let result = antislip_sim::run(&scenario, &mut log);
    let mut next = 0.0;
    for (k, (t, v)) in log.vehicle.iter().enumerate() {
        if *t + 1e-9 < next {
            continue;
        }
        next += every;
        let s = log.speed.get(k).map(|(_, s)| *s).unwrap_or_default();
        let axles: Vec<String> = log
            .axles
            .iter()
            .map(|a| {
                let (_, p) = a.plant[k];
                let (_, c) = a.controller[k];
                format!(
                    "slip {:6.3} T {:7.0} ref {:5.3}",
                    p.slip_m_s, c.command_torque_n_m, c.reference_m_s
                )
            })
            .collect();
        println!(
            "{t:7.3} v {:7.3} v̂ {:7.3} a {:6.3} used {:04b} slide {:04b} health {:#06x} bias {:6.3} | {}",
            v.speed_m_s,
            v.speed_estimate_m_s,
            v.acceleration_m_s2,
            s.axles_used,
            s.axles_sliding,
            s.health,
            s.bias_m_s2,
            axles.join(" | ")
        );
    }
    println!("{:?} {:.3}", result.stop_reason, result.final_time_s);
}

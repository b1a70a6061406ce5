use antislip_reference_speed::*;
fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let mut c = ReferenceSpeedConfig::<f64>::default();
    c.kalman.axle_noise_m_s = args[0];
    c.kalman.bias_walk_m_s2_per_sqrt_s = args[1];
    let mut k = ReferenceSpeed::new(c).unwrap();
    let mut worst = 0.0f64;
    let h = 1e-3;
    let mut v = 30.0;
    for n in 0..13000 {
        let sliding = n >= 3000;
        let a = if sliding { -0.8 } else { -1.0 };
        v += h * a;
        let t = (n as f64 - 2999.0) * h;
        let y = if sliding { 27.0 - 4.0 * t } else { v };
        let mut i = ReferenceSpeedInput::axles(&[y, y, y, y]);
        i.acceleration_m_s2 = Some(a + 1e-4 * ((n % 7) as f64 - 3.0));
        let o = k.update(&i);
        if sliding {
            worst = worst.max((o.speed_m_s - v).abs());
        }
        if n >= 2990 && n % 50 == 0 && n < 3500 {
            println!(
                "{n} v={v:.4} est={:.4} err={:+.4} b={:+.5} sd={:.5} used={} nu0={:+.4}",
                o.speed_m_s,
                o.speed_m_s - v,
                o.bias_m_s2,
                o.variance_m2_s2.sqrt(),
                o.axles_used,
                o.innovations_m_s[0]
            );
        }
    }
    println!("worst {worst}");
}

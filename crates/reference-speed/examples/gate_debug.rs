//! Debug: the one-sliding-axle scenario of tests/sliding.rs.
#[path = "../tests/common/mod.rs"]
mod common;
use antislip_reference_speed::*;
use common::*;
fn main() {
    let s = Sensors::default();
    let mut noise = Noise::new(7);
    let mut car = Car::new(25.0);
    let mut kalman = estimator(EstimatorKind::Kalman, 4);
    for k in 0..5000 {
        let am = car.step(-1.0, &s, &mut noise);
        let t = k as f64 * H;
        let slip = if (1.0..4.0).contains(&t) {
            (6.0 * (t - 1.0)).min(1.2)
        } else {
            0.0
        };
        let axles: Vec<f64> = (0..4)
            .map(|i| car.axle(0.0, &s, &mut noise) - if i == 2 { slip } else { 0.0 })
            .collect();
        let o = kalman.update(&input(&axles, Some(am), None, None));
        if (1000..1400).contains(&k) && (o.axles_used != 0b1011 || k % 20 == 0) {
            println!(
                "{k} err={:+.4} used={:04b} nu={:?} flags={:?}",
                o.speed_m_s - car.v,
                o.axles_used,
                o.innovations_m_s[..4]
                    .iter()
                    .map(|x| (x * 1000.0).round() / 1000.0)
                    .collect::<Vec<_>>(),
                o.axle_flags[..4]
                    .iter()
                    .map(|f| f.bits())
                    .collect::<Vec<_>>()
            );
        }
    }
}

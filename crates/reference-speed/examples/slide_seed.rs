//! Debug: the all-sliding scenario of tests/sliding.rs for one seed.
#[path = "../tests/common/mod.rs"]
mod common;
use antislip_reference_speed::*;
use common::*;
fn main() {
    let seed: u64 = std::env::args().nth(1).unwrap().parse().unwrap();
    let s = Sensors::default();
    let mut noise = Noise::new(seed);
    let mut car = Car::new(33.0);
    let mut kalman = estimator(EstimatorKind::Kalman, 4);
    let coast = 30000;
    let roll = coast + 3000;
    let slide = 10000;
    let mut slide_start = 0.0;
    for k in 0..roll + slide {
        let sliding = k >= roll;
        let a = if sliding {
            -0.8
        } else if k < coast {
            -0.1
        } else {
            -1.0
        };
        let am = car.step(a, &s, &mut noise);
        if k == roll {
            slide_start = car.v;
        }
        let axles: Vec<f64> = (0..4)
            .map(|_| {
                if sliding {
                    let t = (k - roll + 1) as f64 * H;
                    (slide_start - 4.0 * t + noise.normal(s.axle_sd)).max(0.0)
                } else {
                    car.axle(0.0, &s, &mut noise)
                }
            })
            .collect();
        let o = kalman.update(&input(&axles, Some(am), None, None));
        if k >= roll - 2000 && (k % 500 == 0 || (sliding && k - roll < 200 && k % 20 == 0)) {
            println!(
                "{k} err={:+.4} b={:+.5} (true {:+.5}) sd={:.4} sdb={:.5} used={:04b} h={}",
                o.speed_m_s - car.v,
                o.bias_m_s2,
                car.bias,
                o.variance_m2_s2.sqrt(),
                o.bias_variance_m2_s4.sqrt(),
                o.axles_used,
                o.health
            );
        }
    }
}

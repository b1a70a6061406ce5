//! The anti-slip unit as a brake controller embeds it, closing the loop on
//! the simulator's plant (RK4 at 0.1 ms, the unit every 1 ms, its
//! estimator every 16 ms inside): dry → wet at 1 s, emergency braking from
//! 20 m/s. The wheel never locks, the slip holds the true optimum, and the
//! f32 unit follows the f64 one to a fraction of a mm/s.

use antislip_adhesion::Preset;
use antislip_estimator::{MeasurementSide, Sample};
use antislip_sim::{
    Plant, PlantInput, PlantState, RunningResistance, Surface, SurfaceModel, WheelsetParams,
};
use antislip_wsp::{AntiSlipUnit, NoOracle, Oracle, Scalar, UnitConfig, UnitInput};

/// The plant's true slip and μ, the ideal measurement of model §4; none
/// while the wheel rolls (v_s ≤ 0.05 m/s), where a sample says nothing
/// about the peak.
struct Truth {
    slip: f64,
    mu: f64,
}

impl<T: Scalar> Oracle<T> for Truth {
    fn ideal_sample(&mut self) -> Option<Sample<T>> {
        (self.slip > 0.05).then(|| Sample::new(T::from_f64(self.slip), T::from_f64(self.mu)))
    }
}

fn surface(t: f64) -> Surface {
    Surface {
        previous: None,
        current: SurfaceModel::DoubleExponential(
            if t < 1.0 { Preset::Dry } else { Preset::Wet }.curve(),
        ),
        weight: 1.0,
    }
}

/// Runs 2 s of emergency braking with the unit in precision `T`; returns
/// the slip [m/s] after every control period.
fn run_loop<T: Scalar>(side: MeasurementSide, oracle: bool) -> Vec<f64> {
    let plant = Plant {
        wheelset: WheelsetParams::default(),
        resistance: RunningResistance::default(),
    };
    let w = plant.wheelset;
    let mut config = UnitConfig::<T>::default().with_nominal_axle(
        T::from_f64(w.mass_kg),
        T::from_f64(w.inertia_kg_m2),
        T::from_f64(w.radius_m),
        T::from_f64(w.gravity_m_s2),
    );
    config.estimator.measurement.side = side;
    let mut unit = AntiSlipUnit::new(config).expect("valid config");
    let mut state = PlantState {
        position: 0.0,
        speed: 20.0,
        wheel_speed: 40.0,
    };
    let mut slips = Vec::new();
    for k in 0..2000 {
        let s = surface(f64::from(k) * 1e-3);
        let slip = state.slip_velocity(w.radius_m);
        let input = UnitInput {
            wheel_speed_rad_s: T::from_f64(state.wheel_speed),
            vehicle_speed_m_s: T::from_f64(state.speed),
            vehicle_speed_bound_m_s: None,
            demand_torque_n_m: T::INFINITY,
            applied_torque_n_m: None,
            resistance_force_n: T::from_f64(plant.resistance.force(state.speed)),
        };
        let out = if oracle {
            let mut truth = Truth {
                slip,
                mu: s.mu(slip, state.speed),
            };
            unit.update_with(&input, &mut truth)
        } else {
            unit.update_with(&input, &mut NoOracle)
        };
        let torque = out.torque_n_m.to_f64();
        for _ in 0..10 {
            state = plant.step(
                &state,
                &PlantInput {
                    brake_torque: torque,
                    curve_resistance: 0.0,
                    surface: &s,
                },
                1e-4,
            );
        }
        slips.push(state.slip_velocity(w.radius_m));
    }
    slips
}

/// The optimum of Table 1's dry and wet curves [m/s] (the same for both).
const OPTIMUM: f64 = 1.2099;

#[test]
fn the_unit_holds_the_optimum_without_locking() {
    let f64_slips = run_loop::<f64>(MeasurementSide::Ideal, true);
    let f32_slips = run_loop::<f32>(MeasurementSide::Ideal, true);
    let mut apart: f64 = 0.0;
    for (k, (&v64, &v32)) in f64_slips.iter().zip(&f32_slips).enumerate() {
        assert!(
            v64 < 5.0 && v32 < 5.0,
            "no lock: slips {v64}, {v32} m/s at {k} ms"
        );
        if k >= 100 {
            // Within 5 % of the true optimum once the approach is over,
            // through the change of surface at 1 s.
            assert!(
                (v64 - OPTIMUM).abs() < 0.0605,
                "f64 slip {v64} m/s at {k} ms"
            );
            // f32: the same 5 %, and it follows the f64 loop closely. The
            // bank computes in f32 there: measured 1.3e-4 m/s apart at
            // worst (2.3e-4 when the f32 bank computed in f64; 9.4e-3 when
            // its first fit after the change detector's reset was recentred
            // from Σ μ̂², in f32; 0.42 m/s before the bank's ridge stopped
            // depending on the precision's trace bound).
            assert!(
                (v32 - OPTIMUM).abs() < 0.0605,
                "f32 slip {v32} m/s at {k} ms"
            );
            apart = apart.max((v32 - v64).abs());
            assert!(
                (v32 - v64).abs() < 1e-3,
                "f32 {v32} and f64 {v64} m/s apart at {k} ms"
            );
        }
    }
    println!("f32 and f64 slips at most {apart:.1e} m/s apart");
}

#[test]
fn the_unit_needs_no_oracle() {
    // What a brake controller has: speeds and its own commands, through the
    // measurement (model §4) on the wheel side and the body side.
    for side in [MeasurementSide::Wheel, MeasurementSide::Body] {
        for slips in [run_loop::<f64>(side, false), run_loop::<f32>(side, false)] {
            for (k, &v) in slips.iter().enumerate() {
                // No lock, and the approach overshoots the optimum by less
                // than 0.4 m/s (measured: 0.34 wheel side, 0.32 body side).
                assert!(v < OPTIMUM + 0.4, "{side:?}: slip {v} m/s at {k} ms");
                // After 0.6 s within 10 % of the optimum (measured: 8.2 %
                // wheel side, 6.6 % body side, through the change to wet
                // rail at 1 s), in both precisions.
                if k >= 600 {
                    assert!(
                        (v - OPTIMUM).abs() < 0.1 * OPTIMUM,
                        "{side:?}: slip {v} m/s at {k} ms"
                    );
                }
            }
        }
    }
}

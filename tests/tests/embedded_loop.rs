//! The core crates driven directly, as a brake controller that embeds them
//! would (estimator every 16 ms, reference shaper and controller every 1 ms),
//! on the simulator's plant: dry → wet at 1 s. The wheel never locks, the
//! slip stays near the true optimum, and an f32 build of the same loop
//! follows the f64 one to a fraction of a mm/s.

use antislip_adhesion::{AdhesionCurve, Preset};
use antislip_controller::{
    Controller, ControllerConfig, ControllerInput, ReferenceShaper, ReferenceShaperConfig,
};
use antislip_estimator::{EstimatorConfig, OnlineEstimator, Sample};
use antislip_sim::{
    Plant, PlantInput, PlantState, RunningResistance, Surface, SurfaceModel, WheelsetParams,
};

/// Runs 2 s of emergency braking; returns the slip [m/s] at every control period.
fn run_loop(single_precision: bool) -> Vec<f64> {
    let plant = Plant {
        wheelset: WheelsetParams::default(),
        resistance: RunningResistance::default(),
    };
    let surface = |t: f64| Surface {
        previous: None,
        current: SurfaceModel::DoubleExponential(
            if t < 1.0 { Preset::Dry } else { Preset::Wet }.curve(),
        ),
        weight: 1.0,
    };
    let mut estimator64 =
        OnlineEstimator::<f64>::new(EstimatorConfig::default()).expect("default config");
    let mut estimator32 =
        OnlineEstimator::<f32>::new(EstimatorConfig::default()).expect("default config");
    let mut controller64 =
        Controller::<f64>::new(ControllerConfig::default()).expect("default config");
    let mut controller32 =
        Controller::<f32>::new(ControllerConfig::default()).expect("default config");
    let weight = plant.wheelset.normal_load();
    let mut state = PlantState {
        position: 0.0,
        speed: 20.0,
        wheel_speed: 40.0,
    };
    let (mut reference, mut curve) = (1.2, Preset::Dry.curve::<f64>());
    let mut shaper = ReferenceShaper::new(ReferenceShaperConfig::<f64>::default(), reference)
        .expect("default config");
    let mut torque = 0.0;
    let mut slips = Vec::new();
    for k in 0..2000 {
        let t = f64::from(k) * 1e-3;
        let s = surface(t);
        let slip = state.slip_velocity(0.5);
        if k % 16 == 0 && slip > 0.05 {
            let mu = s.mu(slip, state.speed);
            if single_precision {
                let out = estimator32.update(Sample::new(slip as f32, mu as f32));
                reference = f64::from(out.optimal_slip);
                let p = out.parameters.map(f64::from);
                curve = antislip_adhesion::DoubleExponential::from_array(p)
                    .expect("projected estimate");
            } else {
                let out = estimator64.update(Sample::new(slip, mu));
                reference = out.optimal_slip;
                curve = estimator64.rls().curve();
            }
        }
        let (shaped, rate) = shaper.update(reference);
        let input = ControllerInput {
            slip_velocity: slip,
            reference: shaped,
            reference_rate: rate,
            adhesion_force: curve.mu(slip) * weight,
            resistance_force: plant.resistance.force(state.speed),
            demand_torque: f64::INFINITY,
            vehicle_speed: state.speed,
            wheel_speed: state.wheel_speed,
        };
        torque = if single_precision {
            let i = ControllerInput {
                slip_velocity: input.slip_velocity as f32,
                reference: input.reference as f32,
                reference_rate: input.reference_rate as f32,
                adhesion_force: input.adhesion_force as f32,
                resistance_force: input.resistance_force as f32,
                demand_torque: f32::INFINITY,
                vehicle_speed: input.vehicle_speed as f32,
                wheel_speed: input.wheel_speed as f32,
            };
            f64::from(controller32.update(&i).torque)
        } else {
            controller64.update(&input).torque
        };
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
        slips.push(state.slip_velocity(0.5));
    }
    let _ = torque;
    slips
}

#[test]
fn the_embedded_loop_holds_the_optimum_without_locking() {
    let f64_slips = run_loop(false);
    let f32_slips = run_loop(true);
    let mut apart: f64 = 0.0;
    for (k, (&v64, &v32)) in f64_slips.iter().zip(&f32_slips).enumerate() {
        assert!(
            v64 < 5.0 && v32 < 5.0,
            "no lock: slips {v64}, {v32} m/s at {k} ms"
        );
        if k >= 100 {
            // f64: within 5 % of the true optimum 1.2099 m/s once the
            // approach is over, through the change of surface at 1 s.
            assert!(
                (v64 - 1.2099).abs() < 0.0605,
                "f64 slip {v64} m/s at {k} ms"
            );
            // f32: the same 5 %, and it follows the f64 loop closely. The
            // bank computes in f32 there: measured 1.3e-4 m/s apart at
            // worst (2.3e-4 when the f32 bank computed in f64; 9.4e-3 when
            // its first fit after the change detector's reset was recentred
            // from Σ μ̂², in f32; 0.42 m/s before the bank's ridge stopped
            // depending on the precision's trace bound).
            assert!(
                (v32 - 1.2099).abs() < 0.0605,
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

//! Links the core crates into a `no_std` staticlib with its own panic
//! handler. If any of them pulls in `std`, the build fails with a duplicate
//! `panic_impl` lang item. Built only by the test script, on its own:
//! `cargo build -p antislip-nostd-check` (with `--no-default-features` on the
//! core crates through the workspace dependency declarations).
#![no_std]

use antislip_adhesion::{AdhesionCurve, Preset};

/// The peak slip velocity [m/s] of the wet preset, in f32: references the
/// core crates so they are linked.
pub extern "C" fn antislip_wet_peak() -> f32 {
    Preset::Wet.curve::<f32>().peak().slip_velocity
}

/// The cylinder pressure \[Pa\] after 10 ms of venting from full, in f32,
/// through the default valve modulator's model: references the pneumatic
/// crate so it is linked.
pub extern "C" fn antislip_vented_pressure() -> f32 {
    use antislip_pneumatic::{
        BrakeCylinderConfig, ModulatorInput, PressureSource, ValveModulator, ValveModulatorConfig,
        ValveState,
    };
    let config = ValveModulatorConfig::<f32> {
        pressure_source: PressureSource::Model,
        ..ValveModulatorConfig::default()
    };
    let Ok(mut modulator) = ValveModulator::new(config) else {
        return f32::NAN;
    };
    let out = modulator.update(&ModulatorInput {
        torque_command_n_m: 0.0,
        demand_pressure_pa: 380_000.0,
        cylinder_pressure_pa: 0.0,
    });
    let cylinder = BrakeCylinderConfig::<f32>::default();
    if out.valve == ValveState::Vent {
        cylinder.pressure_after(cylinder.max_pressure_pa, ValveState::Vent, 0.0, 0.01)
    } else {
        f32::NAN
    }
}

/// The first Kalman reference speed [m/s] from four axle readings [m/s], in
/// f32 (0 on a configuration error, which the default never is): references
/// the reference-speed crate so it is linked.
pub extern "C" fn antislip_reference_speed(axles: &[f32; 4]) -> f32 {
    use antislip_reference_speed::{ReferenceSpeed, ReferenceSpeedConfig, ReferenceSpeedInput};
    ReferenceSpeed::new(ReferenceSpeedConfig::<f32>::default())
        .map(|mut estimator| {
            estimator
                .update(&ReferenceSpeedInput::axles(axles))
                .speed_m_s
        })
        .unwrap_or(0.0)
}

/// The torque [N·m] the default anti-slip unit commands in its first
/// period, in f32: references the unit crate so it is linked.
pub extern "C" fn antislip_unit_first_torque() -> f32 {
    use antislip_wsp::{AntiSlipUnit, UnitConfig, UnitInput};
    let Ok(mut unit) = AntiSlipUnit::new(UnitConfig::<f32>::default()) else {
        return f32::NAN;
    };
    unit.update(&UnitInput {
        wheel_speed_rad_s: 39.0,
        vehicle_speed_m_s: 20.0,
        vehicle_speed_bound_m_s: None,
        demand_torque_n_m: 10_000.0,
        applied_torque_n_m: None,
        resistance_force_n: 0.0,
    })
    .torque_n_m
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    loop {}
}

/// The first axle's torque command \[N·m\] of a two-axle f32 car given its
/// speed in an emergency brake, one period: references the car crate so
/// it is linked.
pub extern "C" fn antislip_car_first_command() -> f32 {
    use antislip_car::{AxleNominal, BrakeDemand, CarConfig, CarInput, CarUnit, RunningResistance};
    let config = CarConfig::<f32, 2>::uniform(
        2,
        16_000.0,
        9.81,
        RunningResistance::osrd_commuter_share(16_000.0),
        AxleNominal::default(),
        antislip_wsp::UnitConfig::default(),
    );
    let Ok(mut car) = CarUnit::new(config) else {
        return f32::NAN;
    };
    let out = car.update(&CarInput {
        wheel_speeds_rad_s: [40.0, 40.0],
        vehicle_speed_m_s: Some(20.0),
        demand: BrakeDemand::Maximum,
        ..CarInput::default()
    });
    out.torque_commands_n_m[0]
}

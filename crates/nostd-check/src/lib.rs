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

#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    loop {}
}

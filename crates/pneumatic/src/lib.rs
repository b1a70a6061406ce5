#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

mod cylinder;
mod error;
mod modulator;
mod scalar;
mod valve;

pub use cylinder::{
    BrakeCylinder, BrakeCylinderConfig, CylinderInput, CylinderOutput, NORMAL_PRESSURE_PA,
};
pub use error::ConfigError;
pub use modulator::{
    HoldPreferringConfig, ModulatorCounters, ModulatorFault, ModulatorInput, ModulatorKind,
    ModulatorOutput, PressureSource, ValveCause, ValveModulator, ValveModulatorConfig,
    shared_valve_command,
};
pub use scalar::Scalar;
pub use valve::ValveState;

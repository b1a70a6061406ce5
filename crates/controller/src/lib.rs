#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

mod config;
mod controller;
mod error;
mod families;
mod gains;
mod io;
pub mod law;
mod minmax;
mod num;
mod reference;

pub use config::{
    ControllerConfig, ControllerKind, Discretisation, Feedforward, LowSpeed, PlantModel,
    RuleBasedConfig, RulePhases, SmcGains, SuperTwistingGains,
};
pub use controller::{BrakeController, Controller};
pub use error::ConfigError;
pub use families::{ObserverConfig, PerturbationEsConfig, SlidingModeEsConfig};
pub use gains::{
    GainWarning, GainWarnings, Significant, SuperTwistingTuning, check_gains, condition_48_bound,
    explicit_smc_chattering, explicit_super_twisting_chattering, tune_super_twisting,
};
pub use io::{
    ActiveLimit, ControllerInput, ControllerOutput, Diagnostics, FallbackCause, LawDiagnostics,
    RulePhase, RuleState,
};
pub use reference::{ReferenceShaper, ReferenceShaperConfig};

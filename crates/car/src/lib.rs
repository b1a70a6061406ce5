#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

mod calibration;
mod car;
mod config;
mod error;
mod io;

pub use calibration::DiameterCalibrationConfig;
pub use car::{CarUnit, Sequential, UnitRunner, axles_flagged, unit_holds};
pub use config::{AxleNominal, BrakeDemand, CarConfig, RunningResistance};
pub use error::CarConfigError;
pub use io::{CarHealth, CarInput, CarOutput};

/// The most axles a car has (the reference-speed estimator's limit: one
/// bit per axle in its masks).
pub use antislip_reference_speed::MAX_AXLES;

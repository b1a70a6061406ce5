#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

mod config;
mod error;
mod estimator;
mod io;
mod sqrt_cov;
mod tacho;

pub use config::{
    EstimatorKind, GRAVITY_M_S2, KalmanConfig, MAX_AXLES, ReferenceSpeedConfig, TachoCheckConfig,
    periods,
};
pub use error::ConfigError;
pub use estimator::ReferenceSpeed;
pub use io::{AxleFlags, Health, ReferenceSpeedInput, ReferenceSpeedOutput};

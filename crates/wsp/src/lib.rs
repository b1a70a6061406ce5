#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

mod config;
mod error;
mod front_end;
mod io;
mod oracle;
mod unit;

pub use config::UnitConfig;
pub use error::ConfigError;
pub use front_end::FrontEndConfig;
pub use io::{EstimationStep, UnitHealth, UnitInput, UnitOutput};
pub use oracle::{NoOracle, Oracle};
pub use unit::AntiSlipUnit;

// Re-exported so an embedder needs no other antislip crate for the basics.
pub use antislip_adhesion::{AdhesionCurve, DoubleExponential, Peak};
pub use antislip_controller::{
    ActiveLimit, ControllerConfig, ControllerKind, Diagnostics, Discretisation,
    ReferenceShaperConfig, RuleState,
};
pub use antislip_estimator::{
    EstimatorConfig, EstimatorOutput, Health, MeasurementConfig, MeasurementSide, Sample,
};

/// The float types the unit computes in: `f32` (MCUs with a single-precision
/// FPU) or `f64` (simulation) — what both the estimator
/// ([`antislip_estimator::Float`]: libm transcendentals, nalgebra's static
/// matrices) and the controller ([`num_traits::Float`]) compute in.
/// Blanket-implemented; name it in bounds.
pub trait Scalar: antislip_estimator::Float + num_traits::Float {}

impl<T: antislip_estimator::Float + num_traits::Float> Scalar for T {}

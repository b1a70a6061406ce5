#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

mod bank;
mod error;
mod estimator;
mod fit;
mod float;
mod lane;
mod measurement;
mod projection;
mod recursive;
mod rls;
mod sample;
pub mod search;

pub use bank::{BANK_RATES, BANK_RATIOS, BankConfig, BankRls, BankRlsConfig};
pub use error::ConfigError;
pub use estimator::{EstimatorConfig, EstimatorOutput, Health, MAX_WINDOW, OnlineEstimator};
pub use fit::{
    CommonConfig, InitialEstimate, Rejection, RejectionCounts, RlsDiagnostics, UpdateStatus,
};
pub use float::Float;
pub use measurement::{
    Measurement, MeasurementConfig, MeasurementInput, MeasurementSide, PeriodMean,
};
pub use projection::Projection;
pub use recursive::{RecursiveRls, RecursiveRlsConfig};
pub use rls::{Rls, RlsConfig, RlsVariant};
pub use sample::Sample;
pub use search::{
    BracketConfig, Brent, ClosedForm, ClosedFormConfig, DeConfig, DifferentialEvolution,
    GoldenSection, MAX_POPULATION, OptimumSearch, SearchResult, Searcher, SearcherConfig,
    SearcherKind, mutation_factor,
};

// Re-exported so users need not depend on the adhesion crate for the basics.
pub use antislip_adhesion::{AdhesionCurve, DoubleExponential, Preset, Real};

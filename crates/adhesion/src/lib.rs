#![cfg_attr(not(any(test, feature = "std")), no_std)]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

#[cfg(all(target_arch = "x86_64", feature = "avx512"))]
mod avx512;
mod curve;
mod double_exponential;
mod error;
mod golden;
mod lanes;
mod polach;
mod presets;
mod rails;
mod sliding_floor;

/// The scalar type, owned by `antislip-numeric` (re-exported here: the core
/// crates name it `antislip_adhesion::Real`).
pub use antislip_numeric::Real;
#[cfg(all(target_arch = "x86_64", feature = "avx512"))]
pub use avx512::V4;
pub use curve::{AdhesionCurve, Peak, numeric_peak};
pub use double_exponential::{DoubleExponential, DoubleExponentialParams};
pub use error::ParameterError;
pub use golden::{GoldenBracket, golden_section_max};
pub use lanes::LaneExp;
pub use polach::{DEFAULT_STIFFNESS, MIN_SPEED, Polach, PolachCurve, PolachParams};
pub use presets::Preset;
pub use rails::MeasuredRail;
pub use sliding_floor::{POLACH_SLIDING_RATIO, SlidingFloor};

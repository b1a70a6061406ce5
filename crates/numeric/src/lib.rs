#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod error;
mod exp_f32;
mod num;
mod real;

pub use error::{ParameterError, owner};
pub use num::{GRAVITY_M_S2, lit, periods};
pub use real::Real;

#![forbid(unsafe_code)]
#![doc = include_str!("../README.md")]

pub mod suite;
pub mod sweep;

pub use sweep::{
    Axis, Cell, Column, ColumnRole, ColumnType, Distribution, Level, RandomVariable, Row,
    RunColumn, StreamFilter, Sweep, SweepError, Variant, stop_reason_name,
};

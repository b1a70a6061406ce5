#![doc = include_str!("../README.md")]

pub mod bench;
pub mod clock;
mod ecu;
pub mod frame;
mod plant;
#[cfg(all(target_os = "linux", feature = "socketcan"))]
pub mod socketcan;
pub mod transport;

pub use bench::{BenchConfig, BenchPlant, BenchStats, Event, Fault, FaultKind, Mode, run_bench};
pub use ecu::{Ecu, EcuStats, Handled, command, serve};
pub use frame::{AxleEstimate, Command, Frame, FrameError, Sense};
pub use plant::{BenchError, bench_scenario};
pub use transport::{Loopback, Transport, Udp};

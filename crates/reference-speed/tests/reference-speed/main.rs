//! The integration tests of `antislip-reference-speed` in one test binary, one
//! module per test file: the crate and its dependencies are linked once, not
//! once per file.

mod common;
mod config;
mod creep;
mod faults;
mod gradient;
mod held;
mod nees;
mod precision;
mod properties;
// Needs `--features serde` (on in the workspace's test run, by feature
// unification).
#[cfg(feature = "serde")]
mod serde;
mod sliding;
mod upper_bound;

//! The integration tests of `antislip-estimator` in one test binary, one module
//! per test file: the crate and its dependencies are linked once, not once per
//! file.

mod bank_hysteresis;
mod common;
mod estimator;
mod measurement;
mod period_mean;
mod property;
mod rls;
mod search;
// Needs `--features serde` (on in the workspace's test run, by feature
// unification).
#[cfg(feature = "serde")]
mod serde;

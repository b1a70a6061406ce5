//! The integration tests of `antislip-controller` in one test binary, one
//! module per test file: the crate and its dependencies are linked once, not
//! once per file.

mod closed_loop;
mod common;
mod families;
mod low_speed;
mod properties;
mod rule_based;
// Needs `--features serde` (on in the workspace's test run, by feature
// unification).
#[cfg(feature = "serde")]
mod serde;
mod supervisor;
mod surrogate;

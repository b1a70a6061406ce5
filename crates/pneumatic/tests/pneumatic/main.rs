//! The integration tests of `antislip-pneumatic` in one test binary, one module
//! per test file: the crate and its dependencies are linked once, not once per
//! file.

mod cylinder;
mod hold_preferring;
mod modulator;
mod properties;
// Needs `--features serde` (on in the workspace's test run, by feature
// unification).
#[cfg(feature = "serde")]
mod serde;

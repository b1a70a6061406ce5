//! The integration tests of `antislip-cli` in one test binary, one module per
//! test file: the crate and its dependencies are linked once, not once per
//! file.

mod cli;
mod common;
mod layout;
mod options;
mod report;
mod safety;
mod suite;
mod sweep;

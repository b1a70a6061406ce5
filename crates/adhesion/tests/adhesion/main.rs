//! The integration tests of `antislip-adhesion` in one test binary, one module
//! per test file: the crate and its dependencies are linked once, not once per
//! file.

mod double_exponential;
mod polach;
mod rails;

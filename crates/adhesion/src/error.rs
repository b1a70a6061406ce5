/// A parameter set that does not describe a physical adhesion curve: the
/// core crates' one parameter-error type, with no owner word ("parameter
/// `c1` must be a finite number"), owned by `antislip-numeric`.
///
/// Names the parameter (as in the paper: `c1`, `a`, `mu0`, …) or the
/// relation between parameters, and the valid range, so a user knows what
/// to change.
pub type ParameterError = antislip_numeric::ParameterError;

pub(crate) use antislip_numeric::error::{finite, positive};

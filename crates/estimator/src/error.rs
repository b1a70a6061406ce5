use core::fmt;

use antislip_numeric::owner;

/// The core crates' parameter error with the estimator's owner word: a
/// parameter named by its path in the `[estimator]` table (`rls.forgetting`,
/// `searcher.f0`) with its valid range, or a relation between parameters
/// with its reason.
pub type ParameterError = antislip_numeric::ParameterError<{ owner::ESTIMATOR }>;

/// A configuration the estimator cannot run with, so a user knows what to
/// change. Returned once, by the constructors; the per-period updates never
/// fail.
///
/// ```
/// use antislip_estimator::{ConfigError, EstimatorConfig};
///
/// let mut config = EstimatorConfig::<f64>::default();
/// config.rls.common_mut().forgetting = 1.5;
/// let e = config.validate().unwrap_err();
/// assert_eq!(e.key(), Some("rls.forgetting"));
/// assert!(matches!(e, ConfigError::Parameter(_)));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConfigError {
    /// A parameter out of its range, or a relation between parameters that
    /// fails.
    Parameter(ParameterError),
    /// The initial estimate β₀ (`rls.initial`) is not a physical
    /// double-exponential curve (the curve's own error, naming c1, c2, a, b).
    InitialEstimate(antislip_adhesion::ParameterError),
}

impl ConfigError {
    /// The key path of the parameter to change, in the `[estimator]` table
    /// (`rls.forgetting`; `rls.initial` for the initial estimate); `None`
    /// for a relation.
    #[must_use]
    pub const fn key(&self) -> Option<&'static str> {
        match self {
            Self::Parameter(e) => e.key(),
            Self::InitialEstimate(_) => Some("rls.initial"),
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Parameter(e) => write!(f, "{e}"),
            Self::InitialEstimate(e) => write!(f, "estimator initial estimate: {e}"),
        }
    }
}

impl core::error::Error for ConfigError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::InitialEstimate(e) => Some(e),
            Self::Parameter(_) => None,
        }
    }
}

impl From<ParameterError> for ConfigError {
    fn from(e: ParameterError) -> Self {
        Self::Parameter(e)
    }
}

impl From<antislip_adhesion::ParameterError> for ConfigError {
    fn from(e: antislip_adhesion::ParameterError) -> Self {
        Self::InitialEstimate(e)
    }
}

/// Small validation helpers: each returns the error naming `parameter`.
pub(crate) mod check {
    use super::{ConfigError, ParameterError};

    pub(crate) fn finite(parameter: &'static str, value: f64) -> Result<f64, ConfigError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(ParameterError::NotFinite { parameter }.into())
        }
    }

    /// `value` finite and inside the range described by `ok`, written `range`.
    pub(crate) fn range(
        parameter: &'static str,
        value: f64,
        range: &'static str,
        ok: impl FnOnce(f64) -> bool,
    ) -> Result<f64, ConfigError> {
        finite(parameter, value)?;
        if ok(value) {
            Ok(value)
        } else {
            Err(out_of_range(parameter, value, range))
        }
    }

    /// The error of `parameter` = `value` outside `range`.
    pub(crate) fn out_of_range(
        parameter: &'static str,
        value: f64,
        range: &'static str,
    ) -> ConfigError {
        ParameterError::OutOfRange {
            parameter,
            value,
            range,
        }
        .into()
    }

    pub(crate) fn positive(parameter: &'static str, value: f64) -> Result<f64, ConfigError> {
        range(parameter, value, "> 0", |v| v > 0.0)
    }

    pub(crate) fn count(
        parameter: &'static str,
        value: usize,
        min: usize,
        max: usize,
        range: &'static str,
    ) -> Result<usize, ConfigError> {
        if (min..=max).contains(&value) {
            Ok(value)
        } else {
            Err(out_of_range(parameter, value as f64, range))
        }
    }

    /// `requirement` must hold, because of `reason`.
    pub(crate) fn relation(
        holds: bool,
        requirement: &'static str,
        reason: &'static str,
    ) -> Result<(), ConfigError> {
        if holds {
            Ok(())
        } else {
            Err(ParameterError::Relation {
                requirement,
                reason,
            }
            .into())
        }
    }
}

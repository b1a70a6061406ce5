use core::fmt;

use num_traits::Float;

/// A configuration that cannot drive a brake controller.
///
/// Names the parameter (by its field path, as in a TOML `[controller]`
/// table) and its valid range, so a user knows what to change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConfigError {
    /// The parameter is NaN (or infinite where infinity has no meaning).
    NotFinite {
        /// Field path of the parameter (`period`, `smc.gamma1`, …).
        parameter: &'static str,
    },
    /// The parameter lies outside its valid range.
    OutOfRange {
        /// Field path of the parameter.
        parameter: &'static str,
        /// The value given (widened to `f64`).
        value: f64,
        /// The valid range, written out (`"> 0"`, `"in [0, 1]"`).
        range: &'static str,
    },
    /// Each parameter is in range but a relation between them fails.
    Relation {
        /// The relation that must hold, written out.
        requirement: &'static str,
        /// Why it is required.
        reason: &'static str,
    },
    /// A name (of a controller kind or a discretisation) that is not known.
    UnknownName {
        /// What was being named (`kind`, `discretisation`).
        parameter: &'static str,
        /// The accepted names, written out.
        expected: &'static str,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotFinite { parameter } => {
                write!(
                    f,
                    "controller parameter `{parameter}` must be a finite number"
                )
            }
            Self::OutOfRange {
                parameter,
                value,
                range,
            } => write!(
                f,
                "controller parameter `{parameter}` = {value} is out of range: it must be {range}"
            ),
            Self::Relation {
                requirement,
                reason,
            } => write!(
                f,
                "controller parameters must satisfy {requirement} ({reason})"
            ),
            Self::UnknownName {
                parameter,
                expected,
            } => write!(
                f,
                "unknown controller {parameter}: expected one of {expected}"
            ),
        }
    }
}

impl core::error::Error for ConfigError {}

/// Widens `value` to `f64` for an error message (NaN if it cannot be).
pub(crate) fn wide<T: Float>(value: T) -> f64 {
    value.to_f64().unwrap_or(f64::NAN)
}

/// Checks that `value` is finite and `> 0`.
pub(crate) fn positive<T: Float>(parameter: &'static str, value: T) -> Result<(), ConfigError> {
    finite(parameter, value)?;
    if value > T::zero() {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            parameter,
            value: wide(value),
            range: "> 0",
        })
    }
}

/// Checks that `value` is finite and `≥ 0`.
pub(crate) fn non_negative<T: Float>(parameter: &'static str, value: T) -> Result<(), ConfigError> {
    finite(parameter, value)?;
    if value >= T::zero() {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            parameter,
            value: wide(value),
            range: ">= 0",
        })
    }
}

/// Checks that `value` is a duration in `(0, ∞]` (∞ allowed: "never").
pub(crate) fn positive_or_infinite<T: Float>(
    parameter: &'static str,
    value: T,
) -> Result<(), ConfigError> {
    if value.is_nan() {
        return Err(ConfigError::NotFinite { parameter });
    }
    if value > T::zero() {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            parameter,
            value: wide(value),
            range: "> 0 (or inf to disable)",
        })
    }
}

/// Checks that `value` is a duration in `[0, ∞]`.
pub(crate) fn non_negative_or_infinite<T: Float>(
    parameter: &'static str,
    value: T,
) -> Result<(), ConfigError> {
    if value.is_nan() {
        return Err(ConfigError::NotFinite { parameter });
    }
    if value >= T::zero() {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            parameter,
            value: wide(value),
            range: ">= 0 (or inf)",
        })
    }
}

/// Checks that `value` is in `[0, 1]`.
pub(crate) fn unit_interval<T: Float>(
    parameter: &'static str,
    value: T,
) -> Result<(), ConfigError> {
    finite(parameter, value)?;
    if value >= T::zero() && value <= T::one() {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            parameter,
            value: wide(value),
            range: "in [0, 1]",
        })
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite<T: Float>(parameter: &'static str, value: T) -> Result<(), ConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::NotFinite { parameter })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_parameter_and_range() {
        let e = positive("period_s", -1.0_f64).unwrap_err();
        let text = format!("{e}");
        assert!(text.contains("`period_s`"));
        assert!(text.contains("> 0"));
        assert!(matches!(
            finite("smc.gamma1_per_s", f64::NAN),
            Err(ConfigError::NotFinite {
                parameter: "smc.gamma1_per_s"
            })
        ));
        assert!(positive_or_infinite("t", f64::INFINITY).is_ok());
        assert!(positive_or_infinite("t", 0.0_f32).is_err());
        assert!(unit_interval("f", 1.5_f64).is_err());
    }
}

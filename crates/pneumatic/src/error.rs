use core::fmt;

use num_traits::Float;

/// A configuration that cannot drive a brake cylinder or a valve modulator.
///
/// Names the parameter (by its field path, as in a TOML table: `period_s`,
/// `cylinder.fill_time_constant_s`, …) and its valid range, so a user knows
/// what to change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConfigError {
    /// The parameter is NaN (or infinite where infinity has no meaning).
    NotFinite {
        /// Field path of the parameter.
        parameter: &'static str,
    },
    /// The parameter lies outside its valid range.
    OutOfRange {
        /// Field path of the parameter.
        parameter: &'static str,
        /// The value given (widened to `f64`).
        value: f64,
        /// The valid range, written out (`"> 0"`, `">= 0"`).
        range: &'static str,
    },
    /// Each parameter is in range but a relation between them fails.
    Relation {
        /// The relation that must hold, written out.
        requirement: &'static str,
        /// Why it is required.
        reason: &'static str,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotFinite { parameter } => {
                write!(
                    f,
                    "pneumatic parameter `{parameter}` must be a finite number"
                )
            }
            Self::OutOfRange {
                parameter,
                value,
                range,
            } => write!(
                f,
                "pneumatic parameter `{parameter}` = {value} is out of range: it must be {range}"
            ),
            Self::Relation {
                requirement,
                reason,
            } => write!(
                f,
                "pneumatic parameters must satisfy {requirement} ({reason})"
            ),
        }
    }
}

impl core::error::Error for ConfigError {}

/// Widens `value` to `f64` for an error message (NaN if it cannot be).
fn wide<T: Float>(value: T) -> f64 {
    value.to_f64().unwrap_or(f64::NAN)
}

/// Checks that `value` is finite.
pub(crate) fn finite<T: Float>(parameter: &'static str, value: T) -> Result<(), ConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::NotFinite { parameter })
    }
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

/// Checks that `value` is a duration in `(0, ∞]` (∞: "never").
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

/// Checks that `value` is finite and in `[low, high]` (`range` spells it).
pub(crate) fn within<T: Float>(
    parameter: &'static str,
    value: T,
    low: T,
    high: T,
    range: &'static str,
) -> Result<(), ConfigError> {
    finite(parameter, value)?;
    if value >= low && value <= high {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            parameter,
            value: wide(value),
            range,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_parameter_and_range() {
        let e = positive("period_s", -1.0_f64).unwrap_err();
        let text = format!("{e}");
        assert!(text.contains("`period_s`"), "{text}");
        assert!(text.contains("-1"), "{text}");
        assert!(text.contains("> 0"), "{text}");
        assert_eq!(
            finite("band_n_m", f32::NAN),
            Err(ConfigError::NotFinite {
                parameter: "band_n_m"
            })
        );
        assert!(non_negative("x", 0.0_f64).is_ok());
        assert!(non_negative("x", -0.5_f64).is_err());
        assert!(positive_or_infinite("t", f64::INFINITY).is_ok());
        assert!(positive_or_infinite("t", 0.0_f32).is_err());
        assert!(positive_or_infinite("t", f32::NAN).is_err());
        assert!(within("p", 2.0_f64, 0.0, 1.0, "in [0, 1]").is_err());
        assert!(within("p", 1.0_f64, 0.0, 1.0, "in [0, 1]").is_ok());
        let r = ConfigError::Relation {
            requirement: "a < b",
            reason: "because",
        };
        assert!(format!("{r}").contains("a < b"));
    }
}

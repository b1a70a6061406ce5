use core::fmt;

use num_traits::Float;

/// A configuration that cannot drive a reference-speed estimator.
///
/// Names the parameter by its field path, as in a TOML
/// `[reference_speed]` table (`d_max_m_s2`, `kalman.axle_noise_m_s`, …),
/// and its valid range, so a user knows what to change.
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
        /// The valid range, written out (`"> 0"`, `"in 1..=8"`).
        range: &'static str,
    },
    /// Each parameter is in range but a relation between them fails, or a
    /// value derived from them is not representable in the float type.
    Relation {
        /// The relation that must hold, written out.
        requirement: &'static str,
        /// Why it is required.
        reason: &'static str,
    },
    /// A name (of an estimator kind) that is not known.
    UnknownName {
        /// What was being named (`kind`).
        parameter: &'static str,
        /// The accepted names, written out.
        expected: &'static str,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotFinite { parameter } => write!(
                f,
                "reference-speed parameter `{parameter}` must be a finite number"
            ),
            Self::OutOfRange {
                parameter,
                value,
                range,
            } => write!(
                f,
                "reference-speed parameter `{parameter}` = {value} is out of range: it must be {range}"
            ),
            Self::Relation {
                requirement,
                reason,
            } => write!(
                f,
                "reference-speed parameters must satisfy {requirement} ({reason})"
            ),
            Self::UnknownName {
                parameter,
                expected,
            } => write!(
                f,
                "unknown reference-speed {parameter}: expected one of {expected}"
            ),
        }
    }
}

impl core::error::Error for ConfigError {}

/// Widens `value` to `f64` for an error message (NaN if it cannot be).
pub(crate) fn wide<T: Float>(value: T) -> f64 {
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

/// Checks that `value` is a duration in `[0, ∞]` (∞: "never").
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
            range: ">= 0 (or inf to disable)",
        })
    }
}

/// Checks that `value` is finite and in `(0, 1]`.
pub(crate) fn ratio<T: Float>(parameter: &'static str, value: T) -> Result<(), ConfigError> {
    finite(parameter, value)?;
    if value > T::zero() && value <= T::one() {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            parameter,
            value: wide(value),
            range: "in (0, 1]",
        })
    }
}

/// Checks that `value` is finite and in `[0, 1)`.
pub(crate) fn fraction<T: Float>(parameter: &'static str, value: T) -> Result<(), ConfigError> {
    finite(parameter, value)?;
    if value >= T::zero() && value < T::one() {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            parameter,
            value: wide(value),
            range: "in [0, 1)",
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
        assert!(text.contains("> 0"), "{text}");
        assert!(text.contains("-1"), "{text}");
        assert_eq!(
            finite("d_max_m_s2", f32::INFINITY),
            Err(ConfigError::NotFinite {
                parameter: "d_max_m_s2"
            })
        );
        assert!(non_negative_or_infinite("t", f64::INFINITY).is_ok());
        assert!(non_negative_or_infinite("t", -1.0_f32).is_err());
        assert!(non_negative_or_infinite("t", f32::NAN).is_err());
        assert!(fraction("f", 1.0_f64).is_err());
        assert!(fraction("f", 0.0_f64).is_ok());
        assert!(non_negative("x", -0.5_f64).is_err());
    }
}

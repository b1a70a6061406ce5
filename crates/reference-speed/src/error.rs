use antislip_numeric::error::{finite_and, not_nan_and};
use antislip_numeric::{ParameterError, owner};
use num_traits::Float;

pub(crate) use antislip_numeric::error::{finite, non_negative, positive, wide};

/// A configuration that cannot drive a reference-speed estimator: the core
/// crates' one [`ParameterError`], owned by this crate ("reference-speed
/// parameter `d_max_m_s2` …").
///
/// Names the parameter by its field path, as in a TOML
/// `[reference_speed]` table (`d_max_m_s2`, `kalman.axle_noise_m_s`, …),
/// and its valid range, so a user knows what to change; or the relation
/// between parameters that fails (or a value derived from them that is not
/// representable in the float type); or an estimator kind that is not
/// known.
pub type ConfigError = ParameterError<{ owner::REFERENCE_SPEED }>;

/// Checks that `value` is a duration in `[0, ∞]` (∞: "never").
pub(crate) fn non_negative_or_infinite<T: Float>(
    parameter: &'static str,
    value: T,
) -> Result<(), ConfigError> {
    not_nan_and(
        parameter,
        value,
        |v| v >= T::zero(),
        ">= 0 (or inf to disable)",
    )
}

/// Checks that `value` is finite and in `(0, 1]`.
pub(crate) fn ratio<T: Float>(parameter: &'static str, value: T) -> Result<(), ConfigError> {
    finite_and(
        parameter,
        value,
        |v| v > T::zero() && v <= T::one(),
        "in (0, 1]",
    )
}

/// Checks that `value` is finite and in `[0, 1)`.
pub(crate) fn fraction<T: Float>(parameter: &'static str, value: T) -> Result<(), ConfigError> {
    finite_and(
        parameter,
        value,
        |v| v >= T::zero() && v < T::one(),
        "in [0, 1)",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `r`, as this crate's error (the checks are generic over the owner).
    fn c(r: Result<(), ConfigError>) -> Result<(), ConfigError> {
        r
    }

    #[test]
    fn messages_name_the_parameter_and_range() {
        let e = c(positive("period_s", -1.0_f64)).unwrap_err();
        let text = format!("{e}");
        // The text of the crate's messages before they had one type.
        assert_eq!(
            text,
            "reference-speed parameter `period_s` = -1 is out of range: it must be > 0"
        );
        assert_eq!(
            ConfigError::Relation {
                requirement: "a < b",
                reason: "why"
            }
            .to_string(),
            "reference-speed parameters must satisfy a < b (why)"
        );
        assert!(text.contains("`period_s`"), "{text}");
        assert!(text.contains("> 0"), "{text}");
        assert!(text.contains("-1"), "{text}");
        assert_eq!(
            c(finite("d_max_m_s2", f32::INFINITY)),
            Err(ConfigError::NotFinite {
                parameter: "d_max_m_s2"
            })
        );
        assert!(non_negative_or_infinite("t", f64::INFINITY).is_ok());
        assert!(non_negative_or_infinite("t", -1.0_f32).is_err());
        assert!(non_negative_or_infinite("t", f32::NAN).is_err());
        assert!(fraction("f", 1.0_f64).is_err());
        assert!(fraction("f", 0.0_f64).is_ok());
        assert!(c(non_negative("x", -0.5_f64)).is_err());
    }
}

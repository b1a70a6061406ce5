use antislip_numeric::{ParameterError, owner};
use num_traits::Float;

pub(crate) use antislip_numeric::error::{
    finite, non_negative, not_nan_and, positive, positive_or_infinite, wide,
};

/// A configuration that cannot drive a brake controller: the core crates'
/// one [`ParameterError`], owned by the controller ("controller parameter
/// `smc.gamma1_per_s` …").
///
/// Names the parameter (by its field path, as in a TOML `[controller]`
/// table) and its valid range, so a user knows what to change; or the
/// relation between parameters that fails; or a name (of a controller kind
/// or a discretisation) that is not known.
pub type ConfigError = ParameterError<{ owner::CONTROLLER }>;

/// Checks that `value` is a duration in `[0, ∞]`.
pub(crate) fn non_negative_or_infinite<T: Float>(
    parameter: &'static str,
    value: T,
) -> Result<(), ConfigError> {
    not_nan_and(parameter, value, |v| v >= T::zero(), ">= 0 (or inf)")
}

/// Checks that `value` is in `[0, 1]`.
pub(crate) fn unit_interval<T: Float>(
    parameter: &'static str,
    value: T,
) -> Result<(), ConfigError> {
    antislip_numeric::error::finite_and(
        parameter,
        value,
        |v| v >= T::zero() && v <= T::one(),
        "in [0, 1]",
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
            "controller parameter `period_s` = -1 is out of range: it must be > 0"
        );
        assert_eq!(
            ConfigError::Relation {
                requirement: "a < b",
                reason: "why"
            }
            .to_string(),
            "controller parameters must satisfy a < b (why)"
        );
        assert!(text.contains("`period_s`"));
        assert!(text.contains("> 0"));
        assert!(matches!(
            c(finite("smc.gamma1_per_s", f64::NAN)),
            Err(ConfigError::NotFinite {
                parameter: "smc.gamma1_per_s"
            })
        ));
        assert!(c(positive_or_infinite("t", f64::INFINITY)).is_ok());
        assert!(c(positive_or_infinite("t", 0.0_f32)).is_err());
        assert!(unit_interval("f", 1.5_f64).is_err());
    }
}

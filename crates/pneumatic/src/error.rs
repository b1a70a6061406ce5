use antislip_numeric::{ParameterError, owner};
use num_traits::Float;

pub(crate) use antislip_numeric::error::{finite, non_negative, positive, positive_or_infinite};

/// A configuration that cannot drive a brake cylinder or a valve modulator:
/// the core crates' one [`ParameterError`], owned by the pneumatic crate
/// ("pneumatic parameter `cylinder.volume_m3` …").
///
/// Names the parameter (by its field path, as in a TOML table: `period_s`,
/// `cylinder.fill_time_constant_s`, …) and its valid range, or the relation
/// between parameters that fails, so a user knows what to change.
pub type ConfigError = ParameterError<{ owner::PNEUMATIC }>;

/// Checks that `value` is finite and in `[low, high]` (`range` spells it).
pub(crate) fn within<T: Float>(
    parameter: &'static str,
    value: T,
    low: T,
    high: T,
    range: &'static str,
) -> Result<(), ConfigError> {
    antislip_numeric::error::finite_and(parameter, value, |v| v >= low && v <= high, range)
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
            "pneumatic parameter `period_s` = -1 is out of range: it must be > 0"
        );
        assert_eq!(
            ConfigError::Relation {
                requirement: "a < b",
                reason: "why"
            }
            .to_string(),
            "pneumatic parameters must satisfy a < b (why)"
        );
        assert!(text.contains("`period_s`"), "{text}");
        assert!(text.contains("-1"), "{text}");
        assert!(text.contains("> 0"), "{text}");
        assert_eq!(
            c(finite("band_n_m", f32::NAN)),
            Err(ConfigError::NotFinite {
                parameter: "band_n_m"
            })
        );
        assert!(c(non_negative("x", 0.0_f64)).is_ok());
        assert!(c(non_negative("x", -0.5_f64)).is_err());
        assert!(c(positive_or_infinite("t", f64::INFINITY)).is_ok());
        assert!(c(positive_or_infinite("t", 0.0_f32)).is_err());
        assert!(c(positive_or_infinite("t", f32::NAN)).is_err());
        assert!(within("p", 2.0_f64, 0.0, 1.0, "in [0, 1]").is_err());
        assert!(within("p", 1.0_f64, 0.0, 1.0, "in [0, 1]").is_ok());
        let r = ConfigError::Relation {
            requirement: "a < b",
            reason: "because",
        };
        assert!(format!("{r}").contains("a < b"));
    }
}

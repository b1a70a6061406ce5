//! The one parameter-error type of the core crates, and the range checks
//! that build it.
//!
//! Every core crate refuses a configuration the same way: it names the
//! parameter by its key path (`period_s`, `smc.gamma1_per_s`,
//! `cylinder.volume_m3`) and the valid range, or the relation between
//! parameters that fails, so a user knows what to change. One type,
//! [`ParameterError`], says that, and is displayed once, here; a crate's
//! `ConfigError` is this type with the crate's owner word
//! ([`owner`]), so its messages read "controller parameter `period_s` = -1
//! is out of range: it must be > 0".

use core::fmt;

use num_traits::Float;

/// Whose parameters a [`ParameterError`] names: the word its message starts
/// with ("controller parameter `period_s` …"). The error type's const
/// parameter; each crate names its own (`ParameterError<{owner::CONTROLLER}>`).
pub mod owner {
    /// No owner word: "parameter `c1` must be a finite number" (the
    /// adhesion curves' parameters, named as in the paper).
    pub const NONE: u8 = 0;
    /// "controller parameter …" (`antislip-controller`).
    pub const CONTROLLER: u8 = 1;
    /// "pneumatic parameter …" (`antislip-pneumatic`).
    pub const PNEUMATIC: u8 = 2;
    /// "reference-speed parameter …" (`antislip-reference-speed`).
    pub const REFERENCE_SPEED: u8 = 3;
    /// "estimator parameter …" (`antislip-estimator`).
    pub const ESTIMATOR: u8 = 4;

    /// The word of `owner` ("" for [`NONE`] and unknown owners).
    pub const fn word(owner: u8) -> &'static str {
        match owner {
            CONTROLLER => "controller",
            PNEUMATIC => "pneumatic",
            REFERENCE_SPEED => "reference-speed",
            ESTIMATOR => "estimator",
            _ => "",
        }
    }
}

/// A parameter (or a relation between parameters) that a core crate
/// refuses, named by its key path, with the valid range; its owner
/// ([`owner`], the const parameter `OWNER`) is the word its message starts
/// with.
///
/// ```
/// use antislip_numeric::{ParameterError, owner};
///
/// let e = ParameterError::<{ owner::CONTROLLER }>::OutOfRange {
///     parameter: "period_s",
///     value: -1.0,
///     range: "> 0",
/// };
/// assert_eq!(
///     e.to_string(),
///     "controller parameter `period_s` = -1 is out of range: it must be > 0"
/// );
/// assert_eq!(e.key(), Some("period_s"));
/// assert_eq!(
///     e.under("anti-slip unit", "controller.").to_string(),
///     "anti-slip unit parameter `controller.period_s` = -1 is out of range: it must be > 0"
/// );
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParameterError<const OWNER: u8 = { owner::NONE }> {
    /// The parameter is NaN (or infinite where infinity has no meaning).
    NotFinite {
        /// Key path of the parameter (`c1`, `period_s`, `smc.gamma1_per_s`).
        parameter: &'static str,
    },
    /// The parameter lies outside its valid range.
    OutOfRange {
        /// Key path of the parameter.
        parameter: &'static str,
        /// The value given (widened to `f64`).
        value: f64,
        /// The valid range, written out (`"> 0"`, `"in [0, 1)"`).
        range: &'static str,
    },
    /// Each parameter is in range but a relation between them fails (or a
    /// value derived from them is not representable in the float type).
    Relation {
        /// The relation that must hold, written out (`"a < b"`).
        requirement: &'static str,
        /// Why it is required.
        reason: &'static str,
    },
    /// A name (of a kind, a discretisation) that is not known.
    UnknownName {
        /// What was being named (`kind`, `discretisation`).
        parameter: &'static str,
        /// The accepted names, written out.
        expected: &'static str,
    },
}

impl<const OWNER: u8> ParameterError<OWNER> {
    /// The key path of the parameter to change; `None` for a relation.
    #[must_use]
    pub const fn key(&self) -> Option<&'static str> {
        match self {
            Self::NotFinite { parameter }
            | Self::OutOfRange { parameter, .. }
            | Self::UnknownName { parameter, .. } => Some(parameter),
            Self::Relation { .. } => None,
        }
    }

    /// The same error seen from an enclosing configuration: its key under
    /// `prefix` (`"controller."`) and `owner` for the owner word ("anti-slip
    /// unit parameter `controller.period_s` …"); a relation or an unknown
    /// name is written whole after `owner` ("anti-slip unit: controller
    /// parameters must satisfy …").
    #[must_use]
    pub const fn under(&self, owner: &'static str, prefix: &'static str) -> Under<'_, OWNER> {
        Under {
            error: self,
            owner,
            prefix,
        }
    }

    /// The same error with another owner (a crate that re-checks another's
    /// parameters in its own name).
    #[must_use]
    pub const fn owned_by<const NEW: u8>(self) -> ParameterError<NEW> {
        match self {
            Self::NotFinite { parameter } => ParameterError::NotFinite { parameter },
            Self::OutOfRange {
                parameter,
                value,
                range,
            } => ParameterError::OutOfRange {
                parameter,
                value,
                range,
            },
            Self::Relation {
                requirement,
                reason,
            } => ParameterError::Relation {
                requirement,
                reason,
            },
            Self::UnknownName {
                parameter,
                expected,
            } => ParameterError::UnknownName {
                parameter,
                expected,
            },
        }
    }
}

/// "`owner` " before "parameter", or nothing for [`owner::NONE`].
struct Word(&'static str);

impl fmt::Display for Word {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            Ok(())
        } else {
            write!(f, "{} ", self.0)
        }
    }
}

/// Writes `error` with `word` as its owner word and `prefix` before its key.
fn write<const OWNER: u8>(
    f: &mut fmt::Formatter<'_>,
    error: &ParameterError<OWNER>,
    word: &'static str,
    prefix: &'static str,
) -> fmt::Result {
    let word = Word(word);
    match error {
        ParameterError::NotFinite { parameter } => {
            write!(
                f,
                "{word}parameter `{prefix}{parameter}` must be a finite number"
            )
        }
        ParameterError::OutOfRange {
            parameter,
            value,
            range,
        } => write!(
            f,
            "{word}parameter `{prefix}{parameter}` = {value} is out of range: it must be {range}"
        ),
        ParameterError::Relation {
            requirement,
            reason,
        } => write!(f, "{word}parameters must satisfy {requirement} ({reason})"),
        ParameterError::UnknownName {
            parameter,
            expected,
        } => write!(
            f,
            "unknown {word}{prefix}{parameter}: expected one of {expected}"
        ),
    }
}

impl<const OWNER: u8> fmt::Display for ParameterError<OWNER> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write(f, self, owner::word(OWNER), "")
    }
}

impl<const OWNER: u8> core::error::Error for ParameterError<OWNER> {}

/// A [`ParameterError`] seen from an enclosing configuration
/// ([`ParameterError::under`]).
#[derive(Debug, Clone, Copy)]
pub struct Under<'a, const OWNER: u8> {
    error: &'a ParameterError<OWNER>,
    owner: &'static str,
    prefix: &'static str,
}

impl<const OWNER: u8> fmt::Display for Under<'_, OWNER> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.error {
            ParameterError::NotFinite { .. } | ParameterError::OutOfRange { .. } => {
                write(f, self.error, self.owner, self.prefix)
            }
            ParameterError::Relation { .. } | ParameterError::UnknownName { .. } => {
                write!(f, "{}: {}", self.owner, self.error)
            }
        }
    }
}

/// Widens `value` to `f64` for an error message (NaN if it cannot be).
#[must_use]
pub fn wide<T: Float>(value: T) -> f64 {
    value.to_f64().unwrap_or(f64::NAN)
}

/// Checks that `value` is finite.
pub fn finite<T: Float, const OWNER: u8>(
    parameter: &'static str,
    value: T,
) -> Result<(), ParameterError<OWNER>> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ParameterError::NotFinite { parameter })
    }
}

/// Checks that `value` is finite and in the range `inside` accepts
/// (`range` spells it).
pub fn finite_and<T: Float, const OWNER: u8>(
    parameter: &'static str,
    value: T,
    inside: impl FnOnce(T) -> bool,
    range: &'static str,
) -> Result<(), ParameterError<OWNER>> {
    finite(parameter, value)?;
    within(parameter, value, inside, range)
}

/// Checks that `value` is not NaN (±∞ allowed: "never", "no bound") and in
/// the range `inside` accepts (`range` spells it).
pub fn not_nan_and<T: Float, const OWNER: u8>(
    parameter: &'static str,
    value: T,
    inside: impl FnOnce(T) -> bool,
    range: &'static str,
) -> Result<(), ParameterError<OWNER>> {
    if value.is_nan() {
        return Err(ParameterError::NotFinite { parameter });
    }
    within(parameter, value, inside, range)
}

/// `OutOfRange` unless `inside` accepts `value`.
fn within<T: Float, const OWNER: u8>(
    parameter: &'static str,
    value: T,
    inside: impl FnOnce(T) -> bool,
    range: &'static str,
) -> Result<(), ParameterError<OWNER>> {
    if inside(value) {
        Ok(())
    } else {
        Err(ParameterError::OutOfRange {
            parameter,
            value: wide(value),
            range,
        })
    }
}

/// Checks that `value` is finite and `> 0`.
pub fn positive<T: Float, const OWNER: u8>(
    parameter: &'static str,
    value: T,
) -> Result<(), ParameterError<OWNER>> {
    finite_and(parameter, value, |v| v > T::zero(), "> 0")
}

/// Checks that `value` is finite and `≥ 0`.
pub fn non_negative<T: Float, const OWNER: u8>(
    parameter: &'static str,
    value: T,
) -> Result<(), ParameterError<OWNER>> {
    finite_and(parameter, value, |v| v >= T::zero(), ">= 0")
}

/// Checks that `value` is a duration in `(0, ∞]` (∞: "never").
pub fn positive_or_infinite<T: Float, const OWNER: u8>(
    parameter: &'static str,
    value: T,
) -> Result<(), ParameterError<OWNER>> {
    not_nan_and(
        parameter,
        value,
        |v| v > T::zero(),
        "> 0 (or inf to disable)",
    )
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::string::ToString;

    use super::*;

    type Controller = ParameterError<{ owner::CONTROLLER }>;

    #[test]
    fn each_variant_reads_as_the_crates_wrote_it() {
        let e: Controller = positive("period_s", -1.0_f64).unwrap_err();
        assert_eq!(
            e.to_string(),
            "controller parameter `period_s` = -1 is out of range: it must be > 0"
        );
        let e: ParameterError = finite("c1", f64::NAN).unwrap_err();
        assert_eq!(e.to_string(), "parameter `c1` must be a finite number");
        let e = ParameterError::<{ owner::PNEUMATIC }>::Relation {
            requirement: "a < b",
            reason: "because",
        };
        assert_eq!(
            e.to_string(),
            "pneumatic parameters must satisfy a < b (because)"
        );
        let e = ParameterError::<{ owner::REFERENCE_SPEED }>::UnknownName {
            parameter: "kind",
            expected: "x, y",
        };
        assert_eq!(
            e.to_string(),
            "unknown reference-speed kind: expected one of x, y"
        );
        assert_eq!(e.key(), Some("kind"));
        assert_eq!(
            e.under("anti-slip unit", "reference.").to_string(),
            "anti-slip unit: unknown reference-speed kind: expected one of x, y"
        );
        let e: Controller = finite("smc.gamma1_per_s", f32::INFINITY).unwrap_err();
        assert_eq!(
            e.under("anti-slip unit", "controller.").to_string(),
            "anti-slip unit parameter `controller.smc.gamma1_per_s` must be a finite number"
        );
        assert_eq!(
            e.owned_by::<{ owner::ESTIMATOR }>().to_string(),
            "estimator parameter `smc.gamma1_per_s` must be a finite number"
        );
    }

    #[test]
    fn checks_accept_their_range_and_refuse_the_rest() {
        type R = Result<(), ParameterError>;
        assert!(positive::<f64, 0>("x", 1e-300).is_ok());
        for bad in [0.0, -0.0, -1.0, f64::NAN, f64::INFINITY] {
            let r: R = positive("x", bad);
            assert!(r.is_err(), "{bad}");
        }
        let r: R = non_negative("x", 0.0_f32);
        assert!(r.is_ok());
        let r: R = non_negative("x", -f32::MIN_POSITIVE);
        assert_eq!(
            r,
            Err(ParameterError::OutOfRange {
                parameter: "x",
                value: f64::from(-f32::MIN_POSITIVE),
                range: ">= 0"
            })
        );
        let r: R = positive_or_infinite("t", f64::INFINITY);
        assert!(r.is_ok());
        let r: R = positive_or_infinite("t", f64::NAN);
        assert_eq!(r, Err(ParameterError::NotFinite { parameter: "t" }));
        let r: R = positive_or_infinite("t", 0.0_f32);
        assert!(matches!(
            r,
            Err(ParameterError::OutOfRange {
                range: "> 0 (or inf to disable)",
                ..
            })
        ));
        let r: R = finite_and("p", 1.0_f64, |v| (0.0..=1.0).contains(&v), "in [0, 1]");
        assert!(r.is_ok());
        assert_eq!(
            ParameterError::<0>::Relation {
                requirement: "a",
                reason: "b"
            }
            .key(),
            None
        );
    }
}

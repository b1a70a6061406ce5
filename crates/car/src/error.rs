//! Why a car configuration was refused.

use core::fmt;

/// A [`crate::CarConfig`] that [`crate::CarUnit::new`] refused, naming the
/// parameter by its key path.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum CarConfigError {
    /// `axle_count` is not in 1..=`slots` (or the slot count is not in
    /// 1..=[`crate::MAX_AXLES`]).
    AxleCount {
        /// The axle count given.
        count: usize,
        /// The car unit's axle slots N.
        slots: usize,
    },
    /// A parameter lies outside its range.
    OutOfRange {
        /// Key path of the parameter.
        parameter: &'static str,
        /// The value given (widened to `f64`).
        value: f64,
        /// The valid range, written out.
        range: &'static str,
    },
    /// One axle's nominal model is invalid.
    Axle {
        /// The axle (0 = the leading one).
        axle: usize,
        /// Its key (`load_share` in (0, 1], `inertia_kg_m2` and `radius_m`
        /// finite and > 0).
        key: &'static str,
    },
    /// A period differs from the car's control period (the first unit's
    /// `controller.period_s`): the car runs everything once per period.
    PeriodMismatch {
        /// The key path of the period that differs.
        what: &'static str,
        /// The axle whose unit it is (0 for the reference speed).
        axle: usize,
    },
    /// An axle's anti-slip unit is invalid.
    Unit {
        /// The axle (0 = the leading one).
        axle: usize,
        /// The unit's own error.
        error: antislip_wsp::ConfigError,
    },
    /// The reference-speed estimator is invalid.
    ReferenceSpeed(antislip_reference_speed::ConfigError),
}

impl CarConfigError {
    pub(crate) fn out_of_range<T: num_traits::ToPrimitive>(
        parameter: &'static str,
        value: T,
        range: &'static str,
    ) -> Self {
        Self::OutOfRange {
            parameter,
            value: value.to_f64().unwrap_or(f64::NAN),
            range,
        }
    }
}

impl fmt::Display for CarConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::AxleCount { count, slots } => {
                write!(f, "axle_count = {count}: must be in 1..={slots}")
            }
            Self::OutOfRange {
                parameter,
                value,
                range,
            } => write!(f, "{parameter} = {value}: must be {range}"),
            Self::Axle { axle, key } => write!(
                f,
                "axle {}'s {key} is invalid (load_share in (0, 1]; inertia_kg_m2, radius_m finite and > 0)",
                axle + 1
            ),
            Self::PeriodMismatch { what, axle } => write!(
                f,
                "{what} (axle {}) must equal the car's control period (the first unit's controller.period_s)",
                axle + 1
            ),
            Self::Unit { axle, error } => write!(f, "axle {}'s unit: {error}", axle + 1),
            Self::ReferenceSpeed(e) => write!(f, "reference_speed: {e}"),
        }
    }
}

impl core::error::Error for CarConfigError {}

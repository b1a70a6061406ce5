use core::fmt;

/// A configuration the anti-slip unit cannot run with.
///
/// Names the parameter by its key path in a [`UnitConfig`](crate::UnitConfig)
/// (`estimator.rls.forgetting`, `controller.period_s`,
/// `reference.rate_limit_m_s2`)
/// and its valid range, so a user knows what to change. Returned once, by
/// [`AntiSlipUnit::new`](crate::AntiSlipUnit::new) and
/// [`UnitConfig::validate`](crate::UnitConfig::validate); `update` never
/// fails.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConfigError {
    /// The `estimator` table is invalid (its own error, keys relative to it).
    Estimator(antislip_estimator::ConfigError),
    /// The `controller` table is invalid (its own error, keys relative to it).
    Controller(antislip_controller::ConfigError),
    /// The `reference` table (the reference shaper) is invalid (its own
    /// error, keys relative to it).
    Reference(antislip_controller::ConfigError),
    /// The `front_end` table (the measurement front end) is invalid (keys
    /// relative to it).
    FrontEnd(antislip_controller::ConfigError),
    /// Each table is valid but a relation between two of them fails.
    Relation {
        /// Key path of the parameter to change.
        parameter: &'static str,
        /// Its value (widened to `f64`).
        value: f64,
        /// What it must be relative to `other`, written out ("equal to",
        /// "a whole multiple (≥ 1) of").
        requirement: &'static str,
        /// Key path of the parameter it is compared with.
        other: &'static str,
        /// That parameter's value (widened to `f64`).
        other_value: f64,
    },
}

/// The owner word of the unit's messages.
const UNIT: &str = "anti-slip unit";

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Estimator(antislip_estimator::ConfigError::Parameter(e)) => {
                write!(f, "{}", e.under(UNIT, "estimator."))
            }
            Self::Estimator(e) => write!(f, "{UNIT}: {e}"),
            Self::Controller(e) => write!(f, "{}", e.under(UNIT, "controller.")),
            Self::Reference(e) => write!(f, "{}", e.under(UNIT, "reference.")),
            Self::FrontEnd(e) => write!(f, "{}", e.under(UNIT, "front_end.")),
            Self::Relation {
                parameter,
                value,
                requirement,
                other,
                other_value,
            } => write!(
                f,
                "anti-slip unit parameter `{parameter}` = {value} is out of range: it must be \
                 {requirement} `{other}` = {other_value}"
            ),
        }
    }
}

impl core::error::Error for ConfigError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Estimator(e) => Some(e),
            Self::Controller(e) | Self::Reference(e) | Self::FrontEnd(e) => Some(e),
            Self::Relation { .. } => None,
        }
    }
}

impl From<antislip_estimator::ConfigError> for ConfigError {
    fn from(e: antislip_estimator::ConfigError) -> Self {
        Self::Estimator(e)
    }
}

//! The reference shaper between an optimum estimator and the controller.
//!
//! An estimator delivers a new optimal slip every estimation period: a step.
//! The implicit laws reach a new reference in one control period, so every
//! step would become a torque spike of about (J/r)·Δ/h. The shaper passes
//! the target through a rate limit and a first-order low-pass, and returns
//! the rate to feed forward as v̇_s,ref.

use num_traits::Float;

use crate::ConfigError;
use crate::minmax::MinMax;
use crate::num::lit;

/// Settings of the [`ReferenceShaper`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(deserialize = "T: Float + serde::Deserialize<'de>")
    )
)]
pub struct ReferenceShaperConfig<T> {
    /// Control period h \[s\], > 0: the time between two `update` calls.
    #[cfg_attr(feature = "serde", serde(rename = "period_s"))]
    pub period: T,
    /// Largest rate of change of the reference [m/s²], ≥ 0; 0 = none.
    /// Default 5: a one-period outlier of a 16 ms estimate moves the
    /// reference by at most 0.08 m/s, while a real change of the optimum
    /// (about 1 m/s between surfaces) is followed within 0.2 s.
    #[cfg_attr(feature = "serde", serde(rename = "rate_limit_m_s2"))]
    pub rate_limit: T,
    /// Time constant of the low-pass after the rate limit \[s\], ≥ 0; 0 = none.
    /// Default 0.05.
    #[cfg_attr(feature = "serde", serde(rename = "time_constant_s"))]
    pub time_constant: T,
}

impl<T: Float> Default for ReferenceShaperConfig<T> {
    fn default() -> Self {
        Self {
            period: lit(1e-3),
            rate_limit: lit(5.0),
            time_constant: lit(0.05),
        }
    }
}

/// Rate limit then first-order low-pass; see the module docs.
///
/// ```
/// use antislip_controller::{ReferenceShaper, ReferenceShaperConfig};
///
/// let mut shaper = ReferenceShaper::new(ReferenceShaperConfig::<f64>::default(), 1.2)?;
/// let (reference, rate) = shaper.update(2.0); // the estimate steps by 0.8 m/s
/// assert!(reference == 1.2 && rate > 0.0 && rate <= 5.0);
/// # Ok::<(), antislip_controller::ConfigError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceShaper<T> {
    period: T,
    step: T,
    smoothing: T,
    limited: T,
    reference: T,
}

impl<T: Float> ReferenceShaper<T> {
    /// A shaper resting at `initial` [m/s].
    ///
    /// # Errors
    /// [`ConfigError`] naming the field out of range.
    pub fn new(config: ReferenceShaperConfig<T>, initial: T) -> Result<Self, ConfigError> {
        let bad = |parameter, value: T, range| ConfigError::OutOfRange {
            parameter,
            value: value.to_f64().unwrap_or(f64::NAN),
            range,
        };
        if !(config.period.is_finite() && config.period > T::zero()) {
            return Err(bad("period_s", config.period, "> 0"));
        }
        if !(config.rate_limit.is_finite() && config.rate_limit >= T::zero()) {
            return Err(bad("rate_limit_m_s2", config.rate_limit, ">= 0"));
        }
        if !(config.time_constant.is_finite() && config.time_constant >= T::zero()) {
            return Err(bad("time_constant_s", config.time_constant, ">= 0"));
        }
        let smoothing = if config.time_constant > T::zero() {
            // 1 − e^(−h/τ) by libm, for bit-identical host and MCU results.
            let x = (config.period / config.time_constant)
                .to_f64()
                .unwrap_or(0.0);
            T::from(1.0 - libm::exp(-x)).unwrap_or(T::one())
        } else {
            T::one()
        };
        Ok(Self {
            period: config.period,
            step: config.rate_limit * config.period,
            smoothing,
            limited: initial,
            reference: initial,
        })
    }

    /// One control period towards `target` [m/s]: returns the reference to
    /// track now [m/s] and the rate to feed forward [m/s²] (to where the
    /// reference goes next). A non-finite target is ignored.
    #[must_use]
    pub fn update(&mut self, target: T) -> (T, T) {
        let period_step = self.step;
        if target.is_finite() {
            self.limited = if period_step > T::zero() {
                self.limited
                    + (target - self.limited)
                        .max_num(-period_step)
                        .min_num(period_step)
            } else {
                target
            };
        }
        let now = self.reference;
        let next = now + self.smoothing * (self.limited - now);
        self.reference = next;
        (now, (next - now) / self.period)
    }
}

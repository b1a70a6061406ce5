//! What goes into and comes out of every period.

use core::fmt;
use core::ops::{BitOr, BitOrAssign};

use num_traits::Float;

use crate::config::MAX_AXLES;

/// The measurements of one period. SI units.
///
/// Speeds are magnitudes along the track (the car moves forwards, v ≥ 0).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ReferenceSpeedInput<T> {
    /// r̂·ω̃_i [m/s]: each axle's circumferential speed as the brake control
    /// computes it (nominal radius r̂ times the measured angular speed).
    /// NaN (or any value that is not finite, negative or above
    /// `max_speed_m_s`) when a tacho has no reading; entries at and beyond
    /// `axle_count` are ignored.
    pub axle_speeds_m_s: [T; MAX_AXLES],
    /// a_m [m/s²]: the longitudinal accelerometer, positive forwards; it
    /// reads v̇ + g·sin θ + b + noise. `None` when none is fitted or it has
    /// no reading. Ignored by the fastest-axle estimator.
    pub acceleration_m_s2: Option<T>,
    /// [m/s]: a ground-speed sensor (radar, GNSS), `None` during a dropout
    /// or when none is fitted. Ignored by the fastest-axle estimator
    /// (except as a reference for the frozen-tacho rule).
    pub ground_speed_m_s: Option<T>,
    /// tan θ [–]: the track gradient as rise over run, positive uphill
    /// (0.03 on a 3 % climb), when known; the filter then removes g·sin θ
    /// from the accelerometer (sin θ = tan θ/√(1 + tan²θ): no trigonometry,
    /// the same bits on every platform). `None`: the bias state absorbs it.
    pub gradient: Option<T>,
    /// Bit i set: axle i is **held** by its wheel-slide protection, as the
    /// brake control knows it (its unit commanded less torque than the
    /// demand, or its rule-based phase was not apply, last period). A held
    /// axle's slip is what the WSP chose relative to v̂, so its reading
    /// tells nothing of v beyond a lower bound (v ≥ y_i): the Kalman filter
    /// keeps it out of the update unless it reads above the prediction, and
    /// takes it back only within the rejoin gate once it is released
    /// ([`AxleFlags::HELD`]). Ignored by the fastest-axle estimator (whose
    /// max over the axles already takes every axle as a lower bound) and
    /// for bits at and beyond `axle_count`. 0 (none held) by default.
    #[cfg_attr(feature = "serde", serde(default))]
    pub held_axles: u8,
}

impl<T: Float> Default for ReferenceSpeedInput<T> {
    /// No reading from any sensor, no axle held.
    fn default() -> Self {
        Self {
            axle_speeds_m_s: [T::nan(); MAX_AXLES],
            acceleration_m_s2: None,
            ground_speed_m_s: None,
            gradient: None,
            held_axles: 0,
        }
    }
}

impl<T: Float> ReferenceSpeedInput<T> {
    /// Only axle speeds [m/s], the first `speeds.len()` axles (at most
    /// [`MAX_AXLES`]; the rest read NaN), no accelerometer, ground speed or
    /// gradient.
    pub fn axles(speeds: &[T]) -> Self {
        let mut input = Self::default();
        for (slot, &v) in input.axle_speeds_m_s.iter_mut().zip(speeds) {
            *slot = v;
        }
        input
    }
}

macro_rules! flags {
    (
        $(#[$meta:meta])*
        $name:ident($bits:ty) {
            $( $(#[$fmeta:meta])* $flag:ident = $value:expr, $text:literal; )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[cfg_attr(feature = "serde", serde(transparent))]
        pub struct $name($bits);

        impl $name {
            $( $(#[$fmeta])* pub const $flag: Self = Self($value); )*
            /// Every flag with its name, in bit order.
            pub const ALL: &'static [(Self, &'static str)] = &[$((Self::$flag, $text)),*];

            /// No flag set.
            pub const fn empty() -> Self {
                Self(0)
            }
            /// The flags as an integer (for logs).
            pub const fn bits(self) -> $bits {
                self.0
            }
            /// The flags of an integer; unknown bits are dropped.
            pub const fn from_bits_truncate(bits: $bits) -> Self {
                Self(bits & (0 $(| $value)*))
            }
            /// Whether every flag of `other` is set.
            pub const fn contains(self, other: Self) -> bool {
                self.0 & other.0 == other.0
            }
            /// Whether any flag of `other` is set.
            pub const fn intersects(self, other: Self) -> bool {
                self.0 & other.0 != 0
            }
            /// Whether no flag is set.
            pub const fn is_empty(self) -> bool {
                self.0 == 0
            }
            /// Sets or clears the flags of `other`.
            pub fn set(&mut self, other: Self, on: bool) {
                if on {
                    self.0 |= other.0;
                } else {
                    self.0 &= !other.0;
                }
            }
        }

        impl BitOr for $name {
            type Output = Self;
            fn bitor(self, rhs: Self) -> Self {
                Self(self.0 | rhs.0)
            }
        }

        impl BitOrAssign for $name {
            fn bitor_assign(&mut self, rhs: Self) {
                self.0 |= rhs.0;
            }
        }

        impl fmt::Display for $name {
            /// The names of the flags set, joined by `|` (`-` for none).
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                let mut first = true;
                for (flag, text) in Self::ALL {
                    if self.contains(*flag) {
                        if !first {
                            f.write_str("|")?;
                        }
                        f.write_str(text)?;
                        first = false;
                    }
                }
                if first {
                    f.write_str("-")?;
                }
                Ok(())
            }
        }
    };
}

flags! {
    /// What one axle's reading was this period (a bit set; logged as an
    /// integer).
    AxleFlags(u8) {
        /// The reading was not finite, negative or above `max_speed_m_s`:
        /// no reading.
        NO_READING = 1 << 0, "no-reading";
        /// Below the prediction by more than the sliding gate: the axle is
        /// taken as sliding (and left out by the Kalman filter).
        SLIDING = 1 << 1, "sliding";
        /// Above the prediction by more than the fast gate (Kalman: left
        /// out), or, for the fastest axle, limited by a_max.
        TOO_FAST = 1 << 2, "too-fast";
        /// The tacho failed the low-reading rule ([`crate::TachoCheckConfig`]):
        /// left out.
        TACHO_LOW = 1 << 3, "tacho-low";
        /// The tacho failed the frozen-reading rule
        /// ([`crate::TachoCheckConfig`]): left out.
        TACHO_FROZEN = 1 << 4, "tacho-frozen";
        /// Held by its WSP ([`ReferenceSpeedInput::held_axles`]; Kalman
        /// only): a lower bound on v, left out of the update unless it
        /// reads above the prediction.
        HELD = 1 << 5, "held";
    }
}

impl AxleFlags {
    /// The tacho failed a plausibility rule.
    pub const FAILED: Self = Self(Self::TACHO_LOW.0 | Self::TACHO_FROZEN.0);
}

flags! {
    /// The state of the estimate this period (a bit set; logged as an
    /// integer).
    Health(u16) {
        /// No axle and no ground speed updated the estimate: it is
        /// extrapolated (Kalman: by the accelerometer; fastest axle: on its
        /// d_max ramp).
        DEAD_RECKONING = 1 << 0, "dead-reckoning";
        /// The estimate falls on a ramp: the fastest axle's, at d_max, or
        /// the Kalman filter's fallback when it cannot dead-reckon (no
        /// usable accelerometer, or an implausible bias), at
        /// `kalman.fallback_deceleration_ratio` times the deceleration it
        /// last trusted (at most d_max). Its standard deviation grows by
        /// d_max·h per period.
        FALLBACK_RAMP = 1 << 1, "fallback-ramp";
        /// No tacho gave a usable reading (each missing or failed) and no
        /// ground speed was given.
        NO_MEASUREMENT = 1 << 2, "no-measurement";
        /// Nothing has been measured since construction or reset: the speed
        /// 0 is a placeholder (a WSP inhibits itself at 0 and the brake
        /// applies as demanded).
        UNINITIALISED = 1 << 3, "uninitialised";
        /// No accelerometer reading (`None` or not finite). Kalman only.
        ACCELEROMETER_MISSING = 1 << 4, "accelerometer-missing";
        /// The accelerometer reading exceeded `accelerometer_range_m_s2`
        /// and was not used. Kalman only.
        ACCELEROMETER_OUT_OF_RANGE = 1 << 5, "accelerometer-out-of-range";
        /// The accelerometer reading has not changed for
        /// `accelerometer_frozen_time_s`: not used. Kalman only.
        ACCELEROMETER_STUCK = 1 << 6, "accelerometer-stuck";
        /// |b̂| exceeds `bias_limit_m_s2`: the accelerometer is not trusted
        /// to dead-reckon. Kalman only.
        BIAS_IMPLAUSIBLE = 1 << 7, "bias-implausible";
        /// At least one tacho is flagged failed ([`AxleFlags::FAILED`]).
        TACHO_FAULT = 1 << 8, "tacho-fault";
        /// A ground speed or a gradient was given but is not usable (not
        /// finite, or a ground speed outside [0, `max_speed_m_s`]): ignored.
        INPUT_REJECTED = 1 << 9, "input-rejected";
    }
}

/// Everything one period produces, for the brake control and the log.
/// Every number is finite whatever the input.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[must_use]
pub struct ReferenceSpeedOutput<T> {
    /// v̂ [m/s]: the reference speed, in [0, `max_speed_m_s`].
    pub speed_m_s: T,
    /// [m²/s²]: the variance of v̂. Kalman: P_vv + C, C the variance of
    /// the creep of the axles v̂ last followed
    /// (`kalman.creep_per_acceleration_s`). Fastest axle: the
    /// variance of a uniform distribution between the fastest plausible
    /// axle and v̂, (v̂ − max_i y_i)²/12 (0 while an axle sets v̂: the
    /// baseline believes it), v̂²/12 without any reading.
    pub variance_m2_s2: T,
    /// v̄ [m/s]: a speed the car is taken not to exceed, for the decisions
    /// that must not rest on an estimate that may be too low (the
    /// anti-slip cut-out), in [v̂, `max_speed_m_s`]. Kalman:
    /// v̂ + k·σ_v, σ_v² = `variance_m2_s2` (k = `kalman.speed_bound_sigma`). Fastest axle: the
    /// larger of v̂ and the fastest usable axle (v̂ is below it only while
    /// the a_max cap holds it back). Before the first estimate, or
    /// without any usable reading on the fastest-axle ramp:
    /// `max_speed_m_s` (Kalman: v̂ + k·σ, σ growing by d_max·h per period).
    pub speed_upper_bound_m_s: T,
    /// b̂ [m/s²]: the accelerometer bias estimate (Kalman; 0 for the
    /// fastest axle). Without a given gradient it includes g·sin θ.
    pub bias_m_s2: T,
    /// [m²/s⁴]: the variance of b̂ (P_bb; 0 for the fastest axle).
    pub bias_variance_m2_s4: T,
    /// [m²/s³]: the covariance of v̂ and b̂ (P_vb; 0 for the fastest axle).
    pub speed_bias_covariance_m2_s3: T,
    /// [m/s]: each axle's reading minus the prediction (Kalman: v⁻;
    /// fastest axle: the previous v̂); 0 without a reading or before the
    /// first estimate.
    pub innovations_m_s: [T; MAX_AXLES],
    /// Bit i set: axle i updated the estimate (Kalman: passed the gates;
    /// fastest axle: set v̂).
    pub axles_used: u8,
    /// Per-axle flags.
    pub axle_flags: [AxleFlags; MAX_AXLES],
    /// The ground speed updated the estimate (Kalman only).
    pub ground_speed_used: bool,
    /// Health of the estimate.
    pub health: Health,
}

impl<T: Float> Default for ReferenceSpeedOutput<T> {
    /// The output before any update: speed 0, uninitialised.
    fn default() -> Self {
        Self {
            speed_m_s: T::zero(),
            variance_m2_s2: T::zero(),
            speed_upper_bound_m_s: T::zero(),
            bias_m_s2: T::zero(),
            bias_variance_m2_s4: T::zero(),
            speed_bias_covariance_m2_s3: T::zero(),
            innovations_m_s: [T::zero(); MAX_AXLES],
            axles_used: 0,
            axle_flags: [AxleFlags::empty(); MAX_AXLES],
            ground_speed_used: false,
            health: Health::UNINITIALISED | Health::NO_MEASUREMENT,
        }
    }
}

impl<T> ReferenceSpeedOutput<T> {
    /// Whether axle `i` updated the estimate.
    pub fn axle_used(&self, i: usize) -> bool {
        i < MAX_AXLES && self.axles_used & (1 << i) != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_combine_and_print() {
        let f = AxleFlags::SLIDING | AxleFlags::TACHO_LOW;
        assert!(f.contains(AxleFlags::SLIDING));
        assert!(f.intersects(AxleFlags::FAILED));
        assert!(!f.contains(AxleFlags::FAILED));
        assert_eq!(format!("{f}"), "sliding|tacho-low");
        assert_eq!(format!("{}", Health::empty()), "-");
        assert_eq!(Health::from_bits_truncate(0xffff).bits(), 0x03ff);
        assert_eq!(AxleFlags::from_bits_truncate(0xff).bits(), 0x3f);
        let mut h = Health::DEAD_RECKONING;
        h.set(Health::TACHO_FAULT, true);
        h.set(Health::DEAD_RECKONING, false);
        assert_eq!(h, Health::TACHO_FAULT);
    }

    #[test]
    fn input_helper_fills_the_rest_with_nan() {
        let input = ReferenceSpeedInput::axles(&[1.0_f32, 2.0]);
        assert_eq!(&input.axle_speeds_m_s[..2], &[1.0, 2.0]);
        assert!(input.axle_speeds_m_s[2..].iter().all(|v| v.is_nan()));
        assert!(input.acceleration_m_s2.is_none());
        let out = ReferenceSpeedOutput::<f64>::default();
        assert!(!out.axle_used(0) && !out.axle_used(100));
    }
}

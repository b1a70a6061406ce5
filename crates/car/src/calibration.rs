//! Per-axle wheel-diameter calibration (model §13, "Wheel diameters").
//!
//! Each axle i carries a ratio k_i = r_i/r̂_i \[–\], its estimate of the
//! true wheel radius over the nominal r̂_i the brake control was given. The
//! car reads axle i's tacho as k_i·ω̃_i: the reference speed gets the axle
//! speed k_i·r̂_i·ω̃_i and axle i's unit the wheel speed k_i·ω̃_i, so its
//! slip v − r̂_i·k_i·ω̃_i is measured with the corrected radius. While the
//! car coasts or brakes lightly without sliding, every period
//!
//! ```text
//! u_ref = the ground speed, when a ground-speed sensor reads, else
//!         the median of the healthy axles' k_j·r̂_j·ω̃_j (≥ 3 of them)
//! k_i  ← clamp(k_i + g·(u_ref/(r̂_i·ω̃_i) − k_i), 1 − b, 1 + b),
//! g    = min(u_ref·h/λ, 1)
//! ```
//!
//! a first-order filter in distance: with u_ref right, k_i's error falls
//! as exp(−s/λ) over the distance s travelled while learning (λ the
//! distance constant). Against the median, the common part of all axles'
//! errors is not observable (a car whose wheels are all worn by the same
//! fraction reads the same): only a ground-speed sensor calibrates it.
//!
//! Learning happens only when all of these hold, else every k_i is frozen:
//!
//! - the car's demand asks at most `max_deceleration_m_s2` (the demand
//!   torques Σ T_d,i/r̂_i over M: coasting or light braking, where the
//!   axles roll with a creep the calibration can neglect);
//! - no unit reduces its demand (the WSP is not active on any axle);
//! - u_ref ≥ `min_speed_m_s`;
//! - every healthy axle's corrected speed is within `slide_tolerance` of
//!   u_ref (no axle slides or spins; an uncalibrated axle is within the
//!   bound b < the tolerance, so it still learns).
//!
//! A tacho the reference-speed estimator found faulty is left out and its
//! k frozen. Nothing here knows the plant: only the tachos, the demand, the
//! units' commands and the ground-speed sensor.

use num_traits::Float;

use crate::config::lit;
use crate::{CarConfigError, MAX_AXLES};

/// The wheel-diameter calibration's parameters. `Default`: off (every
/// k_i = 1, the nominal radii as given).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        default,
        deny_unknown_fields,
        bound(deserialize = "T: Float + serde::Deserialize<'de>")
    )
)]
pub struct DiameterCalibrationConfig<T> {
    /// Whether the car learns the ratios (`false`: k_i = 1 always).
    pub enabled: bool,
    /// b \[–\] in (0, 0.2]: the largest |k_i − 1| learnt (default 0.05:
    /// ±5 % of the radius, beyond a re-profiled wheel's range).
    pub bound: T,
    /// λ \[m\] > 0: the distance constant of the learning (default 5 m,
    /// 0.23 s at 80 km/h). Measured, not derived: while k_i moves, the
    /// corrected axle shows the reference-speed filter an acceleration
    /// that is not there, and the Kalman filter learns part of it as
    /// accelerometer bias; on the programme's car with a −3 % radius error
    /// (5 s of coasting before the brake) λ = 60 m left a bias that locked
    /// every axle above the cut-out for 0.47 s, 20 m for 0.09 s, 5 m for
    /// none (docs/model.md §13).
    pub distance_constant_m: T,
    /// \[m/s\] > 0: no learning below this reference speed (default 3 m/s:
    /// a tacho's quantisation and noise grow relative to a slow reading).
    pub min_speed_m_s: T,
    /// \[m/s²\] ≥ 0: no learning while the demand asks more than this
    /// (default 0.3 m/s²: light braking, the creep of a rolling axle well
    /// under 1 % of the speed).
    pub max_deceleration_m_s2: T,
    /// \[–\] > `bound`, ≤ 1: no learning while any axle's corrected speed
    /// differs from the reference by more than this fraction (default
    /// 0.07: a sliding or spinning axle).
    pub slide_tolerance: T,
}

impl<T: Float> Default for DiameterCalibrationConfig<T> {
    fn default() -> Self {
        Self {
            enabled: false,
            bound: lit(0.05),
            distance_constant_m: lit(5.0),
            min_speed_m_s: lit(3.0),
            max_deceleration_m_s2: lit(0.3),
            slide_tolerance: lit(0.07),
        }
    }
}

impl<T: Float> DiameterCalibrationConfig<T> {
    /// Checks every parameter (also when off, so a bad value is never
    /// latent).
    ///
    /// # Errors
    /// [`CarConfigError::OutOfRange`] naming the key
    /// (`diameter_calibration.…`) and its range.
    pub fn validate(&self) -> Result<(), CarConfigError> {
        let b = self.bound;
        if !(b > T::zero() && b <= lit(0.2)) {
            return Err(CarConfigError::out_of_range(
                "diameter_calibration.bound",
                b,
                "in (0, 0.2]",
            ));
        }
        let d = self.distance_constant_m;
        if !(d > T::zero() && d.is_finite()) {
            return Err(CarConfigError::out_of_range(
                "diameter_calibration.distance_constant_m",
                d,
                "finite and > 0 [m]",
            ));
        }
        let v = self.min_speed_m_s;
        if !(v > T::zero() && v.is_finite()) {
            return Err(CarConfigError::out_of_range(
                "diameter_calibration.min_speed_m_s",
                v,
                "finite and > 0 [m/s]",
            ));
        }
        let a = self.max_deceleration_m_s2;
        if !(a >= T::zero() && a.is_finite()) {
            return Err(CarConfigError::out_of_range(
                "diameter_calibration.max_deceleration_m_s2",
                a,
                "finite and ≥ 0 [m/s²]",
            ));
        }
        let t = self.slide_tolerance;
        if !(t > b && t <= T::one()) {
            return Err(CarConfigError::out_of_range(
                "diameter_calibration.slide_tolerance",
                t,
                "in (diameter_calibration.bound, 1]",
            ));
        }
        Ok(())
    }
}

/// What the calibration is given each period, for the first `n` axles.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CalibrationInput<'a, T> {
    pub(crate) n: usize,
    /// h \[s\].
    pub(crate) period: T,
    /// ω̃_i \[rad/s\] (raw).
    pub(crate) wheel_speeds: &'a [T],
    /// r̂_i \[m\].
    pub(crate) radii: &'a [T],
    /// Bit i: axle i's tacho is faulty (left out).
    pub(crate) failed: u8,
    /// The ground speed \[m/s\], when a sensor reads.
    pub(crate) ground_speed: Option<T>,
    /// The demanded deceleration \[m/s²\].
    pub(crate) demanded_deceleration: T,
    /// Whether some unit reduces its demand.
    pub(crate) wsp_active: bool,
}

/// The ratios k_i and whether they learnt this period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Calibration<T, const N: usize> {
    ratios: [T; N],
}

impl<T: Float, const N: usize> Calibration<T, N> {
    pub(crate) fn new() -> Self {
        Self {
            ratios: [T::one(); N],
        }
    }

    /// k_i \[–\].
    pub(crate) fn ratios(&self) -> &[T; N] {
        &self.ratios
    }

    /// One period (see the module's equations). Returns the axles that
    /// learnt (bit i).
    pub(crate) fn update(
        &mut self,
        cfg: &DiameterCalibrationConfig<T>,
        input: &CalibrationInput<'_, T>,
    ) -> u8 {
        let n = input.n.min(N).min(MAX_AXLES);
        if !cfg.enabled || input.wsp_active {
            return 0;
        }
        // Not finite (NaN included) fails the comparison: frozen.
        let light = input.demanded_deceleration <= cfg.max_deceleration_m_s2;
        if !light {
            return 0;
        }
        // The healthy axles' corrected speeds.
        let mut speeds = [T::zero(); N];
        let mut healthy = 0u8;
        let mut count = 0usize;
        for i in 0..n {
            let u = self.ratios[i] * input.radii[i] * input.wheel_speeds[i];
            if input.failed & (1 << i) == 0 && u.is_finite() && u > T::zero() {
                speeds[count] = u;
                count += 1;
                healthy |= 1 << i;
            }
        }
        let reference = match input.ground_speed {
            Some(g) if g.is_finite() && g > T::zero() => g,
            _ if count >= 3 => median(&mut speeds[..count]),
            _ => return 0,
        };
        let fast_enough = reference >= cfg.min_speed_m_s;
        if !fast_enough {
            return 0;
        }
        for i in 0..n {
            if healthy & (1 << i) != 0 {
                let u = self.ratios[i] * input.radii[i] * input.wheel_speeds[i];
                let rolling = Float::abs(u / reference - T::one()) <= cfg.slide_tolerance;
                if !rolling {
                    return 0;
                }
            }
        }
        let gain = Float::min(reference * input.period / cfg.distance_constant_m, T::one());
        let (low, high) = (T::one() - cfg.bound, T::one() + cfg.bound);
        for i in 0..n {
            if healthy & (1 << i) != 0 {
                let target = reference / (input.radii[i] * input.wheel_speeds[i]);
                let k = self.ratios[i] + gain * (target - self.ratios[i]);
                if k.is_finite() {
                    self.ratios[i] = Float::min(Float::max(k, low), high);
                }
            }
        }
        healthy
    }
}

/// The median of `values` (at least one), sorted in place (insertion sort:
/// at most [`MAX_AXLES`] values); of an even count, the mean of the middle
/// two.
fn median<T: Float>(values: &mut [T]) -> T {
    for i in 1..values.len() {
        let mut j = i;
        while j > 0 && values[j - 1] > values[j] {
            values.swap(j - 1, j);
            j -= 1;
        }
    }
    let m = values.len() / 2;
    if values.len() % 2 == 1 {
        values[m]
    } else {
        (values[m - 1] + values[m]) / (T::one() + T::one())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on() -> DiameterCalibrationConfig<f64> {
        DiameterCalibrationConfig {
            enabled: true,
            ..DiameterCalibrationConfig::default()
        }
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&mut [7.0]), 7.0);
    }

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert!(on().validate().is_ok());
        let bad = |c: DiameterCalibrationConfig<f64>, key: &str| {
            let e = c.validate().unwrap_err();
            assert!(e.to_string().contains(key), "{e}");
        };
        bad(
            DiameterCalibrationConfig { bound: 0.0, ..on() },
            "diameter_calibration.bound",
        );
        bad(
            DiameterCalibrationConfig { bound: 0.3, ..on() },
            "diameter_calibration.bound",
        );
        bad(
            DiameterCalibrationConfig {
                distance_constant_m: f64::NAN,
                ..on()
            },
            "distance_constant_m",
        );
        bad(
            DiameterCalibrationConfig {
                min_speed_m_s: 0.0,
                ..on()
            },
            "min_speed_m_s",
        );
        bad(
            DiameterCalibrationConfig {
                max_deceleration_m_s2: -1.0,
                ..on()
            },
            "max_deceleration_m_s2",
        );
        bad(
            DiameterCalibrationConfig {
                slide_tolerance: 0.05,
                ..on()
            },
            "slide_tolerance",
        );
    }
}

//! Sensor faults of model §10, each a scenario setting with a start time
//! (`[[faults]]`): a tacho that drops out (reads 0 or holds its last value),
//! a wheel-radius error, a biased or stuck accelerometer, a ground-speed
//! sensor that drops out; and one actuation fault (model §11): a release
//! command stuck on, which the valve watchdog must end.

use serde::{Deserialize, Serialize};

/// What a dropped-out tacho reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DropoutMode {
    /// 0 rad/s: no pulses arrive (a broken cable).
    #[default]
    Zero,
    /// The last reading before the fault, held (a frozen input stage).
    Hold,
}

/// One fault as a scenario gives it; `axle` counts from 1 (the leading axle).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "kebab-case")]
pub enum Fault {
    /// The tacho of `axle` drops out at `start_s`.
    TachoDropout {
        /// The axle, 1 = the leading one.
        axle: usize,
        /// When \[s\].
        start_s: f64,
        /// What it reads from then on.
        #[serde(default)]
        mode: DropoutMode,
    },
    /// From `start_s` the true wheel radius of `axle` is r̂·(1 + `error`)
    /// while the brake control keeps using r̂ (a re-profiled wheel whose
    /// diameter was not re-entered, a calibration error).
    WheelRadius {
        /// The axle, 1 = the leading one.
        axle: usize,
        /// When \[s\] (0: from the start).
        #[serde(default)]
        start_s: f64,
        /// δ [–], in (−0.2, 0.2).
        error: f64,
    },
    /// From `start_s` the accelerometer reads `bias_m_s2` more.
    AccelerometerBias {
        /// When \[s\].
        start_s: f64,
        /// The added bias [m/s²].
        bias_m_s2: f64,
    },
    /// From `start_s` the accelerometer holds its last reading.
    AccelerometerStuck {
        /// When \[s\].
        start_s: f64,
    },
    /// The ground-speed sensor gives no reading from `start_s` to `end_s`
    /// (for ever without `end_s`).
    GroundSpeedDropout {
        /// When \[s\].
        start_s: f64,
        /// Until \[s\].
        end_s: Option<f64>,
    },
    /// From `start_s` the command that reaches `axle`'s brake actuation is
    /// a full release (0 N·m), whatever its anti-slip unit asks: a brake
    /// control output stuck on (a driver stage or software fault that keeps
    /// the vent valve energised), downstream of the unit, so the unit's own
    /// release fail-safe does not see it. With pneumatic actuation the
    /// valve modulator vents, and its watchdog must end the vent after the
    /// fail-safe time (`actuation.failsafe_time_s`) and lock venting out;
    /// with the ideal actuator the axle stays unbraked.
    StuckReleaseCommand {
        /// The axle, 1 = the leading one (with bogie valves the smallest
        /// command decides, so the whole bogie releases).
        axle: usize,
        /// When \[s\].
        start_s: f64,
    },
}

impl Fault {
    /// When the fault starts \[s\].
    pub fn start_s(&self) -> f64 {
        match *self {
            Self::TachoDropout { start_s, .. }
            | Self::WheelRadius { start_s, .. }
            | Self::AccelerometerBias { start_s, .. }
            | Self::AccelerometerStuck { start_s }
            | Self::GroundSpeedDropout { start_s, .. }
            | Self::StuckReleaseCommand { start_s, .. } => start_s,
        }
    }

    /// Checks the fault against a vehicle of `axles` axles; the error is the
    /// field (relative to the fault's table) and what to change.
    ///
    /// # Errors
    /// The field and the range it must lie in.
    pub fn validate(&self, axles: usize) -> Result<(), (String, String)> {
        let start = self.start_s();
        if !(start.is_finite() && start >= 0.0) {
            return Err((
                "start_s".into(),
                format!("{start} s is out of range: it must be >= 0"),
            ));
        }
        match *self {
            Self::TachoDropout { axle, .. }
            | Self::WheelRadius { axle, .. }
            | Self::StuckReleaseCommand { axle, .. }
                if !(1..=axles).contains(&axle) =>
            {
                Err((
                    "axle".into(),
                    format!("axle {axle} does not exist: the vehicle has axles 1 to {axles}"),
                ))
            }
            Self::WheelRadius { error, .. } if !(error.is_finite() && error.abs() < 0.2) => Err((
                "error".into(),
                format!("{error} is out of range: it must be in (-0.2, 0.2)"),
            )),
            Self::AccelerometerBias { bias_m_s2, .. } if !bias_m_s2.is_finite() => {
                Err(("bias_m_s2".into(), "must be a finite number".into()))
            }
            Self::GroundSpeedDropout {
                end_s: Some(end), ..
            } if !(end.is_finite() && end > start) => Err((
                "end_s".into(),
                format!("{end} s is out of range: it must be after start_s = {start} s"),
            )),
            _ => Ok(()),
        }
    }
}

/// The faults of a run, answered per control period.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults {
    faults: Vec<Fault>,
}

impl Faults {
    /// The faults, validated by the scenario.
    pub fn new(faults: Vec<Fault>) -> Self {
        Self { faults }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }

    /// How the tacho of axle `i` (0-based) reads at time `t` \[s\], if it has
    /// dropped out.
    pub fn tacho(&self, i: usize, t: f64) -> Option<DropoutMode> {
        self.faults.iter().find_map(|f| match *f {
            Fault::TachoDropout {
                axle,
                start_s,
                mode,
            } if axle == i + 1 && t >= start_s => Some(mode),
            _ => None,
        })
    }

    /// δ_i of axle `i` (0-based) at time `t` \[s\]: the radius error of the
    /// last wheel-radius fault begun, or `static_error` (the vehicle's own).
    pub fn radius_error(&self, i: usize, t: f64, static_error: f64) -> f64 {
        self.faults
            .iter()
            .filter_map(|f| match *f {
                Fault::WheelRadius {
                    axle,
                    start_s,
                    error,
                } if axle == i + 1 && t >= start_s => Some(error),
                _ => None,
            })
            .next_back()
            .unwrap_or(static_error)
    }

    /// The accelerometer's added bias at `t` [m/s²].
    pub fn accelerometer_bias(&self, t: f64) -> f64 {
        self.faults
            .iter()
            .map(|f| match *f {
                Fault::AccelerometerBias { start_s, bias_m_s2 } if t >= start_s => bias_m_s2,
                _ => 0.0,
            })
            .sum()
    }

    /// Whether the accelerometer is stuck at `t`.
    pub fn accelerometer_stuck(&self, t: f64) -> bool {
        self.faults
            .iter()
            .any(|f| matches!(*f, Fault::AccelerometerStuck { start_s } if t >= start_s))
    }

    /// Whether the release command of axle `i` (0-based) is stuck on at
    /// `t` \[s\].
    pub fn release_command_stuck(&self, i: usize, t: f64) -> bool {
        self.faults.iter().any(|f| {
            matches!(*f, Fault::StuckReleaseCommand { axle, start_s } if axle == i + 1 && t >= start_s)
        })
    }

    /// Whether the ground-speed sensor is out at `t`.
    pub fn ground_speed_out(&self, t: f64) -> bool {
        self.faults.iter().any(|f| match *f {
            Fault::GroundSpeedDropout { start_s, end_s } => {
                t >= start_s && end_s.is_none_or(|end| t < end)
            }
            _ => false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_start_at_their_time_on_their_axle() {
        let f = Faults::new(vec![
            Fault::TachoDropout {
                axle: 2,
                start_s: 1.0,
                mode: DropoutMode::Hold,
            },
            Fault::WheelRadius {
                axle: 3,
                start_s: 0.0,
                error: -0.03,
            },
            Fault::AccelerometerBias {
                start_s: 2.0,
                bias_m_s2: 0.2,
            },
            Fault::GroundSpeedDropout {
                start_s: 1.0,
                end_s: Some(3.0),
            },
        ]);
        assert_eq!(f.tacho(1, 0.99), None);
        assert_eq!(f.tacho(1, 1.0), Some(DropoutMode::Hold));
        assert_eq!(f.tacho(0, 5.0), None);
        assert_eq!(f.radius_error(2, 0.0, 0.01), -0.03);
        assert_eq!(f.radius_error(1, 0.0, 0.01), 0.01);
        assert_eq!(f.accelerometer_bias(1.9), 0.0);
        assert_eq!(f.accelerometer_bias(2.0), 0.2);
        assert!(!f.accelerometer_stuck(10.0));
        assert!(!f.ground_speed_out(0.5) && f.ground_speed_out(1.0) && !f.ground_speed_out(3.0));
        let f = Faults::new(vec![Fault::StuckReleaseCommand {
            axle: 3,
            start_s: 2.5,
        }]);
        assert!(!f.release_command_stuck(2, 2.499));
        assert!(f.release_command_stuck(2, 2.5));
        assert!(!f.release_command_stuck(1, 9.0) && !f.release_command_stuck(3, 9.0));
    }

    #[test]
    fn bad_faults_name_the_field() {
        let e = Fault::TachoDropout {
            axle: 5,
            start_s: 0.0,
            mode: DropoutMode::Zero,
        }
        .validate(4)
        .unwrap_err();
        assert_eq!(e.0, "axle");
        assert!(e.1.contains("1 to 4"), "{}", e.1);
        let e = Fault::GroundSpeedDropout {
            start_s: 2.0,
            end_s: Some(1.0),
        }
        .validate(4)
        .unwrap_err();
        assert_eq!(e.0, "end_s");
        let e = Fault::AccelerometerStuck { start_s: -1.0 }
            .validate(4)
            .unwrap_err();
        assert_eq!(e.0, "start_s");
    }
}

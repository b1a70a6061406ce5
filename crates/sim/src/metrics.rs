//! The metrics of model §7.1, accumulated during a run.

use serde::Serialize;

/// Time for the estimated optimum to come within 5 % of the truth after a
/// surface change.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Convergence {
    /// When the surface changed \[s\].
    pub change_time_s: f64,
    /// Index of the new surface segment.
    pub segment: usize,
    /// Time \[s\] from the change until the estimated optimum entered the
    /// ±5 % band and stayed there until the next change or the end; `None`
    /// if it never did.
    pub settle_time_s: Option<f64>,
}

/// Curve-fit error on the adhesion region of one surface segment: the mean
/// of (μ̂ − μ)² over v_s ∈ [0, v_s*] (200 points), at the segment's end.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitError {
    /// Index of the surface segment.
    pub segment: usize,
    /// Its name.
    pub surface: String,
    /// Mean squared error [–²] (paper Table 4: dry 8.0239e-5, wet
    /// 2.0435e-6, ice 5.1227e-6).
    pub mean_squared_error: f64,
}

/// |v̂ − v| above which the speed estimate counts as off (model §10): 1 km/h
/// = 1/3.6 m/s [m/s]. The metric and the figures' band use this one value.
pub const SPEED_ERROR_BAND_M_S: f64 = 1.0 / 3.6;

/// Everything model §7.1 asks a run to report.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Metrics {
    /// Simulated time \[s\].
    pub duration_s: f64,
    /// RMS of v_s − v_s*,true [m/s].
    pub rms_error_to_optimum_m_s: f64,
    /// Max |v_s − v_s*,true| [m/s].
    pub max_error_to_optimum_m_s: f64,
    /// RMS of v_s − v_s*,true once tracking: from the first time the slip
    /// came within 5 % of the true optimum to the end [m/s]. The approach
    /// before it is set by the torque limit, not by the control law.
    pub tracking_rms_error_to_optimum_m_s: f64,
    /// RMS of v_s − v_s,ref over the same tracking phase [m/s]: how well the
    /// control law holds its reference, apart from the estimator's error.
    pub tracking_rms_error_to_reference_m_s: f64,
    /// When the slip first came within 5 % of the true optimum \[s\].
    pub tracking_start_s: Option<f64>,
    /// RMS of v_s − v_s,ref [m/s].
    pub rms_error_to_reference_m_s: f64,
    /// Max |v_s − v_s,ref| [m/s].
    pub max_error_to_reference_m_s: f64,
    /// RMS of v̂_s* − v_s*,true over the estimator updates [m/s].
    pub rms_optimum_estimate_error_m_s: f64,
    /// RMS of μ̂* − μ*,true over the estimator updates [–].
    pub rms_peak_estimate_error: f64,
    /// Settling of the estimated optimum after each surface change.
    pub convergence: Vec<Convergence>,
    /// Curve-fit error per surface segment.
    pub fit_error: Vec<FitError>,
    /// Total variation of the applied brake torque per second [N·m/s].
    pub torque_total_variation_per_s: f64,
    /// Total variation of the applied brake torque [N·m].
    pub torque_total_variation_n_m: f64,
    /// Sign changes of the torque increments (chattering count).
    pub torque_increment_sign_changes: u64,
    /// ∫ μ(v_s) dt / ∫ μ*_true dt [–] while the brake is demanded (from
    /// the demand's `start_s`).
    pub adhesion_utilisation: f64,
    /// Stopping distance \[m\], when the run reached standstill.
    pub stopping_distance_m: Option<f64>,
    /// Stopping time \[s\], when the run reached standstill.
    pub stopping_time_s: Option<f64>,
    /// Stopping distance of an ideal brake that uses the full adhesion peak
    /// all the time on the same track \[m\].
    pub ideal_stopping_distance_m: Option<f64>,
    /// (d − d_ideal)/d_ideal [–], when both stopped.
    pub stopping_distance_extension: Option<f64>,
    /// Time with the wheel locked (ω·r < 5 % of v while v > stop speed) \[s\].
    pub wheel_lock_time_s: f64,
    /// Of that, the time while v is above the controller's cut-out speed
    /// (`controller.low_speed.cut_out_speed_m_s`) \[s\]: the lock that
    /// matters. Below the cut-out anti-slip control is inhibited by design.
    pub wheel_lock_time_above_cut_out_s: f64,
    /// Largest slip velocity [m/s].
    pub max_slip_m_s: f64,
    /// Control updates where the controller fell back to a safe torque.
    pub controller_fallbacks: u64,
    /// Estimator samples rejected.
    pub rejected_samples: u64,
    /// Distance travelled \[m\].
    pub distance_m: f64,
    /// Final vehicle speed [m/s].
    pub final_speed_m_s: f64,
    /// RMS of v̂ − v over the control periods [m/s]: the speed the
    /// anti-slip units were given against the truth (model §10).
    pub speed_estimate_rms_error_m_s: f64,
    /// Max |v̂ − v| [m/s].
    pub speed_estimate_max_error_m_s: f64,
    /// Time with |v̂ − v| > [`SPEED_ERROR_BAND_M_S`] (1 km/h) \[s\].
    pub speed_estimate_off_by_1kmh_s: f64,
    /// WSP valve state changes (apply, hold, vent to another) over the run,
    /// summed over the car's valve units (a bogie valve counted once;
    /// model §11). 0 with ideal actuation (no valves).
    pub valve_switchings: u64,
    /// Air vented by the WSP valves from the brake cylinders \[NL\], summed
    /// over the axles' cylinders: normal litres of DIN 1343 (0 °C,
    /// 101 325 Pa), NL = 1000·V·Δp/p_n for every fall Δp \[Pa\] of the gauge
    /// pressure while venting, V \[m³\] the cylinder volume
    /// (`antislip_pneumatic::BrakeCylinderConfig::vented_air_nl`; isothermal,
    /// the piston's stroke neglected). The plant's true figure, counted at
    /// every plant step. A release of the demand itself goes through the
    /// distributor, not the WSP valve, and does not count. 0 with ideal
    /// actuation.
    pub vented_air_normal_litres: f64,
    /// Valve watchdog trips (a vent that lasted the fail-safe time, ended
    /// and locked out), summed over the valve units. 0 with ideal
    /// actuation.
    pub watchdog_trips: u64,
    /// The largest valve switching rate of any axle [1/s]: its valve
    /// unit's state changes over the time the brake is demanded (from the
    /// demand's `start_s` to the end of the run). Bounded by
    /// 1/`actuation.minimum_dwell_s` (every state lasts at least the dwell;
    /// model §11). Left out of the summary with ideal actuation (no valves).
    #[serde(skip_serializing_if = "crate::metrics::is_zero")]
    pub valve_switchings_per_axle_per_s: f64,
    /// Per axle, leading first. For a car the metrics above pool the axles:
    /// RMS errors over every axle's samples, the largest slip of any axle,
    /// the torque variation summed, utilisation as Σ∫μ_i dt / Σ∫μ*_i dt,
    /// lock time while any axle is locked, and the estimator's settling and
    /// fit of the leading axle.
    pub axles: Vec<AxleMetrics>,
}

/// One axle's metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct AxleMetrics {
    /// ∫ μ_i dt / ∫ μ*_i dt [–] while the brake is demanded (from the
    /// demand's `start_s`).
    pub adhesion_utilisation: f64,
    /// Time locked (ω·r < 5 % of v while v > stop speed) \[s\].
    pub wheel_lock_time_s: f64,
    /// Of that, while v is above the cut-out speed \[s\].
    pub wheel_lock_time_above_cut_out_s: f64,
    /// Largest slip velocity [m/s].
    pub max_slip_m_s: f64,
    /// Total variation of the applied torque per second [N·m/s].
    pub torque_total_variation_per_s: f64,
    /// RMS of v_s − v_s*,true [m/s].
    pub rms_error_to_optimum_m_s: f64,
    /// RMS of v_s − v_s*,true over the tracking phase [m/s].
    pub tracking_rms_error_to_optimum_m_s: f64,
    /// RMS of v̂_s* − v_s*,true over the estimator updates [m/s].
    pub rms_optimum_estimate_error_m_s: f64,
    /// Control updates where the controller fell back to a safe torque.
    pub controller_fallbacks: u64,
    /// State changes of the valve unit that serves this axle (with bogie
    /// valves, both axles of a bogie report their shared unit's). 0 with
    /// ideal actuation.
    pub valve_switchings: u64,
    /// Air vented from this axle's brake cylinder \[NL\] (see
    /// [`Metrics::vented_air_normal_litres`]). 0 with ideal actuation.
    pub vented_air_normal_litres: f64,
    /// Watchdog trips of the valve unit that serves this axle. 0 with
    /// ideal actuation.
    pub watchdog_trips: u64,
    /// This axle's valve switchings per second of braking [1/s] (see
    /// [`Metrics::valve_switchings_per_axle_per_s`]); left out of the
    /// summary with ideal actuation.
    #[serde(skip_serializing_if = "crate::metrics::is_zero")]
    pub valve_switchings_per_s: f64,
}

/// Whether a rate is exactly zero (a metric only pneumatic runs have).
pub(crate) fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The wheel's condition in one control period: locked or not, the
/// vehicle above the cut-out speed or not, the brake demanded or not
/// (before the demand's `start_s` the car coasts).
#[derive(Debug, Clone, Copy)]
pub(crate) struct WheelCondition {
    pub locked: bool,
    pub above_cut_out: bool,
    pub braking: bool,
}

/// Running sums behind one axle's share of [`Metrics`].
#[derive(Debug, Clone, Default)]
pub(crate) struct Accumulator {
    pub samples: u64,
    pub tracking_samples: u64,
    pub tracking_start: Option<f64>,
    pub sq_err_tracking: f64,
    pub sq_err_tracking_ref: f64,
    pub sq_err_opt: f64,
    pub max_err_opt: f64,
    pub sq_err_ref: f64,
    pub max_err_ref: f64,
    pub est_samples: u64,
    pub sq_est_opt: f64,
    pub sq_est_peak: f64,
    pub last_torque: Option<f64>,
    pub last_increment_sign: f64,
    pub total_variation: f64,
    pub sign_changes: u64,
    pub mu_integral: f64,
    pub mu_star_integral: f64,
    pub lock_periods: u64,
    pub lock_periods_above_cut_out: u64,
    pub period: f64,
    pub max_slip: f64,
    pub fallbacks: u64,
}

impl Accumulator {
    /// One control-period sample.
    #[allow(clippy::too_many_arguments)]
    pub fn control(
        &mut self,
        t: f64,
        h: f64,
        slip: f64,
        true_optimum: f64,
        reference: f64,
        torque: f64,
        mu: f64,
        mu_star: f64,
        condition: WheelCondition,
        fallback: bool,
    ) {
        self.samples += 1;
        let e_opt = slip - true_optimum;
        let e_ref = slip - reference;
        self.sq_err_opt += e_opt * e_opt;
        self.max_err_opt = self.max_err_opt.max(e_opt.abs());
        if self.tracking_start.is_none() && e_opt.abs() <= 0.05 * true_optimum.abs() {
            self.tracking_start = Some(t);
        }
        if self.tracking_start.is_some() {
            self.tracking_samples += 1;
            self.sq_err_tracking += e_opt * e_opt;
            self.sq_err_tracking_ref += e_ref * e_ref;
        }
        self.sq_err_ref += e_ref * e_ref;
        self.max_err_ref = self.max_err_ref.max(e_ref.abs());
        if let Some(last) = self.last_torque {
            let d = torque - last;
            self.total_variation += d.abs();
            let sign = if d > 1e-9 {
                1.0
            } else if d < -1e-9 {
                -1.0
            } else {
                0.0
            };
            if sign != 0.0 {
                if self.last_increment_sign != 0.0 && sign != self.last_increment_sign {
                    self.sign_changes += 1;
                }
                self.last_increment_sign = sign;
            }
        }
        self.last_torque = Some(torque);
        // Utilisation is of the adhesion the brake could have used: a
        // coasting car uses none and was asked for none.
        if condition.braking {
            self.mu_integral += mu * h;
            self.mu_star_integral += mu_star * h;
        }
        // Periods are counted, never `time += h` (which drifts).
        self.period = h;
        if condition.locked {
            self.lock_periods += 1;
            if condition.above_cut_out {
                self.lock_periods_above_cut_out += 1;
            }
        }
        self.max_slip = self.max_slip.max(slip);
        if fallback {
            self.fallbacks += 1;
        }
    }

    /// One estimator-period sample.
    pub fn estimate(&mut self, optimum_error: f64, peak_error: f64) {
        self.est_samples += 1;
        self.sq_est_opt += optimum_error * optimum_error;
        self.sq_est_peak += peak_error * peak_error;
    }

    /// This axle's metrics over a run of `duration` [s].
    pub fn axle_metrics(&self, duration: f64) -> AxleMetrics {
        let m = self.finish(duration);
        AxleMetrics {
            adhesion_utilisation: m.adhesion_utilisation,
            wheel_lock_time_s: m.wheel_lock_time_s,
            wheel_lock_time_above_cut_out_s: m.wheel_lock_time_above_cut_out_s,
            max_slip_m_s: m.max_slip_m_s,
            torque_total_variation_per_s: m.torque_total_variation_per_s,
            rms_error_to_optimum_m_s: m.rms_error_to_optimum_m_s,
            tracking_rms_error_to_optimum_m_s: m.tracking_rms_error_to_optimum_m_s,
            rms_optimum_estimate_error_m_s: m.rms_optimum_estimate_error_m_s,
            controller_fallbacks: m.controller_fallbacks,
            // The actuation's, filled in by the run.
            ..AxleMetrics::default()
        }
    }

    /// The sums of `axles` pooled: squares and samples added, maxima of the
    /// maxima, integrals added; the lock periods are the car's (`car_lock`,
    /// `car_lock_above_cut_out`: periods with any axle locked). With one
    /// axle this is that axle's accumulator.
    pub fn pooled(axles: &[Accumulator], car_lock: u64, car_lock_above_cut_out: u64) -> Self {
        let mut p = axles.first().cloned().unwrap_or_default();
        for a in axles.iter().skip(1) {
            p.samples += a.samples;
            p.tracking_samples += a.tracking_samples;
            p.tracking_start = match (p.tracking_start, a.tracking_start) {
                (Some(x), Some(y)) => Some(x.min(y)),
                (x, y) => x.or(y),
            };
            p.sq_err_tracking += a.sq_err_tracking;
            p.sq_err_tracking_ref += a.sq_err_tracking_ref;
            p.sq_err_opt += a.sq_err_opt;
            p.max_err_opt = p.max_err_opt.max(a.max_err_opt);
            p.sq_err_ref += a.sq_err_ref;
            p.max_err_ref = p.max_err_ref.max(a.max_err_ref);
            p.est_samples += a.est_samples;
            p.sq_est_opt += a.sq_est_opt;
            p.sq_est_peak += a.sq_est_peak;
            p.total_variation += a.total_variation;
            p.sign_changes += a.sign_changes;
            p.mu_integral += a.mu_integral;
            p.mu_star_integral += a.mu_star_integral;
            p.max_slip = p.max_slip.max(a.max_slip);
            p.fallbacks += a.fallbacks;
        }
        if axles.len() > 1 {
            p.lock_periods = car_lock;
            p.lock_periods_above_cut_out = car_lock_above_cut_out;
        }
        p
    }

    pub fn finish(&self, duration: f64) -> Metrics {
        let rms = |sq: f64, n: u64| if n > 0 { (sq / n as f64).sqrt() } else { 0.0 };
        Metrics {
            duration_s: duration,
            rms_error_to_optimum_m_s: rms(self.sq_err_opt, self.samples),
            max_error_to_optimum_m_s: self.max_err_opt,
            tracking_rms_error_to_optimum_m_s: rms(self.sq_err_tracking, self.tracking_samples),
            tracking_rms_error_to_reference_m_s: rms(
                self.sq_err_tracking_ref,
                self.tracking_samples,
            ),
            tracking_start_s: self.tracking_start,
            rms_error_to_reference_m_s: rms(self.sq_err_ref, self.samples),
            max_error_to_reference_m_s: self.max_err_ref,
            rms_optimum_estimate_error_m_s: rms(self.sq_est_opt, self.est_samples),
            rms_peak_estimate_error: rms(self.sq_est_peak, self.est_samples),
            torque_total_variation_per_s: if duration > 0.0 {
                self.total_variation / duration
            } else {
                0.0
            },
            torque_total_variation_n_m: self.total_variation,
            torque_increment_sign_changes: self.sign_changes,
            adhesion_utilisation: if self.mu_star_integral > 0.0 {
                self.mu_integral / self.mu_star_integral
            } else {
                0.0
            },
            wheel_lock_time_s: self.lock_periods as f64 * self.period,
            wheel_lock_time_above_cut_out_s: self.lock_periods_above_cut_out as f64 * self.period,
            max_slip_m_s: self.max_slip,
            controller_fallbacks: self.fallbacks,
            ..Metrics::default()
        }
    }
}

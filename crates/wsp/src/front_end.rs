//! The measurement front end: a per-axle observer of ω and of the part of
//! ω̇ the axle's model does not explain (model §13, "The measurement front
//! end").
//!
//! The implicit sliding laws are dead-beat on small errors: whatever slip
//! error they see, they command the torque that cancels it in one period,
//! T ≈ (J/r̂)·e/h. A tacho's white noise of σ_ω \[rad/s\] then becomes a
//! torque noise of about J·σ_ω/h each period (240 kg·m² × 0.05 rad/s / 1 ms
//! ≈ 12 kN·m, the whole range of the brake). The front end hands the unit
//! an estimate ω̂ instead of the raw ω̃, from a two-state observer driven by
//! the axle's own model:
//!
//! ```text
//! a_k   = (r̂·F̂_a,k−1 − T_k−1)/J                       (the model's ω̇, model §2 (1))
//! ω⁻    = ω̂_k−1 + h·(a_k + d̂_k−1)                      (predict)
//! ε     = ω̃_k − ω⁻                                     (innovation)
//! ω̂_k  = ω⁻ + α·ε,   d̂_k = d̂_k−1 + (β/h)·ε             (correct)
//! θ = exp(−h/τ_o),   α = 1 − θ²,   β = (1 − θ)²       (critically damped α-β)
//! ```
//!
//! with F̂_a,k−1 the adhesion force the unit fed forward last period, T_k−1
//! the applied torque (or the last command) and d̂ [rad/s²] the
//! acceleration the model misses (its adhesion and inertia errors). Since
//! the law's torque enters the prediction, the observer's error
//! e = ω − ω̂ does not depend on the law (the separation of observer and
//! control): it is the α-β filter's error, with both closed-loop poles at
//! θ (a double pole: critically damped, no overshoot), driven by the tacho
//! noise and by the change of d. The law's dead-beat step then only acts on
//! α·ε, a fraction α of the innovation: the torque noise falls by about
//! 1/α (α = 0.095 for τ_o = 20 ms, 0.0020 for the default 1 s, at
//! h = 1 ms), and the variance of ω̂'s error is, for white tacho noise of
//! variance σ²,
//!
//! ```text
//! σ_ω̂² / σ² = (1 − θ)(1 + 4θ + 5θ²)/(1 + θ)³  ≈ 1.25·h/τ_o   (τ_o ≫ h)
//! ```
//!
//! (the fading-memory filter's position variance). A step Δd of the
//! unmodelled acceleration (a sudden loss of adhesion before the estimator
//! sees it) is followed with the double pole's lag: the error peaks at
//! Δd·τ_o/e after τ_o and is gone after a few τ_o.
//!
//! A reading that is not finite passes through unchanged (the controller
//! falls back on it and says so) and restarts the observer at the next
//! finite reading, ω̂ = ω̃, d̂ = 0. Cost: a handful of multiplies and adds
//! per period; nothing allocates.

use crate::Scalar;

/// The measurement front end of one axle (see the module's equations).
/// `Default`: off — the unit reads the raw tacho, as before it existed.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        default,
        deny_unknown_fields,
        bound(deserialize = "T: Scalar + serde::Deserialize<'de>")
    )
)]
pub struct FrontEndConfig<T> {
    /// Whether the unit reads the observer's ω̂ (`true`) or the raw tacho ω̃
    /// (`false`, the default) for its slip and its controller (the
    /// adhesion measurement always reads ω̃). Only with a sliding law (`controller.kind`
    /// `smc` or `stsmc`): the rule-based baseline and `none` always read
    /// ω̃ (the baseline's deceleration thresholds are set for it).
    pub enabled: bool,
    /// τ_o \[s\] > 0: the observer's time constant; both poles of its error
    /// dynamics are at θ = exp(−h/τ_o). Default 1 s (α = 0.0020,
    /// β = 1.0e-6 at h = 1 ms): the torque noise of the dead-beat law
    /// scales with α, and the programme's 0.05 rad/s tacho noise needs
    /// α ≲ 0.0025 to keep the implicit STSMC's torque total variation
    /// within 3× its noiseless value (measured: docs/model.md §13). The
    /// model input keeps the lag off the law's own torque changes.
    pub time_constant_s: T,
    /// ε_g \[rad/s\] > 0: the innovation gate. A period whose innovation
    /// |ε| exceeds it (a slide or a change of adhesion the model missed,
    /// not noise) corrects with the fast gains of `fast_time_constant_s`.
    /// Default 0.25 rad/s: five standard deviations of the programme's
    /// 0.05 rad/s tacho noise (noise alone passes it once in 1.7 million
    /// periods); set it from the tacho's noise.
    pub innovation_gate_rad_s: T,
    /// τ_f \[s\] in (0, `time_constant_s`]: the time constant of the gains
    /// used beyond the gate (default 0.02 s: α = 0.095 at h = 1 ms).
    pub fast_time_constant_s: T,
}

impl<T: Scalar> Default for FrontEndConfig<T> {
    fn default() -> Self {
        let lit = |x: f64| T::from(x).unwrap_or_else(T::nan);
        Self {
            enabled: false,
            time_constant_s: T::one(),
            innovation_gate_rad_s: lit(0.25),
            fast_time_constant_s: lit(0.02),
        }
    }
}

impl<T: Scalar> FrontEndConfig<T> {
    /// The gains (α \[–\], β \[–\]) for the control period `period` \[s\]:
    /// θ = exp(−h/τ_o), α = 1 − θ², β = (1 − θ)².
    ///
    /// # Errors
    /// `time_constant_s` not finite and > 0 (as a controller error naming
    /// the key, relative to the `front_end` table).
    pub fn gains(&self, period: T) -> Result<(T, T), antislip_controller::ConfigError> {
        let tau = self.time_constant_s.to_f64();
        if !(tau.is_finite() && tau > 0.0) {
            return Err(antislip_controller::ConfigError::OutOfRange {
                parameter: "time_constant_s",
                value: tau,
                range: "finite and > 0 [s]",
            });
        }
        Ok(pair(period.to_f64(), tau))
    }

    /// The fast gains (α_f, β_f) beyond the gate, as [`gains`](Self::gains)
    /// with τ_f.
    ///
    /// # Errors
    /// `innovation_gate_rad_s` not finite and > 0, or
    /// `fast_time_constant_s` not in (0, `time_constant_s`].
    pub fn fast_gains(&self, period: T) -> Result<(T, T), antislip_controller::ConfigError> {
        let gate = self.innovation_gate_rad_s.to_f64();
        if !(gate.is_finite() && gate > 0.0) {
            return Err(antislip_controller::ConfigError::OutOfRange {
                parameter: "innovation_gate_rad_s",
                value: gate,
                range: "finite and > 0 [rad/s]",
            });
        }
        let fast = self.fast_time_constant_s.to_f64();
        if !(fast > 0.0 && fast <= self.time_constant_s.to_f64()) {
            return Err(antislip_controller::ConfigError::OutOfRange {
                parameter: "fast_time_constant_s",
                value: fast,
                range: "in (0, front_end.time_constant_s] [s]",
            });
        }
        Ok(pair(period.to_f64(), fast))
    }
}

/// (α, β) = (1 − θ², (1 − θ)²), θ = exp(−h/τ).
fn pair<T: Scalar>(h: f64, tau: f64) -> (T, T) {
    let theta = libm::exp(-h / tau);
    let lit = |x: f64| T::from(x).unwrap_or_else(T::nan);
    (lit(1.0 - theta * theta), lit((1.0 - theta) * (1.0 - theta)))
}

/// The observer's state: ω̂ \[rad/s\], d̂ [rad/s²], and whether it has a
/// reading to start from.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct FrontEnd<T> {
    speed: T,
    unmodelled: T,
    started: bool,
}

/// The front end's gains and model constants, derived once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FrontEndGains<T> {
    pub(crate) alpha: T,
    /// β/h [1/s].
    pub(crate) beta_over_h: T,
    /// ε_g \[rad/s\].
    pub(crate) gate: T,
    /// α_f.
    pub(crate) alpha_fast: T,
    /// β_f/h [1/s].
    pub(crate) beta_over_h_fast: T,
    pub(crate) period: T,
    /// r̂/J [1/(kg·m)]: a = (r̂/J)·F̂_a − T/J.
    pub(crate) r_over_j: T,
    /// 1/J [1/(kg·m²)].
    pub(crate) inv_j: T,
}

impl<T: Scalar> FrontEnd<T> {
    /// One period: the estimate ω̂ \[rad/s\] from the reading `reading`
    /// \[rad/s\], the last period's adhesion force `force` \[N\] and
    /// applied torque `torque` \[N·m\]. A reading that is not finite is
    /// returned unchanged and restarts the observer.
    // Out of line: the paper's path (front end off) keeps the firmware's
    // closed-form period under its instruction goal.
    #[inline(never)]
    pub(crate) fn update(&mut self, g: &FrontEndGains<T>, reading: T, force: T, torque: T) -> T {
        if !num_traits::Float::is_finite(reading) {
            self.started = false;
            return reading;
        }
        if !self.started {
            *self = Self {
                speed: reading,
                unmodelled: T::zero(),
                started: true,
            };
            return reading;
        }
        let model = g.r_over_j * force - g.inv_j * torque;
        // A model input that is not finite (a NaN force or torque) is taken
        // as no model: the α-β filter alone.
        let model = if num_traits::Float::is_finite(model) {
            model
        } else {
            T::zero()
        };
        let predicted = self.speed + g.period * (model + self.unmodelled);
        let innovation = reading - predicted;
        let (alpha, beta_over_h) = if num_traits::Float::abs(innovation) > g.gate {
            (g.alpha_fast, g.beta_over_h_fast)
        } else {
            (g.alpha, g.beta_over_h)
        };
        let speed = predicted + alpha * innovation;
        let unmodelled = self.unmodelled + beta_over_h * innovation;
        if num_traits::Float::is_finite(speed) && num_traits::Float::is_finite(unmodelled) {
            self.speed = speed;
            self.unmodelled = unmodelled;
            speed
        } else {
            self.started = false;
            reading
        }
    }

    /// d̂ [rad/s²]: the acceleration the model misses.
    #[cfg(test)]
    pub(crate) fn unmodelled(&self) -> T {
        self.unmodelled
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(tau: f64) -> FrontEndConfig<f64> {
        FrontEndConfig {
            enabled: true,
            time_constant_s: tau,
            fast_time_constant_s: tau.min(0.02),
            ..FrontEndConfig::default()
        }
    }

    fn gains(tau: f64) -> FrontEndGains<f64> {
        let cfg = config(tau);
        let (alpha, beta) = cfg.gains(1e-3).unwrap();
        let (alpha_fast, beta_fast) = cfg.fast_gains(1e-3).unwrap();
        FrontEndGains {
            alpha,
            beta_over_h: beta / 1e-3,
            gate: cfg.innovation_gate_rad_s,
            alpha_fast,
            beta_over_h_fast: beta_fast / 1e-3,
            period: 1e-3,
            r_over_j: 0.5 / 240.0,
            inv_j: 1.0 / 240.0,
        }
    }

    /// A small deterministic generator (xorshift64*) of standard normals
    /// (Box–Muller), so the test needs no dependency.
    struct Normal(u64);
    impl Normal {
        fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn sample(&mut self) -> f64 {
            let (u, v) = (self.uniform(), self.uniform());
            libm::sqrt(-2.0 * libm::log(u)) * libm::cos(2.0 * core::f64::consts::PI * v)
        }
    }

    #[test]
    fn gains_are_the_critically_damped_pair() {
        let (a, b) = config(0.02).gains(1e-3).unwrap();
        let theta = libm::exp(-0.05);
        assert!((a - (1.0 - theta * theta)).abs() < 1e-15);
        assert!((b - (1.0 - theta) * (1.0 - theta)).abs() < 1e-15);
        // Critically damped: the characteristic polynomial
        // z² − (2 − α − β)z + (1 − α) has the double root θ.
        assert!(((2.0 - a - b) - 2.0 * theta).abs() < 1e-12);
        assert!(((1.0 - a) - theta * theta).abs() < 1e-12);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let cfg = FrontEndConfig {
                time_constant_s: bad,
                ..config(1.0)
            };
            assert!(cfg.gains(1e-3).is_err(), "{bad}");
            let cfg = FrontEndConfig {
                innovation_gate_rad_s: bad,
                ..config(1.0)
            };
            assert!(cfg.fast_gains(1e-3).is_err(), "{bad}");
            let cfg = FrontEndConfig {
                fast_time_constant_s: bad,
                ..config(1.0)
            };
            assert!(cfg.fast_gains(1e-3).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_known_model_is_followed_without_error() {
        // ω̇ = (r·F − T)/J exactly: the prediction is exact, ω̂ = ω.
        let g = gains(0.02);
        let mut fe = FrontEnd::default();
        let (force, torque) = (5000.0, 4000.0);
        let rate = (0.5 * force - torque) / 240.0;
        for k in 0..2000 {
            let omega = 40.0 + rate * 1e-3 * f64::from(k);
            let est = fe.update(&g, omega, force, torque);
            assert!((est - omega).abs() < 1e-9, "{k}: {est} vs {omega}");
        }
    }

    #[test]
    fn an_unmodelled_ramp_is_learnt_as_d() {
        // ω̇ = −3 rad/s² not in the model: d̂ → −3, the error → 0.
        let g = gains(0.02);
        let mut fe = FrontEnd::default();
        let mut est = 0.0;
        for k in 0..2000 {
            let omega = 40.0 - 3.0 * 1e-3 * f64::from(k);
            est = fe.update(&g, omega, 0.0, 0.0);
        }
        let omega = 40.0 - 3.0 * 1e-3 * 1999.0;
        assert!((est - omega).abs() < 1e-6, "{est} vs {omega}");
        assert!((fe.unmodelled() + 3.0).abs() < 1e-4, "{}", fe.unmodelled());
    }

    #[test]
    fn white_noise_is_reduced_as_the_closed_form_says() {
        // σ_ω̂²/σ² = (1 − θ)(1 + 4θ + 5θ²)/(1 + θ)³, over 200 000 samples
        // for three time constants: the measured ratio within 5 %.
        for tau in [0.005, 0.02, 0.05] {
            let g = gains(tau);
            let theta = libm::exp(-1e-3 / tau);
            let expected = (1.0 - theta) * (1.0 + 4.0 * theta + 5.0 * theta * theta)
                / libm::pow(1.0 + theta, 3.0);
            let mut fe = FrontEnd::default();
            let mut rng = Normal(0x9E37_79B9_7F4A_7C15);
            let sigma = 0.05;
            let (mut sum, mut n) = (0.0, 0u32);
            for k in 0..200_000 {
                let est = fe.update(&g, 40.0 + sigma * rng.sample(), 0.0, 0.0);
                if k > 2000 {
                    sum += (est - 40.0) * (est - 40.0);
                    n += 1;
                }
            }
            let ratio = sum / f64::from(n) / (sigma * sigma);
            assert!(
                (ratio / expected - 1.0).abs() < 0.05,
                "τ = {tau}: measured {ratio}, closed form {expected}"
            );
        }
    }

    #[test]
    fn a_step_beyond_the_gate_is_caught_with_the_fast_gains() {
        // A slide the model missed: from t = 0 the wheel decelerates at
        // 30 rad/s² more than the model says. With τ_o = 1 s alone the
        // error would reach ≈ Δd·τ_o/e = 11 rad/s; the gate (0.25 rad/s)
        // switches to τ_f = 20 ms: the error stays below the gate plus the
        // fast filter's lag, Δd·τ_f/e + ε_g ≈ 0.47 rad/s.
        let g = gains(1.0);
        let mut fe = FrontEnd::default();
        fe.update(&g, 40.0, 0.0, 0.0);
        let mut worst: f64 = 0.0;
        for k in 1..1000 {
            let omega = 40.0 - 30.0 * 1e-3 * f64::from(k);
            let est = fe.update(&g, omega, 0.0, 0.0);
            worst = worst.max((est - omega).abs());
        }
        assert!(worst < 30.0 * 0.02 / core::f64::consts::E + 0.25, "{worst}");
    }

    #[test]
    fn a_reading_that_is_not_finite_passes_and_restarts() {
        let g = gains(0.02);
        let mut fe = FrontEnd::default();
        for _ in 0..10 {
            fe.update(&g, 40.0, 0.0, 0.0);
        }
        assert!(fe.update(&g, f64::NAN, 0.0, 0.0).is_nan());
        assert_eq!(fe.update(&g, 12.0, 0.0, 0.0), 12.0);
        // A NaN model input: the filter alone, still finite.
        assert!(fe.update(&g, 12.0, f64::NAN, f64::INFINITY).is_finite());
    }
}

//! Adhesion measurement (model §4): turns measured speeds, the brake torque
//! and the nominal running resistance into samples (v̂_s, μ̂) for the RLS.
//!
//! # The filter
//!
//! Every input channel (v, ω, T_b, f + W) goes through the same
//! critically damped second-order low-pass
//!
//! ```text
//! H(s) = ω_c² / (s + ω_c)²,   ω_c = 2π·cutoff_frequency
//! ```
//!
//! realised as the state-variable filter ẋ₁ = x₂, ẋ₂ = ω_c²(u − x₁) − 2ω_c x₂,
//! whose second state x₂ is the filtered derivative s·H(s)·u. It is
//! discretised *exactly* at the sample period h under a first-order
//! (ramp-invariant) hold: the input is taken as linear between samples, so
//! a speed that changes at a constant rate gives its exact derivative, with
//! no half-sample lag. The coefficients are computed once, in `f64`, from
//! closed forms (Taylor series when ω_c h < 0.5, to avoid cancellation).
//!
//! Because one linear filter is applied to every signal, the force balances
//! hold exactly for the filtered signals:
//!
//! - wheel side: F̂_a = (J ẋ₂[ω] + x₁[T_b]) / r  (from J ω̇ = F_a r − T_b, (6) corrected),
//! - body side:  F̂_a = −m ẋ₂[v] − x₁[f + W]     (from m v̇ = −F_a − f − W, (5)),
//!
//! and μ̂ = F̂_a / (m g), v̂_s = x₁[v] − r x₁[ω]: the slip and the adhesion are
//! delayed alike (group delay 2/ω_c, 64 ms at the default 5 Hz), so the pair
//! (v̂_s, μ̂) stays on the curve while the slip moves slowly. The default
//! cut-off, 5 Hz, is a compromise between noise and that delay: at the
//! paper's 16 ms period the Nyquist frequency is 31 Hz, and H attenuates by
//! 32 dB there.
//!
//! The first [`Measurement::settling_samples`] samples (the transient
//! e^(−ω_c t)(1 + ω_c t) falls below 2 % after ω_c t = 6) return `None`, as
//! do inputs with a non-finite value (which leave the filter untouched).
//!
//! # What it is fed: a reading or the period's mean
//!
//! [`Measurement::update`] filters whatever one input per period h it is
//! given. The caller that sees the sensors more often than that (the
//! anti-slip unit, every control period h_c = h/N) hands it either the
//! last reading (the paper's sampling, the default) or, with
//! [`MeasurementConfig::average_over_period`], the mean of the N readings
//! of the period ending now, accumulated by a [`PeriodMean`]
//! (integrate-and-dump, model §4):
//!
//! ```text
//! ū_k = (1/N) Σ_{i=0}^{N−1} u(t_k − i·h_c)
//! ```
//!
//! A boxcar of N taps: white reading noise of variance σ² leaves it with
//! σ²/N (4× less σ at N = 16); its response has zeros at every multiple of
//! 1/h, the frequencies that sampling at h would alias onto 0 Hz, and
//! passes 5 Hz with a gain of 0.990 (−0.09 dB at N = 16). For a ramp
//! u = a + b·t the mean is exactly the value at the window's centre,
//! ū_k = u(t_k − D) with D = (N − 1)·h_c/2 (7.5 ms at 1 ms and 16 ms): a
//! pure delay, the same on every channel. The filter's ramp hold is then
//! exact for the delayed ramp (a constant slip under a constant
//! deceleration is still reconstructed exactly), and because the same
//! linear operation acts on every channel the force balances above still
//! hold for the means, and v̂_s and μ̂ stay paired: the pair is delayed by
//! 2/ω_c + D instead of 2/ω_c. Between breakpoints of a ramp the means are
//! no longer the samples of a piecewise-linear signal, so the ramp hold is
//! then an approximation of the boxcar's (smoothed) output, as it was of
//! the sensors' before.

use crate::error::{ConfigError, check};
use crate::float::{Float, c};
use crate::sample::Sample;

/// Which force balance reconstructs the adhesion force (model §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum MeasurementSide {
    /// No reconstruction: the true (v_s, μ) of the plant are passed through
    /// ([`Measurement::ideal`]), to reproduce the paper's noise-free setting.
    Ideal,
    /// Wheel side, F̂_a = (J ω̇̂ + T_b)/r: needs J, r, the torque and ω. The
    /// default: it does not depend on the train's resistance.
    #[default]
    Wheel,
    /// Body side, F̂_a = −m v̇̂ − f − W: needs m, v and the nominal resistance.
    Body,
}

/// Configuration of the adhesion measurement. Defaults: wheel side, 5 Hz,
/// 16 ms, and the paper's Table 3 plant (m = 8000 kg, J = 240 kg·m²,
/// r = 0.5 m, g = 9.81 m/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        default,
        deny_unknown_fields,
        bound(deserialize = "T: antislip_adhesion::Real + serde::Deserialize<'de>")
    )
)]
pub struct MeasurementConfig<T> {
    /// Force balance used; default [`MeasurementSide::Wheel`].
    pub side: MeasurementSide,
    /// Cut-off frequency f_c of the derivative filter \[Hz\], ω_c = 2π f_c;
    /// default 5 Hz. Valid: > 0 and at most the Nyquist frequency 1/(2h).
    #[cfg_attr(feature = "serde", serde(rename = "cutoff_frequency_hz"))]
    pub cutoff_frequency: T,
    /// Sample period h \[s\]; default 0.016 (the paper's 16 ms).
    #[cfg_attr(feature = "serde", serde(rename = "period_s"))]
    pub period: T,
    /// Nominal mass m carried by the wheelset, also its normal load \[kg\];
    /// default 8000 (Table 3).
    #[cfg_attr(feature = "serde", serde(rename = "mass_kg"))]
    pub mass: T,
    /// Nominal wheelset rotational inertia J \[kg·m²\]; default 240 (Table 3).
    #[cfg_attr(feature = "serde", serde(rename = "inertia_kg_m2"))]
    pub inertia: T,
    /// Nominal wheel radius r \[m\]; default 0.5 (Table 3).
    #[cfg_attr(feature = "serde", serde(rename = "radius_m"))]
    pub radius: T,
    /// Gravitational acceleration g \[m/s²\]; default 9.81.
    #[cfg_attr(feature = "serde", serde(rename = "gravity_m_s2"))]
    pub gravity: T,
    /// Whether each input of [`Measurement::update`] is the mean of every
    /// reading of the estimation period (a [`PeriodMean`] over the N control
    /// periods, model §4: noise σ/√N, delay (N − 1)·h_c/2) instead of the
    /// period's last reading; default `false` (the paper's sampling). The
    /// measurement itself filters what it is given: the caller that sees
    /// every reading applies this (the anti-slip unit does; on the ideal
    /// side there is nothing to average and it has no effect).
    pub average_over_period: bool,
}

impl<T: antislip_adhesion::Real> Default for MeasurementConfig<T> {
    fn default() -> Self {
        Self {
            side: MeasurementSide::Wheel,
            cutoff_frequency: c(5.0),
            period: c(0.016),
            mass: c(8000.0),
            inertia: c(240.0),
            radius: c(0.5),
            gravity: c(9.81),
            average_over_period: false,
        }
    }
}

impl<T: antislip_adhesion::Real> MeasurementConfig<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let h = check::positive("measurement.period_s", self.period.to_f64())?;
        check::range(
            "measurement.cutoff_frequency_hz",
            self.cutoff_frequency.to_f64(),
            "> 0 and ≤ the Nyquist frequency 1/(2·period)",
            |f| f > 0.0 && f * h <= 0.5,
        )?;
        check::positive("measurement.mass_kg", self.mass.to_f64())?;
        check::positive("measurement.inertia_kg_m2", self.inertia.to_f64())?;
        check::positive("measurement.radius_m", self.radius.to_f64())?;
        check::positive("measurement.gravity_m_s2", self.gravity.to_f64())?;
        Ok(())
    }
}

/// What the sensors and the brake give at one sample instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct MeasurementInput<T> {
    /// Measured vehicle (body) speed v \[m/s\].
    pub vehicle_speed: T,
    /// Measured wheel angular speed ω \[rad/s\].
    pub wheel_speed: T,
    /// Applied brake torque T_b \[N·m\] (≥ 0 while braking).
    pub brake_torque: T,
    /// Nominal running plus curve resistance f + W \[N\] (model §2.1, §2.2);
    /// used by the body side only.
    pub resistance_force: T,
}

/// The mean of the readings of one estimation period (integrate-and-dump,
/// model §4; see the module documentation): [`add`](Self::add) every
/// reading (every control period), [`take`](Self::take) the mean once per
/// estimation period and start the next.
///
/// A reading with a non-finite value (NaN or infinite) is left out of the
/// mean and counted ([`rejected`](Self::rejected)), as
/// [`Measurement::update`] leaves such an input out of the filter: the mean
/// is that of the finite readings, and a period with none has no mean.
/// No allocation; four sums and a count.
///
/// ```
/// use antislip_estimator::{MeasurementInput, PeriodMean};
///
/// let mut mean = PeriodMean::<f64>::new();
/// for k in 0..16 {
///     let v = 20.0 - 0.001 * f64::from(k); // a ramp: the mean is its midpoint
///     mean.add(&MeasurementInput { vehicle_speed: v, ..MeasurementInput::default() });
/// }
/// let m = mean.take().expect("16 readings");
/// assert!((m.vehicle_speed - (20.0 - 0.001 * 7.5)).abs() < 1e-12);
/// assert!(mean.take().is_none()); // the next period has no reading yet
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PeriodMean<T> {
    /// Per channel [v, ω, T_b, f + W]: the sum of this period's readings.
    sums: [T; CHANNELS],
    /// Finite readings summed this period.
    count: u32,
    /// Non-finite readings left out since construction or reset.
    rejected: u32,
}

impl<T: antislip_adhesion::Real> PeriodMean<T> {
    /// An empty mean.
    pub fn new() -> Self {
        Self {
            sums: [T::ZERO; CHANNELS],
            count: 0,
            rejected: 0,
        }
    }

    /// Adds one reading; a reading with a non-finite value is left out and
    /// counted in [`rejected`](Self::rejected).
    #[inline]
    pub fn add(&mut self, input: &MeasurementInput<T>) {
        let u = channels(input);
        if !u.iter().all(|x| x.is_finite()) {
            self.rejected = self.rejected.saturating_add(1);
            return;
        }
        for (s, x) in self.sums.iter_mut().zip(u) {
            *s += x;
        }
        self.count = self.count.saturating_add(1);
    }

    /// The mean of the finite readings added since the last `take` (each
    /// channel in its unit: m/s, rad/s, N·m, N), and a fresh start; `None`
    /// if there was none.
    pub fn take(&mut self) -> Option<MeasurementInput<T>> {
        let n = self.count;
        let sums = self.sums;
        self.sums = [T::ZERO; CHANNELS];
        self.count = 0;
        if n == 0 {
            return None;
        }
        let inv = T::ONE / T::from_f64(f64::from(n));
        let [v, w, torque, resistance] = sums.map(|s| s * inv);
        Some(MeasurementInput {
            vehicle_speed: v,
            wheel_speed: w,
            brake_torque: torque,
            resistance_force: resistance,
        })
    }

    /// Finite readings added since the last [`take`](Self::take).
    pub fn count(&self) -> u32 {
        self.count
    }

    /// Readings left out because a value was NaN or infinite, since
    /// construction or [`reset`](Self::reset).
    pub fn rejected(&self) -> u32 {
        self.rejected
    }

    /// Forgets the sums and the rejection count.
    pub fn reset(&mut self) {
        *self = Self::new();
    }
}

/// The channels of an input in the filter's order [v, ω, T_b, f + W].
#[inline(always)]
fn channels<T: Copy>(input: &MeasurementInput<T>) -> [T; CHANNELS] {
    [
        input.vehicle_speed,
        input.wheel_speed,
        input.brake_torque,
        input.resistance_force,
    ]
}

/// Exact ramp-invariant discretisation of ẋ₁ = x₂, ẋ₂ = ω²(u − x₁) − 2ω x₂.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Coefficients<T> {
    /// State transition e^(A h), row-major.
    phi: [[T; 2]; 2],
    /// Response to the held value u_k.
    gamma0: [T; 2],
    /// Response to the ramp u_(k+1) − u_k over the period.
    gamma_ramp: [T; 2],
}

/// Σ_{n ≥ start} sign(n)·coeff(n)/n!·xⁿ over 24 terms (enough for x < 0.5).
fn series(x: f64, start: u32, coeff: impl Fn(f64) -> f64) -> f64 {
    let mut term = 1.0; // xⁿ/n!
    for n in 1..=start {
        term *= x / f64::from(n);
    }
    let mut sum = 0.0;
    for n in start..start + 24 {
        let nf = f64::from(n);
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        sum += sign * coeff(nf) * term;
        term *= x / (nf + 1.0);
    }
    sum
}

impl Coefficients<f64> {
    fn new(omega: f64, h: f64) -> Self {
        let x = omega * h;
        let e = libm::exp(-x);
        // g1 = 1 − e(1 + x), g3 = 2 − e(2 + 2x + x²), m2 = e(1 + x + x²) − 1.
        let (g1, g3, m2) = if x < 0.5 {
            (
                series(x, 2, |n| n - 1.0),
                -series(x, 3, |n| (n - 1.0) * (n - 2.0)),
                series(x, 2, |n| (n - 1.0) * (n - 1.0)),
            )
        } else {
            (
                1.0 - e * (1.0 + x),
                2.0 - e * (2.0 + 2.0 * x + x * x),
                e * (1.0 + x + x * x) - 1.0,
            )
        };
        let gamma0 = [g1, omega * x * e];
        // M = ∫₀ʰ τ e^(Aτ) B dτ = [g3/ω, m2]; Γ_ramp = Γ0 − M/h.
        let gamma_ramp = [gamma0[0] - g3 / x, gamma0[1] - m2 / h];
        Self {
            phi: [
                [e * (1.0 + x), e * h],
                [-omega * omega * h * e, e * (1.0 - x)],
            ],
            gamma0,
            gamma_ramp,
        }
    }

    fn cast<T: antislip_adhesion::Real>(self) -> Coefficients<T> {
        let f = T::from_f64;
        Coefficients {
            phi: [
                [f(self.phi[0][0]), f(self.phi[0][1])],
                [f(self.phi[1][0]), f(self.phi[1][1])],
            ],
            gamma0: self.gamma0.map(f),
            gamma_ramp: self.gamma_ramp.map(f),
        }
    }
}

/// Number of input channels: v, ω, T_b, f + W.
const CHANNELS: usize = 4;

/// The adhesion measurement of model §4: filters the inputs and reconstructs
/// (v̂_s, μ̂) from the wheel-side or body-side force balance. See the module
/// documentation for the filter.
///
/// ```
/// use antislip_estimator::{Measurement, MeasurementConfig, MeasurementInput};
///
/// let mut m = Measurement::<f64>::new(MeasurementConfig::default())?;
/// // Wheel held at 1 m/s of slip and μ = 0.2 while the train decelerates:
/// // T_b = μ m g r − J ω̇ with ω̇ = v̇/r = −1.962/0.5 rad/s².
/// let (mu, vs, dv) = (0.2, 1.0, -0.2 * 9.81);
/// let mut last = None;
/// for k in 0..100 {
///     let v = 20.0 + dv * 0.016 * f64::from(k);
///     let input = MeasurementInput {
///         vehicle_speed: v,
///         wheel_speed: (v - vs) / 0.5,
///         brake_torque: mu * 8000.0 * 9.81 * 0.5 - 240.0 * dv / 0.5,
///         resistance_force: 0.0,
///     };
///     last = m.update(&input);
/// }
/// let sample = last.expect("settled");
/// assert!((sample.mu - mu).abs() < 1e-9 && (sample.slip_velocity - vs).abs() < 1e-9);
/// # Ok::<(), antislip_estimator::ConfigError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement<T> {
    config: MeasurementConfig<T>,
    coefficients: Coefficients<T>,
    /// Per channel: [filtered value, filtered derivative].
    state: [[T; 2]; CHANNELS],
    /// Per channel: the previous input.
    previous: [T; CHANNELS],
    settling: u32,
    seen: u32,
    rejected: u32,
}

impl<T: Float> Measurement<T> {
    /// Validates `config` and builds the measurement.
    ///
    /// # Errors
    /// [`ConfigError`] from [`MeasurementConfig::validate`].
    pub fn new(config: MeasurementConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let omega = 2.0 * core::f64::consts::PI * config.cutoff_frequency.to_f64();
        let h = config.period.to_f64();
        let settling = libm::ceil(6.0 / (omega * h)) as u32;
        Ok(Self {
            config,
            coefficients: Coefficients::new(omega, h).cast(),
            state: [[T::ZERO; 2]; CHANNELS],
            previous: [T::ZERO; CHANNELS],
            settling: settling.max(1),
            seen: 0,
            rejected: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &MeasurementConfig<T> {
        &self.config
    }

    /// Samples after the first that return `None` while the filter settles:
    /// ⌈6/(ω_c h)⌉ (12 at 5 Hz and 16 ms).
    pub fn settling_samples(&self) -> u32 {
        self.settling
    }

    /// Inputs skipped because a value was NaN or infinite.
    pub fn rejected(&self) -> u32 {
        self.rejected
    }

    /// Forgets the filter history.
    pub fn reset(&mut self) {
        self.seen = 0;
        self.rejected = 0;
    }

    /// Filtered value and derivative of every channel, [v, ω, T_b, f + W]
    /// ([m/s, rad/s, N·m, N] and their rates per second).
    pub fn filtered(&self) -> [[T; 2]; 4] {
        self.state
    }

    /// Feeds one input, taken one period after the previous one (a reading,
    /// or the period's [`PeriodMean`]: see the module documentation), and
    /// returns the reconstructed sample once the filter has settled.
    ///
    /// Returns `None` during the first [`settling_samples`](Self::settling_samples)
    /// inputs, for an input with a non-finite value (the filter keeps its
    /// state), and always for [`MeasurementSide::Ideal`] (use
    /// [`ideal`](Self::ideal), which has nothing to reconstruct).
    #[must_use]
    pub fn update(&mut self, input: &MeasurementInput<T>) -> Option<Sample<T>> {
        let u = channels(input);
        if !u.iter().all(|x| x.is_finite()) {
            self.rejected = self.rejected.saturating_add(1);
            return None;
        }
        if self.seen == 0 {
            // Start at rest on the first input: value = input, rate = 0.
            for (s, &x) in self.state.iter_mut().zip(&u) {
                *s = [x, T::ZERO];
            }
        } else {
            let k = &self.coefficients;
            for ((s, &x), &x0) in self.state.iter_mut().zip(&u).zip(&self.previous) {
                let ramp = x - x0;
                let v = k.phi[0][0] * s[0]
                    + k.phi[0][1] * s[1]
                    + k.gamma0[0] * x0
                    + k.gamma_ramp[0] * ramp;
                let d = k.phi[1][0] * s[0]
                    + k.phi[1][1] * s[1]
                    + k.gamma0[1] * x0
                    + k.gamma_ramp[1] * ramp;
                *s = [v, d];
            }
        }
        self.previous = u;
        self.seen = self.seen.saturating_add(1);
        if self.seen <= self.settling {
            return None;
        }
        let [v, w, torque, resistance] = self.state;
        let cfg = &self.config;
        let weight = cfg.mass * cfg.gravity;
        let force = match cfg.side {
            MeasurementSide::Ideal => return None,
            MeasurementSide::Wheel => (cfg.inertia * w[1] + torque[0]) / cfg.radius,
            MeasurementSide::Body => -cfg.mass * v[1] - resistance[0],
        };
        let sample = Sample::new(v[0] - cfg.radius * w[0], force / weight);
        (sample.slip_velocity.is_finite() && sample.mu.is_finite()).then_some(sample)
    }

    /// The ideal measurement (model §4, §7): passes the plant's true slip
    /// velocity \[m/s\] and adhesion coefficient \[–\] through, unfiltered;
    /// `None` if either is not finite. Works whatever the configured side.
    pub fn ideal(&mut self, slip_velocity: T, mu: T) -> Option<Sample<T>> {
        if slip_velocity.is_finite() && mu.is_finite() {
            Some(Sample::new(slip_velocity, mu))
        } else {
            self.rejected = self.rejected.saturating_add(1);
            None
        }
    }
}

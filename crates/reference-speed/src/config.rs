//! Immutable, validated configuration. State lives in
//! [`crate::ReferenceSpeed`].
//!
//! Every key that is a quantity carries its SI unit as a suffix (`_s`,
//! `_m_s`, `_m_s2`, …), in Rust and in TOML alike.

use core::fmt;
use core::str::FromStr;

use num_traits::Float;

use crate::error::{
    ConfigError, finite, fraction, non_negative, non_negative_or_infinite, positive, ratio, wide,
};

/// The largest number of axles an estimator takes (a car has 2–8).
pub const MAX_AXLES: usize = 8;
// `axle_count`'s range text ("in 1..=8") spells it out.
const _: () = assert!(MAX_AXLES == 8);

pub(crate) use antislip_numeric::lit;
pub use antislip_numeric::{GRAVITY_M_S2, periods};

/// Which estimator computes v̂ (model §10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum EstimatorKind {
    /// The industry baseline: the fastest plausible axle, its rate bounded
    /// by `d_max_m_s2` and `a_max_m_s2`. Uses the tachos only.
    FastestAxle,
    /// A Kalman filter on (v, b): accelerometer-driven prediction, gated
    /// axle-speed updates, ground-speed updates. The default.
    #[default]
    Kalman,
}

impl EstimatorKind {
    /// Both kinds, baseline first.
    pub const ALL: [Self; 2] = [Self::FastestAxle, Self::Kalman];

    /// The name used in configuration files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::FastestAxle => "fastest-axle",
            Self::Kalman => "kalman",
        }
    }
}

impl fmt::Display for EstimatorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for EstimatorKind {
    type Err = ConfigError;
    /// Parses `fastest-axle` or `kalman`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "fastest-axle" => Ok(Self::FastestAxle),
            "kalman" => Ok(Self::Kalman),
            _ => Err(ConfigError::UnknownName {
                parameter: "kind",
                expected: "fastest-axle, kalman",
            }),
        }
    }
}

/// Tacho plausibility rules, shared by both estimators. A tacho that fails
/// either rule is flagged on its axle ([`crate::AxleFlags::TACHO_LOW`],
/// [`crate::AxleFlags::TACHO_FROZEN`]) and left out of the estimate until
/// its reading is plausible again (the flags are not latched).
///
/// - **Low**: the reading stays more than `low_reading_m_s` below the
///   previous estimate v̂ for `low_reading_time_s`, while another axle's
///   reading is not that low (when every axle reads low, the estimate is
///   the suspect). This catches a tacho that drops to 0 while the others
///   roll, and equally a wheel that stays locked: the wheel
///   rotation monitoring of EN 15595 (clause 5.1.7) asks for that too.
///   Both estimators already leave such a reading out of v̂ (it is far below
///   it); the flag says why.
/// - **Frozen**: the reading has been equal to its previous value for
///   `frozen_time_s`, while a reference moved by at least
///   `frozen_change_m_s` since the freeze began. The references are the
///   fastest of the other axles whose reading changed this period and whose
///   tacho has not failed (low-passed with a time constant of
///   `frozen_time_s`/4, so their noise does not seem to move them), and the
///   ground speed. Not v̂: it moves towards the readings and would flag a
///   constant reading it converges to; nor the accelerometer's integral,
///   which drifts by the bias error while b̂ is being learnt. A held tacho
///   reading high would otherwise keep the fastest-axle estimate up. With a
///   single axle and no ground speed nothing reveals a held tacho: the
///   Kalman filter leaves it out once it lies outside the fast gate.
///
/// The defaults are choices, not values from a standard:
/// - `low_reading_m_s` = 3 m/s, more than twice the slip velocity a WSP
///   holds a sliding axle at (the paper's optimum is 1.21 m/s), so a
///   controlled slide is never flagged; `low_reading_time_s` = 1 s, the
///   time Open Rails lets a slip last before it flags it (docs/references.md);
/// - `frozen_time_s` = 0.2 s and `frozen_change_m_s` = 0.5 m/s: a toothed
///   wheel of 60 teeth on a 0.45 m wheel gives a pulse every 94 ms at
///   0.5 m/s, during which the car changes speed by < 0.1 m/s at 1 m/s²,
///   so a slow tacho that updates only on a pulse is not flagged; at
///   1 m/s² a held tacho is flagged after 0.5 s.
///
/// A tacho frozen near standstill (no pulses at all) can be flagged once the
/// estimate has fallen by `frozen_change_m_s`; that does not change v̂
/// (every axle then reads about the same).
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
pub struct TachoCheckConfig<T> {
    /// [m/s] ≥ 0: a reading this far below the previous estimate counts
    /// as low. Default 3 m/s.
    pub low_reading_m_s: T,
    /// \[s\] ≥ 0 (∞ disables the rule): how long a reading must stay low
    /// before its tacho is flagged. Default 1 s.
    pub low_reading_time_s: T,
    /// \[s\] ≥ 0 (∞ disables the rule): how long a reading must stay
    /// frozen (equal to its previous value) before it can be flagged.
    /// Default 0.2 s.
    pub frozen_time_s: T,
    /// [m/s] > 0: how far a reference must move during the freeze for a
    /// frozen reading to be flagged. Default 0.5 m/s.
    pub frozen_change_m_s: T,
}

impl<T: Float> Default for TachoCheckConfig<T> {
    fn default() -> Self {
        Self {
            low_reading_m_s: lit(3.0),
            low_reading_time_s: lit(1.0),
            frozen_time_s: lit(0.2),
            frozen_change_m_s: lit(0.5),
        }
    }
}

impl<T: Float> TachoCheckConfig<T> {
    fn validate(&self) -> Result<(), ConfigError> {
        non_negative("tacho.low_reading_m_s", self.low_reading_m_s)?;
        non_negative_or_infinite("tacho.low_reading_time_s", self.low_reading_time_s)?;
        non_negative_or_infinite("tacho.frozen_time_s", self.frozen_time_s)?;
        positive("tacho.frozen_change_m_s", self.frozen_change_m_s)
    }
}

/// Noise model, gate and accelerometer checks of the Kalman filter on the
/// state x = (v, b): the car's speed and the accelerometer's bias.
///
/// Model, per period h (model §10):
///
/// ```text
/// accelerometer usable:  v⁻ = v + h·(a_m − b − g·sin θ),  b⁻ = b
///                        Q  = diag((h·σ_a)², σ_b²·h)
/// no usable reading:     v⁻ = v,                          b⁻ = b
///                        Q  = diag(q_u·h, σ_b²·h)
/// axle i:                y_i = v + n_i,  n_i ~ N(0, σ_y²)   (gated)
/// ground speed:          z   = v + n_g,  n_g ~ N(0, σ_g²)
/// ```
///
/// (the g·sin θ term only when the gradient is given; otherwise b absorbs
/// it while an axle rolls). The defaults are choices, reasoned as each
/// field says; tune them to the sensors fitted.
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
pub struct KalmanConfig<T> {
    /// σ_y [m/s] > 0: standard deviation of one axle-speed reading r̂·ω̃_i
    /// about the car's speed while the axle rolls, taken as white. Default
    /// 0.2 m/s (a choice: tooth-pitch errors of a toothed wheel of 0.5–1 %
    /// at 20–30 m/s, speed quantisation over one period, rolling creep).
    /// It sets how fast the axles pull v̂: with σ_a = 0.1 m/s² and four
    /// axles the filter's time constant is about (σ_y/√n)/σ_a ≈ 1 s, so an
    /// axle starting to slide drags v̂ little before it is caught. It also
    /// sets the σ term of the gates, 3·√(P_vv + σ_y²) ≈ 0.6 m/s.
    pub axle_noise_m_s: T,
    /// σ_g [m/s] > 0: standard deviation of one ground-speed reading.
    /// Default 0.05 m/s: docs/references.md quotes a peak error of ≈ 0.47 km/h
    /// (0.13 m/s) for cross-correlated radars, taken here as about 3 σ.
    pub ground_speed_noise_m_s: T,
    /// σ_a [m/s²] > 0: standard deviation of one accelerometer sample
    /// (white, per period). Default 0.1 m/s² (a choice: a MEMS sensor's
    /// noise plus filtered car-body vibration).
    pub accelerometer_noise_m_s2: T,
    /// σ_b [m/s²/√s] > 0: the bias b performs a random walk of this
    /// density. Default 1e-4 m/s²/√s (a choice: the bias wanders by
    /// σ_b·√60 s ≈ 0.8 mm/s² ≈ 80 µg in a minute, the order of an
    /// industrial MEMS accelerometer's bias instability; not checked against
    /// a data sheet).
    /// It sets the filter's memory for b, about (σ_y·√(12·h/n)/σ_b)^½ ≈
    /// 10 s: a slide caught after d seconds moves b̂ by about
    /// 3·r·(d/T)² for an axle diverging at r m/s², which 10 s of dead
    /// reckoning multiply by 10 s. When the gradient is not given, b also
    /// follows g·sin θ, which walks with the distance run
    /// (`grade_walk_m_s2_per_sqrt_m`).
    pub bias_walk_m_s2_per_sqrt_s: T,
    /// q_u [m²/s³] > 0: spectral density of the car's acceleration when no
    /// accelerometer reading can be used (none fitted, missing, out of
    /// range or stuck): the prediction then holds v and its variance grows
    /// by q_u·h. Default 0.1 m²/s³ (a choice: σ_v grows by 0.32 m/s in the
    /// first second without a measurement; with four axles of σ_y the
    /// estimate then lags a constant 1 m/s² by about
    /// 1/√(q_u·n/(σ_y²·h)) ≈ 1 cm and its noise is about
    /// (q_u·σ_y²·h/n)^¼ ≈ 3 cm).
    pub unmodelled_acceleration_m2_s3: T,
    /// σ_v,0 [m/s] > 0: standard deviation of the first estimate, which
    /// is the ground speed or the fastest plausible axle of the first
    /// period that has one. Default 1 m/s.
    pub initial_speed_sd_m_s: T,
    /// σ_b,0 [m/s²] > 0: standard deviation of the initial bias estimate
    /// b̂ = 0. Default 0.5 m/s² (a choice: a MEMS zero-g offset of a few
    /// tens of mg plus an unknown gradient of up to 4 %, g·0.04 ≈
    /// 0.39 m/s²).
    pub initial_bias_sd_m_s2: T,
    /// [–] > 0: an axle is gated out when its innovation lies further than
    /// `gate_sigma`·√S from the prediction (S = P_vv + σ_y²), unless the
    /// absolute and relative gates of [`ReferenceSpeedConfig`] are wider.
    /// Default 3.
    pub gate_sigma: T,
    /// κ \[σ\] ≥ 0: the slack of each axle's slide detector, a one-sided
    /// CUSUM (Page 1954) on its normalised innovation z = ν/√S:
    /// g ← min(2λ, max(0, g − (ν − ν̄)/√S − κ)), run every period the axle
    /// has a usable reading, ν̄ the axle's mean innovation (see
    /// `offset_time_s`). The axle is left out while g ≥ λ. It catches an axle
    /// whose slip is still inside the gates but growing (the filter follows
    /// such an axle with a lag, so its innovations stay negative), and keeps
    /// out an axle deep in a slide even when noise brings a reading inside
    /// the gate; once the axle rolls again g falls by about κ per period, so
    /// it is back after λ/κ periods.
    /// Default 1.
    pub cusum_slack_sigma: T,
    /// λ \[σ\] > 0: the detector's threshold. Default 10: with κ = 1,
    /// Siegmund's approximation gives about 2.5·10⁹ periods between false
    /// alarms of a consistent filter (a week at 4 axles and 1 kHz); an axle
    /// diverging at 3.2 m/s² is caught after ≈ 0.1 s.
    pub cusum_threshold_sigma: T,
    /// \[s\] > 0: time constant of each axle's mean innovation ν̄, learnt
    /// whenever the axle has a usable reading and subtracted by the slide
    /// detector, so the detector reacts to a change (a slide's onset) and
    /// not to a persistent offset (a wheel radius off r̂, steady creep):
    /// without it, it would leave out an axle whose wheel is 1 % large at
    /// 25 m/s, then the next lowest, until only the fastest axle remained.
    /// A slide that lasts is kept out by the gates. Default 2 s (a choice:
    /// twenty times the time the detector takes to catch a slide, so a
    /// slide's onset moves ν̄ by a few per cent of itself).
    pub offset_time_s: T,
    /// [m/s²] > 0: a bias estimate |b̂| above this is implausible
    /// ([`crate::Health::BIAS_IMPLAUSIBLE`]): the accelerometer is still
    /// used while axles roll (b̂ keeps learning) but not to dead-reckon.
    /// Default 1 m/s² (a choice: twice the initial bias spread).
    pub bias_limit_m_s2: T,
    /// [m/s²] > 0: a reading |a_m| above this is rejected for the period
    /// ([`crate::Health::ACCELEROMETER_OUT_OF_RANGE`]). Default 5 m/s²
    /// (a choice: far beyond d_max plus any railway gradient).
    pub accelerometer_range_m_s2: T,
    /// \[s\] ≥ 0 (∞ disables the check): a reading equal to the previous
    /// one for this long is taken as stuck
    /// ([`crate::Health::ACCELEROMETER_STUCK`]) and not used until it
    /// changes. Default 0.5 s. A noise-free simulated accelerometer at an
    /// exactly constant acceleration is flagged too: disable it there.
    pub accelerometer_frozen_time_s: T,
    /// k [–] ≥ 0, finite: the upper bound of the speed the filter reports,
    /// v̄ = v̂ + k·√P_vv ([`crate::ReferenceSpeedOutput::speed_upper_bound_m_s`]),
    /// on which a brake control takes decisions that must not be taken on
    /// a speed that may be too low (the anti-slip cut-out: cutting out
    /// while the car still runs above the cut-out speed lets a sliding
    /// wheel lock). Default 3 (a choice: the σ of the gates, `gate_sigma`;
    /// for a Gaussian error, v ≤ v̄ with probability 0.9987). The
    /// measured case (issue 14): at the end of a stop on low adhesion
    /// every axle slides, the filter dead-reckons and v̂ reaches the 1 m/s
    /// cut-out some 0.1 m/s low with σ_v ≈ 0.05–0.1 m/s.
    pub speed_bound_sigma: T,
    /// ρ [–] in (0, 1]: when the filter can neither measure v nor
    /// dead-reckon because it lost the accelerometer (every axle gated out
    /// and no reading it can use: missing, stuck or out of range), v̂ falls
    /// at ρ times the deceleration it last trusted, −(a_m − b̂ − g·sin θ)
    /// of the last period with a usable reading and a plausible bias, kept
    /// within [`fallback_min_deceleration_m_s2`, d_max] (`d_max_m_s2`;
    /// before any such period, and with an implausible bias, whose
    /// readings before are suspect too, at d_max: the fastest-axle
    /// ramp). Below 1 the ramp over-estimates v while the car's
    /// deceleration holds: the units see more slip than there is and brake
    /// less, and the car settles where its deceleration is ρ times the last
    /// one (the safe side of model §10, at the cost of utilisation). At 1 —
    /// or at d_max — a fall of the deceleration (a wheel sliding past the
    /// peak) makes v̂ under-estimate v, the units brake harder, the wheels
    /// slide deeper. Measured (issue 14; metro-4 car from 12 m/s on the
    /// μ* = 0.06 rail, accelerometer stuck while every axle slides): the
    /// d_max ramp locked the axles for 18.4 s above the cut-out;
    /// ρ = 0.5, 0.7, 0.8, 0.9: no lock, utilisation 0.53, 0.71, 0.80, 0.88;
    /// ρ = 1: 0.15 s locked. Default 0.8 (a choice: a fifth of margin for
    /// the adhesion falling after the reading was last trusted).
    pub fallback_deceleration_ratio: T,
    /// [m/s²] > 0, at most `d_max_m_s2`: the least rate of that ramp, so
    /// that a deceleration last trusted near 0 (the accelerometer lost
    /// while the car coasted) cannot hold v̂ up for ever and the brake
    /// released with it. Default 0.1 m/s² (a choice: about the deceleration
    /// of a car sliding on the floor of the lowest adhesion this project
    /// tests, 0.4·0.03·g ≈ 0.12 m/s²).
    pub fallback_min_deceleration_m_s2: T,
    /// c \[s\] ≥ 0, finite: the creep of a rolling braked axle, taken as
    /// measurement error (issue 23). A braked wheel turns slower than the
    /// car by its creep, which grows with the braking effort, is about the
    /// same on every axle of the car and lasts for seconds: unlike the
    /// white tacho noise σ_y, averaging four axles at 1 kHz does not remove
    /// it. Its standard deviation is σ_c = c·|a_m|, a_m the accelerometer
    /// reading: the force per mass that the wheels (and the running
    /// resistance) exert on the car, gravity's share excluded, so a car
    /// coasting down a gradient is not taken to creep however it
    /// accelerates (0 without a usable accelerometer). It enters twice:
    ///
    /// - each rolling axle's noise becomes R = σ_y² + σ_c²·τ_c/h
    ///   (`creep_time_s` τ_c: an error that lasts τ_c carries the
    ///   information of one reading in τ_c/h), so while the car brakes the
    ///   axles pull v̂ and b̂ less and the creep's onset is not learnt as
    ///   accelerometer bias;
    /// - v̂ carries the creep of the axles it follows, and no averaging
    ///   shows it: the reported variance is P_vv + C, C = σ_c² of the last
    ///   period an axle updated the estimate, kept while none does (dead
    ///   reckoning starts from that anchor), reduced by the weight a
    ///   ground-speed update takes ((1 − K_v)² C).
    ///
    /// Default 0.2 s (measured: on the dry rail of
    /// `metro-4-dry-low-dry-kalman` the rolling axles creep 0.21–0.23 m/s
    /// at 1.2 m/s², 0.18–0.19 s; a choice just above it). Measured with
    /// c = 0 (issue 23's before): 99.8 % of that car's braking samples lie
    /// beyond 3σ.
    pub creep_per_acceleration_s: T,
    /// τ_c \[s\] ≥ 0, finite: how long the creep error lasts, for R
    /// (`creep_per_acceleration_s`). Default 0.1 s (a choice; measured
    /// with 0: 16.9 % of the dry-low-dry car's braking samples beyond 3σ,
    /// 2.8 % of the rule-based WSP's on the low-adhesion car, whose
    /// cut-out then fires at v̂ + 3σ 0.07 m/s below v).
    pub creep_time_s: T,
    /// σ_θg [m/s²/√m] ≥ 0, finite: the gradient, when it is not given
    /// ([`crate::ReferenceSpeedInput::gradient`]): b then holds the
    /// accelerometer's share of gravity g·sin θ with its bias (an
    /// accelerometer cannot tell the two apart, and nothing else on a car
    /// without a track database measures the gradient), and g·sin θ
    /// changes with the position, so b walks by this density per metre run
    /// on top of `bias_walk_m_s2_per_sqrt_s`: Q_bb = (σ_b² + σ_θg²·|v̂|)·h.
    /// Learnt while an axle rolls; while every axle slides the estimate's
    /// σ_v grows with the distance the gradient could have changed over.
    /// A gradient given: g·sin θ is removed and b walks by σ_b alone.
    /// Default 2e-4 m/s²/√m (a choice: g·sin θ wanders by about
    /// 6 mm/s², 0.06 % of gradient, in a kilometre; measured (issue 23) on
    /// the shipped four-axle stops: 0 leaves the 3 % downhill car's b̂
    /// 0.015 m/s² off after 5 s of coasting (the car runs onto the grade
    /// 0.3 s after the start), its cut-out fires at v̂ + 3σ 0.04 m/s below
    /// v and its axles lock 0.04 s above it; 5e-4 makes σ_v so wide after
    /// 37 s of dead reckoning on the low-adhesion car that v̂ + 3σ never
    /// falls below the 1 m/s cut-out).
    pub grade_walk_m_s2_per_sqrt_m: T,
    /// [m/s] ≥ 0: standstill evidence (issue 23), with
    /// `standstill_deceleration_m_s2` and `standstill_time_s`: every usable
    /// axle reads at most this. Default 0.05 m/s (a choice: a wheel turning
    /// this slowly is stopped or locked).
    pub standstill_speed_m_s: T,
    /// [m/s²] ≥ 0: standstill evidence: the accelerometer's deceleration
    /// |a_m − b̂ − g·sin θ|, low-passed over a quarter of
    /// `standstill_time_s` against its noise, is at most this. A car that still moves on
    /// locked wheels decelerates at its sliding floor A·μ*·g (0.24 m/s² on
    /// the lowest adhesion tested, 0.4·0.06·g) less any down gradient; a
    /// car at rest does not decelerate. Default 0.1 m/s² (a choice).
    pub standstill_deceleration_m_s2: T,
    /// \[s\] ≥ 0: both conditions must hold this long; the axles are then
    /// taken as they read, whatever the gates (v̂ goes to their 0). Before
    /// that, an axle found sliding that reads at most
    /// `standstill_speed_m_s` stays out, even once dead reckoning has
    /// taken v̂ to 0: locked wheels are not the car's speed (measured, issue
    /// 23: accepted, they took v̂ to 0 while the car still moved at
    /// 0.25–0.92 m/s). Default 0.3 s (a choice: longer than the brake
    /// takes to lock a wheel after the cut-out, so a deceleration's onset
    /// is seen).
    pub standstill_time_s: T,
}

impl<T: Float> Default for KalmanConfig<T> {
    fn default() -> Self {
        Self {
            axle_noise_m_s: lit(0.2),
            ground_speed_noise_m_s: lit(0.05),
            accelerometer_noise_m_s2: lit(0.1),
            bias_walk_m_s2_per_sqrt_s: lit(1e-4),
            unmodelled_acceleration_m2_s3: lit(0.1),
            initial_speed_sd_m_s: lit(1.0),
            initial_bias_sd_m_s2: lit(0.5),
            gate_sigma: lit(3.0),
            cusum_slack_sigma: lit(1.0),
            cusum_threshold_sigma: lit(10.0),
            offset_time_s: lit(2.0),
            bias_limit_m_s2: lit(1.0),
            accelerometer_range_m_s2: lit(5.0),
            accelerometer_frozen_time_s: lit(0.5),
            speed_bound_sigma: lit(3.0),
            fallback_deceleration_ratio: lit(0.8),
            fallback_min_deceleration_m_s2: lit(0.1),
            creep_per_acceleration_s: lit(0.2),
            creep_time_s: lit(0.1),
            grade_walk_m_s2_per_sqrt_m: lit(2e-4),
            standstill_speed_m_s: lit(0.05),
            standstill_deceleration_m_s2: lit(0.1),
            standstill_time_s: lit(0.3),
        }
    }
}

impl<T: Float> KalmanConfig<T> {
    fn validate(&self) -> Result<(), ConfigError> {
        positive("kalman.axle_noise_m_s", self.axle_noise_m_s)?;
        positive("kalman.ground_speed_noise_m_s", self.ground_speed_noise_m_s)?;
        positive(
            "kalman.accelerometer_noise_m_s2",
            self.accelerometer_noise_m_s2,
        )?;
        positive(
            "kalman.bias_walk_m_s2_per_sqrt_s",
            self.bias_walk_m_s2_per_sqrt_s,
        )?;
        positive(
            "kalman.unmodelled_acceleration_m2_s3",
            self.unmodelled_acceleration_m2_s3,
        )?;
        positive("kalman.initial_speed_sd_m_s", self.initial_speed_sd_m_s)?;
        positive("kalman.initial_bias_sd_m_s2", self.initial_bias_sd_m_s2)?;
        positive("kalman.gate_sigma", self.gate_sigma)?;
        non_negative("kalman.cusum_slack_sigma", self.cusum_slack_sigma)?;
        positive("kalman.cusum_threshold_sigma", self.cusum_threshold_sigma)?;
        positive("kalman.offset_time_s", self.offset_time_s)?;
        positive("kalman.bias_limit_m_s2", self.bias_limit_m_s2)?;
        positive(
            "kalman.accelerometer_range_m_s2",
            self.accelerometer_range_m_s2,
        )?;
        non_negative_or_infinite(
            "kalman.accelerometer_frozen_time_s",
            self.accelerometer_frozen_time_s,
        )?;
        non_negative("kalman.speed_bound_sigma", self.speed_bound_sigma)?;
        ratio(
            "kalman.fallback_deceleration_ratio",
            self.fallback_deceleration_ratio,
        )?;
        positive(
            "kalman.fallback_min_deceleration_m_s2",
            self.fallback_min_deceleration_m_s2,
        )?;
        non_negative(
            "kalman.creep_per_acceleration_s",
            self.creep_per_acceleration_s,
        )?;
        non_negative("kalman.creep_time_s", self.creep_time_s)?;
        non_negative(
            "kalman.grade_walk_m_s2_per_sqrt_m",
            self.grade_walk_m_s2_per_sqrt_m,
        )?;
        non_negative("kalman.standstill_speed_m_s", self.standstill_speed_m_s)?;
        non_negative(
            "kalman.standstill_deceleration_m_s2",
            self.standstill_deceleration_m_s2,
        )?;
        non_negative("kalman.standstill_time_s", self.standstill_time_s)
    }
}

/// Everything a [`crate::ReferenceSpeed`] needs, validated once by
/// [`crate::ReferenceSpeed::new`]. SI units throughout; each key carries
/// its unit.
///
/// The rate bounds `d_max_m_s2` and `a_max_m_s2` are the fastest-axle rule
/// of model §10; the Kalman filter's fallback, when it has nothing to
/// predict with, is bounded by `d_max_m_s2`
/// (`kalman.fallback_deceleration_ratio`). The gates decide which axle is sliding
/// (both estimators flag it; the Kalman filter leaves it out): an axle is
/// sliding when its reading lies below the prediction by more than
/// max(`slide_gate_m_s`, `gate_fraction`·v̂, `kalman.gate_sigma`·√S), and
/// implausibly fast when it lies above it by more than
/// max(`fast_gate_m_s`, `gate_fraction`·v̂, `kalman.gate_sigma`·√S).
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
pub struct ReferenceSpeedConfig<T> {
    /// The estimator. Default: Kalman (`"kalman"`).
    pub kind: EstimatorKind,
    /// h \[s\] > 0: the time between two `update` calls. Default 1 ms,
    /// the controller's default period (model §7).
    pub period_s: T,
    /// n in 1..=[`MAX_AXLES`]: the axles whose readings count; entries of
    /// the input beyond them are ignored. Default 4 (a metro car, model §9).
    pub axle_count: usize,
    /// g [m/s²] > 0: gravity, for the accelerometer's share g·sin θ of a
    /// known gradient (Kalman). Default [`GRAVITY_M_S2`] (9.81 m/s², model
    /// §1); the car's brake control requires its own g here.
    pub gravity_m_s2: T,
    /// [m/s] > 0: the largest plausible speed. Readings above it count as
    /// no reading; v̂ and its standard deviation never exceed it. Default
    /// 100 m/s (360 km/h, a choice above any metro or mainline car).
    pub max_speed_m_s: T,
    /// d_max [m/s²] > 0: the largest plausible deceleration of the car:
    /// v̂ never falls faster than this (fastest axle), and falls at it
    /// when nothing can be measured or predicted (both). Default 2 m/s²
    /// (a choice: the commonly quoted emergency deceleration of
    /// 1.2–1.4 m/s², unchecked in docs/references.md, plus g·0.04 ≈ 0.39 m/s²
    /// for braking up a 4 % gradient, and below the dry-rail adhesion
    /// limit μ*·g ≈ 2.8 m/s² of the paper's Table 1).
    pub d_max_m_s2: T,
    /// a_max [m/s²] > 0: the largest plausible acceleration: the
    /// fastest-axle v̂ never rises faster. Default 1.5 m/s² (a choice: a
    /// metro's traction acceleration of about 1 m/s² plus a 4 % down
    /// gradient).
    pub a_max_m_s2: T,
    /// [m/s] ≥ 0: the absolute floor of the sliding gate. Default 0.5 m/s
    /// (a choice: below the slip a WSP holds a sliding axle at, 1.21 m/s in
    /// the paper; above the creep of a rolling braked axle, which on the
    /// paper's dry curve reaches 0.3 m/s at half the peak adhesion).
    pub slide_gate_m_s: T,
    /// [m/s] in [0, `slide_gate_m_s`]: an axle found sliding rejoins the
    /// Kalman estimate only when its reading lies less than
    /// max(`rejoin_gate_m_s`, `gate_fraction`·v̂) below the prediction (a
    /// hysteresis on the sliding gate). Default 0.2 m/s (a choice: the
    /// controller's low-speed rule holds the slip of a controlled axle at
    /// most at 0.2·v, which is under 0.2 m/s only below its 1 m/s
    /// cut-out, so an axle the WSP holds sliding near the end of a stop
    /// does not rejoin and pull v̂ down to it; far above the tacho noise).
    pub rejoin_gate_m_s: T,
    /// [–] in [0, 1): the rejoin gate shrinks with the prediction: an axle
    /// found sliding rejoins only within
    /// max(min(`rejoin_gate_m_s`, `rejoin_fraction`·v⁻), `gate_fraction`·v⁻)
    /// (issue 23). Default 0.1 (a choice: half the controller's low-speed
    /// slip-ratio limit 0.2·v, so an axle the WSP holds at that limit near
    /// the end of a stop does not rejoin; measured before this rule: below
    /// 0.67 m/s such axles, at 0.3·v on the low-adhesion car, came inside
    /// the 0.2 m/s gate, rejoined, and v̂ fell to the locked wheels' 0
    /// while the car still moved at 0.92 m/s).
    pub rejoin_fraction: T,
    /// [m/s] ≥ 0: the absolute floor of the gate on readings above the
    /// prediction (Kalman only). Default 1 m/s (a choice).
    pub fast_gate_m_s: T,
    /// [–] in [0, 1): the relative floor of both gates, as a fraction of
    /// the prediction. Default 0.02: wheel radii within about ±1 % of r̂
    /// (r_i = r̂·(1 + δ_i), model §9) keep their axles in the Kalman estimate
    /// (the lowest axle lies up to 2δ below an estimate that the others
    /// pull up); a wheel further off reads like a slide and is left out if
    /// large, and pulls the estimate up if small.
    pub gate_fraction: T,
    /// Tacho plausibility rules.
    pub tacho: TachoCheckConfig<T>,
    /// Kalman filter noise model and accelerometer checks.
    pub kalman: KalmanConfig<T>,
}

impl<T: Float> Default for ReferenceSpeedConfig<T> {
    fn default() -> Self {
        Self {
            kind: EstimatorKind::default(),
            period_s: lit(1e-3),
            axle_count: 4,
            gravity_m_s2: lit(GRAVITY_M_S2),
            max_speed_m_s: lit(100.0),
            d_max_m_s2: lit(2.0),
            a_max_m_s2: lit(1.5),
            slide_gate_m_s: lit(0.5),
            rejoin_gate_m_s: lit(0.2),
            rejoin_fraction: lit(0.1),
            fast_gate_m_s: lit(1.0),
            gate_fraction: lit(0.02),
            tacho: TachoCheckConfig::default(),
            kalman: KalmanConfig::default(),
        }
    }
}

impl<T: Float> ReferenceSpeedConfig<T> {
    /// The default configuration with another estimator and axle count.
    pub fn with_kind(kind: EstimatorKind, axle_count: usize) -> Self {
        Self {
            kind,
            axle_count,
            ..Self::default()
        }
    }

    /// Checks every parameter (of both estimators, whichever is selected).
    ///
    /// # Errors
    /// The first [`ConfigError`] found, naming the field path and range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("period_s", self.period_s)?;
        if self.axle_count == 0 || self.axle_count > MAX_AXLES {
            return Err(ConfigError::OutOfRange {
                parameter: "axle_count",
                value: wide(lit::<T>(self.axle_count as f64)),
                range: "in 1..=8",
            });
        }
        positive("gravity_m_s2", self.gravity_m_s2)?;
        positive("max_speed_m_s", self.max_speed_m_s)?;
        positive("d_max_m_s2", self.d_max_m_s2)?;
        positive("a_max_m_s2", self.a_max_m_s2)?;
        non_negative("slide_gate_m_s", self.slide_gate_m_s)?;
        finite("rejoin_gate_m_s", self.rejoin_gate_m_s)?;
        if !(self.rejoin_gate_m_s >= T::zero() && self.rejoin_gate_m_s <= self.slide_gate_m_s) {
            return Err(ConfigError::OutOfRange {
                parameter: "rejoin_gate_m_s",
                value: wide(self.rejoin_gate_m_s),
                range: "in [0, slide_gate_m_s]",
            });
        }
        fraction("rejoin_fraction", self.rejoin_fraction)?;
        non_negative("fast_gate_m_s", self.fast_gate_m_s)?;
        fraction("gate_fraction", self.gate_fraction)?;
        self.tacho.validate()?;
        self.kalman.validate()?;
        let least = self.kalman.fallback_min_deceleration_m_s2;
        if least > self.d_max_m_s2 {
            return Err(ConfigError::OutOfRange {
                parameter: "kalman.fallback_min_deceleration_m_s2",
                value: wide(least),
                range: "in (0, d_max_m_s2]",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_in_both_precisions() {
        assert!(ReferenceSpeedConfig::<f64>::default().validate().is_ok());
        assert!(ReferenceSpeedConfig::<f32>::default().validate().is_ok());
        let c = ReferenceSpeedConfig::<f64>::default();
        assert_eq!(c.kind, EstimatorKind::Kalman);
        assert_eq!((c.period_s, c.axle_count), (1e-3, 4));
        assert_eq!((c.d_max_m_s2, c.a_max_m_s2), (2.0, 1.5));
    }

    #[test]
    fn names_round_trip() {
        for kind in EstimatorKind::ALL {
            assert_eq!(kind.name().parse::<EstimatorKind>(), Ok(kind));
            assert_eq!(format!("{kind}"), kind.name());
        }
        assert!(matches!(
            "ideal".parse::<EstimatorKind>(),
            Err(ConfigError::UnknownName {
                parameter: "kind",
                ..
            })
        ));
    }
}

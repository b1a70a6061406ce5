//! The field's other anti-slip strategy families (issue 24): their
//! validated configurations and their per-period steps as pure functions of
//! a small `Copy` state, which [`crate::Controller`] runs inside the
//! supervisor every law shares.
//!
//! - [`PerturbationEsConfig`]: perturbation extremum seeking on the slip
//!   reference (dither, high-pass, demodulation, low-pass, integrator);
//! - [`SlidingModeEsConfig`]: sliding-mode extremum seeking (Drakunov et
//!   al. 1995);
//! - [`ObserverConfig`]: a disturbance-observer re-adhesion law
//!   (Ohishi / Kadowaki type).
//!
//! Only `+ − × ÷`, `sqrt`, `abs`, `min`, `max` run per period (the dither's
//! sine is a normalised rotation, the sliding-mode law's sign of a sine is
//! the sign of its wrapped argument): host and MCU give the same bits. The
//! one exponential (the observer's discrete pole) is taken once, at
//! construction, with `libm`.

use num_traits::Float;

use crate::error::{ConfigError, non_negative, positive};
use crate::minmax::MinMax;
use crate::num::lit;

/// Perturbation extremum seeking ([`crate::ControllerKind::PerturbationEs`]).
///
/// The law (MathWorks' "Extremum Seeking Control" block and its ABS
/// example; the discrete form of Brunton & Kutz's databook code, as
/// summarised in this project's reference notes):
///
/// ```text
/// v_s,ref = θ̂ + a·sin(ωt)                        the dithered slip reference
/// J       = F̂_a/(m·g)                            the measured objective (μ)
/// y       = HPF_ωh[J]                            removes J's mean
/// ξ       = LPF_ωl[y·sin(ωt)]                    ≈ (a/2)·dJ/dθ̂
/// dθ̂/dt  = k·ξ,   θ̂ ∈ [θ_min, θ_max]           gradient ascent
/// ```
///
/// The sliding-mode tracker of the configuration
/// ([`crate::ControllerConfig::discretisation`], super-twisting gains)
/// follows v_s,ref; its rate a·ω·cos(ωt) + k·ξ is fed forward.
///
/// Time-scale separation (averaging analysis): the slip loop must settle
/// well within a dither period (the implicit super-twisting tracker settles
/// in a few ms with an ideal brake: ≫ 10 Hz; a pneumatic brake of 1 s rise
/// time cannot follow a 10 Hz dither, and the gradient estimate is then
/// lost: the law needs a fast actuator), the dither must be faster than
/// both filters (ω_h, ω_l ≤ ω/5), and the integrator slower than the
/// filters: near the peak θ̂ converges at the rate k·(a/2)·|J''| (≈ 0.8 /s
/// on the paper's wet rail with the defaults), below ω_l = 2π rad/s.
/// Adaptation is frozen while the reference is not tracked (the previous
/// period's torque was limited by the demand or the actuator, or the
/// low-speed slip limit cut the reference, or below the cut-out speed): the
/// slip then does not respond to the dither.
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
pub struct PerturbationEsConfig<T> {
    /// a [m/s] > 0: dither amplitude on the slip reference. Default 0.1 m/s
    /// (a choice: 8 % of the Table 1 optimum 1.21 m/s; on the paper's wet
    /// curve the dither costs ½·|μ''|·a²/2 ≈ 1e-4 of μ, 0.2 % of the peak).
    #[cfg_attr(feature = "serde", serde(rename = "dither_amplitude_m_s"))]
    pub dither_amplitude: T,
    /// f = ω/2π \[Hz\] > 0: dither frequency, below a fifth of the control
    /// rate. Default 10 Hz (Brunton & Kutz's example).
    #[cfg_attr(feature = "serde", serde(rename = "dither_frequency_hz"))]
    pub dither_frequency: T,
    /// ω_h/2π \[Hz\] > 0: cut-off of the first-order high-pass filter on J,
    /// at most a fifth of the dither frequency. Default 2 Hz (Brunton &
    /// Kutz's example).
    #[cfg_attr(feature = "serde", serde(rename = "high_pass_hz"))]
    pub high_pass: T,
    /// ω_l/2π \[Hz\] > 0: cut-off of the first-order low-pass filter on the
    /// demodulated signal, at most a fifth of the dither frequency. Default
    /// 1 Hz (a choice: attenuates the 2ω ripple of the demodulation 20×).
    #[cfg_attr(feature = "serde", serde(rename = "low_pass_hz"))]
    pub low_pass: T,
    /// k [m/s² per unit of μ] ≥ 0: integrator gain. Default 300 (a choice:
    /// the convergence rate near the peak k·(a/2)·|J''| is 0.8 /s on the
    /// paper's wet rail, 0.3 /s on the programme's low-adhesion rail and
    /// 2.8 /s on Table 1 dry).
    #[cfg_attr(feature = "serde", serde(rename = "gain_m_s2"))]
    pub gain: T,
    /// θ̂(0) [m/s]: the slip reference the search starts from. Default
    /// 1.0 m/s (a choice, below every Table 1 and moving optimum, 1.21 to
    /// 2.42 m/s: a wheel brakes below the peak before it has learnt it).
    #[cfg_attr(feature = "serde", serde(rename = "initial_slip_velocity_m_s"))]
    pub initial_slip_velocity: T,
    /// θ_min [m/s] ≥ 0: the search's lower bound. Default 0.2 m/s (a choice).
    #[cfg_attr(feature = "serde", serde(rename = "min_slip_velocity_m_s"))]
    pub min_slip_velocity: T,
    /// θ_max [m/s] > θ_min: the search's upper bound. Default 4.0 m/s (a
    /// choice: above every preset's optimum, below a lock at metro speeds).
    #[cfg_attr(feature = "serde", serde(rename = "max_slip_velocity_m_s"))]
    pub max_slip_velocity: T,
}

impl<T: Float> Default for PerturbationEsConfig<T> {
    fn default() -> Self {
        Self {
            dither_amplitude: lit(0.1),
            dither_frequency: lit(10.0),
            high_pass: lit(2.0),
            low_pass: lit(1.0),
            gain: lit(300.0),
            initial_slip_velocity: lit(1.0),
            min_slip_velocity: lit(0.2),
            max_slip_velocity: lit(4.0),
        }
    }
}

fn bounds<T: Float>(
    initial: (&'static str, T),
    min: (&'static str, T),
    max: (&'static str, T),
    requirement: &'static str,
) -> Result<(), ConfigError> {
    non_negative(min.0, min.1)?;
    positive(max.0, max.1)?;
    non_negative(initial.0, initial.1)?;
    if !(min.1 < max.1 && initial.1 >= min.1 && initial.1 <= max.1) {
        return Err(ConfigError::Relation {
            requirement,
            reason: "the search starts inside a non-empty interval",
        });
    }
    Ok(())
}

impl<T: Float> PerturbationEsConfig<T> {
    pub(crate) fn validate(&self, period: T) -> Result<(), ConfigError> {
        positive(
            "perturbation_es.dither_amplitude_m_s",
            self.dither_amplitude,
        )?;
        positive("perturbation_es.dither_frequency_hz", self.dither_frequency)?;
        positive("perturbation_es.high_pass_hz", self.high_pass)?;
        positive("perturbation_es.low_pass_hz", self.low_pass)?;
        non_negative("perturbation_es.gain_m_s2", self.gain)?;
        bounds(
            (
                "perturbation_es.initial_slip_velocity_m_s",
                self.initial_slip_velocity,
            ),
            (
                "perturbation_es.min_slip_velocity_m_s",
                self.min_slip_velocity,
            ),
            (
                "perturbation_es.max_slip_velocity_m_s",
                self.max_slip_velocity,
            ),
            "perturbation_es: min_slip_velocity_m_s < max_slip_velocity_m_s, initial within them",
        )?;
        let five = lit::<T>(5.0);
        if self.dither_frequency * five * period > T::one() {
            return Err(ConfigError::Relation {
                requirement: "perturbation_es.dither_frequency_hz <= 1/(5·period_s)",
                reason: "at least five control periods per dither period",
            });
        }
        if self.high_pass * five > self.dither_frequency
            || self.low_pass * five > self.dither_frequency
        {
            return Err(ConfigError::Relation {
                requirement: "perturbation_es: high_pass_hz and low_pass_hz <= dither_frequency_hz / 5",
                reason: "time-scale separation: the dither must be faster than the filters",
            });
        }
        Ok(())
    }
}

/// Sliding-mode extremum seeking ([`crate::ControllerKind::SlidingModeEs`]),
/// after Drakunov, Özgüner, Dix & Ashrafi, "ABS control using optimum
/// search via sliding modes", IEEE TCST 3(1), 1995 (the form as summarised
/// in this project's reference notes; the paper itself was not read):
///
/// ```text
/// J = F̂_a/(m·g),   e = J − g(t),   ġ = ρ
/// dv_s,ref/dt = k·sign(sin(π·e/α)),   v_s,ref ∈ [θ_min, θ_max]
/// ```
///
/// Away from the peak, |dJ/dv_s|·k > ρ gives a sliding mode on one of the
/// surfaces e = n·α: J climbs the ramp g at the rate ρ; at the peak the
/// slope cannot keep up and the reference oscillates about the optimum, in
/// a band where |dJ/dv_s| < ρ/k. sign(sin(π·e/α)) is periodic in e with
/// period 2α, so g is kept within α of J by whole shifts of 2α (the law is
/// unchanged, g stays bounded), and for e in [−α, α) the sign of the sine is
/// the sign of e. The reference's rate switches sign at the chattering
/// frequency and is not fed forward. Adaptation (and the ramp, reset to J)
/// is frozen while the reference is not tracked, as for
/// [`PerturbationEsConfig`].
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
pub struct SlidingModeEsConfig<T> {
    /// k [m/s²] > 0: speed of the slip reference. Default 2 m/s² (a choice:
    /// the reference crosses the Table 1 optimum from 0 in 0.6 s).
    #[cfg_attr(feature = "serde", serde(rename = "reference_speed_m_s2"))]
    pub reference_speed: T,
    /// ρ [1/s] > 0: rate of the ramp g that J is made to climb (in units
    /// of μ per second). Default 0.02 /s (a choice: from μ = 0 to the
    /// programme's low-adhesion peak 0.06 in 3 s; the sliding condition
    /// |dμ/dv_s|·k > ρ then holds below 1.0 m/s on that rail and the
    /// oscillation band about the optimum is where |dμ/dv_s| < 0.01 s/m).
    #[cfg_attr(feature = "serde", serde(rename = "ramp_rate_per_s"))]
    pub ramp_rate: T,
    /// α [–] > 0: spacing of the sliding surfaces in J (μ units), above the
    /// noise of J. Default 0.002 (a choice: 3 % of the low-adhesion peak).
    pub spacing: T,
    /// v_s,ref(0) [m/s]. Default 1.0 m/s (as [`PerturbationEsConfig`]).
    #[cfg_attr(feature = "serde", serde(rename = "initial_slip_velocity_m_s"))]
    pub initial_slip_velocity: T,
    /// θ_min [m/s] ≥ 0. Default 0.2 m/s (a choice).
    #[cfg_attr(feature = "serde", serde(rename = "min_slip_velocity_m_s"))]
    pub min_slip_velocity: T,
    /// θ_max [m/s] > θ_min. Default 4.0 m/s (a choice).
    #[cfg_attr(feature = "serde", serde(rename = "max_slip_velocity_m_s"))]
    pub max_slip_velocity: T,
}

impl<T: Float> Default for SlidingModeEsConfig<T> {
    fn default() -> Self {
        Self {
            reference_speed: lit(2.0),
            ramp_rate: lit(0.02),
            spacing: lit(0.002),
            initial_slip_velocity: lit(1.0),
            min_slip_velocity: lit(0.2),
            max_slip_velocity: lit(4.0),
        }
    }
}

impl<T: Float> SlidingModeEsConfig<T> {
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        positive("sliding_mode_es.reference_speed_m_s2", self.reference_speed)?;
        positive("sliding_mode_es.ramp_rate_per_s", self.ramp_rate)?;
        positive("sliding_mode_es.spacing", self.spacing)?;
        bounds(
            (
                "sliding_mode_es.initial_slip_velocity_m_s",
                self.initial_slip_velocity,
            ),
            (
                "sliding_mode_es.min_slip_velocity_m_s",
                self.min_slip_velocity,
            ),
            (
                "sliding_mode_es.max_slip_velocity_m_s",
                self.max_slip_velocity,
            ),
            "sliding_mode_es: min_slip_velocity_m_s < max_slip_velocity_m_s, initial within them",
        )
    }
}

/// Disturbance-observer re-adhesion ([`crate::ControllerKind::DisturbanceObserver`]),
/// Ohishi / Kadowaki type (the observer form is the standard one; the
/// authors' own gains were not found, so every default is a choice).
///
/// The observer, with J_n, r the nominal inertia and radius and T_b the
/// brake torque of the previous period (the controller's own command: this
/// law assumes the brake applies what it is told; behind a slow actuator the
/// estimate is biased while the torque moves):
///
/// ```text
/// F̂_a·r = G(s)·(T_b + J_n·s·ω),   G(s) = 1/(τs + 1)
/// ```
///
/// (the issue writes T_b − J_n·s·ω in the traction convention; with model
/// (6), J·ω̇ = F_a·r − T_b, the braking form has +). It is computed without
/// differentiating ω: F̂_a·r = z + (J_n/τ)·ω, ż = (T_b − (J_n/τ)·ω − z)/τ,
/// z discretised exactly for a held input (z ← z + (1 − e^(−h/τ))·(u − z)).
/// The law:
///
/// - **apply**: the torque rises towards the demand at the re-apply rate,
///   while the largest F̂_a since the last re-adhesion, F̂_max, and its slip
///   v_s,max are tracked;
/// - **past the peak** — F̂_a fallen below (1 − δ)·F̂_max while the slip has
///   grown beyond v_s,max + Δv (F̂_a falling while v_s grows, with margins
///   against noise) — **limit**: T_b = F̂_a·r·(1 + margin), below the torque
///   F̂_a·r·(1 + J/(m r²)) that holds the slip, so the wheel re-adheres;
///   while the slip is beyond the low-speed limit below (a wheel near a
///   lock) the limit is F̂_a·r·(1 − lock_release) instead: a locked wheel
///   does not accelerate, so the observer reads F̂_a·r = T_b there, and a
///   limit at or above T_b would hold the torque (or raise it by the
///   margin each period) and with it the lock;
/// - **re-adhered** — v_s back at or below v_s,max — apply again, from the
///   present torque;
/// - the low-speed rule of every law ([`crate::LowSpeed`]): a slip above
///   η_max·v also counts as past the peak, and re-adhesion then needs
///   v_s ≤ η_max·v too (a curve whose peak lies at a fixed slip velocity
///   has its peak at a locked wheel once v falls below it; measured on the
///   programme's low-adhesion case before this rule: 3.7 s locked above
///   the cut-out).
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
pub struct ObserverConfig<T> {
    /// τ \[s\] > 0: time constant of G(s). Default 0.02 s (a choice: 20
    /// control periods, far below the 1 s brake rise time; the estimate's
    /// noise gain from ω is J_n/(τ·r)).
    #[cfg_attr(feature = "serde", serde(rename = "time_constant_s"))]
    pub time_constant: T,
    /// [–] ≥ 0, below J/(m r²): the torque limit past the peak is
    /// F̂_a·r·(1 + margin). Default 0 (a choice, the limiting case of the
    /// published form: the wheel re-adheres at the full rate the holding
    /// torque's excess J/(m r²) allows. Measured on the type-test
    /// programme's extremely-low-adhesion test, 3 seeds: at 0.05 the
    /// slower re-adhesion kept slips above the tacho check's 3 m/s long
    /// enough to flag the axle, and an axle locked up to 53 s above the
    /// cut-out; at 0, 0.9 s).
    pub margin: T,
    /// [–] in (0, 1]: past the peak with the slip beyond the low-speed
    /// limit η_max·v (a wheel near a lock), the torque limit is
    /// F̂_a·r·(1 − lock_release). A held wheel makes the observer read
    /// F̂_a·r = T_b, so the torque then falls towards 0 with the observer's
    /// time constant scaled by 1/lock_release until the wheel turns again.
    /// Default 0.5 (a choice: the torque of a locked wheel halves in about
    /// 1.4·τ).
    pub lock_release: T,
    /// δ [–] in [0, 1): how far F̂_a must fall below F̂_max to count as past
    /// the peak. Default 0.03 (a choice, above the estimate's noise).
    pub drop_fraction: T,
    /// Δv [m/s] ≥ 0: how far the slip must grow beyond v_s,max. Default
    /// 0.1 m/s (a choice).
    #[cfg_attr(feature = "serde", serde(rename = "slip_margin_m_s"))]
    pub slip_margin: T,
    /// Time \[s\] > 0 for the apply ramp to go from 0 to T_max. Default
    /// 1.0 s (EN 14531's brake-cylinder rise time, as the rule-based law).
    #[cfg_attr(feature = "serde", serde(rename = "reapply_time_s"))]
    pub reapply_time: T,
}

impl<T: Float> Default for ObserverConfig<T> {
    fn default() -> Self {
        Self {
            time_constant: lit(0.02),
            margin: lit(0.0),
            lock_release: lit(0.5),
            drop_fraction: lit(0.03),
            slip_margin: lit(0.1),
            reapply_time: lit(1.0),
        }
    }
}

impl<T: Float> ObserverConfig<T> {
    pub(crate) fn validate(&self, holding_excess: T, running: bool) -> Result<(), ConfigError> {
        positive("observer.time_constant_s", self.time_constant)?;
        non_negative("observer.margin", self.margin)?;
        if running && self.margin >= holding_excess {
            return Err(ConfigError::Relation {
                requirement: "observer.margin < plant J/(m·r²)",
                reason: "a limit of F̂_a·r·(1 + margin) must lie below the torque that holds the slip, or the wheel never re-adheres",
            });
        }
        antislip_numeric::error::finite_and(
            "observer.lock_release",
            self.lock_release,
            |v| v > T::zero() && v <= T::one(),
            "in (0, 1]",
        )?;
        non_negative("observer.drop_fraction", self.drop_fraction)?;
        if self.drop_fraction >= T::one() {
            return Err(ConfigError::OutOfRange {
                parameter: "observer.drop_fraction",
                value: crate::error::wide(self.drop_fraction),
                range: "in [0, 1)",
            });
        }
        non_negative("observer.slip_margin_m_s", self.slip_margin)?;
        positive("observer.reapply_time_s", self.reapply_time)
    }
}

/// The disturbance observer's state and its one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Observer<T> {
    /// z [N·m]: the filter state, G(s)·(T_b − (J_n/τ)·ω).
    pub z: T,
    /// False until the first finite wheel speed.
    pub started: bool,
}

impl<T: Float> Observer<T> {
    pub fn new() -> Self {
        Self {
            z: T::zero(),
            started: false,
        }
    }

    /// The next state and F̂_a [N], from the torque of the previous period
    /// `torque` [N·m] and the wheel speed `omega` [rad/s]; `gain` = J_n/τ
    /// [kg·m²/s], `alpha` = 1 − e^(−h/τ), `radius` r [m]. The first call
    /// starts with F̂_a = T_b/r (no wheel acceleration known yet).
    #[inline(never)] // out of the paper's path (controller::LawState)
    pub fn step(self, torque: T, omega: T, gain: T, alpha: T, radius: T) -> (Self, T) {
        let u = torque - gain * omega;
        let z = if self.started {
            self.z + alpha * (u - self.z)
        } else {
            u
        };
        (Self { z, started: true }, (z + gain * omega) / radius)
    }
}

/// The re-adhesion law's phase and its memory of the peak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Readhesion<T> {
    /// True while the torque is limited past the peak.
    pub limiting: bool,
    /// F̂_max [N] since the last re-adhesion.
    pub peak_force: T,
    /// v_s,max [m/s]: the slip at F̂_max.
    pub peak_slip: T,
}

impl<T: Float> Readhesion<T> {
    pub fn new() -> Self {
        Self {
            limiting: false,
            peak_force: T::zero(),
            peak_slip: T::zero(),
        }
    }

    /// The next phase and the torque [N·m] it asks for: `force` F̂_a [N],
    /// `slip` v_s [m/s], `slip_limit` the low-speed limit η_max·v [m/s]
    /// (a slip beyond it counts as past the peak), `last` the previous
    /// torque [N·m], `step` the apply ramp per period [N·m].
    #[allow(clippy::too_many_arguments)] // one call site; the law's inputs
    #[inline(never)] // out of the paper's path (controller::LawState)
    pub fn step(
        self,
        config: &ObserverConfig<T>,
        force: T,
        slip: T,
        slip_limit: T,
        radius: T,
        last: T,
        step: T,
    ) -> (Self, T) {
        let mut next = self;
        if next.limiting {
            if slip <= next.peak_slip.min_num(slip_limit) {
                // Re-adhered: forget the peak, apply again from here.
                next = Self {
                    limiting: false,
                    peak_force: force,
                    peak_slip: slip,
                };
                return (next, last + step);
            }
            return (next, Self::limit(config, force, slip, slip_limit, radius));
        }
        if force >= next.peak_force {
            next.peak_force = force;
            next.peak_slip = slip;
        }
        let past_peak = (force < (T::one() - config.drop_fraction) * next.peak_force
            && slip > next.peak_slip + config.slip_margin)
            || slip > slip_limit;
        if past_peak {
            next.limiting = true;
            return (next, Self::limit(config, force, slip, slip_limit, radius));
        }
        (next, last + step)
    }

    /// The torque [N·m] past the peak: F̂_a·r·(1 + margin), or, while the
    /// slip is beyond the low-speed limit `slip_limit` [m/s] (a wheel near
    /// a lock), F̂_a·r·(1 − lock_release). A locked wheel does not
    /// accelerate whatever the brake's torque above F_a·r (the brake holds
    /// it), so there the observer reads F̂_a·r = T_b and a limit at or
    /// above it would keep the wheel locked; below it the torque falls each
    /// period until it is below F_a·r and the wheel turns again. A turning
    /// wheel's F̂_a is its true force, and the lower limit only re-adheres
    /// it faster.
    fn limit(config: &ObserverConfig<T>, force: T, slip: T, slip_limit: T, radius: T) -> T {
        let factor = if slip > slip_limit {
            T::one() - config.lock_release
        } else {
            T::one() + config.margin
        };
        force * radius * factor
    }
}

/// A normalised rotation (cos ωt, sin ωt) advanced by ωh each period:
/// only `+ − × ÷ sqrt`, renormalised every step so it does not drift.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rotation<T> {
    pub cos: T,
    pub sin: T,
}

impl<T: Float> Rotation<T> {
    pub fn start() -> Self {
        Self {
            cos: T::one(),
            sin: T::zero(),
        }
    }

    /// Advanced by the angle whose cosine and sine are `c`, `s`.
    pub fn advance(self, c: T, s: T) -> Self {
        let cos = self.cos * c - self.sin * s;
        let sin = self.sin * c + self.cos * s;
        let norm = (cos * cos + sin * sin).sqrt();
        Self {
            cos: cos / norm,
            sin: sin / norm,
        }
    }
}

/// Perturbation extremum seeking's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PerturbationEs<T> {
    /// The dither's phase.
    pub phase: Rotation<T>,
    /// The high-pass filter's low-pass state [μ].
    pub mean: T,
    /// ξ: the low-passed demodulated signal [μ].
    pub gradient: T,
    /// θ̂ [m/s].
    pub centre: T,
    /// False until the first adaptation (the filter starts at J).
    pub started: bool,
}

/// Constants of the perturbation seeker derived once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PerturbationDerived<T> {
    /// cos ωh, sin ωh.
    pub cos_step: T,
    pub sin_step: T,
    /// a·ω [m/s²].
    pub dither_rate: T,
    /// High-pass and low-pass coefficients 1 − e^(−ω·h).
    pub high_alpha: T,
    pub low_alpha: T,
}

impl<T: Float> PerturbationDerived<T> {
    pub fn new(config: &PerturbationEsConfig<T>, period: T) -> Self {
        let h = period.to_f64().unwrap_or(f64::NAN);
        let tau = core::f64::consts::TAU;
        let angle = tau * config.dither_frequency.to_f64().unwrap_or(f64::NAN) * h;
        let pole = |hz: T| lit::<T>(1.0 - libm::exp(-tau * hz.to_f64().unwrap_or(f64::NAN) * h));
        Self {
            cos_step: lit(libm::cos(angle)),
            sin_step: lit(libm::sin(angle)),
            dither_rate: config.dither_amplitude * lit::<T>(tau) * config.dither_frequency,
            high_alpha: pole(config.high_pass),
            low_alpha: pole(config.low_pass),
        }
    }
}

impl<T: Float> PerturbationEs<T> {
    pub fn new(config: &PerturbationEsConfig<T>) -> Self {
        Self {
            phase: Rotation::start(),
            mean: T::zero(),
            gradient: T::zero(),
            centre: config.initial_slip_velocity,
            started: false,
        }
    }

    /// The next state, the reference v_s,ref [m/s] and its rate [m/s²] for
    /// this period, given J [μ] and whether to adapt.
    #[inline(never)] // out of the paper's path (controller::LawState)
    pub fn step(
        self,
        config: &PerturbationEsConfig<T>,
        derived: &PerturbationDerived<T>,
        objective: T,
        adapt: bool,
        period: T,
    ) -> (Self, T, T) {
        let mut next = self;
        if adapt {
            if !next.started {
                next.mean = objective;
                next.started = true;
            }
            next.mean = next.mean + derived.high_alpha * (objective - next.mean);
            let high = objective - next.mean;
            let demodulated = high * self.phase.sin;
            next.gradient = next.gradient + derived.low_alpha * (demodulated - next.gradient);
            next.centre = (next.centre + period * config.gain * next.gradient)
                .max_num(config.min_slip_velocity)
                .min_num(config.max_slip_velocity);
        }
        next.phase = self.phase.advance(derived.cos_step, derived.sin_step);
        let reference = next.centre + config.dither_amplitude * next.phase.sin;
        let centre_rate = if adapt {
            config.gain * next.gradient
        } else {
            T::zero()
        };
        let rate = centre_rate + derived.dither_rate * next.phase.cos;
        (next, reference, rate)
    }
}

/// Sliding-mode extremum seeking's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SlidingModeEs<T> {
    /// g(t) [μ]: the ramp J is made to climb.
    pub ramp: T,
    /// v_s,ref [m/s].
    pub reference: T,
    /// False until the first adaptation (the ramp starts at J).
    pub started: bool,
}

impl<T: Float> SlidingModeEs<T> {
    pub fn new(config: &SlidingModeEsConfig<T>) -> Self {
        Self {
            ramp: T::zero(),
            reference: config.initial_slip_velocity,
            started: false,
        }
    }

    /// The next state (its reference is this period's v_s,ref [m/s]) given
    /// J [μ] and whether to adapt.
    #[inline(never)] // out of the paper's path (controller::LawState)
    pub fn step(
        self,
        config: &SlidingModeEsConfig<T>,
        objective: T,
        adapt: bool,
        period: T,
    ) -> Self {
        let mut next = self;
        if !adapt || !next.started {
            next.ramp = objective;
            next.started = adapt;
            return next;
        }
        let alpha = config.spacing;
        let two_alpha = alpha + alpha;
        next.ramp = next.ramp + config.ramp_rate * period;
        let mut e = objective - next.ramp;
        // Keep e in [−α, α) by whole shifts of 2α (the law's period in e).
        if !(e >= -alpha && e < alpha) {
            let shifts = ((e + alpha) / two_alpha).floor();
            next.ramp = next.ramp + shifts * two_alpha;
            e = objective - next.ramp;
            if e >= alpha {
                next.ramp = next.ramp + two_alpha;
                e = e - two_alpha;
            } else if e < -alpha {
                next.ramp = next.ramp - two_alpha;
                e = e + two_alpha;
            }
        }
        // sign(sin(π·e/α)) = sign(e) for e in [−α, α).
        let direction = crate::law::sign(e);
        next.reference = (next.reference + period * config.reference_speed * direction)
            .max_num(config.min_slip_velocity)
            .min_num(config.max_slip_velocity);
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rotation_stays_on_the_circle_and_matches_sin() {
        let angle: f64 = 2.0 * core::f64::consts::PI * 10.0 * 1e-3;
        let mut r = Rotation::<f64>::start();
        for k in 1..=100_000 {
            r = r.advance(libm::cos(angle), libm::sin(angle));
            if k % 997 == 0 {
                let t = f64::from(k) * angle;
                assert!((r.sin - libm::sin(t)).abs() < 1e-9, "{k}");
                assert!((r.cos - libm::cos(t)).abs() < 1e-9, "{k}");
            }
        }
    }

    #[test]
    fn the_ramp_shift_keeps_the_law_and_bounds_g() {
        let c = SlidingModeEsConfig::<f64>::default();
        let mut s = SlidingModeEs::new(&c);
        s = s.step(&c, 0.05, true, 1e-3);
        // J constant: g climbs, e falls through the surfaces, g stays bounded
        let mut last_dir = 0.0;
        let mut switches = 0;
        for _ in 0..100_000 {
            let before = s.reference;
            s = s.step(&c, 0.05, true, 1e-3);
            assert!((s.ramp - 0.05).abs() <= c.spacing + 1e-12, "{}", s.ramp);
            let dir = (s.reference - before).signum();
            if dir != last_dir {
                switches += 1;
                last_dir = dir;
            }
        }
        // e sweeps the period 2α every 2α/ρ = 0.2 s: the direction flips
        // twice per sweep, 1000 times in 100 s
        assert!((990..=1010).contains(&switches), "{switches}");
    }

    #[test]
    fn a_held_wheel_is_released_each_period_until_it_turns() {
        // A locked wheel: ω = 0 and ω̇ = 0 whatever the torque above F_a·r
        // (the brake holds it), so the observer reads F̂_a·r = T_b. Past the
        // peak with the slip beyond the low-speed limit, each period's limit
        // is F̂_a·r·(1 − ρ) = T_b·(1 − ρ) (ρ = lock_release): T_n =
        // T_0·(1 − ρ)^n, below the true F_a·r after
        // ⌈ln(F_a·r/T_0)/ln(1 − ρ)⌉ periods. (Here F̂_a is handed in; the
        // observer's lag slows this in closed loop: the integration test.)
        let c = ObserverConfig::<f64> {
            margin: 0.05,
            lock_release: 0.05,
            ..ObserverConfig::default()
        };
        let (radius, v, limit) = (0.5, 20.0, 0.2 * 20.0);
        let (t0, true_torque) = (8000.0, 1000.0);
        let mut law = Readhesion {
            limiting: true,
            peak_force: 12_000.0,
            peak_slip: 1.2,
        };
        let mut torque = t0;
        let mut n = 0;
        while torque >= true_torque {
            let (next, t) = law.step(&c, torque / radius, v, limit, radius, torque, 10.0);
            assert!(next.limiting, "still sliding: no re-adhesion yet");
            assert!(
                (t - torque * (1.0 - c.lock_release)).abs() < 1e-9,
                "{n}: {t}"
            );
            law = next;
            torque = t;
            n += 1;
            assert!(n < 1000, "never released");
        }
        let expected = (libm::log(true_torque / t0) / libm::log(1.0 - c.lock_release)).ceil();
        assert_eq!(f64::from(n), expected);
        // A turning wheel's limit (slip within the low-speed limit) is
        // above F̂_a·r: F̂_a·r·(1 + margin).
        let (_, t) = law.step(&c, 10_000.0, 2.0, limit, radius, torque, 10.0);
        assert!(
            (t - 10_000.0 * radius * (1.0 + c.margin)).abs() < 1e-9,
            "{t}"
        );
    }

    #[test]
    fn the_observer_is_exact_on_a_constant_wheel_acceleration() {
        // J ω̇ = F r − T with F, T constant: the estimate settles on F.
        let (j, r, tau, h) = (240.0, 0.5, 0.02, 1e-3);
        let (force, torque) = (20_000.0, 12_000.0);
        let omega_dot = (force * r - torque) / j;
        let gain = j / tau;
        let alpha = 1.0 - libm::exp(-h / tau);
        let mut o = Observer::<f64>::new();
        let mut omega = 40.0;
        let mut estimate = 0.0;
        for _ in 0..2000 {
            let (next, f) = o.step(torque, omega, gain, alpha, r);
            o = next;
            estimate = f;
            omega += omega_dot * h;
        }
        // the discrete filter's ramp lag differs from τ by O(h²/τ)
        assert!((estimate - force).abs() < 0.01 * force, "{estimate}");
    }
}

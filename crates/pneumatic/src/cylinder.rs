//! The brake cylinder behind the WSP valves (model §11): its pressure under
//! apply, hold and vent, the torque it gives and the air it vents.

use crate::error::{ConfigError, non_negative, positive, within};
use crate::scalar::{Scalar, lit};
use crate::valve::ValveState;

/// p_n \[Pa\]: the normal pressure of "normal litres" (DIN 1343: 101 325 Pa,
/// 0 °C), the unit of the vented-air count.
pub const NORMAL_PRESSURE_PA: f64 = 101_325.0;

/// The physical parameters of one brake cylinder (or of the cylinders that
/// share one WSP valve unit), validated by [`BrakeCylinder::new`] or
/// [`crate::ValveModulator::new`]. SI units; pressures are gauge pressures
/// (above atmosphere).
///
/// model §11:
///
/// ```text
/// apply: ṗ = (p_c − p)/τ_a     hold: ṗ = 0     vent: ṗ = −p/τ_v
/// T_b = K_b · max(p − p_0, 0)
/// ```
///
/// The defaults (each field says where its number comes from, or that it is
/// a choice) describe one axle of the project's default wheelset: full
/// cylinder pressure gives the controller's default torque limit
/// T_max = 17 000 N·m, so a scenario that switches from the ideal
/// continuous actuator to valves brakes comparably.
///
/// ```
/// use antislip_pneumatic::BrakeCylinderConfig;
///
/// let c = BrakeCylinderConfig::<f64>::default();
/// // K_b = T_max / (p_max − p_0) = 17 000 N·m / 340 000 Pa
/// assert_eq!(c.rigging_gain_n_m_per_pa, 0.05);
/// assert!((c.max_torque() - 17_000.0).abs() < 1e-9);
/// assert_eq!(c.torque(c.return_spring_pressure_pa), 0.0);
/// assert!((c.pressure_for_torque(8_500.0) - 210_000.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        deny_unknown_fields,
        default,
        bound(deserialize = "T: Scalar + serde::Deserialize<'de>")
    )
)]
pub struct BrakeCylinderConfig<T> {
    /// τ_a \[s\]: fill (apply) time constant, > 0. Default 1/3 s: the
    /// first-order fill reaches 95 % of a step (1 − e⁻³) in 3·τ_a = 1.0 s,
    /// the brake-cylinder rise time of EN 14531's worked example (read here
    /// as the time to 95 %; the example's exact definition of the rise time
    /// is not checked). The example's 0.3 s delay is the distributor's
    /// response to the brake command, not the WSP valve's, and is not
    /// modelled: delay p_c upstream if it matters.
    pub fill_time_constant_s: T,
    /// τ_v \[s\]: vent time constant, > 0. Default 0.1 s, **a choice**: dump
    /// valves act faster than the fill; from full pressure the torque is
    /// gone after τ_v·ln(p_max/p_0) ≈ 0.225 s, close to the 0.25 s release
    /// ramp of the controller crate's rule-based baseline (itself a choice).
    pub vent_time_constant_s: T,
    /// p_0 \[Pa\]: return-spring pressure, ≥ 0 and below
    /// `max_pressure_pa`: the pressure the piston needs before the pads
    /// touch; below it the torque is zero. Default 40 000 Pa (0.4 bar),
    /// **a choice** (Open Rails has the parameter,
    /// `ORTSCylinderSpringPressure`, without a default value).
    pub return_spring_pressure_pa: T,
    /// K_b [N·m/Pa]: rigging gain from the pressure above p_0 to the brake
    /// torque at the wheel, > 0 (piston area × rigging ratio × rigging
    /// efficiency × pad friction × braking radius). Default 0.05 N·m/Pa,
    /// **derived**: K_b = T_max/(p_max − p_0) = 17 000/(380 000 − 40 000),
    /// so the full cylinder gives the controller's default T_max (Open
    /// Rails scales its brake force the same way: F_max·(p − p_spring)/
    /// (p_max − p_spring)). A rigging efficiency drawn on [0.75, 0.95] (the
    /// Monte-Carlo wagon model swestfechtel/19_IHHA_Wagon40) scales K_b.
    pub rigging_gain_n_m_per_pa: T,
    /// p_max \[Pa\]: the largest cylinder pressure, > 0: the demand pressure
    /// p_c is clamped to [0, p_max]. Default 380 000 Pa (3.8 bar), the
    /// brake-cylinder pressure of the Monte-Carlo wagon model
    /// swestfechtel/19_IHHA_Wagon40.
    pub max_pressure_pa: T,
    /// V \[m³\]: the air volume behind the valve (one cylinder, or the sum
    /// of the cylinders that share a bogie valve), > 0; only the vented-air
    /// count uses it. Default 0.0025 m³ (2.5 L), **a choice**: a quarter of
    /// the 10.3 L (630 in³) cylinder of a US freight car
    /// (k4kfh/idiotsGuideToRailroadPhysics, unchecked), i.e. that car's
    /// cylinder shared over four axles; Open Rails' derived default
    /// (0.07 m³/1.4/2.5 = 20 L per car) would give 5 L per axle.
    pub volume_m3: T,
}

impl<T: Scalar> Default for BrakeCylinderConfig<T> {
    fn default() -> Self {
        Self {
            fill_time_constant_s: lit::<T>(1.0) / lit(3.0),
            vent_time_constant_s: lit(0.1),
            return_spring_pressure_pa: lit(40_000.0),
            rigging_gain_n_m_per_pa: lit(0.05),
            max_pressure_pa: lit(380_000.0),
            volume_m3: lit(0.0025),
        }
    }
}

/// The inputs of an exact step made total: NaN and out-of-range values
/// replaced (see [`BrakeCylinderConfig::pressure_after`]), and whether any
/// was.
struct Sanitised<T> {
    pressure: T,
    demand: T,
    duration: T,
    invalid: bool,
}

impl<T: Scalar> BrakeCylinderConfig<T> {
    /// Checks every parameter.
    ///
    /// # Errors
    /// The first [`ConfigError`] found, naming the field path
    /// (`cylinder.fill_time_constant_s`, …).
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("cylinder.fill_time_constant_s", self.fill_time_constant_s)?;
        positive("cylinder.vent_time_constant_s", self.vent_time_constant_s)?;
        non_negative(
            "cylinder.return_spring_pressure_pa",
            self.return_spring_pressure_pa,
        )?;
        positive(
            "cylinder.rigging_gain_n_m_per_pa",
            self.rigging_gain_n_m_per_pa,
        )?;
        positive("cylinder.max_pressure_pa", self.max_pressure_pa)?;
        positive("cylinder.volume_m3", self.volume_m3)?;
        if self.return_spring_pressure_pa >= self.max_pressure_pa {
            return Err(ConfigError::Relation {
                requirement: "cylinder.return_spring_pressure_pa < cylinder.max_pressure_pa",
                reason: "below the return-spring pressure the brake gives no torque",
            });
        }
        crate::error::finite("cylinder.max_torque", self.max_torque())
    }

    /// T_b [N·m] = K_b·max(p − p_0, 0) at cylinder pressure `pressure_pa`
    /// \[Pa\] (model §11). 0 for a NaN pressure.
    pub fn torque(&self, pressure_pa: T) -> T {
        self.rigging_gain_n_m_per_pa * (pressure_pa - self.return_spring_pressure_pa).max(T::zero())
    }

    /// The torque [N·m] of the full cylinder, K_b·(p_max − p_0).
    pub fn max_torque(&self) -> T {
        self.torque(self.max_pressure_pa)
    }

    /// The demand pressure p_c \[Pa\] that calls for `torque_n_m` [N·m]:
    /// p_0 + T/K_b for T > 0, capped at p_max (so `+inf` gives p_max); 0
    /// (brake released) for T ≤ 0 and for NaN.
    pub fn pressure_for_torque(&self, torque_n_m: T) -> T {
        if torque_n_m > T::zero() {
            (self.return_spring_pressure_pa + torque_n_m / self.rigging_gain_n_m_per_pa)
                .min(self.max_pressure_pa)
        } else {
            T::zero()
        }
    }

    /// The air [NL, normal litres] a vent from `from_pa` down to `to_pa`
    /// \[Pa\] lets out: 1000·V·(p_from − p_to)/p_n, 0 when the pressure did
    /// not fall. Pressures outside [0, p_max] count as the nearest bound
    /// (NaN as 0), so the result is finite and at most the air of a full
    /// cylinder.
    ///
    /// Isothermal at constant volume: the air in the cylinder is ideal gas
    /// at the normal temperature (0 °C), so its normal volume is
    /// V·(p + p_atm)/p_n and a fall of the gauge pressure by Δp lets out
    /// V·Δp/p_n. The piston's stroke (the volume shrinks as the return
    /// spring pushes it back) is neglected. For cylinder air at T \[K\]
    /// rather than 273.15 K, multiply by 273.15/T (0.932 at 20 °C).
    pub fn vented_air_nl(&self, from_pa: T, to_pa: T) -> T {
        let zero = T::zero();
        let bound = |p: T| p.max(zero).min(self.max_pressure_pa);
        let drop = (bound(from_pa) - bound(to_pa)).max(zero);
        lit::<T>(1000.0) * self.volume_m3 * drop / lit(NORMAL_PRESSURE_PA)
    }

    /// The pressure \[Pa\] after `duration_s` \[s\] in state `valve` with the
    /// demand pressure `demand_pressure_pa` \[Pa\] held constant, from
    /// `pressure_pa` \[Pa\]: the exact solution of model §11's equations,
    ///
    /// ```text
    /// apply: p(t+Δt) = p_c + (p − p_c)·e^(−Δt/τ_a)
    /// hold:  p(t+Δt) = p
    /// vent:  p(t+Δt) = p·e^(−Δt/τ_v)
    /// ```
    ///
    /// so n steps of Δt equal one step of n·Δt to rounding, for any Δt.
    /// Total: `pressure_pa` is clamped to [0, p_max] (NaN counts as 0),
    /// `demand_pressure_pa` to [0, p_max] (NaN: the cylinder's own pressure,
    /// so apply changes nothing), a NaN or negative duration counts as 0
    /// and `+inf` gives the steady state. The result lies in [0, p_max].
    ///
    /// ```
    /// use antislip_pneumatic::{BrakeCylinderConfig, ValveState};
    ///
    /// let c = BrakeCylinderConfig::<f64>::default();
    /// // after one time constant of venting, 1/e of the pressure is left
    /// let p = c.pressure_after(300_000.0, ValveState::Vent, 0.0, c.vent_time_constant_s);
    /// assert!((p - 300_000.0 / core::f64::consts::E).abs() < 1e-9);
    /// ```
    pub fn pressure_after(
        &self,
        pressure_pa: T,
        valve: ValveState,
        demand_pressure_pa: T,
        duration_s: T,
    ) -> T {
        let s = self.sanitise(pressure_pa, demand_pressure_pa, duration_s);
        self.exact_step(s.pressure, valve, s.demand, s.duration)
    }

    /// Makes the inputs of a step total (see [`Self::pressure_after`]).
    fn sanitise(&self, pressure: T, demand: T, duration: T) -> Sanitised<T> {
        let zero = T::zero();
        let p_max = self.max_pressure_pa;
        let p = pressure.max(zero).min(p_max); // NaN → 0
        let (demand, bad_demand) = if demand.is_nan() {
            (p, true)
        } else {
            (demand.max(zero).min(p_max), false)
        };
        let bad_duration = duration.is_nan() || duration < zero;
        let duration = if bad_duration { zero } else { duration };
        Sanitised {
            pressure: p,
            demand,
            duration,
            invalid: pressure.is_nan() || bad_demand || bad_duration,
        }
    }

    /// The exact step for sanitised inputs: the one place the equation is
    /// written.
    fn exact_step(&self, p: T, valve: ValveState, p_c: T, dt: T) -> T {
        match valve {
            ValveState::Apply => {
                let decay = (-dt / self.fill_time_constant_s).exp_libm();
                if decay >= T::one() {
                    // Δt = 0 (or too short to show): exactly p, not p to
                    // the rounding of p_c + (p − p_c)
                    return p;
                }
                // Between p and p_c by construction; the clamp absorbs the
                // last bit of rounding (and so keeps p in [0, p_max]).
                (p_c + (p - p_c) * decay).max(p.min(p_c)).min(p.max(p_c))
            }
            ValveState::Hold => p,
            // decay ∈ [0, 1]: in [0, p] exactly
            ValveState::Vent => p * (-dt / self.vent_time_constant_s).exp_libm(),
        }
    }
}

/// What acts on a [`BrakeCylinder`] during one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CylinderInput<T> {
    /// The valve state, held over the step.
    pub valve: ValveState,
    /// p_c \[Pa\]: the pressure the brake demand calls for (the distributor
    /// or relay valve's output), held over the step; clamped to [0, p_max]
    /// (NaN: the cylinder's own pressure, flagged).
    pub demand_pressure_pa: T,
    /// Δt \[s\]: the step's length, ≥ 0 (NaN or negative: 0, flagged;
    /// `+inf`: the steady state).
    pub duration_s: T,
}

/// The result of one [`BrakeCylinder::update`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[must_use]
pub struct CylinderOutput<T> {
    /// p \[Pa\] at the end of the step, in [0, p_max].
    pub pressure_pa: T,
    /// T_b [N·m] = K_b·max(p − p_0, 0) at the end of the step.
    pub torque_n_m: T,
    /// Air vented during the step \[NL\] (0 unless the valve vented):
    /// [`BrakeCylinderConfig::vented_air_nl`] of the pressure drop.
    pub vented_air_nl: T,
    /// True when the demand pressure was NaN or the duration NaN or
    /// negative (replaced as documented on [`CylinderInput`]).
    pub invalid_input: bool,
}

/// A brake cylinder's pressure p \[Pa\] under its valve state: the plant of
/// model §11 for the simulator, and the model a
/// [`crate::ValveModulator`] can run of the cylinder it drives (one
/// equation for both).
///
/// `update` is exact for a piecewise-constant valve state and demand
/// pressure (see [`BrakeCylinderConfig::pressure_after`]), infallible,
/// allocation-free, and keeps p in [0, p_max] whatever it is fed.
///
/// ```
/// use antislip_pneumatic::{BrakeCylinder, BrakeCylinderConfig, CylinderInput, ValveState};
///
/// let config = BrakeCylinderConfig::<f64>::default();
/// let mut cylinder = BrakeCylinder::new(config)?;
/// // fill towards 3.8 bar for 1 s (= 3 τ_a): 95 % of the way
/// let out = cylinder.update(&CylinderInput {
///     valve: ValveState::Apply,
///     demand_pressure_pa: 380_000.0,
///     duration_s: 1.0,
/// });
/// let e = core::f64::consts::E;
/// assert!((out.pressure_pa - 380_000.0 * (1.0 - 1.0 / (e * e * e))).abs() < 1e-6);
/// assert!(out.torque_n_m > 15_000.0 && out.vented_air_nl == 0.0);
/// # Ok::<(), antislip_pneumatic::ConfigError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeCylinder<T> {
    config: BrakeCylinderConfig<T>,
    /// The pressure \[Pa\] `reset` returns to.
    initial_pressure: T,
    /// p \[Pa\], in [0, p_max].
    pressure: T,
}

impl<T: Scalar> BrakeCylinder<T> {
    /// Validates `config` and builds a vented cylinder (p = 0).
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid parameter.
    pub fn new(config: BrakeCylinderConfig<T>) -> Result<Self, ConfigError> {
        Self::with_pressure(config, T::zero())
    }

    /// Validates `config` and builds a cylinder at `pressure_pa` \[Pa\]
    /// (which [`BrakeCylinder::reset`] returns to).
    ///
    /// # Errors
    /// [`ConfigError`] naming the first invalid parameter, or
    /// `initial_pressure_pa` outside [0, p_max].
    pub fn with_pressure(
        config: BrakeCylinderConfig<T>,
        pressure_pa: T,
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        within(
            "initial_pressure_pa",
            pressure_pa,
            T::zero(),
            config.max_pressure_pa,
            "in [0, cylinder.max_pressure_pa]",
        )?;
        Ok(Self {
            config,
            initial_pressure: pressure_pa,
            pressure: pressure_pa,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &BrakeCylinderConfig<T> {
        &self.config
    }

    /// p \[Pa\]: the cylinder pressure now, in [0, p_max].
    pub fn pressure_pa(&self) -> T {
        self.pressure
    }

    /// T_b [N·m]: the brake torque now.
    pub fn torque_n_m(&self) -> T {
        self.config.torque(self.pressure)
    }

    /// Returns to the pressure given at construction.
    pub fn reset(&mut self) {
        self.pressure = self.initial_pressure;
    }

    /// Advances the pressure exactly over `input.duration_s` and reports the
    /// new pressure, torque and the air vented on the way.
    pub fn update(&mut self, input: &CylinderInput<T>) -> CylinderOutput<T> {
        let c = &self.config;
        let s = c.sanitise(self.pressure, input.demand_pressure_pa, input.duration_s);
        let before = s.pressure;
        let after = c.exact_step(before, input.valve, s.demand, s.duration);
        self.pressure = after;
        let vented_air_nl = if input.valve == ValveState::Vent {
            c.vented_air_nl(before, after)
        } else {
            T::zero()
        };
        CylinderOutput {
            pressure_pa: after,
            torque_n_m: c.torque(after),
            vented_air_nl,
            invalid_input: s.invalid,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_give_the_controllers_torque_limit() {
        let c = BrakeCylinderConfig::<f64>::default();
        assert!(c.validate().is_ok());
        assert!(BrakeCylinderConfig::<f32>::default().validate().is_ok());
        assert!((c.max_torque() - 17_000.0).abs() < 1e-9);
        assert_eq!(3.0 * c.fill_time_constant_s, 1.0);
    }

    #[test]
    fn invalid_parameters_name_their_field() {
        let c = BrakeCylinderConfig::<f64> {
            vent_time_constant_s: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            c.validate(),
            Err(ConfigError::OutOfRange {
                parameter: "cylinder.vent_time_constant_s",
                range: "> 0",
                ..
            })
        ));
        let c = BrakeCylinderConfig::<f64> {
            return_spring_pressure_pa: 400_000.0,
            ..Default::default()
        };
        assert!(matches!(c.validate(), Err(ConfigError::Relation { .. })));
        let c = BrakeCylinderConfig::<f32> {
            volume_m3: f32::NAN,
            ..Default::default()
        };
        assert_eq!(
            c.validate(),
            Err(ConfigError::NotFinite {
                parameter: "cylinder.volume_m3"
            })
        );
        let c = BrakeCylinderConfig::<f64> {
            rigging_gain_n_m_per_pa: 1e300,
            max_pressure_pa: 1e300,
            ..Default::default()
        };
        assert_eq!(
            c.validate(),
            Err(ConfigError::NotFinite {
                parameter: "cylinder.max_torque"
            })
        );
        assert!(matches!(
            BrakeCylinder::with_pressure(BrakeCylinderConfig::<f64>::default(), -1.0),
            Err(ConfigError::OutOfRange {
                parameter: "initial_pressure_pa",
                ..
            })
        ));
    }

    #[test]
    fn torque_and_its_inverse() {
        let c = BrakeCylinderConfig::<f64>::default();
        assert_eq!(c.torque(0.0), 0.0);
        assert_eq!(c.torque(40_000.0), 0.0);
        assert_eq!(c.torque(f64::NAN), 0.0);
        assert!((c.torque(140_000.0) - 5_000.0).abs() < 1e-9);
        assert_eq!(c.pressure_for_torque(0.0), 0.0);
        assert_eq!(c.pressure_for_torque(-3.0), 0.0);
        assert_eq!(c.pressure_for_torque(f64::NAN), 0.0);
        assert_eq!(c.pressure_for_torque(f64::INFINITY), 380_000.0);
        assert_eq!(c.pressure_for_torque(1e9), 380_000.0);
        for t in [1.0, 100.0, 5_000.0, 16_999.0] {
            assert!((c.torque(c.pressure_for_torque(t)) - t).abs() < 1e-9 * t.max(1.0));
        }
    }
}

//! The car as its brake control knows it: validated once, never changed.

use antislip_reference_speed::ReferenceSpeedConfig;
use antislip_wsp::{Scalar, UnitConfig};
use num_traits::Float;

use crate::{CarConfigError, DiameterCalibrationConfig, MAX_AXLES};

/// Running resistance f(v) = μ0 + μ1·v + μ2·v² \[N\] (model §2, the paper's
/// (7)), Davis form, for v > 0; 0 at and below standstill, so it never
/// pushes the car backwards.
///
/// The simulator's plant and the brake control's nominal model are both
/// this type (the plant's is the truth, the car unit's the model; they are
/// equal unless a scenario says otherwise).
///
/// ```
/// use antislip_car::RunningResistance;
///
/// let f = RunningResistance { constant_n: 100.0, linear_n_per_m_s: 2.0, quadratic_n_per_m2_s2: 0.5 };
/// assert_eq!(f.force(10.0), 100.0 + 20.0 + 50.0);
/// assert_eq!(f.force(0.0), 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct RunningResistance<T> {
    /// μ0 \[N\]: constant term.
    pub constant_n: T,
    /// μ1 \[N/(m/s)\]: linear term.
    pub linear_n_per_m_s: T,
    /// μ2 \[N/(m/s)²\]: quadratic (aerodynamic) term.
    pub quadratic_n_per_m2_s2: T,
}

impl<T: num_traits::Float> Default for RunningResistance<T> {
    /// The OSRD commuter train's share for one 8000 kg wheelset
    /// ([`RunningResistance::osrd_commuter_share`]).
    fn default() -> Self {
        Self::osrd_commuter_share(lit(8000.0))
    }
}

impl<T: num_traits::Float> RunningResistance<T> {
    /// The OSRD commuter train (390 t: A = 3003 N, B = 129.2 N/(m/s),
    /// C = 8.59 N/(m/s)², docs/references.md) scaled by mass to `mass_kg`
    /// \[kg\].
    pub fn osrd_commuter_share(mass_kg: T) -> Self {
        let share = mass_kg / lit(390_000.0);
        Self {
            constant_n: lit::<T>(3003.0) * share,
            linear_n_per_m_s: lit::<T>(129.2) * share,
            quadratic_n_per_m2_s2: lit::<T>(8.59) * share,
        }
    }

    /// f(v) \[N\] at vehicle speed `speed` \[m/s\] (model §2, (7)).
    pub fn force(&self, speed: T) -> T {
        if speed > T::zero() {
            self.constant_n + speed * (self.linear_n_per_m_s + speed * self.quadratic_n_per_m2_s2)
        } else {
            T::zero()
        }
    }

    fn validate(&self) -> Result<(), CarConfigError> {
        for (key, value) in [
            ("resistance.constant_n", self.constant_n),
            ("resistance.linear_n_per_m_s", self.linear_n_per_m_s),
            (
                "resistance.quadratic_n_per_m2_s2",
                self.quadratic_n_per_m2_s2,
            ),
        ] {
            if !(value.is_finite() && value >= T::zero()) {
                return Err(CarConfigError::out_of_range(key, value, "finite and ≥ 0"));
            }
        }
        Ok(())
    }
}

pub(crate) use antislip_numeric::lit;

/// One axle as the car's brake control knows it (its nominal model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxleNominal<T> {
    /// The bogie the axle belongs to (0 = the leading one): an axle whose
    /// tacho fails follows a healthy axle of its bogie: its measured
    /// applied torque where that is given, else its command.
    pub bogie: u8,
    /// w_i/Σw \[–\]: the axle's share of the static load, in (0, 1]: its
    /// share of the car's demand and running resistance (model §9).
    pub load_share: T,
    /// J_i \[kg·m²\]: the inertia of the axle's turning parts.
    pub inertia_kg_m2: T,
    /// r̂_i \[m\]: the nominal wheel radius, with which the brake control
    /// turns the tacho's ω̃_i into the axle speed r̂_i·ω̃_i for the reference
    /// speed and the car's demand into this axle's torque.
    pub radius_m: T,
}

impl<T: num_traits::Float> Default for AxleNominal<T> {
    /// The paper's wheelset (Table 3): 240 kg·m², 0.5 m, the whole load.
    fn default() -> Self {
        Self {
            bogie: 0,
            load_share: T::one(),
            inertia_kg_m2: lit(240.0),
            radius_m: lit(0.5),
        }
    }
}

/// The configuration of a car's brake control ([`crate::CarUnit`]): the
/// nominal car, one anti-slip unit per axle, the reference-speed estimator
/// when the car has one, and the recovery release's one parameter. `N` is
/// the number of axle slots (at most [`MAX_AXLES`]); `axle_count` of them
/// are used.
///
/// Everything the unit decides comes from here and from its inputs: it
/// never sees the simulated car's truth. A model that differs from the
/// plant is simply another configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarConfig<T, const N: usize = MAX_AXLES> {
    /// M \[kg\]: the car's nominal mass.
    pub mass_kg: T,
    /// g \[m/s²\].
    pub gravity_m_s2: T,
    /// The car's nominal running resistance.
    pub resistance: RunningResistance<T>,
    /// How many axles the car has, in 1..=N.
    pub axle_count: usize,
    /// Each axle's nominal model (the first `axle_count`).
    pub axles: [AxleNominal<T>; N],
    /// Each axle's anti-slip unit (the first `axle_count`). Every unit's
    /// `controller.period_s` is the car's control period h, one call of
    /// [`crate::CarUnit::update`].
    pub units: [UnitConfig<T>; N],
    /// The reference-speed estimator, run every control period on the
    /// axles' speeds r̂_i·ω̃_i, the accelerometer and the ground-speed
    /// sensor (its `period_s` the car's h, its `gravity_m_s2` the car's g,
    /// its `axle_count` the car's); `None`: the car is given its speed
    /// ([`crate::CarInput::vehicle_speed_m_s`], a simulation's ideal speed
    /// source).
    pub reference_speed: Option<ReferenceSpeedConfig<T>>,
    /// A \[–\] in (0, 1]: the sliding floor, as a fraction of the estimated
    /// peak, that the recovery release of an axle whose tacho froze counts
    /// on to spin its wheel up (default 0.4: Polach's ratio A, the floor of
    /// this project's low-adhesion rails; a choice).
    pub recovery_floor_ratio: T,
    /// The per-axle wheel-diameter calibration (off by default: the
    /// nominal radii r̂_i as given).
    pub diameter_calibration: DiameterCalibrationConfig<T>,
}

impl<T: Scalar, const N: usize> CarConfig<T, N> {
    /// A car of `axle_count` axles, every one with the unit `unit` and the
    /// nominal axle `axle`, the load shared equally, no reference-speed
    /// estimator; mass, g and resistance from the arguments.
    pub fn uniform(
        axle_count: usize,
        mass_kg: T,
        gravity_m_s2: T,
        resistance: RunningResistance<T>,
        axle: AxleNominal<T>,
        unit: UnitConfig<T>,
    ) -> Self {
        let share = T::one() / T::from(axle_count.max(1)).unwrap_or_else(T::one);
        Self {
            mass_kg,
            gravity_m_s2,
            resistance,
            axle_count,
            axles: [AxleNominal {
                load_share: share,
                ..axle
            }; N],
            units: [unit; N],
            reference_speed: None,
            recovery_floor_ratio: lit(0.4),
            diameter_calibration: DiameterCalibrationConfig::default(),
        }
    }

    /// The used axles' nominal models.
    pub fn axles(&self) -> &[AxleNominal<T>] {
        &self.axles[..self.axle_count.min(N)]
    }

    /// h \[s\]: the control period (every unit's `controller.period_s`).
    pub fn period_s(&self) -> T {
        self.units[0].controller.period
    }

    /// Checks every parameter and relation; the units and the
    /// reference-speed estimator are checked by their own constructors in
    /// [`crate::CarUnit::new`].
    ///
    /// # Errors
    /// [`CarConfigError`] naming the parameter by its key path.
    pub fn validate(&self) -> Result<(), CarConfigError> {
        if N == 0 || N > MAX_AXLES || self.axle_count == 0 || self.axle_count > N {
            return Err(CarConfigError::AxleCount {
                count: self.axle_count,
                slots: N,
            });
        }
        positive("mass_kg", self.mass_kg)?;
        positive("gravity_m_s2", self.gravity_m_s2)?;
        self.resistance.validate()?;
        self.diameter_calibration.validate()?;
        let ratio = self.recovery_floor_ratio;
        if !(ratio > T::zero() && ratio <= T::one()) {
            return Err(CarConfigError::out_of_range(
                "recovery_floor_ratio",
                ratio,
                "in (0, 1]",
            ));
        }
        for (i, a) in self.axles().iter().enumerate() {
            let axle = |key| CarConfigError::Axle { axle: i, key };
            if !(a.load_share > T::zero() && a.load_share <= T::one()) {
                return Err(axle("load_share"));
            }
            if !(a.inertia_kg_m2 > T::zero() && Float::is_finite(a.inertia_kg_m2)) {
                return Err(axle("inertia_kg_m2"));
            }
            if !(a.radius_m > T::zero() && Float::is_finite(a.radius_m)) {
                return Err(axle("radius_m"));
            }
        }
        let total = self
            .axles()
            .iter()
            .fold(T::zero(), |sum, a| sum + a.load_share);
        if Float::abs(total - T::one()) > lit(1e-6) {
            return Err(CarConfigError::out_of_range(
                "axles.load_share (sum)",
                total,
                "1 within 1e-6",
            ));
        }
        let h = self.period_s();
        for (i, unit) in self.units[..self.axle_count].iter().enumerate() {
            if unit.controller.period != h {
                return Err(CarConfigError::PeriodMismatch {
                    what: "units.controller.period_s",
                    axle: i,
                });
            }
        }
        if let Some(speed) = &self.reference_speed {
            if speed.period_s != h {
                return Err(CarConfigError::PeriodMismatch {
                    what: "reference_speed.period_s",
                    axle: 0,
                });
            }
            if speed.gravity_m_s2 != self.gravity_m_s2 {
                return Err(CarConfigError::out_of_range(
                    "reference_speed.gravity_m_s2",
                    speed.gravity_m_s2,
                    "equal to the car's gravity_m_s2",
                ));
            }
            if speed.axle_count != self.axle_count {
                return Err(CarConfigError::out_of_range(
                    "reference_speed.axle_count",
                    T::from(speed.axle_count).unwrap_or_else(T::nan),
                    "equal to the car's axle_count",
                ));
            }
        }
        Ok(())
    }

    /// The brake torque \[N·m\] that `demand` asks of axle `i`, at the
    /// speed `speed` \[m/s\] the brake control knows and with the curve
    /// resistance `curve_resistance_n` \[N\] it is told (model §9): the
    /// car's demand shared by static load w_i/Σw, through the nominal
    /// radius r̂_i and the axle's inertia J_i:
    ///
    /// - a force F \[N\]: T_i = w_i·F·r̂_i + J_i·(F/M)/r̂_i;
    /// - a deceleration a \[m/s²\]: F = M·a − f(v) − W, then as a force
    ///   with F/M = a, and never below 0;
    /// - a torque: as given, on every axle; `maximum`: the unit's T_max.
    pub fn demand_torque(
        &self,
        i: usize,
        demand: BrakeDemand<T>,
        speed: T,
        curve_resistance_n: T,
    ) -> T {
        let a = &self.axles[i];
        let (share, r, inertia) = (a.load_share, a.radius_m, a.inertia_kg_m2);
        match demand {
            BrakeDemand::Released => T::zero(),
            BrakeDemand::Maximum => self.units[i].controller.torque_max,
            BrakeDemand::AxleTorque(torque) => torque,
            BrakeDemand::Force(force) => share * force * r + inertia * (force / self.mass_kg) / r,
            BrakeDemand::Deceleration(decel) => {
                let force =
                    self.mass_kg * decel - self.resistance.force(speed) - curve_resistance_n;
                Float::max(share * force * r + inertia * decel / r, T::zero())
            }
        }
    }
}

fn positive<T: Scalar>(key: &'static str, value: T) -> Result<(), CarConfigError> {
    if value > T::zero() && Float::is_finite(value) {
        Ok(())
    } else {
        Err(CarConfigError::out_of_range(key, value, "finite and > 0"))
    }
}

/// What the car's brake demand asks for this period (the vehicle bus's
/// brake demand, or the driver's brake step as the brake control turns it
/// into one of these).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
#[non_exhaustive]
pub enum BrakeDemand<T> {
    /// No brake.
    #[default]
    Released,
    /// Emergency: every axle asks its unit's T_max.
    Maximum,
    /// The same brake torque \[N·m\] on every axle.
    AxleTorque(T),
    /// A brake force \[N\] for the whole car.
    Force(T),
    /// A deceleration \[m/s²\] for the whole car.
    Deceleration(T),
}

use crate::error::{finite, positive};
use crate::{AdhesionCurve, ParameterError, Peak, Real, numeric_peak};

/// Parameters of the Polach creep-force model, unvalidated.
///
/// Source: O. Polach, "Creep forces in simulations of traction vehicles
/// running on adhesion limit", Wear 258 (2005) 992–1000; the same form runs
/// in the Open Rails train simulator (`Axle.cs`). The model:
///
/// - friction coefficient falling with slip velocity w [m/s]:
///   f(w) = μ0·[(1 − A)·e^(−B·w) + A]
/// - gradient of tangential stress: ε = κ·(w / V) / f(w), with V the vehicle
///   speed and κ = (2/3)·C·π·a²·b / Q the contact-patch stiffness term
///   (C the contact shear stiffness, a and b the contact semi-axes, Q the
///   wheel load)
/// - adhesion coefficient (creep force over wheel load):
///   μ(w) = (2·f(w)/π)·[kA·ε / (1 + (kA·ε)²) + atan(kS·ε)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct PolachParams {
    /// μ0 [–]: friction coefficient at zero slip velocity.
    pub mu0: f64,
    /// A [–]: ratio of the friction coefficient at infinite slip velocity to μ0, in [0, 1].
    pub ratio_infinite: f64,
    /// B [s/m]: rate of the exponential friction decrease with slip velocity.
    #[cfg_attr(feature = "serde", serde(rename = "decay_s_per_m"))]
    pub decay: f64,
    /// kA [–]: reduction factor in the area of adhesion.
    pub k_adhesion: f64,
    /// kS [–]: reduction factor in the area of slip.
    pub k_slip: f64,
    /// κ = (2/3)·C·π·a²·b / Q [–]: contact-patch stiffness term of ε.
    pub stiffness: f64,
}

/// κ for the defaults: a metro wheelset of 8000 kg on two wheels
/// (Q = 39.24 kN each), circular contact of semi-axes a = b = 6 mm, shear
/// modulus G = 81 GPa, Kalker coefficient c11 = 4.12 (a/b = 1, ν = 0.28),
/// C = (3/8)·G·c11/a as in Polach (2005): κ = (2/3)·C·π·a²·b/Q = 240.4.
/// These contact figures are this project's assumption, not Polach's.
pub const DEFAULT_STIFFNESS: f64 = 240.4;

impl PolachParams {
    /// Polach (2005)'s dry set (kA = 1.00, kS = 0.40, μ0 = 0.55, A = 0.40,
    /// B = 0.60 s/m; quoted in docs/references.md as not checked against the
    /// primary text), with [`DEFAULT_STIFFNESS`].
    pub const DRY: Self = Self {
        mu0: 0.55,
        ratio_infinite: 0.40,
        decay: 0.60,
        k_adhesion: 1.00,
        k_slip: 0.40,
        stiffness: DEFAULT_STIFFNESS,
    };

    /// Polach (2005)'s wet set (kA = 0.30, kS = 0.10, μ0 = 0.30, A = 0.40,
    /// B = 0.20 s/m; not checked against the primary text), with
    /// [`DEFAULT_STIFFNESS`].
    pub const WET: Self = Self {
        mu0: 0.30,
        ratio_infinite: 0.40,
        decay: 0.20,
        k_adhesion: 0.30,
        k_slip: 0.10,
        stiffness: DEFAULT_STIFFNESS,
    };

    /// The Open Rails mapping from one zero-slip friction coefficient μ0:
    /// A = 0.4, B = max(1.6·μ0 − 0.28, 0.2), kA = max(2.8·μ0 − 0.54, 0.3),
    /// kS = max(1.2·μ0 − 0.26, 0.1). It gives [`PolachParams::DRY`] at
    /// μ0 = 0.55 and [`PolachParams::WET`] at μ0 = 0.30.
    pub fn from_mu0(mu0: f64) -> Self {
        let at_least = |x: f64, lo: f64| if x > lo { x } else { lo };
        Self {
            mu0,
            ratio_infinite: 0.4,
            decay: at_least(1.6 * mu0 - 0.28, 0.2),
            k_adhesion: at_least(2.8 * mu0 - 0.54, 0.3),
            k_slip: at_least(1.2 * mu0 - 0.26, 0.1),
            stiffness: DEFAULT_STIFFNESS,
        }
    }
}

/// The Polach model, validated. Its curve depends on the vehicle speed
/// (ε grows with the creepage w/V), so [`Polach::at_speed`] gives the
/// [`AdhesionCurve`] at one speed.
///
/// ```
/// use antislip_adhesion::{AdhesionCurve, Polach, PolachParams};
///
/// let dry = Polach::<f64>::new(PolachParams::DRY)?;
/// let curve = dry.at_speed(20.0); // m/s
/// let peak = curve.peak();
/// assert!(peak.mu > 0.3 && peak.mu < 0.55);
/// assert_eq!(curve.mu(-0.5), -curve.mu(0.5));
/// # Ok::<(), antislip_adhesion::ParameterError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Polach<T> {
    mu0: T,
    ratio_infinite: T,
    decay: T,
    k_adhesion: T,
    k_slip: T,
    stiffness: T,
}

/// Below this vehicle speed [m/s] the creepage w/V is taken at this speed,
/// so the curve stays finite at standstill.
pub const MIN_SPEED: f64 = 0.01;

impl<T: Real> Polach<T> {
    /// Validates `params`: every value finite, μ0 > 0, A in [0, 1],
    /// B ≥ 0, kA > 0, kS > 0, κ > 0.
    ///
    /// # Errors
    /// [`ParameterError`] naming the first parameter out of range.
    pub fn new(params: PolachParams) -> Result<Self, ParameterError> {
        positive("mu0", params.mu0)?;
        finite("ratio_infinite", params.ratio_infinite)?;
        if !(0.0..=1.0).contains(&params.ratio_infinite) {
            return Err(ParameterError::OutOfRange {
                parameter: "ratio_infinite",
                value: params.ratio_infinite,
                range: "in [0, 1]",
            });
        }
        finite("decay", params.decay)?;
        if params.decay < 0.0 {
            return Err(ParameterError::OutOfRange {
                parameter: "decay",
                value: params.decay,
                range: ">= 0",
            });
        }
        positive("k_adhesion", params.k_adhesion)?;
        positive("k_slip", params.k_slip)?;
        positive("stiffness", params.stiffness)?;
        Ok(Self {
            mu0: T::from_f64(params.mu0),
            ratio_infinite: T::from_f64(params.ratio_infinite),
            decay: T::from_f64(params.decay),
            k_adhesion: T::from_f64(params.k_adhesion),
            k_slip: T::from_f64(params.k_slip),
            stiffness: T::from_f64(params.stiffness),
        })
    }

    /// The curve μ(v_s) at vehicle speed `vehicle_speed` [m/s] (taken as at
    /// least [`MIN_SPEED`]; NaN is taken as [`MIN_SPEED`] too).
    pub fn at_speed(&self, vehicle_speed: T) -> PolachCurve<T> {
        PolachCurve {
            model: *self,
            speed: vehicle_speed.max(T::from_f64(MIN_SPEED)),
        }
    }

    /// f(w) = μ0·[(1 − A)·e^(−B·w) + A] and df/dw.
    #[inline]
    fn friction(&self, w: T) -> (T, T) {
        let e = (-self.decay * w).exp();
        let falling = self.mu0 * (T::ONE - self.ratio_infinite);
        (
            falling * e + self.mu0 * self.ratio_infinite,
            -falling * self.decay * e,
        )
    }
}

/// The Polach curve at one vehicle speed; see [`Polach`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolachCurve<T> {
    model: Polach<T>,
    speed: T,
}

impl<T: Real> PolachCurve<T> {
    /// The vehicle speed [m/s] this curve is taken at.
    pub fn speed(&self) -> T {
        self.speed
    }

    /// μ and dμ/dw at w = |v_s| ≥ 0.
    fn value_and_slope(&self, w: T) -> (T, T) {
        let m = &self.model;
        let (f, df) = m.friction(w);
        let two_over_pi = T::TWO / T::PI;
        if !w.is_finite() {
            // ε → ∞: the bracket tends to π/2 and f to μ0·A.
            return (f * two_over_pi * (T::PI * T::HALF), T::ZERO);
        }
        let scale = m.stiffness / self.speed;
        let eps = scale * w / f;
        let d_eps = scale * (f - w * df) / (f * f);
        let ka = m.k_adhesion * eps;
        let ks = m.k_slip * eps;
        let one_ka2 = T::ONE + ka * ka;
        let bracket = ka / one_ka2 + ks.atan();
        let d_bracket =
            m.k_adhesion * (T::ONE - ka * ka) / (one_ka2 * one_ka2) + m.k_slip / (T::ONE + ks * ks);
        (
            two_over_pi * f * bracket,
            two_over_pi * (df * bracket + f * d_bracket * d_eps),
        )
    }
}

impl<T: Real> AdhesionCurve<T> for PolachCurve<T> {
    fn mu(&self, slip_velocity: T) -> T {
        let (mu, _) = self.value_and_slope(slip_velocity.abs());
        if slip_velocity < T::ZERO { -mu } else { mu }
    }

    fn slope(&self, slip_velocity: T) -> T {
        self.value_and_slope(slip_velocity.abs()).1
    }

    /// Numeric ([`numeric_peak`]) over [0, 10] m/s, the range Open Rails
    /// and the paper's search use.
    fn peak(&self) -> Peak<T> {
        numeric_peak(self, T::ZERO, T::from_f64(10.0))
    }
}

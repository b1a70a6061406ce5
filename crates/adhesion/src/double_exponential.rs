use crate::error::{finite, positive};
use crate::{AdhesionCurve, ParameterError, Peak, Real};

/// The parameters β = [c1, c2, a, b] of the double-exponential
/// (Burckhardt-type) adhesion curve, unvalidated: what a scenario file or a
/// user writes. [`DoubleExponential::new`] validates them.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct DoubleExponentialParams {
    /// c1 [–]: amplitude of the slowly decaying term.
    pub c1: f64,
    /// c2 [–]: amplitude of the fast decaying term.
    pub c2: f64,
    /// a [s/m]: decay rate of the c1 term.
    #[cfg_attr(feature = "serde", serde(rename = "a_s_per_m"))]
    pub a: f64,
    /// b [s/m]: decay rate of the c2 term.
    #[cfg_attr(feature = "serde", serde(rename = "b_s_per_m"))]
    pub b: f64,
}

impl DoubleExponentialParams {
    /// β as an array `[c1, c2, a, b]`.
    pub const fn to_array(self) -> [f64; 4] {
        [self.c1, self.c2, self.a, self.b]
    }
}

/// The double-exponential adhesion curve of the paper, equation (4) (model §3.1):
///
/// μ(v_s) = c1·e^(−a·v_s) − c2·e^(−b·v_s) for v_s ≥ 0, extended oddly,
/// μ(v_s) = −μ(−v_s), for v_s < 0.
///
/// Only physical parameter sets can be built: c1 > 0, c2 > 0, 0 < a < b and
/// c2·b > c1·a (the curve rises at v_s = 0, so it has an interior peak).
///
/// ```
/// use antislip_adhesion::{AdhesionCurve, DoubleExponential};
///
/// let dry = DoubleExponential::<f64>::new(1.0, 1.0, 0.54, 1.2)?;
/// let peak = dry.peak();
/// assert!((peak.slip_velocity - 1.2099).abs() < 1e-4); // m/s
/// assert!((peak.mu - 0.2862).abs() < 1e-4);
/// assert!(DoubleExponential::<f64>::new(1.0, 1.0, 1.2, 0.54).is_err()); // a > b
/// # Ok::<(), antislip_adhesion::ParameterError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoubleExponential<T> {
    c1: T,
    c2: T,
    a: T,
    b: T,
}

impl<T: Real> DoubleExponential<T> {
    /// Validates and builds the curve from c1 [–], c2 [–], a [s/m], b [s/m].
    ///
    /// # Errors
    /// [`ParameterError`] naming the first parameter (or relation) that is
    /// not physical: each must be finite, c1 > 0, c2 > 0, a > 0, b > a,
    /// c2·b > c1·a.
    pub fn new(c1: T, c2: T, a: T, b: T) -> Result<Self, ParameterError> {
        positive("c1", c1.to_f64())?;
        positive("c2", c2.to_f64())?;
        positive("a", a.to_f64())?;
        finite("b", b.to_f64())?;
        if b <= a {
            return Err(ParameterError::Relation {
                requirement: "0 < a < b",
                reason: "the c2 term must decay faster than the c1 term",
            });
        }
        if c2 * b <= c1 * a {
            return Err(ParameterError::Relation {
                requirement: "c2·b > c1·a",
                reason: "the curve must rise at zero slip to have a peak",
            });
        }
        Ok(Self { c1, c2, a, b })
    }

    /// Builds without validation, for parameter sets valid by construction.
    pub(crate) const fn new_unchecked(c1: T, c2: T, a: T, b: T) -> Self {
        Self { c1, c2, a, b }
    }

    /// Validates and builds the curve from β = `[c1, c2, a, b]`.
    ///
    /// # Errors
    /// As [`DoubleExponential::new`].
    pub fn from_array(beta: [T; 4]) -> Result<Self, ParameterError> {
        Self::new(beta[0], beta[1], beta[2], beta[3])
    }

    /// Validates `params` and converts them to `T`.
    ///
    /// # Errors
    /// As [`DoubleExponential::new`].
    pub fn from_params(params: DoubleExponentialParams) -> Result<Self, ParameterError> {
        Self::new(
            T::from_f64(params.c1),
            T::from_f64(params.c2),
            T::from_f64(params.a),
            T::from_f64(params.b),
        )
    }

    /// The parameters as plain `f64` values.
    pub fn params(&self) -> DoubleExponentialParams {
        DoubleExponentialParams {
            c1: self.c1.to_f64(),
            c2: self.c2.to_f64(),
            a: self.a.to_f64(),
            b: self.b.to_f64(),
        }
    }

    /// β = `[c1, c2, a, b]` ([–], [–], [s/m], [s/m]).
    pub fn to_array(&self) -> [T; 4] {
        [self.c1, self.c2, self.a, self.b]
    }

    /// c1 [–].
    pub fn c1(&self) -> T {
        self.c1
    }
    /// c2 [–].
    pub fn c2(&self) -> T {
        self.c2
    }
    /// a [s/m].
    pub fn a(&self) -> T {
        self.a
    }
    /// b [s/m].
    pub fn b(&self) -> T {
        self.b
    }

    /// The two exponentials e^(−a·|v_s|), e^(−b·|v_s|), shared by value,
    /// slope and gradient.
    #[inline]
    fn exponentials(&self, magnitude: T) -> (T, T) {
        ((-self.a * magnitude).exp(), (-self.b * magnitude).exp())
    }

    /// Equation (4) for v_s ≥ 0 from its two exponentials: the one place μ
    /// is written.
    #[inline]
    fn value_from(&self, ea: T, eb: T) -> T {
        self.c1 * ea - self.c2 * eb
    }

    /// ∂μ/∂β for v_s = `magnitude` ≥ 0 from its two exponentials: the one
    /// place the gradient is written.
    #[inline]
    fn gradient_from(&self, magnitude: T, ea: T, eb: T) -> [T; 4] {
        [ea, -eb, -self.c1 * magnitude * ea, self.c2 * magnitude * eb]
    }

    /// μ(v_s) [–] and its gradient ∂μ/∂β (see
    /// [`parameter_gradient`](Self::parameter_gradient)) at slip velocity
    /// `slip_velocity` [m/s], from one pair of exponentials: what the
    /// extended RLS needs per sample (its prior error and its regressor).
    /// Bit for bit the values of [`AdhesionCurve::mu`] and
    /// [`parameter_gradient`](Self::parameter_gradient).
    ///
    /// ```
    /// use antislip_adhesion::{AdhesionCurve, Preset};
    ///
    /// let dry = Preset::Dry.curve::<f64>();
    /// let (mu, gradient) = dry.value_and_gradient(-0.8);
    /// assert_eq!(mu, dry.mu(-0.8));
    /// assert_eq!(gradient, dry.parameter_gradient(-0.8));
    /// ```
    #[inline]
    pub fn value_and_gradient(&self, slip_velocity: T) -> (T, [T; 4]) {
        let v = slip_velocity.abs();
        let (ea, eb) = self.exponentials(v);
        let mu = self.value_from(ea, eb);
        let g = self.gradient_from(v, ea, eb);
        if slip_velocity < T::ZERO {
            (-mu, g.map(|x| -x))
        } else {
            (mu, g)
        }
    }

    /// The gradient ∂μ/∂β at slip velocity `slip_velocity` [m/s], for
    /// v_s ≥ 0 (model §5.1, the regressor of the extended RLS):
    ///
    /// φ = [e^(−a·v), −e^(−b·v), −c1·v·e^(−a·v), c2·v·e^(−b·v)]
    ///
    /// in units [1, 1, m/s, m/s]. For v_s < 0 it is the gradient of the odd
    /// extension, −φ(−v_s).
    pub fn parameter_gradient(&self, slip_velocity: T) -> [T; 4] {
        self.value_and_gradient(slip_velocity).1
    }
}

impl<T: Real> AdhesionCurve<T> for DoubleExponential<T> {
    /// μ(v_s) = c1·e^(−a·v_s) − c2·e^(−b·v_s), equation (4), odd in v_s.
    #[inline]
    fn mu(&self, slip_velocity: T) -> T {
        let v = slip_velocity.abs();
        let (ea, eb) = self.exponentials(v);
        let mu = self.value_from(ea, eb);
        if slip_velocity < T::ZERO { -mu } else { mu }
    }

    /// dμ/dv_s = −a·c1·e^(−a·v_s) + b·c2·e^(−b·v_s) [s/m]; even in v_s, as the
    /// derivative of an odd function.
    #[inline]
    fn slope(&self, slip_velocity: T) -> T {
        if slip_velocity.is_nan() {
            return T::NAN;
        }
        let v = slip_velocity.abs();
        if !v.is_finite() {
            return T::ZERO;
        }
        let (ea, eb) = self.exponentials(v);
        self.b * self.c2 * eb - self.a * self.c1 * ea
    }

    /// The closed-form peak (model §3.1): v_s* = ln(c2·b / (c1·a)) / (b − a).
    #[inline]
    fn peak(&self) -> Peak<T> {
        let slip_velocity = (self.c2 * self.b / (self.c1 * self.a)).ln() / (self.b - self.a);
        Peak {
            slip_velocity,
            mu: self.mu(slip_velocity),
        }
    }
}

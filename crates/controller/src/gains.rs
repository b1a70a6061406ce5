//! Gain checks (condition (48), discrete-time chattering) and a tuning
//! helper for the super-twisting gains. Warnings, never refusals: the
//! paper's own gains fail (48) and must still run.

use core::fmt;

use num_traits::Float;

use crate::error::{ConfigError, positive, wide};
use crate::num::lit;
use crate::{ControllerConfig, ControllerKind, Discretisation, SmcGains, SuperTwistingGains};

/// The lower bound on k2 of condition (48),
/// (k1³ + Δ²(4k1 − 8)) / (k1(4k1 − 8)), or `None` when k1 ≤ 2 (the first
/// half of (48) fails and the bound is not defined).
///
/// Δ [m/s³] bounds the disturbance's rate of change |(ḟ + Ẇ)/m| (47).
/// With the paper's k1 = 2000 the bound is k1²/(4k1 − 8) + Δ²/k1 ≈ 500.5 + Δ²/2000,
/// so the paper's k2 = 1.5 violates it for every Δ.
///
/// ```
/// use antislip_controller::condition_48_bound;
///
/// let bound = condition_48_bound(2000.0_f64, 0.0).unwrap();
/// assert!((bound - 500.5).abs() < 0.01);
/// assert!(condition_48_bound(2.0_f64, 1.0).is_none());
/// ```
pub fn condition_48_bound<T: Float>(k1: T, disturbance_rate_bound: T) -> Option<T> {
    let two: T = lit(2.0);
    if k1.is_nan() || k1 <= two {
        return None;
    }
    let a = lit::<T>(4.0) * k1 - lit(8.0);
    let d2 = disturbance_rate_bound * disturbance_rate_bound;
    Some((k1 * k1 * k1 + d2 * a) / (k1 * a))
}

/// `a > b`, false when either is NaN.
fn exceeds<T: PartialOrd>(a: T, b: T) -> bool {
    a.partial_cmp(&b) == Some(core::cmp::Ordering::Greater)
}

/// The chattering band of explicit SMC [m/s]: |s| ≤ h·γ2 once the
/// surface is reached ((29)–(31): each period jumps by about h·γ2 across it).
pub fn explicit_smc_chattering<T: Float>(period: T, gains: &SmcGains<T>) -> T {
    period * gains.gamma2
}

/// The oscillation amplitude of explicit super-twisting [m/s]:
/// (h·k1/2)². Near the surface the |s|^½ term dominates and forward Euler
/// settles on the 2-cycle s → −s with √|s| = h·k1/2 (s − h·k1·√s = −s).
/// 1 m/s at the paper's k1 = 2000, h = 1 ms: the slip's own size.
pub fn explicit_super_twisting_chattering<T: Float>(period: T, gains: &SuperTwistingGains<T>) -> T {
    let x = period * gains.k1 / lit(2.0);
    x * x
}

/// A gain setting that will run but is outside what the theory covers,
/// or that will chatter. Values are widened to `f64` for printing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GainWarning {
    /// k1 ≤ 2: the first half of condition (48) fails.
    K1NotAboveTwo {
        /// k1 [m^½/s].
        k1: f64,
    },
    /// k2 does not exceed the bound of condition (48).
    K2BelowCondition48 {
        /// k2 [m/s³].
        k2: f64,
        /// k1 [m^½/s].
        k1: f64,
        /// The bound k2 must exceed [m/s³].
        bound: f64,
        /// Δ [m/s³] used.
        disturbance_rate_bound: f64,
    },
    /// Explicit SMC chatters in the band |s| ≤ h·γ2.
    SmcChattering {
        /// h·γ2 [m/s].
        band: f64,
        /// h \[s\].
        period: f64,
        /// γ2 [m/s²].
        gamma2: f64,
    },
    /// Explicit SMC: h·γ1 ≥ 1, the linear term alone overshoots the surface
    /// every period (≥ 2 diverges).
    SmcLinearOvershoot {
        /// h·γ1 [–].
        period_gain: f64,
    },
    /// Explicit super-twisting oscillates with amplitude about (h·k1/2)².
    SuperTwistingChattering {
        /// (h·k1/2)² [m/s].
        amplitude: f64,
        /// h \[s\].
        period: f64,
        /// k1 [m^½/s].
        k1: f64,
    },
    /// The Δ given to the check is negative or not finite; (48) was not
    /// evaluated.
    InvalidDisturbanceBound {
        /// The value given.
        value: f64,
    },
}

impl GainWarning {
    /// Every warning's code, in the order of [`GainWarning::code`]'s match:
    /// what a scenario's `acknowledged_warnings` may list.
    pub const CODES: [&'static str; 5] = [
        "condition-48",
        "smc-chattering",
        "smc-linear-overshoot",
        "stsmc-chattering",
        "invalid-disturbance-bound",
    ];

    /// A short stable name of the warning's kind, for a configuration to
    /// acknowledge it (the paper's own gains fail condition (48), and a
    /// study of them runs them knowingly). Both halves of (48) are
    /// `condition-48`.
    ///
    /// ```
    /// use antislip_controller::GainWarning;
    ///
    /// let w = GainWarning::K1NotAboveTwo { k1: 1.0 };
    /// assert_eq!(w.code(), "condition-48");
    /// assert!(GainWarning::CODES.contains(&w.code()));
    /// ```
    pub fn code(&self) -> &'static str {
        match self {
            Self::K1NotAboveTwo { .. } | Self::K2BelowCondition48 { .. } => Self::CODES[0],
            Self::SmcChattering { .. } => Self::CODES[1],
            Self::SmcLinearOvershoot { .. } => Self::CODES[2],
            Self::SuperTwistingChattering { .. } => Self::CODES[3],
            Self::InvalidDisturbanceBound { .. } => Self::CODES[4],
        }
    }
}

/// A number printed with four significant digits (fixed notation from
/// 10⁻⁴ to 10⁶, scientific outside; as `{}` prints it when it is 0 or not
/// finite): a warning reads 0.01189, not 0.011892738461538462.
///
/// ```
/// use antislip_controller::Significant;
///
/// assert_eq!(Significant(0.011892738461538462).to_string(), "0.01189");
/// assert_eq!(Significant(500.50049).to_string(), "500.5");
/// assert_eq!(Significant(2000.0).to_string(), "2000");
/// assert_eq!(Significant(1.5).to_string(), "1.5");
/// assert_eq!(Significant(-3.0e-7).to_string(), "-3.000e-7");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Significant(pub f64);

impl fmt::Display for Significant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x == 0.0 || !x.is_finite() {
            return write!(f, "{x}");
        }
        let exponent = libm::floor(libm::log10(libm::fabs(x)));
        if !(-4.0..6.0).contains(&exponent) {
            return write!(f, "{x:.3e}");
        }
        // Rounded to 4 significant digits, then printed with the digits it
        // needs (no trailing zeros after the point).
        let decimals = (3.0 - exponent).max(0.0) as usize;
        let scale = libm::pow(10.0, decimals as f64);
        let rounded = libm::round(x * scale) / scale;
        let mut buffer = FixedText::<32>::default();
        // 32 bytes hold any number of 4 significant digits from 1e-4 to 1e6.
        let _ = fmt::write(&mut buffer, format_args!("{rounded:.decimals$}"));
        let text = buffer.as_str();
        let text = if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.')
        } else {
            text
        };
        f.write_str(text)
    }
}

/// A fixed-capacity text buffer (no allocation), for [`Significant`].
struct FixedText<const N: usize> {
    bytes: [u8; N],
    len: usize,
}

impl<const N: usize> Default for FixedText<N> {
    fn default() -> Self {
        Self {
            bytes: [0; N],
            len: 0,
        }
    }
}

impl<const N: usize> FixedText<N> {
    fn as_str(&self) -> &str {
        core::str::from_utf8(&self.bytes[..self.len]).unwrap_or("")
    }
}

impl<const N: usize> fmt::Write for FixedText<N> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let end = self.len + s.len();
        let slot = self.bytes.get_mut(self.len..end).ok_or(fmt::Error)?;
        slot.copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

impl fmt::Display for GainWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = Significant;
        match *self {
            Self::K1NotAboveTwo { k1 } => write!(
                f,
                "super-twisting gain k1 = {} violates condition (48): it must exceed 2",
                s(k1)
            ),
            Self::K2BelowCondition48 {
                k2,
                k1,
                bound,
                disturbance_rate_bound,
            } => write!(
                f,
                "super-twisting gain k2 = {} violates condition (48): with k1 = {} and \
                 Δ = {} m/s³ it must exceed {} (the Lyapunov proof does not cover these gains)",
                s(k2),
                s(k1),
                s(disturbance_rate_bound),
                s(bound)
            ),
            Self::SmcChattering {
                band,
                period,
                gamma2,
            } => write!(
                f,
                "explicit SMC chatters with |s| up to h·γ2 = {} m/s (h = {} s, γ2 = {}); the \
                 implicit discretisation does not",
                s(band),
                s(period),
                s(gamma2)
            ),
            Self::SmcLinearOvershoot { period_gain } => write!(
                f,
                "explicit SMC: h·γ1 = {} ≥ 1, the linear term overshoots the surface every \
                 period (diverges at ≥ 2); shorten h or lower γ1",
                s(period_gain)
            ),
            Self::SuperTwistingChattering {
                amplitude,
                period,
                k1,
            } => write!(
                f,
                "explicit super-twisting oscillates with |s| ≈ (h·k1/2)² = {} m/s (h = {} s, \
                 k1 = {}); the implicit discretisation does not",
                s(amplitude),
                s(period),
                s(k1)
            ),
            Self::InvalidDisturbanceBound { value } => write!(
                f,
                "disturbance-rate bound Δ = {} must be finite and >= 0; condition (48) not \
                 checked",
                s(value)
            ),
        }
    }
}

/// The warnings of [`check_gains`]: at most [`GainWarnings::CAPACITY`], no
/// allocation. Iterate it (by value or by reference).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GainWarnings {
    items: [Option<GainWarning>; GainWarnings::CAPACITY],
    len: usize,
}

impl GainWarnings {
    /// The most warnings one check can give.
    pub const CAPACITY: usize = 4;

    fn push(&mut self, warning: GainWarning) {
        if let Some(slot) = self.items.get_mut(self.len) {
            *slot = Some(warning);
            self.len += 1;
        }
    }

    /// Number of warnings.
    pub fn len(&self) -> usize {
        self.len
    }

    /// No warning.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The warnings, in the order found.
    pub fn iter(&self) -> impl Iterator<Item = &GainWarning> {
        self.items.iter().flatten()
    }
}

impl IntoIterator for GainWarnings {
    type Item = GainWarning;
    type IntoIter = core::iter::Flatten<core::array::IntoIter<Option<GainWarning>, 4>>;
    fn into_iter(self) -> Self::IntoIter {
        self.items.into_iter().flatten()
    }
}

impl<'a> IntoIterator for &'a GainWarnings {
    type Item = &'a GainWarning;
    type IntoIter = core::iter::Flatten<core::slice::Iter<'a, Option<GainWarning>>>;
    fn into_iter(self) -> Self::IntoIter {
        self.items.iter().flatten()
    }
}

/// Checks the gains of the configured law against what the theory and the
/// discretisation need, for a disturbance-rate bound Δ [m/s³] (47):
///
/// - super-twisting: condition (48) (k1 > 2 and k2 above
///   [`condition_48_bound`]); explicit: the (h·k1/2)² oscillation;
/// - SMC, explicit: the h·γ2 chattering band, and h·γ1 ≥ 1;
/// - none and rule-based: nothing to check.
///
/// ```
/// use antislip_controller::{check_gains, ControllerConfig, GainWarning};
///
/// let config = ControllerConfig::<f64>::default(); // paper gains, k1 = 2000, k2 = 1.5
/// let warnings = check_gains(&config, 0.0);
/// let (bound, k2) = warnings
///     .iter()
///     .find_map(|w| match *w {
///         GainWarning::K2BelowCondition48 { bound, k2, .. } => Some((bound, k2)),
///         _ => None,
///     })
///     .unwrap();
/// assert!((bound - 500.5).abs() < 0.1 && k2 == 1.5);
/// for w in &warnings {
///     println!("warning: {w}");
/// }
/// ```
pub fn check_gains<T: Float>(
    config: &ControllerConfig<T>,
    disturbance_rate_bound: T,
) -> GainWarnings {
    let mut out = GainWarnings::default();
    let h = config.period;
    let explicit = config.discretisation == Discretisation::Explicit;
    match config.kind {
        ControllerKind::None | ControllerKind::RuleBased | ControllerKind::DisturbanceObserver => {}
        ControllerKind::Smc => {
            let g = &config.smc;
            if explicit {
                if g.gamma2 > T::zero() {
                    out.push(GainWarning::SmcChattering {
                        band: wide(explicit_smc_chattering(h, g)),
                        period: wide(h),
                        gamma2: wide(g.gamma2),
                    });
                }
                let period_gain = h * g.gamma1;
                if period_gain >= T::one() {
                    out.push(GainWarning::SmcLinearOvershoot {
                        period_gain: wide(period_gain),
                    });
                }
            }
        }
        // The extremum seekers track their reference with the
        // super-twisting law: its gains are checked the same way.
        ControllerKind::SuperTwisting
        | ControllerKind::PerturbationEs
        | ControllerKind::SlidingModeEs => {
            let g = &config.stsmc;
            let delta = disturbance_rate_bound;
            if !(delta.is_finite() && delta >= T::zero()) {
                out.push(GainWarning::InvalidDisturbanceBound { value: wide(delta) });
            } else {
                match condition_48_bound(g.k1, delta) {
                    None => out.push(GainWarning::K1NotAboveTwo { k1: wide(g.k1) }),
                    Some(bound) if !exceeds(g.k2, bound) => {
                        out.push(GainWarning::K2BelowCondition48 {
                            k2: wide(g.k2),
                            k1: wide(g.k1),
                            bound: wide(bound),
                            disturbance_rate_bound: wide(delta),
                        });
                    }
                    Some(_) => {}
                }
            }
            if explicit && g.k1 > T::zero() {
                out.push(GainWarning::SuperTwistingChattering {
                    amplitude: wide(explicit_super_twisting_chattering(h, g)),
                    period: wide(h),
                    k1: wide(g.k1),
                });
            }
        }
    }
    out
}

/// Super-twisting gains proposed by [`tune_super_twisting`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuperTwistingTuning<T> {
    /// Levant's standard choice for a disturbance-rate bound L:
    /// k1 = 1.5·√L, k2 = 1.1·L (A. Levant, "Robust exact differentiation
    /// via sliding mode technique", Automatica 34(3), 1998, as commonly
    /// quoted: α = 1.1C, λ = 1.5√C; not checked against the primary text
    /// here). Usually fails the paper's (48), which is more conservative.
    pub levant: SuperTwistingGains<T>,
    /// Whether [`Self::levant`] satisfies condition (48).
    pub levant_meets_condition_48: bool,
    /// Gains that satisfy (48) with a 10 % margin and the smallest k2 it
    /// allows: k1 minimises the bound of (48) (root of
    /// k1³(k1 − 4) = 4L²(k1 − 2)², ≈ 2L for large L, 4 for L = 0) and
    /// k2 = 1.1 × the bound (≈ 1.1·L for large L). The recommended choice.
    pub condition_48: SuperTwistingGains<T>,
    /// The (48) bound at `condition_48.k1` [m/s³].
    pub condition_48_bound: T,
    /// (h·k1/2)² [m/s] of the Levant gains at the given period: the
    /// oscillation amplitude if they are run explicitly.
    pub levant_explicit_chattering: T,
    /// (h·k1/2)² [m/s] of the (48) gains at the given period.
    pub condition_48_explicit_chattering: T,
}

/// Proposes super-twisting gains for a bound L [m/s³] on the rate of change
/// of the disturbance acting on ṡ (Δ of (47); in this plant dominated by
/// how fast the adhesion force, hence Φ, can change between estimates) and
/// the control period h \[s\], and checks them against (48).
///
/// The continuous-time choices do not depend on h; the period sets how much
/// each would chatter if run explicitly (reported). Run them implicitly and
/// there is no chattering at any h.
///
/// ```
/// use antislip_controller::{condition_48_bound, tune_super_twisting};
///
/// let t = tune_super_twisting(100.0_f64, 1e-3)?;
/// assert_eq!(t.levant.k1, 15.0);                 // 1.5·√100
/// assert!((t.levant.k2 - 110.0).abs() < 1e-9);   // 1.1·100
/// assert!(!t.levant_meets_condition_48);          // (48) wants k2 > 731 at k1 = 15
/// let bound = condition_48_bound(t.condition_48.k1, 100.0).unwrap();
/// assert!(t.condition_48.k2 > bound);
/// assert!(t.condition_48.k2 < 1.2 * 110.0);      // about 1.1·L
/// # Ok::<(), antislip_controller::ConfigError>(())
/// ```
///
/// # Errors
/// [`ConfigError`] if L is negative or not finite, or h is not positive.
pub fn tune_super_twisting<T: Float>(
    disturbance_rate_bound: T,
    period: T,
) -> Result<SuperTwistingTuning<T>, ConfigError> {
    let l = disturbance_rate_bound;
    crate::error::non_negative("disturbance_rate_bound", l)?;
    positive("period", period)?;
    let levant = SuperTwistingGains {
        k1: lit::<T>(1.5) * l.sqrt(),
        k2: lit::<T>(1.1) * l,
    };
    let levant_meets_condition_48 =
        condition_48_bound(levant.k1, l).is_some_and(|b| exceeds(levant.k2, b));

    // k1 minimising (48)'s bound: the root of g(k) = k³(k − 4) − 4L²(k − 2)²
    // on [4, 2L + 4] (g(4) ≤ 0 < g(2L + 4)), by bisection: IEEE operations
    // only, same bits everywhere.
    let four: T = lit(4.0);
    let g = |k: T| k * k * k * (k - four) - four * l * l * (k - lit(2.0)) * (k - lit(2.0));
    let (mut lo, mut hi) = (four, lit::<T>(2.0) * l + four);
    for _ in 0..200 {
        let mid = (lo + hi) / lit(2.0);
        if !(mid > lo && mid < hi) {
            break;
        }
        if g(mid) > T::zero() {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let k1 = hi;
    let bound = condition_48_bound(k1, l).unwrap_or_else(T::nan);
    let condition_48 = SuperTwistingGains {
        k1,
        k2: lit::<T>(1.1) * bound,
    };
    Ok(SuperTwistingTuning {
        levant,
        levant_meets_condition_48,
        condition_48,
        condition_48_bound: bound,
        levant_explicit_chattering: explicit_super_twisting_chattering(period, &levant),
        condition_48_explicit_chattering: explicit_super_twisting_chattering(period, &condition_48),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_gains_violate_condition_48_with_bound_about_500() {
        let config = ControllerConfig::<f64>::default();
        for delta in [0.0, 1.0, 50.0] {
            let w = check_gains(&config, delta);
            let found = w.iter().find_map(|w| match *w {
                GainWarning::K2BelowCondition48 { bound, .. } => Some(bound),
                _ => None,
            });
            let bound = found.expect("(48) must be reported violated");
            let expected = 2000.0 * 2000.0 / (4.0 * 2000.0 - 8.0) + delta * delta / 2000.0;
            assert!((bound - expected).abs() < 1e-9, "{bound} vs {expected}");
            assert!((bound - 500.0).abs() < 2.0);
        }
        // the same holds in f32
        let w = check_gains(&ControllerConfig::<f32>::default(), 0.0);
        assert_eq!(w.len(), 1);
        let text = format!("{}", w.iter().next().unwrap());
        assert!(text.contains("(48)") && text.contains("500.5"), "{text}");
    }

    #[test]
    fn k1_not_above_two_is_reported() {
        let mut config = ControllerConfig::<f64>::default();
        config.stsmc.k1 = 2.0;
        let w = check_gains(&config, 1.0);
        assert!(matches!(
            w.iter().next(),
            Some(GainWarning::K1NotAboveTwo { .. })
        ));
    }

    #[test]
    fn gains_satisfying_48_give_no_warning_when_implicit() {
        let mut config = ControllerConfig::<f64>::default();
        config.stsmc.k2 = 501.0;
        assert!(check_gains(&config, 0.0).is_empty());
        assert!(!check_gains(&config, f64::NAN).is_empty());
    }

    #[test]
    fn explicit_chattering_estimates_are_reported() {
        let config = ControllerConfig::<f64>::with_kind(
            ControllerKind::SuperTwisting,
            Discretisation::Explicit,
        );
        let w = check_gains(&config, 0.0);
        let amp = w
            .iter()
            .find_map(|w| match *w {
                GainWarning::SuperTwistingChattering { amplitude, .. } => Some(amplitude),
                _ => None,
            })
            .unwrap();
        assert!((amp - 1.0).abs() < 1e-12);
        let config =
            ControllerConfig::<f64>::with_kind(ControllerKind::Smc, Discretisation::Explicit);
        let w = check_gains(&config, 0.0);
        assert_eq!(w.len(), 1);
        assert!(matches!(
            w.into_iter().next(),
            Some(GainWarning::SmcChattering { band, .. }) if (band - 0.012).abs() < 1e-15
        ));
        let mut config = config;
        config.smc.gamma1 = 1500.0;
        assert_eq!(check_gains(&config, 0.0).len(), 2);
        let config =
            ControllerConfig::<f64>::with_kind(ControllerKind::Smc, Discretisation::Implicit);
        assert!(check_gains(&config, 0.0).is_empty());
    }

    #[test]
    fn tuning_meets_condition_48_and_minimises_its_bound() {
        for l in [0.0, 0.5, 10.0, 190.0, 1e4] {
            let t = tune_super_twisting(l, 1e-3).unwrap();
            let b = condition_48_bound(t.condition_48.k1, l).unwrap();
            assert!(t.condition_48.k2 > b);
            // a minimum: neighbours give a larger bound
            for k in [t.condition_48.k1 * 0.98, t.condition_48.k1 * 1.02] {
                if k > 2.0 {
                    assert!(
                        condition_48_bound(k, l).unwrap() >= b * (1.0 - 1e-12),
                        "L={l} k={k}"
                    );
                }
            }
            let config = ControllerConfig::<f64> {
                stsmc: t.condition_48,
                ..Default::default()
            };
            assert!(check_gains(&config, l).is_empty(), "L={l}");
        }
        let t = tune_super_twisting(0.0_f64, 1e-3).unwrap();
        assert_eq!(t.condition_48.k1, 4.0);
        assert!((t.condition_48_bound - 2.0).abs() < 1e-12);
        assert!(tune_super_twisting(-1.0_f64, 1e-3).is_err());
        assert!(tune_super_twisting(1.0_f64, 0.0).is_err());
        let t32 = tune_super_twisting(100.0_f32, 1e-3).unwrap();
        assert!(t32.condition_48.k2 > condition_48_bound(t32.condition_48.k1, 100.0).unwrap());
    }
}

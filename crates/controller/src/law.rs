//! The discrete sliding laws as pure functions of the sliding variable:
//! what ṡ (= u) each asks for over the next period (model §6).
//!
//! Only `+ − × ÷`, `sqrt` and `abs` are used (all IEEE-exact), so host and
//! MCU give the same bits.

use num_traits::Float;

use crate::{SmcGains, SuperTwistingGains};

/// The single-valued sign: 1, −1, or 0 for ±0 and NaN.
#[inline]
pub fn sign<T: Float>(x: T) -> T {
    if x > T::zero() {
        T::one()
    } else if x < T::zero() {
        -T::one()
    } else {
        T::zero()
    }
}

/// Explicit (forward Euler) SMC, the reaching law (23) at the current s:
/// u = −γ1·s − γ2·sign(s) [m/s²].
#[inline]
pub fn smc_explicit<T: Float>(s: T, gains: &SmcGains<T>) -> T {
    -gains.gamma1 * s - gains.gamma2 * sign(s)
}

/// Implicit (backward Euler, set-valued sign) SMC: the u [m/s²] such that
/// s_{k+1} = s_k + h·u solves s_{k+1} = s_k + h·(−γ1·s_{k+1} − γ2·Sign(s_{k+1})):
///
/// - |s_k| ≤ h·γ2: s_{k+1} = 0;
/// - otherwise s_{k+1} = (s_k − h·γ2·sign(s_k)) / (1 + h·γ1);
///
/// and u = (s_{k+1} − s_k)/h.
#[inline]
pub fn smc_implicit<T: Float>(s: T, period: T, gains: &SmcGains<T>) -> T {
    let h = period;
    let next = if s.abs() <= h * gains.gamma2 {
        T::zero()
    } else {
        (s - h * gains.gamma2 * sign(s)) / (T::one() + h * gains.gamma1)
    };
    (next - s) / h
}

/// One super-twisting period: the ṡ to ask for and the integral term to
/// carry to the next period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuperTwistingStep<T> {
    /// u [m/s²]: the desired ṡ over this period.
    pub rate: T,
    /// u_sw [m/s²] for the next period.
    pub switching_term: T,
}

/// Explicit (forward Euler) super-twisting (32)(33):
/// u = −k1·|s_k|^½·sign(s_k) + u_sw,k, u_sw,k+1 = u_sw,k − h·k2·sign(s_k).
#[inline]
pub fn super_twisting_explicit<T: Float>(
    s: T,
    switching_term: T,
    period: T,
    gains: &SuperTwistingGains<T>,
) -> SuperTwistingStep<T> {
    let sigma = sign(s);
    SuperTwistingStep {
        rate: -gains.k1 * s.abs().sqrt() * sigma + switching_term,
        switching_term: switching_term - period * gains.k2 * sigma,
    }
}

/// Implicit (backward Euler, set-valued sign) super-twisting, model §6. With
/// q = s_k + h·u_sw,k:
///
/// - |q| ≤ h²·k2: s_{k+1} = 0 and u_sw,k+1 = −s_k/h;
/// - otherwise σ = sign(q),
///   √|s_{k+1}| = (−h·k1 + √(h²·k1² + 4(|q| − h²·k2)))/2,
///   s_{k+1} = σ·|s_{k+1}|, u_sw,k+1 = u_sw,k − h·k2·σ;
///
/// and u = (s_{k+1} − s_k)/h. This solves
/// s_{k+1} = s_k + h·(−k1·|s_{k+1}|^½·Sign(s_{k+1}) + u_sw,k+1),
/// u_sw,k+1 ∈ u_sw,k − h·k2·Sign(s_{k+1}) exactly.
#[inline]
pub fn super_twisting_implicit<T: Float>(
    s: T,
    switching_term: T,
    period: T,
    gains: &SuperTwistingGains<T>,
) -> SuperTwistingStep<T> {
    let h = period;
    let q = s + h * switching_term;
    let h2k2 = h * h * gains.k2;
    if q.abs() <= h2k2 {
        return SuperTwistingStep {
            rate: -s / h,
            switching_term: -s / h,
        };
    }
    let sigma = sign(q);
    let hk1 = h * gains.k1;
    let two = T::one() + T::one();
    let four = two + two;
    let root = (-hk1 + (hk1 * hk1 + four * (q.abs() - h2k2)).sqrt()) / two;
    let next = sigma * root * root;
    SuperTwistingStep {
        rate: (next - s) / h,
        switching_term: switching_term - h * gains.k2 * sigma,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 1e-3;

    fn smc() -> SmcGains<f64> {
        SmcGains::default()
    }
    fn st() -> SuperTwistingGains<f64> {
        SuperTwistingGains::default()
    }

    #[test]
    fn explicit_smc_is_the_reaching_law() {
        assert_eq!(smc_explicit(0.5, &smc()), -36.0 * 0.5 - 12.0);
        assert_eq!(smc_explicit(-0.5, &smc()), 36.0 * 0.5 + 12.0);
        assert_eq!(smc_explicit(0.0, &smc()), 0.0);
    }

    #[test]
    fn implicit_smc_lands_on_zero_inside_the_band() {
        let band = H * 12.0;
        let u = smc_implicit(0.9 * band, H, &smc());
        assert_eq!(0.9 * band + H * u, 0.0);
        // outside the band it solves the backward Euler equation
        let s = 0.5;
        let u = smc_implicit(s, H, &smc());
        let next = s + H * u;
        let residual = next - (s + H * (-36.0 * next - 12.0 * sign(next)));
        assert!(residual.abs() < 1e-15, "{residual}");
    }

    #[test]
    fn implicit_super_twisting_solves_its_backward_euler_equation() {
        for &(s, w) in &[(0.5, 0.0), (-0.3, 2.0), (1e-3, -1.0), (2.0, 100.0)] {
            let step = super_twisting_implicit(s, w, H, &st());
            let next = s + H * step.rate;
            let rhs = s + H * (-2000.0 * next.abs().sqrt() * sign(next) + step.switching_term);
            assert!((next - rhs).abs() < 1e-12, "s={s} w={w}: {next} vs {rhs}");
            assert_eq!(step.switching_term, w - H * 1.5 * sign(next));
        }
        // the zero branch: lands on s = 0 with u_sw = −s/h
        let s = 1e-7;
        let w = -1e-4;
        let step = super_twisting_implicit(s, w, H, &st());
        assert_eq!(step.switching_term, -s / H);
        assert_eq!(s + H * step.rate, 0.0);
    }

    #[test]
    fn explicit_super_twisting_is_forward_euler() {
        let step = super_twisting_explicit(0.25, 1.0, H, &st());
        assert_eq!(step.rate, -2000.0 * 0.5 + 1.0);
        assert_eq!(step.switching_term, 1.0 - H * 1.5);
    }
}

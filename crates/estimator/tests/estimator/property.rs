//! Property test: a million RLS updates with NaN, infinities and wild
//! outliers keep P symmetric positive definite and β finite and physical,
//! in f64 and (300 000 more) in f32.
// Index loops read as the matrix formulas they check.
#![allow(clippy::needless_range_loop)]

use crate::common;

use antislip_estimator::{
    AdhesionCurve, Float, InitialEstimate, Preset, Projection, Rls, RlsConfig, RlsVariant, Sample,
};
use common::{Gauss, positive_definite};
use proptest::prelude::*;

/// Updates per case; 200 cases make 1 000 000 updates (and 60 more in f32).
const UPDATES: usize = 5000;

/// One sample of a hostile stream: plausible samples of `truth` with noise,
/// NaN and infinities, wild and in-range outliers, and stretches of a
/// constant slip (no excitation).
fn hostile_sample(g: &mut Gauss, truth: &impl AdhesionCurve<f64>, hold: &mut f64) -> Sample<f64> {
    let kind = g.next_u64() % 10;
    match kind {
        0..=5 => {
            let v = g.uniform(-1.0, 12.0);
            Sample::new(v, truth.mu(v) + 0.01 * g.sample())
        }
        6 => {
            let bad =
                [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1.0][(g.next_u64() % 4) as usize];
            if g.next_u64().is_multiple_of(2) {
                Sample::new(bad, 0.1)
            } else {
                Sample::new(1.0, if bad == 1.0 { f64::NAN } else { bad })
            }
        }
        7 => Sample::new(g.uniform(-1e6, 1e6), g.uniform(-100.0, 100.0)),
        8 => Sample::new(g.uniform(0.0, 10.0), g.uniform(-0.1, 1.0)),
        _ => {
            if g.next_u64().is_multiple_of(50) {
                *hold = g.uniform(0.0, 10.0);
            }
            Sample::new(*hold, truth.mu(*hold))
        }
    }
}

fn check<T: Float>(rls: &Rls<T>, variant: RlsVariant, projection: &Projection<T>, k: usize) {
    let beta = rls.parameters();
    assert!(projection.contains(&beta), "update {k}: β = {beta:?}");
    let p = rls.covariance().map(|row| row.map(T::to_f64));
    let n = if variant == RlsVariant::Full { 4 } else { 2 };
    for i in 0..4 {
        for j in 0..4 {
            assert_eq!(p[i][j], p[j][i], "update {k}: P not symmetric");
            if i >= n || j >= n {
                assert_eq!(p[i][j], 0.0);
            }
        }
    }
    assert!(positive_definite(&p, n), "update {k}: P = {p:?}");
    assert!(rls.curve().peak().slip_velocity.is_finite());
}

/// One hostile stream of `UPDATES` samples through an RLS in precision `T`
/// (the samples are drawn in f64 and rounded).
#[allow(clippy::too_many_arguments)]
fn hostile_stream<T: Float>(
    seed: u64,
    variant: RlsVariant,
    truth: Preset,
    start: Preset,
    forgetting: f64,
    log_trace_bound: f64,
    one_sided: bool,
) -> Result<(), TestCaseError> {
    let mut config = RlsConfig::of_variant(variant);
    // The bank has no one-sided option (it never had a use for it).
    if let RlsConfig::Full(r) | RlsConfig::Linear(r) = &mut config {
        r.one_sided_error = one_sided;
    }
    let common = config.common_mut();
    common.forgetting = T::from_f64(forgetting);
    common.trace_bound = T::from_f64(libm::pow(10.0, log_trace_bound));
    common.initial = InitialEstimate::Preset(start);
    common.max_prior_error = if seed.is_multiple_of(3) {
        T::INFINITY
    } else {
        T::from_f64(0.5)
    };
    let projection = config.common().projection;
    let bound = config.common().trace_bound.to_f64() * (1.0 + 4.0 * T::EPSILON.to_f64());
    let mut rls = Rls::new(config).expect("valid config");
    let truth = truth.curve::<f64>();
    let mut g = Gauss::new(seed);
    let mut hold = 1.0;
    for k in 0..UPDATES {
        let s = hostile_sample(&mut g, &truth, &mut hold);
        let d = rls.update(Sample::new(T::from_f64(s.slip_velocity), T::from_f64(s.mu)));
        prop_assert!(d.prior_error.is_finite() && d.gain_norm.is_finite());
        prop_assert!(d.covariance_trace.is_finite() && d.covariance_trace > T::ZERO);
        prop_assert!(d.covariance_trace.to_f64() <= bound);
        check(&rls, variant, &projection, k);
    }
    prop_assert_eq!(rls.accepted() + rls.rejections().total(), UPDATES as u32);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn hostile_streams_keep_p_spd_and_beta_physical(
        seed in any::<u64>(),
        variant in prop_oneof![Just(RlsVariant::Full), Just(RlsVariant::Linear), Just(RlsVariant::Bank)],
        truth in prop::sample::select(Preset::ALL.to_vec()),
        start in prop::sample::select(Preset::ALL.to_vec()),
        forgetting in 0.5_f64..=1.0,
        log_trace_bound in 0.0_f64..6.0,
        one_sided in any::<bool>(),
    ) {
        hostile_stream::<f64>(seed, variant, truth, start, forgetting, log_trace_bound, one_sided)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 60, ..ProptestConfig::default() })]

    /// The same in f32, the bank (its own f32 arithmetic) and the others.
    #[test]
    fn hostile_streams_keep_p_spd_and_beta_physical_in_f32(
        seed in any::<u64>(),
        variant in prop_oneof![Just(RlsVariant::Full), Just(RlsVariant::Linear), Just(RlsVariant::Bank), Just(RlsVariant::Bank)],
        truth in prop::sample::select(Preset::ALL.to_vec()),
        start in prop::sample::select(Preset::ALL.to_vec()),
        forgetting in 0.5_f64..=1.0,
        log_trace_bound in 0.0_f64..3.0,
        one_sided in any::<bool>(),
    ) {
        hostile_stream::<f32>(seed, variant, truth, start, forgetting, log_trace_bound, one_sided)?;
    }
}

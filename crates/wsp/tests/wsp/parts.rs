//! The unit against its parts composed by hand, bit for bit: a closed-loop
//! run is recorded (inputs, the oracle's samples, the unit's outputs), then
//! the recorded inputs are replayed through `Measurement`,
//! `OnlineEstimator`, `ReferenceShaper` and `Controller` wired as the
//! simulator's run loop wired them before the unit existed. Every output,
//! every period, in f32 and in f64, must carry the same bits.

use crate::common;

use antislip_adhesion::{AdhesionCurve, DoubleExponential};
use antislip_controller::{Controller, ControllerInput, ControllerKind, ReferenceShaper};
use antislip_estimator::{
    Measurement, MeasurementInput, MeasurementSide, OnlineEstimator, SearcherConfig,
};
use antislip_wsp::{EstimationStep, Scalar, UnitConfig};
use common::{Period, closed_loop};

/// The hand-composed loop's outputs of one period.
#[derive(Debug, PartialEq)]
struct Parts<T> {
    torque: T,
    slip: T,
    reference: (T, T),
    adhesion_force: T,
    optimum: T,
    peak_mu: T,
    parameters: [T; 4],
    sample: Option<(T, T)>,
    estimate: Option<antislip_estimator::EstimatorOutput<T>>,
    diagnostics: antislip_controller::Diagnostics<T>,
}

/// Replays `log` through the parts, wired by hand.
fn replay<T: Scalar>(config: UnitConfig<T>, log: &[Period<T>]) -> Vec<Parts<T>> {
    let every = 16;
    assert_eq!(
        config.estimator.period / config.controller.period,
        common::lit(16.0)
    );
    let mut measurement = Measurement::new(config.estimator.measurement).expect("valid");
    let mut estimator = OnlineEstimator::new(config.estimator).expect("valid");
    let mut controller = Controller::new(config.controller).expect("valid");
    let mut curve: DoubleExponential<T> = estimator.rls().curve();
    let mut optimum = curve.peak().slip_velocity;
    let mut shaper = ReferenceShaper::new(config.reference, optimum).expect("valid");
    let weight = config.estimator.measurement.mass * config.estimator.measurement.gravity;
    let radius = config.controller.plant.radius;
    let ideal = config.estimator.measurement.side == MeasurementSide::Ideal;
    let mut command = T::zero();
    let mut out = Vec::new();
    for (k, period) in log.iter().enumerate() {
        let input = &period.input;
        let v = input.vehicle_speed_m_s;
        let w = input.wheel_speed_rad_s;
        let slip = v - radius * w;
        let mut fed = None;
        let mut estimate = None;
        if k % every == 0 {
            let sample = if ideal {
                measurement.ideal(period.sample.slip_velocity, period.sample.mu)
            } else {
                measurement.update(&MeasurementInput {
                    vehicle_speed: v,
                    wheel_speed: w,
                    brake_torque: command,
                    resistance_force: input.resistance_force_n,
                })
            };
            if let Some(sample) = sample {
                let o = estimator.update(sample);
                curve = estimator.rls().curve();
                optimum = o.optimal_slip;
                fed = Some((sample.slip_velocity, sample.mu));
                estimate = Some(o);
            }
        }
        let (reference, rate) = shaper.update(optimum);
        let adhesion_force = curve.mu(slip) * weight;
        let o = controller.update(&ControllerInput {
            slip_velocity: slip,
            reference,
            reference_rate: rate,
            adhesion_force,
            resistance_force: input.resistance_force_n,
            demand_torque: input.demand_torque_n_m,
            vehicle_speed: v,
            vehicle_speed_bound: None,
            wheel_speed: w,
        });
        command = o.torque;
        out.push(Parts {
            torque: o.torque,
            slip,
            reference: (reference, rate),
            adhesion_force,
            optimum,
            peak_mu: curve.peak().mu,
            parameters: curve.to_array(),
            sample: fed,
            estimate,
            diagnostics: o.diagnostics,
        });
    }
    out
}

/// The unit's outputs in the same shape.
fn unit_parts<T: Scalar>(log: &[Period<T>]) -> Vec<Parts<T>> {
    log.iter()
        .map(|p| {
            let o = &p.output;
            Parts {
                torque: o.torque_n_m,
                slip: o.slip_velocity_m_s,
                reference: (o.reference_m_s, o.reference_rate_m_s2),
                adhesion_force: o.adhesion_force_n,
                optimum: o.optimum_m_s,
                peak_mu: o.peak.mu,
                parameters: o.parameters,
                sample: o.estimation.sample().map(|s| (s.slip_velocity, s.mu)),
                estimate: o.estimation.output().copied(),
                diagnostics: o.controller,
            }
        })
        .collect()
}

/// Equal outputs, period by period: `==` on the (finite) floats is bit
/// equality up to the sign of zero, which the torque's bits check too.
fn assert_same<T: Scalar>(unit: &[Parts<T>], parts: &[Parts<T>], what: &str) {
    assert_eq!(unit.len(), parts.len());
    for (k, (u, p)) in unit.iter().zip(parts).enumerate() {
        assert_eq!(u, p, "{what}: period {k} differs");
        assert_eq!(
            common::wide(u.torque).to_bits(),
            common::wide(p.torque).to_bits(),
            "{what}: torque bits at period {k}"
        );
    }
}

fn check<T: Scalar>(config: UnitConfig<T>, what: &str) {
    let log = closed_loop(config, 2500);
    let unit = unit_parts(&log);
    let parts = replay(config, &log);
    assert_same(&unit, &parts, what);
    // The run exercised the estimator: samples, and an estimate that moved.
    let updates = log
        .iter()
        .filter(|p| matches!(p.output.estimation, EstimationStep::Updated { .. }))
        .count();
    assert!(updates > 100, "{what}: {updates} estimator updates");
    let first = log[0].output.parameters;
    let last = log[log.len() - 1].output.parameters;
    assert_ne!(first, last, "{what}: the estimate never moved");
}

fn configs<T: Scalar>() -> Vec<(UnitConfig<T>, &'static str)> {
    let base = UnitConfig::<T>::default();
    let with_side = |side| {
        let mut c = base;
        c.estimator.measurement.side = side;
        c
    };
    let mut closed_form = with_side(MeasurementSide::Ideal);
    closed_form.estimator.searcher = SearcherConfig::ClosedForm(Default::default());
    let mut rule_based = with_side(MeasurementSide::Wheel);
    rule_based.controller.kind = ControllerKind::RuleBased;
    vec![
        (with_side(MeasurementSide::Ideal), "ideal side"),
        (with_side(MeasurementSide::Wheel), "wheel side"),
        (with_side(MeasurementSide::Body), "body side"),
        (closed_form, "ideal side, closed form"),
        (rule_based, "wheel side, rule-based"),
    ]
}

#[test]
fn the_unit_is_its_parts_composed_f64() {
    for (config, what) in configs::<f64>() {
        check(config, what);
    }
}

#[test]
fn the_unit_is_its_parts_composed_f32() {
    for (config, what) in configs::<f32>() {
        check(config, what);
    }
}

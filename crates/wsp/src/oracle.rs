//! Knowledge only a simulation has, asked for by the unit at the moments it
//! needs it.

use antislip_estimator::Sample;

/// What a simulator knows and a brake controller does not: the plant's true
/// adhesion. The unit asks for it through
/// [`AntiSlipUnit::update_with`](crate::AntiSlipUnit::update_with); every
/// method defaults to `None` ("not known"), and then the unit uses what it
/// measured and estimated. [`NoOracle`] is the embedded case.
///
/// The unit calls each method at most once per control period, in this
/// order: `ideal_sample` (estimation periods only, and only when
/// `estimator.measurement.side` is [`Ideal`](antislip_estimator::MeasurementSide::Ideal)),
/// `true_optimum`, `true_mu`. An oracle that adds noise to its answers
/// draws it from a stream of its own (one per unit), so a car's units can
/// run at once with the same bits as one after the other.
pub trait Oracle<T> {
    /// The ideal measurement (model §4): the plant's true slip velocity
    /// \[m/s\] and adhesion coefficient \[–\], optionally with noise. `None`:
    /// no sample this period.
    fn ideal_sample(&mut self) -> Option<Sample<T>> {
        None
    }

    /// The plant's true optimal slip velocity \[m/s\], to drive the reference
    /// shaper instead of the estimate (isolates the controller from the
    /// estimator). `None`: the estimate.
    fn true_optimum(&mut self) -> Option<T> {
        None
    }

    /// The plant's true adhesion coefficient \[–\] at the measured slip
    /// velocity `slip_velocity` \[m/s\] and the vehicle speed the unit is
    /// given, `vehicle_speed` \[m/s\] (a speed-dependent rail), to feed
    /// forward instead of the estimated curve's. `None`: the estimated
    /// curve.
    fn true_mu(&mut self, slip_velocity: T, vehicle_speed: T) -> Option<T> {
        let _ = (slip_velocity, vehicle_speed);
        None
    }
}

/// No oracle: everything comes from the unit's own measurement and
/// estimate, as on a brake controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NoOracle;

impl<T> Oracle<T> for NoOracle {}

impl<T, O: Oracle<T> + ?Sized> Oracle<T> for &mut O {
    fn ideal_sample(&mut self) -> Option<Sample<T>> {
        (**self).ideal_sample()
    }
    fn true_optimum(&mut self) -> Option<T> {
        (**self).true_optimum()
    }
    fn true_mu(&mut self, slip_velocity: T, vehicle_speed: T) -> Option<T> {
        (**self).true_mu(slip_velocity, vehicle_speed)
    }
}

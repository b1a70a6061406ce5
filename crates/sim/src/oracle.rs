//! The simulator's [`Oracle`]: what only a simulation knows, given to the
//! anti-slip unit when the scenario asks for it (SPEC §4's ideal
//! measurement, `reference.source = "true-optimum"`,
//! `reference.adhesion_feedforward = "true-curve"`).

use antislip_estimator::Sample;
use antislip_wsp::Oracle;

use crate::sensors::Sensors;
use crate::vehicle::AxleContact;

/// The plant's truth for one control period.
///
/// The ideal sample is the delayed true (v_s, μ) the sensors see, with the
/// scenario's Gaussian noise. The noise is drawn before the unit runs
/// ([`IdealNoise::draw`], from the sensors' seeded stream, slip first, then
/// μ) for a unit that will ask for the sample
/// ([`AntiSlipUnit::asks_for_ideal_sample`](antislip_wsp::AntiSlipUnit::asks_for_ideal_sample)):
/// so the oracle only reads the sensors, and the units of a car can run at
/// once, each with its own oracle, drawing what one unit after the other
/// drew.
pub(crate) struct SimOracle<'a> {
    /// The sensors: their delayed truth.
    pub(crate) sensors: &'a Sensors,
    /// What the axle's wheels run on: the surface under it and the
    /// cleaning gain, the curve the plant uses.
    pub(crate) contact: &'a AxleContact,
    /// The axle (0 = the leading one).
    pub(crate) axle: usize,
    /// The axle's true wheel radius r_i \[m\] of the true slip v − r_i·ω_i.
    pub(crate) radius: f64,
    /// The ideal sample's noise, drawn for this period (`None`: the unit
    /// does not ask for a sample this period).
    pub(crate) noise: Option<IdealNoise>,
    /// The true optimum \[m/s\] when the scenario's reference is the true
    /// optimum.
    pub(crate) true_optimum: Option<f64>,
    /// The measured vehicle speed \[m/s\] at which the true curve is read,
    /// when the scenario feeds the true curve forward.
    pub(crate) true_curve_at: Option<f64>,
    /// What the oracle answered this period (for recorders).
    pub(crate) answers: OracleAnswers,
}

/// What the simulator's oracle answered in one control period: a replay of
/// these through an oracle gives the unit exactly the same inputs (the
/// firmware's input table is recorded from them).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct OracleAnswers {
    /// The ideal sample, when the unit asked for one (estimation periods
    /// with the ideal measurement side).
    pub ideal_sample: Option<Sample<f64>>,
    /// The true optimum \[m/s\], when the scenario's reference is it.
    pub true_optimum_m_s: Option<f64>,
    /// The true μ \[–\] at the measured slip, when the scenario feeds the
    /// true curve forward.
    pub true_mu: Option<f64>,
}

/// One ideal sample's Gaussian noise: slip \[m/s\] and μ \[–\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct IdealNoise {
    /// Added to the true slip velocity \[m/s\].
    slip_m_s: f64,
    /// Added to the true adhesion coefficient \[–\].
    mu: f64,
}

impl IdealNoise {
    /// Draws the noise of one sample from the sensors' stream, slip first,
    /// then μ, with the standard deviations `std` = (slip \[m/s\], μ \[–\]).
    pub(crate) fn draw(sensors: &mut Sensors, std: (f64, f64)) -> Self {
        let slip_m_s = sensors.gaussian(std.0);
        let mu = sensors.gaussian(std.1);
        Self { slip_m_s, mu }
    }
}

impl Oracle<f64> for SimOracle<'_> {
    fn ideal_sample(&mut self) -> Option<Sample<f64>> {
        // The unit asks exactly when `asks_for_ideal_sample` said it would
        // (its contract); were it ever otherwise, there would be no sample
        // (never one without its noise), and debug builds stop.
        debug_assert!(self.noise.is_some(), "ideal sample asked for unannounced");
        let noise = self.noise?;
        let truth = self.sensors.delayed_truth();
        let true_slip = truth.slip_velocity(self.axle, self.radius);
        let slip = true_slip + noise.slip_m_s;
        let mu = self.contact.mu(true_slip, truth.speed) + noise.mu;
        let sample = Sample::new(slip, mu);
        self.answers.ideal_sample = Some(sample);
        Some(sample)
    }

    fn true_optimum(&mut self) -> Option<f64> {
        self.answers.true_optimum_m_s = self.true_optimum;
        self.true_optimum
    }

    fn true_mu(&mut self, slip_velocity: f64) -> Option<f64> {
        let mu = self
            .true_curve_at
            .map(|speed| self.contact.mu(slip_velocity, speed));
        self.answers.true_mu = mu;
        mu
    }
}

//! The simulator's [`Oracle`]: what only a simulation knows, given to the
//! anti-slip unit when the scenario asks for it (model §4's ideal
//! measurement, `reference.source = "true-optimum"`,
//! `reference.adhesion_feedforward = "true-curve"`).

use antislip_estimator::Sample;
use antislip_wsp::Oracle;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use crate::sensors::{Sensors, gaussian};
use crate::vehicle::AxleContact;

/// The plant's truth for one control period.
///
/// The ideal sample is the delayed true (v_s, μ) the sensors see, with the
/// scenario's Gaussian noise drawn, when the unit asks, from the axle's own
/// seeded stream ([`IdealNoise`]: slip first, then μ): so the oracle reads
/// the sensors only, and a car's units can run at once, each with its own
/// oracle, with the same bits as one after the other — without the
/// simulator having to know which unit will ask.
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
    /// The axle's ideal-sample noise stream.
    pub(crate) noise: &'a mut IdealNoise,
    /// The true optimum \[m/s\] when the scenario's reference is the true
    /// optimum.
    pub(crate) true_optimum: Option<f64>,
    /// Whether the scenario feeds the true curve forward (read at the
    /// vehicle speed the unit is given).
    pub(crate) true_curve: bool,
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

/// One axle's ideal-sample noise: its own Gaussian stream, seeded from the
/// scenario's seed and the axle, with the standard deviations (slip
/// \[m/s\], μ \[–\]) of `sensors.ideal_slip_noise_m_s` and
/// `sensors.ideal_mu_noise` (a zero deviation draws nothing).
#[derive(Debug, Clone)]
pub(crate) struct IdealNoise {
    rng: Pcg64Mcg,
    std: (f64, f64),
}

impl IdealNoise {
    /// Axle `axle`'s stream for the scenario seed `seed`, deviations `std`.
    pub(crate) fn new(seed: u64, axle: usize, std: (f64, f64)) -> Self {
        // A stream of its own, apart from the sensors' (seeded with `seed`)
        // and from the other axles' and seeds' (the golden-ratio multiple
        // spreads the axle over all 64 bits before PCG's seeding mixes it).
        let stream = (axle as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        Self {
            rng: Pcg64Mcg::seed_from_u64(seed ^ stream),
            std,
        }
    }

    /// The noise of one sample: (slip \[m/s\], μ \[–\]), slip drawn first.
    fn draw(&mut self) -> (f64, f64) {
        let slip = gaussian(&mut self.rng, self.std.0);
        let mu = gaussian(&mut self.rng, self.std.1);
        (slip, mu)
    }
}

impl Oracle<f64> for SimOracle<'_> {
    fn ideal_sample(&mut self) -> Option<Sample<f64>> {
        let (slip_noise, mu_noise) = self.noise.draw();
        let truth = self.sensors.delayed_truth();
        let true_slip = truth.slip_velocity(self.axle, self.radius);
        let slip = true_slip + slip_noise;
        let mu = self.contact.mu(true_slip, truth.speed) + mu_noise;
        let sample = Sample::new(slip, mu);
        self.answers.ideal_sample = Some(sample);
        Some(sample)
    }

    fn true_optimum(&mut self) -> Option<f64> {
        self.answers.true_optimum_m_s = self.true_optimum;
        self.true_optimum
    }

    fn true_mu(&mut self, slip_velocity: f64, vehicle_speed: f64) -> Option<f64> {
        let mu = self
            .true_curve
            .then(|| self.contact.mu(slip_velocity, vehicle_speed));
        self.answers.true_mu = mu;
        mu
    }
}

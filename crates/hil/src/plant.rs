//! The simulator's plant (`antislip_sim::CarPlant`) on the bench: the
//! bench's commands become the plant's outside replies, the held estimates
//! filled in, the safe state the car's demand without WSP.

use antislip_car::{CarInput, MAX_AXLES};
use antislip_sim::{
    AxleReport, CarPlant, EstimateReport, OutsideReply, PlantError, Recorder, Reply, RunResult,
    Scenario,
};

use crate::bench::{BenchConfig, BenchPlant, BenchStats, run_bench};
use crate::frame::{AxleEstimate, Command};
use crate::transport::Transport;

/// Why a bench run of a scenario failed.
#[derive(Debug)]
pub enum BenchError {
    /// The scenario's brake control needs the plant's truth, or the plant
    /// refused a command.
    Plant(PlantError),
    /// The link.
    Io(std::io::Error),
}

impl std::fmt::Display for BenchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BenchError::Plant(e) => write!(f, "{e}"),
            BenchError::Io(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for BenchError {}

/// Runs `scenario`'s car on the bench through `link`, its log to
/// `recorder`: the plant's result (metrics, absent metrics, warnings) and
/// the bench's counts.
///
/// # Errors
/// [`BenchError::Plant`] for a scenario whose brake control needs the
/// plant's truth (before anything is sent) or a command the plant refuses;
/// [`BenchError::Io`] for the link.
pub fn bench_scenario<R: Recorder>(
    scenario: &Scenario,
    link: &mut impl Transport,
    config: &BenchConfig,
    recorder: &mut R,
) -> Result<(RunResult, BenchStats), BenchError> {
    let plant = CarPlant::outside(scenario).map_err(BenchError::Plant)?;
    let mut sim = SimPlant {
        plant,
        scenario,
        recorder,
        estimates: [None; MAX_AXLES],
        input: None,
        error: None,
    };
    let stats = run_bench(&mut sim, link, config).map_err(BenchError::Io)?;
    if let Some(e) = sim.error.take() {
        return Err(BenchError::Plant(e));
    }
    Ok((sim.plant.finish(), stats))
}

/// The simulator's plant as the bench drives it.
struct SimPlant<'s, 'r, R: Recorder> {
    plant: CarPlant<'s>,
    scenario: &'s Scenario,
    recorder: &'r mut R,
    /// Each axle's estimate as last reported (a reply carries it only when
    /// it changed or on an estimation period).
    estimates: [Option<AxleEstimate>; MAX_AXLES],
    input: Option<CarInput<f64>>,
    error: Option<PlantError>,
}

impl<R: Recorder> SimPlant<'_, '_, R> {
    fn fail(&mut self, e: PlantError) {
        if self.error.is_none() {
            self.error = Some(e);
        }
    }
}

impl<R: Recorder> BenchPlant for SimPlant<'_, '_, R> {
    fn axles(&self) -> usize {
        self.plant.axles()
    }
    fn period_s(&self) -> f64 {
        self.plant.period_s()
    }
    fn stopped(&self) -> bool {
        self.plant.stopped().is_some() || self.error.is_some()
    }
    fn sense(&mut self) -> CarInput<f64> {
        let input = self.plant.sense();
        self.input = Some(input);
        input
    }
    fn actuate(&mut self, reply: Option<&Command>) {
        let n = self.plant.axles();
        let reply = match reply {
            Some(c) => {
                let mut axles = [AxleReport::default(); MAX_AXLES];
                for (i, report) in axles.iter_mut().enumerate().take(n) {
                    if let Some(e) = c.estimates[i] {
                        self.estimates[i] = Some(e);
                    }
                    let estimate = c.estimates[i].or_else(|| {
                        self.estimates[i].map(|e| AxleEstimate {
                            estimation_period: false,
                            rejected_samples: None,
                            ..e
                        })
                    });
                    *report = AxleReport {
                        reference_m_s: Some(c.reference_slip_m_s[i]),
                        fallback: Some(c.fallback & (1 << i) != 0),
                        estimate: estimate.map(|e| EstimateReport {
                            estimation_period: e.estimation_period,
                            optimum_m_s: e.optimum_m_s,
                            peak_mu: e.peak_mu,
                            parameters: e.parameters,
                            rejected_samples: e.rejected_samples,
                        }),
                    };
                }
                OutsideReply {
                    torque_commands_n_m: c.torque_commands_n_m,
                    demand_torques_n_m: c.demand_torques_n_m,
                    speed_m_s: Some(c.speed_m_s),
                    speed_bound_m_s: c.speed_bound_m_s,
                    health: Some(c.health),
                    axles,
                }
            }
            None => {
                // The safe state: no WSP; every axle's brake follows the
                // demand (the car's nominal demand torque: what the
                // pneumatic back-up applies), nothing reported.
                let input = self.input.unwrap_or_default();
                let car = self.scenario.car();
                let speed = input.vehicle_speed_m_s.unwrap_or(0.0);
                let mut demands = [0.0; MAX_AXLES];
                for (i, d) in demands.iter_mut().enumerate().take(n) {
                    *d = car.demand_torque(i, input.demand, speed, input.curve_resistance_n);
                }
                OutsideReply::commands(demands, demands)
            }
        };
        if let Err(e) = self.plant.actuate(Reply::Outside(&reply), self.recorder) {
            self.fail(e);
        }
    }
    fn advance(&mut self) {
        if self.plant.stopped().is_some() {
            return;
        }
        for _ in 0..self.plant.steps_per_period() {
            if let Err(e) = self.plant.step() {
                self.fail(e);
                return;
            }
        }
    }
}

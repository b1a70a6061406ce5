//! The controller side: antislip's car unit behind the frame map, as a WSP
//! electronics box on a bench would run it.

use antislip_car::{BrakeDemand, CarConfig, CarConfigError, CarOutput, CarUnit, MAX_AXLES};

use antislip_wsp::EstimationStep;

use crate::frame::{
    AxleEstimate, Command, END, Frame, FrameError, PING, PONG, Sense, decode_demand,
};

/// What [`Ecu::handle`] did with a unit of frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Handled {
    /// A period's sense frames: the car unit ran and its reply is written.
    Replied,
    /// Only slow frames (the demand): nothing to answer.
    Nothing,
    /// The bench's end frame: the run is over.
    End,
}

/// The car unit as the controller of a bench.
#[derive(Debug, Clone)]
pub struct Ecu {
    /// Boxed: a car unit is ≈ 0.3 MB.
    car: Box<CarUnit<f64>>,
    axles: u8,
    demand: BrakeDemand<f64>,
    sense: Vec<Frame>,
    periods: u64,
    /// Each axle's estimate as last sent (sent again only on an estimation
    /// period or when it changed).
    sent: [Option<AxleEstimate>; MAX_AXLES],
}

impl Ecu {
    /// A controller running `config`'s car unit.
    ///
    /// # Errors
    /// The car unit's configuration error.
    pub fn new(config: CarConfig<f64>) -> Result<Self, CarConfigError> {
        let axles = config.axle_count;
        Ok(Self {
            car: Box::new(CarUnit::new(config)?),
            axles: axles.min(MAX_AXLES) as u8,
            demand: BrakeDemand::Released,
            sense: Vec::with_capacity(32),
            periods: 0,
            sent: [None; MAX_AXLES],
        })
    }

    /// The control periods run so far.
    pub fn periods(&self) -> u64 {
        self.periods
    }

    /// Takes one unit of frames (demand frames anywhere in it, then a
    /// period's sense frames, sync first) and writes the reply to `reply`
    /// (cleared first).
    ///
    /// # Errors
    /// A [`FrameError`] for frames that do not follow the map (the car
    /// unit is not run).
    pub fn handle(
        &mut self,
        frames: &[Frame],
        reply: &mut Vec<Frame>,
    ) -> Result<Handled, FrameError> {
        reply.clear();
        self.sense.clear();
        let mut end = false;
        for frame in frames {
            if let Some(demand) = decode_demand(frame)? {
                self.demand = demand;
            } else if frame.id == PING {
                reply.push(Frame {
                    id: PONG,
                    dlc: 0,
                    data: [0; 8],
                });
                return Ok(Handled::Replied);
            } else if frame.id == END {
                end = true;
            } else {
                self.sense.push(*frame);
            }
        }
        if end {
            return Ok(Handled::End);
        }
        if self.sense.is_empty() {
            return Ok(Handled::Nothing);
        }
        let sense = Sense::decode(&self.sense, self.demand)?;
        if sense.axles != self.axles {
            return Err(FrameError::Axles { axles: sense.axles });
        }
        let out = self.car.update(&sense.input);
        self.periods += 1;
        let mut c = command(sense.seq, self.axles, &out);
        for (e, sent) in c.estimates.iter_mut().zip(self.sent.iter_mut()) {
            let changed = match (*e, *sent) {
                (Some(now), Some(last)) => !same_estimate(&now, &last),
                _ => true,
            };
            if e.is_some_and(|e| e.estimation_period) || changed {
                *sent = *e;
            } else {
                *e = None;
            }
        }
        c.encode(reply)?;
        Ok(Handled::Replied)
    }
}

/// Bit for bit the same estimate (the estimation-period flag and the
/// rejected count, which only an estimation period carries, aside).
fn same_estimate(a: &AxleEstimate, b: &AxleEstimate) -> bool {
    a.optimum_m_s.to_bits() == b.optimum_m_s.to_bits()
        && a.peak_mu.to_bits() == b.peak_mu.to_bits()
        && a.parameters.map(f64::to_bits) == b.parameters.map(f64::to_bits)
}

/// The whole reply a car unit's output gives for period `seq` (every
/// axle's estimate included).
pub fn command(seq: u32, axles: u8, out: &CarOutput<f64>) -> Command {
    let mut reference = [0.0; MAX_AXLES];
    let mut estimates = [None; MAX_AXLES];
    let mut fallback = 0u8;
    for (i, unit) in out.units.iter().enumerate().take(usize::from(axles)) {
        reference[i] = unit.controller.reference;
        fallback |= u8::from(unit.controller.fallback) << i;
        estimates[i] = Some(AxleEstimate {
            estimation_period: unit.estimation.is_estimation_period(),
            optimum_m_s: unit.optimum_m_s,
            peak_mu: unit.peak.mu,
            parameters: unit.parameters,
            rejected_samples: match &unit.estimation {
                EstimationStep::Updated { output, .. } => Some(u64::from(output.rls.rejected)),
                _ => None,
            },
        });
    }
    Command {
        seq,
        axles,
        health: out.health,
        speed_m_s: out.speed_m_s,
        speed_bound_m_s: out.speed_bound_m_s,
        torque_commands_n_m: out.torque_commands_n_m,
        demand_torques_n_m: out.demand_torques_n_m,
        reference_slip_m_s: reference,
        fallback,
        estimates,
    }
}

/// What [`serve`] counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct EcuStats {
    /// Control periods the car unit ran.
    pub periods: u64,
    /// Datagrams that broke the frame map (ignored, no reply).
    pub invalid: u64,
    /// Whether the bench's end frame arrived (`false`: `idle` ran out).
    pub ended: bool,
}

/// Runs `ecu` behind `link` until the bench's end frame, or until nothing
/// arrives for `idle` (`None`: wait for ever). A unit of frames off the
/// map is reported to stderr, counted and not answered (the bench's
/// watchdog sees a missing reply).
///
/// # Errors
/// The transport's I/O errors.
pub fn serve(
    ecu: &mut Ecu,
    link: &mut impl crate::Transport,
    idle: Option<std::time::Duration>,
) -> std::io::Result<EcuStats> {
    let mut stats = EcuStats::default();
    let (mut frames, mut reply) = (Vec::with_capacity(32), Vec::with_capacity(32));
    loop {
        if !link.recv(idle, &mut frames)? {
            break;
        }
        match ecu.handle(&frames, &mut reply) {
            Ok(Handled::Replied) => link.send(&reply)?,
            Ok(Handled::Nothing) => {}
            Ok(Handled::End) => {
                stats.ended = true;
                break;
            }
            Err(e) => {
                stats.invalid += 1;
                eprintln!("ecu: period frames ignored: {e}");
            }
        }
    }
    stats.periods = ecu.periods();
    Ok(stats)
}

//! The plant side of the bench: each control period it senses, sends the
//! period's frames, takes the controller's reply (lock-step: waits for it;
//! wall-clock: until its window closes), supervises it (sequence echo,
//! watchdog, safe state), delays it by the configured periods and actuates.
//!
//! The supervisor's rule (what a WSP test bench's valve side does): a reply
//! is *fresh* when its sequence echo is the period it answers; a period
//! without a fresh reply *holds* the last fresh command for up to
//! `hold_periods` periods; one more trips the watchdog, which releases the
//! WSP to the safe side: every axle gets its demand torque without WSP
//! (the brake's pneumatic back-up: a silent WSP never vents, the cylinders
//! follow the demand), latched to the end of the run, as a real WSP's
//! watchdog stays tripped until a reset at standstill.

use std::collections::VecDeque;
use std::io;
use std::time::{Duration, Instant};

use antislip_car::{BrakeDemand, CarInput, MAX_AXLES};

use crate::clock::{Lateness, Periodic, request_fifo};
use crate::frame::{Command, DEMAND_CYCLE_S, END, Frame, PING, PONG, Sense, demand_frame};
use crate::transport::Transport;

/// The simulated car as the bench drives it, one control period at a time
/// (implemented on `antislip_sim`'s plant by the CLI).
pub trait BenchPlant {
    /// The car's axle count.
    fn axles(&self) -> usize;
    /// h \[s\]: the control period.
    fn period_s(&self) -> f64;
    /// Whether the run has ended (standstill or time limit).
    fn stopped(&self) -> bool;
    /// What the WSP electronics reads at this period's start.
    fn sense(&mut self) -> CarInput<f64>;
    /// The period's command: the controller's reply (or the held one), or,
    /// with `reply` `None`, the safe state: every axle's demand torque
    /// without WSP.
    fn actuate(&mut self, reply: Option<&Command>);
    /// Steps the plant to the next control period.
    fn advance(&mut self);
}

/// How the bench keeps time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mode {
    /// The plant waits for the reply to each period (no wall-clock time):
    /// deterministic. A reply not there after `timeout` counts as lost.
    LockStep {
        /// How long to wait for a reply.
        timeout: Duration,
    },
    /// Each period starts at its absolute deadline k·h on the monotonic
    /// clock; the reply must arrive before `window` after the deadline.
    WallClock {
        /// The reply's window after the period's start.
        window: Duration,
        /// Ask for SCHED_FIFO at this priority (a warning when refused).
        fifo_priority: Option<i32>,
    },
}

/// A fault the bench injects into the link, from `start_s` for `periods`
/// control periods (`None`: to the end).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// Which.
    pub kind: FaultKind,
    /// From when \[s\] (plant time).
    pub start_s: f64,
    /// For how many periods (`None`: to the end of the run).
    pub periods: Option<u64>,
}

/// The kinds of link fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// The period's sense datagram is lost: the controller sees nothing.
    LostSense,
    /// The controller's reply is lost.
    LostReply,
    /// The controller's reply arrives one period late (its echo is then a
    /// period old: stale).
    LateReply,
    /// The reply's sequence echo freezes at its value when the fault
    /// starts (the controller's counter stuck).
    FrozenSequence,
    /// The controller stops answering.
    Silent,
}

impl FaultKind {
    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::LostSense => "lost-sense",
            FaultKind::LostReply => "lost-reply",
            FaultKind::LateReply => "late-reply",
            FaultKind::FrozenSequence => "frozen-seq",
            FaultKind::Silent => "silent",
        }
    }
}

impl std::str::FromStr for Fault {
    type Err = String;

    /// `KIND@START_S[+PERIODS]`, e.g. `lost-reply@6+3`, `silent@6`.
    fn from_str(s: &str) -> Result<Self, String> {
        const KINDS: [FaultKind; 5] = [
            FaultKind::LostSense,
            FaultKind::LostReply,
            FaultKind::LateReply,
            FaultKind::FrozenSequence,
            FaultKind::Silent,
        ];
        let usage = "expected KIND@START_S[+PERIODS], KIND one of lost-sense, lost-reply, late-reply, frozen-seq, silent (e.g. lost-reply@6+3)";
        let (kind, rest) = s
            .split_once('@')
            .ok_or_else(|| format!("fault '{s}': {usage}"))?;
        let kind = KINDS
            .into_iter()
            .find(|k| k.name() == kind)
            .ok_or_else(|| format!("fault '{s}': unknown kind '{kind}': {usage}"))?;
        let (start, periods) = match rest.split_once('+') {
            Some((a, b)) => (a, Some(b)),
            None => (rest, None),
        };
        let start_s: f64 = start
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite() && *t >= 0.0)
            .ok_or_else(|| {
                format!("fault '{s}': start '{start}' s is out of range: a number >= 0")
            })?;
        let periods = periods
            .map(|p| {
                p.parse::<u64>().ok().filter(|&n| n > 0).ok_or_else(|| {
                    format!("fault '{s}': periods '{p}' is out of range: an integer >= 1")
                })
            })
            .transpose()?;
        Ok(Fault {
            kind,
            start_s,
            periods,
        })
    }
}

/// The bench's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchConfig {
    /// Lock-step or wall-clock.
    pub mode: Mode,
    /// d: the reply to period k is applied at period k + d (the actuation
    /// and bus delay of a real installation); periods before d get no
    /// command (the brake released, 0 N·m).
    pub delay_periods: u64,
    /// The periods the last fresh command is held before the watchdog
    /// trips (at least 1).
    pub hold_periods: u64,
    /// The faults to inject.
    pub faults: Vec<Fault>,
    /// How long to wait for the controller to answer the first ping.
    pub connect_timeout: Duration,
}

impl Default for BenchConfig {
    /// Lock-step (5 s timeout), no delay, hold 5 periods, no faults, 10 s
    /// to connect.
    fn default() -> Self {
        Self {
            mode: Mode::LockStep {
                timeout: Duration::from_secs(5),
            },
            delay_periods: 0,
            hold_periods: 5,
            faults: Vec::new(),
            connect_timeout: Duration::from_secs(10),
        }
    }
}

/// One logged bench event.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Event {
    /// The control period k.
    pub period: u64,
    /// Its time \[s\].
    pub time_s: f64,
    /// What happened: `lost-sense`, `lost-reply`, `late-reply`,
    /// `frozen-seq`, `silent` (an injected fault acting), `missing` (no
    /// reply), `stale` (a reply with another period's echo), `invalid` (a
    /// reply off the map), `hold`, `watchdog-trip`, `deadline-miss`.
    pub kind: String,
}

/// The bench's counts, for the metrics.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchStats {
    /// "lock-step" or "wall-clock".
    pub mode: &'static str,
    /// Control periods run.
    pub periods: u64,
    /// The configured delay d \[periods\].
    pub delay_periods: u64,
    /// The configured hold before the watchdog \[periods\].
    pub hold_periods: u64,
    /// Periods whose fresh reply was applied (after the delay).
    pub fresh_replies: u64,
    /// Sense datagrams lost by an injected fault.
    pub lost_sense: u64,
    /// Replies lost by an injected fault.
    pub lost_replies: u64,
    /// Replies delayed a period by an injected fault.
    pub late_replies: u64,
    /// Replies whose echo was frozen by an injected fault.
    pub frozen_sequence: u64,
    /// Replies dropped because the controller was made silent.
    pub silent_periods: u64,
    /// Periods with no reply at all (none arrived in time).
    pub missing_replies: u64,
    /// Replies discarded for an echo that was not their period's.
    pub stale_replies: u64,
    /// Replies discarded for breaking the frame map.
    pub invalid_replies: u64,
    /// Periods that held the last fresh command.
    pub held_periods: u64,
    /// Watchdog trips (0 or 1: it latches).
    pub watchdog_trips: u64,
    /// When it tripped \[s\].
    pub watchdog_trip_time_s: Option<f64>,
    /// Periods in the safe state (demand without WSP).
    pub safe_state_periods: u64,
    /// Wall-clock mode: periods whose work ran past the next deadline.
    pub deadline_misses: u64,
    /// Wall-clock mode: how late each period started.
    pub lateness: Option<Lateness>,
    /// Wall-clock mode: the real-time priority warning, if refused.
    pub priority_warning: Option<String>,
    /// Datagrams sent and received.
    pub datagrams_sent: u64,
    /// Datagrams received.
    pub datagrams_received: u64,
    /// Wall time of the run \[s\].
    pub wall_time_s: f64,
    /// The first 1000 events.
    pub events: Vec<Event>,
}

const MAX_EVENTS: usize = 1000;

impl BenchStats {
    fn new(config: &BenchConfig) -> Self {
        Self {
            mode: match config.mode {
                Mode::LockStep { .. } => "lock-step",
                Mode::WallClock { .. } => "wall-clock",
            },
            periods: 0,
            delay_periods: config.delay_periods,
            hold_periods: config.hold_periods,
            fresh_replies: 0,
            lost_sense: 0,
            lost_replies: 0,
            late_replies: 0,
            frozen_sequence: 0,
            silent_periods: 0,
            missing_replies: 0,
            stale_replies: 0,
            invalid_replies: 0,
            held_periods: 0,
            watchdog_trips: 0,
            watchdog_trip_time_s: None,
            safe_state_periods: 0,
            deadline_misses: 0,
            lateness: None,
            priority_warning: None,
            datagrams_sent: 0,
            datagrams_received: 0,
            wall_time_s: 0.0,
            events: Vec::new(),
        }
    }

    fn event(&mut self, period: u64, time_s: f64, kind: &str) {
        if self.events.len() < MAX_EVENTS {
            self.events.push(Event {
                period,
                time_s,
                kind: kind.to_owned(),
            });
        }
    }
}

/// The supervisor's state between periods.
struct Supervisor {
    /// Fresh replies waiting out the delay, with the period they answer.
    line: VecDeque<(u64, Command)>,
    last: Option<Command>,
    /// Periods since the last fresh command was applied.
    since_fresh: u64,
    tripped: bool,
}

fn seq(k: u64) -> u32 {
    // The counter wraps at 2³² (a run of 49 days at 1 kHz).
    (k & 0xFFFF_FFFF) as u32
}

/// Runs the bench to the plant's end: the plant's side of every period,
/// talking to the controller through `link`. Ends the controller with the
/// end frame.
///
/// # Errors
/// The transport's I/O errors (a missing reply is not one: the watchdog
/// handles it).
pub fn run_bench(
    plant: &mut impl BenchPlant,
    link: &mut impl Transport,
    config: &BenchConfig,
) -> io::Result<BenchStats> {
    let started = Instant::now();
    let mut stats = BenchStats::new(config);
    let hold = config.hold_periods.max(1);
    let h = plant.period_s();
    let axles = plant.axles().min(MAX_AXLES) as u8;
    let demand_every = (DEMAND_CYCLE_S / h).round().max(1.0) as u64;
    let mut sup = Supervisor {
        line: VecDeque::new(),
        last: None,
        since_fresh: 0,
        tripped: false,
    };
    let (mut timer, window) = match config.mode {
        Mode::LockStep { .. } => (None, None),
        Mode::WallClock {
            window,
            fifo_priority,
        } => {
            if let Some(p) = fifo_priority
                && let Err(w) = request_fifo(p)
            {
                eprintln!("warning: {w}");
                stats.priority_warning = Some(w);
            }
            stats.lateness = Some(Lateness::new());
            (
                Some(Periodic::new(Duration::from_secs_f64(h))),
                Some(window),
            )
        }
    };
    let mut frames = Vec::with_capacity(32);
    let mut reply_frames = Vec::with_capacity(32);
    handshake(link, config.connect_timeout, &mut reply_frames)?;
    let mut late: Option<Command> = None;
    let mut frozen: Option<u32> = None;
    let mut last_demand: Option<BrakeDemand<f64>> = None;
    let mut k = 0u64;
    while !plant.stopped() {
        let period_start = Instant::now();
        if let Some(timer) = timer.as_mut() {
            let lateness = timer.wait();
            if let Some(l) = stats.lateness.as_mut() {
                l.record(lateness);
            }
        }
        let input = plant.sense();
        let t = input.time_s;
        let active = |kind: FaultKind| {
            config.faults.iter().any(|f| {
                f.kind == kind
                    && t >= f.start_s
                    && f.periods.is_none_or(|n| {
                        // Periods since the fault's first period.
                        let first = (f.start_s / h).ceil() as u64;
                        k < first + n
                    })
            })
        };
        frames.clear();
        if last_demand != Some(input.demand) || k.is_multiple_of(demand_every) {
            frames.push(
                demand_frame(input.demand)
                    .map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e.to_string()))?,
            );
            last_demand = Some(input.demand);
        }
        Sense {
            seq: seq(k),
            axles,
            input,
        }
        .encode(&mut frames)
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e.to_string()))?;
        let mut received: Option<Command> = None;
        if active(FaultKind::LostSense) {
            stats.lost_sense += 1;
            stats.event(k, t, "lost-sense");
        } else {
            link.send(&frames)?;
            stats.datagrams_sent += 1;
            // Take datagrams until this period's reply (or a timeout):
            // older replies that straggled in are stale.
            loop {
                let timeout = match (config.mode, window) {
                    (Mode::LockStep { timeout }, _) => Some(timeout),
                    (_, Some(w)) => Some(w.saturating_sub(period_start.elapsed())),
                    _ => None,
                };
                if timeout == Some(Duration::ZERO) {
                    break;
                }
                if !link.recv(timeout, &mut reply_frames)? {
                    break;
                }
                stats.datagrams_received += 1;
                match Command::decode(&reply_frames) {
                    Ok(c) if c.seq == seq(k) => {
                        received = Some(c);
                        break;
                    }
                    Ok(_) => {
                        stats.stale_replies += 1;
                        stats.event(k, t, "stale");
                    }
                    Err(_) => {
                        stats.invalid_replies += 1;
                        stats.event(k, t, "invalid");
                    }
                }
            }
        }
        // The injected faults on the reply side, in the order a reply meets
        // them.
        if let Some(mut c) = received.take() {
            if active(FaultKind::Silent) {
                stats.silent_periods += 1;
                stats.event(k, t, "silent");
            } else if active(FaultKind::LostReply) {
                stats.lost_replies += 1;
                stats.event(k, t, "lost-reply");
            } else if active(FaultKind::LateReply) {
                stats.late_replies += 1;
                stats.event(k, t, "late-reply");
                // It arrives next period, its echo then a period old.
                received = late.replace(c);
            } else {
                if late.take().is_some() {
                    // The last late reply arrives with this one: stale.
                    stats.stale_replies += 1;
                    stats.event(k, t, "stale");
                }
                if active(FaultKind::FrozenSequence) {
                    let s = *frozen.get_or_insert(c.seq);
                    if s != c.seq {
                        stats.frozen_sequence += 1;
                        stats.event(k, t, "frozen-seq");
                    }
                    c.seq = s;
                }
                received = Some(c);
            }
        } else if !active(FaultKind::LostSense) {
            stats.missing_replies += 1;
            stats.event(k, t, "missing");
        }
        // A late reply held from the last period meets this period's check.
        let fresh = match received {
            Some(c) if c.seq == seq(k) => Some(c),
            Some(_) => {
                stats.stale_replies += 1;
                stats.event(k, t, "stale");
                None
            }
            None => None,
        };
        if let Some(c) = fresh {
            sup.line.push_back((k, c));
        }
        // The command due now: the fresh reply to period k − d.
        let due = k.checked_sub(config.delay_periods);
        let apply = match (due, sup.line.front()) {
            (Some(d), Some(&(j, _))) if j == d => sup.line.pop_front().map(|(_, c)| c),
            _ => None,
        };
        // Replies older than the one due can no longer be applied.
        while let (Some(d), Some(&(j, _))) = (due, sup.line.front()) {
            if j >= d {
                break;
            }
            sup.line.pop_front();
        }
        if sup.tripped {
            stats.safe_state_periods += 1;
            plant.actuate(None);
        } else if let Some(c) = apply {
            stats.fresh_replies += 1;
            sup.since_fresh = 0;
            plant.actuate(Some(&c));
            sup.last = Some(c);
        } else if due.is_none() {
            // Before the first reply is due: no command yet (released).
            let released = Command {
                axles,
                ..Command::default()
            };
            plant.actuate(Some(&released));
        } else {
            sup.since_fresh += 1;
            if sup.since_fresh <= hold {
                stats.held_periods += 1;
                stats.event(k, t, "hold");
                let released = Command {
                    axles,
                    ..Command::default()
                };
                let held = sup.last.unwrap_or(released);
                plant.actuate(Some(&held));
            } else {
                sup.tripped = true;
                stats.watchdog_trips += 1;
                stats.watchdog_trip_time_s = Some(t);
                stats.event(k, t, "watchdog-trip");
                stats.safe_state_periods += 1;
                plant.actuate(None);
            }
        }
        plant.advance();
        stats.periods += 1;
        if let Some(timer) = timer.as_ref()
            && timer.overran()
        {
            stats.deadline_misses += 1;
            stats.event(k, t, "deadline-miss");
        }
        k += 1;
    }
    link.send(&[Frame {
        id: END,
        dlc: 0,
        data: [0; 8],
    }])?;
    stats.wall_time_s = started.elapsed().as_secs_f64();
    Ok(stats)
}

/// Pings the controller every 50 ms until it answers (so that period 0 is
/// not lost to a controller still starting), at most `timeout`.
fn handshake(
    link: &mut impl Transport,
    timeout: Duration,
    frames: &mut Vec<Frame>,
) -> io::Result<()> {
    let start = Instant::now();
    let ping = [Frame {
        id: PING,
        dlc: 0,
        data: [0; 8],
    }];
    while start.elapsed() < timeout {
        link.send(&ping)?;
        let until = Instant::now() + Duration::from_millis(50);
        while let Some(left) = until.checked_duration_since(Instant::now()) {
            if !link.recv(Some(left), frames)? {
                break;
            }
            if frames.iter().any(|f| f.id == PONG) {
                return Ok(());
            }
        }
    }
    Err(io::Error::new(
        io::ErrorKind::TimedOut,
        format!(
            "no controller answered the bench's ping within {:.1} s (is `antislip ecu` running on that port?)",
            timeout.as_secs_f64()
        ),
    ))
}

//! The bench loop against a small test plant (four wheelsets on one body,
//! explicit Euler) and the real car unit: over UDP to a controller on
//! another thread it equals the in-process loopback run bit for bit, with
//! and without a delay; a d-period delay applies the reply to k at k + d;
//! every injected fault reaches the hold and the watchdog's safe state,
//! counted.

use std::thread;
use std::time::Duration;

use antislip_car::{BrakeDemand, CarConfig, CarInput, MAX_AXLES};
use antislip_hil::{
    BenchConfig, BenchPlant, BenchStats, Command, Ecu, Fault, FaultKind, Loopback, Mode, Udp,
    run_bench, serve,
};
use antislip_sim::{Override, Scenario};

fn car() -> CarConfig<f64> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/metro-4-low-adhesion-kalman.toml"
    );
    let side = Override::from_cli("estimator.measurement.side=wheel").expect("an override");
    let s = Scenario::from_file_with_overrides(path, &[side]).expect("the shipped scenario");
    *s.car()
}

/// What the plant applied each period: the torques, or `None` for the
/// safe state.
type Applied = Vec<Option<[u64; MAX_AXLES]>>;

/// Four wheelsets on a 62 t body, μ(s) = 0.06·s/(s + 0.5), explicit
/// Euler at the control period, the demand 1.2 m/s² from 0.1 s.
struct TestPlant {
    h: f64,
    k: u64,
    periods: u64,
    v: f64,
    w: [f64; 4],
    torques: [f64; 4],
    applied: Applied,
}

const R: f64 = 0.43;
const J: f64 = 120.0;
const M: f64 = 62_000.0;

impl TestPlant {
    fn new(periods: u64) -> Self {
        Self {
            h: 1e-3,
            k: 0,
            periods,
            v: 22.0,
            w: [22.0 / R; 4],
            torques: [0.0; 4],
            applied: Vec::new(),
        }
    }
}

impl BenchPlant for TestPlant {
    fn axles(&self) -> usize {
        4
    }
    fn period_s(&self) -> f64 {
        self.h
    }
    fn stopped(&self) -> bool {
        self.k >= self.periods
    }
    fn sense(&mut self) -> CarInput<f64> {
        let t = self.k as f64 * self.h;
        let mut input = CarInput::<f64> {
            time_s: t,
            acceleration_m_s2: Some(-0.01 * self.k as f64 % 1.0),
            vehicle_speed_m_s: Some(self.v),
            demand: if t >= 0.1 {
                BrakeDemand::Deceleration(1.2)
            } else {
                BrakeDemand::Released
            },
            ..CarInput::default()
        };
        input.wheel_speeds_rad_s[..4].copy_from_slice(&self.w);
        input
    }
    fn actuate(&mut self, reply: Option<&Command>) {
        match reply {
            Some(c) => {
                self.torques.copy_from_slice(&c.torque_commands_n_m[..4]);
                self.applied
                    .push(Some(c.torque_commands_n_m.map(f64::to_bits)));
            }
            None => {
                // The safe state: a fixed demand torque per axle.
                self.torques = [5000.0; 4];
                self.applied.push(None);
            }
        }
    }
    fn advance(&mut self) {
        let normal = M * 9.81 / 4.0;
        let mut force = 0.0;
        for i in 0..4 {
            let slip = (self.v - self.w[i] * R).max(0.0);
            let mu = 0.06 * slip / (slip + 0.5);
            force += mu * normal;
            self.w[i] = (self.w[i] + self.h * (mu * normal * R - self.torques[i]) / J).max(0.0);
        }
        self.v = (self.v - self.h * force / M).max(0.0);
        self.k += 1;
    }
}

fn lock_step(delay: u64, faults: Vec<Fault>) -> BenchConfig {
    BenchConfig {
        mode: Mode::LockStep {
            timeout: Duration::from_secs(5),
        },
        delay_periods: delay,
        hold_periods: 5,
        faults,
        connect_timeout: Duration::from_secs(10),
    }
}

fn in_process(periods: u64, config: &BenchConfig) -> (Applied, BenchStats) {
    let mut plant = TestPlant::new(periods);
    let mut link = Loopback::new(Ecu::new(car()).expect("a valid car"));
    let stats = run_bench(&mut plant, &mut link, config).expect("no I/O on a loopback");
    (plant.applied, stats)
}

fn over_udp(periods: u64, config: &BenchConfig) -> (Applied, BenchStats) {
    let mut server = Udp::listen(0).expect("a free port");
    let port = server.local_port().expect("bound");
    let ecu = thread::spawn(move || {
        let mut ecu = Ecu::new(car()).expect("a valid car");
        serve(&mut ecu, &mut server, Some(Duration::from_secs(20))).expect("serves")
    });
    let mut plant = TestPlant::new(periods);
    let mut link = Udp::connect(port).expect("a socket");
    let stats = run_bench(&mut plant, &mut link, config).expect("the bench runs");
    let served = ecu.join().expect("the controller thread");
    assert!(served.ended, "the controller got the end frame");
    assert_eq!(served.invalid, 0);
    (plant.applied, stats)
}

#[test]
fn udp_lock_step_equals_the_in_process_run_bit_for_bit() {
    for delay in [0, 3] {
        let config = lock_step(delay, Vec::new());
        let (local, local_stats) = in_process(600, &config);
        let (udp, udp_stats) = over_udp(600, &config);
        assert_eq!(local.len(), 600);
        assert!(local == udp, "delay {delay}: the UDP run's torques differ");
        // The brake was applied (the test is not comparing zeros).
        assert!(
            local
                .iter()
                .flatten()
                .any(|t| f64::from_bits(t[0]) > 1000.0)
        );
        for s in [&local_stats, &udp_stats] {
            assert_eq!(s.fresh_replies, 600 - delay);
            assert_eq!(
                (s.held_periods, s.watchdog_trips, s.missing_replies),
                (0, 0, 0)
            );
        }
        assert_eq!(udp_stats.datagrams_received, 600);
    }
}

#[test]
fn a_delay_of_d_applies_the_reply_to_k_at_k_plus_d() {
    // Before the brake starts at 0.1 s the torque is 0 whatever is
    // applied, so the plant coasts the same in both runs and so do the
    // replies: the delayed run's are the undelayed run's, 4 periods later.
    let (d0, _) = in_process(300, &lock_step(0, Vec::new()));
    let (d4, _) = in_process(300, &lock_step(4, Vec::new()));
    let released = Some([0f64.to_bits(); MAX_AXLES]);
    assert!(d4[..4].iter().all(|a| *a == released));
    assert_eq!(d4[4..104], d0[..100]);
}

fn faulted(kind: &str) -> (Applied, BenchStats) {
    let fault: Fault = kind.parse().expect("a fault");
    in_process(400, &lock_step(0, vec![fault]))
}

#[test]
fn each_fault_reaches_the_hold_or_the_watchdog() {
    // A lost sense datagram for 3 periods: held 3 periods, no trip.
    let (a, s) = faulted("lost-sense@0.2+3");
    assert_eq!((s.lost_sense, s.held_periods, s.watchdog_trips), (3, 3, 0));
    assert_eq!(a[200..203], [a[199]; 3]);
    assert_ne!(a[203], None);
    // Lost replies for 6 periods: 5 held, then the watchdog trips and the
    // safe state latches to the end.
    let (a, s) = faulted("lost-reply@0.2+6");
    assert_eq!(
        (s.lost_replies, s.held_periods, s.watchdog_trips),
        (6, 5, 1)
    );
    assert_eq!(s.watchdog_trip_time_s, Some(205.0 * 1e-3));
    assert_eq!(s.safe_state_periods, 400 - 205);
    assert!(a[205..].iter().all(Option::is_none));
    assert!(a[..205].iter().all(Option::is_some));
    // Late replies: every one stale, so the same as lost.
    let (_, s) = faulted("late-reply@0.2+2");
    assert_eq!((s.late_replies, s.stale_replies, s.held_periods), (2, 2, 2));
    assert_eq!(s.watchdog_trips, 0);
    // A frozen sequence counter: stale from the second period on, the
    // watchdog after 5 holds.
    let (_, s) = faulted("frozen-seq@0.2");
    assert_eq!(s.watchdog_trips, 1);
    assert_eq!(s.held_periods, 5);
    assert_eq!(s.watchdog_trip_time_s, Some(206.0 * 1e-3));
    // A silent controller.
    let (a, s) = faulted("silent@0.3");
    assert_eq!(
        (s.silent_periods, s.held_periods, s.watchdog_trips),
        (100, 5, 1)
    );
    assert_eq!(s.safe_state_periods, 95);
    assert!(a[305..].iter().all(Option::is_none));
    assert!(
        s.events
            .iter()
            .any(|e| e.kind == "watchdog-trip" && e.period == 305)
    );
}

#[test]
fn faults_parse_or_say_why_not() {
    let f: Fault = "lost-reply@6+3".parse().expect("valid");
    assert_eq!(
        f,
        Fault {
            kind: FaultKind::LostReply,
            start_s: 6.0,
            periods: Some(3)
        }
    );
    for (bad, says) in [
        ("lost@6", "unknown kind 'lost'"),
        ("silent", "expected KIND@START_S"),
        ("silent@-1", "start '-1' s is out of range"),
        ("silent@1+0", "periods '0' is out of range: an integer >= 1"),
    ] {
        let e = bad.parse::<Fault>().expect_err(bad);
        assert!(e.contains(says), "{bad}: {e}");
    }
}

#[test]
fn wall_clock_runs_and_records_its_lateness() {
    // 1 s at 1 kHz over UDP; no timing assertion (a shared machine).
    let config = BenchConfig {
        mode: Mode::WallClock {
            window: Duration::from_micros(800),
            fifo_priority: Some(10),
        },
        ..lock_step(0, Vec::new())
    };
    let (applied, s) = over_udp(1000, &config);
    assert_eq!(applied.len(), 1000);
    let lateness = s.lateness.expect("a histogram");
    assert_eq!(lateness.wakeups, 1000);
    assert_eq!(lateness.counts.iter().sum::<u64>(), 1000);
    assert_eq!(s.mode, "wall-clock");
    // Every period is accounted for: applied fresh, held or safe.
    assert_eq!(
        s.fresh_replies + s.held_periods + s.safe_state_periods,
        1000
    );
    assert!(s.wall_time_s >= 0.998);
    eprintln!(
        "wall-clock: {lateness:?}, {} deadline misses, {} fresh, {} held, {} safe, warning {:?}",
        s.deadline_misses,
        s.fresh_replies,
        s.held_periods,
        s.safe_state_periods,
        s.priority_warning
    );
}

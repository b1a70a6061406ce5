//! The frame map's codec: every message decodes to itself bit for bit
//! (NaN payloads too), through the wire layout as well; malformed frames
//! are errors, never panics; the bus-load arithmetic against hand counts.

use antislip_car::{BrakeDemand, CarHealth, CarInput, MAX_AXLES};
use antislip_hil::AxleEstimate;
use antislip_hil::frame::{
    self, COMMAND_SYNC, Command, Frame, FrameError, SENSE_SYNC, Sense, bus_load, decode_demand,
    demand_frame, worst_case_frame_bits,
};
use antislip_hil::transport::{pack, unpack};
use proptest::prelude::*;

/// Any f64 bit pattern: NaNs with payloads, infinities, subnormals, −0.
fn any_bits() -> impl Strategy<Value = f64> {
    any::<u64>().prop_map(f64::from_bits)
}

fn opt() -> impl Strategy<Value = Option<f64>> {
    prop::option::of(any_bits())
}

fn sense() -> impl Strategy<Value = Sense> {
    (
        any::<u32>(),
        1..=MAX_AXLES as u8,
        any_bits(),
        prop::array::uniform8(any_bits()),
        (opt(), opt(), opt(), opt()),
        any_bits(),
        prop::array::uniform8(opt()),
    )
        .prop_map(|(seq, axles, t, w, (a, g, v, grad), curve, applied)| {
            let n = usize::from(axles);
            let mut input = CarInput::<f64> {
                time_s: t,
                acceleration_m_s2: a,
                ground_speed_m_s: g,
                vehicle_speed_m_s: v,
                gradient: grad,
                curve_resistance_n: curve,
                ..CarInput::default()
            };
            input.wheel_speeds_rad_s[..n].copy_from_slice(&w[..n]);
            input.applied_torques_n_m[..n].copy_from_slice(&applied[..n]);
            Sense { seq, axles, input }
        })
}

fn command() -> impl Strategy<Value = Command> {
    (
        any::<u32>(),
        1..=MAX_AXLES as u8,
        (any::<[u8; 6]>(), any::<u16>()),
        any_bits(),
        opt(),
        prop::array::uniform8(any_bits()),
        prop::array::uniform8(any_bits()),
        prop::array::uniform8(any_bits()),
        (
            any::<u8>(),
            prop::array::uniform8(prop::option::of(estimate())),
        ),
    )
        .prop_map(
            |(seq, axles, (m, speed), v, bound, tc, td, rs, (fallback, estimates))| {
                let n = usize::from(axles);
                let mut c = Command {
                    seq,
                    axles,
                    health: CarHealth {
                        tacho_faults: m[0],
                        frozen_tachos: m[1],
                        released: m[2],
                        fallback: m[3],
                        failsafe: m[4],
                        cut_out: m[5],
                        speed,
                        // Only the car's axles can learn their diameter.
                        calibrating: (m[0] ^ m[5]) & ((1u16 << n) - 1) as u8,
                    },
                    speed_m_s: v,
                    speed_bound_m_s: bound,
                    ..Command::default()
                };
                c.torque_commands_n_m[..n].copy_from_slice(&tc[..n]);
                c.demand_torques_n_m[..n].copy_from_slice(&td[..n]);
                c.reference_slip_m_s[..n].copy_from_slice(&rs[..n]);
                c.fallback = if n == 8 {
                    fallback
                } else {
                    fallback & ((1 << n) - 1)
                };
                c.estimates[..n].copy_from_slice(&estimates[..n]);
                c
            },
        )
}

fn estimate() -> impl Strategy<Value = AxleEstimate> {
    (
        any::<bool>(),
        any_bits(),
        any_bits(),
        prop::array::uniform4(any_bits()),
        prop::option::of(any::<u64>()),
    )
        .prop_map(
            |(estimation_period, optimum_m_s, peak_mu, parameters, rejected_samples)| {
                AxleEstimate {
                    estimation_period,
                    optimum_m_s,
                    peak_mu,
                    parameters,
                    rejected_samples,
                }
            },
        )
}

fn same_estimate(a: &Option<AxleEstimate>, b: &Option<AxleEstimate>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            a.estimation_period == b.estimation_period
                && a.optimum_m_s.to_bits() == b.optimum_m_s.to_bits()
                && a.peak_mu.to_bits() == b.peak_mu.to_bits()
                && a.parameters.map(f64::to_bits) == b.parameters.map(f64::to_bits)
                && a.rejected_samples == b.rejected_samples
        }
        _ => false,
    }
}

fn bits_opt(x: Option<f64>) -> Option<u64> {
    x.map(f64::to_bits)
}

fn same_input(a: &CarInput<f64>, b: &CarInput<f64>) -> bool {
    a.time_s.to_bits() == b.time_s.to_bits()
        && a.wheel_speeds_rad_s.map(f64::to_bits) == b.wheel_speeds_rad_s.map(f64::to_bits)
        && bits_opt(a.acceleration_m_s2) == bits_opt(b.acceleration_m_s2)
        && bits_opt(a.ground_speed_m_s) == bits_opt(b.ground_speed_m_s)
        && bits_opt(a.vehicle_speed_m_s) == bits_opt(b.vehicle_speed_m_s)
        && bits_opt(a.gradient) == bits_opt(b.gradient)
        && a.curve_resistance_n.to_bits() == b.curve_resistance_n.to_bits()
        && a.applied_torques_n_m.map(bits_opt) == b.applied_torques_n_m.map(bits_opt)
}

fn same_command(a: &Command, b: &Command) -> bool {
    a.seq == b.seq
        && a.axles == b.axles
        && a.health == b.health
        && a.speed_m_s.to_bits() == b.speed_m_s.to_bits()
        && bits_opt(a.speed_bound_m_s) == bits_opt(b.speed_bound_m_s)
        && a.torque_commands_n_m.map(f64::to_bits) == b.torque_commands_n_m.map(f64::to_bits)
        && a.demand_torques_n_m.map(f64::to_bits) == b.demand_torques_n_m.map(f64::to_bits)
        && a.reference_slip_m_s.map(f64::to_bits) == b.reference_slip_m_s.map(f64::to_bits)
        && a.fallback == b.fallback
        && a.estimates
            .iter()
            .zip(&b.estimates)
            .all(|(x, y)| same_estimate(x, y))
}

/// Through the 16-byte wire layout and back.
fn wire(frames: &[Frame]) -> Vec<Frame> {
    let mut bytes = Vec::new();
    pack(frames, &mut bytes);
    assert_eq!(bytes.len(), 16 * frames.len());
    let mut back = Vec::new();
    unpack(&bytes, &mut back).expect("a packed datagram unpacks");
    back
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn sense_round_trips_bit_for_bit(s in sense(), reorder in any::<u64>()) {
        let mut frames = Vec::new();
        s.encode(&mut frames).expect("valid axle count");
        // 1 sync + time + curve + n wheels + the present optionals.
        let n = usize::from(s.axles);
        let optional = [s.input.acceleration_m_s2, s.input.ground_speed_m_s,
            s.input.vehicle_speed_m_s, s.input.gradient].iter().filter(|x| x.is_some()).count()
            + s.input.applied_torques_n_m[..n].iter().filter(|x| x.is_some()).count();
        prop_assert_eq!(frames.len(), 3 + n + optional);
        prop_assert!(frames.iter().all(|f| f.dlc == 8 && f.id <= 0x7FF));
        // The frames after the sync may come in any order (a CAN bus
        // arbitrates by identifier).
        let mut rest = frames[1..].to_vec();
        if !rest.is_empty() {
            let k = (reorder as usize) % rest.len();
            rest.rotate_left(k);
        }
        let mut shuffled = vec![frames[0]];
        shuffled.extend(rest);
        let demand = BrakeDemand::Deceleration(1.2);
        let back = Sense::decode(&wire(&shuffled), demand).expect("decodes");
        prop_assert_eq!(back.seq, s.seq);
        prop_assert_eq!(back.axles, s.axles);
        prop_assert_eq!(back.input.demand, demand);
        prop_assert!(same_input(&back.input, &s.input), "{:?} != {:?}", back.input, s.input);
    }

    #[test]
    fn command_round_trips_bit_for_bit(c in command()) {
        let mut frames = Vec::new();
        c.encode(&mut frames).expect("valid axle count");
        let n = usize::from(c.axles);
        let estimates = c.estimates[..n].iter().flatten();
        let estimate_frames: usize = estimates.clone().map(|e| 6 + usize::from(e.rejected_samples.is_some())).sum();
        let estimate_sync = usize::from(estimates.count() > 0);
        let calibrating = usize::from(c.health.calibrating != 0);
        prop_assert_eq!(frames.len(), 3 + 3 * n + usize::from(c.speed_bound_m_s.is_some()) + calibrating + estimate_sync + estimate_frames);
        let back = Command::decode(&wire(&frames)).expect("decodes");
        prop_assert!(same_command(&back, &c), "{:?} != {:?}", back, c);
    }

    #[test]
    fn demand_round_trips(kind in 0u8..5, v in any_bits()) {
        let d = match kind {
            0 => BrakeDemand::Released,
            1 => BrakeDemand::Maximum,
            2 => BrakeDemand::AxleTorque(v),
            3 => BrakeDemand::Force(v),
            _ => BrakeDemand::Deceleration(v),
        };
        let f = demand_frame(d).expect("every kind has a frame");
        let back = decode_demand(&wire(&[f])[0]).expect("8 bytes").expect("a demand frame");
        let bits = |d: BrakeDemand<f64>| match d {
            BrakeDemand::AxleTorque(x) | BrakeDemand::Force(x) | BrakeDemand::Deceleration(x) => Some(x.to_bits()),
            _ => None,
        };
        prop_assert_eq!(std::mem::discriminant(&back), std::mem::discriminant(&d));
        prop_assert_eq!(bits(back), bits(d));
    }

    /// Dropping any one frame after the sync, or duplicating one, is an
    /// error naming it; never a panic, never a silently wrong message.
    #[test]
    fn a_missing_or_repeated_frame_is_an_error(s in sense(), c in command(), pick in any::<usize>()) {
        let mut frames = Vec::new();
        s.encode(&mut frames).expect("valid");
        let k = 1 + pick % (frames.len() - 1);
        let id = frames[k].id;
        let mut dropped = frames.clone();
        dropped.remove(k);
        prop_assert_eq!(Sense::decode(&dropped, BrakeDemand::Released), Err(FrameError::Missing { id }));
        let mut doubled = frames.clone();
        doubled.push(frames[k]);
        prop_assert_eq!(Sense::decode(&doubled, BrakeDemand::Released), Err(FrameError::Unexpected { id }));

        let mut frames = Vec::new();
        c.encode(&mut frames).expect("valid");
        let k = 1 + pick % (frames.len() - 1);
        let id = frames[k].id;
        let mut dropped = frames.clone();
        dropped.remove(k);
        prop_assert_eq!(Command::decode(&dropped), Err(FrameError::Missing { id }));
    }

    /// Arbitrary bytes never panic the unpacker or the decoders.
    #[test]
    fn garbage_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        let mut frames = Vec::new();
        if unpack(&bytes, &mut frames).is_ok() {
            let _ = Sense::decode(&frames, BrakeDemand::Released);
            let _ = Command::decode(&frames);
        }
    }
}

#[test]
fn malformed_frames_name_what_is_wrong() {
    assert_eq!(
        Sense::decode(&[], BrakeDemand::Released),
        Err(FrameError::NoSync {
            expected: SENSE_SYNC
        })
    );
    let mut sync = Frame::f64(COMMAND_SYNC, 0.0);
    sync.data[4] = 9;
    assert_eq!(
        Command::decode(&[sync]),
        Err(FrameError::Axles { axles: 9 })
    );
    assert_eq!(
        FrameError::Axles { axles: 9 }.to_string(),
        "axle count 9 is out of range: [1, 8]"
    );
    let short = Frame {
        id: frame::TIME,
        dlc: 4,
        data: [0; 8],
    };
    assert_eq!(
        short.as_f64(),
        Err(FrameError::Length {
            id: frame::TIME,
            dlc: 4,
            expected: 8
        })
    );
    let mut bytes = Vec::new();
    pack(&[short], &mut bytes);
    bytes[4] = 9;
    let err = unpack(&bytes, &mut Vec::new()).expect_err("DLC 9");
    assert!(
        err.to_string().contains("DLC 9 is out of range: [0, 8]"),
        "{err}"
    );
    let err = unpack(&bytes[..15], &mut Vec::new()).expect_err("15 bytes");
    assert!(err.to_string().contains("15 bytes"), "{err}");
}

#[test]
fn worst_case_frame_lengths_match_the_published_counts() {
    // Davis et al. 2007: 8 data bytes, 11-bit id: 135 bits incl. the 3-bit
    // interframe space; 0 bytes: 47 + ⌊33/4⌋ = 55.
    assert_eq!(worst_case_frame_bits(8), 135);
    assert_eq!(worst_case_frame_bits(0), 55);
    assert_eq!(worst_case_frame_bits(1), 47 + 8 + 41 / 4);
    // 100 eight-byte frames per second at 500 kbit/s: 13 500 bit/s = 2.7 %.
    let frames = vec![Frame::f64(0x100, 1.0); 100];
    assert!((bus_load(&frames, 1.0, 500e3) - 0.027).abs() < 1e-15);
}

/// The counts docs/hil-frames.md states for the four-axle metro car
/// (accelerometer, Kalman speed bound, h = 1 ms, estimation every 16 ms).
#[test]
fn the_documented_bus_load_of_the_four_axle_car() {
    let mut input = CarInput::<f64> {
        acceleration_m_s2: Some(0.0),
        vehicle_speed_m_s: Some(22.0),
        ..CarInput::default()
    };
    input.wheel_speeds_rad_s[..4].copy_from_slice(&[51.0; 4]);
    let sense = |input: CarInput<f64>| {
        let mut f = Vec::new();
        Sense {
            seq: 7,
            axles: 4,
            input,
        }
        .encode(&mut f)
        .expect("valid");
        f
    };
    let ideal = sense(input);
    input.applied_torques_n_m[..4].copy_from_slice(&[Some(1.0); 4]);
    let pneumatic = sense(input);
    let mut c = Command {
        axles: 4,
        speed_bound_m_s: Some(22.0),
        ..Command::default()
    };
    let mut plain = Vec::new();
    c.encode(&mut plain).expect("valid");
    for e in &mut c.estimates[..4] {
        *e = Some(AxleEstimate {
            estimation_period: true,
            rejected_samples: Some(0),
            ..AxleEstimate::default()
        });
    }
    let mut estimating = Vec::new();
    c.encode(&mut estimating).expect("valid");
    assert_eq!((ideal.len(), pneumatic.len()), (9, 13));
    assert_eq!((plain.len(), estimating.len()), (16, 16 + 29));
    // 48 ms at h = 1 ms: 48 sense units, 45 plain replies, 3 with the
    // estimates (every 16 ms), one demand frame.
    let demand = demand_frame(BrakeDemand::Deceleration(1.2)).expect("a frame");
    let mut window = vec![demand];
    for k in 0..48 {
        window.extend(&ideal);
        window.extend(if k % 16 == 0 { &estimating } else { &plain });
    }
    assert_eq!(window.len(), 1288);
    let at = |rate: f64| bus_load(&window, 48e-3, rate);
    assert!((at(500e3) - 7.245).abs() < 1e-12, "{}", at(500e3));
    assert!((at(1e6) - 3.6225).abs() < 1e-12, "{}", at(1e6));
    // At h = 16 ms every period estimates: 3 periods in 48 ms.
    let mut window = vec![demand];
    for _ in 0..3 {
        window.extend(&ideal);
        window.extend(&estimating);
    }
    assert_eq!(window.len(), 163);
    let at = |rate: f64| bus_load(&window, 48e-3, rate);
    assert!((at(500e3) - 0.916_875).abs() < 1e-12, "{}", at(500e3));
    assert!((at(1e6) - 0.458_437_5).abs() < 1e-12, "{}", at(1e6));
}

proptest! {
    /// Frame by frame, a unit is whole exactly when its last frame has
    /// arrived (what a SocketCAN reader waits for).
    #[test]
    fn a_unit_is_complete_exactly_at_its_last_frame(s in sense(), c in command()) {
        let mut frames = Vec::new();
        s.encode(&mut frames).expect("valid");
        for k in 1..frames.len() {
            prop_assert!(!frame::unit_complete(&frames[..k]), "sense, {} of {}", k, frames.len());
        }
        prop_assert!(frame::unit_complete(&frames));
        let mut frames = Vec::new();
        c.encode(&mut frames).expect("valid");
        for k in 1..frames.len() {
            prop_assert!(!frame::unit_complete(&frames[..k]), "command, {} of {}", k, frames.len());
        }
        prop_assert!(frame::unit_complete(&frames));
    }
}

//! The UDP transport on 127.0.0.1: the largest unit the map makes (an
//! eight-axle reply with every estimate, 86 frames) crosses whole; a
//! receive honours its timeout whether it polls first or blocks at once;
//! a polling receive takes a datagram sent while it polls.

use std::thread;
use std::time::{Duration, Instant};

use antislip_car::{CarHealth, MAX_AXLES};
use antislip_hil::transport::{DEFAULT_SPIN, MAX_DATAGRAM_BYTES, WIRE_FRAME_BYTES};
use antislip_hil::{AxleEstimate, Command, Frame, Transport, Udp};

/// Eight axles, a speed bound, calibrating, every axle's estimate with
/// its rejected count: every frame the reply map has.
fn largest_command() -> Command {
    let mut c = Command {
        seq: 0xDEAD_BEEF,
        axles: MAX_AXLES as u8,
        health: CarHealth {
            calibrating: 0b1010_0101,
            ..CarHealth::default()
        },
        speed_m_s: 21.5,
        speed_bound_m_s: Some(22.25),
        fallback: 0b0000_0110,
        ..Command::default()
    };
    for i in 0..MAX_AXLES {
        let x = i as f64;
        c.torque_commands_n_m[i] = 1000.0 + x;
        c.demand_torques_n_m[i] = 2000.0 + x;
        c.reference_slip_m_s[i] = 0.1 * x;
        c.estimates[i] = Some(AxleEstimate {
            estimation_period: true,
            optimum_m_s: 0.5 + x,
            peak_mu: 0.06 + x,
            parameters: [x, -x, 2.0 * x, f64::NAN],
            rejected_samples: Some(7 * i as u64),
        });
    }
    c
}

#[test]
fn the_largest_reply_crosses_whole() {
    let c = largest_command();
    let mut frames = Vec::new();
    c.encode(&mut frames).expect("encodes");
    assert_eq!(frames.len(), 86, "5 + 3·8 + 1 + 7·8 frames");
    assert!(frames.len() * WIRE_FRAME_BYTES <= MAX_DATAGRAM_BYTES);

    let mut controller = Udp::listen(0).expect("a free port");
    let mut plant = Udp::connect(controller.local_port().expect("bound")).expect("a socket");
    let mut got = Vec::new();
    // The controller learns its peer from the first datagram.
    plant
        .send(&[Frame {
            id: 0x7F1,
            dlc: 0,
            data: [0; 8],
        }])
        .expect("sends");
    assert!(
        controller
            .recv(Some(Duration::from_secs(5)), &mut got)
            .expect("receives")
    );
    controller.send(&frames).expect("sends");
    assert!(
        plant
            .recv(Some(Duration::from_secs(5)), &mut got)
            .expect("receives")
    );
    assert_eq!(got, frames, "every frame, in order, byte for byte");
    let back = Command::decode(&got).expect("decodes");
    assert_eq!(back.seq, c.seq);
    assert_eq!(
        back.estimates[7].map(|e| e.rejected_samples),
        Some(Some(49))
    );
    assert!(back.estimates[7].is_some_and(|e| e.parameters[3].is_nan()));
}

#[test]
fn a_receive_honours_its_timeout_polling_or_not() {
    for spin in [Duration::ZERO, Duration::from_millis(5), DEFAULT_SPIN] {
        let mut link = Udp::listen(0).expect("a free port").with_spin(spin);
        let mut got = Vec::new();
        for timeout in [Duration::from_millis(1), Duration::from_millis(30)] {
            let t = Instant::now();
            assert!(
                !link.recv(Some(timeout), &mut got).expect("no error"),
                "nothing was sent"
            );
            let waited = t.elapsed();
            assert!(
                waited >= timeout,
                "spin {spin:?}: waited {waited:?} < {timeout:?}"
            );
            // Generous: a loaded machine may wake the thread late.
            assert!(
                waited < timeout + Duration::from_millis(500),
                "spin {spin:?}: waited {waited:?} for {timeout:?}"
            );
        }
    }
}

#[test]
fn a_polling_receive_takes_what_arrives_while_it_polls_and_after() {
    // Sent 1 ms into a 50 ms poll, then 100 ms into the blocking wait that
    // follows a 5 ms poll: both arrive.
    for (spin, after) in [
        (Duration::from_millis(50), Duration::from_millis(1)),
        (Duration::from_millis(5), Duration::from_millis(100)),
    ] {
        let mut controller = Udp::listen(0).expect("a free port").with_spin(spin);
        let port = controller.local_port().expect("bound");
        let sender = thread::spawn(move || {
            let mut plant = Udp::connect(port).expect("a socket");
            thread::sleep(after);
            plant.send(&[Frame::f64(0x101, 1.5)]).expect("sends");
        });
        let mut got = Vec::new();
        assert!(
            controller
                .recv(Some(Duration::from_secs(10)), &mut got)
                .expect("receives"),
            "spin {spin:?}, sent after {after:?}"
        );
        assert_eq!(got, vec![Frame::f64(0x101, 1.5)]);
        sender.join().expect("the sender");
    }
}

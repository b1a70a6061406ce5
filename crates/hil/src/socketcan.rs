//! SocketCAN transport (Linux, cargo feature `socketcan`): each unit's
//! frames written one by one to a CAN interface (`can0`, `vcan0`), read
//! back frame by frame until the unit is whole
//! ([`crate::frame::unit_complete`]).
//!
//! Its test needs a CAN or virtual CAN interface (`ip link add dev vcan0
//! type vcan && ip link set up vcan0`, which needs the `vcan` kernel
//! module): this machine and CI have none, so that test is behind the
//! feature and ignored unless `ANTISLIP_VCAN` names an interface.

use std::io;
use std::time::{Duration, Instant};

use socketcan::{CanFrame, CanSocket, EmbeddedFrame, Frame as _, Socket, StandardId};

use crate::frame::{Frame, unit_complete};
use crate::transport::Transport;

/// A raw CAN socket on one interface.
#[derive(Debug)]
pub struct SocketCan {
    socket: CanSocket,
}

impl SocketCan {
    /// Opens `interface` (e.g. `vcan0`).
    ///
    /// # Errors
    /// The operating system's (no such interface, no CAN support).
    pub fn open(interface: &str) -> io::Result<Self> {
        Ok(Self {
            socket: CanSocket::open(interface)?,
        })
    }
}

impl Transport for SocketCan {
    fn send(&mut self, frames: &[Frame]) -> io::Result<()> {
        for f in frames {
            let id = StandardId::new(f.id).ok_or_else(|| {
                io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!("identifier 0x{:X} is out of range: [0, 0x7FF]", f.id),
                )
            })?;
            let frame = CanFrame::new(id, &f.data[..usize::from(f.dlc.min(8))])
                .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "DLC over 8"))?;
            self.socket.write_frame(&frame)?;
        }
        Ok(())
    }

    fn recv(&mut self, timeout: Option<Duration>, out: &mut Vec<Frame>) -> io::Result<bool> {
        out.clear();
        let deadline = timeout.map(|t| Instant::now() + t);
        while !unit_complete(out) {
            let frame = match deadline {
                Some(d) => {
                    let Some(left) = d.checked_duration_since(Instant::now()) else {
                        return Ok(false);
                    };
                    match self
                        .socket
                        .read_frame_timeout(left.max(Duration::from_micros(1)))
                    {
                        Ok(f) => f,
                        Err(e)
                            if matches!(
                                e.kind(),
                                io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                            ) =>
                        {
                            return Ok(false);
                        }
                        Err(e) => return Err(e),
                    }
                }
                None => self.socket.read_frame()?,
            };
            let id = frame.raw_id();
            if frame.is_extended() || frame.is_remote_frame() || id > 0x7FF {
                // Not the bench's: another node's traffic on a shared bus.
                continue;
            }
            let mut data = [0u8; 8];
            let bytes = frame.data();
            data[..bytes.len()].copy_from_slice(bytes);
            out.push(Frame {
                id: id as u16,
                dlc: bytes.len() as u8,
                data,
            });
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{Command, Sense};

    /// A sense unit and a command unit through a real (virtual) CAN
    /// interface named by `ANTISLIP_VCAN`: what is read is what was sent.
    #[test]
    #[ignore = "needs a vcan interface: ANTISLIP_VCAN=vcan0 cargo test -p antislip-hil --features socketcan -- --ignored"]
    fn units_cross_a_vcan_interface() {
        let iface = std::env::var("ANTISLIP_VCAN").unwrap_or_else(|_| "vcan0".into());
        let mut tx = SocketCan::open(&iface).expect("the vcan interface");
        let mut rx = SocketCan::open(&iface).expect("the vcan interface");
        let mut frames = Vec::new();
        let mut input = antislip_car::CarInput::<f64>::default();
        input.wheel_speeds_rad_s[..4].copy_from_slice(&[1.0, 2.0, f64::NAN, 4.0]);
        Sense {
            seq: 3,
            axles: 4,
            input,
        }
        .encode(&mut frames)
        .expect("valid");
        tx.send(&frames).expect("sent");
        let mut got = Vec::new();
        assert!(
            rx.recv(Some(Duration::from_secs(1)), &mut got)
                .expect("read")
        );
        assert_eq!(got, frames);
        frames.clear();
        Command {
            axles: 4,
            ..Command::default()
        }
        .encode(&mut frames)
        .expect("valid");
        tx.send(&frames).expect("sent");
        assert!(
            rx.recv(Some(Duration::from_secs(1)), &mut got)
                .expect("read")
        );
        assert_eq!(got, frames);
    }
}

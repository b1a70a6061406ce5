//! How a period's frames travel: one UDP datagram per period on
//! 127.0.0.1 (the default), each frame in Linux's 16-byte `struct
//! can_frame` layout, so a datagram is what a SocketCAN socket would read
//! frame by frame; or [`Loopback`], a direct call into a [`crate::Ecu`] in
//! the same process (the in-process comparison run).

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use crate::frame::Frame;

/// The bytes one frame takes in a datagram (Linux `struct can_frame`:
/// can_id u32 little-endian, len u8, 3 bytes padding, 8 data bytes).
pub const WIRE_FRAME_BYTES: usize = 16;
/// The largest datagram: 64 frames.
pub const MAX_DATAGRAM_BYTES: usize = 64 * WIRE_FRAME_BYTES;

/// A link that carries one period's frames at a time.
pub trait Transport {
    /// Sends one period's frames as one unit (one datagram).
    ///
    /// # Errors
    /// The operating system's.
    fn send(&mut self, frames: &[Frame]) -> io::Result<()>;

    /// Waits at most `timeout` (`None`: for ever) for the next unit of
    /// frames, replacing `out`'s contents; `Ok(false)` on timeout.
    ///
    /// # Errors
    /// The operating system's, or a malformed datagram
    /// (`io::ErrorKind::InvalidData`).
    fn recv(&mut self, timeout: Option<Duration>, out: &mut Vec<Frame>) -> io::Result<bool>;
}

/// Appends `frames` in the wire layout to `out`.
pub fn pack(frames: &[Frame], out: &mut Vec<u8>) {
    for f in frames {
        out.extend_from_slice(&u32::from(f.id).to_le_bytes());
        out.push(f.dlc);
        out.extend_from_slice(&[0, 0, 0]);
        out.extend_from_slice(&f.data);
    }
}

/// The frames of a datagram, replacing `out`'s contents.
///
/// # Errors
/// `InvalidData` naming the first problem: a length that is not a multiple
/// of 16, an extended or out-of-range identifier, a DLC over 8.
pub fn unpack(bytes: &[u8], out: &mut Vec<Frame>) -> io::Result<()> {
    out.clear();
    if !bytes.len().is_multiple_of(WIRE_FRAME_BYTES) {
        return Err(invalid(format!(
            "datagram of {} bytes is not a whole number of {WIRE_FRAME_BYTES}-byte frames",
            bytes.len()
        )));
    }
    for (k, chunk) in bytes.chunks_exact(WIRE_FRAME_BYTES).enumerate() {
        let id = u32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        let dlc = chunk[4];
        if id > 0x7FF {
            return Err(invalid(format!(
                "frame {k}: identifier 0x{id:X} is out of range: [0, 0x7FF] (standard 11-bit frames only)"
            )));
        }
        if dlc > 8 {
            return Err(invalid(format!(
                "frame {k} (0x{id:03X}): DLC {dlc} is out of range: [0, 8]"
            )));
        }
        let mut data = [0u8; 8];
        data.copy_from_slice(&chunk[8..16]);
        out.push(Frame {
            id: id as u16,
            dlc,
            data,
        });
    }
    Ok(())
}

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, message)
}

/// UDP on the loopback interface, one datagram per period.
#[derive(Debug)]
pub struct Udp {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    buffer: Vec<u8>,
}

impl Udp {
    /// The controller's side: listens on 127.0.0.1:`port` (0: any free
    /// port, see [`Udp::local_port`]) and answers whoever sent last.
    ///
    /// # Errors
    /// The operating system's (e.g. the port is taken).
    pub fn listen(port: u16) -> io::Result<Self> {
        let socket = UdpSocket::bind(("127.0.0.1", port))?;
        Ok(Self {
            socket,
            peer: None,
            buffer: Vec::with_capacity(MAX_DATAGRAM_BYTES),
        })
    }

    /// The plant's side: a free local port, sending to 127.0.0.1:`port`.
    ///
    /// # Errors
    /// The operating system's.
    pub fn connect(port: u16) -> io::Result<Self> {
        let socket = UdpSocket::bind(("127.0.0.1", 0))?;
        let peer: SocketAddr = ([127, 0, 0, 1], port).into();
        socket.connect(peer)?;
        Ok(Self {
            socket,
            peer: Some(peer),
            buffer: Vec::with_capacity(MAX_DATAGRAM_BYTES),
        })
    }

    /// The local port.
    ///
    /// # Errors
    /// The operating system's.
    pub fn local_port(&self) -> io::Result<u16> {
        Ok(self.socket.local_addr()?.port())
    }
}

impl Transport for Udp {
    fn send(&mut self, frames: &[Frame]) -> io::Result<()> {
        let Some(peer) = self.peer else {
            return Err(io::Error::new(
                io::ErrorKind::NotConnected,
                "nothing received yet: no peer to answer",
            ));
        };
        self.buffer.clear();
        pack(frames, &mut self.buffer);
        self.socket.send_to(&self.buffer, peer)?;
        Ok(())
    }

    fn recv(&mut self, timeout: Option<Duration>, out: &mut Vec<Frame>) -> io::Result<bool> {
        // A zero timeout means "block" to std: wait at least 1 µs instead.
        let timeout = timeout.map(|t| t.max(Duration::from_micros(1)));
        self.socket.set_read_timeout(timeout)?;
        self.buffer.resize(MAX_DATAGRAM_BYTES, 0);
        match self.socket.recv_from(&mut self.buffer) {
            Ok((len, from)) => {
                self.peer = Some(from);
                unpack(&self.buffer[..len], out)?;
                Ok(true)
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                Ok(false)
            }
            // Linux reports an earlier datagram to a closed port this way.
            Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => Ok(false),
            Err(e) => Err(e),
        }
    }
}

/// A controller in this process: what is sent is handed to the
/// [`crate::Ecu`] at once and its reply is the next thing received.
#[derive(Debug)]
pub struct Loopback {
    ecu: crate::Ecu,
    reply: Vec<Frame>,
    pending: bool,
}

impl Loopback {
    /// The link to `ecu`.
    pub fn new(ecu: crate::Ecu) -> Self {
        Self {
            ecu,
            reply: Vec::new(),
            pending: false,
        }
    }
}

impl Transport for Loopback {
    fn send(&mut self, frames: &[Frame]) -> io::Result<()> {
        self.reply.clear();
        let handled = self
            .ecu
            .handle(frames, &mut self.reply)
            .map_err(|e| invalid(e.to_string()))?;
        self.pending = matches!(handled, crate::Handled::Replied);
        Ok(())
    }

    fn recv(&mut self, _timeout: Option<Duration>, out: &mut Vec<Frame>) -> io::Result<bool> {
        if !std::mem::take(&mut self.pending) {
            return Ok(false);
        }
        out.clear();
        out.extend_from_slice(&self.reply);
        Ok(true)
    }
}

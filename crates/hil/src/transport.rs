//! How a period's frames travel: one UDP datagram per period on
//! 127.0.0.1 (the default), each frame in Linux's 16-byte `struct
//! can_frame` layout, so a datagram is what a SocketCAN socket would read
//! frame by frame; or [`Loopback`], a direct call into a [`crate::Ecu`] in
//! the same process (the in-process comparison run).

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use crate::frame::Frame;

/// The bytes one frame takes in a datagram (Linux `struct can_frame`:
/// can_id u32 little-endian, len u8, 3 bytes padding, 8 data bytes).
pub const WIRE_FRAME_BYTES: usize = 16;
/// The largest datagram: 128 frames (an eight-axle car's reply with every
/// estimate is 86; a larger datagram would be cut short by the receive).
pub const MAX_DATAGRAM_BYTES: usize = 128 * WIRE_FRAME_BYTES;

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

/// The most [`Udp::recv`] polls the socket without blocking before it
/// blocks in the kernel: 200 µs, about a period's work on either side of
/// a lock-step bench, so that a reply is taken the moment it lands instead
/// of after a thread wake-up (≈ 50 µs per period on a loaded machine: 2–3 s
/// over a 45 s stop). The budget adapts: it halves after each poll that
/// came up empty (down to none: a plain blocking receive, what an
/// oversubscribed machine needs, where the poll only burns the processor
/// the peer is waiting for) and doubles after each that caught its
/// datagram; at none it probes again every [`PROBE_EVERY`] receives.
pub const DEFAULT_SPIN: Duration = Duration::from_micros(200);

/// How many blocking receives pass, once the adaptive poll budget has
/// fallen to none, before it tries a poll again.
pub const PROBE_EVERY: u32 = 256;

/// The smallest poll budget worth its clock reads; below it, none.
const MIN_SPIN: Duration = Duration::from_micros(2);

/// UDP on the loopback interface, one datagram per period.
#[derive(Debug)]
pub struct Udp {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    buffer: Vec<u8>,
    /// The non-blocking poll's largest budget per receive.
    spin: Duration,
    /// Its current (adaptive) budget.
    budget: Duration,
    /// Blocking receives since the budget fell to none.
    unpolled: u32,
    /// The socket's mode as last set: non-blocking, and the read timeout
    /// (each change is a system call: made only when it changes).
    nonblocking: bool,
    read_timeout: Option<Option<Duration>>,
}

impl Udp {
    /// The controller's side: listens on 127.0.0.1:`port` (0: any free
    /// port, see [`Udp::local_port`]) and answers whoever sent last.
    ///
    /// # Errors
    /// The operating system's (e.g. the port is taken).
    pub fn listen(port: u16) -> io::Result<Self> {
        let socket = UdpSocket::bind(("127.0.0.1", port))?;
        Ok(Self::new(socket, None))
    }

    fn new(socket: UdpSocket, peer: Option<SocketAddr>) -> Self {
        Self {
            socket,
            peer,
            buffer: Vec::with_capacity(MAX_DATAGRAM_BYTES),
            spin: DEFAULT_SPIN,
            budget: DEFAULT_SPIN,
            unpolled: 0,
            nonblocking: false,
            read_timeout: None,
        }
    }

    /// Sets the most a receive polls without blocking before it blocks
    /// (default [`DEFAULT_SPIN`], adaptive below it; zero: block at once,
    /// waking up on the datagram's arrival as a plain blocking socket
    /// does).
    #[must_use]
    pub fn with_spin(mut self, spin: Duration) -> Self {
        self.spin = spin;
        self.budget = spin;
        self
    }

    /// The plant's side: a free local port, sending to 127.0.0.1:`port`.
    ///
    /// # Errors
    /// The operating system's.
    pub fn connect(port: u16) -> io::Result<Self> {
        let socket = UdpSocket::bind(("127.0.0.1", 0))?;
        let peer: SocketAddr = ([127, 0, 0, 1], port).into();
        socket.connect(peer)?;
        Ok(Self::new(socket, Some(peer)))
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
        self.buffer.resize(MAX_DATAGRAM_BYTES, 0);
        let started = Instant::now();
        // Poll first: a datagram that lands within the budget is taken
        // without the scheduler's wake-up latency.
        if self.budget.is_zero() && !self.spin.is_zero() {
            self.unpolled += 1;
            if self.unpolled >= PROBE_EVERY {
                self.unpolled = 0;
                self.budget = (self.spin / 8).max(MIN_SPIN);
            }
        }
        let spin = timeout.map_or(self.budget, |t| t.min(self.budget));
        if !spin.is_zero() {
            self.set_nonblocking(true)?;
            loop {
                if let Some(got) = self.take(out)? {
                    self.budget = (self.budget * 2).min(self.spin);
                    return Ok(got);
                }
                if started.elapsed() >= spin {
                    break;
                }
                std::hint::spin_loop();
            }
            self.budget /= 2;
            if self.budget < MIN_SPIN {
                self.budget = Duration::ZERO;
            }
        }
        // Then block for what is left of the timeout.
        let left = match timeout {
            None => None,
            Some(t) => match t.checked_sub(started.elapsed()) {
                Some(left) if !left.is_zero() => Some(left),
                // The poll tried at least once.
                _ if !spin.is_zero() => return Ok(false),
                _ => Some(Duration::ZERO),
            },
        };
        self.set_nonblocking(false)?;
        // A zero timeout means "block" to std: wait at least 1 µs instead.
        let left = left.map(|t| t.max(Duration::from_micros(1)));
        if self.read_timeout != Some(left) {
            self.socket.set_read_timeout(left)?;
            self.read_timeout = Some(left);
        }
        Ok(self.take(out)?.unwrap_or(false))
    }
}

impl Udp {
    fn set_nonblocking(&mut self, on: bool) -> io::Result<()> {
        if self.nonblocking != on {
            self.socket.set_nonblocking(on)?;
            self.nonblocking = on;
        }
        Ok(())
    }

    /// One receive in the socket's current mode: `Some(true)` a datagram
    /// (unpacked into `out`), `Some(false)` nothing to wait for (an
    /// earlier datagram to a closed port), `None` nothing yet (would block
    /// or timed out).
    fn take(&mut self, out: &mut Vec<Frame>) -> io::Result<Option<bool>> {
        match self.socket.recv_from(&mut self.buffer) {
            Ok((len, from)) => {
                self.peer = Some(from);
                unpack(&self.buffer[..len], out)?;
                Ok(Some(true))
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                Ok(None)
            }
            // Linux reports an earlier datagram to a closed port this way.
            Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => Ok(Some(false)),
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

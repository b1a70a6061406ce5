//! The frame map (`docs/hil-frames.md`): classic CAN frames, standard
//! 11-bit identifiers, at most 8 data bytes, integers little-endian, every
//! physical value an IEEE-754 binary64 (`f64::to_le_bytes`) in SI units so
//! that the bench is bit-exact: a value decoded is the value encoded, to
//! the bit (NaN payloads included).
//!
//! Per control period k the plant sends a [`Sense`] (a sync frame with the
//! sequence counter k, then the readings) and the controller answers with
//! a [`Command`] (a sync frame echoing k, the status frame, the torque
//! commands, then its diagnostics). The demand travels on its own slow
//! frame ([`DEMAND_BASE`]), cyclic every [`DEMAND_CYCLE_S`] and on change.

use antislip_car::{BrakeDemand, CarHealth, CarInput, MAX_AXLES};

/// One classic CAN frame: an 11-bit identifier and up to 8 data bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Frame {
    /// The standard identifier, 0..=0x7FF (lower wins arbitration).
    pub id: u16,
    /// The data length code, 0..=8.
    pub dlc: u8,
    /// The data bytes (the first `dlc` are meaningful, the rest 0).
    pub data: [u8; 8],
}

impl Frame {
    /// A frame carrying `value` \[its signal's SI unit\] as 8 little-endian
    /// binary64 bytes.
    pub fn f64(id: u16, value: f64) -> Self {
        Self {
            id,
            dlc: 8,
            data: value.to_le_bytes(),
        }
    }

    /// The binary64 value of an 8-byte frame.
    ///
    /// # Errors
    /// [`FrameError::Length`] when the frame does not carry 8 bytes.
    pub fn as_f64(&self) -> Result<f64, FrameError> {
        if self.dlc != 8 {
            return Err(FrameError::Length {
                id: self.id,
                dlc: self.dlc,
                expected: 8,
            });
        }
        Ok(f64::from_le_bytes(self.data))
    }
}

/// Plant → controller: the sense sync frame, first of a period: bytes 0–3
/// the sequence counter k (u32), 4 the axle count, 5 the present bits
/// ([`PRESENT_ACCELEROMETER`] …), 6 the applied-torque mask (bit i: axle
/// i's applied torque follows), 7 reserved (0).
pub const SENSE_SYNC: u16 = 0x100;
/// Plant → controller: t \[s\], the period's time on the brake control's
/// clock.
pub const TIME: u16 = 0x101;
/// Plant → controller: a_m \[m/s²\], the accelerometer (when present).
pub const ACCELEROMETER: u16 = 0x102;
/// Plant → controller: the ground-speed sensor \[m/s\] (when present).
pub const GROUND_SPEED: u16 = 0x103;
/// Plant → controller: the measured vehicle speed \[m/s\] a car without a
/// reference-speed estimator reads (when present).
pub const VEHICLE_SPEED: u16 = 0x104;
/// Plant → controller: tan θ \[–\], the gradient the brake control is told
/// (when present).
pub const GRADIENT: u16 = 0x105;
/// Plant → controller: W \[N\], the curve resistance the brake control is
/// told.
pub const CURVE_RESISTANCE: u16 = 0x106;
/// Plant → controller: ω̃_i \[rad/s\], axle i's tacho, at `WHEEL_SPEED_BASE + i`.
pub const WHEEL_SPEED_BASE: u16 = 0x110;
/// Plant → controller: T_b,i \[N·m\], axle i's applied brake torque as
/// measured from its cylinder pressure, at `APPLIED_TORQUE_BASE + i`.
pub const APPLIED_TORQUE_BASE: u16 = 0x120;
/// Plant → controller, slow frame: the brake demand, its kind in the
/// identifier (`DEMAND_BASE + kind`: 0 released, 1 maximum, 2 axle torque
/// \[N·m\], 3 force \[N\], 4 deceleration \[m/s²\]), its value in the payload
/// (0 for released and maximum).
pub const DEMAND_BASE: u16 = 0x300;
/// Plant → controller: the end of the run (no data): the controller exits.
pub const END: u16 = 0x7F0;
/// Plant → controller, before period 0: are you there (no data)?
pub const PING: u16 = 0x7F1;
/// Controller → plant: the answer to [`PING`] (no data).
pub const PONG: u16 = 0x7F2;
/// The demand frame's cycle \[s\] (it is also sent whenever it changes).
pub const DEMAND_CYCLE_S: f64 = 0.048;

/// Controller → plant: the command sync frame, first of a reply: bytes
/// 0–3 the echoed sequence counter (u32), 4 the axle count, 5 flags (bit 0:
/// a speed bound follows; bit 1: a [`CALIBRATING`] frame follows), 6 the fallback mask (bit i: axle i's controller
/// fell back this period), 7 the estimate mask (bit i: axle i's estimate
/// frames follow, with [`ESTIMATE_SYNC`]).
pub const COMMAND_SYNC: u16 = 0x080;
/// Controller → plant: the status frame, the car's health bits
/// ([`CarHealth`]): bytes 0–5 the masks tacho_faults, frozen_tachos,
/// released, fallback, failsafe, cut_out (bit i = axle i), 6–7 the
/// reference-speed estimator's health (u16).
pub const STATUS: u16 = 0x081;
/// Controller → plant: v̂ \[m/s\], the speed the units were given.
pub const SPEED_ESTIMATE: u16 = 0x082;
/// Controller → plant: v̄ \[m/s\], the estimator's upper bound of v (when
/// flagged).
pub const SPEED_BOUND: u16 = 0x083;
/// Controller → plant, when flagged (some axle's wheel-diameter calibration
/// is learning this period): DLC 1, byte 0 the mask `CarHealth::calibrating`
/// (bit i = axle i). Left out while no axle learns (a car without the
/// calibration never sends it).
pub const CALIBRATING: u16 = 0x085;
/// Controller → plant: T_cmd,i \[N·m\], at `TORQUE_COMMAND_BASE + i`.
pub const TORQUE_COMMAND_BASE: u16 = 0x090;
/// Controller → plant: T_demand,i \[N·m\], what the demand asked of axle i,
/// at `DEMAND_TORQUE_BASE + i`.
pub const DEMAND_TORQUE_BASE: u16 = 0x0A0;
/// Controller → plant, diagnostic: v_s,ref,i \[m/s\], the reference slip
/// axle i's law tracked (for the tracking metrics), at
/// `REFERENCE_SLIP_BASE + i`.
pub const REFERENCE_SLIP_BASE: u16 = 0x0B0;

/// Controller → plant, diagnostic, in a reply with estimates: byte 0 the
/// estimation-period mask (bit i: axle i's estimator had its turn this
/// period), byte 1 the rejected-count mask (bit i: axle i's
/// [`REJECTED_BASE`] frame follows), 2–7 reserved (0).
pub const ESTIMATE_SYNC: u16 = 0x084;
/// Controller → plant, diagnostic: v̂_s*,i \[m/s\], axle i's estimated
/// optimal slip, at `OPTIMUM_BASE + i`.
pub const OPTIMUM_BASE: u16 = 0x0C0;
/// Controller → plant, diagnostic: μ̂*_i \[–\], axle i's estimated peak
/// adhesion, at `PEAK_MU_BASE + i`.
pub const PEAK_MU_BASE: u16 = 0x0C8;
/// Controller → plant, diagnostic: axle i's estimated curve β̂ (eq. (4)):
/// c1 \[–\] at `PARAMETER_BASE + i`, c2 \[–\] at `PARAMETER_BASE + 8 + i`,
/// a \[s/m\] at `+ 16 + i`, b \[s/m\] at `+ 24 + i`.
pub const PARAMETER_BASE: u16 = 0x0D0;
/// Controller → plant, diagnostic: axle i's RLS rejected samples so far
/// (u64), at `REJECTED_BASE + i`, when its RLS ran this period.
pub const REJECTED_BASE: u16 = 0x0F0;

/// Present bit: an accelerometer frame follows.
pub const PRESENT_ACCELEROMETER: u8 = 1 << 0;
/// Present bit: a ground-speed frame follows.
pub const PRESENT_GROUND_SPEED: u8 = 1 << 1;
/// Present bit: a vehicle-speed frame follows.
pub const PRESENT_VEHICLE_SPEED: u8 = 1 << 2;
/// Present bit: a gradient frame follows.
pub const PRESENT_GRADIENT: u8 = 1 << 3;

/// Why frames could not be decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// A frame's data length is not the map's.
    Length {
        /// The frame's identifier.
        id: u16,
        /// Its data length code.
        dlc: u8,
        /// The map's.
        expected: u8,
    },
    /// The period's sync frame is missing (or is not the first frame).
    NoSync {
        /// The sync identifier looked for.
        expected: u16,
    },
    /// The axle count is outside 1..=MAX_AXLES.
    Axles {
        /// The count given.
        axles: u8,
    },
    /// A frame the sync frame announced is missing.
    Missing {
        /// Its identifier.
        id: u16,
    },
    /// A brake demand kind the map has no frame for.
    Demand,
    /// A frame that is not in the map (or not announced), or twice.
    Unexpected {
        /// Its identifier.
        id: u16,
    },
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            FrameError::Length { id, dlc, expected } => {
                write!(
                    f,
                    "frame 0x{id:03X}: {dlc} data bytes, the map has {expected}"
                )
            }
            FrameError::NoSync { expected } => {
                write!(
                    f,
                    "the period's frames do not start with sync frame 0x{expected:03X}"
                )
            }
            FrameError::Axles { axles } => {
                write!(f, "axle count {axles} is out of range: [1, {MAX_AXLES}]")
            }
            FrameError::Demand => f.write_str("the brake demand's kind has no frame in the map"),
            FrameError::Missing { id } => write!(f, "announced frame 0x{id:03X} is missing"),
            FrameError::Unexpected { id } => {
                write!(
                    f,
                    "frame 0x{id:03X} is not expected here (not in the map, not announced, or repeated)"
                )
            }
        }
    }
}

impl std::error::Error for FrameError {}

/// What the plant sends each control period: the sequence counter and
/// what the car's WSP electronics reads ([`CarInput`]; its `demand` is
/// carried by the slow demand frame, see [`demand_frame`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sense {
    /// k: the control period's sequence counter (wraps at 2³²).
    pub seq: u32,
    /// The car's axle count, 1..=MAX_AXLES.
    pub axles: u8,
    /// The readings (`demand` not encoded by [`Sense::encode`]).
    pub input: CarInput<f64>,
}

/// What the controller answers for period k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// The sequence counter of the sense frames this answers.
    pub seq: u32,
    /// The car's axle count, 1..=MAX_AXLES.
    pub axles: u8,
    /// The car's health bits.
    pub health: CarHealth,
    /// v̂ \[m/s\]: the speed the units were given.
    pub speed_m_s: f64,
    /// v̄ \[m/s\]: the estimator's upper bound, when it has one.
    pub speed_bound_m_s: Option<f64>,
    /// T_cmd,i \[N·m\].
    pub torque_commands_n_m: [f64; MAX_AXLES],
    /// T_demand,i \[N·m\].
    pub demand_torques_n_m: [f64; MAX_AXLES],
    /// v_s,ref,i \[m/s\]: each axle's tracked reference slip (diagnostic).
    pub reference_slip_m_s: [f64; MAX_AXLES],
    /// Bit i: axle i's controller fell back this period.
    pub fallback: u8,
    /// Each axle's adhesion estimate, when the reply carries it (on its
    /// estimation periods and whenever it changed since the last reply
    /// that carried it).
    pub estimates: [Option<AxleEstimate>; MAX_AXLES],
}

/// One axle's adhesion estimate in a reply (diagnostic frames).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxleEstimate {
    /// This period was the estimator's turn.
    pub estimation_period: bool,
    /// v̂_s* \[m/s\]: the estimated optimal slip velocity.
    pub optimum_m_s: f64,
    /// μ̂* \[–\]: the estimated peak adhesion.
    pub peak_mu: f64,
    /// β̂ = \[c1 \[–\], c2 \[–\], a \[s/m\], b \[s/m\]\] (eq. (4)).
    pub parameters: [f64; 4],
    /// The RLS's rejected samples so far, when it ran this period.
    pub rejected_samples: Option<u64>,
}

impl Default for Command {
    /// Period 0, one axle, everything 0 (no brake).
    fn default() -> Self {
        Self {
            seq: 0,
            axles: 1,
            health: CarHealth::default(),
            speed_m_s: 0.0,
            speed_bound_m_s: None,
            torque_commands_n_m: [0.0; MAX_AXLES],
            demand_torques_n_m: [0.0; MAX_AXLES],
            reference_slip_m_s: [0.0; MAX_AXLES],
            fallback: 0,
            estimates: [None; MAX_AXLES],
        }
    }
}

fn check_axles(axles: u8) -> Result<usize, FrameError> {
    if axles == 0 || usize::from(axles) > MAX_AXLES {
        return Err(FrameError::Axles { axles });
    }
    Ok(usize::from(axles))
}

fn sync(id: u16, seq: u32, axles: u8, b5: u8, b6: u8) -> Frame {
    let mut data = [0u8; 8];
    data[..4].copy_from_slice(&seq.to_le_bytes());
    data[4] = axles;
    data[5] = b5;
    data[6] = b6;
    Frame { id, dlc: 8, data }
}

/// Walks a period's frames after the sync frame, each announced one taken
/// once, in any order.
struct Cursor<'f> {
    rest: &'f [Frame],
}

impl Cursor<'_> {
    /// The value of frame `id`.
    fn value(&self, id: u16) -> Result<f64, FrameError> {
        let mut found = None;
        for frame in self.rest.iter().filter(|f| f.id == id) {
            if found.is_some() {
                return Err(FrameError::Unexpected { id });
            }
            found = Some(frame.as_f64()?);
        }
        found.ok_or(FrameError::Missing { id })
    }
}

fn decode_sync(frames: &[Frame], id: u16) -> Result<(u32, usize, [u8; 8]), FrameError> {
    let first = frames
        .first()
        .filter(|f| f.id == id)
        .ok_or(FrameError::NoSync { expected: id })?;
    if first.dlc != 8 {
        return Err(FrameError::Length {
            id,
            dlc: first.dlc,
            expected: 8,
        });
    }
    let d = first.data;
    let seq = u32::from_le_bytes([d[0], d[1], d[2], d[3]]);
    Ok((seq, check_axles(d[4])?, d))
}

/// Every frame of `frames[1..]` must be one of `allowed` (each id once is
/// checked by the cursor).
fn only(frames: &[Frame], allowed: &[u16]) -> Result<(), FrameError> {
    match frames[1..].iter().find(|f| !allowed.contains(&f.id)) {
        Some(f) => Err(FrameError::Unexpected { id: f.id }),
        None => Ok(()),
    }
}

fn flagged(value: Option<f64>, bit: u8) -> u8 {
    if value.is_some() { bit } else { 0 }
}

fn axle_id(base: u16, i: usize) -> u16 {
    // i < MAX_AXLES = 8: the identifiers stay in their block.
    base + i as u16
}

impl Sense {
    /// The period's frames, sync first, appended to `out` (`demand` not
    /// included: see [`demand_frame`]).
    ///
    /// # Errors
    /// [`FrameError::Axles`] for an axle count outside 1..=MAX_AXLES.
    pub fn encode(&self, out: &mut Vec<Frame>) -> Result<(), FrameError> {
        let n = check_axles(self.axles)?;
        let s = &self.input;
        let present = flagged(s.acceleration_m_s2, PRESENT_ACCELEROMETER)
            | flagged(s.ground_speed_m_s, PRESENT_GROUND_SPEED)
            | flagged(s.vehicle_speed_m_s, PRESENT_VEHICLE_SPEED)
            | flagged(s.gradient, PRESENT_GRADIENT);
        let applied = (0..n)
            .filter(|&i| s.applied_torques_n_m[i].is_some())
            .fold(0u8, |m, i| m | (1 << i));
        out.push(sync(SENSE_SYNC, self.seq, self.axles, present, applied));
        out.push(Frame::f64(TIME, s.time_s));
        for (id, value) in [
            (ACCELEROMETER, s.acceleration_m_s2),
            (GROUND_SPEED, s.ground_speed_m_s),
            (VEHICLE_SPEED, s.vehicle_speed_m_s),
            (GRADIENT, s.gradient),
        ] {
            if let Some(v) = value {
                out.push(Frame::f64(id, v));
            }
        }
        out.push(Frame::f64(CURVE_RESISTANCE, s.curve_resistance_n));
        for i in 0..n {
            out.push(Frame::f64(
                axle_id(WHEEL_SPEED_BASE, i),
                s.wheel_speeds_rad_s[i],
            ));
        }
        for i in 0..n {
            if let Some(t) = s.applied_torques_n_m[i] {
                out.push(Frame::f64(axle_id(APPLIED_TORQUE_BASE, i), t));
            }
        }
        Ok(())
    }

    /// Decodes one period's sense frames (sync first; the demand, which
    /// they do not carry, set to `demand`).
    ///
    /// # Errors
    /// The first [`FrameError`] found: no sync, a missing, repeated,
    /// unannounced or unknown frame, a wrong length.
    pub fn decode(frames: &[Frame], demand: BrakeDemand<f64>) -> Result<Self, FrameError> {
        let (seq, n, d) = decode_sync(frames, SENSE_SYNC)?;
        let (present, applied) = (d[5], d[6]);
        if present & !0x0F != 0 || u16::from(applied) >> n != 0 {
            return Err(FrameError::Unexpected { id: SENSE_SYNC });
        }
        let mut allowed = vec![TIME, CURVE_RESISTANCE];
        for (bit, id) in [
            (PRESENT_ACCELEROMETER, ACCELEROMETER),
            (PRESENT_GROUND_SPEED, GROUND_SPEED),
            (PRESENT_VEHICLE_SPEED, VEHICLE_SPEED),
            (PRESENT_GRADIENT, GRADIENT),
        ] {
            if present & bit != 0 {
                allowed.push(id);
            }
        }
        for i in 0..n {
            allowed.push(axle_id(WHEEL_SPEED_BASE, i));
            if applied & (1 << i) != 0 {
                allowed.push(axle_id(APPLIED_TORQUE_BASE, i));
            }
        }
        only(frames, &allowed)?;
        let c = Cursor { rest: &frames[1..] };
        let opt = |bit: u8, id: u16| -> Result<Option<f64>, FrameError> {
            if present & bit != 0 {
                c.value(id).map(Some)
            } else {
                Ok(None)
            }
        };
        let mut input = CarInput::<f64> {
            time_s: c.value(TIME)?,
            acceleration_m_s2: opt(PRESENT_ACCELEROMETER, ACCELEROMETER)?,
            ground_speed_m_s: opt(PRESENT_GROUND_SPEED, GROUND_SPEED)?,
            vehicle_speed_m_s: opt(PRESENT_VEHICLE_SPEED, VEHICLE_SPEED)?,
            gradient: opt(PRESENT_GRADIENT, GRADIENT)?,
            curve_resistance_n: c.value(CURVE_RESISTANCE)?,
            demand,
            ..CarInput::default()
        };
        for i in 0..n {
            input.wheel_speeds_rad_s[i] = c.value(axle_id(WHEEL_SPEED_BASE, i))?;
            if applied & (1 << i) != 0 {
                input.applied_torques_n_m[i] = Some(c.value(axle_id(APPLIED_TORQUE_BASE, i))?);
            }
        }
        Ok(Self {
            seq,
            axles: n as u8,
            input,
        })
    }
}

/// The slow demand frame for `demand`.
///
/// # Errors
/// [`FrameError::Demand`] for a demand kind the map has no frame for.
pub fn demand_frame(demand: BrakeDemand<f64>) -> Result<Frame, FrameError> {
    let (kind, value) = match demand {
        BrakeDemand::Released => (0, 0.0),
        BrakeDemand::Maximum => (1, 0.0),
        BrakeDemand::AxleTorque(t) => (2, t),
        BrakeDemand::Force(f) => (3, f),
        BrakeDemand::Deceleration(a) => (4, a),
        _ => return Err(FrameError::Demand),
    };
    Ok(Frame::f64(DEMAND_BASE + kind, value))
}

/// The demand a demand frame carries, `None` for a frame that is not one.
///
/// # Errors
/// [`FrameError::Length`] for a demand frame without 8 bytes.
pub fn decode_demand(frame: &Frame) -> Result<Option<BrakeDemand<f64>>, FrameError> {
    if !(DEMAND_BASE..=DEMAND_BASE + 4).contains(&frame.id) {
        return Ok(None);
    }
    let v = frame.as_f64()?;
    Ok(Some(match frame.id - DEMAND_BASE {
        0 => BrakeDemand::Released,
        1 => BrakeDemand::Maximum,
        2 => BrakeDemand::AxleTorque(v),
        3 => BrakeDemand::Force(v),
        _ => BrakeDemand::Deceleration(v),
    }))
}

impl Command {
    /// The reply's frames, sync first, appended to `out`.
    ///
    /// # Errors
    /// [`FrameError::Axles`] for an axle count outside 1..=MAX_AXLES.
    pub fn encode(&self, out: &mut Vec<Frame>) -> Result<(), FrameError> {
        let n = check_axles(self.axles)?;
        let calibrating = self.health.calibrating;
        let flags = flagged(self.speed_bound_m_s, 1) | if calibrating != 0 { 2 } else { 0 };
        let mask = |f: &dyn Fn(&AxleEstimate) -> bool| {
            (0..n)
                .filter(|&i| self.estimates[i].as_ref().is_some_and(f))
                .fold(0u8, |m, i| m | (1 << i))
        };
        let estimates = mask(&|_| true);
        let mut frame = sync(COMMAND_SYNC, self.seq, self.axles, flags, self.fallback);
        frame.data[7] = estimates;
        out.push(frame);
        let h = self.health;
        let speed = h.speed.to_le_bytes();
        out.push(Frame {
            id: STATUS,
            dlc: 8,
            data: [
                h.tacho_faults,
                h.frozen_tachos,
                h.released,
                h.fallback,
                h.failsafe,
                h.cut_out,
                speed[0],
                speed[1],
            ],
        });
        out.push(Frame::f64(SPEED_ESTIMATE, self.speed_m_s));
        if let Some(b) = self.speed_bound_m_s {
            out.push(Frame::f64(SPEED_BOUND, b));
        }
        if calibrating != 0 {
            let mut data = [0; 8];
            data[0] = calibrating;
            out.push(Frame {
                id: CALIBRATING,
                dlc: 1,
                data,
            });
        }
        for (base, values) in [
            (TORQUE_COMMAND_BASE, &self.torque_commands_n_m),
            (DEMAND_TORQUE_BASE, &self.demand_torques_n_m),
            (REFERENCE_SLIP_BASE, &self.reference_slip_m_s),
        ] {
            for (i, v) in values.iter().enumerate().take(n) {
                out.push(Frame::f64(axle_id(base, i), *v));
            }
        }
        if estimates != 0 {
            let mut data = [0u8; 8];
            data[0] = mask(&|e| e.estimation_period);
            data[1] = mask(&|e| e.rejected_samples.is_some());
            out.push(Frame {
                id: ESTIMATE_SYNC,
                dlc: 8,
                data,
            });
            for (i, e) in self.estimates.iter().enumerate().take(n) {
                let Some(e) = e else { continue };
                out.push(Frame::f64(axle_id(OPTIMUM_BASE, i), e.optimum_m_s));
                out.push(Frame::f64(axle_id(PEAK_MU_BASE, i), e.peak_mu));
                for (j, p) in e.parameters.iter().enumerate() {
                    out.push(Frame::f64(axle_id(PARAMETER_BASE + 8 * j as u16, i), *p));
                }
                if let Some(r) = e.rejected_samples {
                    out.push(Frame {
                        id: axle_id(REJECTED_BASE, i),
                        dlc: 8,
                        data: r.to_le_bytes(),
                    });
                }
            }
        }
        Ok(())
    }

    /// Decodes one reply's frames (sync first).
    ///
    /// # Errors
    /// The first [`FrameError`] found.
    pub fn decode(frames: &[Frame]) -> Result<Self, FrameError> {
        let (seq, n, d) = decode_sync(frames, COMMAND_SYNC)?;
        let (bound, calibrating) = (d[5] & 1 != 0, d[5] & 2 != 0);
        let (fallback, estimates) = (d[6], d[7]);
        if d[5] & !3 != 0 || u16::from(fallback) >> n != 0 || u16::from(estimates) >> n != 0 {
            return Err(FrameError::Unexpected { id: COMMAND_SYNC });
        }
        let mut allowed = vec![STATUS, SPEED_ESTIMATE];
        if bound {
            allowed.push(SPEED_BOUND);
        }
        if calibrating {
            allowed.push(CALIBRATING);
        }
        for base in [TORQUE_COMMAND_BASE, DEMAND_TORQUE_BASE, REFERENCE_SLIP_BASE] {
            allowed.extend((0..n).map(|i| axle_id(base, i)));
        }
        let (mut periods, mut rejected) = (0u8, 0u8);
        if estimates != 0 {
            let e = frames[1..]
                .iter()
                .find(|f| f.id == ESTIMATE_SYNC)
                .ok_or(FrameError::Missing { id: ESTIMATE_SYNC })?;
            if e.dlc != 8 {
                return Err(FrameError::Length {
                    id: ESTIMATE_SYNC,
                    dlc: e.dlc,
                    expected: 8,
                });
            }
            (periods, rejected) = (e.data[0], e.data[1]);
            if (periods | rejected) & !estimates != 0 || e.data[2..].iter().any(|&b| b != 0) {
                return Err(FrameError::Unexpected { id: ESTIMATE_SYNC });
            }
            allowed.push(ESTIMATE_SYNC);
            for i in (0..n).filter(|&i| estimates & (1 << i) != 0) {
                allowed.push(axle_id(OPTIMUM_BASE, i));
                allowed.push(axle_id(PEAK_MU_BASE, i));
                allowed.extend((0..4).map(|j| axle_id(PARAMETER_BASE + 8 * j, i)));
                if rejected & (1 << i) != 0 {
                    allowed.push(axle_id(REJECTED_BASE, i));
                }
            }
        }
        only(frames, &allowed)?;
        if frames[1..].iter().filter(|f| f.id == ESTIMATE_SYNC).count() > 1 {
            return Err(FrameError::Unexpected { id: ESTIMATE_SYNC });
        }
        let status = frames[1..]
            .iter()
            .find(|f| f.id == STATUS)
            .ok_or(FrameError::Missing { id: STATUS })?;
        if status.dlc != 8 {
            return Err(FrameError::Length {
                id: STATUS,
                dlc: status.dlc,
                expected: 8,
            });
        }
        let s = status.data;
        let c = Cursor { rest: &frames[1..] };
        let mut command = Command {
            seq,
            axles: n as u8,
            health: CarHealth {
                tacho_faults: s[0],
                frozen_tachos: s[1],
                released: s[2],
                fallback: s[3],
                failsafe: s[4],
                cut_out: s[5],
                speed: u16::from_le_bytes([s[6], s[7]]),
                calibrating: if calibrating {
                    let f = frames[1..]
                        .iter()
                        .find(|f| f.id == CALIBRATING)
                        .ok_or(FrameError::Missing { id: CALIBRATING })?;
                    if f.dlc != 1 || f.data[0] == 0 || u16::from(f.data[0]) >> n != 0 {
                        return Err(FrameError::Unexpected { id: CALIBRATING });
                    }
                    f.data[0]
                } else {
                    0
                },
            },
            speed_m_s: c.value(SPEED_ESTIMATE)?,
            speed_bound_m_s: if bound {
                Some(c.value(SPEED_BOUND)?)
            } else {
                None
            },
            fallback,
            ..Command::default()
        };
        for i in 0..n {
            command.torque_commands_n_m[i] = c.value(axle_id(TORQUE_COMMAND_BASE, i))?;
            command.demand_torques_n_m[i] = c.value(axle_id(DEMAND_TORQUE_BASE, i))?;
            command.reference_slip_m_s[i] = c.value(axle_id(REFERENCE_SLIP_BASE, i))?;
            if estimates & (1 << i) == 0 {
                continue;
            }
            let mut parameters = [0.0; 4];
            for (j, p) in parameters.iter_mut().enumerate() {
                *p = c.value(axle_id(PARAMETER_BASE + 8 * j as u16, i))?;
            }
            let rejected_samples = if rejected & (1 << i) != 0 {
                let id = axle_id(REJECTED_BASE, i);
                let f = frames[1..]
                    .iter()
                    .find(|f| f.id == id)
                    .ok_or(FrameError::Missing { id })?;
                if f.dlc != 8 {
                    return Err(FrameError::Length {
                        id,
                        dlc: f.dlc,
                        expected: 8,
                    });
                }
                if frames[1..].iter().filter(|f| f.id == id).count() > 1 {
                    return Err(FrameError::Unexpected { id });
                }
                Some(u64::from_le_bytes(f.data))
            } else {
                None
            };
            command.estimates[i] = Some(AxleEstimate {
                estimation_period: periods & (1 << i) != 0,
                optimum_m_s: c.value(axle_id(OPTIMUM_BASE, i))?,
                peak_mu: c.value(axle_id(PEAK_MU_BASE, i))?,
                parameters,
                rejected_samples,
            });
        }
        Ok(command)
    }
}

/// Bits of one classic CAN data frame with a standard 11-bit identifier and
/// `dlc` data bytes on the wire, worst-case bit stuffing included, plus
/// the 3-bit interframe space: 47 + 8·dlc + ⌊(34 + 8·dlc − 1)/4⌋ (Davis,
/// Burns, Bril, Lukkien 2007, "Controller Area Network (CAN) schedulability
/// analysis: refuted, revisited and revised", eq. (2) with g = 34); 135
/// for 8 bytes.
pub fn worst_case_frame_bits(dlc: u8) -> u32 {
    let n = u32::from(dlc.min(8));
    47 + 8 * n + (34 + 8 * n - 1) / 4
}

/// The bus load \[–\] (1 = the bus full) of `frames` each `period_s`
/// \[s\] at `bitrate_bit_s` \[bit/s\], worst-case stuffing.
pub fn bus_load(frames: &[Frame], period_s: f64, bitrate_bit_s: f64) -> f64 {
    let bits: u32 = frames.iter().map(|f| worst_case_frame_bits(f.dlc)).sum();
    f64::from(bits) / period_s / bitrate_bit_s
}

/// Whether `frames` (in arrival order, as a CAN socket reads them) make
/// one whole unit: a single slow or control frame (demand, ping, pong,
/// end), or a sync frame and everything it announces. A unit that can
/// never complete (an unknown first frame, a malformed announcement) also
/// counts as whole: its decoder then says what is wrong.
pub fn unit_complete(frames: &[Frame]) -> bool {
    let Some(first) = frames.first() else {
        return false;
    };
    match first.id {
        SENSE_SYNC => !matches!(
            Sense::decode(frames, BrakeDemand::Released),
            Err(FrameError::Missing { .. })
        ),
        COMMAND_SYNC => !matches!(Command::decode(frames), Err(FrameError::Missing { .. })),
        _ => true,
    }
}

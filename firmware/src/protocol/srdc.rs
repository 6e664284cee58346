//! SRDC → SRC: status (one per scan) and acknowledgements (of every SRC frame except an
//! accepted position command, which the status acknowledges by `last_position_seq`).

use super::wire::{Reader, Writer};
use super::{ErrorCode, Message, Mode, Rejected};
use crate::image::JACKS;
use crate::interlocks::Interlocks;

/// Type byte of [`SrdcMessage::Status`].
pub const TYPE_STATUS: u8 = 0x80;
/// Type byte of [`SrdcMessage::Ack`].
pub const TYPE_ACK: u8 = 0x81;
/// Bytes of a status body (PROTOCOL.md's status table; `write_body` checks its room for
/// them once).
pub const STATUS_BODY: usize = 113;
/// Bytes of an acknowledgement body: acked seq u16, acked type u8, result u8.
pub const ACK_BODY: usize = 4;

bitflags::bitflags! {
    /// Bits of [`Status::flags`]. Bits not named here are reserved and sent as 0.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
    pub struct StatusFlags: u16 {
        /// The controller has an elevation estimate (at least one good sample since start).
        const ELEVATION_VALID = 1 << 0;
        /// The estimate includes extrapolation by the measured elevation rate.
        const ELEVATION_EXTRAPOLATED = 1 << 1;
        /// No good elevation sample for the stale timeout: table offsets are frozen.
        const ELEVATION_STALE = 1 << 2;
        /// The active offset table was downloaded (clear: the built-in table from the settings).
        const TABLE_DOWNLOADED = 1 << 3;
        /// A table download is in progress (begun, not yet committed).
        const TABLE_LOADING = 1 << 4;
        /// No valid position command within the SRC timeout: holding position.
        const SRC_TIMEOUT = 1 << 5;
        /// At least one drive is enabled.
        const DRIVES_ENABLED = 1 << 6;
        /// At least one brake is released.
        const BRAKES_RELEASED = 1 << 7;
        /// Every jack is inside its deadband around its target.
        const IN_POSITION = 1 << 8;
        /// The rotation axis is at its target within the rotation accuracy.
        const ROTATION_IN_POSITION = 1 << 9;
        /// A position command was accepted since start: `last_position_seq` is valid.
        const POSITION_ACCEPTED = 1 << 10;
        /// The settings in force were downloaded (clear: the built-in defaults, e.g. after a
        /// restart; the SRC downloads them again).
        const SETTINGS_DOWNLOADED = 1 << 11;
        /// A settings download is in progress (begun, not yet committed).
        const SETTINGS_LOADING = 1 << 12;
    }
}

#[cfg(feature = "defmt")]
impl defmt::Format for StatusFlags {
    fn format(&self, f: defmt::Formatter<'_>) {
        defmt::write!(f, "StatusFlags({=u16:#x})", self.bits());
    }
}

/// The controller's status report.
///
/// Positions and errors in nanometres, angles in micro-degrees, times in microseconds; values
/// beyond the i32 range saturate (see [`crate::units::wire`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Status {
    /// Operating mode.
    pub mode: Mode,
    /// Status flags.
    pub flags: StatusFlags,
    /// Interlocks whose trip condition is present now.
    pub active_interlocks: Interlocks,
    /// Interlocks latched and awaiting a fault acknowledge.
    pub latched_interlocks: Interlocks,
    /// Measured jack positions, [`crate::image::Jack`] order \[nm].
    pub jack_position_nm: [i32; JACKS],
    /// Following errors, target − measured, [`crate::image::Jack`] order \[nm].
    pub jack_error_nm: [i32; JACKS],
    /// Overall subreflector x from the jack positions \[nm].
    pub pose_x_nm: i32,
    /// Overall subreflector y \[nm].
    pub pose_y_nm: i32,
    /// Overall subreflector z \[nm].
    pub pose_z_nm: i32,
    /// Measured rotation angle \[µdeg].
    pub rotation_udeg: i32,
    /// Rotation target − measured \[µdeg].
    pub rotation_error_udeg: i32,
    /// Selected feed cone 1..=3, or 0 when the rotation target is a free angle.
    pub feed: u8,
    /// Elevation the offsets were computed for this scan \[µdeg].
    pub elevation_udeg: i32,
    /// Points in the active offset table.
    pub table_points: u8,
    /// CRC-32/ISO-HDLC of the active offset table (same definition as the download's).
    pub table_crc: u32,
    /// Shortest scan execution time since start \[µs].
    pub exec_min_us: u32,
    /// Longest scan execution time since start \[µs].
    pub exec_max_us: u32,
    /// Mean scan execution time \[µs].
    pub exec_mean_us: u32,
    /// Scans that overran the 20 ms period.
    pub overrun_count: u32,
    /// Last SRC sequence number the decoder accepted (any message type, also one the
    /// controller then refused).
    pub last_src_seq: u16,
    /// Sequence number of the last position command accepted and applied (valid with
    /// [`StatusFlags::POSITION_ACCEPTED`]): the implicit acknowledgement of position commands.
    pub last_position_seq: u16,
    /// Refused SRC frames since start (wrapping).
    pub src_rx_errors: u16,
    /// Refused elevation frames since start (wrapping).
    pub asc_rx_errors: u16,
}

/// Acknowledgement of one SRC frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Ack {
    /// Sequence number of the acknowledged frame (0 if it failed framing or CRC).
    pub acked_seq: u16,
    /// Type byte of the acknowledged frame (0 if it failed framing or CRC).
    pub acked_type: u8,
    /// Accepted, or why not (wire: 0 or the [`ErrorCode`] value).
    pub result: Result<(), ErrorCode>,
}

impl Ack {
    /// The acknowledgement of an accepted frame.
    pub const fn accepted(acked_seq: u16, acked_type: u8) -> Self {
        Self {
            acked_seq,
            acked_type,
            result: Ok(()),
        }
    }

    /// The acknowledgement of a frame the decoder refused.
    pub const fn rejected(r: &Rejected) -> Self {
        Self {
            acked_seq: r.seq,
            acked_type: r.msg_type,
            result: Err(r.code),
        }
    }
}

/// Everything the SRDC sends to the SRC.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SrdcMessage {
    /// 0x80: status.
    Status(Status),
    /// 0x81: acknowledgement.
    Ack(Ack),
}

impl Message for SrdcMessage {
    fn msg_type(&self) -> u8 {
        match self {
            SrdcMessage::Status(_) => TYPE_STATUS,
            SrdcMessage::Ack(_) => TYPE_ACK,
        }
    }

    fn parse(msg_type: u8, body: &[u8]) -> Result<Self, ErrorCode> {
        let mut r = Reader::new(body);
        match msg_type {
            TYPE_STATUS => {
                let mode = Mode::from_wire(r.u8()?).ok_or(ErrorCode::FieldOutOfRange)?;
                let flag_bits = r.u16()?;
                let active_interlocks = Interlocks::from_bits_retain(r.u32()?);
                let latched_interlocks = Interlocks::from_bits_retain(r.u32()?);
                let mut jack_position_nm = [0i32; JACKS];
                for p in &mut jack_position_nm {
                    *p = r.i32()?;
                }
                let mut jack_error_nm = [0i32; JACKS];
                for e in &mut jack_error_nm {
                    *e = r.i32()?;
                }
                let status = Status {
                    mode,
                    flags: StatusFlags::from_bits_retain(flag_bits),
                    active_interlocks,
                    latched_interlocks,
                    jack_position_nm,
                    jack_error_nm,
                    pose_x_nm: r.i32()?,
                    pose_y_nm: r.i32()?,
                    pose_z_nm: r.i32()?,
                    rotation_udeg: r.i32()?,
                    rotation_error_udeg: r.i32()?,
                    feed: r.u8()?,
                    elevation_udeg: r.i32()?,
                    table_points: r.u8()?,
                    table_crc: r.u32()?,
                    exec_min_us: r.u32()?,
                    exec_max_us: r.u32()?,
                    exec_mean_us: r.u32()?,
                    overrun_count: r.u32()?,
                    last_src_seq: r.u16()?,
                    last_position_seq: r.u16()?,
                    src_rx_errors: r.u16()?,
                    asc_rx_errors: r.u16()?,
                };
                r.finish()?;
                if StatusFlags::from_bits(flag_bits).is_none() || status.feed > 3 {
                    return Err(ErrorCode::FieldOutOfRange);
                }
                Ok(SrdcMessage::Status(status))
            }
            TYPE_ACK => {
                let acked_seq = r.u16()?;
                let acked_type = r.u8()?;
                let code = r.u8()?;
                r.finish()?;
                let result = match code {
                    0 => Ok(()),
                    c => Err(ErrorCode::from_code(c).ok_or(ErrorCode::FieldOutOfRange)?),
                };
                Ok(SrdcMessage::Ack(Ack {
                    acked_seq,
                    acked_type,
                    result,
                }))
            }
            _ => Err(ErrorCode::UnknownType),
        }
    }

    fn max_body(&self) -> usize {
        match self {
            // The fields of `write_body`, PROTOCOL.md's status table.
            SrdcMessage::Status(_) => STATUS_BODY,
            SrdcMessage::Ack(_) => ACK_BODY,
        }
    }

    fn write_body(&self, w: &mut Writer<'_>) -> Result<(), ErrorCode> {
        match self {
            SrdcMessage::Status(s) => {
                if !w.room_for(STATUS_BODY) {
                    return Err(ErrorCode::BufferFull);
                }
                w.u8(s.mode as u8)?;
                w.u16(s.flags.bits())?;
                w.u32(s.active_interlocks.bits())?;
                w.u32(s.latched_interlocks.bits())?;
                for p in s.jack_position_nm {
                    w.i32(p)?;
                }
                for e in s.jack_error_nm {
                    w.i32(e)?;
                }
                w.i32(s.pose_x_nm)?;
                w.i32(s.pose_y_nm)?;
                w.i32(s.pose_z_nm)?;
                w.i32(s.rotation_udeg)?;
                w.i32(s.rotation_error_udeg)?;
                w.u8(s.feed)?;
                w.i32(s.elevation_udeg)?;
                w.u8(s.table_points)?;
                w.u32(s.table_crc)?;
                w.u32(s.exec_min_us)?;
                w.u32(s.exec_max_us)?;
                w.u32(s.exec_mean_us)?;
                w.u32(s.overrun_count)?;
                w.u16(s.last_src_seq)?;
                w.u16(s.last_position_seq)?;
                w.u16(s.src_rx_errors)?;
                w.u16(s.asc_rx_errors)
            }
            SrdcMessage::Ack(a) => {
                if !w.room_for(ACK_BODY) {
                    return Err(ErrorCode::BufferFull);
                }
                w.u16(a.acked_seq)?;
                w.u8(a.acked_type)?;
                w.u8(match a.result {
                    Ok(()) => 0,
                    Err(e) => e.code(),
                })
            }
        }
    }
}

//! SRC → SRDC messages (50 Hz position commands and the requests around them).

use super::wire::{Reader, Writer};
use super::{ErrorCode, Message, Mode};
use crate::image::Jack;
use crate::interlocks::Interlocks;
use crate::settings::wire::SETTINGS_LAYOUT;
use crate::table::{TablePoint, TABLE_MAX_POINTS};

/// Type byte of [`SrcMessage::Position`].
pub const TYPE_POSITION: u8 = 0x01;
/// Type byte of [`SrcMessage::ModeRequest`].
pub const TYPE_MODE_REQUEST: u8 = 0x02;
/// Type byte of [`SrcMessage::FaultAck`].
pub const TYPE_FAULT_ACK: u8 = 0x03;
/// Type byte of [`SrcMessage::Jog`].
pub const TYPE_JOG: u8 = 0x04;
/// Type byte of [`TableMessage::Begin`].
pub const TYPE_TABLE_BEGIN: u8 = 0x10;
/// Type byte of [`TableMessage::Chunk`].
pub const TYPE_TABLE_CHUNK: u8 = 0x11;
/// Type byte of [`TableMessage::Commit`].
pub const TYPE_TABLE_COMMIT: u8 = 0x12;
/// Type byte of [`SettingsMessage::Begin`].
pub const TYPE_SETTINGS_BEGIN: u8 = 0x30;
/// Type byte of [`SettingsMessage::Chunk`].
pub const TYPE_SETTINGS_CHUNK: u8 = 0x31;
/// Type byte of [`SettingsMessage::Commit`].
pub const TYPE_SETTINGS_COMMIT: u8 = 0x32;
/// Most words in one settings chunk (4 bytes each): 62 words are 8 chunks.
pub const SETTINGS_CHUNK_WORDS: usize = 8;

/// Most points in one table chunk (12 bytes each). Small on purpose: a chunk is decoded,
/// converted, validated and CRC'd in the scan that receives it, about 230 target instructions
/// per point, so it bounds the worst scan (PROTOCOL.md §8); a 91-point table is 46 chunks.
pub const CHUNK_POINTS: usize = 2;
/// Rotation angles are `0 ≤ angle < 360 deg` \[µdeg].
pub const ROTATION_ANGLE_MAX_UDEG: i32 = 360_000_000;
/// Jog speed range: ±1000 ‰ of the axis' maximum speed.
pub const JOG_SPEED_MAX_PERMILLE: i16 = 1000;

/// One of the three feed cones the subreflector can face (1, 2 or 3 on the wire).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FeedCone(u8);

impl FeedCone {
    /// The feed cone with wire number `n` (1..=3).
    pub const fn new(n: u8) -> Option<FeedCone> {
        if n >= 1 && n <= 3 {
            Some(FeedCone(n))
        } else {
            None
        }
    }

    /// The wire number, 1..=3.
    pub const fn number(self) -> u8 {
        self.0
    }

    /// Index into a three-entry settings array, 0..=2.
    pub const fn index(self) -> usize {
        self.0.saturating_sub(1) as usize
    }
}

/// What the rotation axis should do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum RotationCommand {
    /// Face this feed cone (its angle comes from the controller's settings).
    Feed(FeedCone),
    /// Go to this angle, `0 ≤ angle < 360 deg` \[µdeg].
    AngleUdeg(i32),
}

/// The 50 Hz position command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PositionCommand {
    /// Subreflector x \[nm].
    pub x_nm: i32,
    /// Subreflector y \[nm] (in auto mode the table's y offset is added by the controller).
    pub y_nm: i32,
    /// Subreflector z \[nm] (in auto mode the table's z offset is added by the controller).
    pub z_nm: i32,
    /// Rotation about z.
    pub rotation: RotationCommand,
}

/// Acknowledge latched faults.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FaultAck {
    /// Latched interlocks to clear (all or nothing, see [`crate::interlocks`]); on the wire a
    /// `u32`, reserved bits included (`0xFFFF_FFFF`: all, [`FaultAck::ALL`]).
    pub interlock_mask: Interlocks,
}

impl FaultAck {
    /// Acknowledge everything latched: mask `0xFFFF_FFFF`.
    pub const ALL: Self = Self {
        interlock_mask: Interlocks::from_bits_retain(u32::MAX),
    };
}

/// The axis a jog moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum JogAxis {
    /// One linear jack (wire 0..=5 in [`Jack`] order).
    Jack(Jack),
    /// The rotation axis (wire 6).
    Rotation,
}

/// Manual-mode jog: move one axis at a fraction of its maximum speed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Jog {
    /// The axis.
    pub axis: JogAxis,
    /// Speed, −1000..=1000 ‰ of the axis' maximum speed (0 stops).
    pub speed_permille: i16,
}

/// Up to [`CHUNK_POINTS`] consecutive table points.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableChunk {
    /// Index of the first point in the table (0-based).
    pub first_index: u16,
    /// The points, 1..=[`CHUNK_POINTS`] of them.
    pub points: heapless::Vec<TablePoint, CHUNK_POINTS>,
}

/// Offset-table download, in three steps (see [`crate::table::TableStore`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TableMessage {
    /// Start a download (discards any download in progress).
    Begin {
        /// Points that will follow, 1..=91.
        point_count: u16,
        /// CRC-32/ISO-HDLC over all points' 12-byte wire encodings in index order.
        table_crc: u32,
    },
    /// The next points.
    Chunk(TableChunk),
    /// Validate the whole table and make it active.
    Commit,
}

/// Controller-settings download, in three steps (see [`crate::settings::download`]); the words
/// are those of [`crate::settings::wire`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SettingsMessage {
    /// Start a download (discards any download in progress). On the wire the layout number
    /// comes first; only [`SETTINGS_LAYOUT`] is accepted.
    Begin {
        /// CRC-32/ISO-HDLC over all words' little-endian bytes in index order.
        crc: u32,
    },
    /// The next words.
    Chunk {
        /// Index of the first word (0-based).
        first_index: u16,
        /// The words, 1..=[`SETTINGS_CHUNK_WORDS`] of them.
        words: heapless::Vec<i32, SETTINGS_CHUNK_WORDS>,
    },
    /// Validate the whole set and, in `off`, make it the controller's settings.
    Commit,
}

/// Everything the SRC sends to the SRDC.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SrcMessage {
    /// 0x01: position command.
    Position(PositionCommand),
    /// 0x02: mode request (off, standby, manual, auto; fault cannot be requested).
    ModeRequest(Mode),
    /// 0x03: fault acknowledge.
    FaultAck(FaultAck),
    /// 0x04: jog (manual mode).
    Jog(Jog),
    /// 0x10-0x12: offset-table download.
    Table(TableMessage),
    /// 0x30-0x32: controller-settings download.
    Settings(SettingsMessage),
}

fn jack_from_wire(v: u8) -> Option<Jack> {
    Jack::ALL
        .iter()
        .copied()
        .find(|j| j.index() == usize::from(v))
}

fn parse_point(r: &mut Reader<'_>) -> Result<TablePoint, ErrorCode> {
    Ok(TablePoint {
        elevation_udeg: r.i32()?,
        y_nm: r.i32()?,
        z_nm: r.i32()?,
    })
}

impl Message for SrcMessage {
    fn msg_type(&self) -> u8 {
        match self {
            SrcMessage::Position(_) => TYPE_POSITION,
            SrcMessage::ModeRequest(_) => TYPE_MODE_REQUEST,
            SrcMessage::FaultAck(_) => TYPE_FAULT_ACK,
            SrcMessage::Jog(_) => TYPE_JOG,
            SrcMessage::Table(TableMessage::Begin { .. }) => TYPE_TABLE_BEGIN,
            SrcMessage::Table(TableMessage::Chunk(_)) => TYPE_TABLE_CHUNK,
            SrcMessage::Table(TableMessage::Commit) => TYPE_TABLE_COMMIT,
            SrcMessage::Settings(SettingsMessage::Begin { .. }) => TYPE_SETTINGS_BEGIN,
            SrcMessage::Settings(SettingsMessage::Chunk { .. }) => TYPE_SETTINGS_CHUNK,
            SrcMessage::Settings(SettingsMessage::Commit) => TYPE_SETTINGS_COMMIT,
        }
    }

    fn parse(msg_type: u8, body: &[u8]) -> Result<Self, ErrorCode> {
        let mut r = Reader::new(body);
        let msg = match msg_type {
            TYPE_POSITION => {
                let x_nm = r.i32()?;
                let y_nm = r.i32()?;
                let z_nm = r.i32()?;
                let feed = r.u8()?;
                let angle_udeg = r.i32()?;
                r.finish()?;
                let rotation = match feed {
                    0 if (0..ROTATION_ANGLE_MAX_UDEG).contains(&angle_udeg) => {
                        RotationCommand::AngleUdeg(angle_udeg)
                    }
                    n => match FeedCone::new(n) {
                        Some(cone) if angle_udeg == 0 => RotationCommand::Feed(cone),
                        _ => return Err(ErrorCode::FieldOutOfRange),
                    },
                };
                SrcMessage::Position(PositionCommand {
                    x_nm,
                    y_nm,
                    z_nm,
                    rotation,
                })
            }
            TYPE_MODE_REQUEST => {
                let v = r.u8()?;
                r.finish()?;
                match Mode::from_wire(v) {
                    Some(Mode::Fault) | None => return Err(ErrorCode::FieldOutOfRange),
                    Some(mode) => SrcMessage::ModeRequest(mode),
                }
            }
            TYPE_FAULT_ACK => {
                let interlock_mask = Interlocks::from_bits_retain(r.u32()?);
                r.finish()?;
                SrcMessage::FaultAck(FaultAck { interlock_mask })
            }
            TYPE_JOG => {
                let axis = r.u8()?;
                let speed_permille = r.i16()?;
                r.finish()?;
                let axis = match axis {
                    6 => JogAxis::Rotation,
                    v => JogAxis::Jack(jack_from_wire(v).ok_or(ErrorCode::FieldOutOfRange)?),
                };
                if !(-JOG_SPEED_MAX_PERMILLE..=JOG_SPEED_MAX_PERMILLE).contains(&speed_permille) {
                    return Err(ErrorCode::FieldOutOfRange);
                }
                SrcMessage::Jog(Jog {
                    axis,
                    speed_permille,
                })
            }
            TYPE_TABLE_BEGIN => {
                let point_count = r.u16()?;
                let table_crc = r.u32()?;
                r.finish()?;
                if point_count == 0 || usize::from(point_count) > TABLE_MAX_POINTS {
                    return Err(ErrorCode::FieldOutOfRange);
                }
                SrcMessage::Table(TableMessage::Begin {
                    point_count,
                    table_crc,
                })
            }
            TYPE_TABLE_CHUNK => {
                let first_index = r.u16()?;
                let count = r.u8()?;
                if count == 0 || usize::from(count) > CHUNK_POINTS {
                    return Err(ErrorCode::FieldOutOfRange);
                }
                let mut points = heapless::Vec::new();
                for _ in 0..count {
                    points
                        .push(parse_point(&mut r)?)
                        .map_err(|_| ErrorCode::FieldOutOfRange)?;
                }
                r.finish()?;
                SrcMessage::Table(TableMessage::Chunk(TableChunk {
                    first_index,
                    points,
                }))
            }
            TYPE_TABLE_COMMIT => {
                r.finish()?;
                SrcMessage::Table(TableMessage::Commit)
            }
            TYPE_SETTINGS_BEGIN => {
                let layout = r.u16()?;
                let crc = r.u32()?;
                r.finish()?;
                if layout != SETTINGS_LAYOUT {
                    return Err(ErrorCode::FieldOutOfRange);
                }
                SrcMessage::Settings(SettingsMessage::Begin { crc })
            }
            TYPE_SETTINGS_CHUNK => {
                let first_index = r.u16()?;
                let count = r.u8()?;
                if count == 0 || usize::from(count) > SETTINGS_CHUNK_WORDS {
                    return Err(ErrorCode::FieldOutOfRange);
                }
                let mut words = heapless::Vec::new();
                for _ in 0..count {
                    words
                        .push(r.i32()?)
                        .map_err(|_| ErrorCode::FieldOutOfRange)?;
                }
                r.finish()?;
                SrcMessage::Settings(SettingsMessage::Chunk { first_index, words })
            }
            TYPE_SETTINGS_COMMIT => {
                r.finish()?;
                SrcMessage::Settings(SettingsMessage::Commit)
            }
            _ => return Err(ErrorCode::UnknownType),
        };
        Ok(msg)
    }

    fn write_body(&self, w: &mut Writer<'_>) -> Result<(), ErrorCode> {
        match self {
            SrcMessage::Position(c) => {
                w.i32(c.x_nm)?;
                w.i32(c.y_nm)?;
                w.i32(c.z_nm)?;
                match c.rotation {
                    RotationCommand::Feed(cone) => {
                        w.u8(cone.number())?;
                        w.i32(0)
                    }
                    RotationCommand::AngleUdeg(a) => {
                        w.u8(0)?;
                        w.i32(a)
                    }
                }
            }
            SrcMessage::ModeRequest(mode) => w.u8(*mode as u8),
            SrcMessage::FaultAck(a) => w.u32(a.interlock_mask.bits()),
            SrcMessage::Jog(j) => {
                let axis = match j.axis {
                    JogAxis::Jack(jack) => jack as u8,
                    JogAxis::Rotation => 6,
                };
                w.u8(axis)?;
                w.i16(j.speed_permille)
            }
            SrcMessage::Table(TableMessage::Begin {
                point_count,
                table_crc,
            }) => {
                w.u16(*point_count)?;
                w.u32(*table_crc)
            }
            SrcMessage::Table(TableMessage::Chunk(chunk)) => {
                w.u16(chunk.first_index)?;
                w.u8(u8::try_from(chunk.points.len()).map_err(|_| ErrorCode::FieldOutOfRange)?)?;
                for p in &chunk.points {
                    w.bytes(&p.to_wire())?;
                }
                Ok(())
            }
            SrcMessage::Table(TableMessage::Commit) => Ok(()),
            SrcMessage::Settings(SettingsMessage::Begin { crc }) => {
                w.u16(SETTINGS_LAYOUT)?;
                w.u32(*crc)
            }
            SrcMessage::Settings(SettingsMessage::Chunk { first_index, words }) => {
                w.u16(*first_index)?;
                w.u8(u8::try_from(words.len()).map_err(|_| ErrorCode::FieldOutOfRange)?)?;
                for v in words {
                    w.i32(*v)?;
                }
                Ok(())
            }
            SrcMessage::Settings(SettingsMessage::Commit) => Ok(()),
        }
    }
}

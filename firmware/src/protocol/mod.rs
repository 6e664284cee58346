//! The SRDC's wire protocol: the SRC link, the elevation (ASC) link, and status back to the SRC.
//!
//! Byte layout, every message, field, unit, range and error code, with worked example frames:
//! `firmware/PROTOCOL.md` (the unit tests check those examples byte for byte).
//!
//! - Framing ([`frame`]): `0x00, COBS(payload), 0x00`, payload
//!   `[type u8][seq u16 LE][body][CRC-16/IBM-3740 LE]`, at most [`MAX_PAYLOAD`] bytes.
//! - Messages: [`SrcMessage`] (SRC → SRDC), [`AscMessage`] (ASC → SRDC), [`SrdcMessage`]
//!   (SRDC → SRC); all implement [`Message`], which encodes into a caller's buffer.
//! - Receiving: [`Decoder`] (aliases [`SrcDecoder`], [`AscDecoder`], [`SrdcDecoder`]) takes one
//!   byte at a time and yields a [`Received`] message or a [`Rejected`] frame with its
//!   [`ErrorCode`]. It never panics, holds no heap, and is back in step at the next delimiter.
//!   Sequence numbers are checked by a [`SequenceGuard`] per link.
//!
//! Quantities travel as integers in SI-derived units (nanometres, micro-degrees, microseconds);
//! [`crate::units::wire`] converts them to and from the controller's fixed-point units.

mod asc;
mod error;
pub mod frame;
mod seq;
mod src;
mod srdc;
pub mod wire;

use core::marker::PhantomData;

pub use asc::{AscMessage, TYPE_ELEVATION};
pub use error::ErrorCode;
pub use frame::{FRAME_CRC, MAX_BODY, MAX_FRAME, MAX_PAYLOAD};
pub use seq::{SequenceGuard, TxSequence, DEFAULT_RESYNC_AFTER_US, SEQUENCE_WINDOW};
pub use src::{
    FaultAck, FeedCone, Jog, JogAxis, PositionCommand, RotationCommand, SettingsMessage,
    SrcMessage, TableChunk, TableMessage, CHUNK_POINTS, ROTATION_ANGLE_MAX_UDEG,
    SETTINGS_CHUNK_WORDS, TYPE_FAULT_ACK, TYPE_JOG, TYPE_MODE_REQUEST, TYPE_POSITION,
    TYPE_SETTINGS_BEGIN, TYPE_SETTINGS_CHUNK, TYPE_SETTINGS_COMMIT, TYPE_TABLE_BEGIN,
    TYPE_TABLE_CHUNK, TYPE_TABLE_COMMIT,
};
pub use srdc::{Ack, SrdcMessage, Status, StatusFlags, TYPE_ACK, TYPE_STATUS};

use frame::FrameDecoder;
use wire::Writer;

/// Elevation range accepted anywhere in the protocol: 0 to 90 deg \[µdeg].
pub const ELEVATION_MAX_UDEG: i32 = 90_000_000;

/// The controller's operating mode as it travels on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum Mode {
    /// Drives disabled, brakes set.
    Off = 0,
    /// Drives enabled, holding position.
    Standby = 1,
    /// Manual: jog and absolute position commands, no offset table.
    Manual = 2,
    /// Automatic tracking: position command plus the offset table at the antenna elevation.
    Auto = 3,
    /// A latched safety interlock holds the outputs in the safe state until acknowledged.
    /// Reported only; it cannot be requested.
    Fault = 4,
}

impl Mode {
    /// The mode for a wire value (0-4).
    pub fn from_wire(v: u8) -> Option<Mode> {
        match v {
            0 => Some(Mode::Off),
            1 => Some(Mode::Standby),
            2 => Some(Mode::Manual),
            3 => Some(Mode::Auto),
            4 => Some(Mode::Fault),
            _ => None,
        }
    }
}

/// A message of one link direction: its type byte, its body, and the framing around them.
pub trait Message: Sized {
    /// The message type byte.
    fn msg_type(&self) -> u8;

    /// Parses the body of a frame of type `msg_type`; every field range of PROTOCOL.md is
    /// checked here.
    fn parse(msg_type: u8, body: &[u8]) -> Result<Self, ErrorCode>;

    /// Writes the body (little-endian fields).
    fn write_body(&self, w: &mut Writer<'_>) -> Result<(), ErrorCode>;

    /// The most body bytes this message writes: the room a frame opens for it in a transmit
    /// buffer (zeros written where the buffer had no bytes, [`frame`]); a short message
    /// opens a short room.
    fn max_body(&self) -> usize {
        MAX_BODY
    }

    /// Encodes a whole frame (both delimiters) with sequence number `seq` into `out`; returns
    /// its length. [`MAX_FRAME`] bytes always suffice.
    fn encode(&self, seq: u16, out: &mut [u8]) -> Result<usize, ErrorCode> {
        let mut v = heapless::Vec::<u8, MAX_FRAME>::new();
        let len = self.encode_into(seq, &mut v)?;
        out.get_mut(..len)
            .ok_or(ErrorCode::BufferFull)?
            .copy_from_slice(&v);
        Ok(len)
    }

    /// Appends a whole frame to `out`, built in its place (no intermediate buffer); returns its
    /// length.
    /// On [`ErrorCode::BufferFull`] `out` is unchanged.
    fn encode_into<const N: usize>(
        &self,
        seq: u16,
        out: &mut heapless::Vec<u8, N>,
    ) -> Result<usize, ErrorCode> {
        let start = out.len();
        encode_at(self, seq, out.as_mut_view(), start)
    }

    /// Replaces the whole of `out` by one frame (what [`Self::encode_into`] gives in an
    /// emptied `out`, byte for byte), built over the bytes already there: a transmit buffer
    /// that held last scan's frames needs no zeros written first (~120 instructions for
    /// the status). Returns its length; on [`ErrorCode::BufferFull`] `out` is left empty.
    fn encode_replacing<const N: usize>(
        &self,
        seq: u16,
        out: &mut heapless::Vec<u8, N>,
    ) -> Result<usize, ErrorCode> {
        encode_at(self, seq, out.as_mut_view(), 0)
    }
}

/// `m`'s frame written into `out` at `start` ([`frame::encode_frame`]): the one path of
/// [`Message::encode_into`] and [`Message::encode_replacing`].
fn encode_at<M: Message>(
    m: &M,
    seq: u16,
    out: &mut heapless::vec::VecView<u8>,
    start: usize,
) -> Result<usize, ErrorCode> {
    frame::encode_frame(
        m.msg_type(),
        seq,
        m.max_body(),
        |w| m.write_body(w),
        out,
        start,
    )
}

/// A good frame: its sequence number and message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Received<M> {
    /// The frame's sequence number (already accepted by the link's [`SequenceGuard`]).
    pub seq: u16,
    /// The message.
    pub message: M,
}

/// A refused frame, with what an acknowledgement needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Rejected {
    /// The frame's sequence number; 0 when the frame failed framing or CRC (not trustworthy).
    pub seq: u16,
    /// The frame's type byte; 0 (no message has type 0) when the frame failed framing or CRC.
    pub msg_type: u8,
    /// Why it was refused.
    pub code: ErrorCode,
}

/// Streaming receiver of one link: bytes in, messages or rejections out.
#[derive(Debug)]
pub struct Decoder<M> {
    frame: FrameDecoder,
    guard: SequenceGuard,
    _message: PhantomData<fn() -> M>,
}

/// Receiver of the SRC link (in the SRDC).
pub type SrcDecoder = Decoder<SrcMessage>;
/// Receiver of the elevation link from the antenna servo controller (in the SRDC).
pub type AscDecoder = Decoder<AscMessage>;
/// Receiver of the SRDC's status and acknowledgements (in an SRC or a test).
pub type SrdcDecoder = Decoder<SrdcMessage>;

impl<M: Message> Decoder<M> {
    /// A receiver whose sequence guard forgets after `resync_after_us` of silence
    /// (see [`SequenceGuard`]; [`DEFAULT_RESYNC_AFTER_US`] is the documented default).
    pub fn new(resync_after_us: u32) -> Self {
        Self {
            frame: FrameDecoder::new(),
            guard: SequenceGuard::new(resync_after_us),
            _message: PhantomData,
        }
    }

    /// Feeds one received byte, stamped with the scan's clock `now_us` (wrapping µs).
    ///
    /// Returns `None` until a frame ends, then the message or why it was refused. A refused
    /// frame changes nothing but the decoder's own framing state.
    pub fn push(&mut self, byte: u8, now_us: u32) -> Option<Result<Received<M>, Rejected>> {
        self.push_bytes(&[byte], now_us).1
    }

    /// Feeds received bytes up to the end of the next frame: returns how many bytes were used
    /// and, if a frame ended, its message or why it was refused (as [`Self::push`] would
    /// have for its last byte). Call again with the rest. This is the fast path: the framing
    /// state stays in registers over a whole run of bytes.
    pub fn push_bytes(
        &mut self,
        bytes: &[u8],
        now_us: u32,
    ) -> (usize, Option<Result<Received<M>, Rejected>>) {
        let (used, framed) = self.frame.feed(bytes);
        let Some(framed) = framed else {
            return (used, None);
        };
        (
            used,
            Some(
                framed
                    .map_err(|code| Rejected {
                        seq: 0,
                        msg_type: 0,
                        code,
                    })
                    .and_then(|()| {
                        let payload = self.frame.payload();
                        let (msg_type, seq, body) = match payload {
                            [t, s0, s1, body @ ..] => (*t, u16::from_le_bytes([*s0, *s1]), body),
                            _ => {
                                return Err(Rejected {
                                    seq: 0,
                                    msg_type: 0,
                                    code: ErrorCode::BadLength,
                                });
                            }
                        };
                        let reject = |code| Rejected {
                            seq,
                            msg_type,
                            code,
                        };
                        let message = M::parse(msg_type, body).map_err(reject)?;
                        self.guard.check_and_accept(seq, now_us).map_err(reject)?;
                        Ok(Received { seq, message })
                    }),
            ),
        )
    }

    /// The link's sequence guard (last accepted number).
    pub fn sequence(&self) -> &SequenceGuard {
        &self.guard
    }

    /// Forgets the last accepted sequence number (e.g. after the controller declared the link
    /// timed out); the framing state is kept.
    pub fn reset_sequence(&mut self) {
        self.guard.reset();
    }
}

#[cfg(test)]
mod tests;

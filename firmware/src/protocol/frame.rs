//! Framing shared by every link: `0x00, COBS(payload), 0x00`, payload
//! `[type u8][seq u16 LE][body][CRC-16 LE]`.
//!
//! COBS (stuffed in place by [`Writer`] after the CRC, un-stuffed by `FrameDecoder`; the
//! tests check both against the `cobs` crate and a reference) removes every 0x00 from the
//! payload, so 0x00 marks frame boundaries only: after line noise, a lost byte or an oversized
//! frame the decoder is back in step at the next delimiter. The leading delimiter costs a byte
//! per frame and makes the first frame after garbage decodable; back-to-back delimiters are
//! empty frames and are skipped silently.

use crc::{Crc, CRC_16_IBM_3740};

use super::wire::{crc16, Writer};
use super::ErrorCode;

/// Largest decoded payload (type, sequence, body and CRC) any link carries \[bytes].
pub const MAX_PAYLOAD: usize = 128;
/// Header (type u8, sequence u16) plus trailing CRC-16 \[bytes].
pub const OVERHEAD: usize = 5;
/// Largest message body \[bytes].
pub const MAX_BODY: usize = MAX_PAYLOAD - OVERHEAD;
/// COBS code bytes of a payload of at most [`MAX_PAYLOAD`] bytes: one per started block of
/// 254 data bytes (the `cobs` crate's `max_encoding_overhead`; a test checks it against the
/// crate).
const COBS_OVERHEAD: usize = MAX_PAYLOAD.div_ceil(254);
/// Largest frame on the wire, both delimiters included \[bytes].
pub const MAX_FRAME: usize = MAX_PAYLOAD + COBS_OVERHEAD + 2;

/// The frame CRC: CRC-16/IBM-3740 (a.k.a. CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, not
/// reflected, xorout 0; check value 0x29B1 over `"123456789"`), computed over type, sequence
/// and body. Hamming distance 4 for every frame length used here. The codec itself uses the
/// byte-wise table of [`super::wire`] (same CRC, checked against this one in the tests).
pub static FRAME_CRC: Crc<u16> = Crc::<u16>::new(&CRC_16_IBM_3740);

/// Writes one frame (header, body from `write_body`, at most `max_body` bytes, CRC) into
/// `out` at `start` (`out.len()` appends; a smaller `start` writes over the bytes there and
/// drops those after the frame), built in its place (see [`Writer`]). The frame's room is
/// zeroed only where `out` had no bytes yet: the writer sets every byte of the frame, so old
/// bytes need no clearing. Returns the frame length; on [`ErrorCode::BufferFull`] `out` ends
/// at `start`.
pub(crate) fn encode_frame(
    msg_type: u8,
    seq: u16,
    max_body: usize,
    write_body: impl FnOnce(&mut Writer<'_>) -> Result<(), ErrorCode>,
    out: &mut heapless::vec::VecView<u8>,
    start: usize,
) -> Result<usize, ErrorCode> {
    let start = start.min(out.len());
    let room = MAX_FRAME
        .min(max_body.saturating_add(OVERHEAD + COBS_OVERHEAD + 2))
        .min(out.capacity().saturating_sub(start));
    // Within capacity (`room` is bounded by it): cannot fail.
    let _ = out.resize(start.saturating_add(room), 0);
    let len = match out.get_mut(start..) {
        Some(buf) => {
            let mut w = Writer::begin(buf);
            // Field methods only count; `finish` reports a frame that did not fit.
            let _ = w
                .u8(msg_type)
                .and_then(|()| w.u16(seq))
                .and_then(|()| write_body(&mut w));
            w.finish()
        }
        None => Err(ErrorCode::BufferFull),
    };
    out.truncate(start.saturating_add(*len.as_ref().unwrap_or(&0)));
    len
}

/// Byte-wise frame receiver: un-stuffs, bounds the length, checks the CRC.
///
/// Its own COBS state machine, state for state the one of the `cobs` crate's
/// `DecoderState::feed` (idle → code byte → data run → implicit zero or, after a 0xFF block,
/// none → … → delimiter), but with the state in three plain fields and the data byte stored
/// in the same call: the decoder sees every received byte, so its per-byte cost counts in
/// every scan.
#[derive(Debug)]
pub(crate) struct FrameDecoder {
    buf: [u8; MAX_PAYLOAD],
    len: usize,
    overflow: bool,
    /// Between frames: the next non-zero byte is a frame's first code byte.
    idle: bool,
    /// Data bytes still due in the current block.
    left: u8,
    /// The current block's code is 0xFF: no implicit zero after it.
    chain: bool,
}

impl FrameDecoder {
    pub(crate) fn new() -> Self {
        Self {
            buf: [0; MAX_PAYLOAD],
            len: 0,
            overflow: false,
            idle: true,
            left: 0,
            chain: false,
        }
    }

    /// Feeds one byte. `Some(Ok(()))`: a frame with a good CRC is in [`Self::payload`];
    /// `Some(Err(_))`: a frame ended and was dropped; `None`: no frame ended. (Tests; the
    /// decoder uses [`Self::feed`].)
    #[cfg(test)]
    pub(crate) fn push(&mut self, byte: u8) -> Option<Result<(), ErrorCode>> {
        self.feed(&[byte]).1
    }

    /// Feeds bytes until a frame ends: returns how many were used and, if a frame ended with
    /// the last of them, what [`Self::push`] would have returned for it.
    pub(crate) fn feed(&mut self, bytes: &[u8]) -> (usize, Option<Result<(), ErrorCode>>) {
        if self.idle {
            let start = bytes.iter().position(|&b| b != 0).unwrap_or(bytes.len());
            if let Some(frame) = bytes.get(start..) {
                if let Some((n, ended)) = self.whole_frame(frame) {
                    return (start.saturating_add(n), Some(ended));
                }
            }
        }
        self.feed_bytes(bytes)
    }

    /// The fast path of [`Self::feed`]: a frame that starts at `bytes[0]` (a code byte) and
    /// whose closing delimiter is in `bytes` (the usual case: a scan drains whole frames).
    /// Returns the bytes used (the delimiter included) and the frame's result, the same as
    /// byte by byte; `None`, with nothing changed but the buffer's contents, when the frame
    /// is not whole here.
    ///
    /// For a frame of fewer than 254 data bytes (every frame that fits), COBS decodes in
    /// place: the bytes after the first code byte are the payload, except that each further
    /// code byte stands for a 0x00. So one tight loop copies up to the delimiter (beyond the
    /// buffer only the delimiter is looked for), and a walk along the code bytes, one step per
    /// block, puts the zeros in and finds broken stuffing.
    fn whole_frame(&mut self, bytes: &[u8]) -> Option<(usize, Result<(), ErrorCode>)> {
        let (&first, data) = bytes.split_first()?;
        let mut n = 0usize;
        for (slot, &b) in self.buf.iter_mut().zip(data) {
            if b == 0 {
                break;
            }
            *slot = b;
            n = n.wrapping_add(1);
        }
        let rest = data.get(n..).unwrap_or(&[]);
        // `data[n]` is the delimiter, or the buffer is full and the frame over-long.
        let end = if rest.first() == Some(&0) {
            n
        } else {
            n.saturating_add(rest.iter().position(|&b| b == 0)?)
        };
        // Code bytes: `first` at -1, then each at the index the previous one points to.
        let mut at = usize::from(first).wrapping_sub(1);
        while at < end {
            let code = data.get(at).copied().unwrap_or(1);
            if let Some(slot) = self.buf.get_mut(at) {
                *slot = 0;
            }
            // at < end ≤ data.len(), and a code is at most 255: no overflow.
            at = at.wrapping_add(usize::from(code));
        }
        self.idle = true;
        self.left = 0;
        self.chain = false;
        let ended = if at > end {
            // The delimiter came inside a block.
            self.len = 0;
            Err(ErrorCode::BadFraming)
        } else {
            self.overflow = end > MAX_PAYLOAD;
            self.len = end.min(MAX_PAYLOAD);
            self.check()
        };
        Some((end.saturating_add(2), ended))
    }

    /// Byte by byte, [`Self::feed`] for a frame split over feeds: the state lives in locals
    /// (registers) through the loop.
    fn feed_bytes(&mut self, bytes: &[u8]) -> (usize, Option<Result<(), ErrorCode>>) {
        let mut idle = self.idle;
        let mut left = self.left;
        let mut chain = self.chain;
        let mut len = self.len;
        let mut overflow = self.overflow;
        let mut used = 0usize;
        let mut ended = None;
        for &b in bytes {
            used = used.wrapping_add(1);
            if idle {
                if b != 0 {
                    idle = false;
                    len = 0;
                    overflow = false;
                    left = b.wrapping_sub(1);
                    chain = b == 0xFF;
                }
                continue;
            }
            if left > 0 {
                if b == 0 {
                    // A delimiter inside a block.
                    idle = true;
                    len = 0;
                    ended = Some(Err(ErrorCode::BadFraming));
                    break;
                }
                match self.buf.get_mut(len) {
                    Some(slot) => {
                        *slot = b;
                        len = len.wrapping_add(1);
                    }
                    None => overflow = true,
                }
                left = left.wrapping_sub(1);
                continue;
            }
            if b == 0 {
                idle = true;
                ended = Some(Ok(()));
                break;
            }
            if !chain {
                // The zero a block's end stands for (none after a 0xFF block).
                match self.buf.get_mut(len) {
                    Some(slot) => {
                        *slot = 0;
                        len = len.wrapping_add(1);
                    }
                    None => overflow = true,
                }
            }
            left = b.wrapping_sub(1);
            chain = b == 0xFF;
        }
        self.idle = idle;
        self.left = left;
        self.chain = chain;
        self.len = len;
        self.overflow = overflow;
        let ended = match ended {
            Some(Ok(())) => Some(self.check()),
            other => other,
        };
        (used, ended)
    }

    fn check(&mut self) -> Result<(), ErrorCode> {
        if self.overflow {
            self.len = 0;
            return Err(ErrorCode::FrameTooLong);
        }
        let frame = self.buf.get(..self.len).ok_or(ErrorCode::BadLength)?;
        if frame.len() < OVERHEAD {
            self.len = 0;
            return Err(ErrorCode::BadLength);
        }
        let (data, crc) = frame.split_last_chunk::<2>().ok_or(ErrorCode::BadLength)?;
        if crc16(data) != u16::from_le_bytes(*crc) {
            self.len = 0;
            return Err(ErrorCode::BadCrc);
        }
        self.len = self.len.saturating_sub(2);
        Ok(())
    }

    /// Type, sequence and body of the last good frame (CRC stripped).
    pub(crate) fn payload(&self) -> &[u8] {
        self.buf.get(..self.len).unwrap_or(&[])
    }
}

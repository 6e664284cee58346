//! Framing shared by every link: `0x00, COBS(payload), 0x00`, payload
//! `[type u8][seq u16 LE][body][CRC-16 LE]`.
//!
//! COBS (the `cobs` crate's byte-wise [`cobs::DecoderState`]) removes every 0x00 from the
//! payload, so 0x00 marks frame boundaries only: after line noise, a lost byte or an oversized
//! frame the decoder is back in step at the next delimiter. The leading delimiter costs a byte
//! per frame and makes the first frame after garbage decodable; back-to-back delimiters are
//! empty frames and are skipped silently.

use crc::{Crc, CRC_16_IBM_3740};

use super::wire::Writer;
use super::ErrorCode;

/// Largest decoded payload (type, sequence, body and CRC) any link carries [bytes].
pub const MAX_PAYLOAD: usize = 128;
/// Header (type u8, sequence u16) plus trailing CRC-16 [bytes].
pub const OVERHEAD: usize = 5;
/// Largest message body [bytes].
pub const MAX_BODY: usize = MAX_PAYLOAD - OVERHEAD;
/// Largest frame on the wire, both delimiters included [bytes].
pub const MAX_FRAME: usize = cobs::max_encoding_length(MAX_PAYLOAD) + 2;

/// The frame CRC: CRC-16/IBM-3740 (a.k.a. CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, not
/// reflected, xorout 0; check value 0x29B1 over `"123456789"`), computed over type, sequence
/// and body. Hamming distance 4 for every frame length used here.
pub static FRAME_CRC: Crc<u16> = Crc::<u16>::new(&CRC_16_IBM_3740);

/// Builds a payload (header, body, CRC) with `write_body` and frames it into `out`.
/// Returns the frame length; on [`ErrorCode::BufferFull`] `out` holds garbage but the caller
/// has not counted it.
pub(crate) fn encode_frame(
    msg_type: u8,
    seq: u16,
    write_body: impl FnOnce(&mut Writer<'_>) -> Result<(), ErrorCode>,
    out: &mut [u8],
) -> Result<usize, ErrorCode> {
    let mut payload = [0u8; MAX_PAYLOAD];
    let mut w = Writer::new(&mut payload);
    w.u8(msg_type)?;
    w.u16(seq)?;
    write_body(&mut w)?;
    let crc = FRAME_CRC.checksum(w.written());
    w.u16(crc)?;
    let len = w.len();
    let payload = payload.get(..len).ok_or(ErrorCode::BufferFull)?;

    let (first, rest) = out.split_first_mut().ok_or(ErrorCode::BufferFull)?;
    *first = 0;
    let stuffed = cobs::try_encode(payload, rest).map_err(|_| ErrorCode::BufferFull)?;
    *rest.get_mut(stuffed).ok_or(ErrorCode::BufferFull)? = 0;
    Ok(stuffed.saturating_add(2))
}

/// Byte-wise frame receiver: un-stuffs, bounds the length, checks the CRC.
#[derive(Debug)]
pub(crate) struct FrameDecoder {
    state: cobs::DecoderState,
    buf: [u8; MAX_PAYLOAD],
    len: usize,
    overflow: bool,
}

impl FrameDecoder {
    pub(crate) fn new() -> Self {
        Self {
            state: cobs::DecoderState::Idle,
            buf: [0; MAX_PAYLOAD],
            len: 0,
            overflow: false,
        }
    }

    /// Feeds one byte. `Some(Ok(()))`: a frame with a good CRC is in [`Self::payload`];
    /// `Some(Err(_))`: a frame ended and was dropped; `None`: no frame ended.
    pub(crate) fn push(&mut self, byte: u8) -> Option<Result<(), ErrorCode>> {
        match self.state.feed(byte) {
            Ok(cobs::DecodeResult::NoData) => None,
            Ok(cobs::DecodeResult::DataStart) => {
                self.len = 0;
                self.overflow = false;
                None
            }
            Ok(cobs::DecodeResult::DataContinue(b)) => {
                match self.buf.get_mut(self.len) {
                    Some(slot) => {
                        *slot = b;
                        self.len = self.len.saturating_add(1);
                    }
                    None => self.overflow = true,
                }
                None
            }
            Ok(cobs::DecodeResult::DataComplete) => Some(self.check()),
            Err(_) => {
                self.len = 0;
                Some(Err(ErrorCode::BadFraming))
            }
        }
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
        if FRAME_CRC.checksum(data) != u16::from_le_bytes(*crc) {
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

//! Little-endian field readers and writers over byte slices, without panics.
//!
//! Every multi-byte integer of the protocol is little-endian; these two types are the only
//! place that knows it. The writer also frames (CRC and COBS) when it finishes: see [`Writer`].

use super::ErrorCode;

/// Reads little-endian fields from a message body; running past the end is
/// [`ErrorCode::BadLength`].
pub struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    /// A reader over one message body.
    pub fn new(body: &'a [u8]) -> Self {
        Self { rest: body }
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], ErrorCode> {
        let (head, tail) = self
            .rest
            .split_first_chunk::<N>()
            .ok_or(ErrorCode::BadLength)?;
        self.rest = tail;
        Ok(*head)
    }

    /// Reads a `u8`.
    pub fn u8(&mut self) -> Result<u8, ErrorCode> {
        Ok(u8::from_le_bytes(self.take::<1>()?))
    }

    /// Reads a little-endian `u16`.
    pub fn u16(&mut self) -> Result<u16, ErrorCode> {
        Ok(u16::from_le_bytes(self.take::<2>()?))
    }

    /// Reads a little-endian `i16`.
    #[inline(always)]
    pub fn i16(&mut self) -> Result<i16, ErrorCode> {
        Ok(i16::from_le_bytes(self.take::<2>()?))
    }

    /// Reads a little-endian `u32`.
    #[inline(always)]
    pub fn u32(&mut self) -> Result<u32, ErrorCode> {
        Ok(u32::from_le_bytes(self.take::<4>()?))
    }

    /// Reads a little-endian `i32`.
    #[inline(always)]
    pub fn i32(&mut self) -> Result<i32, ErrorCode> {
        Ok(i32::from_le_bytes(self.take::<4>()?))
    }

    /// Succeeds only if the whole body was consumed (a padded body is [`ErrorCode::BadLength`]).
    pub fn finish(self) -> Result<(), ErrorCode> {
        if self.rest.is_empty() {
            Ok(())
        } else {
            Err(ErrorCode::BadLength)
        }
    }
}

/// Writes one whole frame, `0x00 | COBS(type | seq | body | CRC-16) | 0x00`, into the
/// caller's buffer: the fields go in raw, each a plain store at its place after the leading
/// delimiter and the first code byte; `Writer::finish` appends the CRC, computed over the
/// payload four bytes at a time, and stuffs the payload in place. Running out of room is
/// [`ErrorCode::BufferFull`], reported by `finish` (field methods return `Ok` and only count).
///
/// In place, because a payload shorter than 254 bytes stuffs without moving: COBS puts one
/// code byte before the payload and replaces each 0x00 by the distance to the next one (or to
/// the end), so one backward pass over the bytes does it. Per field there is no CRC step and
/// no test for zero bytes, which is what made a frame of small numbers (many zero bytes)
/// costly when the two were done field by field. The buffer is at most
/// [`MAX_FRAME`](super::MAX_FRAME) bytes, so a block never reaches the 254-byte COBS limit.
pub struct Writer<'a> {
    buf: &'a mut [u8],
    /// Next byte to write (may run past `buf`: then the frame did not fit).
    pos: usize,
}

/// Payload bytes start after the leading delimiter and the first code byte.
const PAYLOAD_AT: usize = 2;

impl<'a> Writer<'a> {
    /// Starts a frame at the start of `buf` (at most [`MAX_FRAME`](super::MAX_FRAME) bytes
    /// are used): the leading delimiter, then room for the first code byte.
    pub(crate) fn begin(buf: &'a mut [u8]) -> Self {
        let n = buf.len().min(super::MAX_FRAME);
        let buf = buf.get_mut(..n).unwrap_or(&mut []);
        if let Some(b) = buf.first_mut() {
            *b = 0;
        }
        Self {
            buf,
            pos: PAYLOAD_AT,
        }
    }

    /// Appends `N` raw bytes (one store when they fit).
    #[inline(always)]
    fn put<const N: usize>(&mut self, b: [u8; N]) {
        let end = self.pos.wrapping_add(N);
        if let Some(d) = self.buf.get_mut(self.pos..end) {
            d.copy_from_slice(&b);
        }
        self.pos = end;
    }

    /// True when the next `n` bytes fit. When they do not, the frame is marked as not
    /// fitting (`finish` reports [`ErrorCode::BufferFull`]) and nothing is written. A body
    /// of fixed size checks its room once with this; the compiler then drops the check of
    /// each field (measured on the status: ~140 instructions a scan).
    #[inline(always)]
    pub fn room_for(&mut self, n: usize) -> bool {
        let fits = self
            .pos
            .checked_add(n)
            .is_some_and(|end| end <= self.buf.len());
        if !fits {
            // Past the end: no later field writes, and `finish` finds no room.
            self.pos = self.buf.len().saturating_add(1);
        }
        fits
    }

    /// Appends raw bytes.
    pub fn bytes(&mut self, data: &[u8]) -> Result<(), ErrorCode> {
        let end = self.pos.wrapping_add(data.len());
        if let Some(d) = self.buf.get_mut(self.pos..end) {
            d.copy_from_slice(data);
        }
        self.pos = end;
        Ok(())
    }

    /// Appends a `u8`.
    #[inline(always)]
    pub fn u8(&mut self, v: u8) -> Result<(), ErrorCode> {
        self.put([v]);
        Ok(())
    }

    /// Appends a little-endian `u16`.
    #[inline(always)]
    pub fn u16(&mut self, v: u16) -> Result<(), ErrorCode> {
        self.put(v.to_le_bytes());
        Ok(())
    }

    /// Appends a little-endian `i16`.
    #[inline(always)]
    pub fn i16(&mut self, v: i16) -> Result<(), ErrorCode> {
        self.put(v.to_le_bytes());
        Ok(())
    }

    /// Appends a little-endian `u32`.
    #[inline(always)]
    pub fn u32(&mut self, v: u32) -> Result<(), ErrorCode> {
        self.put(v.to_le_bytes());
        Ok(())
    }

    /// Appends a little-endian `i32`.
    #[inline(always)]
    pub fn i32(&mut self, v: i32) -> Result<(), ErrorCode> {
        self.put(v.to_le_bytes());
        Ok(())
    }

    /// Appends the CRC of everything written, stuffs the payload and closes the frame;
    /// returns the frame's length on the wire, or [`ErrorCode::BufferFull`] if it did not
    /// fit.
    pub(crate) fn finish(self) -> Result<usize, ErrorCode> {
        let crc_at = self.pos;
        let end = crc_at.saturating_add(2);
        let frame = self.buf.get_mut(..=end).ok_or(ErrorCode::BufferFull)?;
        let (head, tail) = frame
            .split_at_mut_checked(crc_at)
            .ok_or(ErrorCode::BufferFull)?;
        let crc = crc16(head.get(PAYLOAD_AT..).unwrap_or(&[]));
        if let [c0, c1, delimiter] = tail {
            [*c0, *c1] = crc.to_le_bytes();
            *delimiter = 0;
        }
        stuff_in_place(frame.get_mut(1..end).unwrap_or(&mut []));
        Ok(end.saturating_add(1))
    }
}

/// COBS in place: `block[0]` is the room for the first code byte, `block[1..]` the payload
/// (shorter than 254 bytes). Each 0x00 becomes the distance to the next 0x00 or to the end,
/// and `block[0]` the distance to the first: one backward pass, ~6 instructions a byte
/// without a branch (a word-at-a-time pass with zero-byte masks measured slower: the status
/// has a zero in about every third byte).
fn stuff_in_place(block: &mut [u8]) {
    if let Some(first) = block.first_mut() {
        *first = 0;
    }
    // Distance from the current byte to the next zero (or the end) as the walk goes back.
    let mut next: u8 = 0;
    for b in block.iter_mut().rev() {
        next = next.wrapping_add(1);
        if *b == 0 {
            *b = next;
            next = 0;
        }
    }
}

/// CRC-16/IBM-3740 initial value.
const CRC16_INIT: u16 = 0xFFFF;

/// Tables of CRC-16/IBM-3740 (poly 0x1021, MSB first) built at compile time: `[0]` is the
/// classic byte-wise table, `[k]` the same for a byte followed by k zero bytes, so that four
/// bytes take four independent look-ups ("slicing by 4", 2 KiB of flash) instead of a chain of
/// four. The `crc` crate computes the same CRC (its `Crc::checksum` is checked against these
/// tables in the tests); the codec uses these tables directly, four bytes a step.
static CRC16_TABLES: [[u16; 256]; 4] = crc16_tables();

// Evaluated at compile time only (the static above): an index out of range would fail the build.
#[allow(clippy::indexing_slicing)]
const fn crc16_tables() -> [[u16; 256]; 4] {
    let mut t = [[0u16; 256]; 4];
    let mut i = 0;
    while i < 256 {
        let mut c = (i as u16) << 8;
        let mut k = 0;
        while k < 8 {
            c = if c & 0x8000 != 0 {
                (c << 1) ^ 0x1021
            } else {
                c << 1
            };
            k += 1;
        }
        t[0][i] = c;
        i += 1;
    }
    let mut s = 1;
    while s < 4 {
        let mut i = 0;
        while i < 256 {
            let prev = t[s - 1][i];
            t[s][i] = (prev << 8) ^ t[0][(prev >> 8) as usize];
            i += 1;
        }
        s += 1;
    }
    t
}

/// Look-up in table `k`; the index is a u8, always inside (the `get`s compile to nothing).
#[inline(always)]
fn lut(k: usize, i: u8) -> u16 {
    CRC16_TABLES
        .get(k)
        .and_then(|t| t.get(usize::from(i)))
        .copied()
        .unwrap_or(0)
}

/// Adds one byte to a CRC-16/IBM-3740 register.
#[inline(always)]
pub(crate) fn crc16_update(crc: u16, b: u8) -> u16 {
    let [hi, _] = crc.to_be_bytes();
    (crc << 8) ^ lut(0, hi ^ b)
}

/// Adds four bytes (in wire order) to a CRC-16/IBM-3740 register.
#[inline(always)]
pub(crate) fn crc16_update4(crc: u16, b: [u8; 4]) -> u16 {
    let [hi, lo] = crc.to_be_bytes();
    let [b0, b1, b2, b3] = b;
    lut(3, hi ^ b0) ^ lut(2, lo ^ b1) ^ lut(1, b2) ^ lut(0, b3)
}

/// CRC-16/IBM-3740 of `data` (the frame CRC), four bytes at a time.
pub(crate) fn crc16(data: &[u8]) -> u16 {
    let mut words = data.chunks_exact(4);
    let mut crc = CRC16_INIT;
    for w in words.by_ref() {
        let mut b = [0u8; 4];
        b.copy_from_slice(w);
        crc = crc16_update4(crc, b);
    }
    words
        .remainder()
        .iter()
        .fold(crc, |c, &b| crc16_update(c, b))
}

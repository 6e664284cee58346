//! Little-endian field readers and writers over byte slices, without panics.
//!
//! Every multi-byte integer of the protocol is little-endian; these two types are the only
//! place that knows it. The writer also frames (CRC and COBS) as it goes: see [`Writer`].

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

/// Writes one whole frame, `0x00 | COBS(type | seq | body | CRC-16) | 0x00`, in a single pass:
/// each field is added to the CRC and stuffed straight into its place in the caller's buffer
/// (no payload buffer, no second copy). Running out of room is [`ErrorCode::BufferFull`],
/// reported by `Writer::finish` (field methods return `Ok` and only count).
///
/// COBS here: the code byte of each block is reserved where the block begins and patched when
/// it ends (at a 0x00 of the payload, or at the end). A 4-byte field without a zero byte is
/// copied whole (one word store) — most of the status. Blocks never reach the 254-byte COBS
/// limit because the buffer is at most [`MAX_FRAME`](super::MAX_FRAME) bytes.
pub struct Writer<'a> {
    buf: &'a mut [u8],
    /// Next byte to write (may run past `buf`: then the frame did not fit).
    pos: usize,
    /// Index of the current block's code byte.
    code_at: usize,
    /// The current block's code: 1 + its non-zero bytes so far.
    code: u8,
    crc: u16,
}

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
            pos: 2,
            code_at: 1,
            code: 1,
            crc: CRC16_INIT,
        }
    }

    /// Stuffs one payload byte without adding it to the CRC.
    #[inline(always)]
    fn stuff(&mut self, b: u8) {
        if b == 0 {
            self.close_block();
            self.code_at = self.pos;
        } else {
            if let Some(s) = self.buf.get_mut(self.pos) {
                *s = b;
            }
            self.code = self.code.wrapping_add(1);
        }
        self.pos = self.pos.wrapping_add(1);
    }

    #[inline(always)]
    fn close_block(&mut self) {
        if let Some(c) = self.buf.get_mut(self.code_at) {
            *c = self.code;
        }
        self.code = 1;
    }

    #[inline(always)]
    fn byte(&mut self, b: u8) {
        self.crc = crc16_update(self.crc, b);
        self.stuff(b);
    }

    /// Appends raw bytes.
    pub fn bytes(&mut self, data: &[u8]) -> Result<(), ErrorCode> {
        for &b in data {
            self.byte(b);
        }
        Ok(())
    }

    /// Appends a `u8`.
    #[inline(always)]
    pub fn u8(&mut self, v: u8) -> Result<(), ErrorCode> {
        self.byte(v);
        Ok(())
    }

    /// Appends a little-endian `u16`.
    #[inline(always)]
    pub fn u16(&mut self, v: u16) -> Result<(), ErrorCode> {
        for b in v.to_le_bytes() {
            self.byte(b);
        }
        Ok(())
    }

    /// Appends a little-endian `i16`.
    #[inline(always)]
    pub fn i16(&mut self, v: i16) -> Result<(), ErrorCode> {
        self.u16(u16::from_le_bytes(v.to_le_bytes()))
    }

    /// Appends a little-endian `u32`.
    #[inline(always)]
    pub fn u32(&mut self, v: u32) -> Result<(), ErrorCode> {
        let bytes = v.to_le_bytes();
        self.crc = crc16_update4(self.crc, bytes);
        // Some byte is zero iff this is non-zero (the classic bit trick, exact for "any").
        if v.wrapping_sub(0x0101_0101) & !v & 0x8080_8080 != 0 {
            for b in bytes {
                self.stuff(b);
            }
        } else {
            let end = self.pos.wrapping_add(4);
            if let Some(d) = self.buf.get_mut(self.pos..end) {
                d.copy_from_slice(&bytes);
            }
            self.pos = end;
            self.code = self.code.wrapping_add(4);
        }
        Ok(())
    }

    /// Appends a little-endian `i32`.
    #[inline(always)]
    pub fn i32(&mut self, v: i32) -> Result<(), ErrorCode> {
        self.u32(u32::from_le_bytes(v.to_le_bytes()))
    }

    /// Appends the CRC of everything written, closes the last block and the frame; returns the
    /// frame's length on the wire, or [`ErrorCode::BufferFull`] if it did not fit.
    pub(crate) fn finish(mut self) -> Result<usize, ErrorCode> {
        for b in self.crc.to_le_bytes() {
            self.stuff(b);
        }
        self.close_block();
        let slot = self.buf.get_mut(self.pos).ok_or(ErrorCode::BufferFull)?;
        *slot = 0;
        Ok(self.pos.wrapping_add(1))
    }
}

/// CRC-16/IBM-3740 initial value.
const CRC16_INIT: u16 = 0xFFFF;

/// Tables of CRC-16/IBM-3740 (poly 0x1021, MSB first) built at compile time: `[0]` is the
/// classic byte-wise table, `[k]` the same for a byte followed by k zero bytes, so that four
/// bytes take four independent look-ups ("slicing by 4", 2 KiB of flash) instead of a chain of
/// four. The `crc` crate computes the same CRC (its `Crc::checksum` is checked against these
/// tables in the tests); the codec needs the CRC a field at a time, inside its one pass.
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

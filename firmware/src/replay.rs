//! Replay vectors: recorded (input image, expected output image) pairs, and the bit-for-bit check.
//!
//! The host records what the controller read and wrote in every scan of a hardware-in-the-loop
//! run (`tests/examples/record_vectors.rs`); the target self-test (`srdc/src/bin/selftest.rs`) and
//! the host test (`tests/replay.rs`) feed the recorded input images through the real
//! [`Controller::step`](crate) and require every output image, status frames included, to be
//! identical. Because the scan is a pure function of (run state, input image), a difference means
//! the target computes something else than the host: a codegen, float or fixed-point difference.
//!
//! # File format (version 1), all integers little-endian
//!
//! ```text
//! header  "SRPV" | version u8 = 1 | reserved u8 = 0 | scan count u16
//! record  (scan count times, see below)
//! trailer CRC-32/ISO-HDLC (the `crc` crate's CRC_32_ISO_HDLC) of header and records, u32
//! ```
//!
//! A record stores each field as a change from the previous record (the first record's
//! "previous" is [`InputImage::failsafe(0)`](InputImage::failsafe) and [`OutputImage::safe`]):
//!
//! ```text
//! changed u8          bit 0 ADC words, bit 1 limit switches, bit 2 digital inputs,
//!                     bit 3 DAC words, bit 4 output flags; bits 5-7 must be 0
//! now_us              uvar: wrapping difference to the previous record's now_us \[µs]
//! last_exec_us        uvar \[µs]
//! if bit 0: 7 × svar  ADC word minus the previous one (24-bit words, sign-extended)
//! if bit 1: 7 × u8    limit switches per axis (`LimitSwitches`; bits 4-7 must be 0)
//! if bit 2: u8 drive_ready (`Drives`), u8 (bit 0 estop_ok, bit 1 rotation_home,
//!                     bit 2 output_fault)
//! if bit 3: 8 × svar  DAC word minus the previous one
//! if bit 4: u8 enables, u8 brakes_released (`Drives`), u8 (bit 0 feed_watchdog)
//! src_rx, asc_rx, src_tx: uvar length (≤ 256) then the bytes
//! ```
//!
//! `uvar` is unsigned LEB128 (7 bits per byte, low first, at most 5 bytes for a u32); `svar` is
//! the zigzag-mapped difference as a `uvar`. A typical scan takes 40-70 bytes, most of it the
//! status frame the controller sends each scan.
//!
//! Decoding never panics: every length and every value is checked, and a bad file is reported
//! as a [`ReplayError`] with the byte offset where it went wrong.

use crate::image::{
    Drives, InputImage, LimitSwitches, OutputImage, ADC_CHANNELS, DAC_CHANNELS, LIMIT_AXES,
    LINK_BYTES,
};

/// File magic.
pub const MAGIC: [u8; 4] = *b"SRPV";
/// Format version written and accepted.
pub const VERSION: u8 = 1;
/// Header length \[bytes].
pub const HEADER_LEN: usize = 8;
/// Trailer (CRC) length \[bytes].
pub const TRAILER_LEN: usize = 4;

const CHANGED_ADC: u8 = 1 << 0;
const CHANGED_LIMITS: u8 = 1 << 1;
const CHANGED_DIGITAL: u8 = 1 << 2;
const CHANGED_DAC: u8 = 1 << 3;
const CHANGED_OUTPUT_FLAGS: u8 = 1 << 4;
const CHANGED_ALL: u8 = 0x1F;

const FILE_CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Why a vector file could not be read or written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplayError {
    /// The file does not start with [`MAGIC`].
    BadMagic,
    /// The version byte is not [`VERSION`].
    BadVersion,
    /// The file ends inside a header, record or trailer (byte offset).
    Truncated(usize),
    /// A varint is longer than 5 bytes or exceeds 32 bits (byte offset).
    BadVarint(usize),
    /// A `changed` byte has reserved bits set, or a flags byte has undefined bits (byte offset).
    BadFlags(usize),
    /// A byte-string length exceeds [`LINK_BYTES`] (byte offset).
    BadLength(usize),
    /// A decoded ADC or DAC word lies outside its word range (byte offset).
    BadWord(usize),
    /// Bytes remain after the last record and the trailer.
    TrailingBytes,
    /// The CRC trailer does not match the contents.
    BadCrc,
    /// The writer's buffer is full, or more than `u16::MAX` scans were written.
    BufferFull,
}

/// An output-image field, for reporting where the first difference is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputField {
    /// DAC word of a channel.
    DacWord(u8),
    /// The drive-enable byte.
    Enables,
    /// The brake-release byte.
    BrakesReleased,
    /// The watchdog-feed flag (0/1).
    FeedWatchdog,
    /// Length of the bytes sent to the SRC.
    SrcTxLen,
    /// One byte sent to the SRC (index in this scan's bytes).
    SrcTxByte(u16),
}

/// The first difference between an expected and an actual output image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mismatch {
    /// The field that differs.
    pub field: OutputField,
    /// Its recorded (host) value.
    pub expected: i32,
    /// Its replayed value.
    pub actual: i32,
}

/// Compares two output images field by field, bit for bit; `None` if identical.
pub fn first_mismatch(expected: &OutputImage, actual: &OutputImage) -> Option<Mismatch> {
    let differ = |field, e: i32, a: i32| {
        (e != a).then_some(Mismatch {
            field,
            expected: e,
            actual: a,
        })
    };
    for (ch, (e, a)) in (0u8..).zip(expected.dac_words.iter().zip(actual.dac_words.iter())) {
        if let Some(m) = differ(OutputField::DacWord(ch), i32::from(*e), i32::from(*a)) {
            return Some(m);
        }
    }
    differ(
        OutputField::Enables,
        i32::from(expected.enables.bits()),
        i32::from(actual.enables.bits()),
    )
    .or_else(|| {
        differ(
            OutputField::BrakesReleased,
            i32::from(expected.brakes_released.bits()),
            i32::from(actual.brakes_released.bits()),
        )
    })
    .or_else(|| {
        differ(
            OutputField::FeedWatchdog,
            i32::from(expected.feed_watchdog),
            i32::from(actual.feed_watchdog),
        )
    })
    .or_else(|| {
        (0u16..)
            .zip(expected.src_tx.iter().zip(actual.src_tx.iter()))
            .find_map(|(i, (e, a))| differ(OutputField::SrcTxByte(i), i32::from(*e), i32::from(*a)))
    })
    .or_else(|| {
        // Lengths ≤ LINK_BYTES (256) always fit an i32.
        let len = |v: &heapless::Vec<u8, LINK_BYTES>| i32::try_from(v.len()).unwrap_or(i32::MAX);
        differ(
            OutputField::SrcTxLen,
            len(&expected.src_tx),
            len(&actual.src_tx),
        )
    })
}

/// One scan of controller logic, as the replay drives it.
pub trait ScanLogic {
    /// Runs one scan on `input` and returns the output image it produced.
    fn scan(&mut self, input: &InputImage) -> &OutputImage;
}

/// Measures the cost of each scan (instructions on the target, nothing on the host).
pub trait ScanMeter {
    /// Called right before the scan.
    fn start(&mut self);
    /// Called right after the scan.
    fn stop(&mut self);
}

/// A [`ScanMeter`] that measures nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoMeter;

impl ScanMeter for NoMeter {
    fn start(&mut self) {}
    fn stop(&mut self) {}
}

/// Why a replay failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplayFailure {
    /// The vector file is malformed.
    Decode(ReplayError),
    /// A scan's output differs from the recording.
    Mismatch {
        /// Index of the scan (0 = first).
        scan: u32,
        /// The first differing field of that scan.
        mismatch: Mismatch,
    },
}

/// Replays every scan of `vectors` through `logic`, comparing each output image with the
/// recorded one; returns the number of scans replayed, or the first failure.
pub fn run<L: ScanLogic, M: ScanMeter>(
    logic: &mut L,
    vectors: &[u8],
    meter: &mut M,
) -> Result<u32, ReplayFailure> {
    let mut reader = VectorReader::new(vectors).map_err(ReplayFailure::Decode)?;
    let mut scan: u32 = 0;
    while let Some((input, expected)) = reader.next_scan().map_err(ReplayFailure::Decode)? {
        meter.start();
        let actual = logic.scan(input);
        meter.stop();
        if let Some(mismatch) = first_mismatch(expected, actual) {
            return Err(ReplayFailure::Mismatch { scan, mismatch });
        }
        scan = scan.wrapping_add(1);
    }
    Ok(scan)
}

/// Streaming reader of a vector file; holds the current record (each one is a change to the
/// previous), so it hands out references rather than copies.
pub struct VectorReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    end: usize,
    remaining: u16,
    scans: u16,
    input: InputImage,
    expected: OutputImage,
}

impl<'a> VectorReader<'a> {
    /// Checks header, length and CRC of `bytes`; records are decoded one by one afterwards.
    pub fn new(bytes: &'a [u8]) -> Result<Self, ReplayError> {
        let header = bytes
            .get(..HEADER_LEN)
            .ok_or(ReplayError::Truncated(bytes.len()))?;
        if header.get(..4) != Some(&MAGIC[..]) {
            return Err(ReplayError::BadMagic);
        }
        if header.get(4) != Some(&VERSION) || header.get(5) != Some(&0) {
            return Err(ReplayError::BadVersion);
        }
        let scans = u16::from_le_bytes([
            header.get(6).copied().unwrap_or(0),
            header.get(7).copied().unwrap_or(0),
        ]);
        let end = bytes
            .len()
            .checked_sub(TRAILER_LEN)
            .filter(|&e| e >= HEADER_LEN)
            .ok_or(ReplayError::Truncated(bytes.len()))?;
        let (body, trailer) = bytes.split_at(end);
        let stored = trailer
            .try_into()
            .map(u32::from_le_bytes)
            .map_err(|_| ReplayError::Truncated(bytes.len()))?;
        if FILE_CRC.checksum(body) != stored {
            return Err(ReplayError::BadCrc);
        }
        Ok(Self {
            bytes,
            pos: HEADER_LEN,
            end,
            remaining: scans,
            scans,
            input: InputImage::failsafe(0),
            expected: OutputImage::safe(),
        })
    }

    /// Number of scans the header announces.
    pub fn scans(&self) -> u16 {
        self.scans
    }

    /// Decodes the next record; `Ok(None)` after the last one (and the file ended exactly there).
    pub fn next_scan(&mut self) -> Result<Option<(&InputImage, &OutputImage)>, ReplayError> {
        if self.remaining == 0 {
            return if self.pos == self.end {
                Ok(None)
            } else {
                Err(ReplayError::TrailingBytes)
            };
        }
        self.decode_record()?;
        self.remaining = self.remaining.saturating_sub(1);
        Ok(Some((&self.input, &self.expected)))
    }

    fn byte(&mut self) -> Result<u8, ReplayError> {
        let b = self
            .bytes
            .get(self.pos)
            .copied()
            .filter(|_| self.pos < self.end)
            .ok_or(ReplayError::Truncated(self.pos))?;
        self.pos = self.pos.saturating_add(1);
        Ok(b)
    }

    fn uvar(&mut self) -> Result<u32, ReplayError> {
        let at = self.pos;
        let mut value: u32 = 0;
        for shift in [0u32, 7, 14, 21, 28] {
            let b = self.byte()?;
            let bits = u32::from(b & 0x7F);
            if shift == 28 && bits > 0x0F {
                return Err(ReplayError::BadVarint(at));
            }
            value |= bits << shift;
            if b & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err(ReplayError::BadVarint(at))
    }

    fn svar(&mut self) -> Result<i32, ReplayError> {
        self.uvar().map(unzigzag)
    }

    fn bytes_into(&mut self, dst: &mut heapless::Vec<u8, LINK_BYTES>) -> Result<(), ReplayError> {
        let at = self.pos;
        let len = usize::try_from(self.uvar()?).map_err(|_| ReplayError::BadLength(at))?;
        if len > LINK_BYTES {
            return Err(ReplayError::BadLength(at));
        }
        let start = self.pos;
        let stop = start
            .checked_add(len)
            .filter(|&s| s <= self.end)
            .ok_or(ReplayError::Truncated(start))?;
        let src = self
            .bytes
            .get(start..stop)
            .ok_or(ReplayError::Truncated(start))?;
        dst.clear();
        dst.extend_from_slice(src)
            .map_err(|_| ReplayError::BadLength(at))?;
        self.pos = stop;
        Ok(())
    }

    fn decode_record(&mut self) -> Result<(), ReplayError> {
        let at = self.pos;
        let changed = self.byte()?;
        if changed & !CHANGED_ALL != 0 {
            return Err(ReplayError::BadFlags(at));
        }
        let dt = self.uvar()?;
        self.input.now_us = self.input.now_us.wrapping_add(dt);
        self.input.last_exec_us = self.uvar()?;
        if changed & CHANGED_ADC != 0 {
            for ch in 0..ADC_CHANNELS {
                let at = self.pos;
                let delta = self.svar()?;
                let word = self.input.adc_raw.get(ch).copied().unwrap_or(0);
                let next = word
                    .checked_add(delta)
                    .filter(|w| (-0x80_0000..=0x7F_FFFF).contains(w))
                    .ok_or(ReplayError::BadWord(at))?;
                if let Some(slot) = self.input.adc_raw.get_mut(ch) {
                    *slot = next;
                }
            }
        }
        if changed & CHANGED_LIMITS != 0 {
            for axis in 0..LIMIT_AXES {
                let at = self.pos;
                let b = self.byte()?;
                let switches = LimitSwitches::from_bits(b).ok_or(ReplayError::BadFlags(at))?;
                if let Some(slot) = self.input.limits.get_mut(axis) {
                    *slot = switches;
                }
            }
        }
        if changed & CHANGED_DIGITAL != 0 {
            self.input.drive_ready = Drives::from_bits_retain(self.byte()?);
            let at = self.pos;
            let flags = self.byte()?;
            if flags & !0b111 != 0 {
                return Err(ReplayError::BadFlags(at));
            }
            self.input.estop_ok = flags & 0b001 != 0;
            self.input.rotation_home = flags & 0b010 != 0;
            self.input.output_fault = flags & 0b100 != 0;
        }
        if changed & CHANGED_DAC != 0 {
            for ch in 0..DAC_CHANNELS {
                let at = self.pos;
                let delta = self.svar()?;
                let word = self.expected.dac_words.get(ch).copied().unwrap_or(0);
                let next = i32::from(word)
                    .checked_add(delta)
                    .and_then(|w| i16::try_from(w).ok())
                    .ok_or(ReplayError::BadWord(at))?;
                if let Some(slot) = self.expected.dac_words.get_mut(ch) {
                    *slot = next;
                }
            }
        }
        if changed & CHANGED_OUTPUT_FLAGS != 0 {
            self.expected.enables = Drives::from_bits_retain(self.byte()?);
            self.expected.brakes_released = Drives::from_bits_retain(self.byte()?);
            let at = self.pos;
            let flags = self.byte()?;
            if flags & !0b1 != 0 {
                return Err(ReplayError::BadFlags(at));
            }
            self.expected.feed_watchdog = flags & 0b1 != 0;
        }
        let mut rx = core::mem::take(&mut self.input.src_rx);
        self.bytes_into(&mut rx)?;
        self.input.src_rx = rx;
        let mut rx = core::mem::take(&mut self.input.asc_rx);
        self.bytes_into(&mut rx)?;
        self.input.asc_rx = rx;
        let mut tx = core::mem::take(&mut self.expected.src_tx);
        self.bytes_into(&mut tx)?;
        self.expected.src_tx = tx;
        Ok(())
    }
}

/// Writer of a vector file into a caller's buffer (no heap; the host recorder passes a large
/// slice).
pub struct VectorWriter<'a> {
    buf: &'a mut [u8],
    len: usize,
    scans: u16,
    input: InputImage,
    expected: OutputImage,
}

impl<'a> VectorWriter<'a> {
    /// Starts a file in `buf` (the header is written now, the scan count on [`finish`](Self::finish)).
    pub fn new(buf: &'a mut [u8]) -> Result<Self, ReplayError> {
        let mut w = Self {
            buf,
            len: 0,
            scans: 0,
            input: InputImage::failsafe(0),
            expected: OutputImage::safe(),
        };
        w.put_all(&MAGIC)?;
        w.put_all(&[VERSION, 0, 0, 0])?;
        Ok(w)
    }

    fn put(&mut self, b: u8) -> Result<(), ReplayError> {
        let slot = self.buf.get_mut(self.len).ok_or(ReplayError::BufferFull)?;
        *slot = b;
        self.len = self.len.saturating_add(1);
        Ok(())
    }

    fn put_all(&mut self, bytes: &[u8]) -> Result<(), ReplayError> {
        bytes.iter().try_for_each(|&b| self.put(b))
    }

    fn uvar(&mut self, mut v: u32) -> Result<(), ReplayError> {
        while v >= 0x80 {
            // Truncation keeps the low 7 bits, which is the point.
            self.put((v as u8 & 0x7F) | 0x80)?;
            v >>= 7;
        }
        self.put(v as u8)
    }

    fn svar(&mut self, v: i32) -> Result<(), ReplayError> {
        self.uvar(zigzag(v))
    }

    fn put_bytes(&mut self, bytes: &[u8]) -> Result<(), ReplayError> {
        let len = u32::try_from(bytes.len()).map_err(|_| ReplayError::BufferFull)?;
        self.uvar(len)?;
        self.put_all(bytes)
    }

    /// Appends one scan: what the controller read and what it wrote.
    pub fn push(&mut self, input: &InputImage, output: &OutputImage) -> Result<(), ReplayError> {
        let next_scans = self.scans.checked_add(1).ok_or(ReplayError::BufferFull)?;
        // Exhaustive destructuring: a field added to an image fails to compile here until the
        // format records it.
        let InputImage {
            now_us,
            last_exec_us,
            adc_raw,
            limits,
            drive_ready,
            estop_ok,
            rotation_home,
            output_fault,
            src_rx,
            asc_rx,
        } = input;
        let OutputImage {
            dac_words,
            enables,
            brakes_released,
            feed_watchdog,
            src_tx,
        } = output;
        let digital =
            u8::from(*estop_ok) | (u8::from(*rotation_home) << 1) | (u8::from(*output_fault) << 2);
        let old_digital = u8::from(self.input.estop_ok)
            | (u8::from(self.input.rotation_home) << 1)
            | (u8::from(self.input.output_fault) << 2);
        // A failed push may leave a partial record; the writer is then unusable (the caller
        // gets the error and discards the buffer).
        let mut changed = 0;
        if *adc_raw != self.input.adc_raw {
            changed |= CHANGED_ADC;
        }
        if *limits != self.input.limits {
            changed |= CHANGED_LIMITS;
        }
        if (*drive_ready, digital) != (self.input.drive_ready, old_digital) {
            changed |= CHANGED_DIGITAL;
        }
        if *dac_words != self.expected.dac_words {
            changed |= CHANGED_DAC;
        }
        if (*enables, *brakes_released, *feed_watchdog)
            != (
                self.expected.enables,
                self.expected.brakes_released,
                self.expected.feed_watchdog,
            )
        {
            changed |= CHANGED_OUTPUT_FLAGS;
        }
        self.put(changed)?;
        self.uvar(now_us.wrapping_sub(self.input.now_us))?;
        self.uvar(*last_exec_us)?;
        if changed & CHANGED_ADC != 0 {
            let old_adc = self.input.adc_raw;
            for (new, old) in adc_raw.iter().zip(old_adc.iter()) {
                if !(-0x80_0000..=0x7F_FFFF).contains(new) {
                    return Err(ReplayError::BadWord(self.len));
                }
                // Both words are 24-bit, so the difference fits.
                self.svar(new.wrapping_sub(*old))?;
            }
        }
        if changed & CHANGED_LIMITS != 0 {
            for switches in limits {
                self.put(switches.bits())?;
            }
        }
        if changed & CHANGED_DIGITAL != 0 {
            self.put(drive_ready.bits())?;
            self.put(digital)?;
        }
        if changed & CHANGED_DAC != 0 {
            let old_dac = self.expected.dac_words;
            for (new, old) in dac_words.iter().zip(old_dac.iter()) {
                self.svar(i32::from(*new).wrapping_sub(i32::from(*old)))?;
            }
        }
        if changed & CHANGED_OUTPUT_FLAGS != 0 {
            self.put(enables.bits())?;
            self.put(brakes_released.bits())?;
            self.put(u8::from(*feed_watchdog))?;
        }
        self.put_bytes(src_rx)?;
        self.put_bytes(asc_rx)?;
        self.put_bytes(src_tx)?;
        self.input.clone_from(input);
        self.expected.clone_from(output);
        self.scans = next_scans;
        Ok(())
    }

    /// Writes the scan count and the CRC; returns the file's length in the buffer.
    pub fn finish(mut self) -> Result<usize, ReplayError> {
        let [lo, hi] = self.scans.to_le_bytes();
        if let Some(slot) = self.buf.get_mut(6) {
            *slot = lo;
        }
        if let Some(slot) = self.buf.get_mut(7) {
            *slot = hi;
        }
        let body = self.buf.get(..self.len).ok_or(ReplayError::BufferFull)?;
        let crc = FILE_CRC.checksum(body);
        self.put_all(&crc.to_le_bytes())?;
        Ok(self.len)
    }
}

fn zigzag(v: i32) -> u32 {
    // Maps 0, -1, 1, -2, … to 0, 1, 2, 3, …; the casts reinterpret bits on purpose.
    ((v << 1) ^ (v >> 31)) as u32
}

fn unzigzag(u: u32) -> i32 {
    ((u >> 1) as i32) ^ -((u & 1) as i32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(i: u32) -> (InputImage, OutputImage) {
        let mut input =
            InputImage::failsafe(i.wrapping_mul(20_000).wrapping_add(u32::MAX - 30_000));
        input.last_exec_us = 100 + i;
        input.adc_raw = [
            i as i32 * 37 - 500,
            -0x80_0000,
            0x7F_FFFF,
            0,
            1,
            -1,
            i as i32,
            i as i32 * -256,
            0,
            0x7F_FFFF,
            -0x80_0000,
            1,
            -(i as i32),
        ];
        let axis_switches = if i.is_multiple_of(3) {
            LimitSwitches::all()
        } else {
            LimitSwitches::empty()
        };
        input.limits = [
            LimitSwitches::empty(),
            LimitSwitches::PRE_POS,
            LimitSwitches::PRE_NEG,
            LimitSwitches::FINAL_POS,
            LimitSwitches::FINAL_NEG,
            LimitSwitches::empty(),
            axis_switches,
        ];
        input.drive_ready = Drives::all();
        input.estop_ok = i.is_multiple_of(2);
        input.rotation_home = i == 3;
        input.output_fault = i == 7;
        if i % 2 == 1 {
            input
                .src_rx
                .extend_from_slice(&[0, 1, 2, 0xFF, i as u8])
                .unwrap();
        }
        input
            .asc_rx
            .extend_from_slice(&[9; 7][..(i as usize % 8).min(7)])
            .unwrap();
        let mut out = OutputImage::safe();
        out.dac_words = [i16::MIN, i16::MAX, i as i16, -(i as i16), 0, 0, 5, -5];
        out.enables = if i > 2 {
            Drives::JACKS
        } else {
            Drives::empty()
        };
        out.brakes_released = out.enables;
        out.feed_watchdog = i != 4;
        out.src_tx
            .extend_from_slice(&[0xAB; 256][..(i as usize * 50) % 257])
            .unwrap();
        (input, out)
    }

    fn encode(n: u32) -> std::vec::Vec<u8> {
        extern crate std;
        let mut buf = std::vec![0u8; 64 * 1024];
        let mut w = VectorWriter::new(&mut buf).unwrap();
        for i in 0..n {
            let (inp, out) = sample(i);
            w.push(&inp, &out).unwrap();
        }
        let len = w.finish().unwrap();
        buf.truncate(len);
        buf
    }

    extern crate std;

    /// Rewrites the CRC trailer of an edited file, so that only the edit is wrong.
    fn reseal(bytes: &mut [u8]) {
        let n = bytes.len() - TRAILER_LEN;
        let crc = FILE_CRC.checksum(&bytes[..n]).to_le_bytes();
        bytes[n..].copy_from_slice(&crc);
    }

    #[test]
    fn test_round_trip_every_field() {
        let bytes = encode(12);
        let mut r = VectorReader::new(&bytes).unwrap();
        assert_eq!(r.scans(), 12);
        for i in 0..12 {
            let (inp, out) = sample(i);
            let (ri, ro) = r.next_scan().unwrap().unwrap();
            assert_eq!(ri, &inp, "input {i}");
            assert_eq!(ro, &out, "output {i}");
        }
        assert_eq!(r.next_scan(), Ok(None));
    }

    #[test]
    fn test_corruption_is_detected() {
        let bytes = encode(5);
        for at in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[at] ^= 0x10;
            let result = VectorReader::new(&bad).and_then(|mut r| {
                while r.next_scan()?.is_some() {}
                Ok(())
            });
            assert!(result.is_err(), "flip at {at} went unnoticed");
        }
    }

    #[test]
    fn test_truncation_is_detected() {
        let bytes = encode(3);
        for len in 0..bytes.len() {
            assert!(VectorReader::new(&bytes[..len]).is_err(), "len {len}");
        }
    }

    #[test]
    fn test_wrong_scan_count_is_detected() {
        // A header that announces fewer scans than recorded leaves trailing bytes.
        let mut bytes = encode(4);
        bytes[6] = 3;
        reseal(&mut bytes);
        let mut r = VectorReader::new(&bytes).unwrap();
        for _ in 0..3 {
            assert!(r.next_scan().unwrap().is_some());
        }
        assert_eq!(r.next_scan(), Err(ReplayError::TrailingBytes));
    }

    #[test]
    fn test_reserved_limit_switch_bits_are_refused() {
        let mut bytes = encode(1);
        // Scan 0's limit bytes, one per axis.
        let limits = [0u8, 1, 2, 4, 8, 0, 0xF];
        let at = bytes
            .windows(limits.len())
            .position(|w| w == limits)
            .unwrap();
        bytes[at] = 0x10;
        reseal(&mut bytes);
        let mut r = VectorReader::new(&bytes).unwrap();
        assert_eq!(r.next_scan(), Err(ReplayError::BadFlags(at)));
    }

    #[test]
    fn test_zigzag_extremes() {
        for v in [0, 1, -1, i32::MAX, i32::MIN, 0x7F_FFFF, -0x80_0000] {
            assert_eq!(unzigzag(zigzag(v)), v);
        }
    }

    #[test]
    fn test_first_mismatch_names_the_field() {
        let (_, a) = sample(5);
        let mut b = a.clone();
        assert_eq!(first_mismatch(&a, &b), None);
        b.dac_words[3] += 1;
        assert_eq!(
            first_mismatch(&a, &b).unwrap().field,
            OutputField::DacWord(3)
        );
        let mut c = a.clone();
        c.src_tx[7] ^= 1;
        assert_eq!(
            first_mismatch(&a, &c).unwrap().field,
            OutputField::SrcTxByte(7)
        );
        let mut d = a.clone();
        d.src_tx.pop();
        assert_eq!(first_mismatch(&a, &d).unwrap().field, OutputField::SrcTxLen);
        let mut e = a.clone();
        e.feed_watchdog = !e.feed_watchdog;
        assert_eq!(
            first_mismatch(&a, &e).unwrap().field,
            OutputField::FeedWatchdog
        );
    }

    struct Echo(OutputImage);
    impl ScanLogic for Echo {
        fn scan(&mut self, input: &InputImage) -> &OutputImage {
            // A toy logic: tx echoes src_rx; used to check that `run` reports mismatches.
            self.0.src_tx.clone_from(&input.src_rx);
            &self.0
        }
    }

    #[test]
    fn test_run_reports_first_mismatching_scan() {
        let mut buf = std::vec![0u8; 4096];
        let mut w = VectorWriter::new(&mut buf).unwrap();
        let mut logic = Echo(OutputImage::safe());
        for i in 0..6u8 {
            let mut inp = InputImage::failsafe(u32::from(i));
            inp.src_rx.push(i).unwrap();
            let mut out = logic.scan(&inp).clone();
            if i == 4 {
                out.src_tx[0] = 99;
            }
            w.push(&inp, &out).unwrap();
        }
        let len = w.finish().unwrap();
        let err = run(&mut Echo(OutputImage::safe()), &buf[..len], &mut NoMeter).unwrap_err();
        assert_eq!(
            err,
            ReplayFailure::Mismatch {
                scan: 4,
                mismatch: Mismatch {
                    field: OutputField::SrcTxByte(0),
                    expected: 99,
                    actual: 4
                }
            }
        );
    }
}

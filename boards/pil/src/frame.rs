//! The per-scan frames between the PIL board and the host: the wire format both sides use.
//!
//! Every scan the host sends one [`HostFrame::Scan`] with the words the cabinet's devices
//! present (the ADC's read-all answer, the level of every input pin, the bytes that arrived on
//! the two serial links) and the target answers one [`TargetFrame::Scan`] with what its scan
//! wrote (the DAC's SPI bytes, the output pin levels, the bytes sent to the SRC, the watchdog
//! feeds) and the scan's report and SysTick ticks. The target also says [`TargetFrame::Hello`]
//! once booted and [`TargetFrame::Final`] after a [`HostFrame::Stop`].
//!
//! # Transport framing
//! A frame is a little-endian `u16` payload length, then the payload; its first byte is the
//! kind (`0x01..` host to target, `0x81..` target to host). Multi-byte fields are
//! little-endian. A payload is at most [`MAX_PAYLOAD`] bytes, below the 4,096-byte `PIPE_BUF`
//! of Linux, so each frame is one atomic FIFO write.
//!
//! # Pin order
//! Input pins are numbered in the order of [`inputs_of`]: the limit switches axis by axis
//! (`[pre+, pre−, final+, final−]`), the drive-ready contacts, the e-stop loop, the rotation
//! home switch ([`INPUT_PINS`] in all). Output pins in the order of [`outputs_of`]: the drive
//! enables, then the brake releases ([`OUTPUT_PINS`]).

use firmware::cabinet::{CabinetPins, ScanReport};
use firmware::image::{ADC_CHANNELS, DAC_CHANNELS, DRIVES, LIMIT_AXES, LINK_BYTES};
use heapless::Vec;

/// Version of this format, sent in [`Hello`]; the host refuses another.
pub const FORMAT_VERSION: u16 = 1;
/// Input pins carried per scan (limit switches, drive-ready, e-stop, rotation home).
pub const INPUT_PINS: usize = 4 * LIMIT_AXES + DRIVES + 2;
/// Output pins carried per scan (drive enables, brake releases).
pub const OUTPUT_PINS: usize = 2 * DRIVES;
/// Bytes of the ADC's read-all answer (seven 24-bit words).
pub const ADC_BYTES: usize = 3 * ADC_CHANNELS;
/// SPI transactions with the DAC recorded per scan (the cabinet makes one).
pub const DAC_TRANSACTIONS: usize = 4;
/// Bytes recorded per DAC transaction (the write-all frame is `1 + 2 × 8`).
pub const DAC_TRANSACTION_BYTES: usize = 2 * (1 + 2 * DAC_CHANNELS);
/// Longest image name in [`Hello`].
pub const IMAGE_NAME_BYTES: usize = 32;

const _: () = assert!(INPUT_PINS <= 64 && OUTPUT_PINS <= 16);

const HOST_SCAN: u8 = 0x01;
const HOST_STOP: u8 = 0x02;
const HOST_RESET: u8 = 0x03;
const TARGET_HELLO: u8 = 0x81;
const TARGET_SCAN: u8 = 0x82;
const TARGET_FINAL: u8 = 0x83;

/// Largest host → target payload: kind, scan, ADC flag and bytes, pin levels and errors, the
/// two links with their lengths.
pub const MAX_HOST_PAYLOAD: usize = 1 + 4 + 1 + ADC_BYTES + 8 + 8 + 2 * (2 + LINK_BYTES);
/// Largest target → host payload: kind, scan, report, ticks, pins, feeds, DAC, SRC bytes.
pub const MAX_TARGET_PAYLOAD: usize = 1
    + 4
    + REPORT_BYTES
    + 4
    + 2
    + 2
    + 1
    + 1
    + DAC_TRANSACTIONS * (1 + DAC_TRANSACTION_BYTES)
    + 2
    + LINK_BYTES;
/// Largest payload either way.
pub const MAX_PAYLOAD: usize = if MAX_HOST_PAYLOAD > MAX_TARGET_PAYLOAD {
    MAX_HOST_PAYLOAD
} else {
    MAX_TARGET_PAYLOAD
};
/// Largest frame on the wire: the length prefix and the payload.
pub const MAX_FRAME: usize = 2 + MAX_PAYLOAD;
const REPORT_BYTES: usize = 4 + 4 + 1 + 2 + 2;

const _: () = assert!(MAX_FRAME <= 4096);

/// A frame that cannot be encoded or decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// The payload ended inside a field.
    Truncated,
    /// Bytes were left after the last field.
    Trailing,
    /// An unknown kind byte.
    Kind(u8),
    /// A length field beyond its buffer's capacity.
    Length,
    /// The output buffer is too small.
    Overflow,
}

/// What the host sends.
// A scan frame is far larger than the others; no heap to box it in, and none needed: the
// target never holds one by value (it parses and encodes scan frames in place).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum HostFrame {
    /// Run one scan on these device words.
    Scan(Inputs),
    /// End of the run: answer [`TargetFrame::Final`], then exit.
    Stop,
    /// A watchdog reset of the board: restart from the reset vector (the target answers
    /// [`TargetFrame::Hello`] again once booted).
    Reset,
}

/// The device words of one scan, host → target.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Inputs {
    /// The host's scan counter (echoed in the answer).
    pub scan: u32,
    /// The ADC's answer to the read-all command; `None`: its SPI bus failed.
    pub adc: Option<[u8; ADC_BYTES]>,
    /// Bit `i` set: input pin `i` reads high.
    pub pin_levels: u64,
    /// Bit `i` set: input pin `i` cannot be read.
    pub pin_errors: u64,
    /// Bytes that arrived from the SRC since the previous scan.
    pub src_rx: Vec<u8, LINK_BYTES>,
    /// Bytes that arrived from the antenna servo controller since the previous scan.
    pub asc_rx: Vec<u8, LINK_BYTES>,
}

impl Inputs {
    /// A scan with no readings: ADC failed, every pin low, nothing received.
    pub fn empty(scan: u32) -> Self {
        Self {
            scan,
            adc: None,
            pin_levels: 0,
            pin_errors: 0,
            src_rx: Vec::new(),
            asc_rx: Vec::new(),
        }
    }
}

/// What the target sends.
// A scan frame is far larger than the others; no heap to box it in, and none needed: the
// target never holds one by value (it parses and encodes scan frames in place).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TargetFrame {
    /// Booted and ready for the first scan.
    Hello(Hello),
    /// What one scan wrote.
    Scan(Outputs),
    /// The answer to [`HostFrame::Stop`].
    Final(Final),
}

/// The target's greeting after boot.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Hello {
    /// [`FORMAT_VERSION`] of the target's build.
    pub version: u16,
    /// SysTick clock \[Hz\].
    pub core_clock_hz: u32,
    /// SysTick ticks taken by a loop of [`Hello::calib_instructions`] instructions.
    pub calib_ticks: u32,
    /// Instructions of the calibration loop.
    pub calib_instructions: u32,
    /// The image's name and version, e.g. `srdc 0.1.0 (pil)`.
    pub image: Vec<u8, IMAGE_NAME_BYTES>,
}

/// What one scan wrote to the devices, target → host.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outputs {
    /// The scan counter of the [`Inputs`] this answers.
    pub scan: u32,
    /// The cabinet's report of the scan (target clock).
    pub report: ScanReport,
    /// SysTick ticks from the end of the frame's receipt to the start of this answer: the
    /// whole `Cabinet::scan`.
    pub ticks: u32,
    /// Bit `i` set: output pin `i` was written this scan.
    pub pins_written: u16,
    /// Bit `i` set: output pin `i` was last driven high.
    pub pin_levels: u16,
    /// Watchdog feeds this scan.
    pub watchdog_feeds: u8,
    /// The bytes clocked out to the DAC, one entry per SPI transaction.
    pub dac: Vec<Vec<u8, DAC_TRANSACTION_BYTES>, DAC_TRANSACTIONS>,
    /// Bytes written to the SRC link.
    pub src_tx: Vec<u8, LINK_BYTES>,
}

impl Outputs {
    /// Ready for scan `scan`: nothing written yet except that output pins keep their levels
    /// (a pin holds its level until written). In place, without a copy on the stack.
    pub fn begin(&mut self, scan: u32) {
        self.scan = scan;
        self.report = ScanReport::default();
        self.ticks = 0;
        self.pins_written = 0;
        self.watchdog_feeds = 0;
        self.dac.clear();
        self.src_tx.clear();
    }

    /// Nothing written yet, for scan `scan`.
    pub fn new(scan: u32) -> Self {
        Self {
            scan,
            report: ScanReport::default(),
            ticks: 0,
            pins_written: 0,
            pin_levels: 0,
            watchdog_feeds: 0,
            dac: Vec::new(),
            src_tx: Vec::new(),
        }
    }
}

/// The target's figures at the end of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Final {
    /// Scans the target ran since its last boot.
    pub scans: u32,
    /// Stack in use when the scan loop starts: `main`'s frame, which holds the controller and
    /// cabinet state \[bytes\].
    pub stack_main_frame_bytes: u32,
    /// Deepest stack from the board's start-up to the scan loop [bytes, from the top].
    pub stack_startup_bytes: u32,
    /// Deepest stack below the scan loop over every scan, exception frames included \[bytes\].
    pub stack_scan_bytes: u32,
}

/// The input pins of `pins` in frame order.
pub fn inputs_of<I, O>(pins: &mut CabinetPins<I, O>) -> impl Iterator<Item = &mut I> {
    pins.limits
        .iter_mut()
        .flatten()
        .chain(pins.drive_ready.iter_mut())
        .chain(core::iter::once(&mut pins.estop))
        .chain(core::iter::once(&mut pins.rotation_home))
}

/// The output pins of `pins` in frame order.
pub fn outputs_of<I, O>(pins: &mut CabinetPins<I, O>) -> impl Iterator<Item = &mut O> {
    pins.enables
        .iter_mut()
        .chain(pins.brake_releases.iter_mut())
}

/// Writes `payload` into `out` with its length prefix; returns the frame's length.
fn finish(out: &mut [u8], payload_len: usize) -> Result<usize, FrameError> {
    let len = u16::try_from(payload_len).map_err(|_| FrameError::Overflow)?;
    let prefix = out.get_mut(..2).ok_or(FrameError::Overflow)?;
    prefix.copy_from_slice(&len.to_le_bytes());
    Ok(2 + payload_len)
}

/// The payload length announced by a frame's first two bytes.
pub fn payload_len(prefix: [u8; 2]) -> Result<usize, FrameError> {
    let n = usize::from(u16::from_le_bytes(prefix));
    if n == 0 || n > MAX_PAYLOAD {
        Err(FrameError::Length)
    } else {
        Ok(n)
    }
}

impl HostFrame {
    /// Encodes the frame (length prefix included) into `out`; returns its length.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, FrameError> {
        let mut w = Writer::new(out.get_mut(2..).ok_or(FrameError::Overflow)?);
        match self {
            HostFrame::Scan(i) => {
                w.u8(HOST_SCAN)?;
                w.u32(i.scan)?;
                w.u8(u8::from(i.adc.is_some()))?;
                w.bytes(&i.adc.unwrap_or([0; ADC_BYTES]))?;
                w.u64(i.pin_levels)?;
                w.u64(i.pin_errors)?;
                w.block(&i.src_rx)?;
                w.block(&i.asc_rx)?;
            }
            HostFrame::Stop => w.u8(HOST_STOP)?,
            HostFrame::Reset => w.u8(HOST_RESET)?,
        }
        let n = w.pos;
        finish(out, n)
    }

    /// Decodes a payload (without its length prefix).
    pub fn decode(payload: &[u8]) -> Result<Self, FrameError> {
        Ok(match parse_host(payload)? {
            (HostCommand::Scan, Some(l)) => HostFrame::Scan(Inputs {
                scan: l.scan,
                adc: l.adc(payload).copied(),
                pin_levels: l.pin_levels,
                pin_errors: l.pin_errors,
                src_rx: Vec::from_slice(l.src_rx(payload)).map_err(|_| FrameError::Length)?,
                asc_rx: Vec::from_slice(l.asc_rx(payload)).map_err(|_| FrameError::Length)?,
            }),
            (HostCommand::Scan, None) => return Err(FrameError::Truncated),
            (HostCommand::Stop, _) => HostFrame::Stop,
            (HostCommand::Reset, _) => HostFrame::Reset,
        })
    }
}

/// The kind of a [`HostFrame`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HostCommand {
    /// [`HostFrame::Scan`].
    Scan,
    /// [`HostFrame::Stop`].
    Stop,
    /// [`HostFrame::Reset`].
    Reset,
}

/// Where the fields of a validated scan frame are in its payload. Parsing it takes the same
/// few instructions whatever the frame holds, and every field is then read in place: the
/// target's board latches a frame in constant time at the scan tick, so the scan's clock
/// reading keeps a constant offset from the tick (variable-length decoding before the scan
/// would jitter it by microseconds, and with it the elevation estimate).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScanLayout {
    /// The host's scan counter.
    pub scan: u32,
    /// The ADC bytes are valid (the converter's bus did not fail).
    adc_ok: bool,
    /// Bit `i` set: input pin `i` reads high.
    pub pin_levels: u64,
    /// Bit `i` set: input pin `i` cannot be read.
    pub pin_errors: u64,
    src_len: usize,
    asc_len: usize,
}

const SCAN_FIXED: usize = 1 + 4 + 1 + ADC_BYTES + 8 + 8;
const ADC_AT: usize = 1 + 4 + 1;

impl ScanLayout {
    /// The ADC's read-all answer, if valid.
    pub fn adc<'a>(&self, payload: &'a [u8]) -> Option<&'a [u8; ADC_BYTES]> {
        if !self.adc_ok {
            return None;
        }
        payload.get(ADC_AT..ADC_AT + ADC_BYTES)?.try_into().ok()
    }

    /// The bytes received from the SRC.
    pub fn src_rx<'a>(&self, payload: &'a [u8]) -> &'a [u8] {
        let at = SCAN_FIXED + 2;
        payload.get(at..at + self.src_len).unwrap_or_default()
    }

    /// The bytes received from the antenna servo controller.
    pub fn asc_rx<'a>(&self, payload: &'a [u8]) -> &'a [u8] {
        let at = SCAN_FIXED + 2 + self.src_len + 2;
        payload.get(at..at + self.asc_len).unwrap_or_default()
    }
}

/// Validates a host payload (without its length prefix): its kind, and for a scan the lengths
/// of its fields against the payload's, in constant time.
pub fn parse_host(payload: &[u8]) -> Result<(HostCommand, Option<ScanLayout>), FrameError> {
    let mut r = Reader::new(payload);
    let command = match r.u8()? {
        HOST_SCAN => HostCommand::Scan,
        HOST_STOP => HostCommand::Stop,
        HOST_RESET => HostCommand::Reset,
        k => return Err(FrameError::Kind(k)),
    };
    if command != HostCommand::Scan {
        r.end()?;
        return Ok((command, None));
    }
    let scan = r.u32()?;
    let adc_ok = r.u8()? != 0;
    r.take(ADC_BYTES)?;
    let pin_levels = r.u64()?;
    let pin_errors = r.u64()?;
    let src_len = usize::from(r.u16()?);
    r.take(src_len)?;
    let asc_len = usize::from(r.u16()?);
    r.take(asc_len)?;
    r.end()?;
    if src_len > LINK_BYTES || asc_len > LINK_BYTES {
        return Err(FrameError::Length);
    }
    Ok((
        command,
        Some(ScanLayout {
            scan,
            adc_ok,
            pin_levels,
            pin_errors,
            src_len,
            asc_len,
        }),
    ))
}

impl Outputs {
    /// Encodes these outputs as a [`TargetFrame::Scan`] (length prefix included) into `out`,
    /// without copying them into a frame first; returns its length.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, FrameError> {
        let mut w = Writer::new(out.get_mut(2..).ok_or(FrameError::Overflow)?);
        self.write(&mut w)?;
        let n = w.pos;
        finish(out, n)
    }

    fn write(&self, w: &mut Writer<'_>) -> Result<(), FrameError> {
        w.u8(TARGET_SCAN)?;
        w.u32(self.scan)?;
        let r = &self.report;
        w.u32(r.start_us)?;
        w.u32(r.exec_us)?;
        let flags = u8::from(r.adc_error)
            | u8::from(r.pin_error) << 1
            | u8::from(r.output_error) << 2
            | u8::from(r.watchdog_fed) << 3;
        w.u8(flags)?;
        w.u16(r.src_tx_dropped)?;
        w.u16(r.rx_errors)?;
        w.u32(self.ticks)?;
        w.u16(self.pins_written)?;
        w.u16(self.pin_levels)?;
        w.u8(self.watchdog_feeds)?;
        w.u8(u8::try_from(self.dac.len()).map_err(|_| FrameError::Length)?)?;
        for t in &self.dac {
            w.u8(u8::try_from(t.len()).map_err(|_| FrameError::Length)?)?;
            w.bytes(t)?;
        }
        w.block(&self.src_tx)
    }
}

impl TargetFrame {
    /// Encodes the frame (length prefix included) into `out`; returns its length.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, FrameError> {
        let mut w = Writer::new(out.get_mut(2..).ok_or(FrameError::Overflow)?);
        match self {
            TargetFrame::Hello(h) => {
                w.u8(TARGET_HELLO)?;
                w.u16(h.version)?;
                w.u32(h.core_clock_hz)?;
                w.u32(h.calib_ticks)?;
                w.u32(h.calib_instructions)?;
                w.u8(u8::try_from(h.image.len()).map_err(|_| FrameError::Length)?)?;
                w.bytes(&h.image)?;
            }
            TargetFrame::Scan(o) => o.write(&mut w)?,
            TargetFrame::Final(f) => {
                w.u8(TARGET_FINAL)?;
                w.u32(f.scans)?;
                w.u32(f.stack_main_frame_bytes)?;
                w.u32(f.stack_startup_bytes)?;
                w.u32(f.stack_scan_bytes)?;
            }
        }
        let n = w.pos;
        finish(out, n)
    }

    /// Decodes a payload (without its length prefix).
    pub fn decode(payload: &[u8]) -> Result<Self, FrameError> {
        let mut r = Reader::new(payload);
        let frame = match r.u8()? {
            TARGET_HELLO => {
                let version = r.u16()?;
                let core_clock_hz = r.u32()?;
                let calib_ticks = r.u32()?;
                let calib_instructions = r.u32()?;
                let n = usize::from(r.u8()?);
                let image = Vec::from_slice(r.take(n)?).map_err(|_| FrameError::Length)?;
                TargetFrame::Hello(Hello {
                    version,
                    core_clock_hz,
                    calib_ticks,
                    calib_instructions,
                    image,
                })
            }
            TARGET_SCAN => {
                let scan = r.u32()?;
                let start_us = r.u32()?;
                let exec_us = r.u32()?;
                let flags = r.u8()?;
                let report = ScanReport {
                    start_us,
                    exec_us,
                    adc_error: flags & 1 != 0,
                    pin_error: flags & 2 != 0,
                    output_error: flags & 4 != 0,
                    watchdog_fed: flags & 8 != 0,
                    src_tx_dropped: r.u16()?,
                    rx_errors: r.u16()?,
                };
                let ticks = r.u32()?;
                let pins_written = r.u16()?;
                let pin_levels = r.u16()?;
                let watchdog_feeds = r.u8()?;
                let mut dac = Vec::new();
                for _ in 0..r.u8()? {
                    let n = usize::from(r.u8()?);
                    let t = Vec::from_slice(r.take(n)?).map_err(|_| FrameError::Length)?;
                    dac.push(t).map_err(|_| FrameError::Length)?;
                }
                TargetFrame::Scan(Outputs {
                    scan,
                    report,
                    ticks,
                    pins_written,
                    pin_levels,
                    watchdog_feeds,
                    dac,
                    src_tx: r.block()?,
                })
            }
            TARGET_FINAL => TargetFrame::Final(Final {
                scans: r.u32()?,
                stack_main_frame_bytes: r.u32()?,
                stack_startup_bytes: r.u32()?,
                stack_scan_bytes: r.u32()?,
            }),
            k => return Err(FrameError::Kind(k)),
        };
        r.end()?;
        Ok(frame)
    }
}

struct Writer<'a> {
    buf: &'a mut [u8],
    pos: usize,
}

impl<'a> Writer<'a> {
    fn new(buf: &'a mut [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    fn bytes(&mut self, b: &[u8]) -> Result<(), FrameError> {
        let end = self.pos.checked_add(b.len()).ok_or(FrameError::Overflow)?;
        self.buf
            .get_mut(self.pos..end)
            .ok_or(FrameError::Overflow)?
            .copy_from_slice(b);
        self.pos = end;
        Ok(())
    }

    fn u8(&mut self, v: u8) -> Result<(), FrameError> {
        self.bytes(&[v])
    }

    fn u16(&mut self, v: u16) -> Result<(), FrameError> {
        self.bytes(&v.to_le_bytes())
    }

    fn u32(&mut self, v: u32) -> Result<(), FrameError> {
        self.bytes(&v.to_le_bytes())
    }

    fn u64(&mut self, v: u64) -> Result<(), FrameError> {
        self.bytes(&v.to_le_bytes())
    }

    /// A `u16` length, then the bytes.
    fn block(&mut self, b: &[u8]) -> Result<(), FrameError> {
        self.u16(u16::try_from(b.len()).map_err(|_| FrameError::Length)?)?;
        self.bytes(b)
    }
}

struct Reader<'a> {
    buf: &'a [u8],
}

impl<'a> Reader<'a> {
    fn new(buf: &'a [u8]) -> Self {
        Self { buf }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], FrameError> {
        if n > self.buf.len() {
            return Err(FrameError::Truncated);
        }
        let (head, rest) = self.buf.split_at(n);
        self.buf = rest;
        Ok(head)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], FrameError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }

    fn u8(&mut self) -> Result<u8, FrameError> {
        Ok(u8::from_le_bytes(self.array()?))
    }

    fn u16(&mut self) -> Result<u16, FrameError> {
        Ok(u16::from_le_bytes(self.array()?))
    }

    fn u32(&mut self) -> Result<u32, FrameError> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    fn u64(&mut self) -> Result<u64, FrameError> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    fn block<const N: usize>(&mut self) -> Result<Vec<u8, N>, FrameError> {
        let n = usize::from(self.u16()?);
        Vec::from_slice(self.take(n)?).map_err(|_| FrameError::Length)
    }

    fn end(&self) -> Result<(), FrameError> {
        if self.buf.is_empty() {
            Ok(())
        } else {
            Err(FrameError::Trailing)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip_host(f: &HostFrame) {
        let mut buf = [0u8; MAX_FRAME];
        let n = f.encode(&mut buf).unwrap();
        let len = payload_len([buf[0], buf[1]]).unwrap();
        assert_eq!(len + 2, n);
        assert_eq!(&HostFrame::decode(&buf[2..n]).unwrap(), f);
    }

    fn roundtrip_target(f: &TargetFrame) {
        let mut buf = [0u8; MAX_FRAME];
        let n = f.encode(&mut buf).unwrap();
        assert_eq!(payload_len([buf[0], buf[1]]).unwrap() + 2, n);
        assert_eq!(&TargetFrame::decode(&buf[2..n]).unwrap(), f);
    }

    #[test]
    fn full_frames_round_trip_and_fit() {
        let mut adc = [0u8; ADC_BYTES];
        adc.iter_mut().enumerate().for_each(|(i, b)| *b = i as u8);
        let full = |fill: u8| Vec::from_slice(&[fill; LINK_BYTES]).unwrap();
        roundtrip_host(&HostFrame::Scan(Inputs {
            scan: 0xDEAD_BEEF,
            adc: Some(adc),
            pin_levels: (1 << INPUT_PINS) - 1,
            pin_errors: 1 << 37,
            src_rx: full(0xA5),
            asc_rx: full(0),
        }));
        roundtrip_host(&HostFrame::Scan(Inputs::empty(3)));
        roundtrip_host(&HostFrame::Stop);
        roundtrip_host(&HostFrame::Reset);
        let mut o = Outputs::new(7);
        o.report = ScanReport {
            start_us: 20_001,
            exec_us: 321,
            adc_error: true,
            pin_error: false,
            output_error: true,
            src_tx_dropped: 2,
            rx_errors: 3,
            watchdog_fed: true,
        };
        o.ticks = 12_345;
        o.pins_written = 0xFFFF;
        o.pin_levels = 0x00F0;
        o.watchdog_feeds = 1;
        for _ in 0..DAC_TRANSACTIONS {
            o.dac
                .push(Vec::from_slice(&[0x5A; DAC_TRANSACTION_BYTES]).unwrap())
                .unwrap();
        }
        o.src_tx = full(0x11);
        roundtrip_target(&TargetFrame::Scan(o));
        roundtrip_target(&TargetFrame::Hello(Hello {
            version: FORMAT_VERSION,
            core_clock_hz: 25_000_000,
            calib_ticks: 160_002,
            calib_instructions: 100_002,
            image: Vec::from_slice(b"srdc 0.1.0 (pil)").unwrap(),
        }));
        roundtrip_target(&TargetFrame::Final(Final {
            scans: 34_950,
            stack_main_frame_bytes: 5_300,
            stack_startup_bytes: 5_400,
            stack_scan_bytes: 300,
        }));
    }

    #[test]
    fn bad_payloads_are_refused() {
        assert_eq!(HostFrame::decode(&[]), Err(FrameError::Truncated));
        assert_eq!(HostFrame::decode(&[0x7F]), Err(FrameError::Kind(0x7F)));
        assert_eq!(
            HostFrame::decode(&[HOST_STOP, 0]),
            Err(FrameError::Trailing)
        );
        assert_eq!(
            HostFrame::decode(&[HOST_SCAN, 1, 2]),
            Err(FrameError::Truncated)
        );
        // A link block longer than a link buffer.
        let mut buf = [0u8; MAX_FRAME];
        let n = HostFrame::Scan(Inputs::empty(1)).encode(&mut buf).unwrap();
        let src_len_at = 2 + 1 + 4 + 1 + ADC_BYTES + 16;
        buf[src_len_at..src_len_at + 2].copy_from_slice(&(LINK_BYTES as u16 + 1).to_le_bytes());
        assert_eq!(
            HostFrame::decode(&buf[2..n]),
            Err(FrameError::Truncated),
            "the announced bytes are not there"
        );
        assert_eq!(payload_len([0, 0]), Err(FrameError::Length));
        assert_eq!(
            payload_len(((MAX_PAYLOAD + 1) as u16).to_le_bytes()),
            Err(FrameError::Length)
        );
        assert_eq!(
            TargetFrame::Final(Final::default()).encode(&mut [0u8; 8]),
            Err(FrameError::Overflow)
        );
    }
}

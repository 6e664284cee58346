//! The cabinet's devices on the PIL board: the firmware's HAL traits over the scan's frame.
//!
//! Every device reaches one [`Exchange`] through an [`Access`]: the host's frame for the scan
//! in progress (read in place through its [`ScanLayout`]) and the [`Outputs`] the scan has
//! written so far. The board's transport takes a received frame with [`Exchange::take_frame`]
//! before `Cabinet::scan` and sends [`Exchange::encode_answer`] after it, so the cabinet and
//! the controller run unchanged.
//!
//! What each device does:
//! - **ADC**: serves the read-all transaction of `firmware::image` (`Write([0xA5])`, then
//!   39 bytes read) from the frame's ADC bytes; any other transaction, or a frame whose ADC
//!   failed, is an SPI error (the cabinet then reads the fault code).
//! - **DAC**: records the bytes clocked out (MOSI) of each transaction; reads clock zeros.
//! - **pins**: an input reads its level bit (or fails with its error bit); an output records
//!   the level driven.
//! - **serial**: the SRC and elevation ports read the frame's received bytes in order and
//!   return `WouldBlock` after the last; the SRC port queues written bytes up to
//!   [`LINK_BYTES`](firmware::image::LINK_BYTES) (then `WouldBlock`, which the cabinet counts as dropped).
//! - **watchdog**: counts feeds.
//!
//! A device finding the exchange already in use (which the scan never does) fails its
//! operation rather than panicking.

use core::cell::RefCell;

use embedded_hal::{digital, spi};
use firmware::cabinet::CabinetPins;
use firmware::hal::{serial, InputPin, Operation, OutputPin, SpiDevice, Watchdog};
use firmware::image::ADC_CMD_READ_ALL;
use heapless::Vec;

use crate::frame::{
    inputs_of, outputs_of, parse_host, payload_len, FrameError, HostCommand, Outputs, ScanLayout,
    ADC_BYTES, DAC_TRANSACTION_BYTES, MAX_FRAME,
};

/// The scan in progress: the host's frame as received, what the scan wrote.
///
/// The frame stays as it came (length prefix included); [`Exchange::take_frame`] validates it
/// in constant time and the devices read their fields in place, so latching a frame at the
/// scan tick takes the same time whatever it carries. The same buffer then carries the answer
/// ([`Exchange::encode_answer`]).
#[derive(Debug)]
pub struct Exchange {
    frame: [u8; MAX_FRAME],
    /// Bytes of `frame` received so far.
    received: usize,
    /// The scan frame being served (`None` before the first, after the answer).
    layout: Option<ScanLayout>,
    src_read: usize,
    asc_read: usize,
    outputs: Outputs,
}

impl Exchange {
    /// Before the first frame: no readings (every read fails or reads low).
    pub const fn new() -> Self {
        Self {
            frame: [0; MAX_FRAME],
            received: 0,
            layout: None,
            src_read: 0,
            asc_read: 0,
            outputs: Outputs {
                scan: 0,
                report: firmware::cabinet::ScanReport {
                    start_us: 0,
                    exec_us: 0,
                    adc_error: false,
                    pin_error: false,
                    output_error: false,
                    src_tx_dropped: 0,
                    rx_errors: 0,
                    watchdog_fed: false,
                },
                ticks: 0,
                pins_written: 0,
                pin_levels: 0,
                watchdog_feeds: 0,
                dac: Vec::new(),
                src_tx: Vec::new(),
            },
        }
    }

    /// Where the transport puts the next bytes from the host: up to the end of the frame once
    /// its length is known, empty when a frame is whole. (Before the length is in, the whole
    /// buffer: in lockstep nothing follows a frame, so one read takes it all.)
    pub fn receive_space(&mut self) -> &mut [u8] {
        let end = self.frame_end().unwrap_or(MAX_FRAME).max(self.received);
        self.frame.get_mut(self.received..end).unwrap_or_default()
    }

    /// `n` bytes were put in [`Exchange::receive_space`].
    pub fn received(&mut self, n: usize) {
        self.received = self.received.saturating_add(n).min(MAX_FRAME);
    }

    /// The end of the frame being received, once its length prefix is in.
    fn frame_end(&self) -> Option<usize> {
        match self.frame.get(..2) {
            Some(&[lo, hi]) if self.received >= 2 => {
                Some(2 + payload_len([lo, hi]).unwrap_or(MAX_FRAME - 2))
            }
            _ => None,
        }
    }

    /// Once a whole frame is in: validates it and, for a scan, serves its words to the devices
    /// with the outputs starting empty (output pins keep their levels). `Ok(None)` while the
    /// frame is incomplete; [`FrameError::Trailing`] if bytes followed it (the host must wait
    /// for each answer).
    pub fn take_frame(&mut self) -> Result<Option<HostCommand>, FrameError> {
        let Some(end) = self.frame_end() else {
            return Ok(None);
        };
        if self.received < end {
            return Ok(None);
        }
        let sent_ahead = self.received > end;
        self.received = 0;
        if sent_ahead {
            return Err(FrameError::Trailing);
        }
        if let Some(&[lo, hi]) = self.frame.get(..2) {
            payload_len([lo, hi])?;
        }
        let (command, layout) = parse_host(self.frame.get(2..end).unwrap_or_default())?;
        self.layout = layout;
        if let Some(l) = layout {
            self.outputs.begin(l.scan);
            self.src_read = 0;
            self.asc_read = 0;
        }
        Ok(Some(command))
    }

    fn payload(&self) -> &[u8] {
        self.frame.get(2..).unwrap_or_default()
    }

    /// What the scan wrote.
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    /// What the scan wrote, to complete with the report and timing.
    pub fn outputs_mut(&mut self) -> &mut Outputs {
        &mut self.outputs
    }

    /// Encodes the outputs as the answer, into the frame buffer (the host's frame is done
    /// with); returns the bytes to send.
    pub fn encode_answer(&mut self) -> Result<&[u8], FrameError> {
        self.layout = None;
        let n = self.outputs.encode(&mut self.frame)?;
        Ok(self.frame.get(..n).unwrap_or_default())
    }
}

impl Default for Exchange {
    fn default() -> Self {
        Self::new()
    }
}

/// How a device reaches the one [`Exchange`]: on the target a zero-sized handle to a
/// `static` (so 54 pins cost 54 bytes), in host tests a `&RefCell`.
pub trait Access: Copy {
    /// Runs `f` on the exchange; `None` if it is in use (never during a scan).
    fn with<R>(self, f: impl FnOnce(&mut Exchange) -> R) -> Option<R>;
}

impl Access for &RefCell<Exchange> {
    fn with<R>(self, f: impl FnOnce(&mut Exchange) -> R) -> Option<R> {
        self.try_borrow_mut().ok().map(|mut ex| f(&mut ex))
    }
}

/// Every device of the PIL board, ready to hand to `firmware::cabinet::Cabinet`.
pub struct Devices<X: Access> {
    /// Digital inputs and outputs.
    pub pins: CabinetPins<PilInput<X>, PilOutput<X>>,
    /// Transducer ADC.
    pub adc: PilAdc<X>,
    /// Rate-command DAC.
    pub dac: PilDac<X>,
    /// SRC link.
    pub src: PilSerial<X>,
    /// Elevation (ASC) link (receive only).
    pub asc: PilSerial<X>,
    /// Watchdog.
    pub watchdog: PilWatchdog<X>,
}

impl<X: Access> Devices<X> {
    /// All devices over `exchange`, the pins numbered in frame order.
    pub fn new(exchange: X) -> Self {
        let input = || PilInput { exchange, bit: 0 };
        let output = || PilOutput { exchange, bit: 0 };
        let mut pins = CabinetPins {
            limits: core::array::from_fn(|_| core::array::from_fn(|_| input())),
            drive_ready: core::array::from_fn(|_| input()),
            estop: input(),
            rotation_home: input(),
            enables: core::array::from_fn(|_| output()),
            brake_releases: core::array::from_fn(|_| output()),
        };
        for (i, p) in inputs_of(&mut pins).enumerate() {
            p.bit = i as u8;
        }
        for (i, p) in outputs_of(&mut pins).enumerate() {
            p.bit = i as u8;
        }
        Self {
            pins,
            adc: PilAdc { exchange },
            dac: PilDac { exchange },
            src: PilSerial {
                exchange,
                link: Port::Src,
            },
            asc: PilSerial {
                exchange,
                link: Port::Asc,
            },
            watchdog: PilWatchdog { exchange },
        }
    }
}

/// An input pin: one bit of the frame's pin levels.
pub struct PilInput<X> {
    exchange: X,
    bit: u8,
}

impl<X: Access> digital::ErrorType for PilInput<X> {
    type Error = digital::ErrorKind;
}

impl<X: Access> InputPin for PilInput<X> {
    fn is_high(&mut self) -> Result<bool, Self::Error> {
        let mask = 1u64 << (self.bit & 63);
        let (levels, errors) = self
            .exchange
            .with(|ex| ex.layout.map(|l| (l.pin_levels, l.pin_errors)))
            .flatten()
            .ok_or(digital::ErrorKind::Other)?;
        if errors & mask != 0 {
            return Err(digital::ErrorKind::Other);
        }
        Ok(levels & mask != 0)
    }

    fn is_low(&mut self) -> Result<bool, Self::Error> {
        self.is_high().map(|h| !h)
    }
}

/// An output pin: records the level it is driven to.
pub struct PilOutput<X> {
    exchange: X,
    bit: u8,
}

impl<X: Access> PilOutput<X> {
    fn drive(&mut self, high: bool) -> Result<(), digital::ErrorKind> {
        let mask = 1u16 << (self.bit & 15);
        self.exchange
            .with(|ex| {
                let o = &mut ex.outputs;
                o.pins_written |= mask;
                if high {
                    o.pin_levels |= mask;
                } else {
                    o.pin_levels &= !mask;
                }
            })
            .ok_or(digital::ErrorKind::Other)
    }
}

impl<X: Access> digital::ErrorType for PilOutput<X> {
    type Error = digital::ErrorKind;
}

impl<X: Access> OutputPin for PilOutput<X> {
    fn set_low(&mut self) -> Result<(), Self::Error> {
        self.drive(false)
    }

    fn set_high(&mut self) -> Result<(), Self::Error> {
        self.drive(true)
    }
}

/// The transducer ADC: answers the read-all transaction from the frame.
pub struct PilAdc<X> {
    exchange: X,
}

impl<X: Access> spi::ErrorType for PilAdc<X> {
    type Error = spi::ErrorKind;
}

impl<X: Access> SpiDevice for PilAdc<X> {
    fn transaction(&mut self, ops: &mut [Operation<'_, u8>]) -> Result<(), Self::Error> {
        self.exchange
            .with(
                |ex| match (ex.layout.and_then(|l| l.adc(ex.payload())), ops) {
                    (Some(words), [Operation::Write([ADC_CMD_READ_ALL]), Operation::Read(buf)])
                        if buf.len() == ADC_BYTES =>
                    {
                        buf.copy_from_slice(words);
                        Ok(())
                    }
                    _ => Err(spi::ErrorKind::Other),
                },
            )
            .unwrap_or(Err(spi::ErrorKind::Other))
    }
}

/// The rate-command DAC: records the bytes of each transaction.
pub struct PilDac<X> {
    exchange: X,
}

impl<X: Access> spi::ErrorType for PilDac<X> {
    type Error = spi::ErrorKind;
}

impl<X: Access> SpiDevice for PilDac<X> {
    fn transaction(&mut self, ops: &mut [Operation<'_, u8>]) -> Result<(), Self::Error> {
        let mut mosi: Vec<u8, DAC_TRANSACTION_BYTES> = Vec::new();
        let mut clock_out = |bytes: &[u8], pad_to: usize| -> Result<(), spi::ErrorKind> {
            mosi.extend_from_slice(bytes)
                .map_err(|_| spi::ErrorKind::Other)?;
            // Past the bytes given, MOSI idles low.
            for _ in bytes.len()..pad_to {
                mosi.push(0).map_err(|_| spi::ErrorKind::Other)?;
            }
            Ok(())
        };
        for op in ops.iter_mut() {
            match op {
                Operation::Write(w) => clock_out(w, 0)?,
                Operation::Transfer(r, w) => {
                    clock_out(w, r.len())?;
                    r.fill(0);
                }
                Operation::TransferInPlace(b) => {
                    clock_out(b, 0)?;
                    b.fill(0);
                }
                Operation::Read(r) => {
                    clock_out(&[], r.len())?;
                    r.fill(0);
                }
                Operation::DelayNs(_) => {}
            }
        }
        self.exchange
            .with(|ex| ex.outputs.dac.push(mosi).map_err(|_| spi::ErrorKind::Other))
            .unwrap_or(Err(spi::ErrorKind::Other))
    }
}

#[derive(Clone, Copy)]
enum Port {
    Src,
    Asc,
}

/// A serial port: reads the frame's received bytes, queues written ones (SRC only).
pub struct PilSerial<X> {
    exchange: X,
    link: Port,
}

impl<X: Access> serial::ErrorType for PilSerial<X> {
    type Error = serial::ErrorKind;
}

impl<X: Access> serial::Read<u8> for PilSerial<X> {
    fn read(&mut self) -> nb::Result<u8, Self::Error> {
        let link = self.link;
        self.exchange
            .with(|ex| {
                let layout = ex.layout.ok_or(nb::Error::WouldBlock)?;
                let payload = ex.frame.get(2..).unwrap_or_default();
                let (bytes, pos) = match link {
                    Port::Src => (layout.src_rx(payload), &mut ex.src_read),
                    Port::Asc => (layout.asc_rx(payload), &mut ex.asc_read),
                };
                let b = bytes.get(*pos).copied().ok_or(nb::Error::WouldBlock)?;
                *pos += 1;
                Ok(b)
            })
            .unwrap_or(Err(nb::Error::Other(serial::ErrorKind::Other)))
    }
}

impl<X: Access> serial::Write<u8> for PilSerial<X> {
    fn write(&mut self, word: u8) -> nb::Result<(), Self::Error> {
        match self.link {
            Port::Src => self
                .exchange
                .with(|ex| {
                    ex.outputs
                        .src_tx
                        .push(word)
                        .map_err(|_| nb::Error::WouldBlock)
                })
                .unwrap_or(Err(nb::Error::Other(serial::ErrorKind::Other))),
            // The elevation link has no transmit line.
            Port::Asc => Err(nb::Error::Other(serial::ErrorKind::Other)),
        }
    }

    fn flush(&mut self) -> nb::Result<(), Self::Error> {
        Ok(())
    }
}

/// The watchdog: counts feeds (the host's harness times them).
pub struct PilWatchdog<X> {
    exchange: X,
}

impl<X: Access> Watchdog for PilWatchdog<X> {
    fn feed(&mut self) {
        self.exchange.with(|ex| {
            ex.outputs.watchdog_feeds = ex.outputs.watchdog_feeds.saturating_add(1);
        });
    }
}

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;
    use firmware::cabinet::Cabinet;
    use firmware::controller::Controller;
    use firmware::hal::MonotonicClock;
    use firmware::image::{Drives, LimitSwitches, ADC_FAULT_CODE, DAC_CMD_WRITE_ALL};
    use firmware::settings::Settings;

    use crate::frame::{HostFrame, Inputs, TargetFrame};

    struct Clock(u32);
    impl MonotonicClock for Clock {
        fn now_us(&mut self) -> u32 {
            self.0 = self.0.wrapping_add(50);
            self.0
        }
    }

    type X<'a> = &'a RefCell<Exchange>;
    type PilCabinet<'a> = Cabinet<
        PilInput<X<'a>>,
        PilOutput<X<'a>>,
        PilAdc<X<'a>>,
        PilDac<X<'a>>,
        PilSerial<X<'a>>,
        PilSerial<X<'a>>,
        Clock,
        PilWatchdog<X<'a>>,
    >;

    /// The scan frame of `inputs`, through the encoder and the exchange's receive path, in
    /// two parts as a FIFO may deliver it.
    fn receive(ex: &RefCell<Exchange>, inputs: Inputs) {
        let mut buf = [0u8; MAX_FRAME];
        let n = HostFrame::Scan(inputs).encode(&mut buf).unwrap();
        let mut ex = ex.borrow_mut();
        for part in [&buf[..n / 2], &buf[n / 2..n]] {
            assert_eq!(ex.take_frame(), Ok(None));
            let space = ex.receive_space();
            space[..part.len()].copy_from_slice(part);
            ex.received(part.len());
        }
        assert!(ex.receive_space().is_empty(), "a whole frame is in");
        assert_eq!(ex.take_frame(), Ok(Some(HostCommand::Scan)));
    }

    fn cabinet(ex: &RefCell<Exchange>) -> PilCabinet<'_> {
        let d = Devices::new(ex);
        Cabinet::new(d.pins, d.adc, d.dac, d.src, d.asc, Clock(0), d.watchdog)
    }

    #[test]
    fn the_cabinet_reads_the_frame_and_its_writes_land_in_the_outputs() {
        let ex = RefCell::new(Exchange::new());
        let mut cab = cabinet(&ex);
        let mut c = Controller::new(Settings::default()).unwrap();
        let mut adc = [0u8; ADC_BYTES];
        adc[..3].copy_from_slice(&10_000i32.to_be_bytes()[1..]);
        adc[3..6].copy_from_slice(&(-25_000i32).to_be_bytes()[1..]);
        let mut inputs = Inputs::empty(9);
        inputs.adc = Some(adc);
        // Every pin high (switches closed, drives ready, e-stop closed, at home) except
        // y2's pre+ limit (pin 2 × 4 + 0); the home switch (pin 37) cannot be read.
        inputs.pin_levels = ((1u64 << 38) - 1) & !(1 << 8);
        inputs.pin_errors = 1 << 37;
        inputs.src_rx.extend_from_slice(&[0, 1, 2]).unwrap();
        receive(&ex, inputs);
        let report = cab.scan(&mut c);
        let img = cab.input_image();
        assert_eq!(img.adc_raw[0], 10_000);
        assert_eq!(img.adc_raw[1], -25_000);
        assert_eq!(img.limits[2], LimitSwitches::PRE_POS);
        assert_eq!(img.limits[0], LimitSwitches::empty());
        assert_eq!(img.drive_ready, Drives::all());
        assert!(img.estop_ok && !img.rotation_home && report.pin_error);
        assert_eq!(&img.src_rx[..], &[0, 1, 2]);
        let out = ex.borrow().outputs().clone();
        // The answer goes out through the same buffer and decodes to the same outputs.
        let answer = ex.borrow_mut().encode_answer().unwrap().to_vec();
        assert_eq!(
            TargetFrame::decode(&answer[2..]).unwrap(),
            TargetFrame::Scan(out.clone())
        );
        assert_eq!(out.scan, 9);
        assert_eq!(out.dac.len(), 1);
        assert_eq!(out.dac[0].len(), 17);
        assert_eq!(out.dac[0][0], DAC_CMD_WRITE_ALL);
        assert_eq!(out.pins_written, 0xFFFF, "every enable and brake written");
        assert_eq!(out.pin_levels, 0, "off: disabled, brakes set");
        assert_eq!(out.watchdog_feeds, 1);
        assert_eq!(&out.src_tx[..], &c.output().src_tx[..]);
        assert!(!out.src_tx.is_empty(), "a status frame went out");
    }

    #[test]
    fn a_failed_adc_reads_the_fault_code_and_reads_past_the_end_block() {
        let ex = RefCell::new(Exchange::new());
        let mut cab = cabinet(&ex);
        let mut c = Controller::new(Settings::default()).unwrap();
        receive(&ex, Inputs::empty(1));
        let r = cab.scan(&mut c);
        assert!(r.adc_error);
        assert!(cab
            .input_image()
            .adc_raw
            .iter()
            .all(|w| *w == ADC_FAULT_CODE));
        // Another transaction shape than the read-all is refused.
        let mut adc = Devices::new(&ex).adc;
        let mut buf = [0u8; 3];
        assert!(adc
            .transaction(&mut [Operation::Write(&[0x00]), Operation::Read(&mut buf)])
            .is_err());
        let mut src = Devices::new(&ex).src;
        assert_eq!(serial::Read::read(&mut src), Err(nb::Error::WouldBlock));
    }
}

//! The cabinet's devices on the PIL board: the firmware's HAL traits over the scan's frame.
//!
//! Every device holds a reference to one [`Exchange`]: the [`Inputs`] the host sent for the
//! scan in progress and the [`Outputs`] the scan has written so far. The board's transport
//! puts a received frame in with [`Exchange::receive`] before `Cabinet::scan` and sends
//! [`Exchange::outputs`] after it, so the cabinet and the controller run unchanged.
//!
//! What each device does:
//! - **ADC**: serves the read-all transaction of `firmware::image` (`Write([0xA5])`, then
//!   21 bytes read) from the frame's ADC bytes; any other transaction, or a frame whose ADC
//!   failed, is an SPI error (the cabinet then reads the fault code).
//! - **DAC**: records the bytes clocked out (MOSI) of each transaction; reads clock zeros.
//! - **pins**: an input reads its level bit (or fails with its error bit); an output records
//!   the level driven.
//! - **serial**: the SRC and elevation ports read the frame's received bytes in order and
//!   return `WouldBlock` after the last; the SRC port queues written bytes up to
//!   [`LINK_BYTES`] (then `WouldBlock`, which the cabinet counts as dropped).
//! - **watchdog**: counts feeds.
//!
//! A device finding the exchange already borrowed (which the scan never does) fails its
//! operation rather than panicking.

use core::cell::RefCell;

use embedded_hal::{digital, spi};
use firmware::cabinet::CabinetPins;
use firmware::hal::{serial, InputPin, Operation, OutputPin, SpiDevice, Watchdog};
use firmware::image::{ADC_CMD_READ_ALL, LINK_BYTES};
use heapless::Vec;

use crate::frame::{
    decode_host_into, inputs_of, outputs_of, FrameError, HostCommand, Inputs, Outputs, ADC_BYTES,
    DAC_TRANSACTION_BYTES,
};

/// The scan in progress: what the host sent, what the scan wrote.
#[derive(Debug)]
pub struct Exchange {
    inputs: Inputs,
    src_read: usize,
    asc_read: usize,
    outputs: Outputs,
}

impl Exchange {
    /// Before the first frame: no readings (every read fails or reads low).
    pub const fn new() -> Self {
        Self {
            inputs: Inputs {
                scan: 0,
                adc: None,
                pin_levels: 0,
                pin_errors: 0,
                src_rx: Vec::new(),
                asc_rx: Vec::new(),
            },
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

    /// Takes the host's frame `payload` (without its length prefix) in place: for a scan, its
    /// words become what the devices serve and the outputs start empty (output pins keep
    /// their levels); a stop or reset frame changes nothing.
    pub fn receive(&mut self, payload: &[u8]) -> Result<HostCommand, FrameError> {
        let command = decode_host_into(payload, &mut self.inputs)?;
        if command == HostCommand::Scan {
            self.outputs.begin(self.inputs.scan);
            self.src_read = 0;
            self.asc_read = 0;
        }
        Ok(command)
    }

    /// What the scan wrote.
    pub fn outputs(&self) -> &Outputs {
        &self.outputs
    }

    /// What the scan wrote, to complete with the report and timing.
    pub fn outputs_mut(&mut self) -> &mut Outputs {
        &mut self.outputs
    }
}

impl Default for Exchange {
    fn default() -> Self {
        Self::new()
    }
}

type Shared<'a> = &'a RefCell<Exchange>;

/// Every device of the PIL board, ready to hand to `firmware::cabinet::Cabinet`.
pub struct Devices<'a> {
    /// Digital inputs and outputs.
    pub pins: CabinetPins<PilInput<'a>, PilOutput<'a>>,
    /// Transducer ADC.
    pub adc: PilAdc<'a>,
    /// Rate-command DAC.
    pub dac: PilDac<'a>,
    /// SRC link.
    pub src: PilSerial<'a>,
    /// Elevation (ASC) link (receive only).
    pub asc: PilSerial<'a>,
    /// Watchdog.
    pub watchdog: PilWatchdog<'a>,
}

impl<'a> Devices<'a> {
    /// All devices over `exchange`, the pins numbered in frame order.
    pub fn new(exchange: Shared<'a>) -> Self {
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
pub struct PilInput<'a> {
    exchange: Shared<'a>,
    bit: u8,
}

impl digital::ErrorType for PilInput<'_> {
    type Error = digital::ErrorKind;
}

impl InputPin for PilInput<'_> {
    fn is_high(&mut self) -> Result<bool, Self::Error> {
        let ex = self
            .exchange
            .try_borrow()
            .map_err(|_| digital::ErrorKind::Other)?;
        let mask = 1u64 << (self.bit & 63);
        if ex.inputs.pin_errors & mask != 0 {
            return Err(digital::ErrorKind::Other);
        }
        Ok(ex.inputs.pin_levels & mask != 0)
    }

    fn is_low(&mut self) -> Result<bool, Self::Error> {
        self.is_high().map(|h| !h)
    }
}

/// An output pin: records the level it is driven to.
pub struct PilOutput<'a> {
    exchange: Shared<'a>,
    bit: u8,
}

impl PilOutput<'_> {
    fn drive(&mut self, high: bool) -> Result<(), digital::ErrorKind> {
        let mut ex = self
            .exchange
            .try_borrow_mut()
            .map_err(|_| digital::ErrorKind::Other)?;
        let mask = 1u16 << (self.bit & 15);
        let o = &mut ex.outputs;
        o.pins_written |= mask;
        if high {
            o.pin_levels |= mask;
        } else {
            o.pin_levels &= !mask;
        }
        Ok(())
    }
}

impl digital::ErrorType for PilOutput<'_> {
    type Error = digital::ErrorKind;
}

impl OutputPin for PilOutput<'_> {
    fn set_low(&mut self) -> Result<(), Self::Error> {
        self.drive(false)
    }

    fn set_high(&mut self) -> Result<(), Self::Error> {
        self.drive(true)
    }
}

/// The transducer ADC: answers the read-all transaction from the frame.
pub struct PilAdc<'a> {
    exchange: Shared<'a>,
}

impl spi::ErrorType for PilAdc<'_> {
    type Error = spi::ErrorKind;
}

impl SpiDevice for PilAdc<'_> {
    fn transaction(&mut self, ops: &mut [Operation<'_, u8>]) -> Result<(), Self::Error> {
        let ex = self
            .exchange
            .try_borrow()
            .map_err(|_| spi::ErrorKind::Other)?;
        let words = ex.inputs.adc.as_ref().ok_or(spi::ErrorKind::Other)?;
        match ops {
            [Operation::Write([ADC_CMD_READ_ALL]), Operation::Read(buf)]
                if buf.len() == ADC_BYTES =>
            {
                buf.copy_from_slice(words);
                Ok(())
            }
            _ => Err(spi::ErrorKind::Other),
        }
    }
}

/// The rate-command DAC: records the bytes of each transaction.
pub struct PilDac<'a> {
    exchange: Shared<'a>,
}

impl spi::ErrorType for PilDac<'_> {
    type Error = spi::ErrorKind;
}

impl SpiDevice for PilDac<'_> {
    fn transaction(&mut self, ops: &mut [Operation<'_, u8>]) -> Result<(), Self::Error> {
        let mut ex = self
            .exchange
            .try_borrow_mut()
            .map_err(|_| spi::ErrorKind::Other)?;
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
        ex.outputs.dac.push(mosi).map_err(|_| spi::ErrorKind::Other)
    }
}

#[derive(Clone, Copy)]
enum Port {
    Src,
    Asc,
}

/// A serial port: reads the frame's received bytes, queues written ones (SRC only).
pub struct PilSerial<'a> {
    exchange: Shared<'a>,
    link: Port,
}

impl serial::ErrorType for PilSerial<'_> {
    type Error = serial::ErrorKind;
}

impl serial::Read<u8> for PilSerial<'_> {
    fn read(&mut self) -> nb::Result<u8, Self::Error> {
        let mut ex = self
            .exchange
            .try_borrow_mut()
            .map_err(|_| nb::Error::Other(serial::ErrorKind::Other))?;
        let ex = &mut *ex;
        let (bytes, pos) = match self.link {
            Port::Src => (&ex.inputs.src_rx, &mut ex.src_read),
            Port::Asc => (&ex.inputs.asc_rx, &mut ex.asc_read),
        };
        let b = bytes.get(*pos).copied().ok_or(nb::Error::WouldBlock)?;
        *pos += 1;
        Ok(b)
    }
}

impl serial::Write<u8> for PilSerial<'_> {
    fn write(&mut self, word: u8) -> nb::Result<(), Self::Error> {
        let mut ex = self
            .exchange
            .try_borrow_mut()
            .map_err(|_| nb::Error::Other(serial::ErrorKind::Other))?;
        match self.link {
            Port::Src => ex
                .outputs
                .src_tx
                .push(word)
                .map_err(|_| nb::Error::WouldBlock),
            // The elevation link has no transmit line.
            Port::Asc => Err(nb::Error::Other(serial::ErrorKind::Other)),
        }
    }

    fn flush(&mut self) -> nb::Result<(), Self::Error> {
        Ok(())
    }
}

/// The watchdog: counts feeds (the host's harness times them).
pub struct PilWatchdog<'a> {
    exchange: Shared<'a>,
}

impl Watchdog for PilWatchdog<'_> {
    fn feed(&mut self) {
        if let Ok(mut ex) = self.exchange.try_borrow_mut() {
            ex.outputs.watchdog_feeds = ex.outputs.watchdog_feeds.saturating_add(1);
        }
    }
}

// The drained link buffers are as large as the frame's.
const _: () = assert!(LINK_BYTES <= u16::MAX as usize);

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;
    use firmware::cabinet::Cabinet;
    use firmware::controller::Controller;
    use firmware::hal::MonotonicClock;
    use firmware::image::{ADC_FAULT_CODE, DAC_CMD_WRITE_ALL, LIMIT_PRE_POS};
    use firmware::settings::Settings;

    struct Clock(u32);
    impl MonotonicClock for Clock {
        fn now_us(&mut self) -> u32 {
            self.0 = self.0.wrapping_add(50);
            self.0
        }
    }

    type PilCabinet<'a> = Cabinet<
        PilInput<'a>,
        PilOutput<'a>,
        PilAdc<'a>,
        PilDac<'a>,
        PilSerial<'a>,
        PilSerial<'a>,
        Clock,
        PilWatchdog<'a>,
    >;

    /// The scan frame of `inputs`, through the encoder and `Exchange::receive`.
    fn receive(ex: &RefCell<Exchange>, inputs: Inputs) {
        let mut buf = [0u8; crate::frame::MAX_FRAME];
        let n = crate::frame::HostFrame::Scan(inputs)
            .encode(&mut buf)
            .unwrap();
        assert_eq!(ex.borrow_mut().receive(&buf[2..n]), Ok(HostCommand::Scan));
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
        assert_eq!(img.limits[2], LIMIT_PRE_POS);
        assert_eq!(img.limits[0], 0);
        assert_eq!(img.drive_ready, 0xFF);
        assert!(img.estop_ok && !img.rotation_home && report.pin_error);
        assert_eq!(&img.src_rx[..], &[0, 1, 2]);
        let out = ex.borrow().outputs().clone();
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

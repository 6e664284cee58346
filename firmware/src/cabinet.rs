//! The drive cabinet: the devices behind the HAL traits, and the scan wrapper around
//! [`Controller::step`].
//!
//! [`Cabinet::scan`] does, in order: clock → read every input into the [`InputImage`] →
//! `step` → write the [`OutputImage`] → feed the watchdog (only if the output image says so) →
//! measure the execution time, which goes into the NEXT image's `last_exec_us`.
//!
//! A HAL error never panics and never goes unnoticed: a failed ADC transaction reads as
//! [`ADC_FAULT_CODE`] on every channel; a pin that cannot be read reads as its fail-safe
//! value (limit tripped, drive not ready, e-stop open, home not actuated); a failed DAC or
//! output-pin write sets `output_fault` in the next image (the controller trips
//! `DRIVE_FAULT`); serial errors drop the byte (the frame's CRC then refuses the frame).
//! Word formats: [`crate::image`].

use crate::controller::Controller;
use crate::hal::{serial, InputPin, MonotonicClock, Operation, OutputPin, SpiDevice, Watchdog};
use crate::image::{
    Drives, InputImage, LimitSwitches, OutputImage, ADC_CHANNELS, ADC_CMD_READ_ALL, ADC_FAULT_CODE,
    DAC_CHANNELS, DAC_CMD_WRITE_ALL, DRIVES, LIMIT_AXES, LINK_BYTES,
};

/// The digital I/O of the cabinet, one erased pin type per direction.
///
/// Wiring (image.rs): limit switches, e-stop and drive-ready are normally closed, high = OK;
/// the rotation home switch reads high when actuated; an enable or brake-release pin driven
/// high enables the drive / releases the brake.
#[derive(Debug)]
pub struct CabinetPins<I, O> {
    /// Per axis (six jacks, rotation) `[pre+, pre−, final+, final−]`
    /// ([`LimitSwitches::PIN_ORDER`]).
    pub limits: [[I; 4]; LIMIT_AXES],
    /// Drive ready per drive (six jacks, rotation A, rotation B).
    pub drive_ready: [I; DRIVES],
    /// E-stop loop.
    pub estop: I,
    /// Rotation home switch.
    pub rotation_home: I,
    /// Drive enables.
    pub enables: [O; DRIVES],
    /// Brake releases.
    pub brake_releases: [O; DRIVES],
}

/// What one scan did, for the caller (HIL runner, target main loop).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ScanReport {
    /// Clock at the start of the scan \[µs].
    pub start_us: u32,
    /// Execution time of this scan, read → write → watchdog \[µs].
    pub exec_us: u32,
    /// The ADC transaction failed (all channels read as the fault code).
    pub adc_error: bool,
    /// At least one input pin could not be read (read as its fail-safe value).
    pub pin_error: bool,
    /// The DAC transaction or an output pin write failed.
    pub output_error: bool,
    /// Bytes of the SRC transmit buffer the link did not take this scan (dropped).
    pub src_tx_dropped: u16,
    /// Receive errors on the SRC and elevation links (bytes dropped).
    pub rx_errors: u16,
    /// The watchdog was fed.
    pub watchdog_fed: bool,
}

/// The devices of the drive cabinet.
#[derive(Debug)]
pub struct Cabinet<I, O, Adc, Dac, Src, Asc, Clk, Wdg> {
    /// Digital inputs and outputs.
    pub pins: CabinetPins<I, O>,
    /// Transducer ADC.
    pub adc: Adc,
    /// Rate-command DAC.
    pub dac: Dac,
    /// Serial link to the SRC (status out, commands in).
    pub src: Src,
    /// Serial link from the antenna servo controller (elevation).
    pub asc: Asc,
    /// Microsecond clock.
    pub clock: Clk,
    /// Watchdog.
    pub watchdog: Wdg,
    image: InputImage,
    last_exec_us: u32,
    output_fault: bool,
}

impl<I, O, Adc, Dac, Src, Asc, Clk, Wdg> Cabinet<I, O, Adc, Dac, Src, Asc, Clk, Wdg>
where
    I: InputPin,
    O: OutputPin,
    Adc: SpiDevice,
    Dac: SpiDevice,
    Src: serial::Read<u8> + serial::Write<u8>,
    Asc: serial::Read<u8>,
    Clk: MonotonicClock,
    Wdg: Watchdog,
{
    /// A cabinet over these devices.
    pub fn new(
        pins: CabinetPins<I, O>,
        adc: Adc,
        dac: Dac,
        src: Src,
        asc: Asc,
        clock: Clk,
        watchdog: Wdg,
    ) -> Self {
        Self {
            pins,
            adc,
            dac,
            src,
            asc,
            clock,
            watchdog,
            image: InputImage::failsafe(0),
            last_exec_us: 0,
            output_fault: false,
        }
    }

    /// The input image of the last scan.
    pub fn input_image(&self) -> &InputImage {
        &self.image
    }

    /// One scan: read → `controller.step` → write → watchdog → timing.
    pub fn scan(&mut self, controller: &mut Controller) -> ScanReport {
        let start_us = self.clock.now_us();
        let mut report = ScanReport {
            start_us,
            ..ScanReport::default()
        };
        self.read_into_image(start_us, &mut report);
        let out = controller.step(&self.image);
        self.write(out, &mut report);
        self.output_fault = report.output_error;
        if out.feed_watchdog {
            self.watchdog.feed();
            report.watchdog_fed = true;
        }
        let exec_us = self.clock.now_us().wrapping_sub(start_us);
        self.last_exec_us = exec_us;
        report.exec_us = exec_us;
        report
    }

    /// Read every input into a fresh image (also usable alone, e.g. by a recorder).
    pub fn read_inputs(&mut self) -> InputImage {
        let now = self.clock.now_us();
        let mut report = ScanReport::default();
        self.read_into_image(now, &mut report);
        self.image.clone()
    }

    /// Write an output image to the devices; true when every write succeeded.
    pub fn write_outputs(&mut self, out: &OutputImage) -> bool {
        let mut report = ScanReport::default();
        self.write(out, &mut report);
        self.output_fault = report.output_error;
        !report.output_error
    }

    fn read_into_image(&mut self, now_us: u32, report: &mut ScanReport) {
        let img = &mut self.image;
        img.now_us = now_us;
        img.last_exec_us = self.last_exec_us;
        img.output_fault = self.output_fault;

        // ADC: Write([0xA5]) then Read(39 bytes): thirteen big-endian 24-bit words.
        let mut buf = [0u8; ADC_CHANNELS * 3];
        let ok = self
            .adc
            .transaction(&mut [
                Operation::Write(&[ADC_CMD_READ_ALL]),
                Operation::Read(&mut buf),
            ])
            .is_ok();
        report.adc_error = !ok;
        for (w, b) in img.adc_raw.iter_mut().zip(buf.chunks_exact(3)) {
            *w = match (ok, b) {
                (true, [hi, mid, lo]) => {
                    // Sign-extend 24 → 32 bit.
                    i32::from_be_bytes([*hi, *mid, *lo, 0]) >> 8
                }
                _ => ADC_FAULT_CODE,
            };
        }

        let mut pin_error = false;
        let mut ok_high = |p: &mut I| match p.is_high() {
            Ok(v) => v,
            Err(_) => {
                pin_error = true;
                false
            }
        };
        for (tripped, quad) in img.limits.iter_mut().zip(self.pins.limits.iter_mut()) {
            *tripped = LimitSwitches::empty();
            for (pin, switch) in quad.iter_mut().zip(LimitSwitches::PIN_ORDER) {
                // Normally closed: low (or unreadable) = tripped.
                tripped.set(switch, !ok_high(pin));
            }
        }
        img.drive_ready = Drives::empty();
        for (pin, drive) in self.pins.drive_ready.iter_mut().zip(Drives::all().iter()) {
            img.drive_ready.set(drive, ok_high(pin));
        }
        img.estop_ok = ok_high(&mut self.pins.estop);
        img.rotation_home = ok_high(&mut self.pins.rotation_home);
        report.pin_error = pin_error;

        img.src_rx.clear();
        img.asc_rx.clear();
        report.rx_errors = drain(&mut self.src, &mut img.src_rx)
            .saturating_add(drain(&mut self.asc, &mut img.asc_rx));
    }

    fn write(&mut self, out: &OutputImage, report: &mut ScanReport) {
        // DAC: Write([0x5A, 8 × i16 BE]).
        let mut frame = [0u8; 1 + 2 * DAC_CHANNELS];
        if let Some((cmd, words)) = frame.split_first_mut() {
            *cmd = DAC_CMD_WRITE_ALL;
            for (dst, w) in words.chunks_exact_mut(2).zip(out.dac_words.iter()) {
                dst.copy_from_slice(&w.to_be_bytes());
            }
        }
        let mut failed = self.dac.write(&frame).is_err();
        for ((en, br), drive) in self
            .pins
            .enables
            .iter_mut()
            .zip(self.pins.brake_releases.iter_mut())
            .zip(Drives::all().iter())
        {
            let on = out.enables.contains(drive);
            let released = out.brakes_released.contains(drive);
            failed |= if on { en.set_high() } else { en.set_low() }.is_err();
            failed |= if released {
                br.set_high()
            } else {
                br.set_low()
            }
            .is_err();
        }
        report.output_error = failed;

        let mut sent = 0usize;
        for &b in out.src_tx.iter() {
            match self.src.write(b) {
                Ok(()) => sent = sent.saturating_add(1),
                Err(_) => break,
            }
        }
        let _ = self.src.flush();
        report.src_tx_dropped =
            u16::try_from(out.src_tx.len().saturating_sub(sent)).unwrap_or(u16::MAX);
    }
}

/// Move the bytes waiting on a link into `buf` (at most [`LINK_BYTES`] attempts, so an
/// erroring link cannot stall the scan); returns the number of receive errors.
fn drain<R: serial::Read<u8>>(link: &mut R, buf: &mut heapless::Vec<u8, LINK_BYTES>) -> u16 {
    let mut errors = 0u16;
    for _ in 0..LINK_BYTES {
        match link.read() {
            Ok(b) => {
                if buf.push(b).is_err() {
                    break;
                }
            }
            Err(nb::Error::WouldBlock) => break,
            Err(nb::Error::Other(_)) => errors = errors.saturating_add(1),
        }
    }
    errors
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::image::ADC_ROTATION;
    use crate::interlocks::Interlocks;
    use crate::protocol::{SrdcDecoder, SrdcMessage, DEFAULT_RESYNC_AFTER_US};
    use crate::settings::Settings;
    use embedded_hal::digital::{self, ErrorKind as PinError};
    use embedded_hal::spi::{self, ErrorKind as SpiError};
    use std::vec::Vec;

    #[derive(Debug, Default)]
    struct Pin {
        high: bool,
        fail: bool,
    }
    impl digital::ErrorType for Pin {
        type Error = PinError;
    }
    impl InputPin for Pin {
        fn is_high(&mut self) -> Result<bool, PinError> {
            if self.fail {
                Err(PinError::Other)
            } else {
                Ok(self.high)
            }
        }
        fn is_low(&mut self) -> Result<bool, PinError> {
            self.is_high().map(|h| !h)
        }
    }
    impl OutputPin for Pin {
        fn set_low(&mut self) -> Result<(), PinError> {
            self.high = false;
            if self.fail {
                Err(PinError::Other)
            } else {
                Ok(())
            }
        }
        fn set_high(&mut self) -> Result<(), PinError> {
            self.high = true;
            if self.fail {
                Err(PinError::Other)
            } else {
                Ok(())
            }
        }
    }

    #[derive(Debug, Default)]
    struct Spi {
        read: Vec<u8>,
        written: Vec<u8>,
        fail: bool,
    }
    impl spi::ErrorType for Spi {
        type Error = SpiError;
    }
    impl SpiDevice for Spi {
        fn transaction(&mut self, ops: &mut [Operation<'_, u8>]) -> Result<(), SpiError> {
            if self.fail {
                return Err(SpiError::Other);
            }
            self.written.clear();
            for op in ops.iter_mut() {
                match op {
                    Operation::Write(w) => self.written.extend_from_slice(w),
                    Operation::Read(r) => {
                        for (d, s) in r.iter_mut().zip(self.read.iter()) {
                            *d = *s;
                        }
                    }
                    _ => return Err(SpiError::Other),
                }
            }
            Ok(())
        }
    }

    #[derive(Debug, Default)]
    struct Link {
        rx: std::collections::VecDeque<u8>,
        tx: Vec<u8>,
    }
    impl serial::ErrorType for Link {
        type Error = serial::ErrorKind;
    }
    impl serial::Read<u8> for Link {
        fn read(&mut self) -> nb::Result<u8, serial::ErrorKind> {
            self.rx.pop_front().ok_or(nb::Error::WouldBlock)
        }
    }
    impl serial::Write<u8> for Link {
        fn write(&mut self, b: u8) -> nb::Result<(), serial::ErrorKind> {
            self.tx.push(b);
            Ok(())
        }
        fn flush(&mut self) -> nb::Result<(), serial::ErrorKind> {
            Ok(())
        }
    }

    /// Advances 100 µs per reading, unless `stopped` (a dead time base).
    #[derive(Debug, Default)]
    struct Clock {
        now_us: u32,
        stopped: bool,
    }
    impl MonotonicClock for Clock {
        fn now_us(&mut self) -> u32 {
            if !self.stopped {
                self.now_us = self.now_us.wrapping_add(100);
            }
            self.now_us
        }
    }
    #[derive(Debug, Default)]
    struct Dog(u32);
    impl Watchdog for Dog {
        fn feed(&mut self) {
            self.0 += 1;
        }
    }

    type TestCabinet = Cabinet<Pin, Pin, Spi, Spi, Link, Link, Clock, Dog>;

    fn healthy() -> TestCabinet {
        let hi = || Pin {
            high: true,
            fail: false,
        };
        let pins = CabinetPins {
            limits: core::array::from_fn(|_| core::array::from_fn(|_| hi())),
            drive_ready: core::array::from_fn(|_| hi()),
            estop: hi(),
            rotation_home: Pin::default(),
            enables: core::array::from_fn(|_| Pin::default()),
            brake_releases: core::array::from_fn(|_| Pin::default()),
        };
        // Jack words: +1 mm, −2.5 mm, 0, ...; rotation +12.3456 deg.
        let mut words = [0i32; ADC_CHANNELS];
        words[0] = 10_000;
        words[1] = -25_000;
        words[ADC_ROTATION] = 123_456;
        let mut read = Vec::new();
        for w in words {
            read.extend_from_slice(&w.to_be_bytes()[1..]);
        }
        let adc = Spi {
            read,
            ..Spi::default()
        };
        Cabinet::new(
            pins,
            adc,
            Spi::default(),
            Link::default(),
            Link::default(),
            Clock::default(),
            Dog::default(),
        )
    }

    #[test]
    fn test_a_stopped_clock_starves_the_watchdog() {
        let mut cab = healthy();
        let mut c = Controller::new(Settings::default()).unwrap();
        assert!(cab.scan(&mut c).watchdog_fed);
        cab.clock.stopped = true;
        // The clock stopped at the end of that scan: the next one still starts later than it
        // did, and is fed; from then on every scan has the same time stamp and is not.
        assert!(cab.scan(&mut c).watchdog_fed);
        for _ in 0..3 {
            assert!(!cab.scan(&mut c).watchdog_fed);
        }
        assert_eq!(cab.watchdog.0, 2);
        cab.clock.stopped = false;
        assert!(cab.scan(&mut c).watchdog_fed);
        assert_eq!(cab.watchdog.0, 3);
    }

    #[test]
    fn test_scan_reads_words_and_pins_writes_dac_and_status() {
        let mut cab = healthy();
        cab.pins.limits[2][0].high = false; // y2 pre-limit + open: tripped.
        cab.pins.drive_ready[7].high = false;
        let mut c = Controller::new(Settings::default()).unwrap();
        let r1 = cab.scan(&mut c);
        let img = cab.input_image();
        assert_eq!(img.adc_raw[0], 10_000);
        assert_eq!(img.adc_raw[1], -25_000, "24-bit sign extension");
        assert_eq!(img.adc_raw[ADC_ROTATION], 123_456);
        assert_eq!(img.limits[2], LimitSwitches::PRE_POS);
        assert_eq!(img.limits[0], LimitSwitches::empty());
        assert_eq!(img.drive_ready, Drives::all() - Drives::ROTATION_B);
        assert!(img.estop_ok && !img.rotation_home);
        assert_eq!(cab.adc.written, [ADC_CMD_READ_ALL]);
        // Off: the DAC frame is the command byte and eight zero words.
        assert_eq!(cab.dac.written.len(), 17);
        assert_eq!(cab.dac.written[0], DAC_CMD_WRITE_ALL);
        assert!(cab.dac.written[1..].iter().all(|b| *b == 0));
        assert!(cab.pins.enables.iter().all(|p| !p.high));
        assert!(cab.pins.brake_releases.iter().all(|p| !p.high));
        assert!(r1.watchdog_fed && cab.watchdog.0 == 1);
        // The clock advanced 100 µs per reading: start, then end.
        assert_eq!(r1.exec_us, 100);
        // A status frame went out and decodes.
        let mut dec = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
        let got = cab
            .src
            .tx
            .iter()
            .filter_map(|b| dec.push(*b, 0))
            .find_map(|r| match r {
                Ok(rx) => match rx.message {
                    SrdcMessage::Status(s) => Some(s),
                    SrdcMessage::Ack(_) => None,
                },
                Err(_) => None,
            })
            .expect("status frame");
        // Positions are I8F24 internally: within one 2⁻²⁴ m (59.6 nm) step of the word.
        assert!((got.jack_position_nm[0] - 1_000_000).abs() <= 60);
        assert!((got.jack_position_nm[1] + 2_500_000).abs() <= 60);
        // Rotation is I16F16: within one 2⁻¹⁶ deg (15.3 µdeg) step.
        assert!((got.rotation_udeg - 12_345_600).abs() <= 16);
        // The measured time goes into the next image.
        cab.scan(&mut c);
        assert_eq!(cab.input_image().last_exec_us, 100);
    }

    #[test]
    fn test_adc_and_pin_errors_become_fault_inputs() {
        let mut cab = healthy();
        cab.adc.fail = true;
        cab.pins.estop.fail = true;
        let mut c = Controller::new(Settings::default()).unwrap();
        let r = cab.scan(&mut c);
        assert!(r.adc_error && r.pin_error);
        assert!(cab
            .input_image()
            .adc_raw
            .iter()
            .all(|w| *w == ADC_FAULT_CODE));
        assert!(!cab.input_image().estop_ok, "unreadable e-stop reads open");
        let l = c.interlocks().latched();
        assert!(l.contains(Interlocks::XDCR_FAULT | Interlocks::ESTOP));
    }

    #[test]
    fn test_output_write_error_reported_in_next_image() {
        let mut cab = healthy();
        cab.dac.fail = true;
        let mut c = Controller::new(Settings::default()).unwrap();
        let r = cab.scan(&mut c);
        assert!(r.output_error);
        cab.dac.fail = false;
        cab.scan(&mut c);
        assert!(cab.input_image().output_fault);
        assert!(c.interlocks().latched().contains(Interlocks::DRIVE_FAULT));
    }
}

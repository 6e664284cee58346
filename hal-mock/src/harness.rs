//! The cabinet's wiring: the signals between the controller board and the field.
//!
//! The mock devices ([`crate::adc`], [`crate::dac`], [`crate::pins`], [`crate::clock`],
//! [`crate::watchdog`]) do not hold signal values of their own: they read and write one shared
//! [`Harness`], and the HIL runner ([`crate::hil`]) copies the plant's state into it after every
//! plant step and the harness outputs into the plant before the next one. So every value the
//! firmware sees comes from the physics, and every value it writes goes to the physics.

use std::cell::RefCell;
use std::rc::Rc;

use firmware::image::{ADC_CHANNELS, DAC_CHANNELS, DRIVES, LIMIT_AXES};

/// The harness shared by the devices of one cabinet.
pub type SharedHarness = Rc<RefCell<Harness>>;

/// What a transducer channel presents at the ADC input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnalogInput {
    /// A reading in the channel's unit: metres for the jack transducers, degrees for the
    /// rotation encoder. The ADC quantizes it to the LSB of `firmware::image`.
    Value(f64),
    /// No valid reading (broken wire, converter fault): the ADC returns its fault code.
    Fault,
}

/// The signals of one drive cabinet, as seen at the controller board's connectors.
#[derive(Clone, Debug)]
pub struct Harness {
    /// Simulation time \[µs\] since the start of the run (not wrapping; the clock wraps it).
    pub time_us: u64,
    /// Offset added to [`Harness::time_us`] before the clock wraps it to `u32` \[µs\], so a run
    /// can start just before the wrap.
    pub clock_offset_us: u32,
    /// Simulated execution time of the scan in progress \[µs\]: the clock reads the scan start on
    /// its first call of a scan and the start plus this on every later call.
    pub scan_exec_us: u32,
    /// Clock calls since the runner started the current scan.
    pub clock_calls_in_scan: u32,
    /// The ADC inputs: six jack transducers \[m\] and the rotation encoder \[deg\].
    pub adc_inputs: [AnalogInput; ADC_CHANNELS],
    /// When set, the ADC's SPI bus reports an error on every transaction.
    pub adc_bus_fault: bool,
    /// Limit-switch state per axis (`firmware::image::LIMIT_*` bits, set = circuit open,
    /// i.e. tripped or broken).
    pub limits_open: [u8; LIMIT_AXES],
    /// Drive ready per drive (bit i set = drive i ready and not faulted).
    pub drive_ready: u8,
    /// E-stop loop closed (true = not pressed).
    pub estop_ok: bool,
    /// Rotation home switch actuated.
    pub rotation_home: bool,
    /// DAC output words as last latched (rate commands, ±10 V full scale).
    pub dac_words: [i16; DAC_CHANNELS],
    /// Drive enable outputs (bit i = drive i enabled).
    pub enables: u8,
    /// Brake release outputs (bit i = brake of drive i released).
    pub brakes_released: u8,
    /// Watchdog: time of the last feed [µs, simulation time].
    pub watchdog_last_feed_us: u64,
    /// Watchdog timeout \[µs\]; a gap between feeds longer than this trips it.
    pub watchdog_timeout_us: u64,
    /// Watchdog tripped (latched until the board is reset): the safety relay drops every
    /// enable and sets every brake, whatever the outputs say.
    pub watchdog_tripped: bool,
    /// Counters of device traffic, for tests and reports.
    pub counters: Counters,
}

/// Counters of device traffic.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Complete, well-formed ADC read-all transactions.
    pub adc_reads: u64,
    /// ADC transactions with a wrong command byte or a short read.
    pub adc_bad: u64,
    /// DAC frames latched.
    pub dac_writes: u64,
    /// DAC transactions ignored (wrong command byte or length).
    pub dac_bad: u64,
    /// Watchdog feeds.
    pub watchdog_feeds: u64,
}

impl Harness {
    /// A harness at time zero: every reading valid at zero, every switch closed (OK), every
    /// drive ready, e-stop loop closed, outputs safe, watchdog timeout 100 ms.
    pub fn new() -> Self {
        Self {
            time_us: 0,
            clock_offset_us: 0,
            scan_exec_us: 0,
            clock_calls_in_scan: 0,
            adc_inputs: [AnalogInput::Value(0.0); ADC_CHANNELS],
            adc_bus_fault: false,
            limits_open: [0; LIMIT_AXES],
            drive_ready: u8::MAX,
            estop_ok: true,
            rotation_home: false,
            dac_words: [0; DAC_CHANNELS],
            enables: 0,
            brakes_released: 0,
            watchdog_last_feed_us: 0,
            watchdog_timeout_us: 100_000,
            watchdog_tripped: false,
            counters: Counters::default(),
        }
    }

    /// The harness wrapped for sharing between devices.
    pub fn shared(self) -> SharedHarness {
        Rc::new(RefCell::new(self))
    }

    /// The DAC output of channel `channel` \[V\] (0 for a channel that does not exist).
    pub fn dac_volts(&self, channel: usize) -> f64 {
        self.dac_words
            .get(channel)
            .map_or(0.0, |&w| f64::from(w) * firmware::image::DAC_VOLTS_PER_LSB)
    }

    /// Drive `drive` is enabled and its brake released, and the watchdog relay is closed: only
    /// then does its amplifier act on the DAC command.
    pub fn drive_powered(&self, drive: usize) -> bool {
        drive < DRIVES
            && !self.watchdog_tripped
            && (self.enables >> drive) & 1 == 1
            && (self.brakes_released >> drive) & 1 == 1
    }

    /// Check the watchdog at simulation time `time_us`; returns true when it trips now.
    pub fn check_watchdog(&mut self) -> bool {
        let gap = self.time_us.saturating_sub(self.watchdog_last_feed_us);
        if !self.watchdog_tripped && gap > self.watchdog_timeout_us {
            self.watchdog_tripped = true;
            return true;
        }
        false
    }
}

impl Default for Harness {
    fn default() -> Self {
        Self::new()
    }
}

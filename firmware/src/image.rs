//! The process images: what one scan reads and what it writes.
//!
//! As in a PLC, the logic never touches hardware: [`crate::hal`] devices are read into an
//! [`InputImage`] at the start of the scan and an [`OutputImage`] is written at its end. The logic
//! is a deterministic function of (run state, input image), which is what lets the target
//! self-test replay recorded images and compare outputs bit for bit.
//!
//! # Channel order
//! Jacks are numbered `x, y1, y2, z1, z2, z3` ([`Jack`]); index 6 of the ADC is the rotation
//! encoder, indices 7-12 ([`ADC_RESOLVER`]) the six jack motors' resolver speed outputs in jack
//! order; DAC channels 6 and 7 are the two rotation drives (A, B) of the anti-backlash pair.
//!
//! # SPI word formats
//! - **ADC** ([`ADC_CMD_READ_ALL`]): one transaction, `Write([0xA5])` then `Read(39 bytes)`:
//!   thirteen channels of 3 bytes, big-endian 24-bit two's complement. Jack channels: LSB =
//!   [`ADC_JACK_LSB_M`] (0.1 µm), range ±0.8388608 m. Rotation channel: LSB =
//!   [`ADC_ROTATION_LSB_DEG`] (0.0001 deg), range ±838.8608 deg. Resolver channels: the drive's
//!   speed monitor voltage, LSB = [`ADC_RESOLVER_LSB_V`] (10 V / 2²³ ≈ 1.19 µV, so 256 LSB are
//!   one DAC count: the voltage the rate command of the same speed would be), range ±10 V.
//!   The code [`ADC_FAULT_CODE`] (`0x800000`) means "no valid reading" (broken wire, converter
//!   fault).
//! - **DAC** ([`DAC_CMD_WRITE_ALL`]): one transaction, `Write([0x5A, 16 bytes])`: eight channels
//!   of big-endian `i16`, full scale ±10 V ([`DAC_VOLTS_PER_LSB`] = 10/32768 V).
//!
//! # Digital inputs
//! Limit switches, e-stop and drive-ready are wired normally closed (fail-safe): a closed circuit
//! reads high and means "OK". The image stores the logical meaning (a set [`LimitSwitches`] bit
//! means the switch is tripped), so a broken wire reads as tripped.

use core::ops::Range;

/// Number of linear jacks (x; y1, y2; z1, z2, z3).
pub const JACKS: usize = 6;
/// ADC channels: six jack transducers, the rotation encoder and six jack resolver speeds.
pub const ADC_CHANNELS: usize = 13;
/// ADC channel of the rotation encoder.
pub const ADC_ROTATION: usize = 6;
/// ADC channels of the six jack motors' resolver speed outputs, in jack order (the rate
/// loop's tach feedback, which the article measures in Fig. 9).
pub const ADC_RESOLVER: Range<usize> = 7..13;
/// DAC channels: six jack rate commands and the two rotation drives.
pub const DAC_CHANNELS: usize = 8;
/// DAC channel of rotation drive A.
pub const DAC_ROTATION_A: usize = 6;
/// DAC channel of rotation drive B.
pub const DAC_ROTATION_B: usize = 7;
/// Axes with limit switches: six jacks and the rotation axis ([`LIMIT_ROTATION`]).
pub const LIMIT_AXES: usize = 7;
/// Limit-switch axis of the rotation.
pub const LIMIT_ROTATION: usize = 6;
/// Drives with an enable, a brake and a ready signal: six jacks, rotation A (6), rotation B (7)
/// ([`Drives`]).
pub const DRIVES: usize = 8;
/// Bytes drained from one serial link in one scan (the rest waits for the next scan).
pub const LINK_BYTES: usize = 256;

/// ADC command byte: read all thirteen channels.
pub const ADC_CMD_READ_ALL: u8 = 0xA5;
/// DAC command byte: write all eight channels.
pub const DAC_CMD_WRITE_ALL: u8 = 0x5A;
/// ADC word meaning "no valid reading".
pub const ADC_FAULT_CODE: i32 = -0x80_0000;
/// Metres per LSB of a jack transducer channel (0.1 µm).
pub const ADC_JACK_LSB_M: f64 = 1.0e-7;
/// Degrees per LSB of the rotation encoder channel.
pub const ADC_ROTATION_LSB_DEG: f64 = 1.0e-4;
/// Volts per LSB of a resolver speed channel (±10 V full scale, 24 bit: 1/256 of a DAC
/// count).
pub const ADC_RESOLVER_LSB_V: f64 = 10.0 / 8_388_608.0;
/// Volts per LSB of a DAC channel (±10 V full scale, 16 bit).
pub const DAC_VOLTS_PER_LSB: f64 = 10.0 / 32768.0;

bitflags::bitflags! {
    /// The four limit switches of one axis, set = tripped (or its wire broken: the switches
    /// are normally closed).
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
    pub struct LimitSwitches: u8 {
        /// Pre-limit in the positive direction.
        const PRE_POS = 1 << 0;
        /// Pre-limit in the negative direction.
        const PRE_NEG = 1 << 1;
        /// Final limit in the positive direction.
        const FINAL_POS = 1 << 2;
        /// Final limit in the negative direction.
        const FINAL_NEG = 1 << 3;
    }
}

impl LimitSwitches {
    /// Both pre-limits.
    pub const PRE: Self = Self::PRE_POS.union(Self::PRE_NEG);
    /// Both final limits.
    pub const FINAL: Self = Self::FINAL_POS.union(Self::FINAL_NEG);
    /// The switches on the positive side.
    pub const POSITIVE: Self = Self::PRE_POS.union(Self::FINAL_POS);
    /// The switches on the negative side.
    pub const NEGATIVE: Self = Self::PRE_NEG.union(Self::FINAL_NEG);
    /// The switch of each of an axis's four pins, in the cabinet's wiring order
    /// `[pre+, pre−, final+, final−]` ([`crate::cabinet::CabinetPins::limits`]).
    pub const PIN_ORDER: [Self; 4] = [
        Self::PRE_POS,
        Self::PRE_NEG,
        Self::FINAL_POS,
        Self::FINAL_NEG,
    ];
}

bitflags::bitflags! {
    /// One bit per drive, in DAC channel order: the six jacks, then rotation drives A and B.
    /// Used for drive-ready, enables and brake releases.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
    pub struct Drives: u8 {
        /// The x jack's drive.
        const X = 1 << 0;
        /// First y jack's drive.
        const Y1 = 1 << 1;
        /// Second y jack's drive.
        const Y2 = 1 << 2;
        /// First z jack's drive.
        const Z1 = 1 << 3;
        /// Second z jack's drive.
        const Z2 = 1 << 4;
        /// Third z jack's drive.
        const Z3 = 1 << 5;
        /// Rotation drive A (DAC 6).
        const ROTATION_A = 1 << 6;
        /// Rotation drive B (DAC 7).
        const ROTATION_B = 1 << 7;
    }
}

impl Drives {
    /// The six jack drives.
    pub const JACKS: Self = Self::from_bits_retain((1 << JACKS) - 1);
    /// The anti-backlash pair of the rotation axis.
    pub const ROTATION: Self = Self::ROTATION_A.union(Self::ROTATION_B);

    /// The drive of one jack (its DAC channel's bit).
    pub const fn jack(jack: Jack) -> Self {
        Self::from_bits_retain(1 << jack.index())
    }
}

/// The linear jacks, in channel order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Jack {
    /// The x jack.
    X = 0,
    /// First y jack.
    Y1 = 1,
    /// Second y jack.
    Y2 = 2,
    /// First z jack.
    Z1 = 3,
    /// Second z jack.
    Z2 = 4,
    /// Third z jack.
    Z3 = 5,
}

/// Channels of the x jack.
pub const X_JACKS: Range<usize> = 0..1;
/// Channels of the y pair (y1, y2).
pub const Y_JACKS: Range<usize> = 1..3;
/// Channels of the z triple (z1, z2, z3).
pub const Z_JACKS: Range<usize> = 3..6;

impl Jack {
    /// All jacks in channel order.
    pub const ALL: [Jack; JACKS] = [Jack::X, Jack::Y1, Jack::Y2, Jack::Z1, Jack::Z2, Jack::Z3];

    /// The jack's channel index (0..6).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The channels of the jacks on this jack's axis, itself included: [`X_JACKS`],
    /// [`Y_JACKS`] or [`Z_JACKS`].
    pub const fn axis_jacks(self) -> Range<usize> {
        match self {
            Jack::X => X_JACKS,
            Jack::Y1 | Jack::Y2 => Y_JACKS,
            Jack::Z1 | Jack::Z2 | Jack::Z3 => Z_JACKS,
        }
    }
}

/// Everything one scan reads, captured at its start.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputImage {
    /// The monotonic clock at the start of the scan [µs, wrapping].
    pub now_us: u32,
    /// Execution time of the previous scan as measured by the scan wrapper \[µs]; part of the
    /// image so that cycle statistics replay deterministically.
    pub last_exec_us: u32,
    /// Raw ADC words, sign-extended from 24 bit ([`ADC_FAULT_CODE`] = invalid).
    pub adc_raw: [i32; ADC_CHANNELS],
    /// Limit switches per axis (set = tripped).
    pub limits: [LimitSwitches; LIMIT_AXES],
    /// Drives that report ready and not faulted.
    pub drive_ready: Drives,
    /// E-stop loop closed (true = not pressed).
    pub estop_ok: bool,
    /// Rotation home switch actuated.
    pub rotation_home: bool,
    /// A HAL write of the previous scan failed (DAC transaction, an enable or a brake pin):
    /// the drives may not have received the last output image. The controller treats it as a
    /// drive fault.
    pub output_fault: bool,
    /// Bytes received from the SRC link since the previous scan.
    pub src_rx: heapless::Vec<u8, LINK_BYTES>,
    /// Bytes received from the elevation (ASC) link since the previous scan.
    pub asc_rx: heapless::Vec<u8, LINK_BYTES>,
}

impl InputImage {
    /// An image with every input in its fail-safe state: no readings, every switch tripped,
    /// no drive ready, e-stop open, nothing received.
    pub fn failsafe(now_us: u32) -> Self {
        Self {
            now_us,
            last_exec_us: 0,
            adc_raw: [ADC_FAULT_CODE; ADC_CHANNELS],
            limits: [LimitSwitches::all(); LIMIT_AXES],
            drive_ready: Drives::empty(),
            estop_ok: false,
            rotation_home: false,
            output_fault: false,
            src_rx: heapless::Vec::new(),
            asc_rx: heapless::Vec::new(),
        }
    }
}

/// Everything one scan writes, applied at its end.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputImage {
    /// DAC words (rate commands), ±10 V full scale.
    pub dac_words: [i16; DAC_CHANNELS],
    /// Drives enabled.
    pub enables: Drives,
    /// Drives whose brake is released (clear = brake set, fail-safe).
    pub brakes_released: Drives,
    /// Feed the watchdog this scan: false when the controller's self-check failed (the scan
    /// clock did not advance since the previous scan: a dead time base), so that the hardware
    /// watchdog resets the board.
    pub feed_watchdog: bool,
    /// Bytes to send to the SRC (status and acknowledgements, already framed).
    pub src_tx: heapless::Vec<u8, LINK_BYTES>,
}

impl OutputImage {
    /// The safe state: zero rate commands, drives disabled, brakes set.
    pub fn safe() -> Self {
        Self {
            dac_words: [0; DAC_CHANNELS],
            enables: Drives::empty(),
            brakes_released: Drives::empty(),
            feed_watchdog: true,
            src_tx: heapless::Vec::new(),
        }
    }
}

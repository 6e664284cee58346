//! The process images: what one scan reads and what it writes.
//!
//! As in a PLC, the logic never touches hardware: [`crate::hal`] devices are read into an
//! [`InputImage`] at the start of the scan and an [`OutputImage`] is written at its end. The logic
//! is a deterministic function of (run state, input image), which is what lets the target
//! self-test replay recorded images and compare outputs bit for bit.
//!
//! # Channel order
//! Jacks are numbered `x, y1, y2, z1, z2, z3` ([`Jack`]); index 6 of the ADC is the rotation
//! encoder; DAC channels 6 and 7 are the two rotation drives (A, B) of the anti-backlash pair.
//!
//! # SPI word formats
//! - **ADC** ([`ADC_CMD_READ_ALL`]): one transaction, `Write([0xA5])` then `Read(21 bytes)`:
//!   seven channels of 3 bytes, big-endian 24-bit two's complement. Jack channels: LSB =
//!   [`ADC_JACK_LSB_M`] (0.1 µm), range ±0.8388608 m. Rotation channel: LSB =
//!   [`ADC_ROTATION_LSB_DEG`] (0.0001 deg), range ±838.8608 deg. The code
//!   [`ADC_FAULT_CODE`] (`0x800000`) means "no valid reading" (broken wire, converter fault).
//! - **DAC** ([`DAC_CMD_WRITE_ALL`]): one transaction, `Write([0x5A, 16 bytes])`: eight channels
//!   of big-endian `i16`, full scale ±10 V ([`DAC_VOLTS_PER_LSB`] = 10/32768 V).
//!
//! # Digital inputs
//! Limit switches, e-stop and drive-ready are wired normally closed (fail-safe): a closed circuit
//! reads high and means "OK". The image stores the logical meaning (a set `LIMIT_*` bit means the
//! switch is tripped), so a broken wire reads as tripped.

/// Number of linear jacks (x; y1, y2; z1, z2, z3).
pub const JACKS: usize = 6;
/// ADC channels: six jack transducers and the rotation encoder.
pub const ADC_CHANNELS: usize = 7;
/// ADC channel of the rotation encoder.
pub const ADC_ROTATION: usize = 6;
/// DAC channels: six jack rate commands and the two rotation drives.
pub const DAC_CHANNELS: usize = 8;
/// DAC channel of rotation drive A.
pub const DAC_ROTATION_A: usize = 6;
/// DAC channel of rotation drive B.
pub const DAC_ROTATION_B: usize = 7;
/// Axes with limit switches: six jacks and the rotation axis (index 6).
pub const LIMIT_AXES: usize = 7;
/// Drives with an enable, a brake and a ready signal: six jacks, rotation A (6), rotation B (7).
pub const DRIVES: usize = 8;
/// Bytes drained from one serial link in one scan (the rest waits for the next scan).
pub const LINK_BYTES: usize = 256;

/// ADC command byte: read all seven channels.
pub const ADC_CMD_READ_ALL: u8 = 0xA5;
/// DAC command byte: write all eight channels.
pub const DAC_CMD_WRITE_ALL: u8 = 0x5A;
/// ADC word meaning "no valid reading".
pub const ADC_FAULT_CODE: i32 = -0x80_0000;
/// Metres per LSB of a jack transducer channel (0.1 µm).
pub const ADC_JACK_LSB_M: f64 = 1.0e-7;
/// Degrees per LSB of the rotation encoder channel.
pub const ADC_ROTATION_LSB_DEG: f64 = 1.0e-4;
/// Volts per LSB of a DAC channel (±10 V full scale, 16 bit).
pub const DAC_VOLTS_PER_LSB: f64 = 10.0 / 32768.0;

/// Limit-switch bit: pre-limit in the positive direction tripped.
pub const LIMIT_PRE_POS: u8 = 1 << 0;
/// Limit-switch bit: pre-limit in the negative direction tripped.
pub const LIMIT_PRE_NEG: u8 = 1 << 1;
/// Limit-switch bit: final limit in the positive direction tripped.
pub const LIMIT_FINAL_POS: u8 = 1 << 2;
/// Limit-switch bit: final limit in the negative direction tripped.
pub const LIMIT_FINAL_NEG: u8 = 1 << 3;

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

impl Jack {
    /// All jacks in channel order.
    pub const ALL: [Jack; JACKS] = [Jack::X, Jack::Y1, Jack::Y2, Jack::Z1, Jack::Z2, Jack::Z3];

    /// The jack's channel index (0..6).
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Everything one scan reads, captured at its start.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputImage {
    /// The monotonic clock at the start of the scan [µs, wrapping].
    pub now_us: u32,
    /// Execution time of the previous scan as measured by the scan wrapper [µs]; part of the
    /// image so that cycle statistics replay deterministically.
    pub last_exec_us: u32,
    /// Raw ADC words, sign-extended from 24 bit ([`ADC_FAULT_CODE`] = invalid).
    pub adc_raw: [i32; ADC_CHANNELS],
    /// Limit switches per axis (`LIMIT_*` bits, set = tripped).
    pub limits: [u8; LIMIT_AXES],
    /// Drive ready per drive (bit i set = drive i ready and not faulted).
    pub drive_ready: u8,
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
            limits: [LIMIT_PRE_POS | LIMIT_PRE_NEG | LIMIT_FINAL_POS | LIMIT_FINAL_NEG; LIMIT_AXES],
            drive_ready: 0,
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
    /// Drive enables (bit i set = drive i enabled).
    pub enables: u8,
    /// Brake releases (bit i set = brake of drive i released; clear = brake set, fail-safe).
    pub brakes_released: u8,
    /// Feed the watchdog this scan (false when the logic found itself unhealthy).
    pub feed_watchdog: bool,
    /// Bytes to send to the SRC (status and acknowledgements, already framed).
    pub src_tx: heapless::Vec<u8, LINK_BYTES>,
}

impl OutputImage {
    /// The safe state: zero rate commands, drives disabled, brakes set.
    pub fn safe() -> Self {
        Self {
            dac_words: [0; DAC_CHANNELS],
            enables: 0,
            brakes_released: 0,
            feed_watchdog: true,
            src_tx: heapless::Vec::new(),
        }
    }
}

//! The transducer ADC: an SPI device answering the read-all transaction of `firmware::image`.
//!
//! Modelled as the byte stream a real converter sees while chip-select is low: the first byte
//! clocked in is the command; for [`ADC_CMD_READ_ALL`] the next 39 bytes clocked out are the
//! thirteen channels (six transducers, the rotation encoder, six resolver speeds), each a
//! big-endian 24-bit two's-complement word. So `Write([0xA5])` then `Read(39)`, or one
//! 40-byte `Transfer`, both work, as on the wire. A wrong command byte makes
//! the converter shift out `0xFF` (the line idles high), which reads as −1 LSB per channel; the
//! mock counts it as a bad transaction so tests can see it. Channels are sampled at the start
//! of the transaction (the converter's simultaneous sample-and-hold).

use core::fmt;

use embedded_hal::spi::{self, ErrorKind, Operation, SpiDevice};
use firmware::image::{
    ADC_CHANNELS, ADC_CMD_READ_ALL, ADC_FAULT_CODE, ADC_JACK_LSB_M, ADC_RESOLVER,
    ADC_RESOLVER_LSB_V, ADC_ROTATION, ADC_ROTATION_LSB_DEG,
};

use crate::harness::{AnalogInput, SharedHarness};

/// Bytes the converter shifts out after the command byte.
pub const ADC_FRAME_BYTES: usize = 3 * ADC_CHANNELS;

/// Largest valid 24-bit code; the most negative code is reserved for [`ADC_FAULT_CODE`].
const CODE_MAX: i32 = 0x7F_FFFF;

/// An SPI bus error (only when the harness injects one).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SpiBusError;

impl fmt::Display for SpiBusError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("SPI bus error")
    }
}

impl spi::Error for SpiBusError {
    fn kind(&self) -> ErrorKind {
        ErrorKind::Other
    }
}

/// Quantize a channel input to its 24-bit ADC code: round to the nearest LSB, saturate at the
/// largest codes (never onto the fault code), a fault or a non-finite value gives the fault code.
pub fn quantize(channel: usize, input: AnalogInput) -> i32 {
    let lsb = if channel == ADC_ROTATION {
        ADC_ROTATION_LSB_DEG
    } else if ADC_RESOLVER.contains(&channel) {
        ADC_RESOLVER_LSB_V
    } else {
        ADC_JACK_LSB_M
    };
    match input {
        AnalogInput::Value(v) if v.is_finite() => {
            let code = (v / lsb)
                .round()
                .clamp(-f64::from(CODE_MAX), f64::from(CODE_MAX));
            // In range by the clamp above, so the cast is exact.
            code as i32
        }
        _ => ADC_FAULT_CODE,
    }
}

/// The transducer ADC on the board's SPI bus.
pub struct MockAdc {
    harness: SharedHarness,
}

impl MockAdc {
    /// An ADC wired to `harness`.
    pub fn new(harness: SharedHarness) -> Self {
        Self { harness }
    }

    /// The 39 bytes the converter would shift out now.
    fn sample(&self) -> [u8; ADC_FRAME_BYTES] {
        let h = self.harness.borrow();
        let mut frame = [0u8; ADC_FRAME_BYTES];
        for (ch, (bytes, input)) in frame.chunks_exact_mut(3).zip(h.adc_inputs).enumerate() {
            let word = quantize(ch, input).to_be_bytes();
            bytes.copy_from_slice(&word[1..4]);
        }
        frame
    }
}

impl spi::ErrorType for MockAdc {
    type Error = SpiBusError;
}

impl SpiDevice for MockAdc {
    fn transaction(&mut self, operations: &mut [Operation<'_, u8>]) -> Result<(), SpiBusError> {
        if self.harness.borrow().adc_bus_fault {
            return Err(SpiBusError);
        }
        let frame = self.sample();
        // Position in the chip-select frame; byte 0 is the command.
        let mut pos = 0usize;
        let mut command = None;
        let miso = |pos: usize, command: Option<u8>| -> u8 {
            match (command, pos.checked_sub(1)) {
                (Some(ADC_CMD_READ_ALL), Some(i)) => frame.get(i).copied().unwrap_or(0xFF),
                _ => 0xFF,
            }
        };
        for op in operations.iter_mut() {
            match op {
                Operation::Write(words) => {
                    for &w in words.iter() {
                        if pos == 0 {
                            command = Some(w);
                        }
                        pos += 1;
                    }
                }
                Operation::Read(words) => {
                    for w in words.iter_mut() {
                        *w = miso(pos, command);
                        pos += 1;
                    }
                }
                Operation::Transfer(read, write) => {
                    let n = read.len().max(write.len());
                    for i in 0..n {
                        if let Some(&wr) = write.get(i) {
                            if pos == 0 {
                                command = Some(wr);
                            }
                        }
                        let out = miso(pos, command);
                        if let Some(r) = read.get_mut(i) {
                            *r = out;
                        }
                        pos += 1;
                    }
                }
                Operation::TransferInPlace(words) => {
                    for w in words.iter_mut() {
                        if pos == 0 {
                            command = Some(*w);
                        }
                        *w = miso(pos, command);
                        pos += 1;
                    }
                }
                Operation::DelayNs(_) => {}
            }
        }
        let mut h = self.harness.borrow_mut();
        if command == Some(ADC_CMD_READ_ALL) && pos > ADC_FRAME_BYTES {
            h.counters.adc_reads += 1;
        } else {
            h.counters.adc_bad += 1;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::harness::Harness;

    fn decode(bytes: &[u8]) -> i32 {
        let w = (i32::from(bytes[0]) << 16) | (i32::from(bytes[1]) << 8) | i32::from(bytes[2]);
        (w << 8) >> 8
    }

    #[test]
    fn read_all_returns_quantized_channels_and_fault_code() {
        let h = Harness::new().shared();
        {
            let mut hm = h.borrow_mut();
            hm.adc_inputs[0] = AnalogInput::Value(0.012_345_67); // 123456.7 LSB -> 123457
            hm.adc_inputs[1] = AnalogInput::Value(-0.177_8);
            hm.adc_inputs[2] = AnalogInput::Fault;
            hm.adc_inputs[3] = AnalogInput::Value(5.0); // beyond ±0.8388607 m: saturates
            hm.adc_inputs[6] = AnalogInput::Value(-123.456_78);
        }
        let mut adc = MockAdc::new(h.clone());
        let mut buf = [0u8; ADC_FRAME_BYTES];
        adc.transaction(&mut [
            Operation::Write(&[ADC_CMD_READ_ALL]),
            Operation::Read(&mut buf),
        ])
        .unwrap();
        let codes: Vec<i32> = buf.chunks(3).map(decode).collect();
        assert_eq!(codes[0], 123_457);
        assert_eq!(codes[1], -1_778_000);
        assert_eq!(codes[2], ADC_FAULT_CODE);
        assert_eq!(codes[3], CODE_MAX);
        assert_eq!(codes[4], 0);
        assert_eq!(codes[6], -1_234_568);
        assert_eq!(h.borrow().counters.adc_reads, 1);
    }

    #[test]
    fn transfer_in_one_operation_matches_write_then_read() {
        let h = Harness::new().shared();
        h.borrow_mut().adc_inputs[5] = AnalogInput::Value(0.1);
        let mut adc = MockAdc::new(h.clone());
        let mut rx = [0u8; 1 + ADC_FRAME_BYTES];
        let mut tx = [0u8; 1 + ADC_FRAME_BYTES];
        tx[0] = ADC_CMD_READ_ALL;
        adc.transfer(&mut rx, &tx).unwrap();
        assert_eq!(decode(&rx[16..19]), 1_000_000);
    }

    #[test]
    fn wrong_command_reads_idle_line_and_is_counted() {
        let h = Harness::new().shared();
        let mut adc = MockAdc::new(h.clone());
        let mut buf = [0u8; ADC_FRAME_BYTES];
        adc.transaction(&mut [Operation::Write(&[0x00]), Operation::Read(&mut buf)])
            .unwrap();
        assert!(buf.iter().all(|&b| b == 0xFF));
        assert_eq!(h.borrow().counters.adc_bad, 1);
    }

    #[test]
    fn injected_bus_fault_is_an_error() {
        let h = Harness::new().shared();
        h.borrow_mut().adc_bus_fault = true;
        let mut adc = MockAdc::new(h);
        let mut buf = [0u8; ADC_FRAME_BYTES];
        assert_eq!(adc.read(&mut buf), Err(SpiBusError));
    }
}

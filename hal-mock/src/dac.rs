//! The rate-command DAC: an SPI device latching the write-all frame of `firmware::image`.
//!
//! Byte stream while chip-select is low: the command [`DAC_CMD_WRITE_ALL`], then eight channels
//! of big-endian `i16` (±10 V full scale). The frame latches into the outputs when chip-select
//! rises (end of the transaction) and only if it is complete and carries the right command;
//! anything else is ignored and the outputs keep their previous values, as a double-buffered
//! DAC does. The latched words sit in the [`Harness`](crate::harness::Harness), from where the
//! HIL runner drives the amplifiers.

use core::convert::Infallible;

use embedded_hal::spi::{self, Operation, SpiDevice};
use firmware::image::{DAC_CHANNELS, DAC_CMD_WRITE_ALL};

use crate::harness::SharedHarness;

/// Bytes of one write-all frame, the command byte included.
pub const DAC_FRAME_BYTES: usize = 1 + 2 * DAC_CHANNELS;

/// The rate-command DAC on the board's SPI bus.
pub struct MockDac {
    harness: SharedHarness,
}

impl MockDac {
    /// A DAC wired to `harness`.
    pub fn new(harness: SharedHarness) -> Self {
        Self { harness }
    }
}

impl spi::ErrorType for MockDac {
    type Error = Infallible;
}

impl SpiDevice for MockDac {
    fn transaction(&mut self, operations: &mut [Operation<'_, u8>]) -> Result<(), Infallible> {
        let mut frame = [0u8; DAC_FRAME_BYTES];
        let mut len = 0usize;
        let mut take = |b: u8| {
            if let Some(slot) = frame.get_mut(len) {
                *slot = b;
            }
            len += 1;
        };
        for op in operations.iter_mut() {
            match op {
                Operation::Write(words) => words.iter().for_each(|&b| take(b)),
                Operation::Transfer(read, write) => {
                    write.iter().for_each(|&b| take(b));
                    read.fill(0);
                }
                Operation::TransferInPlace(words) => {
                    words.iter().for_each(|&b| take(b));
                    words.fill(0);
                }
                Operation::Read(words) => {
                    // Clocks with MOSI idle low: the DAC sees zero bytes.
                    words.iter().for_each(|_| take(0));
                    words.fill(0);
                }
                Operation::DelayNs(_) => {}
            }
        }
        let mut h = self.harness.borrow_mut();
        if len == DAC_FRAME_BYTES && frame[0] == DAC_CMD_WRITE_ALL {
            for (word, bytes) in h.dac_words.iter_mut().zip(frame[1..].chunks_exact(2)) {
                *word = i16::from_be_bytes([bytes[0], bytes[1]]);
            }
            h.counters.dac_writes += 1;
        } else {
            h.counters.dac_bad += 1;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::harness::Harness;

    fn frame(words: [i16; DAC_CHANNELS]) -> Vec<u8> {
        let mut f = vec![DAC_CMD_WRITE_ALL];
        for w in words {
            f.extend_from_slice(&w.to_be_bytes());
        }
        f
    }

    #[test]
    fn write_all_latches_words_and_volts() {
        let h = Harness::new().shared();
        let mut dac = MockDac::new(h.clone());
        let words = [0, 16384, -16384, i16::MAX, i16::MIN, 1, -1, 23_593];
        dac.write(&frame(words)).unwrap();
        let hb = h.borrow();
        assert_eq!(hb.dac_words, words);
        assert!((hb.dac_volts(1) - 5.0).abs() < 1e-12);
        assert!((hb.dac_volts(4) + 10.0).abs() < 1e-12);
        assert!((hb.dac_volts(7) - 7.2000122).abs() < 1e-6);
        assert_eq!(hb.counters.dac_writes, 1);
    }

    #[test]
    fn split_writes_in_one_transaction_are_one_frame() {
        let h = Harness::new().shared();
        let mut dac = MockDac::new(h.clone());
        let f = frame([7; DAC_CHANNELS]);
        dac.transaction(&mut [Operation::Write(&f[..1]), Operation::Write(&f[1..])])
            .unwrap();
        assert_eq!(h.borrow().dac_words, [7; DAC_CHANNELS]);
    }

    #[test]
    fn bad_command_or_short_frame_keeps_previous_outputs() {
        let h = Harness::new().shared();
        let mut dac = MockDac::new(h.clone());
        dac.write(&frame([100; DAC_CHANNELS])).unwrap();
        let mut bad = frame([5; DAC_CHANNELS]);
        bad[0] = 0x00;
        dac.write(&bad).unwrap();
        dac.write(&frame([5; DAC_CHANNELS])[..10]).unwrap();
        let hb = h.borrow();
        assert_eq!(hb.dac_words, [100; DAC_CHANNELS]);
        assert_eq!(hb.counters.dac_bad, 2);
    }
}

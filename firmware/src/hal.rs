//! The hardware boundary: embedded-hal 1.0 traits, plus the two it lacks.
//!
//! embedded-hal 1.0 has no clock and no watchdog trait, so we define the smallest ones that the
//! scan cycle needs. Everything else is a standard trait:
//!
//! | signal | trait |
//! |---|---|
//! | e-stop, limit switches, drive ready, rotation home | [`InputPin`] |
//! | drive enables, brake releases | [`OutputPin`] |
//! | transducer ADC, rate-command DAC | [`SpiDevice`] |
//! | SRC link, elevation (ASC) link | [`serial::Read`] / [`serial::Write`] (non-blocking, `nb`) |
//! | scan timing | [`MonotonicClock`] |
//! | watchdog | [`Watchdog`] |

pub use embedded_hal::digital::{InputPin, OutputPin};
pub use embedded_hal::spi::{Operation, SpiDevice};
pub use embedded_hal_nb::serial;

/// A free-running microsecond counter.
///
/// The count wraps at `u32::MAX` (about 71.6 minutes); users must take differences with
/// `wrapping_sub`, never compare absolute values.
pub trait MonotonicClock {
    /// Microseconds since an arbitrary epoch, wrapping.
    fn now_us(&mut self) -> u32;
}

/// An independent watchdog that resets the board unless fed in time.
pub trait Watchdog {
    /// Restart the watchdog's countdown.
    fn feed(&mut self);
}

//! The production SRDC firmware image: the PLC-style scan cycle, one `Cabinet::scan` every
//! 20 ms, timed by SysTick.
//!
//! Board binding (QEMU `mps2-an386`, Cortex-M4F):
//! - **bound**: the scan timer and the microsecond clock (SysTick: a 20 ms period, the
//!   exception counts periods, the counter gives the position inside one);
//! - **not bound**: the transducer ADC and the rate DAC (SPI), the limit / e-stop / ready
//!   inputs, the enable and brake outputs, the two serial links and the watchdog. The
//!   AN386 image has no such converters, and driving its UART/GPIO/watchdog would need raw
//!   register access (`unsafe`), which this workspace forbids outside well-kept HAL crates.
//!   The unbound devices answer with errors, which the cabinet turns into fault inputs
//!   (every transducer reads the fault code, every switch reads tripped, no drive ready,
//!   output writes fail): the controller runs its real scan and keeps the outputs in the safe
//!   state. On a real board, replace `board` with the board HAL's types (any
//!   `embedded-hal` 1.0 pins, `SpiDevice`s and `embedded-hal-nb` serial ports) and set
//!   `board::CORE_CLOCK_HZ`; nothing else changes.
//!
//! State: the controller and the cabinet live in `main`'s frame, which never returns (no
//! `static mut`, no `unsafe`); `scripts/budgets.sh` measures that frame and the scan's stack
//! separately.
#![cfg_attr(target_os = "none", no_std, no_main)]

// Shared with the self-test; this image uses only its panic handler.
#[cfg(target_os = "none")]
#[allow(unused)]
mod support;

#[cfg(target_os = "none")]
mod board {
    //! The devices of the QEMU board (see the crate docs for what is bound).

    use core::sync::atomic::{AtomicU32, Ordering};
    use cortex_m::peripheral::{syst::SystClkSource, SCB, SYST};
    use embedded_hal::{digital, spi};
    use firmware::hal::{
        serial, InputPin, MonotonicClock, Operation, OutputPin, SpiDevice, Watchdog,
    };

    /// SysTick clock of the board [Hz] (mps2-an386: the 25 MHz FPGA system clock).
    pub const CORE_CLOCK_HZ: u32 = 25_000_000;
    /// Scan period [µs] (the article's 0.02 s sampling time).
    pub const SCAN_PERIOD_US: u32 = 20_000;
    const TICKS_PER_US: u32 = CORE_CLOCK_HZ / 1_000_000;
    /// SysTick reload for one scan period (must fit the 24-bit counter: 499 999 here).
    const RELOAD: u32 = SCAN_PERIOD_US * TICKS_PER_US - 1;
    const _: () = assert!(RELOAD <= 0x00FF_FFFF && CORE_CLOCK_HZ.is_multiple_of(1_000_000));

    /// Scan periods elapsed, counted by the SysTick exception.
    pub static PERIODS: AtomicU32 = AtomicU32::new(0);

    #[cortex_m_rt::exception]
    fn SysTick() {
        PERIODS.fetch_add(1, Ordering::Release);
    }

    /// Starts the 20 ms tick.
    pub fn start_scan_timer(syst: &mut SYST) {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RELOAD);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
    }

    /// Microseconds from SysTick: periods × 20 000 + the position inside the period.
    pub struct SysTickClock;

    impl MonotonicClock for SysTickClock {
        fn now_us(&mut self) -> u32 {
            loop {
                let periods = PERIODS.load(Ordering::Acquire);
                let pending = SCB::is_pendst_pending();
                let current = SYST::get_current();
                // Consistent only if no period ended and no wrap got pending meanwhile;
                // a wrap that is pending but not yet counted (interrupts masked) is one more
                // period, and `current` was read after it.
                if SCB::is_pendst_pending() == pending && PERIODS.load(Ordering::Acquire) == periods
                {
                    let in_period_us = RELOAD.saturating_sub(current) / TICKS_PER_US;
                    return periods
                        .wrapping_add(u32::from(pending))
                        .wrapping_mul(SCAN_PERIOD_US)
                        .wrapping_add(in_period_us);
                }
            }
        }
    }

    /// A digital input that is not wired on this board: every read fails (read as fail-safe).
    pub struct UnboundInput;
    impl digital::ErrorType for UnboundInput {
        type Error = digital::ErrorKind;
    }
    impl InputPin for UnboundInput {
        fn is_high(&mut self) -> Result<bool, Self::Error> {
            Err(digital::ErrorKind::Other)
        }
        fn is_low(&mut self) -> Result<bool, Self::Error> {
            Err(digital::ErrorKind::Other)
        }
    }

    /// A digital output that is not wired on this board: every write fails.
    pub struct UnboundOutput;
    impl digital::ErrorType for UnboundOutput {
        type Error = digital::ErrorKind;
    }
    impl OutputPin for UnboundOutput {
        fn set_low(&mut self) -> Result<(), Self::Error> {
            Err(digital::ErrorKind::Other)
        }
        fn set_high(&mut self) -> Result<(), Self::Error> {
            Err(digital::ErrorKind::Other)
        }
    }

    /// An SPI converter that is not fitted: every transaction fails.
    pub struct UnboundSpi;
    impl spi::ErrorType for UnboundSpi {
        type Error = spi::ErrorKind;
    }
    impl SpiDevice for UnboundSpi {
        fn transaction(&mut self, _ops: &mut [Operation<'_, u8>]) -> Result<(), Self::Error> {
            Err(spi::ErrorKind::Other)
        }
    }

    /// A serial port that is not connected: nothing arrives, nothing can be sent.
    pub struct UnboundSerial;
    impl serial::ErrorType for UnboundSerial {
        type Error = serial::ErrorKind;
    }
    impl serial::Read<u8> for UnboundSerial {
        fn read(&mut self) -> nb::Result<u8, Self::Error> {
            Err(nb::Error::WouldBlock)
        }
    }
    impl serial::Write<u8> for UnboundSerial {
        fn write(&mut self, _word: u8) -> nb::Result<(), Self::Error> {
            Err(nb::Error::WouldBlock)
        }
        fn flush(&mut self) -> nb::Result<(), Self::Error> {
            Ok(())
        }
    }

    /// The board's watchdog is not driven (see the crate docs): feeding does nothing.
    pub struct UnboundWatchdog;
    impl Watchdog for UnboundWatchdog {
        fn feed(&mut self) {}
    }
}

#[cfg(target_os = "none")]
mod target {
    use super::board::{
        start_scan_timer, SysTickClock, UnboundInput, UnboundOutput, UnboundSerial, UnboundSpi,
        UnboundWatchdog, PERIODS,
    };
    use core::sync::atomic::Ordering;
    use cortex_m_rt::entry;
    use firmware::cabinet::{Cabinet, CabinetPins};
    use firmware::controller::Controller;
    use firmware::settings::Settings;

    /// Marks the start of the scan loop, after start-up (the stack measurement paints here).
    #[inline(never)]
    fn scan_loop_begin() {
        core::hint::black_box(1u32);
    }

    /// Called after every scan (the stack measurement stops after a number of them).
    #[inline(never)]
    fn scan_done(periods: u32) {
        core::hint::black_box(periods);
    }

    /// Never returns; with no usable settings or core peripherals the drives are never
    /// enabled (they are disabled and braked at power-up).
    fn halt() -> ! {
        loop {
            cortex_m::asm::wfi();
        }
    }

    #[entry]
    fn main() -> ! {
        let Some(mut core) = cortex_m::Peripherals::take() else {
            halt()
        };
        let Ok(mut controller) = Controller::new(Settings::default()) else {
            halt()
        };
        let pins = CabinetPins {
            limits: core::array::from_fn(|_| core::array::from_fn(|_| UnboundInput)),
            drive_ready: core::array::from_fn(|_| UnboundInput),
            estop: UnboundInput,
            rotation_home: UnboundInput,
            enables: core::array::from_fn(|_| UnboundOutput),
            brake_releases: core::array::from_fn(|_| UnboundOutput),
        };
        let mut cabinet = Cabinet::new(
            pins,
            UnboundSpi,
            UnboundSpi,
            UnboundSerial,
            UnboundSerial,
            SysTickClock,
            UnboundWatchdog,
        );
        start_scan_timer(&mut core.SYST);
        scan_loop_begin();
        let mut seen = PERIODS.load(Ordering::Acquire);
        loop {
            // Sleep until the next 20 ms tick. A scan longer than a period shows up in the
            // controller's cycle statistics (exec time, gaps between scans), not here.
            while PERIODS.load(Ordering::Acquire) == seen {
                cortex_m::asm::wfi();
            }
            seen = PERIODS.load(Ordering::Acquire);
            cabinet.scan(&mut controller);
            scan_done(seen);
        }
    }
}

/// Host build: the binary exists only on the target (`cargo fw`); the same controller and
/// cabinet run on the host in the HIL (`srp track`).
#[cfg(not(target_os = "none"))]
fn main() {
    println!("srdc: target binary; build it with `cargo fw`, run it with `cargo qemu-srdc`");
}

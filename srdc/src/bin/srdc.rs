//! The production SRDC firmware image: the PLC-style scan cycle, one `Cabinet::scan` every
//! 20 ms, timed by SysTick. One source for every board; the board (`boards/`, chosen by the
//! cargo feature `pil` or `stm32f4`) supplies the cabinet's devices, the SysTick clock rate
//! and what happens around each scan:
//!
//! | board | devices | around each scan |
//! |---|---|---|
//! | `pil` (QEMU mps2-an386) | served from and recorded into a per-scan frame | receive the host's frame, answer what the scan wrote |
//! | `stm32f4` (STM32F405) | SPI1 ADC, SPI2 DAC, GPIO, USART1 (SRC), USART2 (ASC), IWDG | nothing (start-up banner on USART1) |
//!
//! The loop: sleep until the 20 ms tick; the board's `before_scan`; `Cabinet::scan` (read
//! inputs → `Controller::step` → write outputs → watchdog); the board's `after_scan`. A scan
//! longer than a period shows up in the controller's cycle statistics, not here.
//!
//! State: the controller and the cabinet live in `main`'s frame, which never returns (no
//! `static mut`, no `unsafe`); the budgets measure that frame and the scan's stack separately.
#![cfg_attr(target_os = "none", no_std, no_main)]

// Shared with the self-test; this image uses only its panic handler.
#[cfg(target_os = "none")]
#[allow(unused)]
mod support;

#[cfg(all(target_os = "none", feature = "pil", feature = "stm32f4"))]
compile_error!("build srdc for exactly one board: feature `pil` or `stm32f4`, not both");
#[cfg(all(target_os = "none", feature = "pil", not(feature = "stm32f4")))]
use board_pil as board;
#[cfg(all(target_os = "none", feature = "stm32f4", not(feature = "pil")))]
use board_stm32f4 as board;

#[cfg(target_os = "none")]
mod scan_timer {
    //! The 20 ms scan tick and the microsecond clock, both from SysTick (every Cortex-M has
    //! one, so this is not board code: the board only says how fast SysTick counts).

    use core::num::NonZeroU32;
    use core::sync::atomic::{AtomicU32, Ordering};
    use cortex_m::peripheral::{syst::SystClkSource, SCB, SYST};
    use firmware::hal::MonotonicClock;

    /// Scan period [µs] (the article's 0.02 s sampling time).
    pub const SCAN_PERIOD_US: u32 = 20_000;

    /// Scan periods elapsed, counted by the SysTick exception.
    static PERIODS: AtomicU32 = AtomicU32::new(0);

    #[cortex_m_rt::exception]
    fn SysTick() {
        PERIODS.fetch_add(1, Ordering::Release);
    }

    /// SysTick as the scan timer.
    pub struct ScanTimer {
        syst: SYST,
        clock: SysTickClock,
        seen: u32,
    }

    impl ScanTimer {
        /// A 20 ms tick on SysTick counting `core_clock_hz`; `None` unless the rate is a whole
        /// number of MHz whose period fits the 24-bit counter (up to 838 MHz).
        pub fn new(syst: SYST, core_clock_hz: u32) -> Option<Self> {
            let ticks_per_us = NonZeroU32::new(core_clock_hz / 1_000_000)
                .filter(|_| core_clock_hz.is_multiple_of(1_000_000))?;
            let reload = SCAN_PERIOD_US
                .checked_mul(ticks_per_us.get())?
                .checked_sub(1)
                .filter(|r| *r <= 0x00FF_FFFF)?;
            Some(Self {
                syst,
                clock: SysTickClock {
                    reload,
                    ticks_per_us,
                },
                seen: 0,
            })
        }

        /// The microsecond clock of this timer.
        pub fn clock(&self) -> SysTickClock {
            self.clock
        }

        /// Starts the tick.
        pub fn start(&mut self) {
            self.syst.set_clock_source(SystClkSource::Core);
            self.syst.set_reload(self.clock.reload);
            self.syst.clear_current();
            self.syst.enable_interrupt();
            self.syst.enable_counter();
            self.seen = PERIODS.load(Ordering::Acquire);
        }

        /// Sleeps until the next tick.
        pub fn wait_for_tick(&mut self) {
            while PERIODS.load(Ordering::Acquire) == self.seen {
                cortex_m::asm::wfi();
            }
            self.seen = PERIODS.load(Ordering::Acquire);
        }
    }

    /// Microseconds from SysTick: periods × 20 000 + the position inside the period.
    #[derive(Clone, Copy)]
    pub struct SysTickClock {
        reload: u32,
        ticks_per_us: NonZeroU32,
    }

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
                    let in_period_us = self.reload.saturating_sub(current) / self.ticks_per_us;
                    return periods
                        .wrapping_add(u32::from(pending))
                        .wrapping_mul(SCAN_PERIOD_US)
                        .wrapping_add(in_period_us);
                }
            }
        }
    }
}

#[cfg(target_os = "none")]
mod target {
    use super::board;
    use super::scan_timer::ScanTimer;
    use cortex_m_rt::entry;
    use firmware::cabinet::Cabinet;
    use firmware::controller::Controller;
    use firmware::settings::Settings;

    #[entry]
    fn main() -> ! {
        // The board first: its outputs go to the safe state (drives disabled, brakes set).
        let image = concat!("srdc ", env!("CARGO_PKG_VERSION"));
        let Some(board) = board::take(image, Settings::default().timeouts.watchdog_us) else {
            board::halt("the board is already taken")
        };
        let Some(core) = cortex_m::Peripherals::take() else {
            board::halt("the core peripherals are already taken")
        };
        let Ok(mut controller) = Controller::new(Settings::default()) else {
            board::halt("the default settings were refused")
        };
        let board::Board {
            devices: d,
            mut hooks,
            core_clock_hz,
        } = board;
        let Some(mut timer) = ScanTimer::new(core.SYST, core_clock_hz) else {
            board::halt("SysTick cannot tick 20 ms at this core clock")
        };
        let mut cabinet = Cabinet::new(
            d.pins,
            d.adc,
            d.dac,
            d.src,
            d.asc,
            timer.clock(),
            d.watchdog,
        );
        timer.start();
        // The scan loop's stack pointer, for the board's stack meter (the PIL board's).
        hooks.start(cortex_m::register::msp::read());
        loop {
            timer.wait_for_tick();
            hooks.before_scan();
            let report = cabinet.scan(&mut controller);
            hooks.after_scan(&report);
        }
    }
}

/// Host build: the image exists only on the target (`cargo fw`); the same controller and
/// cabinet run on the host in the HIL (`srp track`), and this image under QEMU in the PIL
/// (`srp pil`).
#[cfg(not(target_os = "none"))]
fn main() {
    println!("srdc: target image; build it with `cargo fw`, run it in the loop with `srp pil`");
}

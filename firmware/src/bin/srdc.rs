//! The production SRDC firmware image (placeholder until the controller lands).
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
mod target {
    use cortex_m as _; // critical-section implementation
    use cortex_m_rt::entry;
    use cortex_m_semihosting::debug;

    #[entry]
    fn main() -> ! {
        debug::exit(debug::EXIT_SUCCESS);
        loop {
            cortex_m::asm::wfi();
        }
    }

    #[panic_handler]
    fn panic(_info: &core::panic::PanicInfo) -> ! {
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    }
}

/// Host build: the binary exists only on the target.
#[cfg(not(target_os = "none"))]
fn main() {}

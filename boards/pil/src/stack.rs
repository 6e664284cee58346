//! Stack high-water marks by painting, measured by the board itself.
//!
//! cortex-m-rt (feature `paint-stack`) fills the whole stack region, `__sheap` up to
//! `_stack_start`, with [`STACK_PAINT_VALUE`] before `main` runs. The lowest word no longer
//! holding the paint is the deepest the stack has been. At the start of the scan loop the board
//! reads the start-up peak, then paints again below the loop's stack pointer; at the end of the
//! run the same read gives the deepest stack of any scan (SysTick exception frames included).
//! A push of the paint value itself could hide one word.

use cortex_m_rt::{heap_start, STACK_PAINT_VALUE};

/// Bytes left unpainted below the stack pointer of the painting call (its own frame).
const GUARD: usize = 128;

extern "C" {
    /// The top of the stack, from cortex-m-rt's linker script.
    static _stack_start: u32;
}

/// Stack figures taken at the start of the scan loop.
#[derive(Clone, Copy, Debug)]
pub struct StackMeter {
    bottom: usize,
    top: usize,
    loop_sp: usize,
    /// The paint below the loop ends here (below the painting call's frame).
    paint_end: usize,
    startup_low: usize,
}

/// The lowest address in `bottom..end` that no longer holds the paint (`end` if none).
fn lowest_touched(bottom: usize, end: usize) -> usize {
    let mut addr = bottom;
    while addr < end {
        // SAFETY: `bottom..end` lies between `__sheap` and the current stack pointer: RAM that
        // cortex-m-rt reserves for the stack and that no live object occupies (no heap); an
        // aligned volatile read of it has no side effect.
        let word = unsafe { core::ptr::read_volatile(addr as *const u32) };
        if word != STACK_PAINT_VALUE {
            return addr;
        }
        addr += 4;
    }
    end
}

impl StackMeter {
    /// At the start of the scan loop, whose stack pointer is `loop_sp`: reads the start-up
    /// peak and paints again below this call's own frame (the scans' deepest point is far
    /// below it: the guard keeps clear of the frames between the loop and here).
    #[inline(never)]
    pub fn at_loop_start(loop_sp: usize) -> Self {
        let bottom = heap_start() as usize;
        // Only the address of the linker symbol is taken, never its value (safe since 1.82).
        let top = core::ptr::addr_of!(_stack_start) as usize;
        let here = cortex_m::register::msp::read() as usize;
        let end = here.saturating_sub(GUARD) & !3;
        let startup_low = lowest_touched(bottom, end);
        let mut addr = bottom;
        while addr < end {
            // SAFETY: as in `lowest_touched`: unused stack RAM below this function's frame (the
            // guard keeps clear of it); exception handlers that run meanwhile push above `end`
            // or, if deeper, only into memory they no longer need once they return.
            unsafe { core::ptr::write_volatile(addr as *mut u32, STACK_PAINT_VALUE) };
            addr += 4;
        }
        Self {
            bottom,
            top,
            loop_sp,
            paint_end: end,
            startup_low,
        }
    }

    /// Bytes from the top to the loop's stack pointer: `main`'s frame (the state).
    pub fn main_frame_bytes(&self) -> u32 {
        bytes(self.top.saturating_sub(self.loop_sp))
    }

    /// Deepest stack from reset to the scan loop, from the top [bytes].
    pub fn startup_bytes(&self) -> u32 {
        bytes(self.top.saturating_sub(self.startup_low))
    }

    /// Deepest stack below the loop's stack pointer since [`StackMeter::at_loop_start`]
    /// (a scan that stayed above the painted region reads as reaching its top).
    pub fn scan_bytes(&self) -> u32 {
        bytes(
            self.loop_sp
                .saturating_sub(lowest_touched(self.bottom, self.paint_end)),
        )
    }
}

fn bytes(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

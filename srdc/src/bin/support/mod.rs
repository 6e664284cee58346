//! Target support shared by the binaries: the panic handler choice and the SysTick instruction
//! meter. Only compiled for `target_os = "none"`.

use core::fmt::Write as _;
use cortex_m::peripheral::{syst::SystClkSource, SYST};
use cortex_m_semihosting::hio::{self, HostStream};
use firmware::replay::ScanMeter;

/// Semihosting console without the `hprintln!` machinery (which keeps its stream in a
/// `RefCell` and so brings a borrow panic path into the image). Output is best effort: a
/// missing host drops it.
pub struct Console(Option<HostStream>);

impl Console {
    /// Opens the host's stdout.
    pub fn open() -> Self {
        Self(hio::hstdout().ok())
    }

    /// Writes one line.
    pub fn line(&mut self, args: core::fmt::Arguments<'_>) {
        if let Some(out) = self.0.as_mut() {
            // Best effort: nothing useful to do when the host refuses the write.
            let _ = out.write_fmt(args);
            let _ = out.write_str("\n");
        }
    }
}

/// `say!(console, "format", args…)`: one line on the semihosting console.
macro_rules! say {
    ($console:expr, $($arg:tt)*) => {
        $console.line(format_args!($($arg)*))
    };
}
pub(crate) use say;

// Release images link `panic-never`: its handler calls a symbol that does not exist, so the
// image links only if the optimiser proved every panic unreachable. A change that adds a
// reachable panic fails the build; `scripts/panic-paths.sh` (feature `panic-report`) names the
// functions that still reach one.
#[cfg(all(not(debug_assertions), not(feature = "panic-report")))]
use panic_never as _;

/// Debug images (and `panic-report` analysis builds): print the panic over semihosting and exit
/// with a failure status, so a QEMU run fails loudly.
#[cfg(any(debug_assertions, feature = "panic-report"))]
#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    say!(Console::open(), "panic: {}", info);
    cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

/// Full SysTick range: a 24-bit down-counter.
const SYST_RELOAD_MAX: u32 = 0x00FF_FFFF;

/// Per-scan cost figures of one replay [SysTick ticks].
#[derive(Clone, Copy, Default)]
pub struct ScanStats {
    /// Largest scan.
    pub max_ticks: u32,
    /// Index of the largest scan (0 = first scan of the replay).
    pub max_scan: u32,
    /// Sum over scans.
    pub sum_ticks: u64,
    /// Scans measured.
    pub scans: u32,
    /// Scans above the budget given to [`InstructionMeter::set_budget_ticks`].
    pub over_budget: u32,
    /// The first [`OVER_BUDGET_LISTED`] of them: (scan index, ticks).
    pub first_over: [(u32, u32); OVER_BUDGET_LISTED],
}

/// How many over-budget scans a [`ScanStats`] lists by index.
pub const OVER_BUDGET_LISTED: usize = 8;

impl ScanStats {
    /// Mean scan [ticks].
    pub fn mean_ticks(&self) -> u64 {
        self.sum_ticks / u64::from(self.scans.max(1))
    }

    /// Adds another replay's figures (scan indices of `other` are not kept).
    pub fn merge(&mut self, other: &ScanStats) {
        if other.max_ticks > self.max_ticks {
            self.max_ticks = other.max_ticks;
            self.max_scan = other.max_scan;
        }
        self.sum_ticks = self.sum_ticks.saturating_add(other.sum_ticks);
        self.scans = self.scans.saturating_add(other.scans);
        self.over_budget = self.over_budget.saturating_add(other.over_budget);
    }
}

/// Counts SysTick ticks across each scan (the counter is free-running, no interrupt).
///
/// Under QEMU with `-icount shift=N` the virtual clock advances 2^N ns per executed
/// instruction, so ticks are proportional to INSTRUCTIONS executed (not Cortex-M4 cycles: QEMU
/// does not model pipeline, wait states or multi-cycle instructions). [`calibrate`] measures
/// ticks per instruction with a loop of known length, so the figure does not depend on N.
///
/// [`calibrate`]: InstructionMeter::calibrate
pub struct InstructionMeter {
    /// Owned so that nothing else reconfigures the counter while it measures.
    _syst: SYST,
    started: u32,
    budget_ticks: u32,
    stats: ScanStats,
}

impl InstructionMeter {
    /// Starts SysTick free-running on the core clock, interrupt off.
    pub fn new(mut syst: SYST) -> Self {
        syst.disable_interrupt();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(SYST_RELOAD_MAX);
        syst.clear_current();
        syst.enable_counter();
        Self {
            _syst: syst,
            started: 0,
            budget_ticks: u32::MAX,
            stats: ScanStats::default(),
        }
    }

    fn elapsed_since(&self, start: u32) -> u32 {
        // Down-counter: elapsed = start - now, modulo 2^24 (a scan is far below 2^24 ticks).
        start.wrapping_sub(SYST::get_current()) & SYST_RELOAD_MAX
    }

    /// Ticks taken by `cortex_m::asm::delay(cycles)`, a two-instruction loop that executes
    /// `2 * (cycles + 1)` instructions with cortex-m 0.7.10 (plus a call overhead of a few).
    pub fn calibrate(&self, cycles: u32) -> u32 {
        let start = SYST::get_current();
        cortex_m::asm::delay(cycles);
        self.elapsed_since(start)
    }

    /// Ticks measured with nothing between start and stop (the meter's own overhead).
    pub fn overhead(&self) -> u32 {
        let start = SYST::get_current();
        self.elapsed_since(start)
    }

    /// Scans longer than this count as over budget.
    pub fn set_budget_ticks(&mut self, ticks: u32) {
        self.budget_ticks = ticks;
    }

    /// The figures since the last call, and a fresh start.
    pub fn take_stats(&mut self) -> ScanStats {
        core::mem::take(&mut self.stats)
    }
}

impl ScanMeter for InstructionMeter {
    fn start(&mut self) {
        self.started = SYST::get_current();
    }

    fn stop(&mut self) {
        let ticks = self.elapsed_since(self.started);
        let s = &mut self.stats;
        if ticks > s.max_ticks {
            s.max_ticks = ticks;
            s.max_scan = s.scans;
        }
        if ticks > self.budget_ticks {
            if let Some(slot) = s.first_over.get_mut(s.over_budget as usize) {
                *slot = (s.scans, ticks);
            }
            s.over_budget = s.over_budget.saturating_add(1);
        }
        s.sum_ticks = s.sum_ticks.saturating_add(u64::from(ticks));
        s.scans = s.scans.saturating_add(1);
    }
}

/// Converts ticks to instructions with a calibration of `calib_ticks` for `calib_instr`
/// instructions (integer arithmetic, rounded to nearest).
pub fn ticks_to_instructions(ticks: u64, calib_ticks: u32, calib_instr: u32) -> u64 {
    let num = ticks.saturating_mul(u64::from(calib_instr));
    let den = u64::from(calib_ticks.max(1));
    num.saturating_add(den / 2) / den
}

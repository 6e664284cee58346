//! Replay self-test for the target (QEMU `mps2-an386` or a real Cortex-M4F board).
//!
//! Feeds the checked-in vectors (`firmware/vectors/*.bin`, recorded on the host by
//! `cargo run -p srp-tests --example record_vectors`) through the REAL controller scan and
//! compares every output image, status frames included, bit for bit with the host's. Exits
//! through semihosting: 0 when every scan matches, failure (QEMU exit status 1) with the first
//! mismatch printed otherwise.
//!
//! It also measures each scan with SysTick. Run under QEMU with `-icount shift=N` (the cargo
//! runner does), SysTick ticks are proportional to executed INSTRUCTIONS, not Cortex-M4 cycles;
//! the test calibrates ticks per instruction with a loop of known length and prints the maximum
//! and mean instructions per scan (`scripts/budgets.sh` reads that line).
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
mod support;

// The self-test uses no board device, but the STM32's image needs the chip's interrupt vector
// table, which comes with its peripheral crate.
#[cfg(all(target_os = "none", feature = "stm32f4"))]
use board_stm32f4 as _;

/// The vector files, in replay order; each starts from a fresh controller.
#[cfg_attr(not(target_os = "none"), allow(dead_code))]
const VECTORS: &[(&str, &[u8])] = &[
    (
        "startup_track",
        include_bytes!("../../../firmware/vectors/startup_track.bin"),
    ),
    (
        "fault_ack",
        include_bytes!("../../../firmware/vectors/fault_ack.bin"),
    ),
    (
        "worst_case",
        include_bytes!("../../../firmware/vectors/worst_case.bin"),
    ),
];

#[cfg(target_os = "none")]
mod target {
    use super::support::{say, ticks_to_instructions, Console, InstructionMeter, ScanStats};
    use super::VECTORS;
    use cortex_m_rt::entry;
    use cortex_m_semihosting::debug;
    use firmware::controller::Controller;
    use firmware::image::{InputImage, OutputImage};
    use firmware::replay::{self, ReplayFailure, ScanLogic};
    use firmware::settings::Settings;

    /// Instructions executed by `cortex_m::asm::delay(CALIB_CYCLES)`: cortex-m 0.7.10 loops
    /// `cycles + 1` times over two instructions (`subs`, `bne`). Until 2026-12 this said
    /// `2 × (1 + cycles/2)`, an older release's loop, and every count was half the truth;
    /// `scripts/budgets.sh` now checks the calibration against QEMU's `-icount` clock.
    const CALIB_CYCLES: u32 = 100_000;
    const CALIB_INSTRUCTIONS: u32 = 2 * (CALIB_CYCLES + 1);
    /// The scan budget of issues 5 and 14 [instructions]: their 4,000 was measured with the
    /// calibration that counted half of every instruction (see `CALIB_INSTRUCTIONS`), so in
    /// executed instructions it is 8,000.
    const BUDGET_INSTRUCTIONS: u32 = 8_000;

    struct Logic(Controller);

    impl ScanLogic for Logic {
        fn scan(&mut self, input: &InputImage) -> &OutputImage {
            self.0.step(input)
        }
    }

    /// Marks the start of the replays (the stack measurement paints below this frame).
    #[inline(never)]
    fn stack_mark_begin() {
        // Distinct bodies, so that the linker does not fold the two marks into one.
        core::hint::black_box(1u32);
    }

    /// Marks the end of the replays (the stack measurement reads the paint here).
    #[inline(never)]
    fn stack_mark_end() {
        core::hint::black_box(2u32);
    }

    /// Ticks to instructions, with the calibration and the meter's overhead removed.
    struct Scale {
        calib_ticks: u32,
        overhead_ticks: u32,
    }

    impl Scale {
        fn instructions(&self, ticks: u64) -> u64 {
            ticks_to_instructions(
                ticks.saturating_sub(u64::from(self.overhead_ticks)),
                self.calib_ticks,
                CALIB_INSTRUCTIONS,
            )
        }
    }

    fn report(console: &mut Console, scale: &Scale, what: &str, s: &ScanStats) {
        say!(
            console,
            "selftest: {}: instructions per scan max {} (scan {}) mean {}; {} of {} scans over {}",
            what,
            scale.instructions(u64::from(s.max_ticks)),
            s.max_scan,
            scale.instructions(s.mean_ticks()),
            s.over_budget,
            s.scans,
            BUDGET_INSTRUCTIONS
        );
        let listed = s.first_over.iter().take(s.over_budget as usize);
        for (scan, ticks) in listed {
            say!(
                console,
                "selftest: {}: scan {} over budget: {} instructions",
                what,
                scan,
                scale.instructions(u64::from(*ticks))
            );
        }
    }

    /// Replays every vector file from a fresh controller; false on the first failure.
    fn run_all(
        console: &mut Console,
        meter: &mut InstructionMeter,
        scale: &Scale,
        total: &mut ScanStats,
    ) -> bool {
        for (name, bytes) in VECTORS {
            let controller = match Controller::new(Settings::default()) {
                Ok(c) => c,
                Err(e) => {
                    say!(console, "selftest: default settings rejected: {:?}", e);
                    return false;
                }
            };
            let mut logic = Logic(controller);
            let result = replay::run(&mut logic, bytes, meter);
            let stats = meter.take_stats();
            match result {
                Ok(scans) => {
                    say!(console, "selftest: {}: {} scans match", name, scans);
                    report(console, scale, name, &stats);
                    total.merge(&stats);
                }
                Err(ReplayFailure::Decode(e)) => {
                    say!(console, "selftest: {}: bad vector file: {:?}", name, e);
                    return false;
                }
                Err(ReplayFailure::Mismatch { scan, mismatch }) => {
                    say!(
                        console,
                        "selftest: {}: MISMATCH in scan {}: {:?} expected {} got {}",
                        name,
                        scan,
                        mismatch.field,
                        mismatch.expected,
                        mismatch.actual
                    );
                    return false;
                }
            }
        }
        true
    }

    #[entry]
    fn main() -> ! {
        let mut console = Console::open();
        let ok = match cortex_m::Peripherals::take() {
            Some(p) => {
                let mut meter = InstructionMeter::new(p.SYST);
                let overhead_ticks = meter.overhead();
                let calib_ticks = meter.calibrate(CALIB_CYCLES).saturating_sub(overhead_ticks);
                let scale = Scale {
                    calib_ticks,
                    overhead_ticks,
                };
                say!(
                    console,
                    "selftest: calibration {} SysTick ticks per {} instructions, meter overhead {} ticks",
                    calib_ticks,
                    CALIB_INSTRUCTIONS,
                    overhead_ticks
                );
                let budget_ticks = u64::from(BUDGET_INSTRUCTIONS)
                    .saturating_mul(u64::from(calib_ticks))
                    / u64::from(CALIB_INSTRUCTIONS)
                    + u64::from(overhead_ticks);
                meter.set_budget_ticks(u32::try_from(budget_ticks).unwrap_or(u32::MAX));
                let mut total = ScanStats::default();
                stack_mark_begin();
                let ok = run_all(&mut console, &mut meter, &scale, &mut total);
                stack_mark_end();
                // The line scripts/budgets.sh reads.
                say!(
                    console,
                    "selftest: instructions per scan (QEMU -icount; instructions, not cycles): max {} mean {} over {} scans",
                    scale.instructions(u64::from(total.max_ticks)),
                    scale.instructions(total.mean_ticks()),
                    total.scans
                );
                ok
            }
            None => false,
        };
        if ok {
            say!(console, "selftest: PASS");
            debug::exit(debug::EXIT_SUCCESS);
        } else {
            say!(console, "selftest: FAIL");
            debug::exit(debug::EXIT_FAILURE);
        }
        loop {
            cortex_m::asm::wfi();
        }
    }
}

/// Host build: the self-test runs on the target; on the host, `firmware/tests/replay.rs`
/// replays the same vectors.
#[cfg(not(target_os = "none"))]
fn main() {
    println!("selftest: target binary; on the host run `cargo test -p firmware --test replay`");
}

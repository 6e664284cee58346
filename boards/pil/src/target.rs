//! The board on the target: the exchange with the host over two semihosting FIFOs, the scan
//! timing figures and the stack meter.
//!
//! The host creates the FIFOs `pil.in` (host → target) and `pil.out` (target → host) in
//! QEMU's working directory and holds them open before QEMU starts, so opening them here does
//! not block. Per scan: [`Hooks::before_scan`] blocks in a semihosting read until the host's
//! frame is complete (QEMU's virtual clock does not advance meanwhile under `-icount`), and
//! [`Hooks::after_scan`] writes the answer. End of file on `pil.in` (the host went away) or a
//! frame that does not decode ends the run with a failure exit; [`HostFrame::Stop`] ends it
//! with the [`Final`] figures and a success exit; [`HostFrame::Reset`] resets the core
//! (`SYSRESETREQ`), as the board's watchdog would.

use core::cell::RefCell;
use core::sync::atomic::{AtomicBool, Ordering};

use cortex_m::interrupt::Mutex;
use cortex_m::peripheral::{SCB, SYST};
use cortex_m_semihosting::{debug, hio};
use firmware::cabinet::ScanReport;

use crate::devices::{Access, Devices, Exchange};
use crate::frame::{Final, Hello, HostCommand, TargetFrame, FORMAT_VERSION, IMAGE_NAME_BYTES};
use crate::semihosting::{HostFile, READ_BINARY, WRITE_BINARY};
use crate::stack::StackMeter;

/// SysTick clock of QEMU's mps2-an386 [Hz] (the 25 MHz FPGA system clock).
pub const CORE_CLOCK_HZ: u32 = 25_000_000;

/// `cortex_m::asm::delay(CALIB_CYCLES)` runs `CALIB_CYCLES + 1` iterations of a
/// two-instruction loop (cortex-m 0.7.10; an older release's `1 + CALIB_CYCLES / 2` was assumed
/// here until 2026-12, which halved every count).
const CALIB_CYCLES: u32 = 20_000;
const CALIB_INSTRUCTIONS: u32 = 2 * (CALIB_CYCLES + 1);

/// The one exchange of the board, reached by the devices through [`TheExchange`].
static EXCHANGE: Mutex<RefCell<Exchange>> = Mutex::new(RefCell::new(Exchange::new()));

/// The devices' handle to [`EXCHANGE`] (zero-sized: 54 pins take 54 bytes).
#[derive(Clone, Copy)]
pub struct TheExchange;

impl Access for TheExchange {
    fn with<R>(self, f: impl FnOnce(&mut Exchange) -> R) -> Option<R> {
        cortex_m::interrupt::free(|cs| {
            EXCHANGE
                .borrow(cs)
                .try_borrow_mut()
                .ok()
                .map(|mut ex| f(&mut ex))
        })
    }
}

/// Everything the image needs from the board.
pub struct Board {
    /// The cabinet's devices.
    pub devices: Devices<TheExchange>,
    /// What the board does around each scan.
    pub hooks: Hooks,
    /// SysTick clock [Hz].
    pub core_clock_hz: u32,
}

/// Brings the board up: the link to the host, for the image named `image` (name and version,
/// sent in the greeting). Without a PIL host (the FIFOs cannot be opened) the run ends at once
/// with a failure exit and a console line. The watchdog is the host's (its harness times the
/// feeds), so the timeout is not used here.
pub fn take(image: &'static str, _watchdog_timeout_us: u32) -> Option<Board> {
    static TAKEN: AtomicBool = AtomicBool::new(false);
    if TAKEN.swap(true, Ordering::AcqRel) {
        return None;
    }
    let link = match (
        HostFile::open(c"pil.in", READ_BINARY),
        HostFile::open(c"pil.out", WRITE_BINARY),
    ) {
        (Ok(rx), Ok(tx)) => Link { rx, tx },
        _ => {
            halt("cannot open pil.in / pil.out in QEMU's working directory: run me with `srp pil`")
        }
    };
    Some(Board {
        devices: Devices::new(TheExchange),
        hooks: Hooks {
            image,
            link,
            stack: None,
            scans: 0,
            scan_start: 0,
        },
        core_clock_hz: CORE_CLOCK_HZ,
    })
}

struct Link {
    rx: HostFile,
    tx: HostFile,
}

/// The exchange with the host around each scan.
pub struct Hooks {
    image: &'static str,
    link: Link,
    stack: Option<StackMeter>,
    scans: u32,
    /// SysTick count when the scan began.
    scan_start: u32,
}

/// Room for the greeting and the final figures (the scan frames use the exchange's buffer).
const SMALL_FRAME: usize = 64;

/// One line `pil: <parts…>` on the semihosting console (QEMU's stdout), best effort. Plain
/// strings, no formatting machinery: `core::fmt` would cost kilobytes of flash.
fn say(parts: &[&str]) {
    if let Ok(mut out) = hio::hstdout() {
        for p in ["pil: "].iter().chain(parts).chain(&["\n"]) {
            let _ = out.write_all(p.as_bytes());
        }
    }
}

/// Start-up failed: says why and ends the run (QEMU exits with a failure status, so the host
/// sees it at once instead of waiting for a greeting).
pub fn halt(why: &str) -> ! {
    say(&[why]);
    exit(false)
}

/// Ends the run (QEMU exits with the status).
fn exit(ok: bool) -> ! {
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}

/// SysTick ticks from `start` to now (less than one reload period).
fn ticks_since(start: u32) -> u32 {
    let now = SYST::get_current();
    let period = SYST::get_reload().wrapping_add(1);
    if start >= now {
        start - now
    } else {
        start.wrapping_add(period).wrapping_sub(now)
    }
}

impl Hooks {
    /// Before the first scan (the scan timer runs): paints the stack below `loop_sp` (the scan
    /// loop's stack pointer) for the scan measurement, calibrates SysTick ticks per instruction
    /// and greets the host.
    #[inline(never)]
    pub fn start(&mut self, loop_sp: u32) {
        self.stack = Some(StackMeter::at_loop_start(loop_sp as usize));
        let t0 = SYST::get_current();
        cortex_m::asm::delay(CALIB_CYCLES);
        let calib_ticks = ticks_since(t0);
        let mut name = heapless::Vec::<u8, IMAGE_NAME_BYTES>::new();
        for part in [self.image, " (pil, mps2-an386)"] {
            let _ = name.extend_from_slice(part.as_bytes());
        }
        self.send(&TargetFrame::Hello(Hello {
            version: FORMAT_VERSION,
            core_clock_hz: CORE_CLOCK_HZ,
            calib_ticks,
            calib_instructions: CALIB_INSTRUCTIONS,
            image: name,
        }));
    }

    /// After the 20 ms tick: waits for the host's frame of this scan and latches it, in the
    /// same number of instructions whatever it carries (the devices read it in place during
    /// the scan), so the scan's clock reading keeps a fixed offset from the tick.
    /// (Not inlined, like [`Hooks::after_scan`]: its temporaries then live on the scan's stack
    /// only while it runs, not in `main`'s frame for ever.)
    #[inline(never)]
    pub fn before_scan(&mut self) {
        match self.receive() {
            Ok(HostCommand::Scan) => {}
            Ok(HostCommand::Stop) => {
                let stack = self.stack;
                let fin = Final {
                    scans: self.scans,
                    stack_main_frame_bytes: stack.map_or(0, |s| s.main_frame_bytes()),
                    stack_startup_bytes: stack.map_or(0, |s| s.startup_bytes()),
                    stack_scan_bytes: stack.map_or(0, |s| s.scan_bytes()),
                };
                self.send(&TargetFrame::Final(fin));
                exit(true)
            }
            Ok(HostCommand::Reset) => SCB::sys_reset(),
            Err(why) => {
                say(&[why, "; stopping"]);
                exit(false)
            }
        }
        self.scan_start = SYST::get_current();
    }

    /// After `Cabinet::scan`: answers the host with what the scan wrote.
    #[inline(never)]
    pub fn after_scan(&mut self, report: &ScanReport) {
        let ticks = ticks_since(self.scan_start);
        self.scans = self.scans.wrapping_add(1);
        let tx = &self.link.tx;
        let sent = TheExchange.with(|ex| {
            let out = ex.outputs_mut();
            out.report = *report;
            out.ticks = ticks;
            ex.encode_answer().map(|bytes| tx.write_all(bytes).is_ok())
        });
        match sent {
            Some(Ok(true)) => {}
            Some(Ok(false)) => {
                say(&["the host stopped reading pil.out"]);
                exit(false)
            }
            _ => {
                say(&["cannot encode the answer"]);
                exit(false)
            }
        }
    }

    fn send(&mut self, frame: &TargetFrame) {
        let mut buf = [0u8; SMALL_FRAME];
        let ok = frame
            .encode(&mut buf)
            .ok()
            .and_then(|n| buf.get(..n))
            .is_some_and(|b| self.link.tx.write_all(b).is_ok());
        if !ok {
            say(&["cannot send a frame to the host"]);
            exit(false)
        }
    }

    /// Reads until a whole frame from the host is in the exchange, and takes it.
    ///
    /// The read runs inside the exchange's critical section. On a real board that would hold
    /// off the tick; under QEMU's `-icount` the virtual clock stands still while the target
    /// waits for the host, so no tick can come due meanwhile.
    fn receive(&mut self) -> Result<HostCommand, &'static str> {
        let rx = &self.link.rx;
        loop {
            let step = TheExchange.with(|ex| match ex.take_frame() {
                Ok(Some(command)) => Ok(Some(command)),
                Err(_) => Err("a frame from the host does not decode"),
                Ok(None) => match rx.read(ex.receive_space()) {
                    Ok(0) | Err(_) => Err("end of pil.in (the host went away)"),
                    Ok(n) => {
                        ex.received(n);
                        Ok(None)
                    }
                },
            });
            match step {
                Some(Ok(Some(command))) => return Ok(command),
                Some(Ok(None)) => {}
                Some(Err(why)) => return Err(why),
                None => return Err("the exchange is in use"),
            }
        }
    }
}

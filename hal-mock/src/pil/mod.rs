//! Processor-in-the-loop: the shipped `srdc` image, built for the PIL board
//! (`boards/pil`), runs under QEMU in place of this host's controller.
//!
//! [`PilTarget`] is a [`Target`] for [`Hil`](crate::hil::Hil): the HIL runs the plant, the
//! simulated SRC and antenna servo controller, the watchdog and the faults exactly as it does
//! for `srp track`; only the scan itself goes to the target. Per scan the host reads the
//! virtual cabinet's devices into a frame ([`bridge::sample`]), sends it down the `pil.in`
//! FIFO, waits for the answer on `pil.out` and applies what the target's scan wrote to the same
//! devices ([`bridge::apply`]). QEMU runs with `-icount shift=5,sleep=off`: virtual time
//! advances by instructions executed, never while the target waits for the host, so a run is
//! deterministic and the target's SysTick counts instructions.
//!
//! The target's own figures come back too: SysTick ticks per scan (converted to instructions
//! with the calibration the target measured at boot: QEMU instructions, not Cortex-M4 cycles),
//! the stack high-water marks it measured by painting, and the wall time from starting QEMU to
//! its greeting. [`process`] keeps QEMU bounded: every wait has a deadline, and the process is
//! killed and reaped on every path.

pub mod bridge;
pub mod process;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use board_pil::frame::{Final, Hello, HostFrame, TargetFrame, FORMAT_VERSION, MAX_FRAME};
use firmware::protocol::{
    Received, Rejected, SrdcDecoder, SrdcMessage, Status, DEFAULT_RESYNC_AFTER_US,
};
use serde_json::Value;

use crate::hil::{HilError, Target, TargetScan, VirtualCabinet};
pub use process::{PilError, TargetProcess};

/// The `-icount` shift QEMU runs with: one instruction = 2^5 ns of virtual time.
pub const ICOUNT_SHIFT: u8 = 5;

/// How to run the target.
#[derive(Clone, Debug)]
pub struct PilConfig {
    /// The `srdc` ELF built for the PIL board.
    pub elf: PathBuf,
    /// The emulator (`qemu-system-arm`, found on `PATH` when not a path).
    pub qemu: PathBuf,
    /// Longest wait from starting QEMU to the target's greeting (also after a reset).
    pub boot_timeout: Duration,
    /// Longest wait for the answer to one scan (a scan takes about 0.1 ms: this only bounds a
    /// target that stopped answering, on a loaded machine).
    pub answer_timeout: Duration,
    /// Set by the caller (a Ctrl-C handler) to end any wait with an error.
    pub interrupt: Option<Arc<AtomicBool>>,
}

impl PilConfig {
    /// Defaults for `elf`: `qemu-system-arm` from `PATH`, 20 s to boot, 10 s per answer.
    pub fn new(elf: impl Into<PathBuf>) -> Self {
        Self {
            elf: elf.into(),
            qemu: PathBuf::from("qemu-system-arm"),
            boot_timeout: Duration::from_secs(20),
            answer_timeout: Duration::from_secs(10),
            interrupt: None,
        }
    }

    /// QEMU's arguments: the mps2-an386 machine, no display or monitor, UART0 to nothing,
    /// semihosting on the host's files, instruction counting, the image.
    pub fn qemu_args(&self) -> Vec<String> {
        let elf = std::fs::canonicalize(&self.elf).unwrap_or_else(|_| self.elf.clone());
        [
            "-machine",
            "mps2-an386",
            "-cpu",
            "cortex-m4",
            "-display",
            "none",
            "-monitor",
            "none",
            "-chardev",
            "null,id=uart0",
            "-serial",
            "chardev:uart0",
            "-semihosting-config",
            "enable=on,target=native",
            "-icount",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([
            format!("shift={ICOUNT_SHIFT},sleep=off"),
            "-kernel".into(),
            elf.display().to_string(),
        ])
        .collect()
    }

    /// How the processor is named in reports.
    pub fn processor(&self) -> String {
        format!("QEMU mps2-an386 (Cortex-M4F), -icount shift={ICOUNT_SHIFT},sleep=off")
    }
}

/// Per-scan instruction counts.
#[derive(Clone, Copy, Debug, Default)]
struct Instructions {
    max: u64,
    max_at_scan: u64,
    sum: u64,
    scans: u64,
}

/// The `srdc` image under QEMU, as the scan of a [`Hil`](crate::hil::Hil).
pub struct PilTarget {
    config: PilConfig,
    process: TargetProcess,
    hello: Hello,
    started: Instant,
    startup: Duration,
    first_answer: Option<Duration>,
    /// The host's scan counter (the target echoes it).
    scan: u32,
    restarts: u32,
    decoder: SrdcDecoder,
    instructions: Instructions,
    /// Wall time spent exchanging frames (sending, the target's scan, receiving).
    exchange_time: Duration,
    buf: Vec<u8>,
}

fn target_error(e: PilError) -> HilError {
    HilError::Target(e.to_string())
}

impl PilTarget {
    /// Starts QEMU on `config.elf` and waits for the target's greeting.
    pub fn start(config: PilConfig) -> Result<Self, HilError> {
        if !config.elf.is_file() {
            return Err(HilError::Target(format!(
                "no target image at {}",
                config.elf.display()
            )));
        }
        let qemu = if config.qemu.components().count() > 1 {
            config.qemu.clone()
        } else {
            let name = config.qemu.display().to_string();
            process::which(&name).ok_or_else(|| {
                HilError::Target(format!(
                    "{name} is not on PATH (Debian: apt-get install qemu-system-arm)"
                ))
            })?
        };
        let started = Instant::now();
        let mut process =
            TargetProcess::spawn(&qemu, &config.qemu_args(), config.interrupt.clone())
                .map_err(target_error)?;
        let hello = Self::greeting(&mut process, config.boot_timeout)?;
        Ok(Self {
            startup: started.elapsed(),
            started,
            process,
            hello,
            config,
            first_answer: None,
            scan: 0,
            restarts: 0,
            decoder: SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US),
            instructions: Instructions::default(),
            exchange_time: Duration::ZERO,
            buf: vec![0; MAX_FRAME],
        })
    }

    fn greeting(process: &mut TargetProcess, timeout: Duration) -> Result<Hello, HilError> {
        let payload = process
            .receive(timeout, "the target's greeting")
            .map_err(target_error)?;
        match TargetFrame::decode(&payload) {
            Ok(TargetFrame::Hello(h)) if h.version == FORMAT_VERSION => Ok(h),
            Ok(TargetFrame::Hello(h)) => Err(target_error(process.error(format!(
                "the image speaks frame format {}, this host {FORMAT_VERSION}: rebuild one of them",
                h.version
            )))),
            other => Err(target_error(
                process.error(format!("expected the greeting, got {other:?}")),
            )),
        }
    }

    /// The greeting the target sent at its last boot.
    pub fn hello(&self) -> &Hello {
        &self.hello
    }

    /// Wall time from starting QEMU to the first greeting.
    pub fn startup(&self) -> Duration {
        self.startup
    }

    /// The process (for its PID and output).
    pub fn process(&self) -> &TargetProcess {
        &self.process
    }

    fn send(&mut self, frame: &HostFrame) -> Result<(), HilError> {
        let n = frame
            .encode(&mut self.buf)
            .map_err(|e| HilError::Target(format!("cannot encode {frame:?}: {e:?}")))?;
        let bytes = self.buf.get(..n).unwrap_or_default().to_vec();
        self.process.send(&bytes).map_err(target_error)
    }

    /// Instructions for `ticks` SysTick ticks, by the target's calibration (rounded).
    pub fn instructions(&self, ticks: u32) -> u64 {
        let num = u64::from(ticks) * u64::from(self.hello.calib_instructions);
        let den = u64::from(self.hello.calib_ticks.max(1));
        (num + den / 2) / den
    }

    fn image_name(&self) -> String {
        String::from_utf8_lossy(&self.hello.image).into_owned()
    }
}

/// Every SRDC message in `bytes` (one scan's transmission), decoded with `decoder`.
pub fn srdc_messages(
    decoder: &mut SrdcDecoder,
    mut bytes: &[u8],
    now_us: u32,
) -> Vec<Result<Received<SrdcMessage>, Rejected>> {
    let mut out = Vec::new();
    while !bytes.is_empty() {
        let (used, r) = decoder.push_bytes(bytes, now_us);
        bytes = bytes.get(used.max(1)..).unwrap_or_default();
        out.extend(r);
    }
    out
}

/// The status among `messages`, if one decoded.
pub fn status_of(messages: &[Result<Received<SrdcMessage>, Rejected>]) -> Option<Status> {
    messages.iter().find_map(|m| match m {
        Ok(Received {
            message: SrdcMessage::Status(s),
            ..
        }) => Some(*s),
        _ => None,
    })
}

impl Target for PilTarget {
    fn scan(&mut self, cabinet: &mut VirtualCabinet) -> Result<TargetScan, HilError> {
        let t0 = Instant::now();
        let inputs = bridge::sample(cabinet, self.scan);
        self.send(&HostFrame::Scan(inputs))?;
        let waiting_for = format!("the answer to scan {}", self.scan);
        let payload = self
            .process
            .receive(self.config.answer_timeout, &waiting_for)
            .map_err(target_error)?;
        self.exchange_time += t0.elapsed();
        let out = match TargetFrame::decode(&payload) {
            Ok(TargetFrame::Scan(o)) if o.scan == self.scan => o,
            other => {
                return Err(target_error(
                    self.process
                        .error(format!("expected {waiting_for}, got {other:?}")),
                ))
            }
        };
        if self.first_answer.is_none() {
            self.first_answer = Some(self.started.elapsed());
        }
        bridge::apply(cabinet, &out);
        let n = self.instructions(out.ticks);
        let ins = &mut self.instructions;
        if n > ins.max {
            ins.max = n;
            ins.max_at_scan = ins.scans;
        }
        ins.sum += n;
        ins.scans += 1;
        let messages = srdc_messages(&mut self.decoder, &out.src_tx, out.report.start_us);
        self.scan = self.scan.wrapping_add(1);
        Ok(TargetScan {
            report: out.report,
            status: status_of(&messages),
            src_tx: out.src_tx.to_vec(),
        })
    }

    fn restart(&mut self) -> Result<(), HilError> {
        self.send(&HostFrame::Reset)?;
        self.hello = Self::greeting(&mut self.process, self.config.boot_timeout)?;
        self.decoder = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
        self.restarts += 1;
        Ok(())
    }

    fn finish(&mut self) -> Result<Vec<(String, Value)>, HilError> {
        self.send(&HostFrame::Stop)?;
        let payload = self
            .process
            .receive(self.config.answer_timeout, "the final figures")
            .map_err(target_error)?;
        let fin: Final = match TargetFrame::decode(&payload) {
            Ok(TargetFrame::Final(f)) => f,
            other => {
                return Err(target_error(
                    self.process
                        .error(format!("expected the final figures, got {other:?}")),
                ))
            }
        };
        let qemu_cpu_s = self.process.cpu_s();
        let status = self
            .process
            .wait_exit(self.config.answer_timeout)
            .map_err(target_error)?;
        if !status.success() {
            return Err(target_error(
                self.process
                    .error(format!("the target's final exit status was {status}")),
            ));
        }
        let ins = self.instructions;
        let exchanges_per_s = if self.exchange_time.is_zero() {
            0.0
        } else {
            ins.scans as f64 / self.exchange_time.as_secs_f64()
        };
        Ok(vec![
            ("in_the_loop".into(), "processor (PIL)".into()),
            ("processor".into(), self.config.processor().into()),
            ("binary".into(), file_name(&self.config.elf).into()),
            ("image".into(), self.image_name().into()),
            ("target_scans".into(), fin.scans.into()),
            ("target_restarts".into(), self.restarts.into()),
            ("instructions_per_scan_max".into(), ins.max.into()),
            (
                "instructions_per_scan_max_at_scan".into(),
                ins.max_at_scan.into(),
            ),
            (
                "instructions_per_scan_mean".into(),
                (ins.sum / ins.scans.max(1)).into(),
            ),
            ("startup_s".into(), self.startup.as_secs_f64().into()),
            (
                "first_scan_s".into(),
                self.first_answer.map(|d| d.as_secs_f64()).into(),
            ),
            ("exchanges_per_s".into(), exchanges_per_s.into()),
            ("qemu_cpu_s".into(), qemu_cpu_s.into()),
            (
                "stack_main_frame_bytes".into(),
                fin.stack_main_frame_bytes.into(),
            ),
            ("stack_startup_bytes".into(), fin.stack_startup_bytes.into()),
            ("stack_scan_bytes".into(), fin.stack_scan_bytes.into()),
        ])
    }
}

fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

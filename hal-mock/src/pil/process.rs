//! The emulator process and the two FIFOs it exchanges frames on.
//!
//! [`TargetProcess::spawn`] makes a private directory with the FIFOs `pil.in` (host → target)
//! and `pil.out` (target → host) and opens both read-write, so that neither open waits for the
//! other side and neither the target's opens wait for the host (`pil.out` non-blocking: the
//! host polls it). Holding both ends also means reads never see end of file: the target's end
//! is noticed as the process exiting. Then it starts the emulator with
//! that directory as its working directory (semihosting opens the FIFOs by relative path) and
//! its console in `console.log` there. The process is always reaped: by
//! [`TargetProcess::wait_exit`] or, on every other path (errors, a panic unwinding, Ctrl-C
//! turned into an error by the caller's flag), by `Drop`, which kills it by its PID and waits.
//! Where util-linux's `setpriv` exists the emulator also gets `--pdeathsig KILL`, so it dies
//! with the host process even when that is killed outright.
//!
//! Every wait is bounded: [`TargetProcess::receive`] polls in short slices and gives up at its
//! deadline, on the caller's interrupt flag, or when the process has exited, each with an error
//! that quotes the process's last console lines.

use std::fs::File;
use std::io::{ErrorKind, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use board_pil::frame::{payload_len, MAX_FRAME};
use rustix::event::{poll, PollFd, PollFlags, Timespec};
use rustix::fs::{Mode, OFlags};

/// Console lines quoted in an error.
const TAIL_LINES: usize = 12;
/// Longest single wait inside [`TargetProcess::receive`], so flags and exits are seen soon.
const POLL_SLICE: Duration = Duration::from_millis(50);

/// Why the exchange with the target failed, with what it printed last.
#[derive(Debug)]
pub struct PilError {
    /// What went wrong.
    pub what: String,
    /// The last lines of the target's console (the emulator's output), if any.
    pub last_output: String,
}

impl std::fmt::Display for PilError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.what)?;
        if self.last_output.is_empty() {
            f.write_str(" (the target printed nothing)")
        } else {
            write!(f, "\nlast output of the target:\n{}", self.last_output)
        }
    }
}

impl std::error::Error for PilError {}

/// A running target and its link.
pub struct TargetProcess {
    child: Child,
    pid: u32,
    dir: tempfile::TempDir,
    to_target: Option<File>,
    from_target: File,
    rx: Vec<u8>,
    interrupt: Option<Arc<AtomicBool>>,
    exited: Option<ExitStatus>,
}

impl TargetProcess {
    /// Starts `program args…` with the FIFOs in its working directory. `interrupt`, when set
    /// by the caller (e.g. from a Ctrl-C handler), ends any wait with an error.
    pub fn spawn(
        program: &Path,
        args: &[String],
        interrupt: Option<Arc<AtomicBool>>,
    ) -> Result<Self, PilError> {
        let fail = |what: String| PilError {
            what,
            last_output: String::new(),
        };
        let dir = tempfile::Builder::new()
            .prefix("srp-pil-")
            .tempdir()
            .map_err(|e| fail(format!("cannot make a directory for the FIFOs: {e}")))?;
        let fifo = |name: &str| -> Result<PathBuf, PilError> {
            let path = dir.path().join(name);
            rustix::fs::mkfifoat(rustix::fs::CWD, &path, Mode::RUSR | Mode::WUSR)
                .map_err(|e| fail(format!("mkfifo {}: {e}", path.display())))?;
            Ok(path)
        };
        let open = |path: &Path, flags: OFlags| -> Result<File, PilError> {
            rustix::fs::open(path, flags | OFlags::CLOEXEC, Mode::empty())
                .map(File::from)
                .map_err(|e| fail(format!("open {}: {e}", path.display())))
        };
        let to_target = open(&fifo("pil.in")?, OFlags::RDWR)?;
        let from_target = open(&fifo("pil.out")?, OFlags::RDWR | OFlags::NONBLOCK)?;
        let log = File::create(dir.path().join("console.log"))
            .map_err(|e| fail(format!("console log: {e}")))?;
        let log_err = log
            .try_clone()
            .map_err(|e| fail(format!("console log: {e}")))?;
        // `setpriv` execs the program in place: the PID stays the emulator's.
        let mut cmd = match which("setpriv") {
            Some(setpriv) => {
                let mut c = Command::new(setpriv);
                c.args(["--pdeathsig", "KILL", "--"]).arg(program);
                c
            }
            None => Command::new(program),
        };
        let child = cmd
            .args(args)
            .current_dir(dir.path())
            .stdin(Stdio::null())
            .stdout(Stdio::from(log))
            .stderr(Stdio::from(log_err))
            .spawn()
            .map_err(|e| fail(format!("cannot start {}: {e}", program.display())))?;
        let pid = child.id();
        Ok(Self {
            child,
            pid,
            dir,
            to_target: Some(to_target),
            from_target,
            rx: Vec::with_capacity(2 * MAX_FRAME),
            interrupt,
            exited: None,
        })
    }

    /// The process ID.
    pub fn pid(&self) -> u32 {
        self.pid
    }

    /// The last lines the target printed (its console and the emulator's messages), after the
    /// emulator's own messages from further up (e.g. QEMU's "fatal: Lockup" above a register
    /// dump).
    pub fn last_output(&self) -> String {
        let text = std::fs::read_to_string(self.dir.path().join("console.log")).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        let from = lines.len().saturating_sub(TAIL_LINES);
        let emulator = lines
            .get(..from)
            .unwrap_or_default()
            .iter()
            .filter(|l| l.starts_with("qemu"));
        let mut out: Vec<&str> = emulator.copied().collect();
        if !out.is_empty() {
            out.push("…");
        }
        out.extend(lines.get(from..).unwrap_or_default());
        out.join("\n")
    }

    /// An error with the target's last output.
    pub fn error(&self, what: impl Into<String>) -> PilError {
        PilError {
            what: what.into(),
            last_output: self.last_output(),
        }
    }

    /// Sends one encoded frame.
    pub fn send(&mut self, frame: &[u8]) -> Result<(), PilError> {
        let result = match self.to_target.as_mut() {
            Some(f) => f.write_all(frame),
            None => return Err(self.error("the link to the target is closed")),
        };
        result.map_err(|e| self.error(format!("writing to the target: {e}")))
    }

    /// Closes the host → target FIFO: the target reads end of file and exits.
    pub fn close_input(&mut self) {
        self.to_target = None;
    }

    fn exited_now(&mut self) -> Option<ExitStatus> {
        if self.exited.is_none() {
            self.exited = self.child.try_wait().ok().flatten();
        }
        self.exited
    }

    fn interrupted(&self) -> bool {
        self.interrupt
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    }

    /// The next frame's payload from the target, waiting at most `timeout`; `waiting_for`
    /// names what was expected, for the error.
    pub fn receive(&mut self, timeout: Duration, waiting_for: &str) -> Result<Vec<u8>, PilError> {
        let deadline = Instant::now() + timeout;
        let mut buf = [0u8; MAX_FRAME];
        loop {
            if let Some(payload) = self.take_frame()? {
                return Ok(payload);
            }
            match self.from_target.read(&mut buf) {
                // The host holds a write end too, so no end of file: nothing there yet.
                Ok(0) => {}
                Ok(n) => {
                    self.rx.extend_from_slice(buf.get(..n).unwrap_or_default());
                    continue;
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => {}
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => return Err(self.error(format!("reading from the target: {e}"))),
            }
            if self.interrupted() {
                return Err(self.error(format!("interrupted while waiting for {waiting_for}")));
            }
            if let Some(status) = self.exited_now() {
                return Err(self.error(format!(
                    "the target exited ({}) while waiting for {waiting_for}",
                    describe(Some(status))
                )));
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(self.error(format!(
                    "the target stopped answering: waited {:.1} s for {waiting_for} (it was \
                     still running, PID {}; it is killed)",
                    timeout.as_secs_f64(),
                    self.pid
                )));
            }
            let slice = (deadline - now).min(POLL_SLICE);
            let ts = Timespec {
                tv_sec: 0,
                tv_nsec: i64::from(slice.subsec_nanos()),
            };
            let mut fds = [PollFd::new(&self.from_target, PollFlags::IN)];
            match poll(&mut fds, Some(&ts)) {
                Ok(_) | Err(rustix::io::Errno::INTR) => {}
                Err(e) => return Err(self.error(format!("poll: {e}"))),
            }
        }
    }

    /// A complete frame at the front of the receive buffer, if there is one.
    fn take_frame(&mut self) -> Result<Option<Vec<u8>>, PilError> {
        let Some(&[lo, hi]) = self.rx.get(..2) else {
            return Ok(None);
        };
        let len = payload_len([lo, hi]).map_err(|_| {
            self.error(format!(
                "a frame of bad length {} from the target",
                u16::from_le_bytes([lo, hi])
            ))
        })?;
        if self.rx.len() < 2 + len {
            return Ok(None);
        }
        let payload = self.rx.get(2..2 + len).unwrap_or_default().to_vec();
        self.rx.drain(..2 + len);
        Ok(Some(payload))
    }

    /// Waits for the process to exit by itself, at most `timeout`.
    pub fn wait_exit(&mut self, timeout: Duration) -> Result<ExitStatus, PilError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(s) = self.exited_now() {
                return Ok(s);
            }
            if Instant::now() >= deadline {
                return Err(self.error(format!(
                    "the target did not exit within {:.1} s",
                    timeout.as_secs_f64()
                )));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// CPU time the process has used so far, user + system \[s\] (Linux; `None` elsewhere).
    pub fn cpu_s(&self) -> Option<f64> {
        let stat = std::fs::read_to_string(format!("/proc/{}/stat", self.pid)).ok()?;
        // Fields after the command name (which is in parentheses and may hold spaces).
        let rest = stat.rsplit_once(')')?.1;
        let f: Vec<&str> = rest.split_whitespace().collect();
        let ticks: u64 = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
        // USER_HZ is 100 on every Linux architecture this runs on.
        Some(ticks as f64 / 100.0)
    }
}

impl Drop for TargetProcess {
    fn drop(&mut self) {
        self.to_target = None;
        if self.exited_now().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn describe(status: Option<ExitStatus>) -> String {
    match status {
        Some(s) => match s.code() {
            Some(c) => format!("exit status {c}"),
            None => format!("{s}"),
        },
        None => "still running".into(),
    }
}

/// The path of `program` on `PATH`, if it is there.
pub fn which(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn alive(pid: u32) -> bool {
        // A reaped child has no /proc entry (a zombie would still show, in state Z).
        std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
            !s.rsplit_once(')')
                .is_some_and(|(_, r)| r.trim_start().starts_with('Z'))
        })
    }

    fn sh(script: &str) -> TargetProcess {
        TargetProcess::spawn(Path::new("sh"), &["-c".into(), script.into()], None).unwrap()
    }

    #[test]
    fn a_target_that_never_answers_is_a_timeout_error_with_its_output_and_is_reaped() {
        let mut p = sh("echo booting; echo stuck >&2; exec sleep 30");
        let pid = p.pid();
        let t0 = Instant::now();
        let e = p
            .receive(Duration::from_millis(300), "the greeting")
            .unwrap_err();
        assert!(t0.elapsed() < Duration::from_secs(5));
        let text = e.to_string();
        assert!(text.contains("stopped answering"), "{text}");
        assert!(text.contains("booting") && text.contains("stuck"), "{text}");
        assert!(alive(pid));
        drop(p);
        assert!(!alive(pid), "killed and reaped on drop");
    }

    #[test]
    fn a_target_that_exits_is_an_error_with_its_status_and_output() {
        let mut p = sh("echo 'qemu: could not load kernel' >&2; exit 3");
        let e = p
            .receive(Duration::from_secs(10), "the greeting")
            .unwrap_err();
        let text = e.to_string();
        assert!(text.contains("exit status 3"), "{text}");
        assert!(text.contains("could not load kernel"), "{text}");
    }

    #[test]
    fn frames_are_read_whole_and_the_interrupt_flag_ends_a_wait() {
        // Writes one frame (length 3: payload 0x81 0x01 0x02) split in two writes, then waits.
        let flag = Arc::new(AtomicBool::new(false));
        let mut p = TargetProcess::spawn(
            Path::new("sh"),
            &[
                "-c".into(),
                r"printf '\003\000\201' > pil.out; sleep 0.1; printf '\001\002' > pil.out; exec sleep 30".into(),
            ],
            Some(flag.clone()),
        )
        .unwrap();
        let got = p.receive(Duration::from_secs(10), "a frame").unwrap();
        assert_eq!(got, vec![0x81, 1, 2]);
        flag.store(true, Ordering::Relaxed);
        let e = p.receive(Duration::from_secs(10), "a frame").unwrap_err();
        assert!(e.to_string().contains("interrupted"), "{e}");
    }
}

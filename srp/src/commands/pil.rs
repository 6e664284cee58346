//! `srp pil`: the track pass with the shipped `srdc` image in the loop under QEMU.
//!
//! It builds nothing: it is told the ELF (default: the release `srdc` for the PIL board in
//! this workspace's target folder, which `cargo fw` builds), starts QEMU through
//! `hal_mock::pil::PilTarget`, and runs `srp track`'s pass, checks and reports with the scans on
//! the target. The JSON summary adds the target's figures (`binary`, instructions per scan,
//! start-up time, stack high-water marks, exchanges per second). Ctrl-C ends the run cleanly:
//! QEMU is killed and reaped.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use hal_mock::pil::{PilConfig, PilTarget};

use crate::bounds::Real;
use crate::commands::hil::{self, TrackArgs};
use crate::CliError;

/// Options of `srp pil`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// The options of `srp track` (duration, parameter files, impairments, seed, output).
    #[command(flatten)]
    pub track: TrackArgs,
    /// The `srdc` ELF built for the PIL board [default: target/thumbv7em-none-eabihf/release/srdc
    /// of this workspace, or of $CARGO_TARGET_DIR].
    #[arg(long, value_name = "FILE")]
    pub elf: Option<PathBuf>,
    /// The emulator.
    #[arg(long, value_name = "PROGRAM", default_value = "qemu-system-arm")]
    pub qemu: PathBuf,
    /// Longest wait for the target's answer to one scan in s; past it the run fails with the
    /// target's last output.
    #[arg(long, value_name = "S", default_value_t = 10.0, allow_hyphen_values = true,
          value_parser = Real::new(0.01, 3600.0).unit("s"))]
    pub answer_timeout_s: f64,
}

/// The release `srdc` of this workspace's target folder.
fn default_elf() -> PathBuf {
    let target_dir = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"));
    target_dir.join("thumbv7em-none-eabihf/release/srdc")
}

/// Run `srp pil`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let elf = args.elf.clone().unwrap_or_else(default_elf);
    if !elf.is_file() {
        return Err(CliError::usage(format!(
            "--elf: no target image at {}; build it with `cargo fw` \
             (cargo build -p srdc --target thumbv7em-none-eabihf --release)",
            elf.display()
        )));
    }
    let t = args.answer_timeout_s;
    let interrupt = Arc::new(AtomicBool::new(false));
    let flag = interrupt.clone();
    // Ctrl-C (and SIGTERM) only raise the flag: the run ends at its next wait, and dropping
    // the target kills and reaps QEMU.
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .map_err(|e| CliError::failure(format!("cannot install the Ctrl-C handler: {e}")))?;
    let config = PilConfig {
        qemu: args.qemu.clone(),
        answer_timeout: Duration::from_secs_f64(t),
        interrupt: Some(interrupt),
        ..PilConfig::new(elf)
    };
    let target = PilTarget::start(config).map_err(|e| CliError::failure(e.to_string()))?;
    hil::run_track_on(args.track, "pil", Some(Box::new(target)))
}

//! The processor-in-the-loop board: QEMU's `mps2-an386` (Cortex-M4F) with the drive cabinet's
//! devices carried over a per-scan frame exchanged with the host.
//!
//! `srdc` built for this board runs its real scan loop under QEMU: every 20 ms SysTick tick it
//! receives the words the cabinet's devices present ([`frame::Inputs`]: the ADC's answer,
//! every input pin, the bytes that arrived on the SRC and elevation links), runs
//! `Cabinet::scan` over [`devices`] that serve and record them, and answers what the scan
//! wrote ([`frame::Outputs`]). The host (`srp pil`, `hal_mock::pil`) runs the plant, the SRC
//! and the antenna servo controller exactly as the hardware-in-the-loop does.
//!
//! - [`frame`]: the wire format, shared with the host (builds everywhere);
//! - [`devices`]: the firmware's HAL traits over the frame (builds everywhere, tested on the
//!   host);
//! - `target` (Cortex-M only): the semihosting FIFO link, SysTick tick counts per scan, the
//!   stack meter. The only `unsafe` of the board is in its `semihosting` and `stack` modules,
//!   each block with its `// SAFETY:` reason.
#![cfg_attr(not(test), no_std)]
#![deny(unsafe_code)]

pub mod devices;
pub mod frame;

#[cfg(target_os = "none")]
#[allow(unsafe_code)]
mod semihosting;
#[cfg(target_os = "none")]
#[allow(unsafe_code)]
mod stack;
#[cfg(target_os = "none")]
mod target;

#[cfg(target_os = "none")]
pub use target::{halt, take, Board, Hooks, CORE_CLOCK_HZ};

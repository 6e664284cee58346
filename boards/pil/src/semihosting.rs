//! The few semihosting calls the board needs that `cortex-m-semihosting` does not wrap:
//! opening a host file and reading from it (its `hio` module only opens the console and only
//! writes). Each is one `bkpt 0xAB` trap that QEMU serves on the host (`-semihosting-config
//! enable=on,target=native`); paths are relative to QEMU's working directory.

use cortex_m_semihosting::{nr, syscall};

/// An open host file.
pub struct HostFile(usize);

/// Why a call failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HostError;

impl HostFile {
    /// Opens `path` (NUL-terminated) with a `nr::open` mode.
    pub fn open(path: &core::ffi::CStr, mode: usize) -> Result<Self, HostError> {
        let bytes = path.to_bytes();
        // SAFETY: SYS_OPEN reads `len` bytes of the name at the pointer (a NUL follows them, as
        // the call also accepts), both valid for the duration of the call; it writes nothing.
        let fd = unsafe { syscall!(OPEN, bytes.as_ptr(), mode, bytes.len()) };
        if fd as isize == -1 {
            Err(HostError)
        } else {
            Ok(Self(fd))
        }
    }

    /// Reads what is there, at most `buf.len()` bytes (blocking until at least one arrives);
    /// `Ok(0)` at the end of the file.
    pub fn read(&self, buf: &mut [u8]) -> Result<usize, HostError> {
        // SAFETY: SYS_READ writes at most `buf.len()` bytes into `buf`, which is valid and
        // exclusively borrowed for the duration of the call.
        let not_read = unsafe { syscall!(READ, self.0, buf.as_mut_ptr(), buf.len()) };
        buf.len().checked_sub(not_read).ok_or(HostError)
    }

    /// Writes all of `buf`.
    pub fn write_all(&self, mut buf: &[u8]) -> Result<(), HostError> {
        while !buf.is_empty() {
            // SAFETY: SYS_WRITE reads at most `buf.len()` bytes of `buf`, valid for the call.
            let not_written = unsafe { syscall!(WRITE, self.0, buf.as_ptr(), buf.len()) };
            let written = buf.len().checked_sub(not_written).ok_or(HostError)?;
            if written == 0 {
                return Err(HostError);
            }
            buf = buf.get(written..).ok_or(HostError)?;
        }
        Ok(())
    }
}

/// `nr::open` mode for reading a binary file.
pub const READ_BINARY: usize = nr::open::R_BINARY;
/// `nr::open` mode for writing a binary file.
pub const WRITE_BINARY: usize = nr::open::W_TRUNC_BINARY;

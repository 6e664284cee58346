//! Standard output and error that never panic: a closed pipe (`srp step --csv | head -1`)
//! ends the output quietly, any other write error is remembered so `main` can exit with 3.

use std::io::{self, Write};
use std::sync::atomic::{AtomicU8, Ordering};

const OPEN: u8 = 0;
const CLOSED: u8 = 1;
const FAILED: u8 = 2;

static STDOUT: AtomicU8 = AtomicU8::new(OPEN);

/// Write `text` to standard output (nothing once the reader has gone).
pub fn out(text: &str) {
    if STDOUT.load(Ordering::Relaxed) != OPEN {
        return;
    }
    let mut lock = io::stdout().lock();
    let r = lock.write_all(text.as_bytes()).and_then(|()| lock.flush());
    if let Err(e) = r {
        let state = if e.kind() == io::ErrorKind::BrokenPipe {
            CLOSED
        } else {
            FAILED
        };
        STDOUT.store(state, Ordering::Relaxed);
    }
}

/// Write `text` to standard error (errors ignored: there is nowhere left to report them).
pub fn err(text: &str) {
    let _ = io::stderr().lock().write_all(text.as_bytes());
}

/// Standard output failed for a reason other than a closed pipe.
pub fn stdout_failed() -> bool {
    STDOUT.load(Ordering::Relaxed) == FAILED
}

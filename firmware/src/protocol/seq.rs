//! Sequence numbers: replay rejection on receive, a counter on transmit.
//!
//! Every frame carries a `u16` sequence number that its sender increments by one per frame on
//! that link (wrapping 65535 → 0). The receiver accepts a frame only if its number is *newer*
//! than the last accepted one in serial-number arithmetic (RFC 1982): `d = seq − last`
//! (wrapping), accepted iff `1 ≤ d ≤ 32767`. So up to 32766 lost frames in a row are tolerated
//! (11 minutes at 50 Hz) while a duplicate or any of the last 32768 numbers is refused with
//! [`ErrorCode::StaleSequence`].
//!
//! A sender that restarts begins again at an arbitrary number, which would look old. The guard
//! therefore forgets its last number once no frame was accepted for `resync_after_us`
//! ([`DEFAULT_RESYNC_AFTER_US`] = 1 s, 50 periods of the SRC link): a restarted sender is refused
//! for at most that long, while a frame replayed within it is still caught. (Ages are
//! differences of the wrapping µs clock; after a silence of a multiple of 71.6 min the guard may
//! take the old number as recent and refuse a restarted sender for up to one more second.)

use super::ErrorCode;

/// Default silence after which any sequence number is accepted again \[µs].
pub const DEFAULT_RESYNC_AFTER_US: u32 = 1_000_000;

/// Largest forward step that is accepted (half the sequence space minus one).
pub const SEQUENCE_WINDOW: u16 = 32767;

/// Per-link replay guard (see the module docs for the rule).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SequenceGuard {
    last: Option<(u16, u32)>,
    resync_after_us: u32,
}

impl SequenceGuard {
    /// A guard that has accepted nothing yet; it forgets after `resync_after_us` of silence.
    pub const fn new(resync_after_us: u32) -> Self {
        Self {
            last: None,
            resync_after_us,
        }
    }

    /// Would `seq`, received at `now_us`, be accepted? Changes nothing.
    pub fn check(&self, seq: u16, now_us: u32) -> Result<(), ErrorCode> {
        match self.last {
            None => Ok(()),
            Some((_, at_us)) if now_us.wrapping_sub(at_us) >= self.resync_after_us => Ok(()),
            Some((last, _)) => {
                let step = seq.wrapping_sub(last);
                if (1..=SEQUENCE_WINDOW).contains(&step) {
                    Ok(())
                } else {
                    Err(ErrorCode::StaleSequence)
                }
            }
        }
    }

    /// Records `seq` as accepted at `now_us` (call only after [`Self::check`] succeeded).
    pub fn accept(&mut self, seq: u16, now_us: u32) {
        self.last = Some((seq, now_us));
    }

    /// [`Self::check`], then [`Self::accept`] on success.
    pub fn check_and_accept(&mut self, seq: u16, now_us: u32) -> Result<(), ErrorCode> {
        self.check(seq, now_us)?;
        self.accept(seq, now_us);
        Ok(())
    }

    /// The last accepted sequence number, if any.
    pub fn last(&self) -> Option<u16> {
        self.last.map(|(seq, _)| seq)
    }

    /// Forgets the last accepted number (the next frame is accepted whatever its number).
    pub fn reset(&mut self) {
        self.last = None;
    }
}

/// Transmit-side counter: one number per frame sent, wrapping.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TxSequence {
    next: u16,
}

impl TxSequence {
    /// A counter whose first number is `first`.
    pub const fn starting_at(first: u16) -> Self {
        Self { next: first }
    }

    /// The number for the next frame; advances the counter.
    pub fn next_seq(&mut self) -> u16 {
        let seq = self.next;
        self.next = self.next.wrapping_add(1);
        seq
    }
}

//! The simulated antenna servo controller (ASC): the antenna's elevation at 20 Hz over RS232.
//!
//! It reports the elevation the antenna really has (the HIL runner gives it the same profile
//! that bends the structure), encoded as the firmware's elevation frame with its own sequence
//! numbers. Clamped to the protocol's 0..90 deg, as the encoder range is.

use firmware::protocol::{AscMessage, Message, TxSequence, ELEVATION_MAX_UDEG, MAX_FRAME};

use crate::serial::SharedLink;

/// Period of the elevation frames \[µs\] (20 Hz).
pub const ASC_PERIOD_US: u64 = 50_000;

/// The simulated antenna servo controller.
pub struct AscSim {
    link: SharedLink,
    seq: TxSequence,
    next_tick_us: u64,
    frames_sent: u64,
}

impl AscSim {
    /// An ASC on `link`, first frame at time 0.
    pub fn new(link: SharedLink) -> Self {
        Self {
            link,
            seq: TxSequence::starting_at(1),
            next_tick_us: 0,
            frames_sent: 0,
        }
    }

    /// Frames sent so far.
    pub fn frames_sent(&self) -> u64 {
        self.frames_sent
    }

    /// The elevation frame for `elevation_deg` (µdeg on the wire, clamped to 0..90 deg).
    pub fn message(elevation_deg: f64) -> AscMessage {
        let udeg = (elevation_deg * 1.0e6)
            .round()
            .clamp(0.0, f64::from(ELEVATION_MAX_UDEG));
        AscMessage::Elevation {
            // In 0..=90e6 by the clamp, so the cast is exact.
            elevation_udeg: udeg as i32,
        }
    }

    /// Send the elevation if a 20 Hz tick is due at `now_us`.
    pub fn poll(&mut self, now_us: u64, elevation_deg: f64) {
        if now_us < self.next_tick_us {
            return;
        }
        self.next_tick_us += ASC_PERIOD_US;
        if self.next_tick_us <= now_us {
            self.next_tick_us = now_us + ASC_PERIOD_US;
        }
        let mut buf = [0u8; MAX_FRAME];
        if let Ok(len) = Self::message(elevation_deg).encode(self.seq.next_seq(), &mut buf) {
            self.link.borrow_mut().send_to_board(now_us, &buf[..len]);
            self.frames_sent += 1;
        }
    }
}

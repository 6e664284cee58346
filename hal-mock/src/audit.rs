//! Frame audit of a serial link: what the impairments did to each frame, and what a monitor
//! on the receiving end of the line made of the bytes that arrived.
//!
//! The link knows the truth (a frame was dropped, or had a bit flipped on the way); the
//! monitor knows only the bytes, which it splits at the `0x00` delimiters and checks as the
//! receivers do (COBS, then the CRC-16 of [`firmware::protocol::FRAME_CRC`]). A frame is
//! *accounted for* when the counts agree: every frame sent was dropped, corrupted or accepted,
//! and the monitor accepted exactly the clean frames that arrived: no corrupted frame passed
//! its CRC and no clean frame was lost to a neighbour's corruption.
//!
//! Only `srp soak` turns the audit on ([`crate::serial::Link::enable_audit`]): it costs a COBS
//! decode and a CRC per frame, which the other commands do not need.

use firmware::protocol::FRAME_CRC;
use serde::Serialize;

/// Type, sequence and CRC: the smallest payload a receiver accepts \[bytes\].
const MIN_PAYLOAD: usize = 5;

/// The counts of one direction of one link.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct FrameCounts {
    /// Frames the sender put on the line.
    pub sent: u64,
    /// Frames dropped (random loss, or the link down).
    pub lost: u64,
    /// Frames delivered with at least one bit flipped (their own delimiters included).
    pub corrupted: u64,
    /// Frames the monitor accepted (COBS and CRC good).
    pub accepted: u64,
    /// Pieces between delimiters the monitor refused (a corrupted frame is one, or more when
    /// a flipped bit made a `0x00` inside it).
    pub refused: u64,
}

impl FrameCounts {
    /// Frames that did not get through, as the monitor's count says: sent − accepted.
    pub fn missing(&self) -> u64 {
        self.sent.saturating_sub(self.accepted)
    }

    /// Frames the impairments destroyed, as the link says: lost + corrupted.
    pub fn destroyed(&self) -> u64 {
        self.lost + self.corrupted
    }

    /// Every frame accounted for: the monitor's missing frames are exactly those the link
    /// destroyed, and every corrupted frame that arrived was refused at least once.
    pub fn accounted(&self) -> bool {
        self.accepted + self.destroyed() == self.sent && self.refused >= self.corrupted
    }

    /// The sum of two counts.
    pub fn plus(&self, o: &FrameCounts) -> FrameCounts {
        FrameCounts {
            sent: self.sent + o.sent,
            lost: self.lost + o.lost,
            corrupted: self.corrupted + o.corrupted,
            accepted: self.accepted + o.accepted,
            refused: self.refused + o.refused,
        }
    }
}

/// One direction's audit: the link's truth and the monitor at the receiving end.
#[derive(Clone, Debug, Default)]
pub struct DirectionAudit {
    counts: FrameCounts,
    /// The piece since the last delimiter.
    piece: Vec<u8>,
    /// Where a piece is un-stuffed (kept: no allocation per frame).
    scratch: Vec<u8>,
}

impl DirectionAudit {
    /// The counts so far.
    pub fn counts(&self) -> FrameCounts {
        self.counts
    }

    /// The sender put `frames` frames on the line, `corrupted` of them damaged on the way.
    pub(crate) fn sent(&mut self, frames: u64, corrupted: u64) {
        self.counts.sent += frames;
        self.counts.corrupted += corrupted;
    }

    /// The sender's `frames` frames were dropped.
    pub(crate) fn lost(&mut self, frames: u64) {
        self.counts.sent += frames;
        self.counts.lost += frames;
    }

    /// Bytes reached the receiving end.
    pub(crate) fn arrived(&mut self, bytes: &[u8]) {
        for &b in bytes {
            if b == 0 {
                self.end_piece();
            } else {
                self.piece.push(b);
            }
        }
    }

    fn end_piece(&mut self) {
        if self.piece.is_empty() {
            return;
        }
        self.scratch.clear();
        self.scratch.extend_from_slice(&self.piece);
        if frame_ok(&mut self.scratch) {
            self.counts.accepted += 1;
        } else {
            self.counts.refused += 1;
        }
        self.piece.clear();
    }
}

/// A piece between delimiters is a good frame: it un-stuffs (in place) and its CRC matches.
fn frame_ok(buf: &mut [u8]) -> bool {
    let Ok(n) = cobs::decode_in_place(buf) else {
        return false;
    };
    let Some(payload) = buf.get(..n) else {
        return false;
    };
    if payload.len() < MIN_PAYLOAD {
        return false;
    }
    let (body, crc) = payload.split_at(payload.len() - 2);
    let crc = u16::from_le_bytes([crc[0], crc[1]]);
    FRAME_CRC.checksum(body) == crc
}

/// The frames of `bytes` (`0x00, stuffed, 0x00` each, back to back): the spans of each, its
/// own delimiters included.
pub(crate) fn frame_spans(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut start = None;
    for (i, &b) in bytes.iter().enumerate() {
        match (b, start) {
            (0, Some(s)) => {
                spans.push((s - 1, (i + 1).min(bytes.len())));
                start = None;
            }
            (0, None) => {}
            (_, None) => start = Some(i.max(1)),
            (_, Some(_)) => {}
        }
    }
    if let Some(s) = start {
        spans.push((s - 1, bytes.len()));
    }
    spans
}

#[cfg(test)]
mod tests {
    use super::*;
    use firmware::protocol::{AscMessage, Message, MAX_FRAME};

    fn frame(seq: u16) -> Vec<u8> {
        let mut buf = [0u8; MAX_FRAME];
        let n = AscMessage::Elevation {
            elevation_udeg: 45_000_000,
        }
        .encode(seq, &mut buf)
        .unwrap_or(0);
        buf.get(..n).unwrap_or(&[]).to_vec()
    }

    #[test]
    fn clean_frames_are_accepted_and_a_flipped_bit_is_refused() {
        let mut a = DirectionAudit::default();
        let f = frame(7);
        a.sent(1, 0);
        a.arrived(&f);
        let mut bad = frame(8);
        bad[3] ^= 0x10;
        a.sent(1, 1);
        a.arrived(&bad);
        a.lost(2);
        let c = a.counts();
        assert_eq!((c.sent, c.accepted, c.refused, c.lost), (4, 1, 1, 2));
        assert!(c.accounted(), "{c:?}");
    }

    #[test]
    fn a_corrupted_frame_taken_for_clean_is_not_accounted() {
        // The link said the frame arrived clean, but the monitor refused it: a clean frame
        // lost on the line is exactly what the audit must show.
        let mut a = DirectionAudit::default();
        let mut bad = frame(1);
        bad[4] ^= 0x01;
        a.sent(1, 0);
        a.arrived(&bad);
        assert!(!a.counts().accounted());
    }

    #[test]
    fn spans_cover_each_frame_with_its_delimiters() {
        let mut two = frame(1);
        let n1 = two.len();
        two.extend(frame(2));
        let spans = frame_spans(&two);
        assert_eq!(spans, vec![(0, n1), (n1, two.len())]);
    }
}

//! Stage 1 of §2, the codec, one frame on its own: stuffing → length → CRC → type → body length
//! → field ranges → sequence number (§6).

use crate::wire::{self, ty, Point, Unstuffed};

use super::spec::*;
use super::{FrameFate, Model};

/// §6 sequence guard of one link.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SeqGuard {
    last: Option<u16>,
    last_pass_us: u32,
}

impl SeqGuard {
    pub(super) fn newer(&self, seq: u16, now: u32) -> bool {
        match self.last {
            None => true,
            Some(_) if now.wrapping_sub(self.last_pass_us) >= RESYNC_US => true,
            Some(last) => (1..=32767).contains(&seq.wrapping_sub(last)),
        }
    }

    pub(super) fn spend(&mut self, seq: u16, now: u32) {
        self.last = Some(seq);
        self.last_pass_us = now;
    }
}

/// A position command as §3 encodes it: x, y, z [nm], feed (0 = free angle), angle [µdeg].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Command {
    pub(super) x: i32,
    pub(super) y: i32,
    pub(super) z: i32,
    pub(super) feed: u8,
    pub(super) angle: i32,
}

/// A parsed SRC or elevation message (after stage 1).
#[derive(Clone, Debug)]
pub(super) enum Msg {
    Position(Command),
    Mode(u8),
    FaultAck(u32),
    Jog { axis: u8, speed: i16 },
    Begin { count: u16, crc: u32 },
    Chunk { first: u16, points: Vec<Point> },
    Commit,
    SettingsBegin { crc: u32 },
    SettingsChunk { first: u16, words: Vec<i32> },
    SettingsCommit,
    Elevation(i32),
}

/// Stage 1's verdict on one frame.
pub(super) enum Stage1 {
    /// Refused: (seq, type) for the ack, and the codes the spec allows (a bit set).
    Refused { seq: u16, msg_type: u8, codes: u64 },
    /// Passed the codec (its sequence number is now spent).
    Passed { seq: u16, msg_type: u8, msg: Msg },
}

#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Link {
    Src,
    Asc,
}

/// Bytes of a frame that every receiver refuses in stage 1 (a one-byte payload: `BadLength`)
/// without touching any state.
pub const CODEC_REFUSAL: [u8; 2] = [0x02, 0xAA];

impl Model {
    /// The codec (§2 stage 1): stuffing → length → CRC → type → body length → fields → seq.
    pub(super) fn codec(&mut self, x: &[u8], link: Link, now: u32) -> Stage1 {
        let refuse = |seq: u16, msg_type: u8, c: u8| Stage1::Refused {
            seq,
            msg_type,
            codes: 1 << c,
        };
        let mut p = Vec::with_capacity(x.len());
        match wire::unstuff(x, &mut p) {
            Unstuffed::Payload => {}
            Unstuffed::BadFraming => return refuse(0, 0, code::BAD_FRAMING),
            Unstuffed::TooLong => return refuse(0, 0, code::FRAME_TOO_LONG),
            Unstuffed::TooLongAndBroken => {
                return Stage1::Refused {
                    seq: 0,
                    msg_type: 0,
                    codes: 1 << code::BAD_FRAMING | 1 << code::FRAME_TOO_LONG,
                }
            }
        }
        if p.len() < 5 {
            return refuse(0, 0, code::BAD_LENGTH);
        }
        let n = p.len();
        let crc = u16::from_le_bytes([p[n - 2], p[n - 1]]);
        if wire::CRC16.checksum(&p[..n - 2]) != crc {
            return refuse(0, 0, code::BAD_CRC);
        }
        let msg_type = p[0];
        let seq = u16::from_le_bytes([p[1], p[2]]);
        let body = &p[3..n - 2];
        let i32_at =
            |i: usize| i32::from_le_bytes([body[i], body[i + 1], body[i + 2], body[i + 3]]);
        let known = match link {
            Link::Src => matches!(
                msg_type,
                ty::POSITION
                    | ty::MODE
                    | ty::FAULT_ACK
                    | ty::JOG
                    | ty::BEGIN
                    | ty::CHUNK
                    | ty::COMMIT
                    | ty::SETTINGS_BEGIN
                    | ty::SETTINGS_CHUNK
                    | ty::SETTINGS_COMMIT
            ),
            Link::Asc => msg_type == ty::ELEVATION,
        };
        if !known {
            return refuse(seq, msg_type, code::UNKNOWN_TYPE);
        }
        // A chunk's count is range-checked before the length it implies (§2).
        if msg_type == ty::CHUNK && body.len() >= 3 && !(1..=2).contains(&body[2]) {
            return refuse(seq, msg_type, code::FIELD_OUT_OF_RANGE);
        }
        // §10: so is a settings chunk's.
        if msg_type == ty::SETTINGS_CHUNK
            && body.len() >= 3
            && !(1..=SETTINGS_CHUNK_WORDS).contains(&body[2])
        {
            return refuse(seq, msg_type, code::FIELD_OUT_OF_RANGE);
        }
        let want = match msg_type {
            ty::POSITION => 17,
            ty::MODE => 1,
            ty::FAULT_ACK => 4,
            ty::JOG => 3,
            ty::BEGIN => 6,
            ty::CHUNK if body.len() >= 3 => 3 + 12 * usize::from(body[2]),
            ty::CHUNK => 3,
            ty::COMMIT => 0,
            ty::SETTINGS_BEGIN => 6,
            ty::SETTINGS_CHUNK if body.len() >= 3 => 3 + 4 * usize::from(body[2]),
            ty::SETTINGS_CHUNK => 3,
            ty::SETTINGS_COMMIT => 0,
            _ => 4,
        };
        let chunk = matches!(msg_type, ty::CHUNK | ty::SETTINGS_CHUNK);
        if body.len() != want || (chunk && body.len() < 3) {
            return refuse(seq, msg_type, code::BAD_LENGTH);
        }
        let range = |ok: bool| -> Result<(), Stage1> {
            if ok {
                Ok(())
            } else {
                Err(refuse(
                    seq,
                    msg_type,
                    if link == Link::Asc {
                        code::ELEVATION_OUT_OF_RANGE
                    } else {
                        code::FIELD_OUT_OF_RANGE
                    },
                ))
            }
        };
        let parsed = match msg_type {
            ty::POSITION => {
                let (feed, angle) = (body[12], i32_at(13));
                range(match feed {
                    0 => (0..360_000_000).contains(&angle),
                    1..=3 => angle == 0,
                    _ => false,
                })
                .map(|()| {
                    Msg::Position(Command {
                        x: i32_at(0),
                        y: i32_at(4),
                        z: i32_at(8),
                        feed,
                        angle,
                    })
                })
            }
            ty::MODE => range(body[0] <= 3).map(|()| Msg::Mode(body[0])),
            ty::FAULT_ACK => Ok(Msg::FaultAck(i32_at(0) as u32)),
            ty::JOG => {
                let speed = i16::from_le_bytes([body[1], body[2]]);
                range(body[0] <= 6 && (-1000..=1000).contains(&speed)).map(|()| Msg::Jog {
                    axis: body[0],
                    speed,
                })
            }
            ty::BEGIN => {
                let count = u16::from_le_bytes([body[0], body[1]]);
                range((1..=91).contains(&count)).map(|()| Msg::Begin {
                    count,
                    crc: i32_at(2) as u32,
                })
            }
            ty::CHUNK => Ok(Msg::Chunk {
                first: u16::from_le_bytes([body[0], body[1]]),
                points: body[3..].chunks(12).map(Point::parse).collect(),
            }),
            ty::COMMIT => Ok(Msg::Commit),
            ty::SETTINGS_BEGIN => {
                let layout = u16::from_le_bytes([body[0], body[1]]);
                range(layout == SETTINGS_LAYOUT).map(|()| Msg::SettingsBegin {
                    crc: i32_at(2) as u32,
                })
            }
            ty::SETTINGS_CHUNK => Ok(Msg::SettingsChunk {
                first: u16::from_le_bytes([body[0], body[1]]),
                words: body[3..]
                    .chunks(4)
                    .map(|w| i32::from_le_bytes([w[0], w[1], w[2], w[3]]))
                    .collect(),
            }),
            ty::SETTINGS_COMMIT => Ok(Msg::SettingsCommit),
            _ => {
                let e = i32_at(0);
                range((0..=90_000_000).contains(&e)).map(|()| Msg::Elevation(e))
            }
        };
        let msg = match parsed {
            Ok(m) => m,
            Err(r) => return r,
        };
        let guard = match link {
            Link::Src => &mut self.src_guard,
            Link::Asc => &mut self.asc_guard,
        };
        if !guard.newer(seq, now) {
            return refuse(seq, msg_type, code::STALE_SEQUENCE);
        }
        guard.spend(seq, now);
        Stage1::Passed { seq, msg_type, msg }
    }
}

/// The lowest code of a set of allowed codes (bit `c` = code `c`).
pub(super) fn lowest(codes: u64) -> u8 {
    codes.trailing_zeros() as u8
}

impl Model {
    /// The elevation link's frames of this scan (stage 1 only, §4): good samples update the
    /// estimate's inputs, refused ones are counted in `asc_rx_errors`.
    pub(super) fn elevation_frames(&mut self, img: &firmware::image::InputImage) -> Vec<FrameFate> {
        let now = img.now_us;
        let mut asc_fates = Vec::new();
        for x in self.asc_split.push(&img.asc_rx) {
            self.stats.asc_frames += 1;
            let fate = match self.codec(&x, Link::Asc, now) {
                Stage1::Refused { codes, .. } => {
                    let c = lowest(codes);
                    *self.stats.asc_codes.entry(c).or_default() += 1;
                    if codes.count_ones() > 1 {
                        self.stats
                            .choice("elevation frame too long and broken (2 or 3)");
                    }
                    self.asc_rx_errors = self.asc_rx_errors.wrapping_add(1);
                    Some(CODEC_REFUSAL.to_vec())
                }
                Stage1::Passed { msg, .. } => {
                    *self.stats.asc_codes.entry(0).or_default() += 1;
                    if let Msg::Elevation(e) = msg {
                        // Samples of one scan replace each other (elevation module docs).
                        if self.newest_elevation.is_some_and(|(_, t)| t == now) {
                            self.recent_elevations.pop();
                        }
                        self.newest_elevation = Some((e, now));
                        self.recent_elevations.push(e);
                        if self.recent_elevations.len() > 4 {
                            self.recent_elevations.remove(0);
                        }
                    }
                    None
                }
            };
            asc_fates.push(FrameFate {
                bytes: x,
                substitute: fate,
                acked: false,
            });
        }
        asc_fates
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    pub(super) fn test_sequence_guard_is_rfc_1982_with_resync() {
        let mut g = SeqGuard::default();
        assert!(g.newer(40_000, 0));
        g.spend(100, 0);
        assert!(!g.newer(100, 1));
        assert!(g.newer(101, 1));
        assert!(g.newer(100 + 32_767, 1));
        assert!(!g.newer(100u16.wrapping_add(32_768), 1));
        assert!(!g.newer(99, 999_999));
        assert!(g.newer(99, 1_000_000));
    }
}

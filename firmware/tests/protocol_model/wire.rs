//! The wire format of PROTOCOL.md §1-§2 and the message bodies of §3-§4, written from the spec
//! (not from `firmware::protocol`): what a client puts on a link, and the receiver's stage 1 up
//! to the CRC (un-stuffing, length), which the model applies to whatever bytes arrive.

use crc::{Crc, CRC_16_IBM_3740, CRC_32_ISO_HDLC};

/// §2: CRC-16/IBM-3740 over `type | seq | body`, sent little-endian.
pub const CRC16: Crc<u16> = Crc::<u16>::new(&CRC_16_IBM_3740);
/// §3: the table CRC, CRC-32/ISO-HDLC over the 12-byte point encodings in index order.
pub const CRC32: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);
/// §2: largest payload (type, seq, body, CRC).
pub const MAX_PAYLOAD: usize = 128;

/// §3 message types on the SRC link.
pub mod ty {
    /// Position command.
    pub const POSITION: u8 = 0x01;
    /// Mode request.
    pub const MODE: u8 = 0x02;
    /// Fault acknowledge.
    pub const FAULT_ACK: u8 = 0x03;
    /// Jog.
    pub const JOG: u8 = 0x04;
    /// Table begin.
    pub const BEGIN: u8 = 0x10;
    /// Table chunk.
    pub const CHUNK: u8 = 0x11;
    /// Table commit.
    pub const COMMIT: u8 = 0x12;
    /// §10: settings begin.
    pub const SETTINGS_BEGIN: u8 = 0x30;
    /// §10: settings chunk.
    pub const SETTINGS_CHUNK: u8 = 0x31;
    /// §10: settings commit.
    pub const SETTINGS_COMMIT: u8 = 0x32;
    /// §4: elevation (the ASC link's only type).
    pub const ELEVATION: u8 = 0x20;
}

/// A table point as §3 encodes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Point {
    /// Elevation [µdeg].
    pub el_udeg: i32,
    /// y offset [nm].
    pub y_nm: i32,
    /// z offset [nm].
    pub z_nm: i32,
}

impl Point {
    /// The 12-byte encoding (chunks and the table CRC).
    pub fn bytes(&self) -> [u8; 12] {
        let mut b = [0u8; 12];
        b[0..4].copy_from_slice(&self.el_udeg.to_le_bytes());
        b[4..8].copy_from_slice(&self.y_nm.to_le_bytes());
        b[8..12].copy_from_slice(&self.z_nm.to_le_bytes());
        b
    }

    /// Parses 12 bytes.
    pub fn parse(b: &[u8]) -> Point {
        let w = |i: usize| i32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        Point {
            el_udeg: w(0),
            y_nm: w(4),
            z_nm: w(8),
        }
    }
}

/// §3: the table CRC of `points`.
pub fn table_crc(points: &[Point]) -> u32 {
    let mut d = CRC32.digest();
    for p in points {
        d.update(&p.bytes());
    }
    d.finalize()
}

/// `type | seq LE | body | CRC LE`.
pub fn payload(msg_type: u8, seq: u16, body: &[u8]) -> Vec<u8> {
    let mut p = Vec::with_capacity(body.len() + 5);
    p.push(msg_type);
    p.extend_from_slice(&seq.to_le_bytes());
    p.extend_from_slice(body);
    let crc = CRC16.checksum(&p);
    p.extend_from_slice(&crc.to_le_bytes());
    p
}

/// `0x00 | COBS(payload) | 0x00` (the `cobs` crate's encoder).
pub fn stuff(payload: &[u8]) -> Vec<u8> {
    let mut out = vec![0u8; cobs::max_encoding_length(payload.len()) + 2];
    let n = cobs::encode_including_sentinels(payload, &mut out);
    out.truncate(n);
    out
}

/// A whole frame on the wire.
pub fn frame(msg_type: u8, seq: u16, body: &[u8]) -> Vec<u8> {
    stuff(&payload(msg_type, seq, body))
}

/// Bodies of §3 and §4.
pub mod body {
    use super::Point;

    /// 0x01: x, y, z [nm], feed, angle [µdeg].
    pub fn position(x: i32, y: i32, z: i32, feed: u8, angle: i32) -> Vec<u8> {
        let mut b = Vec::with_capacity(17);
        b.extend_from_slice(&x.to_le_bytes());
        b.extend_from_slice(&y.to_le_bytes());
        b.extend_from_slice(&z.to_le_bytes());
        b.push(feed);
        b.extend_from_slice(&angle.to_le_bytes());
        b
    }

    /// 0x03: interlock mask.
    pub fn fault_ack(mask: u32) -> Vec<u8> {
        mask.to_le_bytes().to_vec()
    }

    /// 0x04: axis, speed [‰].
    pub fn jog(axis: u8, speed_permille: i16) -> Vec<u8> {
        let mut b = vec![axis];
        b.extend_from_slice(&speed_permille.to_le_bytes());
        b
    }

    /// 0x10: point count, table CRC.
    pub fn begin(count: u16, crc: u32) -> Vec<u8> {
        let mut b = count.to_le_bytes().to_vec();
        b.extend_from_slice(&crc.to_le_bytes());
        b
    }

    /// 0x11: first index, count, points (`count` is written as given, so it may lie).
    pub fn chunk(first: u16, count: u8, points: &[Point]) -> Vec<u8> {
        let mut b = first.to_le_bytes().to_vec();
        b.push(count);
        for p in points {
            b.extend_from_slice(&p.bytes());
        }
        b
    }
}

/// Why stage 1 refused a frame before its header could be trusted (§5: acked with seq 0,
/// type 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unstuffed {
    /// A payload of the right size, CRC not yet checked.
    Payload,
    /// §7 code 2: a delimiter inside a block.
    BadFraming,
    /// §7 code 3: more than 128 decoded bytes.
    TooLong,
    /// Decoded more than 128 bytes *and* the stuffing is broken: §2 lists stuffing first,
    /// a streaming decoder sees the length first. Either code is accepted (a spec ambiguity).
    TooLongAndBroken,
}

/// COBS-decodes the bytes `x` found between two delimiters (none of them 0) into `out`.
/// The implicit zero after a block shorter than 254 data bytes is added only when another
/// block follows (the last one's belongs to the delimiter).
pub fn unstuff(x: &[u8], out: &mut Vec<u8>) -> Unstuffed {
    out.clear();
    let mut i = 0;
    let mut too_long = false;
    while i < x.len() {
        let code = x[i] as usize;
        i += 1;
        let n = code - 1;
        if i + n > x.len() {
            out.extend_from_slice(&x[i..]);
            return if too_long || out.len() > MAX_PAYLOAD {
                Unstuffed::TooLongAndBroken
            } else {
                Unstuffed::BadFraming
            };
        }
        out.extend_from_slice(&x[i..i + n]);
        i += n;
        if code != 0xFF && i < x.len() {
            out.push(0);
        }
        if out.len() > MAX_PAYLOAD {
            too_long = true;
        }
    }
    if too_long {
        Unstuffed::TooLong
    } else {
        Unstuffed::Payload
    }
}

/// Splits a link's byte stream into frames at every 0x00: yields the bytes between two
/// delimiters, skipping empty ones (§2). Keeps the unfinished tail for the next scan.
#[derive(Clone, Debug, Default)]
pub struct Splitter {
    pending: Vec<u8>,
}

impl Splitter {
    /// Feeds one scan's bytes; returns every frame completed by them.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Vec<u8>> {
        let mut frames = Vec::new();
        for &b in bytes {
            if b == 0 {
                if !self.pending.is_empty() {
                    frames.push(std::mem::take(&mut self.pending));
                }
            } else {
                self.pending.push(b);
            }
        }
        frames
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// PROTOCOL.md §3 examples, byte for byte: the client side of the harness speaks the spec.
    #[test]
    fn test_examples_of_protocol_md() {
        let hex = |s: &str| -> Vec<u8> {
            s.split_whitespace()
                .map(|b| u8::from_str_radix(b, 16).unwrap())
                .collect()
        };
        assert_eq!(
            frame(
                ty::POSITION,
                1,
                &body::position(1_000_000, -2_500_000, 12_700_000, 2, 0)
            ),
            hex("00 03 01 01 04 40 42 0F 08 60 DA D9 FF 60 C9 C1 02 02 01 01 01 03 C3 73 00")
        );
        let pts = [
            Point {
                el_udeg: 10_000_000,
                y_nm: 1_200_000,
                z_nm: -3_400_000,
            },
            Point {
                el_udeg: 45_000_000,
                y_nm: 600_000,
                z_nm: -1_000_000,
            },
            Point {
                el_udeg: 90_000_000,
                y_nm: 0,
                z_nm: 0,
            },
        ];
        assert_eq!(table_crc(&pts), 0xFCAA_60E1);
        assert_eq!(
            frame(ty::BEGIN, 5, &body::begin(3, 0xFCAA_60E1)),
            hex("00 03 10 05 02 03 07 E1 60 AA FC C1 78 00")
        );
        assert_eq!(
            frame(ty::CHUNK, 7, &body::chunk(2, 1, &pts[2..])),
            hex("00 03 11 07 02 02 06 01 80 4A 5D 05 01 01 01 01 01 01 01 03 43 C8 00")
        );
        assert_eq!(
            frame(ty::ELEVATION, 256, &45_500_000i32.to_le_bytes()),
            hex("00 02 20 08 01 60 46 B6 02 5F 57 00")
        );
        let mut out = Vec::new();
        let f = frame(ty::COMMIT, 8, &[]);
        assert_eq!(unstuff(&f[1..f.len() - 1], &mut out), Unstuffed::Payload);
        assert_eq!(out, payload(ty::COMMIT, 8, &[]));
    }
}

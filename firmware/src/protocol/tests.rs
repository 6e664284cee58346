//! Codec tests: example frames byte for byte (against PROTOCOL.md and an independent reference
//! COBS/CRC written here), round trips, every error code, resynchronisation, random bytes.

extern crate std;

use super::*;
use crate::image::Jack;
use crate::interlocks::Interlocks;
use crate::table::{table_crc, TablePoint};
use proptest::prelude::*;
use std::prelude::rust_2021::*;
use std::{format, vec};

const T0: u32 = 1_000;

// ---- an independent reference of the framing, straight from the definitions ----

fn ref_crc16(data: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in data {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

fn ref_cobs(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut block = Vec::new();
    for &b in data {
        if b == 0 {
            out.push(block.len() as u8 + 1);
            out.append(&mut block);
        } else {
            block.push(b);
            if block.len() == 254 {
                out.push(255);
                out.append(&mut block);
            }
        }
    }
    out.push(block.len() as u8 + 1);
    out.extend_from_slice(&block);
    out
}

/// Frames a payload given without its CRC, the reference way.
fn ref_frame(payload_without_crc: &[u8]) -> Vec<u8> {
    let mut p = payload_without_crc.to_vec();
    p.extend_from_slice(&ref_crc16(&p).to_le_bytes());
    let mut f = vec![0u8];
    f.extend(ref_cobs(&p));
    f.push(0);
    f
}

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

fn to_hex(b: &[u8]) -> String {
    b.iter()
        .map(|x| format!("{x:02X}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn enc<M: Message>(m: &M, seq: u16) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = m.encode(seq, &mut buf).unwrap();
    buf[..n].to_vec()
}

fn feed<M: Message>(
    d: &mut Decoder<M>,
    bytes: &[u8],
    now: u32,
) -> Vec<Result<Received<M>, Rejected>> {
    bytes.iter().filter_map(|&b| d.push(b, now)).collect()
}

fn decode_one<M: Message + core::fmt::Debug>(bytes: &[u8]) -> Result<Received<M>, Rejected> {
    let mut d = Decoder::<M>::new(DEFAULT_RESYNC_AFTER_US);
    let mut out = feed(&mut d, bytes, T0);
    assert_eq!(out.len(), 1, "{out:?}");
    out.pop().unwrap()
}

/// A frame with a valid CRC around an arbitrary payload (type, seq, body).
fn raw_frame(msg_type: u8, seq: u16, body: &[u8]) -> Vec<u8> {
    let mut buf = heapless::Vec::<u8, MAX_FRAME>::new();
    frame::encode_frame(
        msg_type,
        seq,
        body.len(),
        |w| w.bytes(body),
        buf.as_mut_view(),
        0,
    )
    .unwrap();
    buf.to_vec()
}

fn src_code(bytes: &[u8]) -> ErrorCode {
    decode_one::<SrcMessage>(bytes).unwrap_err().code
}

// ---- the worked examples of PROTOCOL.md ----

fn example_points() -> [TablePoint; 3] {
    [
        TablePoint {
            elevation_udeg: 10_000_000,
            y_nm: 1_200_000,
            z_nm: -3_400_000,
        },
        TablePoint {
            elevation_udeg: 45_000_000,
            y_nm: 600_000,
            z_nm: -1_000_000,
        },
        TablePoint {
            elevation_udeg: 90_000_000,
            y_nm: 0,
            z_nm: 0,
        },
    ]
}

fn example_status() -> Status {
    Status {
        mode: Mode::Auto,
        flags: StatusFlags::ELEVATION_VALID
            | StatusFlags::ELEVATION_EXTRAPOLATED
            | StatusFlags::TABLE_DOWNLOADED
            | StatusFlags::DRIVES_ENABLED
            | StatusFlags::BRAKES_RELEASED
            | StatusFlags::IN_POSITION
            | StatusFlags::ROTATION_IN_POSITION
            | StatusFlags::POSITION_ACCEPTED,
        active_interlocks: Interlocks::empty(),
        latched_interlocks: Interlocks::empty(),
        jack_position_nm: [
            1_000_000, -2_000_000, -2_000_000, -1_500_000, -1_500_000, -1_500_000,
        ],
        jack_error_nm: [120, -80, -60, 40, 30, -20],
        pose_x_nm: 1_000_000,
        pose_y_nm: -2_000_000,
        pose_z_nm: -1_500_000,
        rotation_udeg: 120_000_000,
        rotation_error_udeg: -150,
        feed: 2,
        elevation_udeg: 45_500_000,
        table_points: 3,
        table_crc: 0xFCAA_60E1,
        exec_min_us: 310,
        exec_max_us: 455,
        exec_mean_us: 352,
        overrun_count: 0,
        last_src_seq: 8,
        last_position_seq: 1,
        src_rx_errors: 1,
        asc_rx_errors: 0,
    }
}

/// (name, encoder output, payload without CRC written by hand from the field tables, frame as
/// printed in PROTOCOL.md).
fn examples() -> Vec<(&'static str, Vec<u8>, &'static str, &'static str)> {
    let chunk = TableChunk {
        first_index: 0,
        points: heapless::Vec::from_slice(&example_points()[..2]).unwrap(),
    };
    let chunk2 = TableChunk {
        first_index: 2,
        points: heapless::Vec::from_slice(&example_points()[2..]).unwrap(),
    };
    vec![
        (
            "position",
            enc(
                &SrcMessage::Position(PositionCommand {
                    x_nm: 1_000_000,
                    y_nm: -2_500_000,
                    z_nm: 12_700_000,
                    rotation: RotationCommand::Feed(FeedCone::new(2).unwrap()),
                }),
                1,
            ),
            "01 0100 40420F00 60DAD9FF 60C9C100 02 00000000",
            "00 03 01 01 04 40 42 0F 08 60 DA D9 FF 60 C9 C1 02 02 01 01 01 03 C3 73 00",
        ),
        (
            "mode-request",
            enc(&SrcMessage::ModeRequest(Mode::Auto), 2),
            "02 0200 03",
            "00 03 02 02 04 03 AB 37 00",
        ),
        (
            "fault-ack",
            enc(&SrcMessage::FaultAck(FaultAck::ALL), 3),
            "03 0300 FFFFFFFF",
            "00 03 03 03 07 FF FF FF FF 63 7E 00",
        ),
        (
            "jog",
            enc(
                &SrcMessage::Jog(Jog { axis: JogAxis::Jack(Jack::Z2), speed_permille: -250 }),
                4,
            ),
            "04 0400 04 06FF",
            "00 03 04 04 06 04 06 FF 21 E9 00",
        ),
        (
            "table-begin",
            enc(
                &SrcMessage::Table(TableMessage::Begin {
                    point_count: 3,
                    table_crc: table_crc(&example_points()),
                }),
                5,
            ),
            "10 0500 0300 E160AAFC",
            "00 03 10 05 02 03 07 E1 60 AA FC C1 78 00",
        ),
        (
            "table-chunk",
            enc(&SrcMessage::Table(TableMessage::Chunk(chunk)), 6),
            "11 0600 0000 02 80969800 804F1200 C01ECCFF 40A5AE02 C0270900 C0BDF0FF",
            "00 03 11 06 01 01 05 02 80 96 98 04 80 4F 12 0C C0 1E CC FF 40 A5 AE 02 C0 27 09 07 C0 BD F0 FF 92 89 00",
        ),
        (
            "table-chunk-2",
            enc(&SrcMessage::Table(TableMessage::Chunk(chunk2)), 7),
            "11 0700 0200 01 804A5D05 00000000 00000000",
            "00 03 11 07 02 02 06 01 80 4A 5D 05 01 01 01 01 01 01 01 03 43 C8 00",
        ),
        (
            "table-commit",
            enc(&SrcMessage::Table(TableMessage::Commit), 8),
            "12 0800",
            "00 03 12 08 03 36 68 00",
        ),
        (
            "elevation",
            enc(&AscMessage::Elevation { elevation_udeg: 45_500_000 }, 256),
            "20 0001 6046B602",
            "00 02 20 08 01 60 46 B6 02 5F 57 00",
        ),
        (
            "status",
            enc(&SrdcMessage::Status(example_status()), 9),
            "80 0900 03 CB07 00000000 00000000 \
             40420F00 807BE1FF 807BE1FF A01CE9FF A01CE9FF A01CE9FF \
             78000000 B0FFFFFF C4FFFFFF 28000000 1E000000 ECFFFFFF \
             40420F00 807BE1FF A01CE9FF 000E2707 6AFFFFFF 02 6046B602 03 E160AAFC \
             36010000 C7010000 60010000 00000000 0800 0100 0100 0000",
            "00 03 80 09 04 03 CB 07 01 01 01 01 01 01 01 04 40 42 0F 16 80 7B E1 FF 80 7B E1 FF A0 1C E9 FF A0 1C E9 FF A0 1C E9 FF 78 01 01 0A B0 FF FF FF C4 FF FF FF 28 01 01 02 1E 01 01 08 EC FF FF FF 40 42 0F 09 80 7B E1 FF A0 1C E9 FF 14 0E 27 07 6A FF FF FF 02 60 46 B6 02 03 E1 60 AA FC 36 01 01 03 C7 01 01 03 60 01 01 01 01 01 01 02 08 02 01 02 01 01 01 03 7D FC 00",
        ),
        (
            "ack",
            enc(
                &SrdcMessage::Ack(Ack {
                    acked_seq: 6,
                    acked_type: TYPE_TABLE_CHUNK,
                    result: Err(ErrorCode::ChunkOutOfOrder),
                }),
                10,
            ),
            "81 0A00 0600 11 09",
            "00 03 81 0A 02 06 05 11 09 A6 E2 00",
        ),
    ]
}

/// Hex of a by-hand payload written with bytes grouped into fields.
fn grouped_hex(s: &str) -> Vec<u8> {
    let digits: String = s.chars().filter(|c| !c.is_whitespace()).collect();
    (0..digits.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&digits[i..i + 2], 16).unwrap())
        .collect()
}

#[test]
fn table_crc16_equals_the_crc_crate() {
    assert_eq!(super::wire::crc16(b"123456789"), 0x29B1);
    let data: Vec<u8> = (0..=255u8).chain((0..=255u8).rev()).collect();
    for n in [0, 1, 2, 3, 4, 5, 17, 128, data.len()] {
        assert_eq!(
            super::wire::crc16(&data[..n]),
            FRAME_CRC.checksum(&data[..n]),
            "{n} bytes"
        );
    }
}

#[test]
fn crc_check_values() {
    assert_eq!(FRAME_CRC.checksum(b"123456789"), 0x29B1);
    assert_eq!(ref_crc16(b"123456789"), 0x29B1);
    assert_eq!(crate::table::TABLE_CRC.checksum(b"123456789"), 0xCBF4_3926);
}

#[test]
fn example_frames_byte_for_byte() {
    let doc = include_str!("../../PROTOCOL.md");
    for (name, encoded, by_hand, printed) in examples() {
        assert_eq!(
            encoded,
            ref_frame(&grouped_hex(by_hand)),
            "{name}: encoder vs reference"
        );
        assert_eq!(
            to_hex(&encoded),
            printed,
            "{name}: encoder vs printed example"
        );
        assert!(
            doc.contains(printed),
            "{name}: PROTOCOL.md lacks the example frame {printed}"
        );
    }
}

#[test]
fn every_message_round_trips() {
    for (name, frame, _, _) in examples() {
        let ok = match frame[2] {
            0x01..=0x12 => decode_one::<SrcMessage>(&frame)
                .map(|r| enc(&r.message, r.seq) == frame)
                .unwrap(),
            0x20 => decode_one::<AscMessage>(&frame)
                .map(|r| enc(&r.message, r.seq) == frame)
                .unwrap(),
            _ => decode_one::<SrdcMessage>(&frame)
                .map(|r| enc(&r.message, r.seq) == frame)
                .unwrap(),
        };
        assert!(ok, "{name}");
    }
    // Variants the examples do not cover.
    let more = [
        SrcMessage::Position(PositionCommand {
            x_nm: i32::MIN,
            y_nm: i32::MAX,
            z_nm: 0,
            rotation: RotationCommand::AngleUdeg(ROTATION_ANGLE_MAX_UDEG - 1),
        }),
        SrcMessage::ModeRequest(Mode::Off),
        SrcMessage::ModeRequest(Mode::Standby),
        SrcMessage::ModeRequest(Mode::Manual),
        SrcMessage::Jog(Jog {
            axis: JogAxis::Rotation,
            speed_permille: 1000,
        }),
        SrcMessage::Jog(Jog {
            axis: JogAxis::Jack(Jack::X),
            speed_permille: -1000,
        }),
    ];
    for (i, m) in more.iter().enumerate() {
        let r = decode_one::<SrcMessage>(&enc(m, 40_000 + i as u16)).unwrap();
        assert_eq!((&r.message, r.seq), (m, 40_000 + i as u16));
    }
    let ack = SrdcMessage::Ack(Ack::accepted(65_535, TYPE_POSITION));
    assert_eq!(
        decode_one::<SrdcMessage>(&enc(&ack, 0)).unwrap().message,
        ack
    );
}

#[test]
fn every_error_code_round_trips_through_an_ack() {
    for (i, code) in ErrorCode::ALL.iter().enumerate() {
        assert_eq!(ErrorCode::from_code(code.code()), Some(*code));
        let r = Rejected {
            seq: i as u16,
            msg_type: TYPE_POSITION,
            code: *code,
        };
        let ack = SrdcMessage::Ack(Ack::rejected(&r));
        let back = decode_one::<SrdcMessage>(&enc(&ack, 1)).unwrap().message;
        assert_eq!(back, ack);
    }
    assert_eq!(ErrorCode::from_code(0), None);
    let codes: std::collections::BTreeSet<u8> = ErrorCode::ALL.iter().map(|c| c.code()).collect();
    assert_eq!(codes.len(), ErrorCode::ALL.len(), "codes are distinct");
    // An unassigned code in an ack is refused.
    let bad = raw_frame(TYPE_ACK, 1, &[1, 0, TYPE_POSITION, 200]);
    assert_eq!(
        decode_one::<SrdcMessage>(&bad).unwrap_err().code,
        ErrorCode::FieldOutOfRange
    );
}

#[test]
fn bad_crc() {
    let mut f = enc(&SrcMessage::ModeRequest(Mode::Auto), 2);
    f[5] ^= 0x01; // the mode byte (non-zero after stuffing either way)
    let r = decode_one::<SrcMessage>(&f).unwrap_err();
    assert_eq!(
        r,
        Rejected {
            seq: 0,
            msg_type: 0,
            code: ErrorCode::BadCrc
        }
    );
}

#[test]
fn bad_framing() {
    // A block announcing 4 bytes ends after 1.
    assert_eq!(src_code(&[0x00, 0x05, 0x01, 0x00]), ErrorCode::BadFraming);
}

#[test]
fn frame_too_long() {
    // 200 COBS blocks of length 1 decode to 199 zero bytes > MAX_PAYLOAD.
    let mut f = vec![0u8];
    f.extend(std::iter::repeat_n(0x01, 200));
    f.push(0);
    assert_eq!(src_code(&f), ErrorCode::FrameTooLong);
    // A payload of exactly MAX_PAYLOAD is not too long (its CRC is then checked).
    let mut f = vec![0u8];
    f.extend(ref_cobs(&[7u8; MAX_PAYLOAD]));
    f.push(0);
    assert_eq!(src_code(&f), ErrorCode::BadCrc);
}

#[test]
fn bad_length() {
    // Shorter than header + CRC.
    let mut f = vec![0u8];
    f.extend(ref_cobs(&[0x02, 0x01, 0x00, 0x55]));
    f.push(0);
    assert_eq!(src_code(&f), ErrorCode::BadLength);
    // Truncated and padded bodies, for every type that has a body.
    for (t, len) in [
        (TYPE_POSITION, 17),
        (TYPE_MODE_REQUEST, 1),
        (TYPE_FAULT_ACK, 4),
        (TYPE_JOG, 3),
        (TYPE_TABLE_BEGIN, 6),
    ] {
        for wrong in [len - 1, len + 1] {
            let mut body = vec![0u8; wrong];
            if t == TYPE_MODE_REQUEST && wrong > 0 {
                body[0] = 1;
            }
            if t == TYPE_TABLE_BEGIN && wrong > 0 {
                body[0] = 1;
            }
            let r = decode_one::<SrcMessage>(&raw_frame(t, 9, &body)).unwrap_err();
            assert_eq!(
                r,
                Rejected {
                    seq: 9,
                    msg_type: t,
                    code: ErrorCode::BadLength
                },
                "type {t:#x} len {wrong}"
            );
        }
    }
    assert_eq!(
        src_code(&raw_frame(TYPE_TABLE_COMMIT, 1, &[0])),
        ErrorCode::BadLength
    );
    // A chunk announcing 2 points carrying 1.
    let mut body = vec![0, 0, 2];
    body.extend_from_slice(&[0u8; 12]);
    assert_eq!(
        src_code(&raw_frame(TYPE_TABLE_CHUNK, 1, &body)),
        ErrorCode::BadLength
    );
    assert_eq!(
        decode_one::<AscMessage>(&raw_frame(TYPE_ELEVATION, 1, &[0, 0, 0]))
            .unwrap_err()
            .code,
        ErrorCode::BadLength
    );
    let mut status = enc(&SrdcMessage::Status(example_status()), 1);
    status.truncate(status.len() - 4);
    status.push(0);
    assert!(decode_one::<SrdcMessage>(&status).is_err());
}

#[test]
fn unknown_type() {
    for t in [0x00, 0x05, 0x13, 0x20, 0x80, 0x81, 0xFF] {
        assert_eq!(
            src_code(&raw_frame(t, 1, &[])),
            ErrorCode::UnknownType,
            "type {t:#x}"
        );
    }
    assert_eq!(
        decode_one::<AscMessage>(&raw_frame(TYPE_POSITION, 1, &[0; 17]))
            .unwrap_err()
            .code,
        ErrorCode::UnknownType
    );
    assert_eq!(
        decode_one::<SrdcMessage>(&raw_frame(TYPE_ELEVATION, 1, &[0; 4]))
            .unwrap_err()
            .code,
        ErrorCode::UnknownType
    );
}

fn position_body(feed: u8, angle: i32) -> Vec<u8> {
    let mut b = vec![0u8; 12];
    b.push(feed);
    b.extend_from_slice(&angle.to_le_bytes());
    b
}

#[test]
fn field_out_of_range() {
    let cases: Vec<(u8, Vec<u8>)> = vec![
        (TYPE_POSITION, position_body(4, 0)),
        (TYPE_POSITION, position_body(1, 5)),
        (TYPE_POSITION, position_body(0, -1)),
        (TYPE_POSITION, position_body(0, ROTATION_ANGLE_MAX_UDEG)),
        (TYPE_MODE_REQUEST, vec![Mode::Fault as u8]),
        (TYPE_MODE_REQUEST, vec![5]),
        (TYPE_JOG, vec![7, 0, 0]),
        (TYPE_JOG, [vec![0], 1001i16.to_le_bytes().to_vec()].concat()),
        (
            TYPE_JOG,
            [vec![6], (-1001i16).to_le_bytes().to_vec()].concat(),
        ),
        (TYPE_TABLE_BEGIN, vec![0, 0, 0, 0, 0, 0]),
        (TYPE_TABLE_BEGIN, vec![92, 0, 0, 0, 0, 0]),
        (TYPE_TABLE_CHUNK, vec![0, 0, 0]),
        (TYPE_TABLE_CHUNK, [vec![0, 0, 9], vec![0u8; 108]].concat()),
    ];
    for (t, body) in cases {
        let r = decode_one::<SrcMessage>(&raw_frame(t, 3, &body)).unwrap_err();
        assert_eq!(
            r,
            Rejected {
                seq: 3,
                msg_type: t,
                code: ErrorCode::FieldOutOfRange
            },
            "{t:#x} {body:?}"
        );
    }
    let mut s = example_status();
    // A reserved flag bit: the type cannot hold it except as retained raw bits.
    s.flags = StatusFlags::from_bits_retain(1 << 15);
    assert_eq!(
        decode_one::<SrdcMessage>(&enc(&SrdcMessage::Status(s), 1))
            .unwrap_err()
            .code,
        ErrorCode::FieldOutOfRange
    );
    s.flags = StatusFlags::empty();
    s.feed = 4;
    assert_eq!(
        decode_one::<SrdcMessage>(&enc(&SrdcMessage::Status(s), 1))
            .unwrap_err()
            .code,
        ErrorCode::FieldOutOfRange
    );
}

#[test]
fn elevation_out_of_range() {
    for e in [-1, ELEVATION_MAX_UDEG + 1, i32::MIN, i32::MAX] {
        let f = enc(&AscMessage::Elevation { elevation_udeg: e }, 5);
        let r = decode_one::<AscMessage>(&f).unwrap_err();
        assert_eq!(
            r,
            Rejected {
                seq: 5,
                msg_type: TYPE_ELEVATION,
                code: ErrorCode::ElevationOutOfRange
            }
        );
    }
    for e in [0, ELEVATION_MAX_UDEG] {
        assert!(
            decode_one::<AscMessage>(&enc(&AscMessage::Elevation { elevation_udeg: e }, 5)).is_ok()
        );
    }
}

#[test]
fn stale_sequence_and_resync_after_silence() {
    let m = SrcMessage::ModeRequest(Mode::Standby);
    let mut d = SrcDecoder::new(DEFAULT_RESYNC_AFTER_US);
    assert!(feed(&mut d, &enc(&m, 65_534), T0)[0].is_ok());
    // Duplicate, older, and half a window behind: refused, and the guard keeps 65534.
    for (seq, now) in [
        (65_534, T0 + 20_000),
        (65_000, T0 + 40_000),
        (65_534u16.wrapping_add(32_768), T0 + 60_000),
    ] {
        let r = feed(&mut d, &enc(&m, seq), now).pop().unwrap().unwrap_err();
        assert_eq!(
            r,
            Rejected {
                seq,
                msg_type: TYPE_MODE_REQUEST,
                code: ErrorCode::StaleSequence
            }
        );
        assert_eq!(d.sequence().last(), Some(65_534));
    }
    // Forward across the wrap, and a gap of lost frames: accepted.
    assert!(feed(&mut d, &enc(&m, 1), T0 + 80_000)[0].is_ok());
    assert!(feed(&mut d, &enc(&m, 1 + SEQUENCE_WINDOW), T0 + 100_000)[0].is_ok());
    // A restarted sender (number far behind) is refused until the guard forgets...
    let restart = enc(&m, 0);
    let silence_from = T0 + 100_000;
    assert!(feed(&mut d, &restart, silence_from + DEFAULT_RESYNC_AFTER_US - 1)[0].is_err());
    // ...which it does once the resync time (≥ 1 s, §6) passed without an accepted frame,
    // across a clock wrap.
    let mut d2 = SrcDecoder::new(DEFAULT_RESYNC_AFTER_US);
    let t_wrap = u32::MAX - 10;
    assert!(feed(&mut d2, &enc(&m, 500), t_wrap)[0].is_ok());
    assert!(feed(
        &mut d2,
        &enc(&m, 0),
        t_wrap.wrapping_add(DEFAULT_RESYNC_AFTER_US - 1)
    )[0]
    .is_err());
    assert!(feed(
        &mut d2,
        &enc(&m, 0),
        t_wrap.wrapping_add(DEFAULT_RESYNC_AFTER_US)
    )[0]
    .is_ok());
    // An explicit reset does the same at once.
    d.reset_sequence();
    assert!(feed(&mut d, &restart, silence_from)[0].is_ok());
}

#[test]
fn buffer_full_writes_nothing() {
    let status = SrdcMessage::Status(example_status());
    let need = enc(&status, 1).len();
    let mut small = vec![0u8; need - 1];
    assert_eq!(status.encode(1, &mut small), Err(ErrorCode::BufferFull));
    let mut v: heapless::Vec<u8, 130> = heapless::Vec::new();
    status.encode_into(1, &mut v).unwrap();
    let before = v.clone();
    assert_eq!(status.encode_into(2, &mut v), Err(ErrorCode::BufferFull));
    assert_eq!(v, before);
    assert_eq!(status.encode(1, &mut []), Err(ErrorCode::BufferFull));
}

/// The status body is exactly `STATUS_BODY` bytes (the room its frame opens and checks
/// once): the frame is that, the header and CRC, one COBS code byte and two delimiters.
#[test]
fn status_body_is_status_body_bytes() {
    let f = enc(&SrdcMessage::Status(example_status()), 1);
    assert_eq!(f.len(), super::srdc::STATUS_BODY + frame::OVERHEAD + 1 + 2);
}

/// A frame written over old bytes is the frame written into an empty buffer, whatever the
/// old bytes (zeros, 0xFF, a longer or a shorter earlier content); too small a buffer is
/// left empty.
#[test]
fn encode_replacing_ignores_what_the_buffer_held() {
    let status = SrdcMessage::Status(example_status());
    let ack = SrdcMessage::Ack(Ack::accepted(7, 1));
    let fresh = enc(&status, 9);
    for old_len in [0usize, 1, 40, fresh.len() - 1, fresh.len(), 200, 256] {
        for fill in [0x00u8, 0xFF, 0x5A] {
            let mut v: heapless::Vec<u8, 256> = heapless::Vec::new();
            v.resize(old_len, fill).unwrap();
            let n = status.encode_replacing(9, &mut v).unwrap();
            assert_eq!(
                (n, &v[..]),
                (fresh.len(), &fresh[..]),
                "{old_len} × {fill:#x}"
            );
            // An acknowledgement appended after it is as after a fresh status.
            ack.encode_into(10, &mut v).unwrap();
            assert_eq!(&v[fresh.len()..], &enc(&ack, 10)[..]);
        }
    }
    let mut small: heapless::Vec<u8, 100> = heapless::Vec::new();
    small.resize(100, 0xFF).unwrap();
    assert_eq!(
        status.encode_replacing(1, &mut small),
        Err(ErrorCode::BufferFull)
    );
    assert!(small.is_empty());
}

#[test]
fn largest_frames_fit_a_scan() {
    let chunk = TableChunk {
        first_index: 83,
        points: heapless::Vec::from_slice(
            &[TablePoint {
                elevation_udeg: -1,
                y_nm: -1,
                z_nm: -1,
            }; CHUNK_POINTS],
        )
        .unwrap(),
    };
    let f = enc(&SrcMessage::Table(TableMessage::Chunk(chunk)), 1);
    let s = enc(&SrdcMessage::Status(example_status()), 1);
    assert!(f.len() <= MAX_FRAME && s.len() <= MAX_FRAME);
    // A status and two acks fit one scan's transmit buffer.
    let mut tx: heapless::Vec<u8, { crate::image::LINK_BYTES }> = heapless::Vec::new();
    SrdcMessage::Status(example_status())
        .encode_into(1, &mut tx)
        .unwrap();
    SrdcMessage::Ack(Ack::accepted(1, 1))
        .encode_into(2, &mut tx)
        .unwrap();
    SrdcMessage::Ack(Ack::accepted(2, 1))
        .encode_into(3, &mut tx)
        .unwrap();
}

#[test]
fn resynchronises_after_garbage_and_cut_frames() {
    let good = enc(&SrcMessage::ModeRequest(Mode::Manual), 10);
    let mask = Interlocks::ESTOP | Interlocks::DRIVE_FAULT;
    let next = enc(
        &SrcMessage::FaultAck(FaultAck {
            interlock_mask: mask,
        }),
        11,
    );
    let mut stream = hex("13 37 FF FE 02 99 41"); // noise without a delimiter
    stream.extend_from_slice(&good);
    stream.extend_from_slice(&good[..6]); // a frame cut off mid-way
    stream.extend_from_slice(&hex("00 00 00 42 00 7E 00")); // idle delimiters and more noise
    stream.extend_from_slice(&next);
    let mut d = SrcDecoder::new(DEFAULT_RESYNC_AFTER_US);
    let out = feed(&mut d, &stream, T0);
    let oks: Vec<_> = out
        .iter()
        .filter_map(|r| r.as_ref().ok())
        .map(|r| r.seq)
        .collect();
    assert_eq!(oks, vec![10, 11], "{out:?}");
    assert!(out.iter().filter(|r| r.is_err()).count() >= 2);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Random bytes into all three decoders: no panic; a rejection names a code; and whatever
    /// decodes re-encodes to a frame that decodes to the same message.
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600),
                                now in any::<u32>()) {
        let mut src = SrcDecoder::new(DEFAULT_RESYNC_AFTER_US);
        let mut asc = AscDecoder::new(DEFAULT_RESYNC_AFTER_US);
        let mut srdc = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
        for (i, &b) in bytes.iter().enumerate() {
            let t = now.wrapping_add(i as u32);
            if let Some(Ok(r)) = src.push(b, t) {
                let again = decode_one::<SrcMessage>(&enc(&r.message, r.seq)).unwrap();
                prop_assert_eq!(again.message, r.message);
            }
            let _ = asc.push(b, t);
            let _ = srdc.push(b, t);
        }
    }

}

proptest! {
    // Fixed seed: whether a corrupted frame slips through a 16-bit CRC is a matter of chance
    // (about 2⁻¹⁶ per damaged frame); a fixed seed keeps the run reproducible.
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x005E_EDF1),
        ..ProptestConfig::default()
    })]

    /// Bit errors in a valid stream: every frame either decodes to exactly what was sent or is
    /// refused; frames after the damage decode again.
    #[test]
    fn corrupted_stream_yields_only_sent_messages(
        seqs in proptest::collection::vec(any::<u8>(), 1..12),
        flips in proptest::collection::vec((any::<usize>(), 1u8..=255), 0..6),
    ) {
        let sent: Vec<SrcMessage> = seqs.iter().map(|&s| SrcMessage::Position(PositionCommand {
            x_nm: i32::from(s) * 1000 - 50_000,
            y_nm: -i32::from(s),
            z_nm: i32::from(s) << 8,
            rotation: RotationCommand::AngleUdeg(i32::from(s) * 1_000_000),
        })).collect();
        let mut stream = Vec::new();
        for (i, m) in sent.iter().enumerate() {
            stream.extend(enc(m, i as u16));
        }
        let clean_tail = enc(&SrcMessage::ModeRequest(Mode::Auto), sent.len() as u16 + 1);
        for (pos, x) in flips {
            let n = stream.len();
            stream[pos % n] ^= x;
        }
        stream.extend_from_slice(&clean_tail);
        let mut d = SrcDecoder::new(DEFAULT_RESYNC_AFTER_US);
        let out = feed(&mut d, &stream, T0);
        for r in out.iter().filter_map(|r| r.as_ref().ok()) {
            if r.seq as usize == sent.len() + 1 {
                prop_assert_eq!(&r.message, &SrcMessage::ModeRequest(Mode::Auto));
            } else {
                prop_assert_eq!(Some(&r.message), sent.get(r.seq as usize));
            }
        }
        prop_assert!(out.last().unwrap().is_ok(), "clean frame after damage decodes: {:?}", out.last());
    }
}

/// Rows `| n | `NAME` | ...` of the PROTOCOL.md table whose header starts with `header`.
fn doc_table(header: &str) -> Vec<(u32, String)> {
    let doc = include_str!("../../PROTOCOL.md");
    let start = doc
        .find(header)
        .unwrap_or_else(|| std::panic!("no table {header}"));
    doc[start..]
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let n = cells.get(1)?.parse().ok()?;
            let name = cells.get(2)?.trim_matches('`').to_string();
            Some((n, name))
        })
        .collect()
}

#[test]
fn protocol_md_tables_match_the_code() {
    let mut codes: Vec<(u32, String)> = ErrorCode::ALL
        .iter()
        .map(|c| (u32::from(c.code()), format!("{c:?}")))
        .collect();
    codes.insert(0, (0, "—".to_string()));
    assert_eq!(doc_table("| code | name | meaning |"), codes);

    // Names and bit numbers from the types themselves: a flag added, renamed or moved in the
    // code without PROTOCOL.md (or the other way round) fails here.
    let from_type = |named: &mut dyn Iterator<Item = (&str, u32)>| -> Vec<(u32, String)> {
        named
            .map(|(name, bits)| {
                assert_eq!(bits.count_ones(), 1, "{name} is one bit");
                (bits.trailing_zeros(), name.to_string())
            })
            .collect()
    };
    let flags = from_type(
        &mut StatusFlags::all()
            .iter_names()
            .map(|(n, f)| (n, u32::from(f.bits()))),
    );
    assert_eq!(doc_table("| bit | name | set when |"), flags);

    let interlocks = from_type(&mut Interlocks::all().iter_names().map(|(n, f)| (n, f.bits())));
    assert_eq!(
        doc_table("| bit | name | trips when | action |"),
        interlocks
    );
}

#[test]
fn max_frame_is_the_cobs_crate_bound_plus_two_delimiters() {
    assert_eq!(MAX_FRAME, cobs::max_encoding_length(MAX_PAYLOAD) + 2);
    assert_eq!(MAX_FRAME, 131);
}

/// The frame decoder's COBS state machine against the `cobs` crate's, on arbitrary streams:
/// same frame boundaries, same payloads, same framing errors.
fn cobs_crate_events(stream: &[u8]) -> Vec<Result<Vec<u8>, ()>> {
    let mut st = cobs::DecoderState::Idle;
    let mut cur = Vec::new();
    let mut out = Vec::new();
    for &b in stream {
        match st.feed(b) {
            Ok(cobs::DecodeResult::NoData) => {}
            Ok(cobs::DecodeResult::DataStart) => cur.clear(),
            Ok(cobs::DecodeResult::DataContinue(x)) => cur.push(x),
            Ok(cobs::DecodeResult::DataComplete) => out.push(Ok(cur.clone())),
            Err(_) => out.push(Err(())),
        }
    }
    out
}

proptest! {
    #[test]
    fn frame_decoder_unstuffs_like_the_cobs_crate(
        stream in proptest::collection::vec(
            prop_oneof![Just(0u8), Just(1u8), Just(0xFFu8), any::<u8>()], 0..700)
    ) {
        let mut d = frame::FrameDecoder::new();
        let mut ours = Vec::new();
        let expected = cobs_crate_events(&stream);
        for &b in &stream {
            if let Some(r) = d.push(b) {
                ours.push(r);
            }
        }
        prop_assert_eq!(ours.len(), expected.len());
        for (o, e) in ours.iter().zip(expected.iter()) {
            match e {
                Err(()) => prop_assert_eq!(*o, Err(ErrorCode::BadFraming)),
                Ok(p) if p.len() > MAX_PAYLOAD => prop_assert_eq!(*o, Err(ErrorCode::FrameTooLong)),
                Ok(p) if p.len() < 5 => prop_assert_eq!(*o, Err(ErrorCode::BadLength)),
                Ok(p) => {
                    let (data, crc) = p.split_at(p.len() - 2);
                    if ref_crc16(data) == u16::from_le_bytes([crc[0], crc[1]]) {
                        prop_assert_eq!(*o, Ok(()));
                    } else {
                        prop_assert_eq!(*o, Err(ErrorCode::BadCrc));
                    }
                }
            }
        }
    }
}

proptest! {
    /// Fed in chunks of any size (the fast path takes the frames that are whole in a chunk),
    /// the decoder gives what it gives fed byte by byte: same results, same payloads.
    #[test]
    fn frame_decoder_in_chunks_is_the_decoder_byte_by_byte(
        stream in proptest::collection::vec(
            prop_oneof![Just(0u8), Just(1u8), Just(0xFFu8), any::<u8>()], 0..700),
        frames in proptest::collection::vec(
            proptest::collection::vec(prop_oneof![Just(0u8), any::<u8>()], 0..140), 0..4),
        chunks in proptest::collection::vec(1usize..300, 1..20),
    ) {
        // Garbage, then well-formed frames (short, long and over-long bodies), then garbage.
        let mut all = stream.clone();
        for body in &frames {
            if body.len() + 5 <= MAX_PAYLOAD {
                all.extend(raw_frame(0x02, 7, body));
            } else {
                all.push(0);
                all.extend(cobs_encode(body));
                all.push(0);
            }
        }
        all.extend(&stream);
        let mut one = frame::FrameDecoder::new();
        let mut expected = Vec::new();
        for &b in &all {
            if let Some(r) = one.push(b) {
                expected.push((r, one.payload().to_vec()));
            }
        }
        let mut d = frame::FrameDecoder::new();
        let mut ours = Vec::new();
        let mut rest = &all[..];
        let mut sizes = chunks.iter().cycle();
        while !rest.is_empty() {
            let (mut chunk, tail) = rest.split_at((*sizes.next().unwrap()).min(rest.len()));
            rest = tail;
            while !chunk.is_empty() {
                let (used, r) = d.feed(chunk);
                prop_assert!(used >= 1 && used <= chunk.len());
                if let Some(r) = r {
                    ours.push((r, d.payload().to_vec()));
                }
                chunk = &chunk[used..];
            }
        }
        prop_assert_eq!(ours, expected);
    }

    /// The in-place stuffing is the `cobs` crate's encoding, for payloads of every length the
    /// writer takes, zero bytes anywhere (runs of them, at the start and at the end).
    #[test]
    fn frame_encoder_stuffs_like_the_cobs_crate(
        body in proptest::collection::vec(prop_oneof![Just(0u8), Just(1u8), any::<u8>()], 0..=MAX_BODY),
        msg_type in prop_oneof![Just(0u8), any::<u8>()],
        seq in prop_oneof![Just(0u16), Just(0x0100u16), any::<u16>()],
    ) {
        let frame = raw_frame(msg_type, seq, &body);
        let mut payload = vec![msg_type];
        payload.extend(seq.to_le_bytes());
        payload.extend(&body);
        payload.extend(ref_crc16(&payload).to_le_bytes());
        let mut expected = vec![0u8];
        expected.extend(cobs_encode(&payload));
        expected.push(0);
        prop_assert_eq!(frame, expected);
    }
}

/// The `cobs` crate's encoding of `data` (no delimiters).
fn cobs_encode(data: &[u8]) -> Vec<u8> {
    let mut out = vec![0u8; cobs::max_encoding_length(data.len())];
    let n = cobs::encode(data, &mut out);
    out.truncate(n);
    out
}

//! Refused SRC frames, as PROTOCOL.md §2, §5, §6 and §7 define them (issue 8): every refusal
//! is counted in `src_rx_errors`; a frame that passed the codec spends its sequence number even
//! when the controller refuses it; nothing else changes.

mod common;

use firmware::controller::Controller;
use firmware::image::{Drives, InputImage, LimitSwitches, OutputImage, ADC_CHANNELS, LIMIT_AXES};
use firmware::interlocks::Interlocks;
use firmware::mode::Mode;
use firmware::protocol::{
    Ack, ErrorCode, FaultAck, Message, SrcMessage, Status, TableMessage, TYPE_JOG,
};
use firmware::settings::Settings;

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

struct Bench {
    c: Controller,
    k: u32,
}

impl Bench {
    fn new() -> Self {
        Self {
            c: Controller::new(Settings::default()).unwrap(),
            k: 0,
        }
    }

    fn image(&self) -> InputImage {
        let mut img = InputImage::failsafe(5_000 + 20_000 * self.k);
        img.adc_raw = [0; ADC_CHANNELS];
        img.limits = [LimitSwitches::empty(); LIMIT_AXES];
        img.drive_ready = Drives::all();
        img.estop_ok = true;
        img.rotation_home = true;
        img
    }

    /// One scan with `bytes` on the SRC link and `edit` applied to the healthy image.
    fn scan(&mut self, bytes: &[u8], edit: impl FnOnce(&mut InputImage)) -> (Status, Vec<Ack>) {
        self.k += 1;
        let mut img = self.image();
        img.src_rx.extend_from_slice(bytes).unwrap();
        edit(&mut img);
        let out: OutputImage = self.c.step(&img).clone();
        common::decode_tx(&out)
    }
}

fn frame(m: SrcMessage, seq: u16) -> Vec<u8> {
    let mut v = heapless::Vec::<u8, 256>::new();
    m.encode_into(seq, &mut v).unwrap();
    v.to_vec()
}

#[test]
fn test_controller_refusal_is_counted_in_src_rx_errors() {
    let mut b = Bench::new();
    // A jog (seq 100) in mode off: refused by the controller with NotAllowedInMode.
    let (status, acks) = b.scan(&hex("00 03 04 64 01 02 64 03 85 5F 00"), |_| {});
    assert_eq!(acks.len(), 1);
    assert_eq!(acks[0].acked_seq, 100);
    assert_eq!(acks[0].acked_type, TYPE_JOG);
    assert_eq!(acks[0].result, Err(ErrorCode::NotAllowedInMode));
    assert_eq!(status.src_rx_errors, 1, "§5: refused SRC frames, every one");
    assert_eq!(
        status.last_src_seq, 100,
        "§6: it passed the codec, its number is spent"
    );
    // A codec refusal (bad CRC) counts too.
    let mut bad = frame(SrcMessage::ModeRequest(Mode::Off), 101);
    let n = bad.len();
    bad[n - 2] ^= 0x40;
    let (status, acks) = b.scan(&bad, |_| {});
    assert_eq!(acks[0].result, Err(ErrorCode::BadCrc));
    assert_eq!(status.src_rx_errors, 2);
    assert_eq!(status.last_src_seq, 100, "a codec refusal changes nothing");
}

#[test]
fn test_chunk_beyond_the_count_is_a_table_refusal_that_changes_nothing() {
    let mut b = Bench::new();
    // Begin a download of one point (seq 100).
    let (_, acks) = b.scan(
        &frame(
            SrcMessage::Table(TableMessage::Begin {
                point_count: 1,
                table_crc: 0,
            }),
            100,
        ),
        |_| {},
    );
    assert_eq!(acks[0].result, Ok(()));
    let before = b.c.table().clone();
    // A 2-point chunk (seq 101): beyond the announced count.
    let mut points = heapless::Vec::new();
    for e in [10_000_000, 20_000_000] {
        points
            .push(firmware::table::TablePoint {
                elevation_udeg: e,
                y_nm: 0,
                z_nm: 0,
            })
            .unwrap();
    }
    let (status, acks) = b.scan(
        &frame(
            SrcMessage::Table(TableMessage::Chunk(firmware::protocol::TableChunk {
                first_index: 0,
                points,
            })),
            101,
        ),
        |_| {},
    );
    assert_eq!(acks[0].result, Err(ErrorCode::TableChunkBeyondCount));
    assert_eq!(b.c.table(), &before, "the download is as it was");
    assert_eq!(b.c.table().loading(), Some((0, 1)));
    assert_eq!(status.src_rx_errors, 1);
    assert_eq!(status.last_src_seq, 101, "§6: the number is spent");
}

#[test]
fn test_a_refused_request_cannot_be_replayed_into_acceptance() {
    let mut b = Bench::new();
    // Standby refused while a drive is not ready...
    let standby = frame(SrcMessage::ModeRequest(Mode::Standby), 100);
    let (_, acks) = b.scan(&standby, |img| {
        img.drive_ready = Drives::all() - Drives::ROTATION_B
    });
    assert_eq!(acks[0].result, Err(ErrorCode::InterlockActive));
    assert_eq!(b.c.mode(), Mode::Off);
    // ...and the same frame arriving again once the drive is ready is stale, not obeyed.
    let (_, acks) = b.scan(&standby, |_| {});
    assert_eq!(acks[0].result, Err(ErrorCode::StaleSequence));
    assert_eq!(b.c.mode(), Mode::Off);
    // A new frame is obeyed.
    let (_, acks) = b.scan(&frame(SrcMessage::ModeRequest(Mode::Standby), 101), |_| {});
    assert_eq!(acks[0].result, Ok(()));
    assert_eq!(b.c.mode(), Mode::Standby);
}

#[test]
fn test_refused_fault_acknowledge_clears_nothing() {
    let mut b = Bench::new();
    b.scan(&frame(SrcMessage::ModeRequest(Mode::Standby), 100), |_| {});
    // E-stop and a drive fault together.
    b.scan(&[], |img| {
        img.estop_ok = false;
        img.drive_ready = Drives::all() - Drives::X;
    });
    assert_eq!(
        b.c.interlocks().latched(),
        Interlocks::ESTOP | Interlocks::DRIVE_FAULT
    );
    // The drive is back, the e-stop still open: acknowledging both is refused whole.
    let ack_all = |seq| frame(SrcMessage::FaultAck(FaultAck::ALL), seq);
    let (status, acks) = b.scan(&ack_all(101), |img| img.estop_ok = false);
    assert_eq!(acks[0].result, Err(ErrorCode::InterlockActive));
    assert_eq!(
        status.latched_interlocks,
        Interlocks::ESTOP | Interlocks::DRIVE_FAULT
    );
    assert_eq!(status.mode, Mode::Fault);
    // Acknowledging only what is gone works, and leaves the e-stop latched.
    let (status, acks) = b.scan(
        &frame(
            SrcMessage::FaultAck(FaultAck {
                interlock_mask: Interlocks::DRIVE_FAULT,
            }),
            102,
        ),
        |img| img.estop_ok = false,
    );
    assert_eq!(acks[0].result, Ok(()));
    assert_eq!(status.latched_interlocks, Interlocks::ESTOP);
    assert_eq!(status.mode, Mode::Fault);
    // E-stop closed: acknowledge all, back to off.
    let (status, acks) = b.scan(&ack_all(103), |_| {});
    assert_eq!(acks[0].result, Ok(()));
    assert!(status.latched_interlocks.is_empty());
    assert_eq!(status.mode, Mode::Off);
}

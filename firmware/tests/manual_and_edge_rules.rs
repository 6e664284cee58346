//! Two rules PROTOCOL.md states that a reference model of the protocol found ambiguous
//! (issue 8's model-based test, findings F1 and F3), pinned through the public API:
//!
//! - §3: in manual a position command sets the absolute targets of the jacks and the rotation
//!   when it differs from the command before it; entering manual holds every axis, and the
//!   SRC repeating its last command moves nothing.
//! - §3/§5: `FINAL_LIMIT` is active while its switch is held, and from the scan after its edge
//!   an acknowledge that names it is accepted.

use firmware::controller::Controller;
use firmware::image::{InputImage, LimitSwitches, ADC_CHANNELS, LIMIT_AXES};
use firmware::interlocks::Interlocks;
use firmware::mode::Mode;
use firmware::protocol::{
    Ack, ErrorCode, FaultAck, FeedCone, Message, PositionCommand, RotationCommand, SrcMessage,
    SrdcDecoder, SrdcMessage, Status, DEFAULT_RESYNC_AFTER_US,
};
use firmware::settings::Settings;

struct Bench {
    c: Controller,
    k: u32,
    seq: u16,
    rotation_word: i32,
}

impl Bench {
    fn new(rotation_deg: f64) -> Self {
        Self {
            c: Controller::new(Settings::default()).unwrap(),
            k: 0,
            seq: 100,
            rotation_word: (rotation_deg * 1e4).round() as i32,
        }
    }

    fn scan(
        &mut self,
        msgs: &[SrcMessage],
        edit: impl FnOnce(&mut InputImage),
    ) -> (Status, Vec<Ack>) {
        self.k += 1;
        let mut img = InputImage::failsafe(5_000 + 20_000 * self.k);
        img.adc_raw = [0; ADC_CHANNELS];
        img.adc_raw[6] = self.rotation_word;
        img.limits = [LimitSwitches::empty(); LIMIT_AXES];
        img.drive_ready = firmware::image::Drives::all();
        img.estop_ok = true;
        img.rotation_home = self.rotation_word.abs() < 10;
        for m in msgs {
            m.encode_into(self.seq, &mut img.src_rx).unwrap();
            self.seq += 1;
        }
        edit(&mut img);
        let out = self.c.step(&img).clone();
        let mut d = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
        let (mut status, mut acks) = (None, Vec::new());
        for &b in out.src_tx.iter() {
            if let Some(Ok(rx)) = d.push(b, 0) {
                match rx.message {
                    SrdcMessage::Status(s) => status = Some(s),
                    SrdcMessage::Ack(a) => acks.push(a),
                }
            }
        }
        (status.unwrap(), acks)
    }
}

fn position(x_nm: i32, feed: u8) -> SrcMessage {
    SrcMessage::Position(PositionCommand {
        x_nm,
        y_nm: 0,
        z_nm: 0,
        rotation: RotationCommand::Feed(FeedCone::new(feed).unwrap()),
    })
}

#[test]
fn test_manual_applies_a_command_when_it_changes_and_holds_on_entry() {
    // The ring at 30°, every command selecting feed 2 (0°), x 0.
    let mut b = Bench::new(30.0);
    b.scan(&[position(0, 2)], |_| {});
    b.scan(&[SrcMessage::ModeRequest(Mode::Standby)], |_| {});
    b.scan(&[SrcMessage::ModeRequest(Mode::Manual)], |_| {});
    assert_eq!(b.c.mode(), Mode::Manual);
    // The same command again, twice: nothing moves (entering manual held every axis).
    for _ in 0..2 {
        let (status, acks) = b.scan(&[position(0, 2)], |_| {});
        assert!(acks.is_empty(), "accepted: {acks:?}");
        assert_eq!(status.jack_error_nm, [0; 6]);
        assert_eq!(status.rotation_error_udeg, 0, "held where it was");
    }
    // A changed command is the absolute target: x moves to 1 mm, the ring turns to feed 1.
    let (status, _) = b.scan(&[position(1_000_000, 1)], |_| {});
    let moved = status.jack_error_nm[0];
    assert!(
        (moved - 1_000_000).abs() <= 60,
        "1 mm to the 2⁻²⁴ m grid: {moved}"
    );
    assert_eq!(b.c.rotation().feed(), 1);
    assert!((b.c.rotation().target_deg().to_f64() - -120.0).abs() < 1e-3);
    // Repeating it changes nothing further (jogs in between would not be undone).
    let (status, _) = b.scan(&[position(1_000_000, 1)], |_| {});
    assert_eq!(status.jack_error_nm[0], moved);
}

#[test]
fn test_final_limit_is_active_while_held_and_acknowledgeable_after_its_edge() {
    let mut b = Bench::new(0.0);
    b.scan(&[], |_| {});
    let held = |img: &mut InputImage| img.limits[0] = LimitSwitches::FINAL_POS;
    let (status, _) = b.scan(&[], held);
    assert_eq!(status.mode, Mode::Fault);
    assert!(status.latched_interlocks.contains(Interlocks::FINAL_LIMIT));
    assert!(status.active_interlocks.contains(Interlocks::FINAL_LIMIT));
    // Still held, no new edge: active shows the switch.
    let (status, _) = b.scan(&[], held);
    assert!(status.active_interlocks.contains(Interlocks::FINAL_LIMIT));
    // The acknowledge §3 recommends: latched & !active, plus FINAL_LIMIT if latched.
    let mask = (status.latched_interlocks & !status.active_interlocks)
        | (status.latched_interlocks & Interlocks::FINAL_LIMIT);
    let (status, acks) = b.scan(
        &[SrcMessage::FaultAck(FaultAck {
            interlock_mask: mask,
        })],
        held,
    );
    assert_eq!(acks[0].result, Ok(()));
    assert_eq!(status.mode, Mode::Off);
    assert!(status.latched_interlocks.is_empty());
    // Acknowledging it in the scan of a new edge is refused (issue 8).
    b.scan(&[], |_| {});
    let (_, acks) = b.scan(
        &[SrcMessage::FaultAck(FaultAck {
            interlock_mask: Interlocks::FINAL_LIMIT,
        })],
        held,
    );
    assert_eq!(acks[0].result, Err(ErrorCode::InterlockActive));
}

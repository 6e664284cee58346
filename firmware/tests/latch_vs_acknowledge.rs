//! A safety trip and a fault acknowledge in the same scan (issue 8): no ordering of edges,
//! acknowledges and frames within one scan may lose a latch.
//!
//! The first test is the reproducer found by the protocol model, byte for byte; the property
//! test draws (trip condition × mode × acknowledge timing and mask × frame order) and checks,
//! through the public API only (input image in, output image and status frame out), that the
//! scan of the trip is in the safe state with the bit latched and mode fault, and that no
//! acknowledge before or in that scan clears it.

mod common;

use common::{decode_tx, is_safe};
use firmware::controller::Controller;
use firmware::image::{
    Drives, InputImage, LimitSwitches, ADC_CHANNELS, ADC_FAULT_CODE, DRIVES, LIMIT_AXES,
};
use firmware::interlocks::Interlocks;
use firmware::mode::Mode;
use firmware::protocol::{
    AscMessage, ErrorCode, FaultAck, FeedCone, Message, PositionCommand, RotationCommand,
    SrcMessage,
};
use firmware::settings::Settings;
use proptest::prelude::*;

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

/// The healthy image of the reproducer: ADC 0, limits 0, drives ready, e-stop closed, home on.
fn healthy(now_us: u32) -> InputImage {
    let mut img = InputImage::failsafe(now_us);
    img.adc_raw = [0; ADC_CHANNELS];
    img.limits = [LimitSwitches::empty(); LIMIT_AXES];
    img.drive_ready = Drives::all();
    img.estop_ok = true;
    img.rotation_home = true;
    img
}

#[test]
fn test_reproducer_final_limit_edge_with_ack_in_the_same_scan_is_latched() {
    let mut c = Controller::new(Settings::default()).unwrap();
    let now = |k: u32| 5_000 + 20_000 * k;
    let elevation = |seq: u16| {
        let mut v = heapless::Vec::<u8, 256>::new();
        AscMessage::Elevation {
            elevation_udeg: 45_000_000,
        }
        .encode_into(seq, &mut v)
        .unwrap();
        v
    };
    // Scan 1: position command seq 100 (x 1 mm, y −2 mm, z 36.55 mm, feed 2), elevation seq 8.
    let mut img = healthy(now(1));
    img.src_rx
        .extend_from_slice(&hex(
            "00 03 01 64 04 40 42 0F 08 80 7B E1 FF C0 C6 2D 02 02 01 01 01 03 AC 97 00",
        ))
        .unwrap();
    img.asc_rx
        .extend_from_slice(&hex("00 03 20 08 07 40 A5 AE 02 B9 B4 00"))
        .unwrap();
    c.step(&img);
    // Scan 2: mode standby (seq 101); scan 3: mode auto (seq 102).
    for (k, frame, asc_seq) in [
        (2, "00 03 02 65 04 01 12 09 00", 9),
        (3, "00 03 02 66 02 03 02 70 00", 10),
    ] {
        let mut img = healthy(now(k));
        img.src_rx.extend_from_slice(&hex(frame)).unwrap();
        img.asc_rx = elevation(asc_seq);
        c.step(&img);
    }
    assert_eq!(c.mode(), Mode::Auto);
    // Scan 4: the position command again, seq 103.
    let mut img = healthy(now(4));
    SrcMessage::Position(PositionCommand {
        x_nm: 1_000_000,
        y_nm: -2_000_000,
        z_nm: 36_554_432,
        rotation: RotationCommand::Feed(FeedCone::new(2).unwrap()),
    })
    .encode_into(103, &mut img.src_rx)
    .unwrap();
    img.asc_rx = elevation(11);
    let out = c.step(&img).clone();
    assert!(!is_safe(&out), "driving before the trip");
    // Scan 5: the x jack's positive final limit trips, and an acknowledge of everything
    // (seq 104) arrives in the same scan.
    let mut img = healthy(now(5));
    img.limits[0] = LimitSwitches::FINAL_POS;
    img.src_rx
        .extend_from_slice(&hex("00 03 03 68 07 FF FF FF FF D9 E2 00"))
        .unwrap();
    let out = c.step(&img).clone();
    assert!(is_safe(&out), "safe state in the scan of the trip: {out:?}");
    assert_eq!(c.mode(), Mode::Fault);
    assert!(c.interlocks().latched().contains(Interlocks::FINAL_LIMIT));
    let (status, acks) = decode_tx(&out);
    assert_eq!(status.mode, Mode::Fault);
    assert!(status.latched_interlocks.contains(Interlocks::FINAL_LIMIT));
    assert_eq!(acks.len(), 1);
    assert_eq!(acks[0].acked_seq, 104);
    assert_eq!(acks[0].result, Err(ErrorCode::InterlockActive));
    // The next scan (switch still tripped): the same acknowledge now clears the edge latch,
    // and the directional inhibit keeps the jack off the switch.
    let mut img = healthy(now(6));
    img.limits[0] = LimitSwitches::FINAL_POS;
    SrcMessage::FaultAck(FaultAck::ALL)
        .encode_into(105, &mut img.src_rx)
        .unwrap();
    let out = c.step(&img).clone();
    assert_eq!(decode_tx(&out).1[0].result, Ok(()));
    assert_eq!(c.mode(), Mode::Off);
    assert!(c.interlocks().latched().is_empty());
}

/// A safety condition the property test injects.
#[derive(Clone, Copy, Debug)]
enum Trip {
    /// A final-limit switch of axis `axis` (0-5 jacks, 6 rotation) on the + or − side.
    FinalLimit { axis: usize, positive: bool },
    /// The e-stop loop opens.
    EStop,
    /// Drive `drive` (0-7) drops its ready signal.
    DriveReadyLost { drive: usize },
    /// ADC channel `channel` (0-6) answers the fault code.
    TransducerFault { channel: usize },
}

impl Trip {
    fn bit(self) -> Interlocks {
        match self {
            Trip::FinalLimit { .. } => Interlocks::FINAL_LIMIT,
            Trip::EStop => Interlocks::ESTOP,
            Trip::DriveReadyLost { .. } => Interlocks::DRIVE_FAULT,
            Trip::TransducerFault { .. } => Interlocks::XDCR_FAULT,
        }
    }

    /// Whether the condition is a trip in `mode` (drive-ready is not watched in off).
    fn trips_in(self, mode: Mode) -> bool {
        !matches!((self, mode), (Trip::DriveReadyLost { .. }, Mode::Off))
    }

    fn apply(self, img: &mut InputImage) {
        match self {
            Trip::FinalLimit { axis, positive } => {
                img.limits[axis] = if positive {
                    LimitSwitches::FINAL_POS
                } else {
                    LimitSwitches::FINAL_NEG
                }
            }
            Trip::EStop => img.estop_ok = false,
            Trip::DriveReadyLost { drive } => {
                img.drive_ready &= !Drives::from_bits_retain(1 << drive)
            }
            Trip::TransducerFault { channel } => img.adc_raw[channel] = ADC_FAULT_CODE,
        }
    }
}

fn trip() -> impl Strategy<Value = Trip> {
    prop_oneof![
        (0..LIMIT_AXES, any::<bool>())
            .prop_map(|(axis, positive)| Trip::FinalLimit { axis, positive }),
        Just(Trip::EStop),
        (0..DRIVES).prop_map(|drive| Trip::DriveReadyLost { drive }),
        (0..ADC_CHANNELS).prop_map(|channel| Trip::TransducerFault { channel }),
    ]
}

fn mode() -> impl Strategy<Value = Mode> {
    prop_oneof![
        Just(Mode::Off),
        Just(Mode::Standby),
        Just(Mode::Manual),
        Just(Mode::Auto)
    ]
}

/// The SRC and ASC side of the property test: numbered frames into the image.
struct Peer {
    src_seq: u16,
    asc_seq: u16,
}

impl Peer {
    fn send(&mut self, img: &mut InputImage, m: SrcMessage) {
        m.encode_into(self.src_seq, &mut img.src_rx).unwrap();
        self.src_seq = self.src_seq.wrapping_add(1);
    }

    fn elevation(&mut self, img: &mut InputImage) {
        AscMessage::Elevation {
            elevation_udeg: 45_000_000,
        }
        .encode_into(self.asc_seq, &mut img.asc_rx)
        .unwrap();
        self.asc_seq = self.asc_seq.wrapping_add(1);
    }
}

fn position() -> SrcMessage {
    SrcMessage::Position(PositionCommand {
        x_nm: 200_000,
        y_nm: -300_000,
        z_nm: 100_000,
        rotation: RotationCommand::Feed(FeedCone::new(1).unwrap()),
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(600))]

    /// `ack_scan`: −1 the scan before the trip, 0 the scan of the trip, +1 the scan after;
    /// `ack_first`: the acknowledge before or after the scan's position command in the bytes;
    /// `mask_all`: acknowledge everything, or exactly the tripped bit.
    #[test]
    fn prop_safe_state_in_the_scan_of_the_trip_whatever_the_acknowledge(
        trip in trip(),
        at_mode in mode(),
        ack_scan in -1i32..=1,
        ack_first in any::<bool>(),
        mask_all in any::<bool>(),
        cause_persists in any::<bool>(),
    ) {
        let mut c = Controller::new(Settings::default()).unwrap();
        let mut peer = Peer { src_seq: 100, asc_seq: 7 };
        let mut k = 0u32;
        let mut scan = |c: &mut Controller, edit: &mut dyn FnMut(&mut InputImage, &mut Peer)| {
            k += 1;
            let mut img = healthy(5_000 + 20_000 * k);
            peer.elevation(&mut img);
            edit(&mut img, &mut peer);
            c.step(&img).clone()
        };
        // Reach the mode: a command, then standby and the wanted mode.
        scan(&mut c, &mut |img, p| p.send(img, position()));
        if at_mode != Mode::Off {
            scan(&mut c, &mut |img, p| p.send(img, SrcMessage::ModeRequest(Mode::Standby)));
            if at_mode != Mode::Standby {
                scan(&mut c, &mut |img, p| p.send(img, SrcMessage::ModeRequest(at_mode)));
            }
        }
        prop_assert_eq!(c.mode(), at_mode);
        let mask = if mask_all { FaultAck::ALL.interlock_mask } else { trip.bit() };
        let ack = move |img: &mut InputImage, p: &mut Peer, with_ack: bool| {
            if with_ack && ack_first {
                p.send(img, SrcMessage::FaultAck(FaultAck { interlock_mask: mask }));
            }
            p.send(img, position());
            if with_ack && !ack_first {
                p.send(img, SrcMessage::FaultAck(FaultAck { interlock_mask: mask }));
            }
        };
        // The scan before the trip.
        scan(&mut c, &mut |img, p| ack(img, p, ack_scan == -1));
        // The scan of the trip.
        let out = scan(&mut c, &mut |img, p| {
            trip.apply(img);
            ack(img, p, ack_scan == 0);
        });
        if !trip.trips_in(at_mode) {
            prop_assert!(c.interlocks().latched().is_empty());
            return Ok(());
        }
        prop_assert!(is_safe(&out), "{:?} in {:?}: outputs {:?}", trip, at_mode, out);
        prop_assert_eq!(c.mode(), Mode::Fault);
        prop_assert!(c.interlocks().latched().contains(trip.bit()));
        let (status, acks) = decode_tx(&out);
        prop_assert_eq!(status.mode, Mode::Fault);
        prop_assert!(status.latched_interlocks.contains(trip.bit()));
        if ack_scan == 0 {
            prop_assert_eq!(acks.len(), 1);
            prop_assert_eq!(acks[0].result, Err(ErrorCode::InterlockActive));
        }
        // The scan after: the cause persists or is gone; an acknowledge clears the latch only
        // when the cause is gone, or (final limit, edge-latched) from this scan on.
        let out = scan(&mut c, &mut |img, p| {
            if cause_persists {
                trip.apply(img);
            }
            ack(img, p, ack_scan == 1);
        });
        let clears = ack_scan == 1 && (!cause_persists || matches!(trip, Trip::FinalLimit { .. }));
        if clears {
            prop_assert!(c.interlocks().latched().is_empty());
            prop_assert_eq!(c.mode(), Mode::Off);
        } else {
            prop_assert!(c.interlocks().latched().contains(trip.bit()));
            prop_assert_eq!(c.mode(), Mode::Fault);
        }
        prop_assert!(is_safe(&out), "off or fault: safe");
    }
}

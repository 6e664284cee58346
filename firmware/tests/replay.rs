//! Host replay of the target self-test's vectors (`firmware/vectors/*.bin`): the same recorded
//! input images through the same `Controller::step`, every output image compared bit for bit.
//! The target does the same under QEMU (`cargo qemu`); together they show that the target
//! computes exactly what the host does.
//!
//! A failure here after an intended change of the controller's behaviour means the vectors are
//! stale: re-record them with `cargo run -p srp-tests --example record_vectors`.

use firmware::controller::Controller;
use firmware::image::{Drives, InputImage, OutputImage};
use firmware::replay::{self, NoMeter, OutputField, ReplayFailure, ScanLogic, VectorReader};
use firmware::settings::Settings;

const STARTUP_TRACK: &[u8] = include_bytes!("../vectors/startup_track.bin");
const FAULT_ACK: &[u8] = include_bytes!("../vectors/fault_ack.bin");
const WORST_CASE: &[u8] = include_bytes!("../vectors/worst_case.bin");

struct Logic(Controller);

impl ScanLogic for Logic {
    fn scan(&mut self, input: &InputImage) -> &OutputImage {
        self.0.step(input)
    }
}

fn fresh() -> Logic {
    Logic(Controller::new(Settings::default()).expect("default settings are valid"))
}

fn replay_file(bytes: &[u8]) -> u32 {
    let announced = VectorReader::new(bytes).expect("vector header").scans();
    match replay::run(&mut fresh(), bytes, &mut NoMeter) {
        Ok(scans) => {
            assert_eq!(scans, u32::from(announced));
            scans
        }
        Err(e) => panic!("replay failed: {e:?} (stale vectors? see this file's docs)"),
    }
}

#[test]
fn test_startup_track_replays_bit_for_bit() {
    assert!(replay_file(STARTUP_TRACK) >= 200);
}

#[test]
fn test_fault_ack_replays_bit_for_bit() {
    assert!(replay_file(FAULT_ACK) >= 200);
}

#[test]
fn test_worst_case_replays_bit_for_bit() {
    assert!(replay_file(WORST_CASE) >= 700);
}

/// The worst-case vector holds what its docs (tests/examples/record_vectors.rs) claim: every
/// interlock bit but `TARGET_CLAMPED` active in some status, an accepted acknowledgement of
/// every acknowledged message type, and a refusal with every error code of the SRC link
/// (15 and 16 are the elevation link's and the encoder's; 70: a bad setting, Kp).
#[test]
fn test_worst_case_covers_every_ack_and_interlock() {
    use firmware::interlocks::Interlocks;
    use firmware::protocol::{SrdcDecoder, SrdcMessage, DEFAULT_RESYNC_AFTER_US};
    use std::collections::BTreeSet;
    let mut r = VectorReader::new(WORST_CASE).unwrap();
    let mut dec = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
    let mut seen = Interlocks::empty();
    let mut accepted = BTreeSet::new();
    let mut refused = BTreeSet::new();
    while let Some((input, out)) = r.next_scan().unwrap() {
        let mut rest: &[u8] = &out.src_tx;
        while !rest.is_empty() {
            let (used, m) = dec.push_bytes(rest, input.now_us);
            rest = &rest[used..];
            match m {
                Some(Ok(rx)) => match rx.message {
                    SrdcMessage::Status(s) => seen |= s.active_interlocks,
                    SrdcMessage::Ack(a) => match a.result {
                        Ok(()) => {
                            accepted.insert(a.acked_type);
                        }
                        Err(e) => {
                            refused.insert(e.code());
                        }
                    },
                },
                Some(Err(e)) => panic!("the controller sent a bad frame: {e:?}"),
                None => {}
            }
        }
    }
    let want = Interlocks::all().difference(Interlocks::TARGET_CLAMPED);
    assert_eq!(seen & want, want, "interlocks seen: {seen:?}");
    let types: BTreeSet<u8> = [0x02, 0x03, 0x04, 0x10, 0x11, 0x12, 0x30, 0x31, 0x32].into();
    assert_eq!(accepted, types, "accepted acks");
    let codes: BTreeSet<u8> = (1..=14).chain(17..=22).chain([32, 33, 34, 70]).collect();
    assert_eq!(refused, codes, "refusal codes");
}

/// Per-file counts of what the outputs show.
#[derive(Default)]
struct Coverage {
    /// Scans with all six jacks enabled and driven.
    all_six_driven: u32,
    /// Scans in the safe state (all DAC words 0, nothing enabled) after the first driven scan.
    safe_after_motion: u32,
    /// Scans with motion again after such a safe stretch.
    driven_after_safe: u32,
    /// Scans that sent bytes to the SRC.
    with_status: u32,
    /// Scans whose rotation drives were not just the preload pair (the axis moved).
    rotation_driven: u32,
}

fn coverage(bytes: &[u8]) -> Coverage {
    let mut c = Coverage::default();
    let mut r = VectorReader::new(bytes).unwrap();
    let mut moved = false;
    while let Some((_, out)) = r.next_scan().unwrap() {
        let driven = out.dac_words[..6].iter().filter(|w| **w != 0).count();
        if driven == 6 && out.enables.contains(Drives::JACKS) {
            c.all_six_driven += 1;
        }
        if driven > 0 && !out.enables.is_empty() {
            if c.safe_after_motion > 0 {
                c.driven_after_safe += 1;
            }
            moved = true;
        }
        if moved && out.enables.is_empty() && out.dac_words == [0; 8] {
            c.safe_after_motion += 1;
        }
        if !out.src_tx.is_empty() {
            c.with_status += 1;
        }
        let (a, b) = (i32::from(out.dac_words[6]), i32::from(out.dac_words[7]));
        if (a + b).abs() > 1000 {
            c.rotation_driven += 1;
        }
    }
    c
}

/// The vectors exercise what they claim: all six jacks and the rotation driven while
/// tracking, status frames in every scan, and (fault_ack) the safe state during the fault and
/// motion again after the acknowledge.
#[test]
fn test_vectors_cover_motion_fault_and_status() {
    let track = coverage(STARTUP_TRACK);
    assert!(
        track.all_six_driven > 10,
        "all six jacks driven in {} scans",
        track.all_six_driven
    );
    assert!(
        track.rotation_driven > 10,
        "rotation driven in {} scans",
        track.rotation_driven
    );
    assert_eq!(track.with_status, 400, "status every scan");
    let fault = coverage(FAULT_ACK);
    assert!(
        fault.safe_after_motion > 10,
        "safe state in {} scans",
        fault.safe_after_motion
    );
    assert!(
        fault.driven_after_safe > 10,
        "moving again in {} scans",
        fault.driven_after_safe
    );
    assert_eq!(fault.with_status, 250, "status every scan");
}

/// A wrong output in any scan is reported with that scan and field: the check can fail.
#[test]
fn test_a_corrupted_output_is_caught() {
    struct Flip {
        inner: Logic,
        scan: u32,
        out: OutputImage,
    }
    impl ScanLogic for Flip {
        fn scan(&mut self, input: &InputImage) -> &OutputImage {
            self.out = self.inner.scan(input).clone();
            if self.scan == 123 {
                self.out.dac_words[2] ^= 1;
            }
            self.scan += 1;
            &self.out
        }
    }
    let mut logic = Flip {
        inner: fresh(),
        scan: 0,
        out: OutputImage::safe(),
    };
    match replay::run(&mut logic, STARTUP_TRACK, &mut NoMeter) {
        Err(ReplayFailure::Mismatch { scan, mismatch }) => {
            assert_eq!(scan, 123);
            assert_eq!(mismatch.field, OutputField::DacWord(2));
        }
        other => panic!("expected a mismatch in scan 123, got {other:?}"),
    }
}

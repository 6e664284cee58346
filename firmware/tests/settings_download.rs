//! The settings download (PROTOCOL.md §10): a downloaded set behaves exactly as a controller
//! built with it, a download is refused outside `off`, and every refusal has its own code and
//! changes nothing.

mod common;

use common::Bench;
use firmware::protocol::{
    ErrorCode, Mode, SettingsMessage, SrcMessage, StatusFlags, SETTINGS_CHUNK_WORDS,
    TYPE_MODE_REQUEST, TYPE_SETTINGS_COMMIT,
};
use firmware::settings::download::download_messages;
use firmware::settings::wire::{settings_crc, to_words, SETTINGS_WORDS};
use firmware::settings::{Settings, SettingsError};
use firmware::table::TablePoint;
use firmware::units::{DegreesPerSecond, Metres, PerSecond};

/// The defaults with another gain and deadband: a set whose effect shows in the outputs.
fn custom() -> Settings {
    let mut s = Settings::default();
    s.position_loop.kp_per_s = PerSecond::lit("4");
    s.deadband.start_m = Metres::lit("0.00004");
    s.deadband.stop_m = Metres::lit("0.00001");
    s
}

/// A step of 0.3 mm in z in auto, 60 scans: the DAC words of every scan.
fn step_response(b: &mut Bench) -> Vec<[i16; 8]> {
    b.go_auto();
    (0..60)
        .map(|_| {
            b.track(1, 45.0, 0.0, 0.0, 0.0003, 1);
            b.out.dac_words
        })
        .collect()
}

/// Sends one settings message, one scan; its acknowledgement.
fn send(b: &mut Bench, m: SettingsMessage) -> Result<(), ErrorCode> {
    b.settings_message(m)
}

fn chunk(first_index: u16, words: &[i32]) -> SettingsMessage {
    let mut v = heapless::Vec::new();
    for w in words {
        v.push(*w).unwrap();
    }
    SettingsMessage::Chunk {
        first_index,
        words: v,
    }
}

/// Begin and every chunk of `words`, each accepted.
fn send_words(b: &mut Bench, words: &[i32; SETTINGS_WORDS]) {
    let crc = settings_crc(words);
    assert_eq!(send(b, SettingsMessage::Begin { crc }), Ok(()));
    for (k, c) in words.chunks(SETTINGS_CHUNK_WORDS).enumerate() {
        let first = (k * SETTINGS_CHUNK_WORDS) as u16;
        assert_eq!(send(b, chunk(first, c)), Ok(()));
    }
}

#[test]
fn a_downloaded_set_behaves_as_a_controller_built_with_it() {
    let mut built = Bench::new(custom());
    let mut downloaded = Bench::new(Settings::default());
    downloaded.download_settings(&custom());
    assert_eq!(downloaded.settings(), custom());
    assert!(downloaded
        .st()
        .flags
        .contains(StatusFlags::SETTINGS_DOWNLOADED));
    // the download took scans of its own: start both from the same clock (the built one has
    // not scanned yet, so the jump is no watchdog gap)
    built.img.now_us = downloaded.img.now_us;
    let a = step_response(&mut built);
    let b = step_response(&mut downloaded);
    assert!(!built.st().flags.contains(StatusFlags::SETTINGS_DOWNLOADED));
    assert_eq!(a, b, "same settings, same outputs");
    let mut default = Bench::new(Settings::default());
    default.img.now_us = downloaded.img.now_us;
    let d = step_response(&mut default);
    assert_ne!(d, b, "the gain of 4 1/s is not the default's 10");
}

/// The same for the rotation's settings: a set with a lower rotation speed limit moves the
/// ring (the feed change of `step_response`, feed 2 → 1) as a controller built with it does,
/// so the commit takes the rotation's derived gains too (`cargo mutants` found no test that
/// would see them kept from before).
#[test]
fn a_downloaded_rotation_set_moves_the_ring_as_a_controller_built_with_it() {
    let mut slow = Settings::default();
    slow.rotation.speed_limit_deg_per_s = DegreesPerSecond::lit("0.5");
    assert_eq!(slow.validate(), Ok(()));
    let mut built = Bench::new(slow);
    let mut downloaded = Bench::new(Settings::default());
    downloaded.download_settings(&slow);
    assert_eq!(downloaded.settings(), slow);
    built.img.now_us = downloaded.img.now_us;
    let a = step_response(&mut built);
    let b = step_response(&mut downloaded);
    assert_eq!(a, b, "same settings, same outputs");
    let mut default = Bench::new(Settings::default());
    default.img.now_us = downloaded.img.now_us;
    let d = step_response(&mut default);
    let rotation = |w: &[[i16; 8]]| w.iter().map(|x| (x[6], x[7])).collect::<Vec<_>>();
    assert_ne!(
        rotation(&d),
        rotation(&b),
        "0.5 deg/s is not the default's limit"
    );
}

#[test]
fn a_commit_outside_off_is_refused_and_changes_nothing() {
    let mut b = Bench::new(Settings::default());
    b.track(5, 45.0, 0.0, 0.0, 0.0, 1);
    b.request_mode(Mode::Standby);
    send_words(&mut b, &to_words(&custom()));
    assert_eq!(
        send(&mut b, SettingsMessage::Commit),
        Err(ErrorCode::NotAllowedInMode)
    );
    assert_eq!(b.settings(), Settings::default());
    assert!(b.st().flags.contains(StatusFlags::SETTINGS_LOADING));
    // the download is kept: back in off, the same commit goes through
    b.request_mode(Mode::Off);
    assert_eq!(send(&mut b, SettingsMessage::Commit), Ok(()));
    assert_eq!(b.settings(), custom());
    assert!(!b.st().flags.contains(StatusFlags::SETTINGS_LOADING));
}

#[test]
fn each_download_error_has_its_code_and_changes_nothing() {
    let words = to_words(&custom());
    let mut b = Bench::new(Settings::default());
    // before a begin
    assert_eq!(
        send(&mut b, chunk(0, &words[..8])),
        Err(ErrorCode::SettingsNotBegun)
    );
    assert_eq!(
        send(&mut b, SettingsMessage::Commit),
        Err(ErrorCode::SettingsNotBegun)
    );
    // out of order, beyond the last word, early commit
    let crc = settings_crc(&words);
    assert_eq!(send(&mut b, SettingsMessage::Begin { crc }), Ok(()));
    assert_eq!(
        send(&mut b, chunk(8, &words[8..16])),
        Err(ErrorCode::SettingsChunkOutOfOrder)
    );
    assert_eq!(send(&mut b, chunk(0, &words[..8])), Ok(()));
    assert_eq!(
        send(&mut b, SettingsMessage::Commit),
        Err(ErrorCode::SettingsIncomplete)
    );
    let last = SETTINGS_WORDS / 8 * 8;
    for r in (8..last).step_by(8) {
        assert_eq!(send(&mut b, chunk(r as u16, &words[r..r + 8])), Ok(()));
    }
    // one word past the last
    let past = [1i32; SETTINGS_WORDS % 8 + 1];
    assert_eq!(
        send(&mut b, chunk(last as u16, &past)),
        Err(ErrorCode::SettingsChunkBeyondCount)
    );
    assert_eq!(send(&mut b, chunk(last as u16, &words[last..])), Ok(()));
    assert_eq!(b.settings(), Settings::default(), "nothing applied yet");
    assert_eq!(send(&mut b, SettingsMessage::Commit), Ok(()));
    assert_eq!(b.settings(), custom());

    // a wrong CRC ends the download
    let mut b = Bench::new(Settings::default());
    assert_eq!(
        send(&mut b, SettingsMessage::Begin { crc: crc ^ 1 }),
        Ok(())
    );
    for (k, c) in words.chunks(SETTINGS_CHUNK_WORDS).enumerate() {
        assert_eq!(send(&mut b, chunk((k * 8) as u16, c)), Ok(()));
    }
    assert_eq!(
        send(&mut b, SettingsMessage::Commit),
        Err(ErrorCode::SettingsCrcMismatch)
    );
    assert_eq!(
        send(&mut b, SettingsMessage::Commit),
        Err(ErrorCode::SettingsNotBegun)
    );
    assert_eq!(b.settings(), Settings::default());
}

#[test]
fn a_bad_setting_is_refused_with_its_own_code() {
    let cases: [(usize, i32, SettingsError); 4] = [
        (8, 0, SettingsError::Kp),
        // the scan period is the board's: a download cannot change it
        (11, 10_000, SettingsError::ScanPeriod),
        (22, 70_000, SettingsError::StuckScans),
        (36, 0, SettingsError::RotationKp),
    ];
    for (i, v, e) in cases {
        let mut b = Bench::new(Settings::default());
        let mut words = to_words(&custom());
        words[i] = v;
        send_words(&mut b, &words);
        let r = send(&mut b, SettingsMessage::Commit);
        assert_eq!(r, Err(ErrorCode::InvalidSetting(e)), "word {i} = {v}");
        assert_eq!(
            ErrorCode::from_code(r.unwrap_err().code()),
            Some(ErrorCode::InvalidSetting(e))
        );
        assert_eq!(r.unwrap_err().code(), 64 + e as u8);
        assert_eq!(b.settings(), Settings::default(), "word {i}");
        assert!(!b.st().flags.contains(StatusFlags::SETTINGS_DOWNLOADED));
    }
}

#[test]
fn travel_limits_that_no_longer_hold_the_active_table_are_refused() {
    let mut b = Bench::new(Settings::default());
    let table: Vec<TablePoint> = [0, 45, 90]
        .iter()
        .map(|&e| TablePoint {
            elevation_udeg: e * 1_000_000,
            y_nm: 0,
            z_nm: 50_000_000,
        })
        .collect();
    b.download(&table);
    let mut s = Settings::default();
    s.travel.z.max_m = Metres::lit("0.04");
    send_words(&mut b, &to_words(&s));
    assert_eq!(
        send(&mut b, SettingsMessage::Commit),
        Err(ErrorCode::TableOffsetOutsideTravel)
    );
    assert_eq!(b.settings(), Settings::default());
    s.travel.z.max_m = Metres::lit("0.06");
    b.download_settings(&s);
    assert_eq!(b.settings(), s);
    // Limits that contain those in force hold the table without a look at its points; limits
    // inside them are checked point by point again (against the table, not the defaults).
    let mut wider = s;
    wider.travel.z.max_m = Metres::lit("0.08");
    b.download_settings(&wider);
    assert_eq!(b.settings(), wider);
    let mut narrower = wider;
    narrower.travel.z.max_m = Metres::lit("0.045");
    send_words(&mut b, &to_words(&narrower));
    assert_eq!(
        send(&mut b, SettingsMessage::Commit),
        Err(ErrorCode::TableOffsetOutsideTravel)
    );
    assert_eq!(b.settings(), wider);
}

#[test]
fn the_messages_of_a_download_cover_every_word_once() {
    let msgs: Vec<SettingsMessage> = download_messages(&custom()).collect();
    assert!(matches!(msgs.first(), Some(SettingsMessage::Begin { .. })));
    assert!(matches!(msgs.last(), Some(SettingsMessage::Commit)));
    let mut words = Vec::new();
    for m in &msgs[1..msgs.len() - 1] {
        let SettingsMessage::Chunk {
            first_index,
            words: w,
        } = m
        else {
            panic!("{m:?}");
        };
        assert_eq!(usize::from(*first_index), words.len());
        words.extend_from_slice(w);
    }
    assert_eq!(words, to_words(&custom()).to_vec());
}

#[test]
fn a_changed_elevation_config_restarts_the_tracker_and_an_unchanged_one_keeps_it() {
    // An unchanged tracker config keeps the estimate across the commit (no new sample comes
    // during the download's nine scans, well inside the 250 ms stale time)...
    let mut b = Bench::new(Settings::default());
    b.track(5, 45.0, 0.0, 0.0, 0.0, 1);
    assert!(b.st().flags.contains(StatusFlags::ELEVATION_VALID));
    b.download_settings(&custom());
    assert!(b.st().flags.contains(StatusFlags::ELEVATION_VALID));
    // ...a changed one starts a new tracker: no estimate until the next samples.
    let mut b = Bench::new(Settings::default());
    b.track(5, 45.0, 0.0, 0.0, 0.0, 1);
    let mut s = custom();
    s.elevation.stale_after_us = 300_000;
    b.download_settings(&s);
    assert!(!b.st().flags.contains(StatusFlags::ELEVATION_VALID));
    assert_eq!(b.settings(), s);
}

/// Begin and chunks of `s` accepted, then its commit sent (in off) and scanned; the commit's
/// seq.
fn commit_validated(b: &mut Bench, s: &Settings) -> u16 {
    send_words(b, &to_words(s));
    let seq = b.send(SrcMessage::Settings(SettingsMessage::Commit));
    b.scan();
    seq
}

/// §10: a commit that passes its checks is answered in the next scan, and the new set is in
/// force from that scan's link step; its own scan still runs on the old set and reports the
/// download as loading. (Answering in the commit's scan fails the first assertion.)
#[test]
fn a_validated_commit_is_answered_and_applied_in_the_next_scan() {
    let mut b = Bench::new(Settings::default());
    let seq = commit_validated(&mut b, &custom());
    assert!(
        b.acks.is_empty(),
        "no answer in the commit's scan: {:?}",
        b.acks
    );
    assert_eq!(b.settings(), Settings::default());
    let flags = b.st().flags;
    assert!(flags.contains(StatusFlags::SETTINGS_LOADING));
    assert!(!flags.contains(StatusFlags::SETTINGS_DOWNLOADED));
    b.scan();
    assert_eq!(b.acks.len(), 1);
    assert_eq!(
        (b.acks[0].acked_seq, b.acks[0].acked_type, b.acks[0].result),
        (seq, TYPE_SETTINGS_COMMIT, Ok(()))
    );
    assert_eq!(b.settings(), custom());
    let flags = b.st().flags;
    assert!(!flags.contains(StatusFlags::SETTINGS_LOADING));
    assert!(flags.contains(StatusFlags::SETTINGS_DOWNLOADED));
}

/// §10: a frame after a validated commit in the same scan is handled after the commit
/// completed: a mode request leaving off finds the new set in force, and the answers come in
/// frame order. (Completing only at the next scan's link step refuses the commit in standby.)
#[test]
fn a_frame_after_a_validated_commit_in_its_scan_follows_the_applied_set() {
    let mut b = Bench::new(Settings::default());
    b.track(5, 45.0, 0.0, 0.0, 0.0, 1);
    send_words(&mut b, &to_words(&custom()));
    let commit = b.send(SrcMessage::Settings(SettingsMessage::Commit));
    let request = b.send(SrcMessage::ModeRequest(Mode::Standby));
    b.scan();
    let answers: Vec<_> = b
        .acks
        .iter()
        .map(|a| (a.acked_seq, a.acked_type, a.result))
        .collect();
    assert_eq!(
        answers,
        [
            (commit, TYPE_SETTINGS_COMMIT, Ok(())),
            (request, TYPE_MODE_REQUEST, Ok(()))
        ]
    );
    assert_eq!(b.settings(), custom());
    assert_eq!(b.c.mode(), Mode::Standby);
}

/// §10: a validated commit still needs off when it completes: an interlock that forces fault
/// in the commit's own scan refuses it (`NotAllowedInMode`), the old set stays in force and the
/// download is over. (Without the check the set is applied in fault.)
#[test]
fn a_commit_completing_outside_off_is_refused_and_changes_nothing() {
    let mut b = Bench::new(Settings::default());
    b.track(5, 45.0, 0.0, 0.0, 0.0, 1);
    send_words(&mut b, &to_words(&custom()));
    b.img.estop_ok = false;
    let seq = b.send(SrcMessage::Settings(SettingsMessage::Commit));
    b.scan();
    assert_eq!(b.c.mode(), Mode::Fault);
    assert!(b.acks.is_empty());
    b.img.estop_ok = true;
    b.scan();
    assert_eq!(b.acks.len(), 1);
    assert_eq!(
        (b.acks[0].acked_seq, b.acks[0].result),
        (seq, Err(ErrorCode::NotAllowedInMode))
    );
    assert_eq!(b.settings(), Settings::default());
    let flags = b.st().flags;
    assert!(!flags.contains(StatusFlags::SETTINGS_LOADING));
    assert!(!flags.contains(StatusFlags::SETTINGS_DOWNLOADED));
}

//! The table's velocity feed-forward and the struts' lean, through the controller: in auto on
//! a moving elevation each jack is driven at its target's own speed (the P loop only corrects),
//! with gain 0 it is the article's pure P loop behind the deadband, and downloaded strut
//! lengths move every jack of an axis by the lean.

mod common;

use common::Bench;
use firmware::image::JACKS;
use firmware::protocol::{Mode, SrcMessage, TableChunk, TableMessage, CHUNK_POINTS};
use firmware::settings::Settings;
use firmware::table::{table_crc, TablePoint};
use firmware::units::{Metres, Ratio};

/// y = 100 µm/deg · el, z = −50 µm/deg · el, one point per degree.
fn sloped_table() -> Vec<TablePoint> {
    (0..=90)
        .map(|e| TablePoint {
            elevation_udeg: e * 1_000_000,
            y_nm: e * 100_000,
            z_nm: -e * 50_000,
        })
        .collect()
}

const RATE_DEG_PER_S: f64 = 0.25;
const EL0_DEG: f64 = 30.0;

/// A controller with `settings` in auto on the sloped table at 30°.
fn auto_on_sloped_table(settings: Settings) -> Bench {
    let mut b = Bench::new(settings);
    b.scans(2);
    b.download(&sloped_table());
    b.elevation(EL0_DEG);
    b.scan();
    b.go_auto();
    assert_eq!(b.st().mode, Mode::Auto);
    b
}

/// Scan `k` of the ramp: the elevation at 0.25 deg/s (20 Hz samples), the position command
/// at 50 Hz.
fn ramp_scan(b: &mut Bench, k: usize) {
    if k.is_multiple_of(5) || k % 5 == 2 {
        b.elevation(EL0_DEG + RATE_DEG_PER_S * k as f64 * 0.02);
    }
    b.position(0.0, 0.0, 0.0, 2);
    b.scan();
}

/// The ramp for `run_s`; the largest |target − measured| of every jack over the last
/// `measure_s`, and how many times each jack started in that time.
fn ramp(settings: Settings, run_s: f64, measure_s: f64) -> ([f64; JACKS], [u32; JACKS]) {
    let mut b = auto_on_sloped_table(settings);
    let scans = (run_s / 0.02).round() as usize;
    let from = scans - (measure_s / 0.02).round() as usize;
    let (mut worst, mut starts) = ([0.0f64; JACKS], [0u32; JACKS]);
    let mut was_moving = [false; JACKS];
    for k in 0..scans {
        ramp_scan(&mut b, k);
        for (i, j) in b.c.jacks().iter().enumerate() {
            if k >= from {
                worst[i] = worst[i].max(j.error_m().to_f64().abs());
                starts[i] += u32::from(j.moving() && !was_moving[i]);
            }
            was_moving[i] = j.moving();
        }
    }
    (worst, starts)
}

#[test]
fn feed_forward_drives_each_jack_at_its_targets_speed() {
    let mut b = auto_on_sloped_table(Settings::default());
    for k in 0..250 {
        ramp_scan(&mut b, k);
    }
    // 100 µm/deg × 0.25 deg/s = 25 µm/s on y, −12.5 µm/s on z, none on x
    let ff: Vec<f64> =
        b.c.jacks()
            .iter()
            .map(|j| j.feed_forward_m_per_s.to_f64())
            .collect();
    let want = [0.0, 25e-6, 25e-6, -12.5e-6, -12.5e-6, -12.5e-6];
    for (i, (got, w)) in ff.iter().zip(want).enumerate() {
        assert!(
            (got - w).abs() < 0.02 * 25e-6,
            "jack {i}: feed-forward {got} m/s, want {w}"
        );
    }
}

#[test]
fn with_feed_forward_the_jacks_follow_without_lag_or_restarts() {
    let (worst, starts) = ramp(Settings::default(), 30.0, 20.0);
    for i in 1..JACKS {
        assert!(worst[i] < 2e-6, "jack {i}: error {} µm", worst[i] * 1e6);
        assert_eq!(starts[i], 0, "jack {i} keeps moving while its target does");
    }
}

#[test]
fn without_feed_forward_the_deadband_lets_the_error_grow_to_its_start() {
    let mut s = Settings::default();
    s.feed_forward.gain = Ratio::ZERO;
    let (worst, starts) = ramp(s, 30.0, 20.0);
    // the pure P loop stops inside the stop threshold and restarts at the start (8 µm)
    let start = s.deadband.start_m.to_f64();
    assert!(worst[1] > 0.75 * start, "y1: {} µm", worst[1] * 1e6);
    assert!(starts[1] >= 5, "y1 restarts: {}", starts[1]);
}

#[test]
fn downloaded_strut_lengths_add_the_lean_to_every_jack_of_an_axis() {
    let mut s = Settings::default();
    s.geometry.strut_lengths_m = [Metres::lit("1.5"), Metres::lit("1.8"), Metres::lit("1.5")];
    let mut b = Bench::new(Settings::default());
    b.scans(2);
    b.download_settings(&s);
    b.elevation(EL0_DEG);
    b.scan();
    b.go_auto();
    // flat (zero) table: the target is the command, y = 36 mm
    b.track(5, EL0_DEG, 0.0, 0.036, 0.0, 2);
    let t: Vec<f64> = b.c.jacks().iter().map(|j| j.target_m.to_f64()).collect();
    let lean = |l: f64, along: f64, a: f64| ((l + along).powi(2) + a * a).sqrt() - l - along;
    let want = [
        lean(1.5, 0.0, 0.036),
        0.036,
        0.036,
        lean(1.5, 0.0, 0.036),
        lean(1.5, 0.0, 0.036),
        lean(1.5, 0.0, 0.036),
    ];
    for (i, (got, w)) in t.iter().zip(want).enumerate() {
        assert!((got - w).abs() < 0.2e-6, "jack {i}: {got} vs {w}");
    }
    assert!(t[0] > 4e-4, "the x strut leans 0.43 mm: {}", t[0]);
}

/// A table message in the scan of a ramp: the position command and the table frame `m`
/// (acknowledged, `Ok` or refused as `want_ok` says).
fn ramp_scan_with(b: &mut Bench, k: usize, m: TableMessage, want_ok: bool) {
    b.send(SrcMessage::Table(m));
    ramp_scan(b, k);
    assert_eq!(b.ack().is_ok(), want_ok, "scan {k}: {:?}", b.ack());
}

/// The feed-forward looks one second ahead in the active table. A new table uploading
/// during a pass is not active until its commit, so its begin, its chunks and a refused
/// early commit leave every scan's feed-forward and drive outputs bit for bit those of a
/// pass without them; the commit's own scan uses neither table's speed (its offsets are
/// the old table's, the look-ahead would be the new one's) and the next scans the new
/// table's.
#[test]
fn a_table_upload_during_a_pass_changes_the_feed_forward_only_from_its_commit() {
    let mut quiet = auto_on_sloped_table(Settings::default());
    let mut busy = auto_on_sloped_table(Settings::default());
    // the new table twice as steep: 50 µm/s on y once active
    let steeper: Vec<TablePoint> = sloped_table()
        .iter()
        .map(|p| TablePoint {
            y_nm: 2 * p.y_nm,
            z_nm: 2 * p.z_nm,
            ..*p
        })
        .collect();
    let chunks: Vec<TableMessage> = steeper
        .chunks(CHUNK_POINTS)
        .enumerate()
        .map(|(n, c)| {
            TableMessage::Chunk(TableChunk {
                first_index: (n * CHUNK_POINTS) as u16,
                points: c.iter().copied().collect(),
            })
        })
        .collect();
    assert!(chunks.len() >= 2, "the upload spans several scans");
    let ff = |b: &Bench| -> Vec<i32> {
        b.c.jacks()
            .iter()
            .map(|j| j.feed_forward_m_per_s.to_bits())
            .collect()
    };
    let mut k = 0;
    for _ in 0..100 {
        ramp_scan(&mut quiet, k);
        ramp_scan(&mut busy, k);
        k += 1;
    }
    let (last, early) = chunks.split_last().unwrap();
    let mut uploading = vec![(
        TableMessage::Begin {
            point_count: steeper.len() as u16,
            table_crc: table_crc(&steeper),
        },
        true,
    )];
    uploading.extend(early.iter().map(|c| (c.clone(), true)));
    uploading.push((TableMessage::Commit, false));
    for (m, want_ok) in uploading {
        ramp_scan(&mut quiet, k);
        ramp_scan_with(&mut busy, k, m, want_ok);
        assert_eq!(ff(&busy), ff(&quiet), "scan {k}: feed-forward");
        assert_eq!(busy.out.dac_words, quiet.out.dac_words, "scan {k}: drives");
        assert!(ff(&busy)[1] > 0, "scan {k}: y is tracking the ramp");
        k += 1;
    }
    ramp_scan_with(&mut busy, k, last.clone(), true);
    ramp_scan_with(&mut busy, k + 1, TableMessage::Commit, true);
    assert_eq!(
        ff(&busy),
        vec![0; JACKS],
        "the commit's scan: neither table's speed"
    );
    for n in k + 2..k + 10 {
        ramp_scan(&mut busy, n);
    }
    let y = busy.c.jacks()[1].feed_forward_m_per_s.to_f64();
    assert!((y - 50e-6).abs() < 1e-6, "y on the steeper table: {y} m/s");
}

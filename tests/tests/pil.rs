//! HIL vs PIL: the same short pass, once with this host's controller in the loop and once with
//! the release `srdc` image under QEMU, gives the same DAC words, pin outputs, status and
//! acknowledgement frames scan for scan. The one difference allowed is the measured execution
//! time: the status's `exec_min_us`, `exec_max_us` and `exec_mean_us` carry the HIL's simulated
//! 200 µs on one side and the target's own SysTick measurement on the other (it feeds only the
//! cycle statistics and the overrun check, which neither side trips).
//!
//! The pass (700 scans, 14 s): table download and auto mode, the rise starting at 5 s, a feed
//! change 1 → 2 at scan 300, and a watchdog reset of the board at scan 450 (the watchdog's
//! timeout is below the scan period for one scan: the relay opens, the board reboots 100 ms
//! later and the SRC downloads the table again; on the PIL side the target really resets and
//! boots).
//!
//! It needs the target image (`cargo fw`) and `qemu-system-arm`; without them it says so and
//! passes, unless `SRP_REQUIRE_PIL=1` (as `.ci/run` sets), which makes their absence a failure.
//! `SRP_PIL_ELF` names another image.

use std::path::PathBuf;

use firmware::interlocks::Interlocks;
use firmware::protocol::{Received, Rejected, SrdcDecoder, SrdcMessage, DEFAULT_RESYNC_AFTER_US};
use hal_mock::hil::{table_from_plant, Hil, HilConfig, Target};
use hal_mock::pil::{process::which, srdc_messages, PilConfig, PilTarget};
use hal_mock::profile::PassProfile;
use hal_mock::scenario::track::{FEED_START, FEED_TOP};
use hal_mock::scenario::Options;

const SCANS: usize = 700;
const FEED_CHANGE_AT: usize = 300;
const WATCHDOG_TRIP_AT: usize = 450;

/// What one scan wrote, as the plant, the SRC and the report see it.
#[derive(Debug)]
struct ScanRecord {
    scan: u64,
    dac_words: [i16; 8],
    enables: u8,
    brakes_released: u8,
    messages: Vec<Result<Received<SrdcMessage>, Rejected>>,
    mode: firmware::protocol::Mode,
    interlocks: (Interlocks, Interlocks),
}

fn elf() -> Option<PathBuf> {
    let required = std::env::var_os("SRP_REQUIRE_PIL").is_some_and(|v| v == "1");
    let elf = std::env::var_os("SRP_PIL_ELF")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../target/thumbv7em-none-eabihf/release/srdc")
        });
    let missing = if !elf.is_file() {
        Some(format!("no target image at {} (cargo fw)", elf.display()))
    } else if which("qemu-system-arm").is_none() {
        Some("no qemu-system-arm on PATH".to_string())
    } else {
        None
    };
    match missing {
        None => Some(elf),
        Some(why) if required => panic!("SRP_REQUIRE_PIL=1 but {why}"),
        Some(why) => {
            eprintln!("HIL vs PIL skipped: {why}");
            None
        }
    }
}

/// The short pass, with the scans on `target` or on the host's controller.
fn run(target: Option<Box<dyn Target>>) -> (Vec<ScanRecord>, Hil) {
    let opts = Options::default();
    let profile = PassProfile::TRACK;
    let mut plant = opts.plant().expect("plant");
    plant
        .set_inputs(plant_sim::assembly::AssemblyInputs {
            elevation_deg: profile.elevation_deg(0.0),
            ..Default::default()
        })
        .expect("inputs");
    plant.place_at_best_focus();
    plant.place_rotation_deg(opts.settings.rotation.feeds_deg[0].to_f64());
    let table = table_from_plant(&plant, &opts.settings);
    let config = HilConfig::tracking(opts.settings, Some(table), FEED_START);
    let mut hil =
        Hil::new(plant, config, Box::new(move |t| profile.elevation_deg(t))).expect("hil");
    if let Some(t) = target {
        hil.set_target(t);
    }
    let watchdog_timeout_us = hil.harness.borrow().watchdog_timeout_us;
    let mut decoder = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
    let mut records = Vec::new();
    let mut reboots = 0;
    for k in 0..SCANS {
        if k == FEED_CHANGE_AT {
            let mut c = hil.src.command();
            c.rotation = Hil::feed_command(FEED_TOP);
            hil.src.set_command(c);
        }
        // The watchdog times out once: for one scan its timeout is below the scan period.
        if k == WATCHDOG_TRIP_AT {
            hil.harness.borrow_mut().watchdog_timeout_us = 10_000;
        }
        if k == WATCHDOG_TRIP_AT + 1 {
            hil.harness.borrow_mut().watchdog_timeout_us = watchdog_timeout_us;
        }
        let before = hil.scans();
        hil.step().expect("step");
        if hil.scans() == before {
            continue; // the board is booting: no scan ran
        }
        if hil.reboots() != reboots {
            // A fresh controller numbers its frames from the start again.
            reboots = hil.reboots();
            decoder = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
        }
        let report = *hil.last_report().expect("a scan ran");
        let h = hil.harness.borrow();
        let record = ScanRecord {
            scan: hil.scans(),
            dac_words: h.dac_words,
            enables: h.enables,
            brakes_released: h.brakes_released,
            messages: srdc_messages(&mut decoder, hil.last_src_tx(), report.start_us),
            mode: hil.mode(),
            interlocks: hil.interlocks(),
        };
        drop(h);
        records.push(record);
    }
    (records, hil)
}

/// The message with the measured execution time replaced by `like`'s.
fn exec_time_aside(
    m: &Result<Received<SrdcMessage>, Rejected>,
    like: &Result<Received<SrdcMessage>, Rejected>,
) -> Result<Received<SrdcMessage>, Rejected> {
    match (m, like) {
        (
            Ok(Received {
                seq,
                message: SrdcMessage::Status(s),
            }),
            Ok(Received {
                message: SrdcMessage::Status(l),
                ..
            }),
        ) => {
            let mut s = *s;
            s.exec_min_us = l.exec_min_us;
            s.exec_max_us = l.exec_max_us;
            s.exec_mean_us = l.exec_mean_us;
            Ok(Received {
                seq: *seq,
                message: SrdcMessage::Status(s),
            })
        }
        _ => m.clone(),
    }
}

#[test]
fn hil_and_pil_write_the_same_outputs_scan_for_scan() {
    let Some(elf) = elf() else { return };
    let (hil, hil_end) = run(None);
    let target = PilTarget::start(PilConfig::new(elf)).expect("the target boots");
    let (pil, mut pil_end) = run(Some(Box::new(target)));
    let figures = pil_end.finish_target().expect("the target ends cleanly");

    assert!(hil.len() >= 500, "{} scans", hil.len());
    assert_eq!(hil.len(), pil.len(), "scans run");
    let mut exec_differs = 0;
    for (h, p) in hil.iter().zip(&pil) {
        let k = h.scan;
        assert_eq!(h.scan, p.scan);
        assert_eq!(h.dac_words, p.dac_words, "DAC words, scan {k}");
        assert_eq!(
            (h.enables, h.brakes_released),
            (p.enables, p.brakes_released),
            "enables and brakes, scan {k}"
        );
        assert_eq!(h.mode, p.mode, "mode, scan {k}");
        assert_eq!(h.interlocks, p.interlocks, "interlocks, scan {k}");
        assert_eq!(h.messages.len(), p.messages.len(), "frames sent, scan {k}");
        for (hm, pm) in h.messages.iter().zip(&p.messages) {
            assert!(hm.is_ok(), "HIL frame decodes, scan {k}: {hm:?}");
            let aside = exec_time_aside(pm, hm);
            exec_differs += usize::from(&aside != pm);
            assert_eq!(hm, &aside, "status and acknowledgements, scan {k}");
        }
    }
    // The pass did what it should on both sides: auto mode, motion, the reset and recovery.
    let last = pil.last().unwrap();
    assert_eq!(
        last.mode,
        firmware::protocol::Mode::Auto,
        "auto again after the reset"
    );
    assert!(pil.iter().any(|r| r.dac_words[1] != 0), "the y jacks moved");
    assert!(
        pil.iter().any(|r| r.dac_words[6] != 0),
        "the rotation drives moved"
    );
    assert_eq!(pil_end.reboots(), 1);
    assert_eq!(hil_end.reboots(), 1);
    // The difference allowed is really there: the target measures its own time.
    assert!(
        exec_differs > 0,
        "the target's exec time equals the HIL's 200 µs?"
    );
    // Same outputs, same plant.
    assert_eq!(
        hil_end.plant.jack_positions_m(),
        pil_end.plant.jack_positions_m()
    );
    let fig = |k: &str| {
        figures
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| panic!("no figure {k}"))
    };
    assert_eq!(fig("target_restarts"), 1);
    let max = fig("instructions_per_scan_max").as_u64().unwrap();
    // Executed instructions of a whole scan (twice the band of before the meter's calibration
    // was fixed, which counted half: scripts/budgets.sh).
    assert!((2_000..40_000).contains(&max), "{max} instructions");
}

//! Model-based protocol test of the SRDC controller (issue 8, part 3).
//!
//! A reference model of the protocol, written from `firmware/PROTOCOL.md` and the module docs
//! of `firmware::interlocks` and `firmware::mode` (`model.rs`), runs beside the real
//! `Controller::step`, driven through its public API only, under a long random stream of
//! valid, damaged, replayed, duplicated and reordered frames on both links, table downloads
//! good and bad, mode requests, jogs, fault acknowledges and input-image faults (`traffic.rs`,
//! `plant.rs`). Every scan the controller's status, acknowledgements and outputs are checked
//! against the model, and a twin controller that gets every refused frame replaced by another
//! refused frame must stay identical (`harness.rs`).
//!
//! `cargo test -p firmware --test protocol_model` runs a short, seeded run (a few seconds);
//! `scripts/protocol-model.sh` runs the long one (≥ 10⁷ frames, the `#[ignore]`d test
//! `long_run` with `PROTOCOL_MODEL_FRAMES`), see PROTOCOL.md "Conformance".

mod findings;
mod harness;
mod model;
mod plant;
mod traffic;
mod wire;

use std::time::Instant;

use harness::{run, Outcome};
use model::{Stats, FINDINGS};

/// The listed findings (`model::FINDINGS`, reproducers in `findings.rs`) that a run counts
/// instead of failing on; every other violation fails. `PROTOCOL_MODEL_STRICT=1` tolerates
/// none. Remove a tag here once its reproducer passes.
fn tolerated() -> &'static [&'static str] {
    if std::env::var("PROTOCOL_MODEL_STRICT").is_ok_and(|v| v == "1") {
        &[]
    } else {
        &["[F2]"]
    }
}

fn report(o: &Outcome) -> String {
    match &o.violation {
        None => String::new(),
        Some(v) => format!(
            "seed {} scan {}:\n  {}\n--- last scans ---\n{}",
            v.seed,
            v.scan,
            v.what.join("\n  "),
            v.context
        ),
    }
}

fn print_findings(f: &std::collections::BTreeMap<&'static str, u64>) {
    for (tag, what) in FINDINGS {
        println!(
            "listed finding {tag} in {} scans: {what}",
            f.get(tag).copied().unwrap_or(0)
        );
    }
}

fn print_stats(s: &Stats) {
    println!(
        "scans {}, SRC frames {}, elevation frames {}",
        s.scans, s.src_frames, s.asc_frames
    );
    println!("SRC outcomes (type, code) → count: {:?}", s.src_codes);
    println!("elevation outcomes code → count: {:?}", s.asc_codes);
    println!("scans by mode (0 off .. 4 fault): {:?}", s.modes);
    println!("latches by bit: {:?}", s.trips);
    println!(
        "tables activated {}, acks dropped for room {}",
        s.tables_activated, s.acks_dropped
    );
    println!("choices the model adopted: {:?}", s.choices);
}

/// Short run: every scan of a few seeds agrees with the model and the twin, and the run reached
/// everything it claims to check.
#[test]
fn test_controller_conforms_to_the_protocol_model() {
    let mut total = Stats::default();
    let mut findings = std::collections::BTreeMap::new();
    for seed in 1..=8 {
        let o = run(seed, 5_000, tolerated());
        assert!(o.violation.is_none(), "{}", report(&o));
        assert!(!o.panicked);
        assert_eq!(o.twin_scans, 5_000, "the twin kept up");
        total.merge(&o.stats);
        for (k, v) in o.findings {
            *findings.entry(k).or_default() += v;
        }
    }
    print_stats(&total);
    print_findings(&findings);
    let seen = |code: u8| total.src_codes.keys().any(|&(_, c)| c == code);
    for code in (0..=14).chain([17, 32, 33, 34]) {
        assert!(seen(code), "no SRC frame answered with code {code}");
    }
    for code in [0, 1, 2, 4, 5, 7, 15] {
        assert!(
            total.asc_codes.contains_key(&code),
            "no elevation frame with code {code}"
        );
    }
    for m in 0..=4u8 {
        assert!(
            total.modes.get(&m).copied().unwrap_or(0) > 0,
            "never in mode {m}"
        );
    }
    for b in [0u8, 1, 2, 3, 7, 8] {
        assert!(
            total.trips.contains_key(&b),
            "interlock bit {b} never tripped"
        );
    }
    assert!(total.tables_activated > 0 && total.acks_dropped > 0);
}

/// Two runs of one seed agree bit for bit.
#[test]
fn test_two_identical_runs_agree_bit_for_bit() {
    let a = run(7, 1_500, tolerated());
    let b = run(7, 1_500, tolerated());
    assert!(a.violation.is_none(), "{}", report(&a));
    assert_eq!(a.digest, b.digest);
    assert_eq!(a.stats.src_codes, b.stats.src_codes);
    assert_ne!(
        run(8, 1_500, tolerated()).digest,
        a.digest,
        "the seed matters"
    );
}

/// The long run: `PROTOCOL_MODEL_FRAMES` frames (default 10⁷) over as many seeds as it takes,
/// `PROTOCOL_MODEL_SCANS` scans per seed (default 20 000, 400 s of controller time),
/// `PROTOCOL_MODEL_THREADS` threads (default 1). Prints frames/s, violations and panics.
#[test]
#[ignore = "long; run by scripts/protocol-model.sh"]
fn long_run() {
    let env = |k: &str, d: u64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let target = env("PROTOCOL_MODEL_FRAMES", 10_000_000);
    let per_seed = env("PROTOCOL_MODEL_SCANS", 20_000);
    let threads = env("PROTOCOL_MODEL_THREADS", 1).max(1);
    let first_seed = env("PROTOCOL_MODEL_SEED", 1_000);
    let t0 = Instant::now();
    let next = std::sync::atomic::AtomicU64::new(first_seed);
    let frames = std::sync::atomic::AtomicU64::new(0);
    let results = std::sync::Mutex::new((
        Stats::default(),
        Vec::new(),
        0u64,
        0u64,
        0u64,
        std::collections::BTreeMap::new(),
    ));
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                if frames.load(std::sync::atomic::Ordering::Relaxed) >= target {
                    break;
                }
                let seed = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let o = run(seed, per_seed, tolerated());
                frames.fetch_add(
                    o.stats.src_frames + o.stats.asc_frames,
                    std::sync::atomic::Ordering::Relaxed,
                );
                let mut r = results.lock().unwrap_or_else(|e| e.into_inner());
                r.0.merge(&o.stats);
                r.2 += 1;
                r.3 += u64::from(o.panicked);
                r.4 += o.twin_scans;
                for (k, v) in &o.findings {
                    *r.5.entry(*k).or_default() += v;
                }
                if o.violation.is_some() {
                    r.1.push(report(&o));
                }
            });
        }
    });
    let wall = t0.elapsed().as_secs_f64();
    let (stats, violations, seeds, panics, twin_scans, findings) =
        results.into_inner().unwrap_or_else(|e| e.into_inner());
    let n = stats.src_frames + stats.asc_frames;
    print_stats(&stats);
    println!("twin compared in {twin_scans} of {} scans", stats.scans);
    print_findings(&findings);
    println!(
        "PROTOCOL MODEL: {n} frames ({} SRC + {} elevation) in {} scans over {seeds} seeds, \
         {wall:.1} s wall on {threads} thread(s): {:.0} frames/s; violations {}, panics {panics}",
        stats.src_frames,
        stats.asc_frames,
        stats.scans,
        n as f64 / wall,
        violations.len()
    );
    for v in violations.iter().take(5) {
        println!("VIOLATION {v}");
    }
    assert!(violations.is_empty() && panics == 0);
}

//! One seeded run: the real `Controller::step` (public API only), the model beside it, and a
//! twin controller.
//!
//! Every scan:
//! 1. the cabinet makes the input image and the traffic fills both links;
//! 2. controller A steps; its transmission is decoded with the public `SrdcDecoder` (every
//!    frame must decode, the status first, the SRDC's own sequence numbers consecutive);
//! 3. the model checks the transmission and the outputs (see `model.rs`);
//! 4. twin controller B gets the same image, except that every frame A refused is replaced by a
//!    *different* frame refused at the same stage (same sequence effect, same count). "A
//!    refused frame changes nothing" then means A and B stay identical: outputs, status, and
//!    every acknowledgement but those of the replaced frames. This reaches the state the model
//!    does not predict (targets, jogs, rotation, loop state);
//! 5. the outputs go into a digest (two runs of a seed must agree bit for bit) and to the plant.
//!
//! A run stops at its first violation and reports the scan with the bytes of the last scans.

use std::fmt::Write as _;
use std::panic::{catch_unwind, AssertUnwindSafe};

use firmware::controller::Controller;
use firmware::image::{InputImage, OutputImage};
use firmware::protocol::{Ack, SrdcDecoder, SrdcMessage, Status, DEFAULT_RESYNC_AFTER_US};
use firmware::settings::Settings;

use crate::model::{FrameFate, Model, Observed, Stats, Violations, CODEC_REFUSAL, FINDINGS};
use crate::plant::Cabinet;
use crate::traffic::Traffic;

/// The first violation of a run.
#[derive(Debug)]
pub struct Violation {
    /// The run's seed.
    pub seed: u64,
    /// Scan index (0-based) in the run.
    pub scan: u64,
    /// What disagreed.
    pub what: Vec<String>,
    /// The last scans' inputs and the controller's answer.
    pub context: String,
}

/// What a run found.
#[derive(Debug, Default)]
pub struct Outcome {
    /// Counters of the model.
    pub stats: Stats,
    /// The first violation, if any.
    pub violation: Option<Violation>,
    /// The controller panicked.
    pub panicked: bool,
    /// FNV-1a over every output image (DAC, enables, brakes, watchdog, transmission).
    pub digest: u64,
    /// Scans the twin controller was compared in.
    pub twin_scans: u64,
    /// Scans that showed a listed finding (`model::FINDINGS`), by tag.
    pub findings: std::collections::BTreeMap<&'static str, u64>,
}

/// The SRC's view of one transmission.
struct Decoded {
    status: Status,
    acks: Vec<Ack>,
}

/// Decodes one scan's transmission; `next_seq` is the SRDC's next frame number.
fn decode(
    d: &mut SrdcDecoder,
    out: &OutputImage,
    now: u32,
    next_seq: &mut Option<u16>,
    v: &mut Violations,
) -> Option<Decoded> {
    let mut status = None;
    let mut acks = Vec::new();
    for (i, &b) in out.src_tx.iter().enumerate() {
        match d.push(b, now) {
            None => {}
            Some(Err(e)) => v.push(format!("transmission: frame refused by SrdcDecoder: {e:?}")),
            Some(Ok(rx)) => {
                if let Some(s) = *next_seq {
                    if rx.seq != s {
                        v.push(format!("transmission: SRDC seq {} after {}", rx.seq, s));
                    }
                }
                *next_seq = Some(rx.seq.wrapping_add(1));
                match rx.message {
                    SrdcMessage::Status(s) if status.is_none() && acks.is_empty() => {
                        status = Some(s)
                    }
                    SrdcMessage::Status(_) => v.push("transmission: a second status".into()),
                    SrdcMessage::Ack(a) if status.is_some() => acks.push(a),
                    SrdcMessage::Ack(_) => v.push("transmission: an ack before the status".into()),
                }
            }
        }
        if i + 1 == out.src_tx.len() && b != 0 {
            v.push("transmission: does not end with a delimiter".into());
        }
    }
    match status {
        Some(status) => Some(Decoded { status, acks }),
        None => {
            v.push("transmission: no status this scan".into());
            None
        }
    }
}

fn fnv(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h ^= u64::from(b);
        *h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
}

fn digest_output(h: &mut u64, out: &OutputImage) {
    for w in out.dac_words {
        fnv(h, &w.to_le_bytes());
    }
    fnv(
        h,
        &[
            out.enables.bits(),
            out.brakes_released.bits(),
            u8::from(out.feed_watchdog),
        ],
    );
    fnv(h, &out.src_tx);
}

/// Twin B's link bytes: every frame whole, refused ones replaced. `None` if they do not fit.
fn twin_stream(fates: &[FrameFate]) -> Option<heapless::Vec<u8, { firmware::image::LINK_BYTES }>> {
    let mut v = heapless::Vec::new();
    for f in fates {
        v.push(0).ok()?;
        v.extend_from_slice(f.substitute.as_deref().unwrap_or(&f.bytes))
            .ok()?;
        v.push(0).ok()?;
    }
    Some(v)
}

fn hex(b: &[u8]) -> String {
    b.iter()
        .map(|x| format!("{x:02X}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The limit switches tripped, by axis: `-` for none, else their names.
fn limits(img: &InputImage) -> String {
    let names = img.limits.map(|l| {
        if l.is_empty() {
            "-".to_string()
        } else {
            l.iter_names().map(|(n, _)| n).collect::<Vec<_>>().join("|")
        }
    });
    names.join(" ")
}

fn summary(img: &InputImage) -> String {
    format!(
        "now_us {} last_exec_us {} adc {:?} limits [{}] drive_ready {:?} estop_ok {} home {} \
         output_fault {}\n    src_rx [{}]\n    asc_rx [{}]",
        img.now_us,
        img.last_exec_us,
        img.adc_raw,
        limits(img),
        img.drive_ready,
        img.estop_ok,
        img.rotation_home,
        img.output_fault,
        hex(&img.src_rx),
        hex(&img.asc_rx)
    )
}

/// The listed finding a violation message belongs to, if any.
fn finding_of(msg: &str) -> Option<&'static str> {
    FINDINGS.iter().map(|f| f.0).find(|t| msg.starts_with(t))
}

/// Runs `scans` scans of seed `seed`. A scan whose every violation is one of the `tolerated`
/// findings is counted under them and the run goes on; any other violation ends it.
pub fn run(seed: u64, scans: u64, tolerated: &[&str]) -> Outcome {
    run_recording(seed, scans, tolerated, None)
}

/// [`run`], keeping every input image of controller A in `record`.
pub fn run_recording(
    seed: u64,
    scans: u64,
    tolerated: &[&str],
    mut record: Option<&mut Vec<InputImage>>,
) -> Outcome {
    let settings = Settings::default();
    let mut a = Controller::new(settings).expect("default settings are valid");
    let mut b = Controller::new(settings).expect("default settings are valid");
    let mut model = Model::new();
    let mut cabinet = Cabinet::new(seed);
    let mut traffic = Traffic::new(seed);
    let mut dec_a = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
    let mut dec_b = SrdcDecoder::new(DEFAULT_RESYNC_AFTER_US);
    let (mut seq_a, mut seq_b) = (None, None);
    let mut outcome = Outcome {
        digest: 0xCBF2_9CE4_8422_2325,
        ..Outcome::default()
    };
    let mut last_status: Option<Status> = None;
    let mut recent: Vec<String> = Vec::new();
    let mut twin_on = true;

    for k in 0..scans {
        let (mut img, physics_may) = cabinet.next_image(k == 0);
        if k > 0 {
            // The first scan is quiet: the model learns the built-in table from its status.
            let src = traffic.src_bytes(last_status.as_ref());
            let asc = traffic.asc_bytes(img.now_us);
            img.src_rx
                .extend_from_slice(&src)
                .expect("within LINK_BYTES");
            img.asc_rx
                .extend_from_slice(&asc)
                .expect("within LINK_BYTES");
        }
        if let Some(r) = record.as_deref_mut() {
            r.push(img.clone());
        }
        let mut v = Violations::new();
        let out_a = match catch_unwind(AssertUnwindSafe(|| a.step(&img).clone())) {
            Ok(o) => o,
            Err(_) => {
                outcome.panicked = true;
                v.push("Controller::step panicked".into());
                outcome.violation = Some(Violation {
                    seed,
                    scan: k,
                    what: v,
                    context: summary(&img),
                });
                break;
            }
        };
        digest_output(&mut outcome.digest, &out_a);
        let Some(rx) = decode(&mut dec_a, &out_a, img.now_us, &mut seq_a, &mut v) else {
            outcome.violation = Some(Violation {
                seed,
                scan: k,
                what: v,
                context: summary(&img),
            });
            break;
        };
        if a.status() != rx.status {
            v.push("Controller::status() differs from the status frame sent".into());
        }
        let obs = Observed {
            status: &rx.status,
            acks: &rx.acks,
            out: &out_a,
        };
        let (src_fates, asc_fates) = model.scan(&img, physics_may, &obs, &mut v);

        if twin_on {
            match (twin_stream(&src_fates), twin_stream(&asc_fates)) {
                (Some(src), Some(asc)) => {
                    let mut img_b = img.clone();
                    img_b.src_rx = src;
                    img_b.asc_rx = asc;
                    match catch_unwind(AssertUnwindSafe(|| b.step(&img_b).clone())) {
                        Ok(out_b) => {
                            let mut vb = Violations::new();
                            if let Some(rb) =
                                decode(&mut dec_b, &out_b, img.now_us, &mut seq_b, &mut vb)
                            {
                                compare_twin(&out_a, &rx, &out_b, &rb, &src_fates, &mut v);
                            }
                            v.extend(vb.into_iter().map(|s| format!("twin: {s}")));
                            outcome.twin_scans += 1;
                        }
                        Err(_) => {
                            outcome.panicked = true;
                            v.push("twin Controller::step panicked".into());
                        }
                    }
                }
                _ => twin_on = false,
            }
        }

        let mut line = String::new();
        let _ = write!(
            line,
            "scan {k} (plant faults allow {physics_may:#x}): {}\n    -> status {:?}\n    -> acks {:?}\n    -> dac {:?} enables {:?} \
             brakes {:?}",
            summary(&img),
            rx.status,
            rx.acks,
            out_a.dac_words,
            out_a.enables,
            out_a.brakes_released
        );
        recent.push(line);
        if recent.len() > 4 {
            recent.remove(0);
        }
        let known: Vec<_> = v.iter().map(|m| finding_of(m)).collect();
        if !v.is_empty()
            && known
                .iter()
                .all(|k| k.is_some_and(|t| tolerated.contains(&t)))
        {
            let mut tags: Vec<_> = known.into_iter().flatten().collect();
            tags.dedup();
            for t in tags {
                *outcome.findings.entry(t).or_default() += 1;
            }
            v.clear();
        }
        if !v.is_empty() {
            outcome.violation = Some(Violation {
                seed,
                scan: k,
                what: v,
                context: recent.join("\n"),
            });
            break;
        }
        cabinet.apply(&out_a);
        last_status = Some(rx.status);
    }
    outcome.stats = model.stats;
    outcome
}

/// A and B after the same scan: identical but for the acknowledgements of replaced frames.
fn compare_twin(
    out_a: &OutputImage,
    ra: &Decoded,
    out_b: &OutputImage,
    rb: &Decoded,
    fates: &[FrameFate],
    v: &mut Violations,
) {
    if out_a.dac_words != out_b.dac_words
        || out_a.enables != out_b.enables
        || out_a.brakes_released != out_b.brakes_released
        || out_a.feed_watchdog != out_b.feed_watchdog
    {
        v.push(format!(
            "twin: outputs differ after replacing refused frames: dac {:?} vs {:?}, enables \
             {:?} vs {:?}, brakes {:?} vs {:?}",
            out_a.dac_words,
            out_b.dac_words,
            out_a.enables,
            out_b.enables,
            out_a.brakes_released,
            out_b.brakes_released
        ));
    }
    if ra.status != rb.status {
        v.push(format!(
            "twin: status differs after replacing refused frames:\n    A {:?}\n    B {:?}",
            ra.status, rb.status
        ));
    }
    if ra.acks.len() != rb.acks.len() {
        v.push(format!("twin: {} acks vs {}", ra.acks.len(), rb.acks.len()));
        return;
    }
    let replaced: Vec<Option<bool>> = fates
        .iter()
        .filter(|f| f.acked)
        .map(|f| {
            f.substitute
                .as_ref()
                .map(|s| s.as_slice() == CODEC_REFUSAL.as_slice())
        })
        .collect();
    for (i, (x, y)) in ra.acks.iter().zip(&rb.acks).enumerate() {
        let ok = match replaced.get(i).copied().flatten() {
            None => x == y,
            // A codec refusal is answered with seq 0, type 0; a controller refusal keeps seq.
            Some(true) => y.acked_seq == 0 && y.acked_type == 0 && y.result.is_err(),
            Some(false) => y.acked_seq == x.acked_seq && y.result.is_err(),
        };
        if !ok {
            v.push(format!("twin: ack {i}: A {x:?}, B {y:?}"));
        }
    }
}

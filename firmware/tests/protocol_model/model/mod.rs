//! The reference model: the SRDC's protocol behaviour as `firmware/PROTOCOL.md` and the module
//! docs of `firmware::interlocks` and `firmware::mode` state it, written from those texts and
//! not from the controller's code. Settings are the documented defaults (`Settings::default()`).
//!
//! Each scan the model takes the input image, runs the receiver's two stages (§2) over every
//! frame that ends in the scan, applies the accepted ones in order, and then checks the
//! controller's transmission and output image against what it predicts.
//!
//! Where the spec fixes a value, the model predicts it exactly. Where it leaves a choice open
//! (physics the spec gives no formula for, a rounding band, an ambiguity of the text) the model
//! has a *must* and a *may* set: the controller's value has to lie between them, and the model
//! adopts it from then on. Every such adoption is counted by class ([`Stats::choices`]), so a
//! report shows how often the model was exact.

mod checks;
mod codec;
mod inputs;
mod requests;
mod spec;

use std::collections::BTreeMap;

use firmware::image::{InputImage, LimitSwitches, OutputImage};
use firmware::protocol::{Ack, Mode, Status};

use crate::wire;

pub use codec::CODEC_REFUSAL;
use codec::{Command, SeqGuard};
use requests::{Download, SettingsDownload, Table};
use spec::*;
pub use spec::{bit, JACK_AXIS, TRAVEL_NM};

// ---- Observations ---------------------------------------------------------------------------

/// What the controller sent and wrote in one scan.
pub struct Observed<'a> {
    /// The decoded status frame.
    pub status: &'a Status,
    /// The decoded acknowledgements, in order.
    pub acks: &'a [Ack],
    /// The output image.
    pub out: &'a OutputImage,
}

fn ack_code(a: &Ack) -> u8 {
    match a.result {
        Ok(()) => 0,
        Err(e) => e.code(),
    }
}

/// One predicted acknowledgement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PredictedAck {
    /// `acked_seq`.
    pub seq: u16,
    /// `acked_type`.
    pub msg_type: u8,
    /// 0 or the error code.
    pub code: u8,
}

/// How a frame fared, for the twin controller of the harness: a refused frame is replaced
/// there by another refused frame with the same effect on the counters and the sequence.
#[derive(Clone, Debug)]
pub struct FrameFate {
    /// The frame's bytes between its delimiters.
    pub bytes: Vec<u8>,
    /// For a refused frame: the bytes (between delimiters) of a different frame that the
    /// controller, in the same state, refuses at the same stage with the same sequence effect.
    pub substitute: Option<Vec<u8>>,
    /// The frame is answered by an acknowledgement (all but an accepted position command).
    pub acked: bool,
}

/// Counters of what the run exercised and how often the model had to adopt a choice.
#[derive(Clone, Debug, Default)]
pub struct Stats {
    /// SRC frames (non-empty, between delimiters).
    pub src_frames: u64,
    /// Elevation frames.
    pub asc_frames: u64,
    /// Scans.
    pub scans: u64,
    /// SRC outcomes by (type, code); type 0 for frames refused before the header is trusted.
    pub src_codes: BTreeMap<(u8, u8), u64>,
    /// Elevation outcomes by code.
    pub asc_codes: BTreeMap<u8, u64>,
    /// Scans by mode at the end of the scan.
    pub modes: BTreeMap<u8, u64>,
    /// Latches by bit.
    pub trips: BTreeMap<u8, u64>,
    /// Adopted choices by class (and what the controller chose).
    pub choices: BTreeMap<String, u64>,
    /// Table commits that made a new table active.
    pub tables_activated: u64,
    /// Acknowledgements the controller dropped for room (predicted).
    pub acks_dropped: u64,
}

impl Stats {
    fn choice(&mut self, class: &str) {
        *self.choices.entry(class.to_string()).or_default() += 1;
    }

    /// Adds another run's counters.
    pub fn merge(&mut self, o: &Stats) {
        self.src_frames += o.src_frames;
        self.asc_frames += o.asc_frames;
        self.scans += o.scans;
        for (k, v) in &o.src_codes {
            *self.src_codes.entry(*k).or_default() += v;
        }
        for (k, v) in &o.asc_codes {
            *self.asc_codes.entry(*k).or_default() += v;
        }
        for (k, v) in &o.modes {
            *self.modes.entry(*k).or_default() += v;
        }
        for (k, v) in &o.trips {
            *self.trips.entry(*k).or_default() += v;
        }
        for (k, v) in &o.choices {
            *self.choices.entry(k.clone()).or_default() += v;
        }
        self.tables_activated += o.tables_activated;
        self.acks_dropped += o.acks_dropped;
    }
}

// ---- Model state ------------------------------------------------------------

/// The reference model (see the module docs).
pub struct Model {
    src_split: wire::Splitter,
    asc_split: wire::Splitter,
    src_guard: SeqGuard,
    asc_guard: SeqGuard,
    mode: Mode,
    latched: u32,
    /// The final-limit switches of the previous image, per axis.
    prev_limits: [LimitSwitches; 7],
    prev_now: Option<u32>,
    first_now: Option<u32>,
    overrun_streak: u32,
    overrun_count: u32,
    /// Scans in a row each jack's brake output has been on.
    brake_run: [u32; 6],
    /// (min, max) of `last_exec_us` over all images, and over all but the first.
    exec_all: Option<(u32, u32)>,
    exec_later: Option<(u32, u32)>,
    src_rx_errors: u16,
    asc_rx_errors: u16,
    last_src_seq: Option<u16>,
    last_position_seq: Option<u16>,
    /// Last accepted position command or jog (interlocks module docs: "position command (or
    /// jog)").
    last_command_us: Option<u32>,
    /// Newest good elevation sample and when it arrived; the last four good samples.
    newest_elevation: Option<(i32, u32)>,
    recent_elevations: Vec<i32>,
    table: Option<Table>,
    /// While the elevation is stale the offsets are frozen at those of the last live scan,
    /// computed from the table active at its start or (after a commit in it) its end.
    /// PROTOCOL.md does not say whether a commit while stale changes them: either is allowed.
    frozen_tables: Vec<Table>,
    /// The tables of the last scan with a live elevation (start, end).
    live_tables: Vec<Table>,
    /// The offset envelope (y, z) at the end of the previous scan: a position command may be
    /// checked against the offsets of the previous scan or of this one.
    prev_envelope: Option<[(i64, i64); 2]>,
    download: Option<Download>,
    /// §10: an open settings download (none of this traffic completes one).
    settings_download: Option<SettingsDownload>,
    held_words: [Option<i32>; 7],
    /// The last accepted position command, in any mode (§3: manual applies a command when it
    /// differs from the command before it).
    last_command: Option<Command>,
    /// What the status `feed` must show.
    feed: FeedRule,
    /// A rotation jog with a non-zero speed was accepted in this manual stint and may still be
    /// moving the target (not stopped by a zero-speed jog or a certain SRC timeout).
    rotation_jog: bool,
    /// A rotation jog started in the present scan (from no jog): stopped again in the same
    /// scan it may never have run a scan (the controller applies jogs once per scan).
    rotation_jog_new: bool,
    /// Per jack: manual, held where it was on entry (no changed command, no jog of it since).
    held_jacks: [bool; 6],
    /// The mode manual was entered from.
    manual_from: Mode,
    prev_dac: Option<[i16; 8]>,
    prev_driving: bool,
    prev_inhibited: [bool; 6],
    /// Scans since a jack's speed demand last reversed (DAC sign change), per jack.
    since_reversal: [u32; 6],
    /// Last non-zero DAC word per jack.
    last_nonzero_dac: [i16; 6],
    /// The mode was off or fault at some point of this scan: a commanded hard stop, after
    /// which the loops restart from zero speed even if the scan ends in a driving mode.
    stopped: bool,
    /// Statistics of this run.
    pub stats: Stats,
}

/// A violation: the spec says one thing, the controller did another. A message that starts
/// with the tag of a [`FINDINGS`] entry is that known disagreement (the check is unchanged; the
/// harness counts it and, if told to, carries on).
pub type Violations = Vec<String>;

/// Disagreements between the controller and PROTOCOL.md / the module docs that the model found
/// and that are reported with a reproducer (`findings.rs`): (tag, summary). F1, F3 and F4 were
/// decided in PROTOCOL.md (§3 manual, §3/§5 FINAL_LIMIT, §3 manual part by part) and F5 fixed
/// in the controller (entering manual holds); they are modelled as it now reads, and a
/// disagreement with them is a violation like any other.
pub const FINDINGS: [(&str, &str); 1] = [(
    "[F2]",
    "the rotation rate demand is not clamped to 4 deg/s when the angle lags the profile",
)];

/// What the status `feed` must show (§5: "the feed cone the rotation is at or moving to,
/// 1..=3; 0 for a free angle (also while held where it was on entering manual, or after a
/// jog)").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FeedRule {
    /// Not fixed by the spec: off, standby, fault, auto before its first command, and manual
    /// while a rotation jog may still be moving a commanded target.
    Unfixed,
    /// Set by a command (its feed, 0 for a free angle) or a rotation jog (0).
    Commanded { feed: u8 },
    /// Manual, held where the rotation was on entry: 0, or the cone it is at (within the
    /// rotation accuracy).
    HeldOnEntry,
}

/// A set of bits the controller must show and the larger set it may show.
#[derive(Clone, Copy, Default)]
struct Allowed<T> {
    must: T,
    may: T,
}

impl<T> Allowed<T>
where
    T: Copy + std::ops::BitOr<Output = T> + std::ops::BitOrAssign + Default + PartialEq,
{
    /// `b` must be set when `must`, may be set when `must || may`.
    fn set(&mut self, b: T, must: bool, may: bool) {
        if must {
            self.must |= b;
        }
        if must || may {
            self.may |= b;
        }
    }
}

fn expect_eq<T: PartialEq + std::fmt::Debug>(v: &mut Violations, what: &str, want: T, got: T) {
    if want != got {
        v.push(format!("status.{what}: expected {want:?}, got {got:?}"));
    }
}

/// One scan's context while the frames are applied.
struct Ctx<'a> {
    img: &'a InputImage,
    obs: &'a Observed<'a>,
    /// Safety bits present this scan (adopted where the model cannot know).
    present: u32,
    /// Safety bits tripped this scan (level trips and the final-limit edge).
    tripped: u32,
    acks: Vec<PredictedAck>,
    fates: Vec<FrameFate>,
    /// The active table before a commit of this scan (the position check may use either).
    table_before_commit: Option<Table>,
}

impl Model {
    /// The model of a controller just built with `Settings::default()`.
    pub fn new() -> Self {
        Self {
            src_split: wire::Splitter::default(),
            asc_split: wire::Splitter::default(),
            src_guard: SeqGuard::default(),
            asc_guard: SeqGuard::default(),
            mode: Mode::Off,
            latched: 0,
            prev_limits: [LimitSwitches::empty(); 7],
            prev_now: None,
            first_now: None,
            overrun_streak: 0,
            overrun_count: 0,
            brake_run: [0; 6],
            exec_all: None,
            exec_later: None,
            src_rx_errors: 0,
            asc_rx_errors: 0,
            last_src_seq: None,
            last_position_seq: None,
            last_command_us: None,
            newest_elevation: None,
            recent_elevations: Vec::new(),
            table: None,
            frozen_tables: Vec::new(),
            live_tables: Vec::new(),
            prev_envelope: None,
            download: None,
            settings_download: None,
            held_words: [None; 7],
            last_command: None,
            feed: FeedRule::Unfixed,
            rotation_jog: false,
            rotation_jog_new: false,
            held_jacks: [false; 6],
            manual_from: Mode::Off,
            prev_dac: None,
            prev_driving: false,
            prev_inhibited: [false; 6],
            since_reversal: [u32::MAX; 6],
            last_nonzero_dac: [0; 6],
            stopped: false,
            stats: Stats::default(),
        }
    }

    /// One scan: the input image, the bits of [`bit::PHYSICS`] (and [`bit::XDCR_FAULT`] for a
    /// frozen reading) the injected plant faults make possible, and what the controller did.
    /// Returns the fate of every frame that ended in the scan, SRC frames then elevation frames
    /// in stream order; violations go to `v`.
    pub fn scan(
        &mut self,
        img: &InputImage,
        physics_may: u32,
        obs: &Observed,
        v: &mut Violations,
    ) -> (Vec<FrameFate>, Vec<FrameFate>) {
        let now = img.now_us;
        self.stats.scans += 1;
        self.rotation_jog_new = false;
        let first = self.first_now.is_none();
        if first {
            self.first_now = Some(now);
        }
        if self.table.is_none() {
            // The built-in table: learnt from the first status (only its size and CRC are not
            // in the spec; its offsets are zero).
            self.table = Some(Table::Builtin {
                points: obs.status.table_points,
                crc: obs.status.table_crc,
            });
            if !(1..=91).contains(&obs.status.table_points) {
                v.push(format!(
                    "built-in table has {} points (1..=91)",
                    obs.status.table_points
                ));
            }
        }
        let prev_mode = self.mode;
        self.stopped = false;

        // 1. Timing (§5: WATCHDOG, SCAN_OVERRUN, OVERRUN; cycle statistics).
        let gap = self.prev_now.map(|p| now.wrapping_sub(p));
        self.prev_now = Some(now);
        let watchdog = gap.is_some_and(|g| g > WATCHDOG_US);
        let overran = img.last_exec_us > PERIOD_US;
        if overran {
            self.overrun_count += 1;
            self.overrun_streak += 1;
        } else {
            self.overrun_streak = 0;
        }
        let e = img.last_exec_us;
        let widen = |m: Option<(u32, u32)>| Some(m.map_or((e, e), |(a, b)| (a.min(e), b.max(e))));
        self.exec_all = widen(self.exec_all);
        if !first {
            self.exec_later = widen(self.exec_later);
        }

        // 2. Inputs: the safety conditions of §5's interlock table, latched.
        let (present, tripped) = self.safety_inputs(img, obs, physics_may, prev_mode, watchdog, v);

        // 3. The elevation link, then the SRC link (controller module docs, step 3).
        let mut ctx = Ctx {
            img,
            obs,
            present,
            tripped,
            acks: Vec::new(),
            fates: Vec::new(),
            table_before_commit: None,
        };
        let asc_fates = self.elevation_frames(img);
        for x in self.src_split.push(&img.src_rx) {
            self.stats.src_frames += 1;
            self.src_frame(x, &mut ctx);
        }

        // 4. A latched safety interlock forces fault.
        if self.latched & bit::SAFETY != 0 {
            self.set_mode(Mode::Fault);
        }
        *self.stats.modes.entry(self.mode as u8).or_default() += 1;

        // 5. Check the transmission and the outputs.
        self.check_acks(&ctx, v);
        self.check_status(img, obs, prev_mode, physics_may, v);
        self.check_outputs(img, obs, v);

        // Offsets freeze while the elevation is stale.
        let (stale_must, stale_may) = self.stale(now);
        if stale_must || stale_may {
            if self.frozen_tables.is_empty() {
                self.frozen_tables = std::mem::take(&mut self.live_tables);
            }
        } else {
            self.frozen_tables.clear();
            self.live_tables = ctx.table_before_commit.iter().cloned().collect();
            self.live_tables.extend(self.table.iter().cloned());
        }
        self.prev_envelope = Some(self.envelope());
        (ctx.fates, asc_fates)
    }
}

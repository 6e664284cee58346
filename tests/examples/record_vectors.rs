//! Records the replay vectors of the target self-test: `firmware/vectors/*.bin`.
//!
//! ```sh
//! cargo run -p srp-tests --example record_vectors            # write firmware/vectors/
//! cargo run -p srp-tests --example record_vectors -- --check # exit 1 if they would change
//! SRP_VECTORS_VERBOSE=1 cargo run -p srp-tests --example record_vectors  # one line per scan
//! ```
//!
//! Each file is one hardware-in-the-loop run (`hal_mock::hil::Hil`: the unmodified firmware's
//! `Cabinet::scan` against the simulated plant and the simulated SRC and antenna servo
//! controller), recorded through the HIL's per-scan observer as (input image, output image)
//! with `firmware::replay`'s codec. The self-test (`srdc/src/bin/selftest.rs`, on the
//! target under QEMU) and the host test (`firmware/tests/replay.rs`) feed the recorded input
//! images to a fresh `Controller` and require identical output images, status frames included.
//! Re-record after an intended change of the controller's behaviour (the host test fails until
//! you do); the plant only shapes the inputs, so a plant change needs no re-recording.
//!
//! - `startup_track` (8 s, 400 scans): power-up at 30° elevation, the offset-table download in
//!   chunks, standby, auto; the antenna rises at 0.25 deg/s; at 2 s a position step (x +0.3 mm,
//!   y +1 mm, z −0.5 mm) moves all six jacks; at 5 s the feed changes from cone 2 to cone 3.
//! - `fault_ack` (5 s, 250 scans): start-up as above (the table download of 46 two-point chunks
//!   ends at about 1.9 s), tracking; at 2.6 s the amplifier of jack z2 trips (drive fault: safe
//!   outputs in the same scan), it is repaired at 3.2 s, the SRC acknowledges at 3.8 s and asks
//!   for auto again; from 4.4 s to 4.8 s the SRC link corrupts bits (frames refused with error
//!   codes, nothing changes).
//! - `worst_case` (synthetic worst case, issue 14 item 8): 150 HIL scans (the settings download
//!   of 8 chunks and its commit, the table download in chunks and its commit, standby, auto,
//!   at 1 s a position step, at 2 s a feed change from cone 2 to cone 3: the rotation profile
//!   moves), then a tail built from input images that continues the same controller: the
//!   recorded inputs are replayed into a fresh `Controller` (its outputs must equal the
//!   recording) and it goes on against a toy plant that integrates the DAC words (no noise),
//!   with the SRC and ASC frames written here. The tail holds, one SRC frame a scan: both
//!   links silent for 1.1 s (`SRC_TIMEOUT`, `ELEV_STALE`); every codec refusal (bad CRC,
//!   framing, too long, bad length, unknown type, field out of range, stale sequence); every
//!   safety interlock tripped in auto and acknowledged (a refused acknowledge while the cause
//!   stands, then `Off`, standby, auto): three overrunning scans (`OVERRUN`, `SCAN_OVERRUN`),
//!   an 80 ms scan gap (`WATCHDOG`), the e-stop, a drive's ready lost, a dead transducer, a
//!   final and a pre-limit switch, a skew of y and z, a jammed jack (`FOLLOWING_ERR`, the
//!   stuck transducer); in off a reading beyond the soft limit, every table and settings
//!   download refusal, a refused settings set (bad field) and a second, accepted settings
//!   download; refused jogs and commands; manual with jogs of a jack and the rotation and a
//!   a pose move; auto again. (`TARGET_CLAMPED` is the one interlock bit it does not trip.)

use firmware::controller::Controller;
use firmware::image::Jack;
use firmware::image::{
    Drives, InputImage, LimitSwitches, OutputImage, ADC_FAULT_CODE, ADC_RESOLVER,
};
use firmware::interlocks::Interlocks;
use firmware::protocol::{
    AscMessage, FaultAck, Jog, JogAxis, Message, Mode, PositionCommand, SettingsMessage,
    SrcMessage, TableChunk, TableMessage, FRAME_CRC,
};
use firmware::replay::VectorWriter;
use firmware::settings::download::download_messages;
use firmware::settings::wire::SETTINGS_WORDS;
use firmware::settings::Settings;
use firmware::table::{table_crc, TablePoint};
use hal_mock::faults::{CabinetFault, FaultSchedule, PlantFault};
use hal_mock::hil::{table_from_plant, Hil, HilConfig};
use plant_sim::assembly::AssemblyInputs;
use std::cell::RefCell;
use std::path::PathBuf;
use std::process::ExitCode;
use std::rc::Rc;

type Recording = Rc<RefCell<Vec<(InputImage, OutputImage)>>>;
/// One recorded run.
type Run = fn() -> Result<Recording, String>;

/// Starting elevation [deg] and its rate [deg/s] (the track scenario's 0.25 deg/s).
const EL0_DEG: f64 = 30.0;
const EL_RATE_DEG_PER_S: f64 = 0.25;

fn elevation(t_s: f64) -> f64 {
    EL0_DEG + EL_RATE_DEG_PER_S * t_s
}

/// A HIL at best focus for 30° on feed 2, table from the plant's deformation model, auto mode,
/// recording every scan.
fn hil(schedule: Option<FaultSchedule>) -> Result<(Hil, Recording), String> {
    let opts = hal_mock::scenario::Options::default();
    let mut plant = opts.plant().map_err(|e| format!("{e:?}"))?;
    plant
        .set_inputs(AssemblyInputs {
            elevation_deg: elevation(0.0),
            ..Default::default()
        })
        .map_err(|e| format!("{e:?}"))?;
    plant.place_at_best_focus();
    let settings = Settings::default();
    plant.place_rotation_deg(settings.rotation.feeds_deg[1].to_f64());
    let table = table_from_plant(&plant, &settings);
    let config = HilConfig {
        seed: 7,
        ..HilConfig::tracking(settings, Some(table), 2)
    };
    let mut hil = Hil::new(plant, config, Box::new(elevation)).map_err(|e| e.to_string())?;
    if let Some(s) = schedule {
        hil.set_schedule(s);
    }
    let rec: Recording = Rc::default();
    let sink = Rc::clone(&rec);
    hil.set_observer(Box::new(move |i, o| {
        sink.borrow_mut().push((i.clone(), o.clone()))
    }));
    Ok((hil, rec))
}

/// Runs the HIL until `scans`: at `step_at_s` the SRC's command moves by `step_nm` (x, y, z),
/// at `feed_at_s` it asks for feed cone 3.
fn step_and_feed_change(
    hil: &mut Hil,
    scans: u64,
    step_at_s: f64,
    step_nm: [i32; 3],
    feed_at_s: f64,
) -> Result<(), String> {
    let (mut stepped, mut feed_changed) = (false, false);
    while hil.scans() < scans {
        let t = hil.time_s();
        if !stepped && t >= step_at_s {
            stepped = true;
            let mut c = hil.src.command();
            c.x_nm += step_nm[0];
            c.y_nm += step_nm[1];
            c.z_nm += step_nm[2];
            hil.src.set_command(c);
        }
        if !feed_changed && t >= feed_at_s {
            feed_changed = true;
            let mut c = hil.src.command();
            c.rotation = Hil::feed_command(3);
            hil.src.set_command(c);
        }
        hil.step().map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn startup_track() -> Result<Recording, String> {
    let (mut hil, rec) = hil(None)?;
    step_and_feed_change(&mut hil, 400, 2.0, [300_000, 1_000_000, -500_000], 5.0)?;
    Ok(rec)
}

fn fault_ack() -> Result<Recording, String> {
    let schedule = FaultSchedule::new()
        .with_window(2.6, 3.2, PlantFault::DriveFault { drive: 4 })
        .and_then(|s| {
            s.with_window(
                4.4,
                4.8,
                CabinetFault::CorruptFrames {
                    bit_error_rate: 2e-3,
                },
            )
        })
        .map_err(|e| format!("{e:?}"))?;
    let (mut hil, rec) = hil(Some(schedule))?;
    let mut acked = false;
    while hil.scans() < 250 {
        if !acked && hil.time_s() >= 3.8 {
            acked = true;
            hil.src.acknowledge(FaultAck::ALL.interlock_mask);
            hil.src.request_mode(Mode::Auto);
        }
        hil.step().map_err(|e| e.to_string())?;
    }
    Ok(rec)
}

/// COBS-stuffs `payload` plus its CRC-16 between two delimiters (for frames the firmware's
/// own encoder cannot write: unknown type, wrong length).
fn raw_frame(payload: &[u8]) -> Vec<u8> {
    let mut data = payload.to_vec();
    data.extend_from_slice(&FRAME_CRC.checksum(payload).to_le_bytes());
    let mut out = vec![0u8];
    for block in data.split(|b| *b == 0) {
        out.push(u8::try_from(block.len() + 1).unwrap_or(u8::MAX));
        out.extend_from_slice(block);
    }
    out.push(0);
    out
}

fn frame(msg: &SrcMessage, seq: u16) -> Vec<u8> {
    let mut v = heapless::Vec::<u8, 256>::new();
    msg.encode_into(seq, &mut v)
        .expect("an SRC frame fits 256 bytes");
    v.to_vec()
}

/// What the tail sends in one scan besides the position command it replaces.
enum Tx {
    Msg(SrcMessage),
    /// Raw bytes (refused by the codec).
    Raw(Vec<u8>),
    /// A frame with this (old) sequence number.
    Stale(SrcMessage, u16),
}

/// The toy plant of the tail: each enabled, brake-released jack moves by its DAC word
/// (18,643,681 counts per m/s, 0.1 µm per ADC LSB: 0.010727 LSB per count and scan), the
/// rotation by the mean of its pair (4854.5 counts per deg/s, 1e-4 deg per LSB); each jack
/// motor's resolver reads the speed it made, 256 LSB per DAC count (a jammed one stalls).
struct ToyPlant {
    jack_lsb: [f64; 6],
    resolver: [i32; 6],
    rot_lsb: f64,
    jammed: Option<usize>,
}

impl ToyPlant {
    fn step(&mut self, out: &OutputImage) {
        for (j, (p, r)) in self
            .jack_lsb
            .iter_mut()
            .zip(self.resolver.iter_mut())
            .enumerate()
        {
            let bit = Drives::from_bits_retain(1 << j);
            *r = 0;
            if out.enables.contains(bit)
                && out.brakes_released.contains(bit)
                && self.jammed != Some(j)
            {
                *p += f64::from(out.dac_words[j]) * 0.02 / 18_643_681.0 / 1e-7;
                *r = i32::from(out.dac_words[j]) * 256;
            }
        }
        if out.enables.contains(Drives::ROTATION) {
            let mean = (f64::from(out.dac_words[6]) + f64::from(out.dac_words[7])) / 2.0;
            self.rot_lsb += mean / 4854.5 * 0.02 / 1e-4;
        }
    }
}

/// The tail's driver: the controller, its last input, the links' sequence numbers.
struct Tail {
    ctl: Controller,
    input: InputImage,
    plant: ToyPlant,
    src_seq: u16,
    asc_seq: u16,
    command: PositionCommand,
    elevation_udeg: i32,
    rec: Recording,
    /// Per-scan overrides of the input image.
    src_on: bool,
    asc_on: bool,
}

impl Tail {
    fn scan(
        &mut self,
        tx: Option<Tx>,
        edit: impl FnOnce(&mut InputImage, &mut ToyPlant),
    ) -> Result<(), String> {
        let mut i = self.input.clone();
        i.now_us = i.now_us.wrapping_add(20_000);
        i.last_exec_us = 400;
        i.src_rx.clear();
        i.asc_rx.clear();
        for (j, p) in self.plant.jack_lsb.iter().enumerate() {
            i.adc_raw[j] = p.round() as i32;
        }
        i.adc_raw[6] = self.plant.rot_lsb.round() as i32;
        i.adc_raw[ADC_RESOLVER].copy_from_slice(&self.plant.resolver);
        edit(&mut i, &mut self.plant);
        if self.src_on {
            self.src_seq = self.src_seq.wrapping_add(1);
            let bytes = match tx {
                None => frame(&SrcMessage::Position(self.command), self.src_seq),
                Some(Tx::Msg(m)) => frame(&m, self.src_seq),
                Some(Tx::Raw(b)) => b,
                Some(Tx::Stale(m, seq)) => frame(&m, seq),
            };
            i.src_rx
                .extend_from_slice(&bytes)
                .map_err(|_| "SRC bytes exceed a scan".to_string())?;
        }
        if self.asc_on {
            self.asc_seq = self.asc_seq.wrapping_add(1);
            let m = AscMessage::Elevation {
                elevation_udeg: self.elevation_udeg,
            };
            let mut v = heapless::Vec::<u8, 64>::new();
            m.encode_into(self.asc_seq, &mut v)
                .map_err(|e| format!("{e:?}"))?;
            i.asc_rx
                .extend_from_slice(&v)
                .map_err(|_| "ASC bytes exceed a scan".to_string())?;
        }
        let out = self.ctl.step(&i).clone();
        if std::env::var_os("SRP_VECTORS_TAIL").is_some() {
            let il = self.ctl.interlocks();
            println!(
                "tail {:>4} {:?} active {:?} latched {:?}",
                self.rec.borrow().len(),
                self.ctl.mode(),
                il.active(),
                il.latched()
            );
        }
        self.plant.step(&out);
        self.rec.borrow_mut().push((i.clone(), out));
        // Only the clock carries on from the edited image.
        self.input.now_us = i.now_us;
        Ok(())
    }

    fn scans(&mut self, n: usize) -> Result<(), String> {
        for _ in 0..n {
            self.scan(None, |_, _| {})?;
        }
        Ok(())
    }

    fn send(&mut self, tx: Tx) -> Result<(), String> {
        self.scan(Some(tx), |_, _| {})
    }

    fn msg(&mut self, m: SrcMessage) -> Result<(), String> {
        self.send(Tx::Msg(m))
    }

    fn mode(&self) -> Mode {
        self.ctl.mode()
    }

    /// Runs `scan` until `bit` is latched; an error after 100 of them.
    fn until_latched(
        &mut self,
        bit: Interlocks,
        mut scan: impl FnMut(&mut Self) -> Result<(), String>,
    ) -> Result<(), String> {
        for _ in 0..=100 {
            if self.ctl.interlocks().latched().contains(bit) {
                return Ok(());
            }
            scan(self)?;
        }
        Err(format!("no {bit:?} in 100 scans"))
    }

    /// Acknowledge everything, then off → standby → auto (each after a command scan).
    fn recover(&mut self) -> Result<(), String> {
        self.scans(2)?;
        self.msg(SrcMessage::FaultAck(FaultAck::ALL))?;
        self.scans(1)?;
        self.msg(SrcMessage::ModeRequest(Mode::Standby))?;
        self.scans(2)?;
        self.msg(SrcMessage::ModeRequest(Mode::Auto))?;
        self.scans(10)?;
        if self.mode() != Mode::Auto {
            return Err(format!(
                "not back in auto: {:?}, interlocks {:?}",
                self.mode(),
                self.ctl.interlocks()
            ));
        }
        Ok(())
    }
}

fn worst_case() -> Result<Recording, String> {
    let (mut hil, rec) = hil(None)?;
    step_and_feed_change(&mut hil, 150, 1.0, [200_000, 0, -300_000], 2.0)?;
    let command = hil.src.command();
    // The same controller again: replay the HIL's scans into a fresh one.
    let mut ctl = Controller::new(Settings::default()).map_err(|e| format!("{e:?}"))?;
    let last = {
        let r = rec.borrow();
        for (n, (i, o)) in r.iter().enumerate() {
            if ctl.step(i) != o {
                return Err(format!("HIL scan {n} does not replay"));
            }
        }
        r.last().map(|(i, _)| i.clone()).ok_or("no HIL scans")?
    };
    if ctl.mode() != Mode::Auto {
        return Err(format!("HIL part ends in {:?}", ctl.mode()));
    }
    let mut jack_lsb = [0.0; 6];
    for (p, raw) in jack_lsb.iter_mut().zip(last.adc_raw.iter()) {
        *p = f64::from(*raw);
    }
    let elevation_udeg = (elevation(hil.time_s()) * 1e6).round() as i32;
    let mut t = Tail {
        ctl,
        plant: ToyPlant {
            jack_lsb,
            resolver: last.adc_raw[ADC_RESOLVER]
                .try_into()
                .map_err(|_| "resolver words")?,
            rot_lsb: f64::from(last.adc_raw[6]),
            jammed: None,
        },
        input: last,
        src_seq: 40_000,
        asc_seq: 40_000,
        command,
        elevation_udeg,
        rec: Rc::clone(&rec),
        src_on: false,
        asc_on: false,
    };
    // Both links silent for 1.1 s: SRC_TIMEOUT and ELEV_STALE; both receivers forget their
    // last sequence numbers (after 1 s), so the tail's numbering is accepted.
    t.scans(55)?;
    t.src_on = true;
    t.asc_on = true;
    t.scans(15)?;

    // Every refusal by the codec (and a refused command and jog in auto).
    let seq = t.src_seq.wrapping_add(1).to_le_bytes();
    let mut bad_crc = raw_frame(&[0x02, seq[0], seq[1], 1]);
    bad_crc[2] = 0x03; // the type byte (first of the first block), the CRC still of 0x02
    t.send(Tx::Raw(bad_crc))?; // BadCrc
    t.scans(1)?;
    t.send(Tx::Raw(vec![0x00, 0x05, 0x01, 0x02, 0x00]))?; // BadFraming
    t.scans(1)?;
    let mut long = vec![0x00];
    for _ in 0..2 {
        long.push(0x50);
        long.extend(std::iter::repeat_n(0x11, 0x4F));
    }
    long.push(0x00);
    t.send(Tx::Raw(long))?; // FrameTooLong
    t.scans(1)?;
    let seq = t.src_seq.wrapping_add(1).to_le_bytes();
    t.send(Tx::Raw(raw_frame(&[0x02, seq[0], seq[1]])))?; // BadLength
    t.scans(1)?;
    let seq = t.src_seq.wrapping_add(1).to_le_bytes();
    t.send(Tx::Raw(raw_frame(&[0x55, seq[0], seq[1], 1])))?; // UnknownType
    t.scans(1)?;
    let seq = t.src_seq.wrapping_add(1).to_le_bytes();
    t.send(Tx::Raw(raw_frame(&[0x02, seq[0], seq[1], 9])))?; // FieldOutOfRange
    t.scans(1)?;
    let old = t.src_seq.wrapping_sub(3);
    t.send(Tx::Stale(SrcMessage::Position(command), old))?; // StaleSequence
    t.scans(1)?;
    t.msg(SrcMessage::Jog(Jog {
        axis: JogAxis::Jack(Jack::Y1),
        speed_permille: 100,
    }))?; // NotAllowedInMode
    t.scans(1)?;
    t.msg(SrcMessage::Position(PositionCommand {
        x_nm: 76_300_000,
        ..command
    }))?; // CommandOutsideTravel
    t.scans(1)?;
    t.msg(SrcMessage::Settings(SettingsMessage::Commit))?; // NotAllowedInMode (auto)
    t.scans(3)?;

    // Safety interlocks in auto, each acknowledged.
    for _ in 0..3 {
        t.scan(None, |i, _| i.last_exec_us = 25_000)?; // OVERRUN, SCAN_OVERRUN
    }
    t.recover()?;
    t.scan(None, |i, _| i.now_us = i.now_us.wrapping_add(60_000))?; // WATCHDOG (80 ms)
    t.recover()?;
    for _ in 0..3 {
        t.scan(None, |i, _| i.estop_ok = false)?; // ESTOP
    }
    t.scan(
        Some(Tx::Msg(SrcMessage::FaultAck(FaultAck::ALL))),
        |i, _| i.estop_ok = false,
    )?; // InterlockActive: the e-stop is still open
    t.recover()?;
    for _ in 0..3 {
        t.scan(None, |i, _| {
            i.drive_ready.remove(Drives::from_bits_retain(1 << 4))
        })?;
    }
    t.recover()?;
    for _ in 0..2 {
        t.scan(None, |i, _| i.adc_raw[3] = ADC_FAULT_CODE)?; // XDCR_FAULT
    }
    t.recover()?;
    for _ in 0..3 {
        t.scan(None, |i, _| {
            i.limits[0] = LimitSwitches::PRE_POS | LimitSwitches::FINAL_POS
        })?;
    }
    t.recover()?;
    for _ in 0..2 {
        t.scan(None, |i, _| {
            i.adc_raw[1] += 15_000; // y1 +1.5 mm: SKEW_Y (and a resolver mismatch)
            i.adc_raw[3] += 15_000; // z1 +1.5 mm: SKEW_Z
        })?;
    }
    t.recover()?;
    // The z2 motor's resolver reads 1 V (~0.18 mm/s) while the jack stands: RESOLVER_MISMATCH
    // alone, within the window.
    t.until_latched(Interlocks::RESOLVER_MISMATCH, |t| {
        t.scan(None, |i, _| i.adc_raw[ADC_RESOLVER.start + 4] = 838_861)
    })?;
    t.recover()?;
    // A jammed x jack asked to move 0.5 mm: its reading stays (stuck transducer) and it falls
    // behind (following error).
    t.plant.jammed = Some(0);
    t.command.x_nm += 500_000;
    t.until_latched(Interlocks::FOLLOWING_ERR, |t| t.scans(1))?;
    t.scans(30)?;
    t.plant.jammed = None;
    t.command.x_nm -= 500_000;
    t.scans(2)?;
    t.msg(SrcMessage::FaultAck(FaultAck::ALL))?;
    t.scans(2)?;
    if t.mode() != Mode::Off {
        return Err(format!(
            "not off after the jam: {:?} {:?}",
            t.mode(),
            t.ctl.interlocks()
        ));
    }

    // In off: a reading beyond the soft limit, then every download refusal.
    let x0 = t.plant.jack_lsb[0];
    t.plant.jack_lsb[0] = 762_500.0; // x beyond +76.2 mm: SOFT_LIMIT
    t.scans(3)?;
    t.plant.jack_lsb[0] = x0;
    t.scans(2)?;
    let tm = |m: TableMessage| SrcMessage::Table(m);
    let pt = |e: i32, y: i32, z: i32| TablePoint {
        elevation_udeg: e,
        y_nm: y,
        z_nm: z,
    };
    let chunk = |first: u16, pts: &[TablePoint]| {
        let mut points = heapless::Vec::new();
        for p in pts {
            let _ = points.push(*p);
        }
        TableMessage::Chunk(TableChunk {
            first_index: first,
            points,
        })
    };
    t.msg(tm(chunk(0, &[pt(0, 0, 0)])))?; // TableNotBegun
    t.scans(1)?;
    let bad_table = |t: &mut Tail, pts: &[TablePoint]| -> Result<(), String> {
        t.msg(tm(TableMessage::Begin {
            point_count: u16::try_from(pts.len()).unwrap_or(0),
            table_crc: table_crc(pts),
        }))?;
        t.scans(1)?;
        t.msg(tm(chunk(0, pts)))?;
        t.scans(1)?;
        t.msg(tm(TableMessage::Commit))?;
        t.scans(1)
    };
    bad_table(&mut t, &[pt(10_000_000, 0, 0), pt(5_000_000, 0, 0)])?; // TableNotIncreasing
    bad_table(&mut t, &[pt(10_000_000, 500_000_000, 0)])?; // TableOffsetOutsideTravel
    bad_table(&mut t, &[pt(95_000_000, 0, 0)])?; // TableElevationOutOfRange
    t.msg(tm(TableMessage::Begin {
        point_count: 1,
        table_crc: 1,
    }))?;
    t.scans(1)?;
    t.msg(tm(chunk(1, &[pt(0, 0, 0)])))?; // ChunkOutOfOrder
    t.scans(1)?;
    t.msg(tm(chunk(0, &[pt(0, 0, 0), pt(1, 0, 0)])))?; // TableChunkBeyondCount
    t.scans(1)?;
    t.msg(tm(TableMessage::Commit))?; // TableIncomplete
    t.scans(1)?;
    t.msg(tm(chunk(0, &[pt(0, 0, 0)])))?;
    t.scans(1)?;
    t.msg(tm(TableMessage::Commit))?; // TableCrcMismatch
    t.scans(1)?;

    let sm = |m: SettingsMessage| SrcMessage::Settings(m);
    let words = |first: u16, n: usize| {
        let mut w = heapless::Vec::new();
        for k in 0..n {
            let _ = w.push(k as i32);
        }
        SettingsMessage::Chunk {
            first_index: first,
            words: w,
        }
    };
    t.msg(sm(words(0, 8)))?; // SettingsNotBegun
    t.scans(1)?;
    t.msg(sm(SettingsMessage::Begin { crc: 7 }))?;
    t.scans(1)?;
    t.msg(sm(words(8, 8)))?; // SettingsChunkOutOfOrder
    t.scans(1)?;
    t.msg(sm(SettingsMessage::Commit))?; // SettingsIncomplete
    t.scans(1)?;
    // Whole chunks of 8 up to the last one, which is sent too long first.
    let full = SETTINGS_WORDS / 8;
    let last = u16::try_from(full * 8).map_err(|_| "settings words")?;
    for c in 0..full {
        t.msg(sm(words(u16::try_from(c * 8).map_err(|_| "chunk")?, 8)))?;
        t.scans(1)?;
    }
    t.msg(sm(words(last, 8)))?; // SettingsChunkBeyondCount
    t.scans(1)?;
    t.msg(sm(words(last, SETTINGS_WORDS - full * 8)))?;
    t.scans(1)?;
    t.msg(sm(SettingsMessage::Commit))?; // SettingsCrcMismatch
    t.scans(1)?;
    // A whole set with one bad field (Kp 0: code 70), then the good one.
    let mut bad = *t.ctl.settings();
    bad.position_loop.kp_per_s = firmware::units::PerSecond::ZERO;
    for m in download_messages(&bad) {
        t.msg(sm(m))?;
        t.scans(1)?;
    }
    let good = *t.ctl.settings();
    for m in download_messages(&good) {
        t.msg(sm(m))?;
        t.scans(1)?;
    }

    // Manual: jogs, a clamped target, then auto again.
    t.msg(SrcMessage::ModeRequest(Mode::Standby))?;
    t.scans(2)?;
    t.msg(SrcMessage::ModeRequest(Mode::Manual))?;
    t.scans(2)?;
    for axis in [
        JogAxis::Jack(Jack::Y1),
        JogAxis::Jack(Jack::Z2),
        JogAxis::Rotation,
    ] {
        for speed in [600, 0] {
            for _ in 0..15 {
                t.msg(SrcMessage::Jog(Jog {
                    axis,
                    speed_permille: speed,
                }))?;
            }
        }
        t.scans(10)?;
    }
    let back = t.command;
    t.command = PositionCommand {
        y_nm: back.y_nm + 200_000,
        ..back
    };
    t.scans(5)?;
    t.command = back;
    t.scans(5)?;
    t.msg(SrcMessage::ModeRequest(Mode::Auto))?;
    t.scans(40)?;
    if t.mode() != Mode::Auto {
        return Err(format!("worst_case ends in {:?}", t.mode()));
    }
    Ok(rec)
}

fn encode(rec: &Recording, verbose: bool) -> Result<Vec<u8>, String> {
    let rec = rec.borrow();
    let mut buf = vec![0u8; 64 + rec.len() * 1200];
    let mut w = VectorWriter::new(&mut buf).map_err(|e| format!("{e:?}"))?;
    for (n, (i, o)) in rec.iter().enumerate() {
        w.push(i, o).map_err(|e| format!("scan {n}: {e:?}"))?;
        if verbose {
            println!(
                "{n:>4} t {:>10} en {:#04x} brk {:#04x} dac {:?} rx {}+{} tx {}",
                i.now_us,
                o.enables.bits(),
                o.brakes_released.bits(),
                o.dac_words,
                i.src_rx.len(),
                i.asc_rx.len(),
                o.src_tx.len()
            );
        }
    }
    let len = w.finish().map_err(|e| format!("{e:?}"))?;
    buf.truncate(len);
    Ok(buf)
}

fn main() -> ExitCode {
    let check = std::env::args().any(|a| a == "--check");
    let verbose = std::env::var_os("SRP_VECTORS_VERBOSE").is_some();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../firmware/vectors");
    let runs: [(&str, Run); 3] = [
        ("startup_track", startup_track),
        ("fault_ack", fault_ack),
        ("worst_case", worst_case),
    ];
    let mut stale = false;
    for (name, run) in runs {
        let bytes = match run().and_then(|rec| encode(&rec, verbose)) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("{name}: {e}");
                return ExitCode::FAILURE;
            }
        };
        let path = dir.join(format!("{name}.bin"));
        if check {
            let same = std::fs::read(&path).is_ok_and(|old| old == bytes);
            println!(
                "{name}: {} bytes, {}",
                bytes.len(),
                if same { "unchanged" } else { "DIFFERS" }
            );
            stale |= !same;
        } else if let Err(e) =
            std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&path, &bytes))
        {
            eprintln!("{}: {e}", path.display());
            return ExitCode::FAILURE;
        } else {
            println!("{name}: {} bytes -> {}", bytes.len(), path.display());
        }
    }
    if stale {
        eprintln!(
            "vectors are stale: re-record with `cargo run -p srp-tests --example record_vectors`"
        );
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}

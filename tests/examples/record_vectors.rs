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

use firmware::image::{InputImage, OutputImage};
use firmware::protocol::{FaultAck, Mode};
use firmware::replay::VectorWriter;
use firmware::settings::Settings;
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

fn startup_track() -> Result<Recording, String> {
    let (mut hil, rec) = hil(None)?;
    let (mut stepped, mut feed_changed) = (false, false);
    while hil.scans() < 400 {
        let t = hil.time_s();
        if !stepped && t >= 2.0 {
            stepped = true;
            let mut c = hil.src.command();
            c.x_nm += 300_000;
            c.y_nm += 1_000_000;
            c.z_nm -= 500_000;
            hil.src.set_command(c);
        }
        if !feed_changed && t >= 5.0 {
            feed_changed = true;
            let mut c = hil.src.command();
            c.rotation = Hil::feed_command(3);
            hil.src.set_command(c);
        }
        hil.step().map_err(|e| e.to_string())?;
    }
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
    let runs: [(&str, Run); 2] = [("startup_track", startup_track), ("fault_ack", fault_ack)];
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

//! The realistic plant with the firmware in the loop: what its effects look like from the
//! cabinet (noise on a standstill record, seeds), and the track pass's new figures.

use std::cell::RefCell;
use std::rc::Rc;

use firmware::image::{InputImage, OutputImage, ADC_JACK_LSB_M, JACKS};
use firmware::protocol::Mode;
use hal_mock::hil::{table_from_plant, Hil, HilConfig};
use hal_mock::scenario::{track::track, Options};
use plant_sim::assembly::{AssemblyInputs, PlantProfile};

type Images = Rc<RefCell<Vec<(InputImage, OutputImage)>>>;

fn realistic(seed: u64) -> Options {
    Options {
        seed,
        ..Options::on_plant(PlantProfile::Realistic)
    }
}

/// A HIL of `opts`'s plant at rest at the best focus for 45°, the SRC asking for `mode`,
/// recording every scan's images.
fn hil(opts: &Options, mode: Mode) -> (Hil, Images) {
    let mut plant = opts.plant().expect("plant");
    plant
        .set_inputs(AssemblyInputs {
            elevation_deg: 45.0,
            ..Default::default()
        })
        .expect("inputs");
    plant.place_at_best_focus();
    let table = table_from_plant(&plant, &opts.settings);
    let config = HilConfig {
        seed: opts.seed,
        mode,
        ..HilConfig::tracking(opts.settings, Some(table), 2)
    };
    let mut hil = Hil::new(plant, config, Box::new(|_| 45.0)).expect("hil");
    let images: Images = Rc::default();
    let sink = Rc::clone(&images);
    hil.set_observer(Box::new(move |i, o| {
        sink.borrow_mut().push((i.clone(), o.clone()))
    }));
    (hil, images)
}

#[test]
fn transducer_noise_on_a_ten_minute_standstill_record_has_its_sigma() {
    let opts = realistic(11);
    let sigma = opts.assembly.realistic.sensors.jack.noise_sigma;
    assert!(sigma > 0.0, "noise is on by default");
    // drives off, brakes set: the jacks stand still, every reading is noise
    let (mut hil, images) = hil(&opts, Mode::Off);
    hil.run_until(2.0, |_| {}).expect("settle");
    images.borrow_mut().clear();
    hil.run_until(602.0, |_| {}).expect("record");
    let images = images.borrow();
    assert_eq!(images.len(), 30_000, "10 minutes of 20 ms scans");
    assert!(
        images.iter().all(|(_, o)| o.enables.is_empty()),
        "standing still"
    );
    for ch in 0..JACKS {
        let xs: Vec<f64> = images
            .iter()
            .map(|(i, _)| f64::from(i.adc_raw[ch]) * ADC_JACK_LSB_M)
            .collect();
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        // the 1 um output step adds q²/12 to the variance: 1.8 % here
        assert!(
            (sd - sigma).abs() < 0.05 * sigma,
            "jack {ch}: sigma {sd} m against the setting {sigma} m"
        );
    }
}

fn record(opts: &Options, seconds: f64) -> Vec<(InputImage, OutputImage)> {
    let (mut hil, images) = hil(opts, Mode::Auto);
    hil.run_until(seconds, |_| {}).expect("run");
    let v = images.borrow().clone();
    v
}

#[test]
fn the_same_seed_gives_bit_identical_runs_and_another_seed_another_spread() {
    let a = record(&realistic(5), 30.0);
    assert_eq!(a, record(&realistic(5), 30.0), "same seed, same bits");
    let b = record(&realistic(6), 30.0);
    assert_ne!(a, b);
    let spread = |seed| *realistic(seed).plant().expect("plant").spreads();
    assert_ne!(spread(5), spread(6), "another seed, another spread");
    // the ideal plant has no spread, whatever the seed
    let ideal = |seed| {
        *Options {
            seed,
            ..Options::default()
        }
        .plant()
        .expect("plant")
        .spreads()
    };
    assert_eq!(ideal(5), ideal(6));
}

#[test]
fn the_realistic_pass_reports_true_focus_servo_and_rf_figures() {
    let o = track(&realistic(1), &mut |_| {}).expect("track runs");
    let f = &o.figures;
    assert_eq!(f["plant"], "realistic");
    assert_eq!(f["seed"], 1);
    let true_max = f["focus_error_true_max_m"].as_f64().unwrap_or(0.0);
    let table_max = f["focus_error_max_m"].as_f64().unwrap_or(f64::INFINITY);
    // the survey's 0.1 mm is in the true error, not in the error against the table
    assert!(true_max > 2.0 * table_max, "{true_max} vs {table_max}");
    assert!(f["servo_error_max_m"].as_f64().unwrap_or(0.0) > 0.0);
    let starts = f["motor_starts_per_hour"].as_array().map_or(0, Vec::len);
    assert_eq!(starts, 6, "one per jack");
    assert_eq!(f["jacks"][5], "z3");
    let rot = f["rotation_motor_starts_per_hour"]
        .as_array()
        .map_or(0, Vec::len);
    assert_eq!(rot, 2, "the two rotation drives");
    let x = f["gain_loss_db"]["x_band"].as_f64().unwrap_or(-1.0);
    let ka = f["gain_loss_db"]["ka_band"].as_f64().unwrap_or(-1.0);
    assert!(
        x > 0.0 && ka > 10.0 * x,
        "loss grows with frequency squared: {x} {ka}"
    );
    // the small-angle map against the exact struts: the x strut leans under the pass's 38 mm
    // of lateral travel, ~y²/2L = 0.5 mm; the firmware, told the strut lengths
    // (`Options::on_plant`), corrects the lean, so lateral x holds Table 1 (it was 532 µm
    // without the correction; the table has no x column to absorb it)
    let kin = f["kinematics_error_max_m"][0].as_f64().unwrap_or(0.0);
    assert!(kin > 3e-4, "{kin}");
    assert!(
        !o.failures()
            .iter()
            .any(|c| c.name.starts_with("lateral x error")),
        "{:?}",
        o.failures()
    );
    let x = f["focus_error_true_x_max_m"].as_f64().unwrap_or(1.0);
    assert!(x < 50e-6, "lateral x {x}");
}

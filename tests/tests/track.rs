//! The main job with the firmware in the loop: a full antenna pass.

use hal_mock::scenario::{track::track, Options};
use srp_tests::assert_passed;

#[test]
fn track_pass_holds_focus_within_table_1() {
    let o = track(&Options::default(), &mut |_| {}).expect("track runs");
    assert_passed(&o);
}

/// The checks bite: the article's controller taken literally (a pure P loop, no
/// feed-forward, behind a 1.27 mm deadband) cannot hold Table 1's 0.05 mm on the same pass,
/// and the scenario must say so.
#[test]
fn track_with_the_article_deadband_fails_the_focus_check() {
    let mut settings = firmware::settings::Settings::article_deadband();
    settings.feed_forward.gain = firmware::units::Ratio::ZERO;
    let opts = Options {
        settings,
        ..Options::default()
    };
    let o = track(&opts, &mut |_| {}).expect("track runs");
    assert!(!o.passed, "the article deadband must not pass");
    let max = o.figures["focus_error_max_m"].as_f64().unwrap();
    assert!(max > 0.00005, "focus error {max} m");
    assert!(o
        .failures()
        .iter()
        .any(|c| c.name.starts_with("focus error")));
}

/// The preload sizing of `opts`' plant at Table 1's top rotation speed and acceleration.
fn table1_sizing(opts: &Options) -> plant_sim::assembly::rotation::PreloadSizing {
    use plant_sim::assembly::rotation::{preload_sizing, PRELOAD_MARGIN};
    let p = &opts.article.positioner;
    preload_sizing(
        &opts.article,
        &opts.assembly,
        p.rotation_speed_max_deg_per_s,
        p.rotation_acceleration_min_deg_per_s2,
        PRELOAD_MARGIN,
    )
}

/// The rotation axis on the default pass (a 120° feed change at the top) on both plants:
/// held within Table 1's 0.0022° before and after the slew, the backlash closed in every scan
/// of it, and each rotation motor's mean current within what the preload sizing allows (its
/// bias current plus its share of the largest ring load, `plant_sim`'s `preload_sizing`:
/// 0.74 + 0.59 A; the former 0.5 V preload drew 4.09 A).
#[test]
fn rotation_holds_with_the_sized_preload_closed_backlash_and_least_current() {
    use plant_sim::assembly::PlantProfile;
    for plant in [PlantProfile::Ideal, PlantProfile::Realistic] {
        let opts = Options::on_plant(plant);
        let p = &opts.article.positioner;
        let sized = table1_sizing(&opts);
        let o = track(&opts, &mut |_| {}).expect("track runs");
        let f = &o.figures;
        let hold = f["rotation_hold_max_deg"].as_f64().unwrap();
        assert!(
            hold <= p.rotation_accuracy_deg,
            "{plant:?}: held within {hold}°"
        );
        let open = f["rotation_backlash_open_scans"].as_u64().unwrap();
        assert_eq!(open, 0, "{plant:?}: backlash open in {open} scans");
        let bound = sized.current_a + sized.common_current_a;
        for d in ["rot_a", "rot_b"] {
            let mean = f["mean_current_a"][d].as_f64().unwrap();
            assert!(
                mean <= bound,
                "{plant:?} {d}: mean {mean} A above {bound} A"
            );
        }
    }
}

/// The firmware's default preload is the plant's sizing, not a tuned number: the bias of
/// `preload_sizing` on the plant's parameter files (Table 1's 4 deg/s and 1 deg/s², margin
/// 1.5) in DAC counts, rounded up.
#[test]
fn default_rotation_preload_is_the_sizing_of_the_plant() {
    let opts = Options::default();
    let sized = table1_sizing(&opts);
    let counts = (sized.command_v / firmware::image::DAC_VOLTS_PER_LSB).ceil();
    let s = firmware::settings::Settings::default().rotation;
    assert_eq!(f64::from(s.preload_counts), counts, "{sized:?}");
    // Kept through every slew: full preload up to the speed limit.
    assert!(s.preload_full_below_deg_per_s >= s.speed_limit_deg_per_s);
}

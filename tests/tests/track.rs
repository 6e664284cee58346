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

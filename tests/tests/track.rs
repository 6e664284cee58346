//! The main job with the firmware in the loop: a full antenna pass.

use hal_mock::scenario::{track::track, Options};
use srp_tests::assert_passed;

#[test]
fn track_pass_holds_focus_within_table_1() {
    let o = track(&Options::default(), &mut |_| {}).expect("track runs");
    assert_passed(&o);
}

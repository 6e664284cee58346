//! The article's literal 1.27 mm deadband against the product default.

use hal_mock::scenario::{deadband::deadband, Options};
use srp_tests::assert_passed;

#[test]
fn default_deadband_meets_accuracy_and_article_deadband_does_not_move_small_steps() {
    let o = deadband(&Options::default(), &mut |_| {}).expect("deadband runs");
    assert_passed(&o);
}

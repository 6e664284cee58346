//! Every feed cone from every other, anti-backlash on and off.

use hal_mock::scenario::{feed_change::feed_change, Options};
use srp_tests::assert_passed;

#[test]
fn every_feed_change_takes_the_shortest_way_and_holds_with_anti_backlash() {
    let o = feed_change(&Options::default(), &mut |_| {}).expect("feed change runs");
    assert_passed(&o);
}

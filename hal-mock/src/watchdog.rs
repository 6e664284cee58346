//! The independent watchdog: it records each feed in the harness; the HIL runner checks the
//! gap after every scan and, when it is longer than the timeout, latches the trip, which drops
//! the safety relay (every enable off, every brake set) whatever the controller writes.

use firmware::hal::Watchdog;

use crate::harness::SharedHarness;

/// The board's watchdog.
pub struct MockWatchdog {
    harness: SharedHarness,
}

impl MockWatchdog {
    /// A watchdog recording into `harness`.
    pub fn new(harness: SharedHarness) -> Self {
        Self { harness }
    }
}

impl Watchdog for MockWatchdog {
    fn feed(&mut self) {
        let mut h = self.harness.borrow_mut();
        h.watchdog_last_feed_us = h.time_us;
        h.counters.watchdog_feeds += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::harness::Harness;

    #[test]
    fn trips_only_after_a_gap_longer_than_the_timeout() {
        let h = Harness::new().shared();
        let mut w = MockWatchdog::new(h.clone());
        h.borrow_mut().time_us = 100_000;
        assert!(!h.borrow_mut().check_watchdog());
        w.feed();
        h.borrow_mut().time_us = 200_000;
        assert!(!h.borrow_mut().check_watchdog());
        h.borrow_mut().time_us = 200_001;
        assert!(h.borrow_mut().check_watchdog());
        assert!(h.borrow().watchdog_tripped);
        w.feed();
        assert!(h.borrow().watchdog_tripped, "a trip is latched until reset");
    }
}

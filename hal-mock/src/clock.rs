//! The monotonic microsecond clock, advanced by the simulation.
//!
//! Within one scan the first reading is the scan's start and every later reading is the start
//! plus the harness's simulated execution time, so the controller's own exec-time measurement
//! (and its overrun check) sees the figure the scenario chose, e.g. a slow-scan fault.

use firmware::hal::MonotonicClock;

use crate::harness::SharedHarness;

/// The board's free-running microsecond counter.
pub struct MockClock {
    harness: SharedHarness,
}

impl MockClock {
    /// A clock reading `harness` time.
    pub fn new(harness: SharedHarness) -> Self {
        Self { harness }
    }
}

impl MonotonicClock for MockClock {
    fn now_us(&mut self) -> u32 {
        let mut h = self.harness.borrow_mut();
        let extra = if h.clock_calls_in_scan == 0 {
            0
        } else {
            u64::from(h.scan_exec_us)
        };
        h.clock_calls_in_scan = h.clock_calls_in_scan.saturating_add(1);
        // Wrapping to 32 bits is the counter's documented behaviour.
        ((h.time_us + extra) as u32).wrapping_add(h.clock_offset_us)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::harness::Harness;

    #[test]
    fn clock_follows_simulation_time_and_wraps() {
        let h = Harness::new().shared();
        {
            let mut hm = h.borrow_mut();
            hm.clock_offset_us = u32::MAX - 5;
            hm.time_us = 10;
            hm.scan_exec_us = 300;
        }
        let mut c = MockClock::new(h.clone());
        let start = c.now_us();
        let end = c.now_us();
        assert_eq!(start, 4);
        assert_eq!(end.wrapping_sub(start), 300);
        h.borrow_mut().clock_calls_in_scan = 0;
        h.borrow_mut().time_us = 20_010;
        assert_eq!(c.now_us().wrapping_sub(start), 20_000);
    }
}

//! Cycle statistics: execution time of the scans (min, max, mean) and overruns.
//!
//! The execution time of a scan is measured by [`crate::cabinet::Cabinet::scan`] and handed
//! to the next scan in [`crate::image::InputImage::last_exec_us`], so the statistics replay
//! deterministically. The mean is the exact mean of the last complete block of
//! [`MEAN_BLOCK`] scans (1.28 s at 20 ms): a sum and a shift, no division in the scan.

use crate::units::divide::div_rem_u64_u32;

/// Scans per block of the mean (a power of two).
pub const MEAN_BLOCK: u32 = 64;
const MEAN_SHIFT: u32 = MEAN_BLOCK.trailing_zeros();

/// Execution-time statistics since start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CycleStats {
    min_us: u32,
    max_us: u32,
    mean_us: u32,
    block_sum_us: u64,
    block_count: u32,
    scans: u32,
    overruns: u32,
}

impl Default for CycleStats {
    fn default() -> Self {
        Self {
            min_us: u32::MAX,
            max_us: 0,
            mean_us: 0,
            block_sum_us: 0,
            block_count: 0,
            scans: 0,
            overruns: 0,
        }
    }
}

impl CycleStats {
    /// Record one measured scan; true when it overran `period_us`.
    pub fn record(&mut self, exec_us: u32, period_us: u32) -> bool {
        self.min_us = self.min_us.min(exec_us);
        self.max_us = self.max_us.max(exec_us);
        self.scans = self.scans.saturating_add(1);
        self.block_sum_us = self.block_sum_us.saturating_add(u64::from(exec_us));
        self.block_count = self.block_count.saturating_add(1);
        if self.block_count >= MEAN_BLOCK {
            self.mean_us = u32::try_from(self.block_sum_us >> MEAN_SHIFT).unwrap_or(u32::MAX);
            self.block_sum_us = 0;
            self.block_count = 0;
        } else if self.scans < MEAN_BLOCK {
            // Before the first full block: the mean so far (start-up only).
            // On the 32-bit divider (a `u64 / u64` links the 64-bit software division).
            let mean = div_rem_u64_u32(self.block_sum_us, self.block_count).map(|(q, _)| q);
            self.mean_us = mean.and_then(|m| u32::try_from(m).ok()).unwrap_or(u32::MAX);
        }
        let over = exec_us > period_us;
        if over {
            self.overruns = self.overruns.saturating_add(1);
        }
        over
    }

    /// Shortest scan \[µs] (0 before the first measurement).
    pub fn min_us(&self) -> u32 {
        if self.scans == 0 {
            0
        } else {
            self.min_us
        }
    }

    /// Longest scan \[µs].
    pub fn max_us(&self) -> u32 {
        self.max_us
    }

    /// Mean scan \[µs] (of the last complete block; of all scans before the first block ends).
    pub fn mean_us(&self) -> u32 {
        self.mean_us
    }

    /// Scans measured.
    pub fn scans(&self) -> u32 {
        self.scans
    }

    /// Scans that overran the period.
    pub fn overruns(&self) -> u32 {
        self.overruns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_min_max_mean_and_overruns() {
        let mut s = CycleStats::default();
        assert_eq!((s.min_us(), s.max_us(), s.mean_us()), (0, 0, 0));
        assert!(!s.record(100, 20_000));
        assert!(!s.record(300, 20_000));
        assert_eq!((s.min_us(), s.max_us(), s.mean_us()), (100, 300, 200));
        for _ in 2..MEAN_BLOCK {
            s.record(200, 20_000);
        }
        assert_eq!(s.mean_us(), 200);
        assert!(s.record(25_000, 20_000));
        assert_eq!(s.overruns(), 1);
        assert_eq!(s.max_us(), 25_000);
        // The mean only changes when the next block completes.
        assert_eq!(s.mean_us(), 200);
        for _ in 1..MEAN_BLOCK {
            s.record(100, 20_000);
        }
        assert_eq!(s.mean_us(), (25_000 + 63 * 100) / 64);
    }

    /// A scan that takes its whole period is no overrun; one microsecond more is
    /// (`cargo mutants` found the boundary untested).
    #[test]
    fn test_overrun_is_strictly_beyond_the_period() {
        let mut s = CycleStats::default();
        assert!(!s.record(20_000, 20_000));
        assert_eq!(s.overruns(), 0);
        assert!(s.record(20_001, 20_000));
        assert_eq!(s.overruns(), 1);
    }
}

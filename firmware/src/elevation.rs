//! Antenna elevation for the 50 Hz scan from 20 Hz samples: newest sample, bounded
//! extrapolation by the measured rate, and staleness.
//!
//! The antenna servo controller sends the elevation every 50 ms; the scan runs every 20 ms, so
//! between samples the elevation is extrapolated by its rate. The rate is measured over the
//! last (up to) four samples — a 150 ms baseline at 20 Hz — because each sample's time stamp
//! is the clock of the scan that decoded it (±20 ms of jitter): over one 50 ms interval that
//! jitter would be a ±40 % rate error, over 150 ms it is ±13 %.
//!
//! Bounds ([`ElevationConfig::DEFAULT`], all settings):
//! - **rate** ≤ 0.5 deg/s: above the elevation slew rate of a 70-m antenna (about
//!   0.25 deg/s; not given in the article, an assumption to revisit), so tracking is never
//!   clipped, while a wrong but in-range sample moves the estimate by at most
//!   0.5 deg/s × 0.1 s = 0.05 deg — a few µm of table offset.
//! - **horizon** 100 ms: extrapolation stops two sample periods after the newest sample (one
//!   lost sample is bridged); the estimate is then held.
//! - **stale** after 250 ms (five sample periods) without a good sample: the estimate stays
//!   frozen at its held value (the table offsets freeze) and is flagged
//!   [`ElevationState::Stale`]. The held value is continuous with the extrapolation, so the
//!   offsets never jump when the link drops; the first good sample afterwards restarts the
//!   rate measurement from scratch (samples older than the stale time give no rate).
//!
//! All time differences use `wrapping_sub` on the wrapping µs clock.

use crate::protocol::{udeg_to_degrees, ErrorCode, ELEVATION_MAX_UDEG};
use crate::units::Degrees;

/// Samples kept for the rate measurement.
const RING: usize = 4;
/// Samples closer together than this (same scan) replace each other instead of adding a
/// rate baseline [µs].
const MIN_SEPARATION_US: u32 = 10_000;

/// The tracker's bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ElevationConfig {
    /// Largest |rate| used for extrapolation [µdeg/s].
    pub max_rate_udeg_per_s: i32,
    /// Extrapolation stops this long after the newest sample [µs].
    pub horizon_us: u32,
    /// The estimate is stale this long after the newest sample [µs].
    pub stale_after_us: u32,
    /// Shortest sample span a rate is measured over [µs].
    pub rate_baseline_min_us: u32,
    /// Longest sample span a rate is measured over [µs].
    pub rate_baseline_max_us: u32,
}

impl ElevationConfig {
    /// 0.5 deg/s, 100 ms horizon, stale after 250 ms, rate over 40-400 ms (see module docs).
    pub const DEFAULT: ElevationConfig = ElevationConfig {
        max_rate_udeg_per_s: 500_000,
        horizon_us: 100_000,
        stale_after_us: 250_000,
        rate_baseline_min_us: 40_000,
        rate_baseline_max_us: 400_000,
    };
}

impl Default for ElevationConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// How current an estimate is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ElevationState {
    /// Newest sample within the horizon: sample plus rate × age.
    Tracking,
    /// Past the horizon, not yet stale: held at sample plus rate × horizon.
    Held,
    /// No good sample for the stale time: frozen at the held value, flagged.
    Stale,
}

/// The elevation for one scan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ElevationEstimate {
    /// The elevation, clamped to 0-90 deg.
    pub elevation: Degrees,
    /// The same in micro-degrees.
    pub elevation_udeg: i32,
    /// The measured (bounded) rate used [µdeg/s].
    pub rate_udeg_per_s: i32,
    /// Time since the newest good sample [µs].
    pub age_us: u32,
    /// Tracking, held or stale.
    pub state: ElevationState,
}

impl ElevationEstimate {
    /// True when the estimate differs from the newest sample by extrapolation.
    pub fn extrapolated(&self) -> bool {
        self.rate_udeg_per_s != 0 && self.age_us != 0
    }

    /// True when the elevation link is stale (offsets frozen).
    pub fn is_stale(&self) -> bool {
        self.state == ElevationState::Stale
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Sample {
    udeg: i32,
    at_us: u32,
}

/// Turns 20 Hz elevation samples into a 50 Hz estimate.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ElevationTracker {
    cfg: ElevationConfig,
    /// Newest last; at most [`RING`].
    samples: heapless::Deque<Sample, RING>,
    rate_udeg_per_s: i32,
}

impl ElevationTracker {
    /// A tracker with no sample yet.
    pub const fn new(cfg: ElevationConfig) -> Self {
        Self {
            cfg,
            samples: heapless::Deque::new(),
            rate_udeg_per_s: 0,
        }
    }

    /// Takes a sample decoded at `now_us`. [`ErrorCode::ElevationOutOfRange`] outside
    /// 0-90 deg, and then nothing changes. (Sequence numbers are checked by the link's
    /// [`crate::protocol::AscDecoder`].)
    pub fn accept(&mut self, elevation_udeg: i32, now_us: u32) -> Result<(), ErrorCode> {
        if !(0..=ELEVATION_MAX_UDEG).contains(&elevation_udeg) {
            return Err(ErrorCode::ElevationOutOfRange);
        }
        let sample = Sample {
            udeg: elevation_udeg,
            at_us: now_us,
        };
        if let Some(newest) = self.samples.back() {
            let age = now_us.wrapping_sub(newest.at_us);
            if age > self.cfg.stale_after_us {
                self.samples.clear();
            } else if age < MIN_SEPARATION_US {
                self.samples.pop_back();
            }
        }
        if self.samples.is_full() {
            self.samples.pop_front();
        }
        // Room was made above: this push cannot fail.
        let _ = self.samples.push_back(sample);
        self.rate_udeg_per_s = self.measure_rate();
        Ok(())
    }

    fn measure_rate(&self) -> i32 {
        let (Some(old), Some(new)) = (self.samples.front(), self.samples.back()) else {
            return 0;
        };
        let span_us = new.at_us.wrapping_sub(old.at_us);
        if span_us < self.cfg.rate_baseline_min_us || span_us > self.cfg.rate_baseline_max_us {
            return 0;
        }
        let delta = i64::from(new.udeg) - i64::from(old.udeg);
        let rate = delta.saturating_mul(1_000_000) / i64::from(span_us.max(1));
        let max = i64::from(self.cfg.max_rate_udeg_per_s.max(0));
        i32::try_from(rate.clamp(-max, max)).unwrap_or(0)
    }

    /// The elevation to use in the scan at `now_us`; `None` before the first good sample.
    pub fn estimate(&self, now_us: u32) -> Option<ElevationEstimate> {
        let newest = self.samples.back()?;
        let age_us = now_us.wrapping_sub(newest.at_us);
        let state = if age_us <= self.cfg.horizon_us {
            ElevationState::Tracking
        } else if age_us <= self.cfg.stale_after_us {
            ElevationState::Held
        } else {
            ElevationState::Stale
        };
        let dt_us = age_us.min(self.cfg.horizon_us);
        let step = i64::from(self.rate_udeg_per_s).saturating_mul(i64::from(dt_us)) / 1_000_000;
        let udeg = i64::from(newest.udeg)
            .saturating_add(step)
            .clamp(0, i64::from(ELEVATION_MAX_UDEG));
        let elevation_udeg = i32::try_from(udeg).unwrap_or(newest.udeg);
        Some(ElevationEstimate {
            elevation: udeg_to_degrees(elevation_udeg),
            elevation_udeg,
            rate_udeg_per_s: self.rate_udeg_per_s,
            age_us,
            state,
        })
    }

    /// The bounds in use.
    pub fn config(&self) -> &ElevationConfig {
        &self.cfg
    }
}

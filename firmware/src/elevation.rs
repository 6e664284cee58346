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
//! All time differences use `wrapping_sub` on the wrapping µs clock. Because a difference of
//! wrapping time stamps repeats every 2³² µs (71.6 min), staleness is latched: once
//! [`ElevationTracker::update`] has seen the link stale, the estimate stays stale until a new
//! good sample arrives, however long the silence.

use crate::protocol::{ErrorCode, ELEVATION_MAX_UDEG};
use crate::units::divide::div_i64_u32;
use crate::units::{saturate_i32, wire::div_million_floor, Degrees};

/// Samples kept for the rate measurement.
const RING: usize = 4;
/// Samples closer together than this (same scan) replace each other instead of adding a
/// rate baseline \[µs].
const MIN_SEPARATION_US: u32 = 10_000;

/// The tracker's bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ElevationConfig {
    /// Largest |rate| used for extrapolation [µdeg/s].
    pub max_rate_udeg_per_s: i32,
    /// Extrapolation stops this long after the newest sample \[µs].
    pub horizon_us: u32,
    /// The estimate is stale this long after the newest sample \[µs].
    pub stale_after_us: u32,
    /// Shortest sample span a rate is measured over \[µs].
    pub rate_baseline_min_us: u32,
    /// Longest sample span a rate is measured over \[µs].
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
pub struct ElevationEstimate {
    /// The elevation, clamped to 0-90 deg.
    pub elevation: Degrees,
    /// The same in micro-degrees.
    pub elevation_udeg: i32,
    /// The measured (bounded) rate used [µdeg/s].
    pub rate_udeg_per_s: i32,
    /// Time since the newest good sample \[µs].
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

/// The last [`RING`] samples: a fixed ring whose push overwrites the oldest when full (a
/// `heapless::Deque`'s index bookkeeping cost ~60 instructions more per sample, measured).
#[derive(Clone, Debug)]
struct Samples {
    ring: [Sample; RING],
    /// Slot of the newest sample.
    newest: usize,
    len: usize,
}

impl Samples {
    const fn new() -> Self {
        Self {
            ring: [Sample { udeg: 0, at_us: 0 }; RING],
            newest: 0,
            len: 0,
        }
    }

    fn newest(&self) -> Option<&Sample> {
        if self.len == 0 {
            None
        } else {
            self.ring.get(self.newest)
        }
    }

    fn oldest(&self) -> Option<&Sample> {
        self.iter().next()
    }

    /// Oldest first (`len ≤ RING`: the oldest is the slot `len − 1` behind the newest).
    fn iter(&self) -> impl Iterator<Item = &Sample> {
        (0..self.len).filter_map(move |k| {
            self.ring
                .get((self.newest + RING + 1 + k - self.len) % RING)
        })
    }

    fn clear(&mut self) {
        self.len = 0;
    }

    fn drop_newest(&mut self) {
        if self.len > 0 {
            self.len -= 1;
            self.newest = (self.newest + RING - 1) % RING;
        }
    }

    /// Appends `s`, dropping the oldest when full.
    fn push(&mut self, s: Sample) {
        self.newest = (self.newest + 1) % RING;
        if let Some(slot) = self.ring.get_mut(self.newest) {
            *slot = s;
        }
        self.len = (self.len + 1).min(RING);
    }
}

/// Equal when they hold the same samples in the same order (not the same slots).
impl PartialEq for Samples {
    fn eq(&self, other: &Self) -> bool {
        self.iter().eq(other.iter())
    }
}

impl Eq for Samples {}

/// Turns 20 Hz elevation samples into a 50 Hz estimate.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ElevationTracker {
    cfg: ElevationConfig,
    /// Newest last; at most [`RING`].
    samples: Samples,
    rate_udeg_per_s: i32,
    /// Set by [`Self::update`] once the newest sample is older than the stale time; cleared by
    /// the next good sample.
    stale_latched: bool,
}

impl ElevationTracker {
    /// A tracker with no sample yet.
    pub const fn new(cfg: ElevationConfig) -> Self {
        Self {
            cfg,
            samples: Samples::new(),
            rate_udeg_per_s: 0,
            stale_latched: false,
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
        if let Some(newest) = self.samples.newest() {
            let age = now_us.wrapping_sub(newest.at_us);
            if self.stale_latched || age > self.cfg.stale_after_us {
                self.samples.clear();
            } else if age < MIN_SEPARATION_US {
                self.samples.drop_newest();
            }
        }
        // A full ring drops its oldest sample.
        self.samples.push(sample);
        self.rate_udeg_per_s = self.measure_rate();
        self.stale_latched = false;
        Ok(())
    }

    fn measure_rate(&self) -> i32 {
        let (Some(old), Some(new)) = (self.samples.oldest(), self.samples.newest()) else {
            return 0;
        };
        let span_us = new.at_us.wrapping_sub(old.at_us);
        if span_us < self.cfg.rate_baseline_min_us || span_us > self.cfg.rate_baseline_max_us {
            return 0;
        }
        let delta = i64::from(new.udeg) - i64::from(old.udeg);
        let rate = div_i64_u32(delta.saturating_mul(1_000_000), span_us.max(1)).unwrap_or(0);
        // Saturated to i32 first (the bound is an i32): the clamp in 32 bits.
        let max = self.cfg.max_rate_udeg_per_s.max(0);
        saturate_i32(rate).clamp(-max, max)
    }

    /// The scan's estimate at `now_us`, latching staleness (call once per scan; see the
    /// module docs). `None` before the first good sample.
    pub fn update(&mut self, now_us: u32) -> Option<ElevationEstimate> {
        let est = self.estimate(now_us)?;
        if est.state == ElevationState::Stale {
            self.stale_latched = true;
        }
        Some(est)
    }

    /// The elevation to use at `now_us`, without changing anything; `None` before the first
    /// good sample. Stale if [`Self::update`] has latched staleness.
    pub fn estimate(&self, now_us: u32) -> Option<ElevationEstimate> {
        let newest = self.samples.newest()?;
        let age_us = now_us.wrapping_sub(newest.at_us);
        let state = if self.stale_latched {
            ElevationState::Stale
        } else if age_us <= self.cfg.horizon_us {
            ElevationState::Tracking
        } else if age_us <= self.cfg.stale_after_us {
            ElevationState::Held
        } else {
            ElevationState::Stale
        };
        let dt_us = if self.stale_latched {
            self.cfg.horizon_us
        } else {
            age_us.min(self.cfg.horizon_us)
        };
        // rate · dt / 10⁶, truncated toward zero; |rate| · dt < 2⁶³, division-free.
        let magnitude = div_million_floor(
            u64::from(self.rate_udeg_per_s.unsigned_abs()).saturating_mul(u64::from(dt_us)),
        );
        let magnitude = i64::try_from(magnitude).unwrap_or(i64::MAX);
        let step = if self.rate_udeg_per_s < 0 {
            -magnitude
        } else {
            magnitude
        };
        let udeg = i64::from(newest.udeg)
            .saturating_add(step)
            .clamp(0, i64::from(ELEVATION_MAX_UDEG));
        let elevation_udeg = i32::try_from(udeg).unwrap_or(newest.udeg);
        Some(ElevationEstimate {
            elevation: Degrees::from_udeg(elevation_udeg),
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

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;

    proptest::proptest! {
        /// The ring holds what a bounded deque would (push dropping the oldest when full,
        /// clear, drop the newest), and compares by content, not by slot.
        #[test]
        fn samples_ring_is_a_bounded_deque(ops in proptest::collection::vec(0u8..6, 0..40)) {
            let mut ring = Samples::new();
            let mut model = std::collections::VecDeque::new();
            for (k, op) in ops.iter().enumerate() {
                let s = Sample { udeg: i32::try_from(k).unwrap(), at_us: u32::try_from(k).unwrap() };
                match op {
                    0 => { ring.clear(); model.clear(); }
                    1 => { ring.drop_newest(); model.pop_back(); }
                    _ => {
                        ring.push(s);
                        if model.len() == RING { model.pop_front(); }
                        model.push_back(s);
                    }
                }
                proptest::prop_assert_eq!(ring.newest(), model.back());
                proptest::prop_assert_eq!(ring.oldest(), model.front());
                proptest::prop_assert!(ring.iter().eq(model.iter()));
                let mut fresh = Samples::new();
                for s in model.iter() { fresh.push(*s); }
                proptest::prop_assert_eq!(&fresh, &ring);
            }
        }
    }

    use std::prelude::rust_2021::*;

    const SCAN_US: u32 = 20_000;
    const SAMPLE_US: u32 = 50_000;

    /// Runs a 20 Hz sampled elevation `truth(t_s)` through the tracker at 50 Hz, starting at
    /// clock value `t0`; each sample is stamped with the clock of the first scan after it was
    /// taken. Returns (scan time since start \[s], true elevation \[µdeg], estimate).
    fn run(
        t0: u32,
        seconds: f64,
        truth: impl Fn(f64) -> f64,
        drop_after_s: Option<f64>,
    ) -> Vec<(f64, f64, ElevationEstimate)> {
        let mut tr = ElevationTracker::new(ElevationConfig::DEFAULT);
        let mut out = Vec::new();
        let mut next_sample_us: u64 = 0;
        let scans = (seconds * 1e6 / f64::from(SCAN_US)) as u64;
        for k in 0..scans {
            let t_us = k * u64::from(SCAN_US);
            let now = t0.wrapping_add(t_us as u32);
            while next_sample_us <= t_us {
                let ts = next_sample_us as f64 * 1e-6;
                if drop_after_s.is_none_or(|d| ts < d) {
                    tr.accept(truth(ts).round() as i32, now).unwrap();
                }
                next_sample_us += u64::from(SAMPLE_US);
            }
            if let Some(e) = tr.update(now) {
                let t = t_us as f64 * 1e-6;
                out.push((t, truth(t), e));
            }
        }
        out
    }

    #[test]
    fn nothing_before_the_first_sample() {
        let tr = ElevationTracker::new(ElevationConfig::DEFAULT);
        assert_eq!(tr.estimate(0), None);
    }

    #[test]
    fn out_of_range_samples_are_refused_and_change_nothing() {
        let mut tr = ElevationTracker::new(ElevationConfig::DEFAULT);
        tr.accept(30_000_000, 0).unwrap();
        let before = tr.clone();
        for e in [-1, 90_000_001, i32::MIN, i32::MAX] {
            assert_eq!(tr.accept(e, 50_000), Err(ErrorCode::ElevationOutOfRange));
            assert_eq!(tr, before);
        }
    }

    #[test]
    fn extrapolation_tracks_a_ramp() {
        // 0.2 deg/s upward ramp from 20 deg (a slow track).
        let rate = 200_000.0;
        let truth = |t: f64| 20e6 + rate * t;
        let run = run(0, 10.0, truth, None);
        // After the rate baseline has filled, the estimate lags the truth only by the delay
        // between a sample and the scan that stamps it (≤ 20 ms → ≤ 4000 µdeg at 0.2 deg/s),
        // against up to 70 ms (14 000 µdeg) for the newest sample alone.
        let mut worst: f64 = 0.0;
        let mut worst_hold: f64 = 0.0;
        for (t, truth_udeg, e) in run.iter().filter(|r| r.0 > 0.5) {
            assert_eq!(e.state, ElevationState::Tracking, "t={t}");
            assert!(e.extrapolated() || e.age_us == 0);
            worst = worst.max((f64::from(e.elevation_udeg) - truth_udeg).abs());
            let newest = truth(((t * 1e6) as u64 / 50_000 * 50_000) as f64 * 1e-6);
            worst_hold = worst_hold.max((newest - truth_udeg).abs());
        }
        std::eprintln!(
            "0.2 deg/s ramp: worst error {worst} µdeg extrapolated, {worst_hold} µdeg newest sample"
        );
        assert!(worst <= 4_100.0, "extrapolated error {worst} µdeg");
        assert!(worst_hold >= 9_000.0, "hold-last error {worst_hold} µdeg");
        // The measured rate is within the stamping jitter of the truth.
        let rate_seen = run.last().unwrap().2.rate_udeg_per_s;
        assert!(
            (f64::from(rate_seen) - rate).abs() <= 0.15 * rate,
            "rate {rate_seen}"
        );
    }

    #[test]
    fn rate_is_bounded() {
        let mut tr = ElevationTracker::new(ElevationConfig::DEFAULT);
        tr.accept(10_000_000, 0).unwrap();
        tr.accept(20_000_000, 60_000).unwrap(); // a 10 deg jump: 166 deg/s
        let e = tr.estimate(160_000).unwrap();
        assert_eq!(e.rate_udeg_per_s, 500_000);
        // Extrapolation ≤ rate bound × horizon = 0.05 deg.
        assert_eq!(e.elevation_udeg, 20_000_000 + 50_000);
    }

    #[test]
    fn horizon_hold_then_stale_freeze() {
        let truth = |t: f64| 45e6 - 100_000.0 * t; // −0.1 deg/s
        let run = run(0, 3.0, truth, Some(1.0));
        let at = |t: f64| run.iter().find(|r| (r.0 - t).abs() < 1e-9).unwrap().2;
        // Last sample at 0.95 s (stamped at the 0.96 s scan).
        let tracking = at(1.04);
        assert_eq!(tracking.state, ElevationState::Tracking);
        let held = at(1.1);
        assert_eq!(held.state, ElevationState::Held);
        let held_later = at(1.2);
        assert_eq!(held_later.elevation_udeg, held.elevation_udeg);
        let stale = at(1.3);
        assert_eq!(stale.state, ElevationState::Stale);
        assert!(stale.is_stale());
        // Frozen at the held value: no jump when the link drops, no drift afterwards.
        assert_eq!(stale.elevation_udeg, held.elevation_udeg);
        assert_eq!(at(2.98).elevation_udeg, held.elevation_udeg);
        // Held value = last sample + rate × horizon.
        let last = truth(0.95);
        let expect = last - 100_000.0 * 0.1;
        assert!((f64::from(held.elevation_udeg) - expect).abs() < 1_500.0);
    }

    #[test]
    fn recovery_after_stale_restarts_the_rate() {
        let mut tr = ElevationTracker::new(ElevationConfig::DEFAULT);
        for k in 0..4u32 {
            tr.accept(30_000_000 + 10_000 * k as i32, k * 50_000)
                .unwrap();
        }
        assert!(tr.estimate(150_000).unwrap().rate_udeg_per_s > 0);
        // Link back after 1 s: the old samples give no rate, the new one is used as is.
        tr.accept(31_000_000, 1_150_000).unwrap();
        let e = tr.estimate(1_170_000).unwrap();
        assert_eq!((e.rate_udeg_per_s, e.elevation_udeg), (0, 31_000_000));
        assert_eq!(e.state, ElevationState::Tracking);
    }

    #[test]
    fn two_samples_in_one_scan_keep_the_newer() {
        let mut tr = ElevationTracker::new(ElevationConfig::DEFAULT);
        tr.accept(10_000_000, 0).unwrap();
        tr.accept(10_020_000, 100_000).unwrap();
        tr.accept(10_021_000, 100_000).unwrap();
        let e = tr.estimate(100_000).unwrap();
        assert_eq!(e.elevation_udeg, 10_021_000);
        assert_eq!(e.rate_udeg_per_s, 210_000);
    }

    #[test]
    fn clock_wrap_changes_nothing() {
        let truth = |t: f64| 60e6 + 150_000.0 * t;
        let plain = run(0, 2.0, truth, Some(1.0));
        let wrapped = run(u32::MAX - 300_000, 2.0, truth, Some(1.0));
        assert_eq!(plain.len(), wrapped.len());
        for (a, b) in plain.iter().zip(&wrapped) {
            assert_eq!(a.2, b.2, "t={}", a.0);
        }
        // The wrap falls inside the run (at 0.3 s), while tracking.
        assert!(plain
            .iter()
            .any(|r| r.0 > 0.3 && r.2.state == ElevationState::Tracking));
    }

    #[test]
    fn staleness_survives_a_full_clock_period_of_silence() {
        let mut tr = ElevationTracker::new(ElevationConfig::DEFAULT);
        tr.accept(40_000_000, 0).unwrap();
        tr.accept(40_010_000, 50_000).unwrap();
        let held = tr.update(150_000).unwrap();
        let mut now: u32 = 150_000;
        // Scan every 20 ms for 2³² µs and a bit: the age wraps through "fresh" values.
        let scans = (1u64 << 32) / u64::from(SCAN_US) + 20;
        for _ in 0..scans {
            now = now.wrapping_add(SCAN_US);
            let e = tr.update(now).unwrap();
            if now.wrapping_sub(50_000) > ElevationConfig::DEFAULT.stale_after_us {
                assert_eq!(e.state, ElevationState::Stale);
            }
            assert_eq!(e.elevation_udeg, held.elevation_udeg);
        }
        // Without the latch the wrapped age would look fresh at this instant.
        assert!(tr
            .estimate(50_000u32.wrapping_add(30_000))
            .unwrap()
            .is_stale());
        // A good sample clears it.
        tr.accept(41_000_000, now).unwrap();
        assert_eq!(tr.update(now).unwrap().state, ElevationState::Tracking);
    }

    #[test]
    fn estimate_is_clamped_to_ninety_degrees() {
        let mut tr = ElevationTracker::new(ElevationConfig::DEFAULT);
        tr.accept(89_990_000, 0).unwrap();
        tr.accept(90_000_000, 50_000).unwrap();
        let e = tr.estimate(150_000).unwrap();
        assert_eq!(e.elevation_udeg, 90_000_000);
        assert_eq!(e.elevation, crate::table::ELEVATION_MAX);
    }
}

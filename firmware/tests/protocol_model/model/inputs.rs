//! The input image against §5's interlock table: which safety conditions are present this
//! scan (must, and may where the physics decides), the transducer readings the status must
//! show, and the soft limits.

use firmware::image::{Drives, InputImage, LimitSwitches};
use firmware::protocol::Mode;

use super::spec::*;
use super::{Allowed, Model, Observed, Violations};

impl Model {
    /// The safety bits present and tripped this scan; latches the trips. Where the controller
    /// may or may not show a bit, its choice (within must ⊆ shown ⊆ may) is adopted.
    pub(super) fn safety_inputs(
        &mut self,
        img: &InputImage,
        obs: &Observed,
        physics_may: u32,
        prev_mode: Mode,
        watchdog: bool,
        v: &mut Violations,
    ) -> (u32, u32) {
        let mut safety = Allowed::<u32>::default();
        safety.set(bit::ESTOP, !img.estop_ok, false);
        safety.set(
            bit::DRIVE_FAULT,
            (img.drive_ready != Drives::all() && prev_mode != Mode::Off) || img.output_fault,
            false,
        );
        let (xdcr_must, xdcr_may) = self.transducer_conditions(img, obs);
        safety.set(
            bit::XDCR_FAULT,
            xdcr_must,
            xdcr_may || physics_may & bit::XDCR_FAULT != 0,
        );
        let mut final_edge = false;
        let mut final_held = false;
        for (&l, &prev) in img.limits.iter().zip(&self.prev_limits) {
            let f = l & LimitSwitches::FINAL;
            final_edge |= !f.difference(prev).is_empty();
            final_held |= !f.is_empty();
        }
        self.prev_limits = img.limits.map(|l| l & LimitSwitches::FINAL);
        // FINAL_LIMIT latches on a final switch's rising edge and is active while one is held
        // (§5); from the scan after the edge it is acknowledgeable (§3): only the edge
        // (`tripped` below) refuses an acknowledge that names it.
        safety.set(bit::FINAL_LIMIT, final_held, false);
        safety.set(physics_may & bit::PHYSICS, false, true);
        // What the model can see of the physics: a y pair or z triple whose readings spread by
        // more than half the 1 mm skew tolerance may trip its skew interlock, and so may any in
        // manual (a jog moves one jack's target, the commanded skew, while its measured
        // position lags); a jack whose demand reversed inside the 25-scan following window may
        // trip FOLLOWING_ERR (its commanded travel Σv·T cancels to a few µm, below the measured
        // travel's error from scan-time jitter and quantisation).
        let nm = |j: usize| self.held_words[j].map_or(0, |w| i64::from(w) * 100);
        let manual = prev_mode == Mode::Manual;
        safety.set(
            bit::SKEW_Y,
            false,
            manual || (nm(1) - nm(2)).abs() > 500_000,
        );
        let z = [nm(3), nm(4), nm(5)];
        let spread = z.iter().max().unwrap_or(&0) - z.iter().min().unwrap_or(&0);
        safety.set(bit::SKEW_Z, false, manual || spread > 500_000);
        safety.set(
            bit::FOLLOWING_ERR,
            false,
            self.since_reversal.iter().any(|&n| n <= 30),
        );
        safety.set(bit::WATCHDOG, watchdog, false);
        safety.set(
            bit::SCAN_OVERRUN,
            self.overrun_streak >= OVERRUN_TRIP_SCANS,
            false,
        );
        let (must, may) = (safety.must, safety.may);
        let seen = obs.status.active_interlocks.bits() & bit::SAFETY;
        if seen & must != must || seen & !may != 0 {
            v.push(format!(
                "active safety bits {seen:#06x} ({}): must {must:#06x} ({}), may {may:#06x} \
                 ({})",
                bit::names(seen),
                bit::names(must),
                bit::names(may)
            ));
        }
        let active_safety = must | (seen & may);
        const NAMES: [&str; 10] = [
            "ESTOP",
            "DRIVE_FAULT",
            "XDCR_FAULT",
            "FINAL_LIMIT",
            "FOLLOWING_ERR",
            "SKEW_Y",
            "SKEW_Z",
            "WATCHDOG",
            "SCAN_OVERRUN",
            "RESOLVER_MISMATCH",
        ];
        for (b, name) in NAMES.iter().enumerate() {
            if (active_safety & !must) & (1 << b) != 0 {
                self.stats
                    .choice(&format!("active {name} adopted (physics, edge or band)"));
            }
        }
        let present = active_safety & !bit::FINAL_LIMIT;
        let tripped = present | if final_edge { bit::FINAL_LIMIT } else { 0 };
        for b in 0..16 {
            if tripped & !self.latched & (1 << b) != 0 {
                *self.stats.trips.entry(b).or_default() += 1;
            }
        }
        self.latched |= tripped;
        (present, tripped)
    }

    /// XDCR_FAULT conditions the spec makes exact (fault code, beyond 24 bits, beyond travel ±
    /// margin, home window) as (must, may); `may` adds a 1 µm / 0.001° band at each edge.
    /// A reading beyond the margin is a transducer fault, not a position: the measured value
    /// is held at the last good one (as for the fault code); inside the band either is allowed,
    /// and the model follows the status.
    pub(super) fn transducer_conditions(
        &mut self,
        img: &InputImage,
        obs: &Observed,
    ) -> (bool, bool) {
        let (mut must, mut may) = (false, false);
        // A resolver speed channel (7..13) has no range of its own: only its fault code counts.
        for &w in img.adc_raw.iter().skip(7) {
            must |= !valid_word(w);
        }
        for (ch, &w) in img.adc_raw.iter().enumerate().take(7) {
            if !valid_word(w) {
                must = true;
                continue;
            }
            let (beyond, near) = if ch < 6 {
                let (lo, hi) = TRAVEL_NM[JACK_AXIS[ch]];
                let b = jack_bits(w);
                let band = nm_bits(1_000);
                let top = nm_bits(hi + XDCR_MARGIN_NM);
                let bottom = nm_bits(lo - XDCR_MARGIN_NM);
                (
                    b > top + band || b < bottom - band,
                    b > top - band || b < bottom + band,
                )
            } else {
                let udeg = (i64::from(w) * 100).abs();
                let lim = ROT_LIMIT_UDEG + ROT_MARGIN_UDEG;
                (udeg > lim + 1_000, udeg > lim - 1_000)
            };
            must |= beyond;
            may |= near;
            let good = if beyond {
                false
            } else if near {
                self.stats
                    .choice("reading at the transducer margin: held or taken");
                let shown = if ch < 6 {
                    i64::from(obs.status.jack_position_nm[ch])
                } else {
                    i64::from(obs.status.rotation_udeg)
                };
                let (p, q) = if ch < 6 {
                    bits_nm(jack_bits(w))
                } else {
                    bits_udeg(rot_bits(w))
                };
                shown == p || shown == q
            } else {
                true
            };
            if good {
                self.held_words[ch] = Some(w);
            }
            if ch == 6 && img.rotation_home {
                let udeg = (i64::from(w) * 100).abs();
                must |= udeg > HOME_WINDOW_UDEG + 1_000;
                may |= udeg > HOME_WINDOW_UDEG - 1_000;
            }
        }
        (must, must || may)
    }

    /// The feed cone (1..=3) the measured rotation is at, within the rotation accuracy.
    pub(super) fn cone_at(&self) -> Option<u8> {
        let (udeg, _) = bits_udeg(rot_bits(self.held_words[6]?));
        let i = FEED_UDEG
            .iter()
            .position(|&c| (udeg - c).abs() <= ROT_ACCURACY_UDEG)?;
        Some(i as u8 + 1)
    }

    /// SOFT_LIMIT as (must, may): a reading at or beyond its soft travel limit (±1 µm band;
    /// rotation ±185°, ±0.001°); a held reading only "may".
    pub(super) fn soft_limit(&self, img: &InputImage) -> (bool, bool) {
        let (mut must, mut may) = (false, false);
        for (ch, w) in self.held_words.iter().enumerate() {
            let Some(w) = *w else { continue };
            let valid = img.adc_raw[ch] == w;
            let (beyond, near) = if ch < 6 {
                let (lo, hi) = TRAVEL_NM[JACK_AXIS[ch]];
                let b = jack_bits(w);
                let band = nm_bits(1_000);
                (
                    b > nm_bits(hi) + band || b < nm_bits(lo) - band,
                    b > nm_bits(hi) - band || b < nm_bits(lo) + band,
                )
            } else {
                let u = (i64::from(w) * 100).abs();
                (u > ROT_LIMIT_UDEG + 1_000, u > ROT_LIMIT_UDEG - 1_000)
            };
            must |= beyond && valid;
            may |= beyond || near;
        }
        (must, must || may)
    }

    /// Jack `j`'s held reading against its soft limits: (beyond +, beyond −, near either),
    /// with a 1 µm band.
    pub(super) fn soft_side(&self, j: usize) -> (bool, bool, bool) {
        let Some(w) = self.held_words[j] else {
            return (false, false, false);
        };
        let (lo, hi) = TRAVEL_NM[JACK_AXIS[j]];
        let b = jack_bits(w);
        let band = nm_bits(1_000);
        (
            b >= nm_bits(hi) + band,
            b <= nm_bits(lo) - band,
            b > nm_bits(hi) - band || b < nm_bits(lo) + band,
        )
    }
}

//! Scan steps 1-2: timing, then every input read and checked — the jack transducers and the
//! rotation encoder with their limit switches, the cabinet (e-stop, drive-ready, output
//! faults) and the skew between the jacks of an axis.

use super::Controller;
use crate::image::{
    Drives, InputImage, Jack, LimitSwitches, ADC_FAULT_CODE, ADC_RESOLVER, ADC_ROTATION,
    LIMIT_ROTATION,
};
use crate::interlocks::{
    either, final_limit_edges, switch_inhibit, Axes, InterlockState, Interlocks,
};
use crate::mode::{self, Mode};
use crate::position_loop::Inhibit;
use crate::settings::AxisLimits;
use crate::units::{Degrees, Metres};

impl Controller {
    /// Step 1: the gap since the previous scan (watchdog, a stalled clock) and the previous
    /// scan's execution time (overrun, cycle statistics).
    pub(super) fn check_timing(&mut self, input: &InputImage) {
        let period = self.settings.position_loop.scan_period_us;
        if !self.first_scan {
            let gap = input.now_us.wrapping_sub(self.prev_now_us);
            if gap > self.settings.timeouts.watchdog_us {
                self.interlocks.raise(Interlocks::WATCHDOG, Axes::CABINET);
            }
            // The self-check behind the watchdog feed: scans come a period apart, so a time
            // stamp equal to the previous one means a dead time base. The gap check above
            // cannot see it (the gap is 0), and every timeout of the controller (SRC command,
            // elevation staleness, sequence resync) would freeze; the scan withholds the feed
            // so that the hardware watchdog resets the board (one stale reading alone is
            // shorter than the watchdog's timeout and changes nothing).
            self.clock_stalled = gap == 0;
            if self.stats.record(input.last_exec_us, period) {
                self.interlocks.raise(Interlocks::OVERRUN, Axes::empty());
                self.overrun_run = self.overrun_run.saturating_add(1);
                if self.overrun_run >= self.settings.timeouts.overrun_trip_scans {
                    self.interlocks
                        .raise(Interlocks::SCAN_OVERRUN, Axes::CABINET);
                }
            } else {
                self.overrun_run = 0;
            }
        }
        self.prev_now_us = input.now_us;
    }

    /// Step 2, each jack: transducer word → position (range, stuck, following and resolver
    /// checks), limit switches and soft limits → directional inhibit.
    pub(super) fn read_jacks(&mut self, input: &InputImage) {
        let tol = self.settings.tolerances;
        let travel = self.settings.travel;
        let resolver_words = input.adc_raw.get(ADC_RESOLVER).unwrap_or(&[]);
        // The drives enabled over the interval since the last sample: last scan's outputs.
        let enabled = self.out.enables;
        // (Not `Drives::JACKS.iter()`: bitflags' iterator searches its named flags, ~20
        // instructions a jack.)
        for (((j, &raw), &lim), &jack) in self
            .jacks
            .iter_mut()
            .zip(input.adc_raw.iter())
            .zip(input.limits.iter())
            .zip(Jack::ALL.iter())
        {
            let axis = Axes::jack(jack);
            let drive = Drives::jack(jack);
            let limits = travel.for_jack(jack);
            let was_valid = j.valid;
            j.prev_measured_m = j.measured_m;
            let reading = Metres::from_transducer_word(raw).filter(|p| {
                *p >= limits.min_m - tol.transducer_margin_m
                    && *p <= limits.max_m + tol.transducer_margin_m
            });
            j.valid = reading.is_some();
            match reading {
                Some(p) => j.measured_m = p,
                None => self.interlocks.raise(Interlocks::XDCR_FAULT, axis),
            }
            if self.first_scan {
                j.prev_measured_m = j.measured_m;
                j.hold_at_measured();
            }
            let v = j.pos_loop.speed_m_per_s();
            let driven = v.abs() >= tol.driven_speed_m_per_s;
            if j.stuck.update(raw, driven, tol.stuck_scans) {
                self.interlocks.raise(Interlocks::XDCR_FAULT, axis);
            }
            let step = self.period.travel(v);
            if j.progress.update(
                j.prev_measured_m,
                j.measured_m,
                driven && j.valid,
                step,
                tol.following_window_scans,
                tol.following_min_progress,
            ) {
                self.interlocks.raise(Interlocks::FOLLOWING_ERR, axis);
            }
            let speed = resolver_words
                .get(jack.index())
                .and_then(|&w| self.gains.resolver.speed(w));
            if speed.is_none() {
                self.interlocks.raise(Interlocks::XDCR_FAULT, axis);
            }
            if j.resolver.update(
                j.prev_measured_m,
                j.measured_m,
                speed,
                enabled.contains(drive) && j.valid && was_valid,
                &self.resolver_limits,
            ) {
                self.interlocks.raise(Interlocks::RESOLVER_MISMATCH, axis);
            }
            j.inhibit = limit_checks(&mut self.interlocks, lim, &mut j.prev_limits, axis);
            let soft = soft_inhibit(j.measured_m, &limits);
            if soft.positive || soft.negative {
                self.interlocks.raise(Interlocks::SOFT_LIMIT, axis);
            }
            j.inhibit = either(j.inhibit, soft);
        }
    }

    /// Step 2, the rotation: encoder word → angle (range, home window, stuck and following
    /// checks), limit switches and soft limits → directional inhibit.
    pub(super) fn read_rotation(&mut self, input: &InputImage) {
        let r = self.settings.rotation;
        let axis = &mut self.rotation;
        let raw = input
            .adc_raw
            .get(ADC_ROTATION)
            .copied()
            .unwrap_or(ADC_FAULT_CODE);
        let reading = Degrees::from_encoder_word(raw).filter(|a| {
            *a >= r.min_deg - r.transducer_margin_deg && *a <= r.max_deg + r.transducer_margin_deg
        });
        axis.valid = reading.is_some();
        match reading {
            Some(a) => axis.measured_deg = a,
            None => self
                .interlocks
                .raise(Interlocks::XDCR_FAULT, Axes::ROTATION),
        }
        if self.first_scan {
            axis.profile.hold_at(axis.measured_deg);
        }
        if input.rotation_home
            && r.home_window_deg > Degrees::ZERO
            && (axis.measured_deg - r.home_deg).abs() > r.home_window_deg
        {
            self.interlocks
                .raise(Interlocks::XDCR_FAULT, Axes::ROTATION);
        }
        let driven = axis.profile.speed_cmd().abs() >= axis.driven_deg_per_s;
        if axis
            .stuck
            .update(raw, driven, self.settings.tolerances.stuck_scans)
        {
            self.interlocks
                .raise(Interlocks::XDCR_FAULT, Axes::ROTATION);
        }
        if mode::drives_enabled(self.mode)
            && (axis.profile.profile_deg() - axis.measured_deg).abs() > r.following_tolerance_deg
        {
            self.interlocks
                .raise(Interlocks::FOLLOWING_ERR, Axes::ROTATION);
        }
        let lim = input
            .limits
            .get(LIMIT_ROTATION)
            .copied()
            .unwrap_or(LimitSwitches::all());
        let sw = limit_checks(
            &mut self.interlocks,
            lim,
            &mut axis.prev_limits,
            Axes::ROTATION,
        );
        let soft = Inhibit {
            positive: axis.measured_deg >= r.max_deg,
            negative: axis.measured_deg <= r.min_deg,
        };
        if soft.positive || soft.negative {
            self.interlocks
                .raise(Interlocks::SOFT_LIMIT, Axes::ROTATION);
        }
        axis.inhibit = either(sw, soft);
    }

    /// Step 2, the cabinet: e-stop loop, a failed output write of the previous scan,
    /// drive-ready (watched in every mode but off).
    pub(super) fn check_cabinet(&mut self, input: &InputImage) {
        if !input.estop_ok {
            self.interlocks.raise(Interlocks::ESTOP, Axes::CABINET);
        }
        self.drives_all_ready = input.drive_ready.is_all() && input.estop_ok;
        if input.output_fault {
            self.interlocks
                .raise(Interlocks::DRIVE_FAULT, Axes::CABINET);
        }
        if self.mode != Mode::Off {
            let missing = !input.drive_ready;
            if !missing.is_empty() {
                self.interlocks
                    .raise(Interlocks::DRIVE_FAULT, Axes::of_drives(missing));
            }
        }
    }

    /// Step 2, skew: the following errors of the jacks of one axis must agree within the
    /// tolerance (a commanded skew is no fault: the errors are reference − measured, and the
    /// axis reference moves its jacks together, `super::reference`); in standby and auto the
    /// measured skew itself must also be within the absolute limit, whatever was commanded
    /// (manual is where a skew beyond it is jogged back, see `jog_targets`).
    pub(super) fn check_skew(&mut self) {
        let tol = self.settings.tolerances.skew_m;
        let [_, y1, y2, z1, z2, z3] = &self.jacks;
        if y1.valid && y2.valid && (y1.following_m() - y2.following_m()).abs() > tol {
            self.interlocks.raise(Interlocks::SKEW_Y, Axes::Y);
        }
        if z1.valid && z2.valid && z3.valid {
            let (a, b, c) = (z1.following_m(), z2.following_m(), z3.following_m());
            if a.max(b).max(c) - a.min(b).min(c) > tol {
                self.interlocks.raise(Interlocks::SKEW_Z, Axes::Z);
            }
        }
        if matches!(self.mode, Mode::Standby | Mode::Auto) {
            let abs = self.settings.tolerances.skew_abs_m;
            let (y, z) = self.measured_skews();
            if y > abs {
                self.interlocks.raise(Interlocks::SKEW_Y, Axes::Y);
            }
            if z > abs {
                self.interlocks.raise(Interlocks::SKEW_Z, Axes::Z);
            }
        }
    }

    /// The measured skew of the y pair (|y1 − y2|) and of the z triple (max − min). A faulty
    /// transducer's jack counts at its last good reading (its fault trips on its own).
    fn measured_skews(&self) -> (Metres, Metres) {
        let [_, y1, y2, z1, z2, z3] = &self.jacks;
        let (a, b, c) = (z1.measured_m, z2.measured_m, z3.measured_m);
        (
            (y1.measured_m - y2.measured_m).abs(),
            a.max(b).max(c) - a.min(b).min(c),
        )
    }

    /// No axis is skewed beyond the absolute limit (a request into standby or auto needs it).
    pub(super) fn skew_within_limit(&self) -> bool {
        let abs = self.settings.tolerances.skew_abs_m;
        let (y, z) = self.measured_skews();
        y <= abs && z <= abs
    }
}

/// Limit-switch checks of one axis: pre-limits inhibit, final limits latch on their rising
/// edge; returns the directional inhibit. Out of line, with the usual case (no switch made)
/// first: inlined into the seven axes' unrolled checks it cost ~24 instructions an axis and
/// ~400 B of flash; so it costs ~12 (measured with the self-test).
#[inline(never)]
fn limit_checks(
    il: &mut InterlockState,
    lim: LimitSwitches,
    prev: &mut LimitSwitches,
    axis: Axes,
) -> Inhibit {
    let prev_lim = core::mem::replace(prev, lim);
    if lim.is_empty() {
        // No edge, no bit, no inhibit.
        return Inhibit::default();
    }
    if !final_limit_edges(prev_lim, lim).is_empty() {
        il.latch_edge(Interlocks::FINAL_LIMIT, axis);
    }
    if lim.intersects(LimitSwitches::FINAL) {
        il.raise(Interlocks::FINAL_LIMIT, axis);
    }
    if lim.intersects(LimitSwitches::PRE) {
        il.raise(Interlocks::PRE_LIMIT, axis);
    }
    switch_inhibit(lim)
}

/// The soft travel limits as a directional inhibit: at or beyond a limit, no motion further
/// out.
fn soft_inhibit(pos: Metres, l: &AxisLimits) -> Inhibit {
    Inhibit {
        positive: pos >= l.max_m,
        negative: pos <= l.min_m,
    }
}

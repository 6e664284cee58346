//! Scan step 8, first half: the output image. The safe state (rate 0, drives disabled, brakes
//! set) whenever the drives are not enabled or a safety interlock requires it; otherwise every
//! DAC word (a jack's is 0 until its brake is known free, `jacks`), enable and brake
//! release: a jack's brake as its [`crate::brake::Brake`] says, the rotation pair's released
//! while its drives are enabled (its preload holds the ring). The watchdog is fed unless the scan's
//! self-check failed (the scan clock did not advance since the previous scan: see `inputs`).

use super::Controller;
use crate::image::{Drives, DAC_CHANNELS, DAC_ROTATION_A, DAC_ROTATION_B};

impl Controller {
    /// Step 8: the output image from this scan's DAC words (`rot_a`, `rot_b`: the rotation
    /// pair).
    pub(super) fn write_outputs(&mut self, enabled: bool, rot_a: i16, rot_b: i16) {
        let safe = !enabled || self.interlocks.safe_state_required();
        if safe {
            self.out.dac_words = [0; DAC_CHANNELS];
            self.out.enables = Drives::empty();
            self.out.brakes_released = Drives::empty();
            for j in self.jacks.iter_mut() {
                j.stop();
            }
        } else {
            let mut released = Drives::ROTATION;
            for ((w, j), drive) in self
                .out
                .dac_words
                .iter_mut()
                .zip(self.jacks.iter())
                .zip(Drives::JACKS.iter())
            {
                *w = j.dac;
                released.set(drive, j.brake.coil_on());
            }
            if let Some(w) = self.out.dac_words.get_mut(DAC_ROTATION_A) {
                *w = rot_a;
            }
            if let Some(w) = self.out.dac_words.get_mut(DAC_ROTATION_B) {
                *w = rot_b;
            }
            self.out.enables = Drives::all();
            self.out.brakes_released = released;
        }
        self.out.feed_watchdog = !self.clock_stalled;
    }
}

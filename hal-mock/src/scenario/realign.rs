//! The operator's way back from a racked axis. A jack that ran on with its coupling broken
//! leaves its axis skewed by millimetres; after the repair and the acknowledge the SRDC refuses
//! standby and auto while the measured skew exceeds `tolerances.skew_abs_m`, and only a manual
//! jog that reduces the skew is allowed (PROTOCOL.md §0x02, §0x04). [`Realign`] does what the
//! operator at the SRC would: from off, ask for manual, jog the jack that is furthest from
//! where auto puts it (command + table at the reported elevation) towards the other jacks of
//! its axis at full speed ([`JOG_PERMILLE`]), stop once the axis is within half the skew tolerance, and ask for
//! the mode it was in before. It reads only what the SRC sees: the status over the link and
//! the table it downloaded.

use firmware::image::{Jack, JACKS};
use firmware::protocol::{Jog, JogAxis, Mode, SrcMessage, Status};
use firmware::settings::Settings;
use firmware::table::OffsetTable;
use firmware::units::Degrees;

use crate::src_sim::SrcSim;

/// The jog's speed [‰ of the speed limit]: full. The jack being taken back is often a little
/// slower than nominal (the realistic plant's spread); the firmware holds a jog target that
/// leads its jack by more than twice the P loop's saturation, so its lag cannot grow into
/// the skew trip (before that rule, this jog tripped SKEW_Y 4 s in).
pub const JOG_PERMILLE: i16 = 1000;

/// Where the procedure is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Step {
    /// Watching for a racked axis.
    Watching,
    /// Manual asked for; the jog of `jack` towards its axis (`sign` of the jog) once in it.
    ToManual { jack: Jack, sign: i16 },
    /// Jogging `jack` back.
    Jogging { jack: Jack },
}

/// The realignment procedure; call [`Realign::tick`] once a scan after the acknowledge.
#[derive(Clone, Copy, Debug)]
pub struct Realign {
    abs_nm: i64,
    done_nm: i64,
    resume: Mode,
    step: Step,
    realigned: u32,
    /// Auto (the resume mode) asked for again in the last tick.
    resumed: bool,
}

/// Measured skew of each axis (y pair: |y1 − y2|; z triple: max − min) from a status \[nm].
fn skews_nm(p: &[i32; JACKS]) -> [i64; 2] {
    let spread = |r: core::ops::Range<usize>| {
        let v = p.get(r).unwrap_or(&[]);
        let hi = v.iter().copied().max().unwrap_or(0);
        let lo = v.iter().copied().min().unwrap_or(0);
        i64::from(hi) - i64::from(lo)
    };
    [spread(1..3), spread(3..6)]
}

impl Realign {
    /// For the SRDC's `settings`; once realigned, ask for `resume` again.
    pub fn new(settings: &Settings, resume: Mode) -> Self {
        let nm = |m: firmware::units::Metres| (m.to_f64() * 1e9).round() as i64;
        Self {
            abs_nm: nm(settings.tolerances.skew_abs_m),
            done_nm: nm(settings.tolerances.skew_m) / 2,
            resume,
            step: Step::Watching,
            realigned: 0,
            resumed: false,
        }
    }

    /// Axes taken back so far.
    pub fn realigned(&self) -> u32 {
        self.realigned
    }

    /// True if the last tick asked for the resume mode again.
    pub fn resumed(&self) -> bool {
        self.resumed
    }

    /// One scan of the procedure, on the SRC's last status and its table.
    pub fn tick(&mut self, src: &mut SrcSim, table: &OffsetTable) {
        self.resumed = false;
        let Some(st) = src.last_status().copied() else {
            return;
        };
        match self.step {
            Step::Watching => {
                let calm =
                    st.latched_interlocks.is_empty() && matches!(st.mode, Mode::Off | Mode::Manual);
                if let (true, Some((jack, sign))) = (calm, self.racked(&st, src, table)) {
                    src.request_mode(Mode::Manual);
                    self.step = Step::ToManual { jack, sign };
                }
            }
            Step::ToManual { jack, sign } => {
                if st.mode == Mode::Manual {
                    src.send_control(SrcMessage::Jog(Jog {
                        axis: JogAxis::Jack(jack),
                        speed_permille: JOG_PERMILLE * sign,
                    }));
                    self.step = Step::Jogging { jack };
                }
            }
            Step::Jogging { jack } => {
                let axis = usize::from(jack.index() >= Jack::Z1.index());
                let skew = skews_nm(&st.jack_position_nm).get(axis).copied();
                if st.mode != Mode::Manual || skew.is_some_and(|s| s <= self.done_nm) {
                    src.send_control(SrcMessage::Jog(Jog {
                        axis: JogAxis::Jack(jack),
                        speed_permille: 0,
                    }));
                    src.request_mode(self.resume);
                    self.resumed = true;
                    self.realigned += 1;
                    self.step = Step::Watching;
                }
            }
        }
    }

    /// The jack to jog and the jog's sign, if an axis is skewed beyond the absolute limit:
    /// of the racked axis, the jack furthest from where auto puts it, towards the middle of
    /// the others.
    fn racked(&self, st: &Status, src: &SrcSim, table: &OffsetTable) -> Option<(Jack, i16)> {
        let p = st.jack_position_nm;
        let [y, z] = skews_nm(&p);
        let (jacks, axis): (&[Jack], u8) = if y > self.abs_nm {
            (&[Jack::Y1, Jack::Y2], 0)
        } else if z > self.abs_nm {
            (&[Jack::Z1, Jack::Z2, Jack::Z3], 1)
        } else {
            return None;
        };
        let c = src.command();
        let o = table.offsets_at(Degrees::from_udeg(st.elevation_udeg)).ok();
        let nm = |m: firmware::units::Metres| (m.to_f64() * 1e9).round() as i64;
        let expected = if axis == 0 {
            i64::from(c.y_nm) + o.map_or(0, |o| nm(o.y))
        } else {
            i64::from(c.z_nm) + o.map_or(0, |o| nm(o.z))
        };
        let at = |j: Jack| i64::from(p.get(j.index()).copied().unwrap_or(0));
        let jack = jacks
            .iter()
            .copied()
            .max_by_key(|&j| (at(j) - expected).abs())?;
        let others: Vec<i64> = jacks
            .iter()
            .filter(|&&j| j != jack)
            .map(|&j| at(j))
            .collect();
        let middle = others.iter().sum::<i64>() / others.len().max(1) as i64;
        Some((jack, if middle > at(jack) { 1 } else { -1 }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skews_of_a_status() {
        let p = [5, 1_000, -2_500, 10, 40, -20];
        assert_eq!(skews_nm(&p), [3_500, 60]);
    }
}

//! Fault injection: what can go wrong in the plant.
//!
//! A [`Fault`] names one physical failure that acts inside [`super::Assembly`]: a stuck,
//! out-of-range or dead transducer, a drive fault, a seized jackscrew, a broken coupling, a
//! failed limit switch, the e-stop. [`FaultSet`] is what is active now; the assembly reads it
//! at every step. When a fault happens is not the plant's business: the HIL's fault schedule
//! (`hal_mock::faults`) switches plant faults and the cabinet's own (links, table download,
//! scan time) on one time line.

use super::limits::{LimitSwitch, LimitSwitches};
use crate::assembly::{DRIVES, JACKS, LIMIT_AXES, SENSOR_CHANNELS};

/// One injectable failure. Channel and drive numbers follow `firmware::image`: jacks
/// `x, y1, y2, z1, z2, z3` are 0..6, the rotation encoder is sensor channel 6, rotation drives
/// A and B are drives 6 and 7, the rotation axis is limit axis 6.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// The transducer (or the rotation encoder, channel 6) keeps reporting the value it had when
    /// the fault began, whatever the axis does.
    TransducerStuck {
        /// Sensor channel 0..7.
        channel: usize,
    },
    /// The transducer reports a value far outside the physical travel
    /// ([`TransducerSpec::out_of_range_value`](super::transducer::TransducerSpec::out_of_range_value)).
    TransducerOutOfRange {
        /// Sensor channel 0..7.
        channel: usize,
    },
    /// The transducer reports no valid reading at all (broken wire, converter fault): the ADC
    /// shows its fault code.
    TransducerDead {
        /// Sensor channel 0..7.
        channel: usize,
    },
    /// The amplifier trips: it produces no armature voltage (the motor coasts, current decays)
    /// and its drive-ready signal drops.
    DriveFault {
        /// Drive 0..8.
        drive: usize,
    },
    /// The jackscrew seizes: the jack's output no longer moves; the motor stalls against it.
    Jam {
        /// Jack 0..6.
        jack: usize,
    },
    /// The coupling between gearbox and jackscrew breaks: the motor spins free (its resolver
    /// shows speed), the jackscrew is left to itself and held by its self-locking worm gear.
    BrokenCoupling {
        /// Jack 0..6.
        jack: usize,
    },
    /// A limit switch fails open in the sense of the brief: it no longer reports when actuated
    /// (its contact reads "not tripped" whatever the position).
    LimitSwitchFailedOpen {
        /// Limit axis 0..7.
        axis: usize,
        /// Which switch.
        switch: LimitSwitch,
    },
    /// The wire to a limit switch breaks: with normally-closed wiring it reads "tripped" for
    /// ever (the fail-safe failure, the counterpart of [`Fault::LimitSwitchFailedOpen`]).
    LimitSwitchWireBroken {
        /// Limit axis 0..7.
        axis: usize,
        /// Which switch.
        switch: LimitSwitch,
    },
    /// The e-stop is pressed: its loop opens and (if
    /// [`LoadParams::estop_cuts_power`](super::config::LoadParams::estop_cuts_power)) the hard-wired chain disables every
    /// amplifier and sets every brake, whatever the controller writes.
    EStop,
}

/// Why a fault was refused. Nothing is changed when one is returned.
#[derive(Clone, Debug, PartialEq)]
pub enum FaultError {
    /// A channel, drive, jack or axis number out of range: the name of the field and its value.
    IndexOutOfRange {
        /// The field (`"channel"`, `"drive"`, `"jack"`, `"axis"`).
        field: &'static str,
        /// The value given.
        value: usize,
    },
}

impl core::fmt::Display for FaultError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FaultError::IndexOutOfRange { field, value } => {
                write!(f, "fault {field} {value} is out of range")
            }
        }
    }
}

impl std::error::Error for FaultError {}

impl Fault {
    /// Checks the fault's numbers.
    pub fn validate(&self) -> Result<(), FaultError> {
        let check = |field: &'static str, value: usize, n: usize| {
            if value < n {
                Ok(())
            } else {
                Err(FaultError::IndexOutOfRange { field, value })
            }
        };
        match *self {
            Fault::TransducerStuck { channel }
            | Fault::TransducerOutOfRange { channel }
            | Fault::TransducerDead { channel } => check("channel", channel, SENSOR_CHANNELS),
            Fault::DriveFault { drive } => check("drive", drive, DRIVES),
            Fault::Jam { jack } | Fault::BrokenCoupling { jack } => check("jack", jack, JACKS),
            Fault::LimitSwitchFailedOpen { axis, .. }
            | Fault::LimitSwitchWireBroken { axis, .. } => check("axis", axis, LIMIT_AXES),
            Fault::EStop => Ok(()),
        }
    }
}

/// The faults active at one instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultSet {
    /// Per sensor channel: reading frozen.
    pub transducer_stuck: [bool; SENSOR_CHANNELS],
    /// Per sensor channel: reading out of range.
    pub transducer_out_of_range: [bool; SENSOR_CHANNELS],
    /// Per sensor channel: no valid reading.
    pub transducer_dead: [bool; SENSOR_CHANNELS],
    /// Per drive: amplifier tripped.
    pub drive_fault: [bool; DRIVES],
    /// Per jack: jackscrew seized.
    pub jam: [bool; JACKS],
    /// Per jack: coupling broken.
    pub broken_coupling: [bool; JACKS],
    /// Per limit axis: switches that no longer report.
    pub limit_failed_open: [LimitSwitches; LIMIT_AXES],
    /// Per limit axis: switches whose wire is broken, reading tripped.
    pub limit_wire_broken: [LimitSwitches; LIMIT_AXES],
    /// E-stop pressed.
    pub estop: bool,
}

impl FaultSet {
    /// No fault active.
    pub fn none() -> Self {
        Self::default()
    }

    /// Switches `fault` on (`active = true`) or off. Out-of-range numbers are refused and change
    /// nothing.
    pub fn set(&mut self, fault: Fault, active: bool) -> Result<(), FaultError> {
        fault.validate()?;
        let flag = |slot: Option<&mut bool>| {
            if let Some(s) = slot {
                *s = active;
            }
        };
        let switches = |slot: Option<&mut LimitSwitches>, switch: LimitSwitch| {
            if let Some(s) = slot {
                s.set(switch, active);
            }
        };
        match fault {
            Fault::TransducerStuck { channel } => flag(self.transducer_stuck.get_mut(channel)),
            Fault::TransducerOutOfRange { channel } => {
                flag(self.transducer_out_of_range.get_mut(channel))
            }
            Fault::TransducerDead { channel } => flag(self.transducer_dead.get_mut(channel)),
            Fault::DriveFault { drive } => flag(self.drive_fault.get_mut(drive)),
            Fault::Jam { jack } => flag(self.jam.get_mut(jack)),
            Fault::BrokenCoupling { jack } => flag(self.broken_coupling.get_mut(jack)),
            Fault::LimitSwitchFailedOpen { axis, switch } => {
                switches(self.limit_failed_open.get_mut(axis), switch)
            }
            Fault::LimitSwitchWireBroken { axis, switch } => {
                switches(self.limit_wire_broken.get_mut(axis), switch)
            }
            Fault::EStop => self.estop = active,
        }
        Ok(())
    }

    /// True when any fault at all is active.
    pub fn any(&self) -> bool {
        *self != Self::none()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_numbers_are_refused_and_change_nothing() {
        let mut set = FaultSet::none();
        assert_eq!(
            set.set(Fault::Jam { jack: 6 }, true),
            Err(FaultError::IndexOutOfRange {
                field: "jack",
                value: 6
            })
        );
        assert!(set.set(Fault::DriveFault { drive: 8 }, true).is_err());
        assert!(set.set(Fault::TransducerDead { channel: 7 }, true).is_err());
        assert!(!set.any());
    }

    #[test]
    fn faults_switch_on_and_off() {
        let mut set = FaultSet::none();
        let switch = Fault::LimitSwitchFailedOpen {
            axis: 6,
            switch: LimitSwitch::FinalNeg,
        };
        assert!(set.set(switch, true).is_ok());
        assert!(set.set(Fault::Jam { jack: 4 }, true).is_ok());
        assert_eq!(
            set.limit_failed_open[6],
            LimitSwitches::NONE.with(LimitSwitch::FinalNeg)
        );
        assert!(set.jam[4] && set.any());
        assert!(set.set(switch, false).is_ok());
        assert!(set.set(Fault::Jam { jack: 4 }, false).is_ok());
        assert!(!set.any());
    }
}

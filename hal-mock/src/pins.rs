//! Digital inputs and outputs wired to the harness.
//!
//! One input type and one output type (the cabinet holds arrays of one pin type), each told at
//! construction which signal it is wired to. Inputs follow the normally-closed convention of
//! `firmware::image`: limit switches, e-stop and drive-ready read **high when the circuit is
//! closed** (OK) and low when it is open (tripped, pressed, faulted or a broken wire). The
//! rotation home switch is a plain normally-open sensor: high when actuated.

use core::convert::Infallible;

use embedded_hal::digital::{ErrorType, InputPin, OutputPin};
use firmware::image::LimitSwitches;

use crate::harness::SharedHarness;

/// The field signal an input pin is wired to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputSignal {
    /// A limit switch: `axis` 0..7 (six jacks, rotation), `bit` one of the
    /// `firmware::image::LimitSwitches`. High = circuit closed = not tripped.
    Limit {
        /// Axis index.
        axis: usize,
        /// The switch.
        bit: LimitSwitches,
    },
    /// Drive-ready contact of drive 0..8. High = ready.
    DriveReady(usize),
    /// The e-stop loop. High = closed (not pressed).
    EStop,
    /// The rotation home sensor. High = at home.
    RotationHome,
    /// Not connected: reads low (as an open normally-closed circuit would).
    Unconnected,
}

/// The field actuator an output pin drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputSignal {
    /// Enable of drive 0..8 (high = enabled).
    Enable(usize),
    /// Brake release of drive 0..8 (high = released; low = brake set, fail-safe).
    BrakeRelease(usize),
}

/// A digital input of the controller board.
pub struct MockInput {
    harness: SharedHarness,
    signal: InputSignal,
}

impl MockInput {
    /// An input wired to `signal`.
    pub fn new(harness: SharedHarness, signal: InputSignal) -> Self {
        Self { harness, signal }
    }

    /// The signal this pin is wired to.
    pub fn signal(&self) -> InputSignal {
        self.signal
    }

    fn level(&self) -> bool {
        let h = self.harness.borrow();
        match self.signal {
            InputSignal::Limit { axis, bit } => h
                .limits_open
                .get(axis)
                .is_some_and(|&open| open & bit.bits() == 0),
            InputSignal::DriveReady(d) => d < 8 && (h.drive_ready >> d) & 1 == 1,
            InputSignal::EStop => h.estop_ok,
            InputSignal::RotationHome => h.rotation_home,
            InputSignal::Unconnected => false,
        }
    }
}

impl ErrorType for MockInput {
    type Error = Infallible;
}

impl InputPin for MockInput {
    fn is_high(&mut self) -> Result<bool, Infallible> {
        Ok(self.level())
    }

    fn is_low(&mut self) -> Result<bool, Infallible> {
        Ok(!self.level())
    }
}

/// A digital output of the controller board.
pub struct MockOutput {
    harness: SharedHarness,
    signal: OutputSignal,
}

impl MockOutput {
    /// An output driving `signal`.
    pub fn new(harness: SharedHarness, signal: OutputSignal) -> Self {
        Self { harness, signal }
    }

    fn set(&mut self, high: bool) {
        let mut h = self.harness.borrow_mut();
        let (bits, d) = match self.signal {
            OutputSignal::Enable(d) => (&mut h.enables, d),
            OutputSignal::BrakeRelease(d) => (&mut h.brakes_released, d),
        };
        if d < 8 {
            if high {
                *bits |= 1 << d;
            } else {
                *bits &= !(1 << d);
            }
        }
    }
}

impl ErrorType for MockOutput {
    type Error = Infallible;
}

impl OutputPin for MockOutput {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.set(false);
        Ok(())
    }

    fn set_high(&mut self) -> Result<(), Infallible> {
        self.set(true);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::harness::Harness;

    #[test]
    fn normally_closed_inputs_read_high_when_ok() {
        let h = Harness::new().shared();
        let mut pre = MockInput::new(
            h.clone(),
            InputSignal::Limit {
                axis: 3,
                bit: LimitSwitches::PRE_POS,
            },
        );
        let mut fin = MockInput::new(
            h.clone(),
            InputSignal::Limit {
                axis: 3,
                bit: LimitSwitches::FINAL_NEG,
            },
        );
        let mut estop = MockInput::new(h.clone(), InputSignal::EStop);
        let mut ready = MockInput::new(h.clone(), InputSignal::DriveReady(7));
        assert!(pre.is_high().unwrap() && fin.is_high().unwrap());
        assert!(estop.is_high().unwrap() && ready.is_high().unwrap());
        {
            let mut hm = h.borrow_mut();
            hm.limits_open[3] = LimitSwitches::PRE_POS.bits();
            hm.estop_ok = false;
            hm.drive_ready = 0x7F;
        }
        assert!(pre.is_low().unwrap());
        assert!(fin.is_high().unwrap());
        assert!(estop.is_low().unwrap());
        assert!(ready.is_low().unwrap());
        let mut nc = MockInput::new(h, InputSignal::Unconnected);
        assert!(nc.is_low().unwrap());
    }

    #[test]
    fn outputs_set_and_clear_their_bit() {
        let h = Harness::new().shared();
        let mut en = MockOutput::new(h.clone(), OutputSignal::Enable(2));
        let mut br = MockOutput::new(h.clone(), OutputSignal::BrakeRelease(6));
        en.set_high().unwrap();
        br.set_high().unwrap();
        assert_eq!(h.borrow().enables, 0b100);
        assert_eq!(h.borrow().brakes_released, 0b100_0000);
        assert!(!h.borrow().drive_powered(2));
        br.set_low().unwrap();
        en.set_low().unwrap();
        assert_eq!((h.borrow().enables, h.borrow().brakes_released), (0, 0));
    }
}

//! The cabinet's wiring: the full set of board devices of one virtual cabinet, wired to one
//! harness and two links, and which field switch lands on which controller input.

use firmware::image::{
    DRIVES, LIMIT_AXES, LIMIT_FINAL_NEG, LIMIT_FINAL_POS, LIMIT_PRE_NEG, LIMIT_PRE_POS,
};
use plant_sim::assembly::{LimitSwitch, LimitSwitches};

use crate::adc::MockAdc;
use crate::clock::MockClock;
use crate::dac::MockDac;
use crate::harness::SharedHarness;
use crate::pins::{InputSignal, MockInput, MockOutput, OutputSignal};
use crate::serial::{SerialPort, SharedLink};
use crate::watchdog::MockWatchdog;

/// Each of an axis's four limit switches and the controller's limit bit it is wired to, in the
/// order of the cabinet's pin arrays: pre +, pre −, final +, final −.
pub const LIMIT_WIRING: [(LimitSwitch, u8); 4] = [
    (LimitSwitch::PrePos, LIMIT_PRE_POS),
    (LimitSwitch::PreNeg, LIMIT_PRE_NEG),
    (LimitSwitch::FinalPos, LIMIT_FINAL_POS),
    (LimitSwitch::FinalNeg, LIMIT_FINAL_NEG),
];

/// The controller's limit bits (`firmware::image::LIMIT_*`, set = circuit open) for what an
/// axis's switch wires read.
pub fn limit_bits(read: LimitSwitches) -> u8 {
    LIMIT_WIRING
        .iter()
        .filter(|(switch, _)| read.contains(*switch))
        .fold(0, |bits, (_, bit)| bits | bit)
}

/// Every device of the controller board, ready to hand to `firmware::cabinet::Cabinet`.
pub struct Devices {
    /// Limit switches per axis (six jacks, rotation), in [`LIMIT_WIRING`] order.
    pub limits: [[MockInput; 4]; LIMIT_AXES],
    /// Drive-ready contacts (six jacks, rotation A, B).
    pub drive_ready: [MockInput; DRIVES],
    /// The e-stop loop.
    pub estop: MockInput,
    /// The rotation home sensor.
    pub rotation_home: MockInput,
    /// Drive enables.
    pub enables: [MockOutput; DRIVES],
    /// Brake releases.
    pub brakes: [MockOutput; DRIVES],
    /// Transducer ADC.
    pub adc: MockAdc,
    /// Rate-command DAC.
    pub dac: MockDac,
    /// SRC link UART.
    pub src: SerialPort,
    /// Elevation (ASC) link UART.
    pub asc: SerialPort,
    /// Microsecond clock.
    pub clock: MockClock,
    /// Watchdog.
    pub watchdog: MockWatchdog,
}

impl Devices {
    /// All devices wired to `harness`, the SRC link `src` and the elevation link `asc`.
    pub fn new(harness: &SharedHarness, src: &SharedLink, asc: &SharedLink) -> Self {
        let h = || harness.clone();
        Self {
            limits: core::array::from_fn(|axis| {
                core::array::from_fn(|i| {
                    MockInput::new(
                        h(),
                        InputSignal::Limit {
                            axis,
                            bit: LIMIT_WIRING[i].1,
                        },
                    )
                })
            }),
            drive_ready: core::array::from_fn(|d| MockInput::new(h(), InputSignal::DriveReady(d))),
            estop: MockInput::new(h(), InputSignal::EStop),
            rotation_home: MockInput::new(h(), InputSignal::RotationHome),
            enables: core::array::from_fn(|d| MockOutput::new(h(), OutputSignal::Enable(d))),
            brakes: core::array::from_fn(|d| MockOutput::new(h(), OutputSignal::BrakeRelease(d))),
            adc: MockAdc::new(h()),
            dac: MockDac::new(h()),
            src: SerialPort::new(src.clone(), h()),
            asc: SerialPort::new(asc.clone(), h()),
            clock: MockClock::new(h()),
            watchdog: MockWatchdog::new(h()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_switch_lands_on_its_own_controller_bit() {
        let mut all = 0u8;
        for (switch, bit) in LIMIT_WIRING {
            assert_eq!(limit_bits(LimitSwitches::NONE.with(switch)), bit);
            assert_eq!(bit.count_ones(), 1);
            all |= bit;
        }
        assert_eq!(all.count_ones(), 4, "four distinct bits");
        assert_eq!(limit_bits(LimitSwitches::NONE), 0);
        let two = LimitSwitches::NONE
            .with(LimitSwitch::PreNeg)
            .with(LimitSwitch::FinalNeg);
        assert_eq!(limit_bits(two), LIMIT_PRE_NEG | LIMIT_FINAL_NEG);
    }
}

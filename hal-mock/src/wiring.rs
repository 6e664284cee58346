//! The cabinet's wiring: the full set of board devices of one virtual cabinet, wired to one
//! harness and two links, and which field switch lands on which controller input.

use firmware::image::{LimitSwitches, DRIVES, LIMIT_AXES};
use plant_sim::assembly::{LimitSwitch, LimitSwitches as FieldSwitches};

use crate::adc::MockAdc;
use crate::clock::MockClock;
use crate::dac::MockDac;
use crate::harness::SharedHarness;
use crate::pins::{InputSignal, MockInput, MockOutput, OutputSignal};
use crate::serial::{SerialPort, SharedLink};
use crate::watchdog::MockWatchdog;

/// Each of an axis's four field limit switches and the controller's limit bit it is wired
/// to, in the order of the cabinet's pin arrays ([`LimitSwitches::PIN_ORDER`]: pre +, pre −,
/// final +, final −).
pub const LIMIT_WIRING: [(LimitSwitch, LimitSwitches); 4] = [
    (LimitSwitch::PrePos, LimitSwitches::PRE_POS),
    (LimitSwitch::PreNeg, LimitSwitches::PRE_NEG),
    (LimitSwitch::FinalPos, LimitSwitches::FINAL_POS),
    (LimitSwitch::FinalNeg, LimitSwitches::FINAL_NEG),
];

/// The controller's limit bits (set = circuit open) for what an axis's switch wires read.
pub fn limit_bits(read: FieldSwitches) -> LimitSwitches {
    LIMIT_WIRING
        .iter()
        .filter(|(switch, _)| read.contains(*switch))
        .fold(LimitSwitches::empty(), |bits, (_, bit)| bits | *bit)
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
        let mut all = LimitSwitches::empty();
        for ((switch, bit), pin) in LIMIT_WIRING.into_iter().zip(LimitSwitches::PIN_ORDER) {
            assert_eq!(limit_bits(FieldSwitches::NONE.with(switch)), bit);
            assert_eq!(bit.bits().count_ones(), 1);
            assert_eq!(bit, pin, "wired in the cabinet's pin order");
            all |= bit;
        }
        assert_eq!(all, LimitSwitches::all(), "four distinct bits");
        assert_eq!(limit_bits(FieldSwitches::NONE), LimitSwitches::empty());
        let two = FieldSwitches::NONE
            .with(LimitSwitch::PreNeg)
            .with(LimitSwitch::FinalNeg);
        assert_eq!(
            limit_bits(two),
            LimitSwitches::PRE_NEG | LimitSwitches::FINAL_NEG
        );
    }
}

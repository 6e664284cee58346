//! The full set of board devices of one virtual cabinet, wired to one harness and two links.

use firmware::image::{LimitSwitches, DRIVES, LIMIT_AXES};

use crate::adc::MockAdc;
use crate::clock::MockClock;
use crate::dac::MockDac;
use crate::harness::SharedHarness;
use crate::pins::{InputSignal, MockInput, MockOutput, OutputSignal};
use crate::serial::{SerialPort, SharedLink};
use crate::watchdog::MockWatchdog;

/// Every device of the controller board, ready to hand to `firmware::cabinet::Cabinet`.
pub struct Devices {
    /// Limit switches per axis (six jacks, rotation), in [`LimitSwitches::PIN_ORDER`].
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
                            bit: LimitSwitches::PIN_ORDER[i],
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

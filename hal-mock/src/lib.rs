//! The virtual drive cabinet: the firmware's HAL traits implemented over plant-sim state.
//!
//! The devices ([`adc`], [`dac`], [`pins`], [`serial`], [`clock`], [`watchdog`]) are stateful
//! fakes wired to one shared [`harness::Harness`] — the cabinet's connectors — which the HIL
//! runner fills from the plant after each plant step and reads back into the plant before the
//! next: one firmware scan, then 20 ms of plant, repeated.

pub mod adc;
pub mod asc_sim;
pub mod audit;
pub mod campaign;
pub mod clock;
pub mod cputime;
pub mod dac;
pub mod faults;
pub mod harness;
pub mod hil;
pub mod pil;
pub mod pins;
pub mod profile;
pub mod report;
pub mod scenario;
pub mod serial;
pub mod settings_file;
pub mod src_sim;
pub mod survey;
pub mod watchdog;
pub mod wiring;

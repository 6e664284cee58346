//! The simulated plant: the article's drive model of the 70-m subreflector positioner.
//!
//! - [`params`]: Tables 1-4 in one editable TOML file (`params/article.toml`, built in).
//! - [`model`]: the single-jack 7-state model of eq. 17-25 (plus an external load force input).
//! - [`lti`]: continuous/discrete LTI systems, exact ZOH discretization, frequency responses.
//! - [`rate_loop`]: the closed rate loop of Fig. 5 (amplifier gain, resolver feedback).
//! - [`drive`]: one jack with its rate loop, discretized for fast stepping (the HIL's unit).
//! - [`position_loop`]: the sampled proportional position loop of Fig. 6 and step metrics.
//! - [`freq`]: frequency grids, -3 dB and peak searches, gain/phase margins.
//! - [`analysis`]: the article's analysis, figure by figure, as data.
//! - [`assembly`]: the six-jack positioner, rotation axis, sensors and faults; `ideal` or
//!   `realistic` ([`assembly::PlantProfile`]).
//! - [`optics`]: the gain loss of a misplaced subreflector.

pub mod analysis;
pub mod assembly;
pub mod drive;
pub mod freq;
pub mod lti;
pub mod model;
pub mod optics;
pub mod params;
pub mod position_loop;
pub mod rate_loop;

pub use drive::{Drive, DriveOptions};
pub use model::JackModel;
pub use params::{Axis, Params, ParamsError};

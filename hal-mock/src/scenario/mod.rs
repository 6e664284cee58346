//! The closed-loop scenarios: each a function from [`Options`] to an [`Outcome`].
//!
//! - [`track`]: the main job, an antenna pass 10° → 88° → 10° with a feed change at the top;
//! - [`steps`]: the article's four steps per axis, and the single-jack comparison with
//!   plant-sim's own position-loop analysis;
//! - [`deadband`]: the article's 1.27 mm deadband against the default on small steps and a ramp;
//! - [`feed_change`]: every feed from every other, anti-backlash on and off;
//! - [`faults`]: one scenario per injected fault.
//!
//! Every check compares a measured figure with a limit from the article (Table 1) or from the
//! controller's documented settings; the scenario passes only if all of them do.

pub mod deadband;
pub mod faults;
pub mod feed_change;
pub mod manual;
pub mod outcome;
pub mod realign;
pub mod record;
pub mod steps;
pub mod track;

use firmware::settings::Settings;
use plant_sim::assembly::{Assembly, AssemblyError, AssemblyParams, PlantProfile};
use plant_sim::Params;

pub use outcome::{Outcome, PlotSpec};

use crate::faults::FaultError;
use crate::hil::HilError;
use crate::serial::LinkConfig;

/// What every scenario is run with.
#[derive(Clone, Debug)]
pub struct Options {
    /// The article's parameters (Tables 1-4).
    pub article: Params,
    /// The assembly's parameters (illustrative numbers the article does not give).
    pub assembly: AssemblyParams,
    /// Which plant: `ideal` (the article's model, the default) or `realistic`.
    pub plant: PlantProfile,
    /// Controller settings.
    pub settings: Settings,
    /// Seed of link impairments and of the plant (transducer noise; for the realistic plant
    /// also the spread between the jacks, the wind's gusts and the survey's error).
    pub seed: u64,
    /// Simulated duration where a scenario allows one \[s\] (`None`: the scenario's default).
    pub duration_s: Option<f64>,
    /// SRC link impairments.
    pub src_link: LinkConfig,
    /// Elevation link impairments.
    pub asc_link: LinkConfig,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            article: Params::article(),
            assembly: AssemblyParams::builtin(),
            plant: PlantProfile::Ideal,
            settings: Settings::default(),
            seed: 1,
            duration_s: None,
            src_link: LinkConfig::CLEAN,
            asc_link: LinkConfig::CLEAN,
        }
    }
}

impl Options {
    /// The defaults on `plant`, with the controller settings that plant needs
    /// ([`crate::settings_file::for_plant`]: its strut lengths).
    pub fn on_plant(plant: PlantProfile) -> Self {
        let d = Self::default();
        Self {
            settings: crate::settings_file::for_plant(&d.assembly, plant),
            plant,
            ..d
        }
    }

    /// A plant of profile [`Options::plant`] built from these options (seeded from
    /// [`Options::seed`]).
    pub fn plant(&self) -> Result<Assembly, ScenarioError> {
        let mut params = self.assembly.clone();
        params.simulation.seed = self.seed;
        Assembly::with_profile(&self.article, &params, self.plant).map_err(ScenarioError::Plant)
    }
}

/// Why a scenario could not run (as opposed to running and failing its checks).
#[derive(Debug)]
pub enum ScenarioError {
    /// The plant could not be built or refused an input.
    Plant(AssemblyError),
    /// The HIL could not be built.
    Hil(HilError),
    /// A fault or its schedule was refused.
    Fault(FaultError),
    /// An option is out of range: its name and the reason.
    BadOption(&'static str, String),
}

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScenarioError::Plant(e) => write!(f, "plant: {e:?}"),
            ScenarioError::Hil(e) => write!(f, "{e}"),
            ScenarioError::Fault(e) => write!(f, "fault: {e}"),
            ScenarioError::BadOption(k, why) => write!(f, "{k}: {why}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

impl From<HilError> for ScenarioError {
    fn from(e: HilError) -> Self {
        ScenarioError::Hil(e)
    }
}

/// A progress callback: fraction done, 0..=1.
pub type Progress<'a> = &'a mut dyn FnMut(f64);

/// Run a scenario group by its command-line name: `track`, `steps`, `deadband`,
/// `feed-change` or `faults` (the latter gives one outcome per fault).
pub fn run_group(
    name: &str,
    opts: &Options,
    progress: Progress<'_>,
) -> Result<Vec<Outcome>, ScenarioError> {
    match name {
        "track" => track::track(opts, progress).map(|o| vec![o]),
        "steps" => steps::steps(opts, progress).map(|o| vec![o]),
        "deadband" => deadband::deadband(opts, progress).map(|o| vec![o]),
        "feed-change" => feed_change::feed_change(opts, progress).map(|o| vec![o]),
        "faults" => faults::faults(opts, progress),
        other => Err(ScenarioError::BadOption(
            "scenario",
            format!("unknown scenario {other:?}"),
        )),
    }
}

/// The groups, in the order `srp scenarios` runs them.
pub const GROUPS: [&str; 5] = ["track", "steps", "deadband", "feed-change", "faults"];

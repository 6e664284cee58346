//! Manual-mode moves with the firmware in the loop: the building block of the `steps` and
//! `deadband` scenarios.
//!
//! The antenna stands still (45° elevation); the SRC puts the controller in manual mode
//! (absolute position commands, no offset table), waits until it is there and the jacks rest,
//! then changes the commanded x, y or z. Every scan is recorded.

use firmware::interlocks::Interlocks;
use firmware::protocol::{Mode, PositionCommand};
use firmware::settings::Settings;
use plant_sim::assembly::{AssemblyInputs, JACKS};

use super::{Options, ScenarioError};
use crate::hil::{Hil, HilConfig};

/// A pose axis of the subreflector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseAxis {
    /// x (the x jack).
    X,
    /// y (y1 and y2).
    Y,
    /// z (z1, z2, z3).
    Z,
}

impl PoseAxis {
    /// All three.
    pub const ALL: [PoseAxis; 3] = [PoseAxis::X, PoseAxis::Y, PoseAxis::Z];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            PoseAxis::X => "x",
            PoseAxis::Y => "y",
            PoseAxis::Z => "z",
        }
    }

    /// The first jack of the axis (channel index).
    pub fn first_jack(self) -> usize {
        match self {
            PoseAxis::X => 0,
            PoseAxis::Y => 1,
            PoseAxis::Z => 3,
        }
    }

    /// The plant-sim axis.
    pub fn plant_axis(self) -> plant_sim::Axis {
        match self {
            PoseAxis::X => plant_sim::Axis::X,
            PoseAxis::Y => plant_sim::Axis::Y,
            PoseAxis::Z => plant_sim::Axis::Z,
        }
    }
}

/// A commanded move and what the plant did.
#[derive(Clone, Debug)]
pub struct MoveRun {
    /// Scan times \[s\] after the scan that first acted on the new command (0 = that scan).
    pub t_s: Vec<f64>,
    /// True jack travels at those instants, relative to where they were at the command \[m\].
    pub travel_m: Vec<[f64; JACKS]>,
    /// The controller's target of the axis' first jack at those instants, relative \[m\].
    pub target_m: Vec<f64>,
    /// Motor starts per jack after the command (DAC word leaving zero).
    pub motor_starts: [u64; JACKS],
    /// The controller reached manual mode before the command.
    pub manual_reached: bool,
    /// Interlock bits active or latched at any scan.
    pub interlocks_seen: Interlocks,
    /// Simulated time of the whole run \[s\].
    pub sim_s: f64,
}

impl MoveRun {
    /// Travel of jack `j` over time.
    pub fn jack(&self, j: usize) -> Vec<f64> {
        self.travel_m.iter().map(|t| t[j]).collect()
    }

    /// Largest |target − travel| of the axis' first jack from `from_s` on \[m\].
    pub fn max_error_m(&self, j: usize, from_s: f64) -> f64 {
        self.t_s
            .iter()
            .zip(self.travel_m.iter().zip(&self.target_m))
            .filter(|(t, _)| **t >= from_s)
            .map(|(_, (x, r))| (r - x[j]).abs())
            .fold(0.0, f64::max)
    }

    /// Final travel of jack `j` \[m\].
    pub fn final_travel_m(&self, j: usize) -> f64 {
        self.travel_m.last().map_or(0.0, |t| t[j])
    }
}

/// A HIL of the antenna standing at 45° elevation: jacks at rest at 0, the ring at
/// `rotation_deg`, the SRC commanding pose 0 with feed cone `feed` and asking for `mode`; no
/// table download. With `article_drive` the jacks are the article's linear drives (the ideal
/// plant without motor static friction or amplifier current limit, whatever
/// [`Options::plant`] says: it is the reference the article's analysis is checked against);
/// otherwise the options' plant and parameters apply.
pub fn standing_hil(
    opts: &Options,
    settings: Settings,
    article_drive: bool,
    rotation_deg: f64,
    feed: u8,
    mode: Mode,
) -> Result<Hil, ScenarioError> {
    let mut o = opts.clone();
    if article_drive {
        o.plant = plant_sim::assembly::PlantProfile::Ideal;
        o.assembly.load.motor_friction = false;
        // Positive and finite as the parameters require, and never reached.
        o.assembly.load.current_limit_a = 1.0e9;
    }
    let mut plant = o.plant()?;
    plant
        .set_inputs(AssemblyInputs {
            elevation_deg: 45.0,
            ..Default::default()
        })
        .map_err(ScenarioError::Plant)?;
    plant.place_jacks_m([0.0; JACKS]);
    plant.place_rotation_deg(rotation_deg);
    let command = PositionCommand {
        x_nm: 0,
        y_nm: 0,
        z_nm: 0,
        rotation: Hil::feed_command(feed),
    };
    let config = HilConfig {
        settings,
        src_link: o.src_link,
        asc_link: o.asc_link,
        seed: o.seed,
        table: None,
        command,
        mode,
    };
    Ok(Hil::new(plant, config, Box::new(|_| 45.0))?)
}

/// Command profile of a manual move: position \[m\] along the axis as a function of time since
/// the command was first sent \[s\].
pub type CommandProfile = Box<dyn Fn(f64) -> f64>;

/// Run one manual move on `axis`: settle 2 s in manual mode, then follow `profile` for
/// `duration_s`. `settings` replaces the options' controller settings; `article_drive` makes
/// the jacks the article's linear drives (see [`standing_hil`]).
pub fn run_move(
    opts: &Options,
    settings: Settings,
    article_drive: bool,
    axis: PoseAxis,
    profile: CommandProfile,
    duration_s: f64,
) -> Result<MoveRun, ScenarioError> {
    let feed2 = settings.rotation.feeds_deg[1].to_f64();
    let mut hil = standing_hil(opts, settings, article_drive, feed2, 2, Mode::Manual)?;
    let command = hil.src.command();
    let settle_s = 2.0;
    hil.run_until(settle_s, |_| {})?;
    let manual_reached = hil.controller.mode() == Mode::Manual;
    let start = hil.plant.jack_positions_m();
    let t_cmd = hil.time_s();
    let mut run = MoveRun {
        t_s: Vec::new(),
        travel_m: Vec::new(),
        target_m: Vec::new(),
        motor_starts: [0; JACKS],
        manual_reached,
        interlocks_seen: Interlocks::empty(),
        sim_s: 0.0,
    };
    let mut acted_at: Option<u64> = None;
    let mut last_dac = [0i16; JACKS];
    let end_s = t_cmd + duration_s;
    let nm = |m: f64| (m * 1e9).round() as i32;
    while hil.time_s() < end_s + 0.5 {
        let pos = profile(hil.time_s() - t_cmd);
        let mut c = command;
        match axis {
            PoseAxis::X => c.x_nm = nm(pos),
            PoseAxis::Y => c.y_nm = nm(pos),
            PoseAxis::Z => c.z_nm = nm(pos),
        }
        hil.src.set_command(c);
        let scan_t = hil.time_s();
        hil.step()?;
        let il = hil.controller.interlocks();
        run.interlocks_seen |= il.active() | il.latched();
        let j = axis.first_jack();
        if acted_at.is_none() && hil.controller.jacks()[j].target_m != firmware::units::Metres::ZERO
        {
            acted_at = Some(hil.scans());
            run.t_s.push(0.0);
            run.travel_m.push([0.0; JACKS]);
            run.target_m.push(0.0);
        }
        let Some(k0) = acted_at else { continue };
        let now = hil.plant.jack_positions_m();
        let mut rel = [0.0; JACKS];
        for (r, (n, s)) in rel.iter_mut().zip(now.iter().zip(start)) {
            *r = n - s;
        }
        // Position after the step that followed scan k0 + n - 1 is the plant at n·T.
        run.t_s.push((hil.scans() - k0 + 1) as f64 * 0.02);
        run.travel_m.push(rel);
        let target = hil.controller.jacks()[j].target_m.to_f64();
        run.target_m.push(target - start[j]);
        let h = hil.harness.borrow();
        for (d, last) in last_dac.iter_mut().enumerate() {
            let w = h.dac_words[d];
            if *last == 0 && w != 0 {
                run.motor_starts[d] += 1;
            }
            *last = w;
        }
        drop(h);
        if scan_t - t_cmd > duration_s {
            break;
        }
    }
    run.sim_s = hil.time_s();
    Ok(run)
}

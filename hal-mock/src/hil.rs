//! The HIL runner: the unmodified firmware against the simulated plant, one scan at a time.
//!
//! Every scan period (20 ms):
//! 1. the harness already holds the sensor sample taken after the previous plant step;
//! 2. the firmware's `Cabinet::scan` runs once: clock, read every device, `Controller::step`,
//!    write every device, feed the watchdog;
//! 3. the observer (if any) sees the scan's input and output images;
//! 4. the watchdog is checked: a gap between feeds longer than its time resets the board (the
//!    safety relay opens, the outputs go to their reset state, no scan runs for [`BOOT_US`],
//!    then a fresh controller starts and the SRC downloads the table again);
//! 5. the SRC and ASC simulators read what the board sent and send what is due;
//! 6. the DAC words, enables and brakes go into the plant, which advances to the next scan
//!    (20 ms, or the scan's execution time if it overran), and the sensors are sampled.
//!
//! Step 2 runs on this host's controller (hardware-in-the-loop), or, with a [`Target`] set, on
//! a processor of its own that is handed the devices' words and whose writes are applied to the
//! same devices (processor-in-the-loop, [`crate::pil`]); every other step is the same code.
//!
//! The fault schedule ([`crate::faults`]) is applied between 5 and 6: plant faults go to the
//! plant, cabinet faults (link loss, corruption, a bad table download, a slow scan) the runner
//! turns into link states, SRC behaviour and simulated execution time at the next scan.

use firmware::cabinet::{Cabinet, CabinetPins, ScanReport};
use firmware::controller::Controller;
use firmware::image::{InputImage, OutputImage, ADC_RESOLVER, ADC_ROTATION, DAC_CHANNELS};
use firmware::interlocks::Interlocks;
use firmware::protocol::{Mode, PositionCommand, RotationCommand, Status};
use firmware::settings::{Settings, SettingsError};
use firmware::table::{table_crc, TablePoint};
use plant_sim::assembly::{Assembly, AssemblyError, AssemblyInputs, SensorSample};

use crate::adc::MockAdc;
use crate::asc_sim::AscSim;
use crate::clock::MockClock;
use crate::dac::MockDac;
use crate::faults::{CabinetFaults, FaultError, FaultSchedule, HilFault};
use crate::harness::{AnalogInput, Harness, SharedHarness};
use crate::pins::{MockInput, MockOutput};
use crate::serial::{Link, LinkConfig, SerialPort, SharedLink};
use crate::src_sim::{SrcConfig, SrcSim};
use crate::watchdog::MockWatchdog;
use crate::wiring::Devices;

/// The firmware's cabinet bound to the virtual devices.
pub type VirtualCabinet = Cabinet<
    MockInput,
    MockOutput,
    MockAdc,
    MockDac,
    SerialPort,
    SerialPort,
    MockClock,
    MockWatchdog,
>;

/// The scan period \[µs\].
pub const SCAN_PERIOD_US: u64 = 20_000;

/// Boot time of the board after a watchdog reset \[µs\]. *Illustrative*: 100 ms (reset vector,
/// RAM init, settings validation); no scan runs meanwhile.
pub const BOOT_US: u64 = 100_000;

/// Simulated execution time of a normal scan \[µs\]. *Illustrative*: about 4,000 instructions on
/// a Cortex-M4F at 100 MHz take 40 µs; 200 µs leaves room for the bus transfers.
pub const NOMINAL_EXEC_US: u32 = 200;

/// A per-scan hook: it sees every scan's input and output image (for recording replay vectors,
/// or for checks that look inside a scan).
pub type Observer = Box<dyn FnMut(&InputImage, &OutputImage)>;

/// A replacement for the plant step of a scan: it gets the plant with the cabinet's inputs set
/// and the step's length \[s\], and must advance the plant by exactly that much (a frequency
/// analyser does it in sub-steps, its own signal on one amplifier line; see
/// [`crate::campaign::sweep`]).
pub type PlantStepper = Box<dyn FnMut(&mut Assembly, f64) -> Result<(), AssemblyError>>;

/// A processor that runs the firmware's scan instead of this host's controller (PIL).
pub trait Target {
    /// Runs one scan on the target: it reads the words `cabinet`'s devices give now and its
    /// writes are applied to the same devices, as `Cabinet::scan` on the host would do.
    fn scan(&mut self, cabinet: &mut VirtualCabinet) -> Result<TargetScan, HilError>;

    /// The board was reset by its watchdog: the target starts again from its reset vector.
    fn restart(&mut self) -> Result<(), HilError>;

    /// Ends the run; returns the target's own figures for the report.
    fn finish(&mut self) -> Result<Vec<(String, serde_json::Value)>, HilError>;
}

/// What a [`Target`] reports of one scan.
#[derive(Clone, Debug)]
pub struct TargetScan {
    /// The cabinet's report, in the target's clock.
    pub report: ScanReport,
    /// The bytes the target sent to the SRC this scan.
    pub src_tx: Vec<u8>,
    /// The status the target sent this scan (its mode and interlocks), if one decoded.
    pub status: Option<Status>,
}

/// How a HIL run is set up.
#[derive(Clone, Debug)]
pub struct HilConfig {
    /// Controller settings.
    pub settings: Settings,
    /// Impairments of the SRC link.
    pub src_link: LinkConfig,
    /// Impairments of the elevation link.
    pub asc_link: LinkConfig,
    /// Seed of the link impairments.
    pub seed: u64,
    /// The offset table the SRC downloads at start-up (`None`: none, the built-in one stays).
    pub table: Option<Vec<TablePoint>>,
    /// The SRC's position command (nominal pose and rotation).
    pub command: PositionCommand,
    /// The mode the SRC requests after the download.
    pub mode: Mode,
}

impl HilConfig {
    /// Auto tracking at the nominal pose (x = y = z = 0: the table's offsets are the whole
    /// setpoint) on feed cone `feed`, with clean links and seed 0; callers override the rest
    /// with struct-update syntax.
    pub fn tracking(settings: Settings, table: Option<Vec<TablePoint>>, feed: u8) -> Self {
        Self {
            settings,
            src_link: LinkConfig::CLEAN,
            asc_link: LinkConfig::CLEAN,
            seed: 0,
            table,
            command: PositionCommand {
                x_nm: 0,
                y_nm: 0,
                z_nm: 0,
                rotation: Hil::feed_command(feed),
            },
            mode: Mode::Auto,
        }
    }
}

/// Why a HIL could not be built.
#[derive(Debug)]
pub enum HilError {
    /// The controller refused its settings.
    Settings(SettingsError),
    /// The plant refused an input.
    Plant(plant_sim::assembly::AssemblyError),
    /// The target (PIL) failed: what happened, with its last output.
    Target(String),
}

impl std::fmt::Display for HilError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HilError::Settings(e) => {
                let hint = if *e == firmware::settings::SettingsError::Deadband {
                    "; the thresholds must stand three filtered noise sigma clear of \
                     deadband.noise_sigma_m (the plant's transducer noise): raise \
                     deadband.filter_shift or widen the deadband"
                } else {
                    ""
                };
                write!(
                    f,
                    "controller settings refused by the firmware's check {e:?}: `{}` \
                     (`srp settings` gives each range{hint})",
                    crate::settings_file::keys_of(*e).join("`, `")
                )
            }
            HilError::Plant(e) => write!(f, "plant refused an input: {e:?}"),
            HilError::Target(why) => write!(f, "target: {why}"),
        }
    }
}

impl std::error::Error for HilError {}

/// The offset table the SRC downloads for `plant` (1° steps, 0..90°), in wire units: the
/// focus survey of [`crate::survey`] (for the ideal plant the deformation model sampled).
pub fn table_from_plant(plant: &Assembly, settings: &Settings) -> Vec<TablePoint> {
    crate::survey::table(plant, settings)
}

/// Copy a sensor sample onto the harness inputs.
pub fn sample_to_harness(s: &SensorSample, h: &mut Harness) {
    for (inp, v) in h.adc_inputs.iter_mut().zip(s.jack_m) {
        *inp = v.map_or(AnalogInput::Fault, AnalogInput::Value);
    }
    if let Some(inp) = h.adc_inputs.get_mut(ADC_ROTATION) {
        *inp = s
            .rotation_deg
            .map_or(AnalogInput::Fault, AnalogInput::Value);
    }
    if let Some(inputs) = h.adc_inputs.get_mut(ADC_RESOLVER) {
        for (inp, &v) in inputs.iter_mut().zip(&s.resolver_v) {
            *inp = AnalogInput::Value(v);
        }
    }
    for (open, read) in h.limits_open.iter_mut().zip(s.limits) {
        *open = crate::wiring::limit_bits(read).bits();
    }
    h.drive_ready = s.drive_ready;
    h.estop_ok = s.estop_ok;
    h.rotation_home = s.rotation_home;
}

/// The plant inputs the harness outputs command (the watchdog relay cuts enables and brakes).
pub fn harness_to_inputs(h: &Harness, elevation_deg: f64) -> AssemblyInputs {
    let mut command_v = [0.0; DAC_CHANNELS];
    for (i, v) in command_v.iter_mut().enumerate() {
        *v = h.dac_volts(i);
    }
    let (enables, brakes_released) = if h.watchdog_tripped {
        (0, 0)
    } else {
        (h.enables, h.brakes_released)
    };
    AssemblyInputs {
        command_v,
        enables,
        brakes_released,
        elevation_deg,
    }
}

/// A bad table: the given one with two elevations swapped (not strictly increasing), under
/// the CRC of what is sent, so only the whole-table validation can catch it.
pub fn corrupt_table(points: &[TablePoint]) -> Vec<TablePoint> {
    let mut bad = points.to_vec();
    if bad.len() >= 3 {
        let mid = bad.len() / 2;
        let e = bad[mid].elevation_udeg;
        bad[mid].elevation_udeg = bad[mid + 1].elevation_udeg;
        bad[mid + 1].elevation_udeg = e;
    }
    bad
}

/// Switches a validated fault: plant faults in the plant, cabinet faults in `cabinet`.
fn apply_fault(plant: &mut Assembly, cabinet: &mut CabinetFaults, fault: HilFault, active: bool) {
    match fault {
        // Validated before: the plant refuses only bad numbers.
        HilFault::Plant(f) => {
            let _ = plant.set_fault(f, active);
        }
        HilFault::Cabinet(f) => cabinet.set(f, active),
    }
}

/// Firmware, virtual cabinet, plant and the two peers, advanced together.
pub struct Hil {
    /// The simulated positioner.
    pub plant: Assembly,
    /// The controller under test.
    pub controller: Controller,
    /// The firmware's cabinet over the virtual devices.
    pub cabinet: VirtualCabinet,
    /// The cabinet wiring.
    pub harness: SharedHarness,
    /// The simulated SRC.
    pub src: SrcSim,
    /// The simulated antenna servo controller.
    pub asc: AscSim,
    /// The SRC link.
    pub src_link: SharedLink,
    /// The elevation link.
    pub asc_link: SharedLink,
    elevation: Box<dyn Fn(f64) -> f64>,
    observer: Option<Observer>,
    stepper: Option<PlantStepper>,
    schedule: FaultSchedule,
    cabinet_faults: CabinetFaults,
    src_link_config: LinkConfig,
    asc_link_config: LinkConfig,
    table: Option<Vec<TablePoint>>,
    bad_table_sent: bool,
    last_report: Option<ScanReport>,
    scans: u64,
    watchdog_trips: u64,
    /// Booting after a watchdog reset until this time \[µs\].
    boot_until_us: Option<u64>,
    reboots: u64,
    /// The processor that runs the scan, if not this host's controller.
    target: Option<Box<dyn Target>>,
    last_target_scan: Option<TargetScan>,
}

impl Hil {
    /// A HIL of `plant` with `config`, the antenna following `elevation(t_s)` \[deg\].
    ///
    /// The plant is taken as it is (place its jacks first if it should not start at zero).
    pub fn new(
        mut plant: Assembly,
        config: HilConfig,
        elevation: Box<dyn Fn(f64) -> f64>,
    ) -> Result<Self, HilError> {
        // The SRDC starts on its built-in settings and the SRC downloads the configured ones
        // through the protocol, as in the field; a set the firmware would refuse is an error
        // here, before the run, rather than a run on the defaults.
        config.settings.validate().map_err(HilError::Settings)?;
        let controller = Controller::new(Settings::default()).map_err(HilError::Settings)?;
        let harness = Harness::new().shared();
        harness.borrow_mut().watchdog_timeout_us = u64::from(config.settings.timeouts.watchdog_us);
        let src_link = Link::new(config.src_link, config.seed).shared();
        let asc_link = Link::new(config.asc_link, config.seed ^ 0x5A5A_5A5A).shared();
        let d = Devices::new(&harness, &src_link, &asc_link);
        let pins = CabinetPins {
            limits: d.limits,
            drive_ready: d.drive_ready,
            estop: d.estop,
            rotation_home: d.rotation_home,
            enables: d.enables,
            brake_releases: d.brakes,
        };
        let cabinet = Cabinet::new(pins, d.adc, d.dac, d.src, d.asc, d.clock, d.watchdog);
        let mut src = SrcSim::new(src_link.clone(), SrcConfig::default(), config.command);
        src.download_settings(&config.settings);
        if let Some(t) = &config.table {
            src.download_table(t, table_crc(t));
        }
        src.request_mode(Mode::Standby);
        if config.mode != Mode::Standby {
            src.request_mode(config.mode);
        }
        let asc = AscSim::new(asc_link.clone());
        let el0 = elevation(0.0);
        plant
            .set_inputs(AssemblyInputs {
                elevation_deg: el0,
                ..AssemblyInputs::default()
            })
            .map_err(HilError::Plant)?;
        let sample = plant.sample_sensors();
        sample_to_harness(&sample, &mut harness.borrow_mut());
        Ok(Self {
            plant,
            controller,
            cabinet,
            harness,
            src,
            asc,
            src_link,
            asc_link,
            elevation,
            observer: None,
            stepper: None,
            schedule: FaultSchedule::new(),
            cabinet_faults: CabinetFaults::default(),
            src_link_config: config.src_link,
            asc_link_config: config.asc_link,
            table: config.table,
            bad_table_sent: false,
            last_report: None,
            scans: 0,
            watchdog_trips: 0,
            boot_until_us: None,
            reboots: 0,
            target: None,
            last_target_scan: None,
        })
    }

    /// Runs the scans on `target` from now on instead of this host's controller (which then
    /// stays as built and unused: read the mode and interlocks with [`Hil::mode`] and
    /// [`Hil::interlocks`]). The observer is not called for a target's scans, and a slow-scan
    /// fault does not reach the target: its clock and execution time are its own.
    pub fn set_target(&mut self, target: Box<dyn Target>) {
        self.target = Some(target);
    }

    /// True when the scans run on a [`Target`] (processor-in-the-loop).
    pub fn has_target(&self) -> bool {
        self.target.is_some()
    }

    /// Ends the target's run and returns its figures (none without a target).
    pub fn finish_target(&mut self) -> Result<Vec<(String, serde_json::Value)>, HilError> {
        match self.target.as_mut() {
            Some(t) => t.finish(),
            None => Ok(Vec::new()),
        }
    }

    /// The controller's mode after the last scan: the host controller's, or the one the
    /// target reported in its status (off before its first).
    pub fn mode(&self) -> Mode {
        match &self.target {
            None => self.controller.mode(),
            Some(_) => self
                .last_target_scan
                .as_ref()
                .and_then(|s| s.status)
                .map_or(Mode::Off, |s| s.mode),
        }
    }

    /// The interlocks after the last scan, `(active, latched)`, from the host controller or
    /// from the target's status.
    pub fn interlocks(&self) -> (Interlocks, Interlocks) {
        match &self.target {
            None => {
                let il = self.controller.interlocks();
                (il.active(), il.latched())
            }
            Some(_) => self
                .last_target_scan
                .as_ref()
                .and_then(|s| s.status)
                .map_or((Interlocks::empty(), Interlocks::empty()), |s| {
                    (s.active_interlocks, s.latched_interlocks)
                }),
        }
    }

    /// The bytes the board sent to the SRC in the last scan (status and acknowledgements).
    pub fn last_src_tx(&self) -> &[u8] {
        match (&self.target, &self.last_target_scan) {
            (None, _) => &self.controller.output().src_tx,
            (Some(_), Some(s)) => &s.src_tx,
            (Some(_), None) => &[],
        }
    }

    /// Install a per-scan observer.
    pub fn set_observer(&mut self, observer: Observer) {
        self.observer = Some(observer);
    }

    /// Step the plant with `stepper` instead of one plain step per scan.
    pub fn set_plant_stepper(&mut self, stepper: PlantStepper) {
        self.stepper = Some(stepper);
    }

    /// Replaces the fault schedule (events before the current time apply at the next scan).
    pub fn set_schedule(&mut self, schedule: FaultSchedule) {
        self.schedule = schedule;
    }

    /// Switches a plant or cabinet fault on or off now (a plant fault acts on the next plant
    /// step, a cabinet fault from the next scan on). Bad numbers are refused and change
    /// nothing.
    pub fn set_fault(
        &mut self,
        fault: impl Into<HilFault>,
        active: bool,
    ) -> Result<(), FaultError> {
        let fault = fault.into();
        fault.validate()?;
        apply_fault(&mut self.plant, &mut self.cabinet_faults, fault, active);
        Ok(())
    }

    /// The cabinet faults active now.
    pub fn cabinet_faults(&self) -> &CabinetFaults {
        &self.cabinet_faults
    }

    /// True when any plant or cabinet fault is active.
    pub fn faults_active(&self) -> bool {
        self.plant.faults().any() || self.cabinet_faults.any()
    }

    /// Applies the schedule's events due at the plant's clock.
    fn apply_due_faults(&mut self) {
        let (plant, cabinet) = (&mut self.plant, &mut self.cabinet_faults);
        self.schedule.apply_due(plant.time_s(), |fault, active| {
            apply_fault(plant, cabinet, fault, active)
        });
    }

    /// Simulation time \[s\].
    pub fn time_s(&self) -> f64 {
        self.harness.borrow().time_us as f64 * 1e-6
    }

    /// The antenna elevation now \[deg\].
    pub fn elevation_deg(&self) -> f64 {
        (self.elevation)(self.time_s())
    }

    /// Scans run so far.
    pub fn scans(&self) -> u64 {
        self.scans
    }

    /// Watchdog trips so far.
    pub fn watchdog_trips(&self) -> u64 {
        self.watchdog_trips
    }

    /// Board restarts after watchdog trips so far.
    pub fn reboots(&self) -> u64 {
        self.reboots
    }

    /// The board is in reset or booting (no scan runs, the safety relay is open).
    pub fn booting(&self) -> bool {
        self.boot_until_us.is_some()
    }

    /// A watchdog reset: the processor stops, its outputs go to their reset state (drives
    /// disabled, brakes set, DAC 0) and the relay stays open until the firmware runs again.
    fn reset_board(&mut self, now_us: u64) {
        self.watchdog_trips += 1;
        self.boot_until_us = Some(now_us + BOOT_US);
        let mut h = self.harness.borrow_mut();
        h.enables = 0;
        h.brakes_released = 0;
        h.dac_words = [0; DAC_CHANNELS];
    }

    /// The end of the boot: a fresh controller (as after power-up: off, built-in table), the
    /// watchdog re-armed and its relay closed.
    fn boot(&mut self, now_us: u64) -> Result<(), HilError> {
        self.controller = Controller::new(Settings::default()).map_err(HilError::Settings)?;
        if let Some(t) = self.target.as_mut() {
            t.restart()?;
            self.last_target_scan = None;
        }
        let mut h = self.harness.borrow_mut();
        h.watchdog_tripped = false;
        h.watchdog_last_feed_us = now_us;
        self.boot_until_us = None;
        self.reboots += 1;
        Ok(())
    }

    /// The firmware's report of the last scan.
    pub fn last_report(&self) -> Option<&ScanReport> {
        self.last_report.as_ref()
    }

    /// Turn the cabinet-level fault flags into link states, SRC behaviour and exec time.
    fn apply_cabinet_faults(&mut self, faults: &CabinetFaults) {
        {
            let mut l = self.src_link.borrow_mut();
            l.down = faults.src_link_loss;
            l.set_config(LinkConfig {
                bit_error_rate: self
                    .src_link_config
                    .bit_error_rate
                    .max(faults.bit_error_rate),
                ..self.src_link_config
            });
        }
        {
            let mut l = self.asc_link.borrow_mut();
            l.down = faults.elevation_link_loss;
            l.set_config(LinkConfig {
                bit_error_rate: self
                    .asc_link_config
                    .bit_error_rate
                    .max(faults.bit_error_rate),
                ..self.asc_link_config
            });
        }
        if faults.bad_table_download && !self.bad_table_sent {
            self.bad_table_sent = true;
            if let Some(t) = &self.table {
                let bad = corrupt_table(t);
                let crc = table_crc(&bad);
                self.src.download_table(&bad, crc);
            }
        }
        if !faults.bad_table_download {
            self.bad_table_sent = false;
        }
        self.harness.borrow_mut().scan_exec_us =
            NOMINAL_EXEC_US.saturating_add(faults.slow_scan_extra_us);
    }

    /// One scan of the firmware, then the plant up to the next scan.
    pub fn step(&mut self) -> Result<(), HilError> {
        let flags = self.cabinet_faults;
        self.apply_cabinet_faults(&flags);
        self.harness.borrow_mut().clock_calls_in_scan = 0;

        let now_us = self.harness.borrow().time_us;
        if self.boot_until_us.is_some_and(|t| now_us >= t) {
            self.boot(now_us)?;
        }
        let running = self.boot_until_us.is_none();
        if running {
            let report = match self.target.as_mut() {
                None => {
                    let report = self.cabinet.scan(&mut self.controller);
                    if let Some(obs) = self.observer.as_mut() {
                        obs(self.cabinet.input_image(), self.controller.output());
                    }
                    report
                }
                Some(t) => {
                    let s = t.scan(&mut self.cabinet)?;
                    let report = s.report;
                    self.last_target_scan = Some(s);
                    report
                }
            };
            self.last_report = Some(report);
            self.scans += 1;
        }

        let el = (self.elevation)(now_us as f64 * 1e-6);
        self.asc.poll(now_us, el);
        self.src.poll(now_us);
        let exec_us = if running {
            u64::from(self.harness.borrow().scan_exec_us)
        } else {
            0
        };
        let dt_us = SCAN_PERIOD_US.max(exec_us);
        let tripped = {
            let mut h = self.harness.borrow_mut();
            h.time_us += dt_us;
            h.check_watchdog()
        };
        if tripped {
            self.reset_board(now_us + dt_us);
        }
        let inputs = harness_to_inputs(&self.harness.borrow(), el);
        // Faults first: they do not depend on the inputs, and the plant then takes inputs and
        // step in one call (which saves the realistic plant a statics solve).
        self.apply_due_faults();
        let dt_s = dt_us as f64 * 1e-6;
        match self.stepper.as_mut() {
            Some(stepper) => {
                self.plant.set_inputs(inputs).map_err(HilError::Plant)?;
                stepper(&mut self.plant, dt_s)
            }
            None => self.plant.step_with_inputs(inputs, dt_s),
        }
        .map_err(HilError::Plant)?;
        let sample = self.plant.sample_sensors();
        sample_to_harness(&sample, &mut self.harness.borrow_mut());
        Ok(())
    }

    /// Run until simulation time `t_s`, calling `each` after every scan.
    pub fn run_until(&mut self, t_s: f64, mut each: impl FnMut(&mut Hil)) -> Result<(), HilError> {
        let end_us = (t_s * 1e6).round() as u64;
        while self.harness.borrow().time_us < end_us {
            self.step()?;
            each(self);
        }
        Ok(())
    }

    /// The rotation command for feed cone `n` (1..=3).
    pub fn feed_command(n: u8) -> RotationCommand {
        match firmware::protocol::FeedCone::new(n) {
            Some(c) => RotationCommand::Feed(c),
            None => RotationCommand::AngleUdeg(0),
        }
    }
}

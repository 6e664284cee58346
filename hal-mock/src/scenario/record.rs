//! Per-scan measurements shared by the scenarios: focus error statistics, motor starts, peak
//! currents, interlock events and a decimated time series.

use firmware::image::DAC_CHANNELS;
use firmware::interlocks::Interlocks;
use plant_sim::assembly::{DRIVES, JACKS};

use plant_sim::optics::{KA_BAND_HZ, X_BAND_HZ};

use crate::hil::Hil;
use crate::report::{InterlockEvent, TimeSeries};

/// Running max / RMS of one signal.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stat {
    /// Largest absolute value.
    pub max_abs: f64,
    sum_sq: f64,
    n: u64,
}

impl Stat {
    /// Add a sample.
    pub fn add(&mut self, v: f64) {
        self.max_abs = self.max_abs.max(v.abs());
        self.sum_sq += v * v;
        self.n += 1;
    }

    /// Root mean square (0 with no samples).
    pub fn rms(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum_sq / self.n as f64).sqrt()
        }
    }

    /// Samples seen.
    pub fn count(&self) -> u64 {
        self.n
    }
}

/// Name of interlock bit number `bit` (0..32) as the controller's type names it
/// ([`Interlocks`]); `BIT<n>` for a reserved bit.
pub fn interlock_name(bit: u32) -> String {
    Interlocks::from_bits_retain(1u32.checked_shl(bit).unwrap_or(0))
        .iter_names()
        .next()
        .map_or_else(|| format!("BIT{bit}"), |(name, _)| name.to_string())
}

/// Names of the bits set in `mask`, joined with `|`.
pub fn interlock_names(mask: Interlocks) -> String {
    let v: Vec<String> = (0..32)
        .filter(|b| mask.bits() & (1 << b) != 0)
        .map(interlock_name)
        .collect();
    v.join("|")
}

/// What a recorder accumulates.
#[derive(Clone, Debug)]
pub struct Recorder {
    /// Focus error y over the measurement window \[m\].
    pub focus_y: Stat,
    /// Focus error z over the measurement window \[m\].
    pub focus_z: Stat,
    /// Focus error y against the true focus over the window \[m\] (equal to `focus_y` for the
    /// ideal plant, whose table is the truth; for the realistic plant `focus_y` is against the
    /// table's focus, the true one plus the survey's error).
    pub focus_true_y: Stat,
    /// Focus error z against the true focus over the window \[m\].
    pub focus_true_z: Stat,
    /// Lateral x of the subreflector over the window \[m\]: its focus is x = 0, and neither the
    /// table nor the survey has an x column.
    pub focus_true_x: Stat,
    /// Worst gain loss over the window at X-band (8.4 GHz) and Ka-band (32 GHz) \[dB\].
    pub gain_loss_db: [f64; 2],
    /// Largest error of the firmware's small-angle kinematics over the window, per axis x, y,
    /// z \[m\] (0 for the ideal plant, whose map is the firmware's).
    pub kinematics_error_m: [f64; 3],
    /// Motor starts per drive inside the measurement window: a jack counts one each time the
    /// controller releases its brake to move it (its brake output rising with the drive
    /// enabled: the firmware releases a jack's brake only for a move, so this is the start
    /// as the cabinet sees it, the same under HIL and PIL), a rotation drive each time its
    /// DAC word leaves zero with the drive powered. Edges are tracked from the first scan,
    /// so a move begun before the window is not counted in it.
    pub motor_starts: [u64; DRIVES],
    /// Peak |armature current| per drive \[A\].
    pub peak_current_a: [f64; DRIVES],
    /// Mean |armature current| per drive over the measurement window [A] (sum; divide by
    /// [`Recorder::window_scans`], see [`Recorder::mean_current_a`]).
    current_sum_a: [f64; DRIVES],
    /// Scans inside the measurement window.
    pub window_scans: u64,
    /// Scans inside the measurement window with the rotation backlash open: a pinion off its
    /// own flank at the end of the scan (A's mesh torque on the ring not positive, or B's not
    /// negative; [`plant_sim::assembly::RotationAxis::mesh_torques_n_m`]). Zero while the
    /// anti-backlash preload holds the ring from both sides.
    pub backlash_open_scans: u64,
    /// Servo error per jack over the measurement window in auto mode: the controller's
    /// reference minus the transducer's reading without its noise and quantisation
    /// ([`plant_sim::assembly::Assembly::jack_readings_noise_free_m`]) \[m\]: how well the
    /// loop makes its sensor follow the command, noise not counted. The transducers'
    /// calibration errors (realistic spread) are not servo error; they are in the focus
    /// error against the truth. Not measured under PIL (the reference is the target's own).
    pub servo_error: [Stat; JACKS],
    /// Interlock events, from the controller's interlock state after every scan.
    pub interlocks: Vec<InterlockEvent>,
    /// Decimated time series.
    pub series: TimeSeries,
    /// Record every this many scans.
    pub decimate: u64,
    last_dac: [i16; DAC_CHANNELS],
    last_brake_released: [bool; JACKS],
    last_active: Interlocks,
    last_latched: Interlocks,
}

/// Columns of the recorded time series.
pub const COLUMNS: [&str; 27] = [
    "t_s",
    "elevation_deg",
    "best_y_m",
    "best_z_m",
    "pose_y_m",
    "pose_z_m",
    "focus_error_y_m",
    "focus_error_z_m",
    "jack_x_m",
    "jack_y1_m",
    "jack_y2_m",
    "jack_z1_m",
    "jack_z2_m",
    "jack_z3_m",
    "rotation_deg",
    "current_x_a",
    "current_y1_a",
    "current_z1_a",
    "current_rot_a_a",
    "current_rot_b_a",
    "mode",
    "active_interlocks",
    "focus_error_true_y_m",
    "focus_error_true_z_m",
    "kinematics_error_z_m",
    "wind_speed_m_per_s",
    "pose_x_m",
];

impl Recorder {
    /// A recorder keeping every `decimate`-th scan in its series.
    pub fn new(decimate: u64) -> Self {
        Self {
            focus_y: Stat::default(),
            focus_z: Stat::default(),
            focus_true_y: Stat::default(),
            focus_true_z: Stat::default(),
            focus_true_x: Stat::default(),
            gain_loss_db: [0.0; 2],
            kinematics_error_m: [0.0; 3],
            motor_starts: [0; DRIVES],
            peak_current_a: [0.0; DRIVES],
            current_sum_a: [0.0; DRIVES],
            window_scans: 0,
            backlash_open_scans: 0,
            servo_error: [Stat::default(); JACKS],
            interlocks: Vec::new(),
            series: TimeSeries::new(&COLUMNS),
            decimate: decimate.max(1),
            last_dac: [0; DAC_CHANNELS],
            last_brake_released: [false; JACKS],
            last_active: Interlocks::empty(),
            last_latched: Interlocks::empty(),
        }
    }

    /// Mean |armature current| per drive over the measurement window \[A\].
    pub fn mean_current_a(&self) -> [f64; DRIVES] {
        let n = self.window_scans.max(1) as f64;
        self.current_sum_a.map(|s| s / n)
    }

    /// Largest servo error of any jack over the window \[m\].
    pub fn servo_error_max_m(&self) -> f64 {
        self.servo_error
            .iter()
            .map(|s| s.max_abs)
            .fold(0.0, f64::max)
    }

    fn interlock_events(&mut self, t_s: f64, active: Interlocks, latched: Interlocks) {
        let mut diff = |old: Interlocks, new: Interlocks, up: &'static str, down: &'static str| {
            for bit in 0..32 {
                let m = 1u32 << bit;
                if new.bits() & m != old.bits() & m {
                    let event = if new.bits() & m != 0 { up } else { down };
                    self.interlocks.push(InterlockEvent {
                        t_s,
                        name: interlock_name(bit),
                        event,
                    });
                }
            }
        };
        diff(self.last_active, active, "active", "cleared");
        diff(self.last_latched, latched, "latched", "acknowledged");
        self.last_active = active;
        self.last_latched = latched;
    }

    /// Record the scan just run; focus error counts only when `in_window`.
    pub fn record(&mut self, hil: &Hil, in_window: bool) {
        let t_s = hil.time_s();
        let plant = &hil.plant;
        // Pose, best focus and survey error once per scan: the same figures as
        // `Assembly::focus_error_m`, `focus_error_vs_table_m` and `gain_loss_db`, which would
        // each compute them again.
        let pose = plant.pose();
        let el = plant.inputs().elevation_deg;
        let (by, bz) = plant.best_focus_m();
        let (true_y, true_z) = (pose.y_m - by, pose.z_m - bz);
        let (sy, sz) = plant.survey_error_m(el);
        let (ey, ez) = (true_y - sy, true_z - sz);
        let row_due = hil.scans().is_multiple_of(self.decimate);
        let kin = if in_window || row_due {
            plant.kinematics_error_m()
        } else {
            (0.0, 0.0, 0.0)
        };
        if in_window {
            self.focus_true_y.add(true_y);
            self.focus_true_z.add(true_z);
            self.focus_true_x.add(pose.x_m);
            let gain = plant.defocus_gain();
            for (worst, f) in self.gain_loss_db.iter_mut().zip([X_BAND_HZ, KA_BAND_HZ]) {
                *worst = worst.max(gain.loss_db(f, true_z, pose.x_m.hypot(true_y)));
            }
            for (worst, e) in self
                .kinematics_error_m
                .iter_mut()
                .zip([kin.0, kin.1, kin.2])
            {
                *worst = worst.max(e.abs());
            }
            self.focus_y.add(ey);
            self.focus_z.add(ez);
        }
        let on_target = hil.has_target();
        let jacks = hil.controller.jacks();
        {
            let h = hil.harness.borrow();
            for (d, (&now, last)) in h.dac_words.iter().zip(self.last_dac.iter_mut()).enumerate() {
                let start = if let Some(released) = self.last_brake_released.get_mut(d) {
                    let on = (h.brakes_released >> d) & 1 == 1 && (h.enables >> d) & 1 == 1;
                    let rising = on && !*released;
                    *released = on;
                    rising
                } else {
                    *last == 0 && now != 0 && h.drive_powered(d)
                };
                if in_window && start {
                    if let Some(c) = self.motor_starts.get_mut(d) {
                        *c += 1;
                    }
                }
                *last = now;
            }
        }
        let currents = plant.motor_currents_a();
        for (p, i) in self.peak_current_a.iter_mut().zip(currents) {
            *p = p.max(i.abs());
        }
        if in_window {
            self.window_scans += 1;
            let [a, b] = plant.rotation().mesh_torques_n_m();
            if a <= 0.0 || b >= 0.0 {
                self.backlash_open_scans += 1;
            }
            for (s, i) in self.current_sum_a.iter_mut().zip(currents) {
                *s += i.abs();
            }
            // The reference is the host controller's: under PIL there is none to read.
            if !on_target && hil.mode() == firmware::protocol::Mode::Auto {
                let read = plant.jack_readings_noise_free_m();
                for ((s, j), x) in self.servo_error.iter_mut().zip(jacks).zip(read) {
                    s.add(j.reference_m().to_f64() - x);
                }
            }
        }
        let (active, latched) = hil.interlocks();
        if active != self.last_active || latched != self.last_latched {
            self.interlock_events(t_s, active, latched);
        }
        if row_due {
            let j = plant.jack_positions_m();
            let i = currents;
            let mode = f64::from(hil.mode() as u8);
            // one allocation per row, not one per extend
            let mut row = Vec::with_capacity(COLUMNS.len());
            row.extend_from_slice(&[t_s, el, by, bz, pose.y_m, pose.z_m, ey, ez]);
            row.extend_from_slice(&j[..JACKS]);
            row.push(pose.rotation_deg);
            row.extend_from_slice(&[i[0], i[1], i[3], i[6], i[7], mode, f64::from(active.bits())]);
            let wind = plant.mount().map_or(0.0, |m| m.wind().speed_m_per_s());
            row.extend_from_slice(&[true_y, true_z, kin.2, wind, pose.x_m]);
            self.series.push(row);
        }
    }
}

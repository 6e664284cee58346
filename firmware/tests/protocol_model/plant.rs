//! The cabinet around the controller: a trivial plant and the input-image faults.
//!
//! The plant is ideal on purpose, so that the model stays honest: each jack moves by exactly
//! the speed its DAC word commands (18 643 681 counts per m/s, the settings docs) over the time
//! to the next scan, the rotation by the mean of its two drives (4854.5 counts per deg/s), and
//! only while the drive is enabled with its brake released. The ADC words are those positions
//! rounded to the transducer LSB (0.1 µm, 0.0001 deg), and the home switch is actuated within
//! 0.4° of 0°. With such a plant no following, skew or stuck-reading interlock can trip, so the
//! model allows them only while a *freeze* (a reading that stops changing) or a limit switch
//! (which stops one jack, not tied to its position) is injected, after a gap between scans
//! (the plant runs on for the whole gap), and for 60 scans after.
//!
//! Faults are episodes of a few scans to a few seconds: e-stop, drive-ready loss, ADC fault
//! code, words beyond 24 bits, readings beyond the travel margin, limit switches, a failed HAL
//! write, overruns, a wrong home switch, frozen readings, and gaps between scans (around the
//! 60 ms watchdog and past the 1 s sequence resynchronisation).

use firmware::image::{Drives, InputImage, LimitSwitches, OutputImage, ADC_FAULT_CODE};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::model::{bit, JACK_AXIS, TRAVEL_NM};

const COUNTS_PER_M_PER_S: f64 = 18_643_681.0;
const ROT_COUNTS_PER_DEG_PER_S: f64 = 4_854.5;
/// Scans after a freeze ends during which its consequences may still show.
const PHYSICS_AFTERMATH_SCANS: u32 = 60;

/// A fault of one input, and how many more scans it lasts.
#[derive(Clone, Copy, Debug, Default)]
struct Episode<T> {
    left: u32,
    what: T,
}

impl<T: Copy> Episode<T> {
    fn get(&self) -> Option<T> {
        (self.left > 0).then_some(self.what)
    }

    fn tick(&mut self) {
        self.left = self.left.saturating_sub(1);
    }
}

/// What an ADC channel answers instead of the plant's position.
#[derive(Clone, Copy, Debug, Default)]
enum AdcFault {
    #[default]
    FaultCode,
    /// A word beyond the 24-bit range.
    Beyond24Bits(i32),
    /// A reading this far [nm or µdeg] beyond the travel (+) or below it (−).
    BeyondTravel(i64),
}

/// The plant, the clock and the fault injector.
pub struct Cabinet {
    rng: Pcg64Mcg,
    now_us: u32,
    jack_m: [f64; 6],
    rotation_deg: f64,
    last_dac: [i16; 8],
    last_enables: Drives,
    last_brakes: Drives,
    estop: Episode<()>,
    drive_lost: Episode<Drives>,
    adc: [Episode<AdcFault>; 7],
    limits: [Episode<LimitSwitches>; 7],
    output_fault: Episode<()>,
    overrun: Episode<()>,
    home_wrong: Episode<()>,
    freeze: [Episode<i32>; 7],
    aftermath: u32,
    /// Fault episodes start at this rate per scan.
    fault_rate: f64,
}

impl Cabinet {
    /// A healthy cabinet at a random clock (so the wrapping µs clock wraps in long runs).
    pub fn new(seed: u64) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x5EED_CAB1);
        let now_us = rng.random();
        Self {
            rng,
            now_us,
            jack_m: [0.0; 6],
            rotation_deg: 0.0,
            last_dac: [0; 8],
            last_enables: Drives::empty(),
            last_brakes: Drives::empty(),
            estop: Episode::default(),
            drive_lost: Episode::default(),
            adc: [Episode::default(); 7],
            limits: [Episode::default(); 7],
            output_fault: Episode::default(),
            overrun: Episode::default(),
            home_wrong: Episode::default(),
            freeze: [Episode::default(); 7],
            aftermath: 0,
            fault_rate: 1.0 / 120.0,
        }
    }

    fn true_words(&self) -> [i32; 7] {
        let mut w = [0i32; 7];
        for (w, m) in w.iter_mut().zip(self.jack_m) {
            *w = (m / 1e-7).round() as i32;
        }
        w[6] = (self.rotation_deg / 1e-4).round() as i32;
        w
    }

    /// Moves the clock to the next scan and the plant along with it, and returns the scan's
    /// image (links empty) and the interlock bits the injected freezes make possible.
    pub fn next_image(&mut self, first: bool) -> (InputImage, u32) {
        let r = &mut self.rng;
        let dt_us: u32 = if first {
            0
        } else if r.random_bool(0.004) {
            *[
                40_000,
                59_999,
                60_000,
                60_001,
                61_000,
                r.random_range(100_000..300_000),
                r.random_range(1_000_000..1_300_000),
            ]
            .get(r.random_range(0..7))
            .unwrap_or(&40_000)
        } else {
            20_000u32.wrapping_add_signed(r.random_range(-800..=800))
        };
        self.advance(dt_us);
        self.now_us = self.now_us.wrapping_add(dt_us);
        if !first {
            self.inject();
        }

        let mut img = InputImage::failsafe(self.now_us);
        let truth = self.true_words();
        for ch in 0..7 {
            let mut w = match self.freeze[ch].get() {
                Some(frozen) => frozen,
                None => truth[ch],
            };
            if let Some(f) = self.adc[ch].get() {
                w = match f {
                    AdcFault::FaultCode => ADC_FAULT_CODE,
                    AdcFault::Beyond24Bits(w) => w,
                    AdcFault::BeyondTravel(by) if ch < 6 => {
                        let (lo, hi) = TRAVEL_NM[JACK_AXIS[ch]];
                        let nm = if by > 0 { hi + by } else { lo + by };
                        (nm / 100) as i32
                    }
                    AdcFault::BeyondTravel(by) => {
                        let udeg = if by > 0 {
                            185_000_000 + by
                        } else {
                            -185_000_000 + by
                        };
                        (udeg / 100) as i32
                    }
                };
            }
            img.adc_raw[ch] = w;
        }
        // Each motor's resolver reads the speed its drive made since the last image: the DAC
        // word's, 256 resolver LSB per count (firmware::image), while enabled and released.
        let on = self.last_enables & self.last_brakes;
        for j in 0..6 {
            img.adc_raw[7 + j] = if on.contains(drive(j)) {
                i32::from(self.last_dac[j]) * 256
            } else {
                0
            };
        }
        for ax in 0..7 {
            img.limits[ax] = self.limits[ax].get().unwrap_or_default();
        }
        img.drive_ready = Drives::all() - self.drive_lost.get().unwrap_or_default();
        img.estop_ok = self.estop.get().is_none();
        let at_home = self.rotation_deg.abs() <= 0.4;
        img.rotation_home = at_home != self.home_wrong.get().is_some();
        img.output_fault = self.output_fault.get().is_some();
        img.last_exec_us = if first {
            400
        } else if self.overrun.get().is_some() {
            self.rng.random_range(20_001..40_000)
        } else {
            self.rng.random_range(250..700)
        };

        // A frozen reading, or a limit switch that stops one jack while the others of its axis
        // go on (the switches are not tied to the plant's positions), has consequences the
        // spec gives no formula for: following error, skew, a stuck reading.
        // A gap between scans moves the plant for longer than the controller's one-period
        // profile step.
        let freezing = self.freeze.iter().any(|f| f.left > 0)
            || self.limits.iter().any(|l| l.left > 0)
            || dt_us > 40_000;
        if freezing {
            self.aftermath = PHYSICS_AFTERMATH_SCANS;
        } else {
            self.aftermath = self.aftermath.saturating_sub(1);
        }
        let physics_may = if freezing || self.aftermath > 0 {
            bit::PHYSICS | bit::XDCR_FAULT
        } else {
            0
        };
        (img, physics_may)
    }

    /// The controller's outputs act on the plant until the next scan.
    pub fn apply(&mut self, out: &OutputImage) {
        self.last_dac = out.dac_words;
        self.last_enables = out.enables;
        self.last_brakes = out.brakes_released;
    }

    fn advance(&mut self, dt_us: u32) {
        let dt = f64::from(dt_us) * 1e-6;
        let on = self.last_enables & self.last_brakes;
        let dac = self.last_dac.map(f64::from);
        for (j, m) in self.jack_m.iter_mut().enumerate() {
            if on.contains(drive(j)) {
                *m += dac[j] / COUNTS_PER_M_PER_S * dt;
            }
        }
        let word = |i: usize| if on.contains(drive(i)) { dac[i] } else { 0.0 };
        let rate = (word(6) + word(7)) / 2.0 / ROT_COUNTS_PER_DEG_PER_S;
        self.rotation_deg += rate * dt;
    }

    fn inject(&mut self) {
        for e in [
            &mut self.estop as &mut dyn Tick,
            &mut self.drive_lost,
            &mut self.output_fault,
            &mut self.overrun,
            &mut self.home_wrong,
        ] {
            e.tick();
        }
        for e in self.adc.iter_mut() {
            e.tick();
        }
        for e in self.limits.iter_mut() {
            e.tick();
        }
        for e in self.freeze.iter_mut() {
            e.tick();
        }
        let r = &mut self.rng;
        if !r.random_bool(self.fault_rate) {
            return;
        }
        let short = r.random_range(1..=40);
        match r.random_range(0..10) {
            0 => {
                self.estop = Episode {
                    left: short,
                    what: (),
                }
            }
            1 => {
                let mut m = drive(r.random_range(0..8));
                if r.random_bool(0.3) {
                    m |= drive(r.random_range(0..8));
                }
                self.drive_lost = Episode {
                    left: short,
                    what: m,
                };
            }
            2 => {
                let ch = r.random_range(0..7);
                let what = match r.random_range(0..4) {
                    0 | 1 => AdcFault::FaultCode,
                    2 => AdcFault::Beyond24Bits(
                        *[0x80_0000, -0x80_0001, i32::MAX, i32::MIN]
                            .get(r.random_range(0..4))
                            .unwrap_or(&0x80_0000),
                    ),
                    _ => {
                        let by = r.random_range(21_000_000..60_000_000i64);
                        AdcFault::BeyondTravel(if r.random_bool(0.5) { by } else { -by })
                    }
                };
                self.adc[ch] = Episode {
                    left: r.random_range(1..=20),
                    what,
                };
            }
            3 | 4 => {
                let ax = r.random_range(0..7);
                let bits = *[
                    LimitSwitches::PRE_POS,
                    LimitSwitches::PRE_NEG,
                    LimitSwitches::FINAL_POS,
                    LimitSwitches::FINAL_NEG,
                    LimitSwitches::POSITIVE,
                    LimitSwitches::NEGATIVE,
                ]
                .get(r.random_range(0..6))
                .unwrap_or(&LimitSwitches::PRE_POS);
                let left = if r.random_bool(0.3) {
                    r.random_range(100..400)
                } else {
                    short
                };
                self.limits[ax] = Episode { left, what: bits };
            }
            5 => {
                self.output_fault = Episode {
                    left: r.random_range(1..=3),
                    what: (),
                }
            }
            6 => {
                self.overrun = Episode {
                    left: r.random_range(1..=5),
                    what: (),
                }
            }
            7 => {
                self.home_wrong = Episode {
                    left: r.random_range(1..=20),
                    what: (),
                }
            }
            _ => {
                let ch = r.random_range(0..7);
                let w = self.true_words()[ch];
                self.freeze[ch] = Episode {
                    left: self.rng.random_range(10..80),
                    what: w,
                };
            }
        }
    }
}

/// The drive of DAC channel `ch` (one bit per drive in channel order, image docs).
fn drive(ch: usize) -> Drives {
    Drives::from_bits_retain(1 << ch)
}

trait Tick {
    fn tick(&mut self);
}

impl<T: Copy> Tick for Episode<T> {
    fn tick(&mut self) {
        Episode::tick(self);
    }
}

//! The controller's settings as the user edits them: one TOML file, every key in SI units (or
//! counts and microseconds, as the key's name says), in the order of the settings download
//! (PROTOCOL.md §10). `srp settings` prints [`default_file`]; `--settings FILE` reads one
//! with [`from_toml_str`], and the HIL's SRC downloads the result through the protocol.
//!
//! A key maps to one download word: a quantity to its fixed-point bits (rounded to nearest;
//! the file's value is shown back as the shortest decimal that gives the same bits), a count
//! to the integer. Keys left out keep their default; an unknown key, a wrong type, a value
//! outside the fixed-point range or one the firmware's validation refuses is an error that
//! names the key.

use firmware::settings::wire::{decode, to_words, SETTINGS_WORDS};
use firmware::settings::{Settings, SettingsError};
use firmware::units::Metres;
use plant_sim::assembly::geometry::Struts;
use plant_sim::assembly::{AssemblyParams, PlantProfile};
use std::fmt::Write as _;

/// How a key's value becomes its word.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// `I8F24` fixed point: × 2²⁴ (±128, 0.0596 µ of the unit).
    Q24,
    /// `I16F16` fixed point: × 2¹⁶ (±32768, 15.3 µ of the unit).
    Q16,
    /// An integer.
    Int,
}

impl Kind {
    fn scale(self) -> f64 {
        match self {
            Kind::Q24 => 16_777_216.0,
            Kind::Q16 => 65_536.0,
            Kind::Int => 1.0,
        }
    }
}

/// One setting of the file.
#[derive(Clone, Copy, Debug)]
pub struct Key {
    /// `section.name`, as in the file.
    pub name: &'static str,
    kind: Kind,
    /// Unit, as printed.
    pub unit: &'static str,
    /// What it means, and where its default comes from.
    pub doc: &'static str,
    /// The firmware's code for a bad value of it.
    error: SettingsError,
}

const fn key(
    name: &'static str,
    kind: Kind,
    unit: &'static str,
    error: SettingsError,
    doc: &'static str,
) -> Key {
    Key {
        name,
        kind,
        unit,
        doc,
        error,
    }
}

use Kind::{Int, Q16, Q24};
use SettingsError as E;

/// Every key, in download-word order.
pub const KEYS: [Key; SETTINGS_WORDS] = [
    key("geometry.torus_radius_m", Q24, "m", E::TorusRadius,
        "radius of the circle of the three z jacks: half the 2.04 m torus diameter (Table 1); 0.1..=10"),
    key("geometry.y_jack_half_baseline_m", Q24, "m", E::YJackBaseline,
        "half the distance between the two y jacks (illustrative: the torus radius); 0.1..=10"),
    key("travel.x_min_m", Q24, "m", E::TravelX, "soft travel limit, x axis (Table 1: -3 in.); below 0"),
    key("travel.x_max_m", Q24, "m", E::TravelX, "soft travel limit, x axis (Table 1: +3 in.); above 0"),
    key("travel.y_min_m", Q24, "m", E::TravelY, "soft travel limit, y axis (Table 1: -7 in.); below 0"),
    key("travel.y_max_m", Q24, "m", E::TravelY, "soft travel limit, y axis (Table 1: +5 in.); above 0"),
    key("travel.z_min_m", Q24, "m", E::TravelZ, "soft travel limit, z axis (Table 1: -4.5 in.); below 0"),
    key("travel.z_max_m", Q24, "m", E::TravelZ, "soft travel limit, z axis (Table 1: +4.2 in.); above 0"),
    key("position_loop.position_gain_per_s", Q24, "1/s", E::Kp,
        "proportional gain Kp of each jack's position loop (Sec. V.C: 10); (0, 100]"),
    key("position_loop.speed_limit_m_per_s", Q24, "m/s", E::SpeedLimit,
        "jack speed limit (Table 1: 3 in./min); (0, 0.01], and its DAC word must fit"),
    key("position_loop.accel_limit_m_per_s2", Q24, "m/s²", E::AccelLimit,
        "jack acceleration limit (Table 1: 0.025); (0, 1]"),
    key("position_loop.scan_period_us", Int, "µs", E::ScanPeriod,
        "scan period: the board's timer, fixed at build; a download must give the board's 20000"),
    key("deadband.start_m", Q24, "m", E::Deadband,
        "a jack starts when its error exceeds this (the article's literal deadband: 0.00127); <= 0.01"),
    key("deadband.stop_m", Q24, "m", E::Deadband,
        "a moving jack stops when its error is within this; 0..=start_m"),
    key("dac.gear_ratio", Int, "", E::DacScaling, "gearbox ratio Ng (Table 3: 16)"),
    key("dac.jackscrew_rev_per_m", Int, "rev/m", E::DacScaling, "jackscrew Nj (Table 3: 2667)"),
    key("dac.resolver_rpm", Int, "r/min", E::DacScaling,
        "resolver scale: this speed ... (Sec. III.E: 3600)"),
    key("dac.resolver_mv", Int, "mV", E::DacScaling, "... gives this voltage (Sec. III.E: 8000)"),
    key("dac.dac_full_scale_mv", Int, "mV", E::DacScaling, "DAC full scale (Table 4: ±10 V)"),
    key("tolerances.skew_m", Q24, "m", E::SkewTolerance,
        "largest skew between the jacks of one axis beyond the commanded one; (0, 0.05], above 2 x deadband.start_m"),
    key("tolerances.transducer_margin_m", Q24, "m", E::TransducerMargin,
        "a reading this far outside the soft limits is a transducer fault; (0, 0.1]"),
    key("tolerances.driven_speed_m_per_s", Q24, "m/s", E::DrivenSpeed,
        "a jack counts as driven at this speed demand (stuck and following checks); below the speed limit"),
    key("tolerances.stuck_scans", Int, "scans", E::StuckScans,
        "a reading unchanged for this many driven scans is a stuck transducer; 1..=65535"),
    key("tolerances.following_window_scans", Int, "scans", E::Following,
        "following-error window; 1..=65535"),
    key("tolerances.following_min_progress", Q24, "", E::Following,
        "least fraction of the commanded travel a driven jack makes over one window; (0, 1)"),
    key("timeouts.src_command_us", Int, "µs", E::SrcTimeout,
        "no valid SRC command for this long raises SRC_TIMEOUT and holds; at least two scans"),
    key("timeouts.watchdog_us", Int, "µs", E::WatchdogTimeout,
        "a gap between scans longer than this trips WATCHDOG; at least 1.5 scans"),
    key("timeouts.overrun_trip_scans", Int, "scans", E::OverrunTrip,
        "this many overrunning scans in a row trip SCAN_OVERRUN; 1..=255"),
    key("rotation.feed1_deg", Q16, "deg", E::RotationFeed, "angle of feed cone 1 (illustrative); within the limits"),
    key("rotation.feed2_deg", Q16, "deg", E::RotationFeed, "angle of feed cone 2"),
    key("rotation.feed3_deg", Q16, "deg", E::RotationFeed, "angle of feed cone 3"),
    key("rotation.min_deg", Q16, "deg", E::RotationLimits,
        "lowest allowed angle (cable wrap, illustrative); >= -400"),
    key("rotation.max_deg", Q16, "deg", E::RotationLimits, "highest allowed angle; <= 400"),
    key("rotation.speed_limit_deg_per_s", Q16, "deg/s", E::RotationSpeed,
        "rotation speed limit (Table 1: 4); (0, 10]"),
    key("rotation.accel_deg_per_s2", Q16, "deg/s²", E::RotationAccel,
        "acceleration of the trapezoidal profile (Table 1: 1); (0, 10]"),
    key("rotation.in_position_deg", Q16, "deg", E::RotationInPosition,
        "in position within this (Table 1 accuracy: 0.0022); (0, 1]"),
    key("rotation.position_gain_per_s", Q24, "1/s", E::RotationKp,
        "gain of the rotation loop around its profile (illustrative); (0, 20]"),
    key("rotation.gear_ratio", Int, "", E::RotationDac,
        "motor radians per ring radian (illustrative, as assembly.toml); full speed must fit the DAC"),
    key("rotation.preload_counts", Int, "DAC counts", E::RotationPreload,
        "anti-backlash preload: drive A +this, drive B -this (284 = 86.7 mV: 0.74 A a drive, sized to hold the ring's largest load 2819 N m x 1.5 from both flanks); >= 0"),
    key("rotation.preload_full_below_deg_per_s", Q16, "deg/s", E::RotationPreload,
        "full preload below this profile speed (4 = the speed limit: kept through slews)"),
    key("rotation.preload_zero_above_deg_per_s", Q16, "deg/s", E::RotationPreload,
        "no preload above this profile speed (linear fade between); above the full-preload speed"),
    key("rotation.following_tolerance_deg", Q16, "deg", E::RotationTolerance,
        "largest |profile - measured| before FOLLOWING_ERR; above 0"),
    key("rotation.transducer_margin_deg", Q16, "deg", E::RotationTolerance,
        "an encoder reading this far outside the limits is out of range; above 0"),
    key("rotation.home_deg", Q16, "deg", E::RotationHome, "angle at which the home switch is actuated; within the limits"),
    key("rotation.home_window_deg", Q16, "deg", E::RotationHome,
        "with the home switch actuated the encoder must read within this of home_deg; 0 disables"),
    key("elevation.max_rate_udeg_per_s", Int, "µdeg/s", E::Elevation,
        "largest |elevation rate| used for extrapolation; >= 0"),
    key("elevation.horizon_us", Int, "µs", E::Elevation,
        "extrapolation stops this long after the newest sample; (0, stale_after_us]"),
    key("elevation.stale_after_us", Int, "µs", E::Elevation,
        "the estimate is stale (offsets frozen) this long after the newest sample; at least a scan"),
    key("elevation.rate_baseline_min_us", Int, "µs", E::Elevation,
        "shortest sample span a rate is measured over"),
    key("elevation.rate_baseline_max_us", Int, "µs", E::Elevation,
        "longest sample span a rate is measured over; >= rate_baseline_min_us"),
    key("geometry.strut_length_x_m", Q24, "m", E::StrutLength, STRUT_DOC),
    key("geometry.strut_length_y_m", Q24, "m", E::StrutLength, STRUT_DOC),
    key("geometry.strut_length_z_m", Q24, "m", E::StrutLength, STRUT_DOC),
    key("feed_forward.gain", Q24, "", E::FeedForward,
        "velocity feed-forward from the table's slope x the elevation rate (0: the article's pure P loop); 0..=1.5"),
    key("feed_forward.tracking_speed_m_per_s", Q24, "m/s", E::FeedForward,
        "while the feed-forward (filtered) asks more, a jack follows its moving target inside the deadband, down to half this; below the speed limit"),
    key("deadband.filter_shift", Int, "", E::Deadband,
        "the deadband judges the error low-passed by 2^-k per scan (time constant ~2^k scans; 0: raw); 0..=8"),
    key("deadband.start_scans", Int, "scans", E::Deadband,
        "the filtered error must stay beyond start_m this many scans in a row to start a jack; 1..=50"),
    key("deadband.noise_sigma_m", Q24, "m", E::Deadband,
        "transducer noise sigma as commissioned (0: not checked); stop_m and start_m - stop_m must be >= 3 x the filtered sigma, sigma/sqrt(2^(k+1) - 1); left out: the plant's"),
    key("feed_forward.tracking_filter_shift", Int, "", E::FeedForward,
        "the tracking decision low-passes the feed-forward by 2^-k per scan (6: ~1.3 s); 0..=10"),
    key("brakes.release_delay_us", Int, "µs", E::Brakes,
        "from energising a jack's brake coil to driving its motor: the brake's release time plus margin; 0..=1e6"),
    key("brakes.settle_us", Int, "µs", E::Brakes,
        "a jack at rest this long after a move has its brake set; 0..=6e7"),
    key("tolerances.skew_abs_m", Q24, "m", E::SkewTolerance,
        "largest measured skew of an axis, whatever was commanded: trips in standby and auto, refuses those modes, manual jogs may only reduce it; skew_m..=0.05"),
    key("tolerances.resolver_window_scans", Int, "scans", E::ResolverCheck,
        "window of the resolver cross-check: while a jack's drive is enabled, its transducer's travel over this many scans must match what its motor's resolver speed integrates to; 1..=3000"),
    key("tolerances.resolver_mismatch_m", Q24, "m", E::ResolverCheck,
        "absolute part of the resolver cross-check's tolerance (noise, screw compliance): RESOLVER_MISMATCH beyond it plus the ratio part; 0 < it <= 0.01"),
    key("tolerances.resolver_mismatch_ratio", Q24, "", E::ResolverCheck,
        "relative part of the resolver cross-check's tolerance, a fraction of the resolver's travel over the window (scale errors of resolver and transducer); 0 < it <= 1"),
];

const STRUT_DOC: &str = "strut length pin to pin at zero travel, for the lean correction; \
    0: the article's small-angle map; left out: the plant's (realistic: [realistic.geometry], \
    ideal: 0); 0 or 0.3..=20";

/// The keys that describe the machine rather than tune the controller: a file that leaves
/// them out gets the plant's ([`for_plant`]), so `srp settings` prints them commented out.
fn is_machine_key(name: &str) -> bool {
    name.starts_with("geometry.strut_length_") || name == "deadband.noise_sigma_m"
}

/// Why a settings file was refused; the message names the key.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SettingsFileError(pub String);

impl std::fmt::Display for SettingsFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SettingsFileError {}

/// The keys the firmware reports `e` for (several keys share a check, e.g. the DAC chain).
pub fn keys_of(e: SettingsError) -> Vec<&'static str> {
    KEYS.iter()
        .filter(|k| k.error == e)
        .map(|k| k.name)
        .collect()
}

/// The firmware's built-in settings with the machine values of the plant the HIL drives, as
/// commissioning enters them: the strut lengths from the drawings (the realistic profile's
/// struts, one length per axis, the mean of its jacks'; none, 0: the small-angle map, for
/// the ideal one) and the transducer noise σ as measured at standstill (the profile's
/// `noise_sigma` of its jack transducers).
pub fn for_plant(assembly: &AssemblyParams, profile: PlantProfile) -> Settings {
    let mut s = Settings::default();
    s.deadband.noise_sigma_m = Metres::from_f64(match profile {
        PlantProfile::Realistic => assembly.realistic.sensors.jack.noise_sigma,
        PlantProfile::Ideal => assembly.transducers.jack.noise_sigma,
    });
    if profile == PlantProfile::Realistic {
        let l = Struts::new(&assembly.realistic.geometry).nominal_lengths_m();
        let mean = |r: core::ops::Range<usize>| {
            let n = r.len() as f64;
            l.get(r).map_or(0.0, |v| v.iter().sum::<f64>() / n)
        };
        s.geometry.strut_lengths_m = [mean(0..1), mean(1..3), mean(3..6)].map(Metres::from_f64);
    }
    s
}

/// The settings of a file over the firmware's built-in ones (see [`from_toml_str_over`]).
pub fn from_toml_str(text: &str) -> Result<Settings, SettingsFileError> {
    from_toml_str_over(&Settings::default(), text)
}

/// The settings of a file (keys left out keep their value in `base`), validated as the
/// firmware validates a download.
pub fn from_toml_str_over(base: &Settings, text: &str) -> Result<Settings, SettingsFileError> {
    let words = words_of(base, text)?;
    let name = |e: SettingsError| {
        SettingsFileError(format!(
            "`{}`: refused by the firmware's check {e:?} (`srp settings` gives the range)",
            keys_of(e).join("`, `")
        ))
    };
    let s = decode(&words).map_err(name)?;
    s.validate().map_err(name)?;
    Ok(s)
}

/// The download words of a file: `base`'s, with each key given replaced.
fn words_of(base: &Settings, text: &str) -> Result<[i32; SETTINGS_WORDS], SettingsFileError> {
    let err = |m: String| SettingsFileError(m);
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| err(format!("not TOML: {}", e.message())))?;
    let mut words = to_words(base);
    for (section, body) in &table {
        let toml::Value::Table(body) = body else {
            return Err(err(format!("`{section}` is not a [section]")));
        };
        for (name, value) in body {
            let full = format!("{section}.{name}");
            let (i, k) = KEYS
                .iter()
                .enumerate()
                .find(|(_, k)| k.name == full)
                .ok_or_else(|| {
                    err(format!(
                        "`{full}` is not a controller setting (`srp settings` lists them)"
                    ))
                })?;
            let w = word(k, value).map_err(|why| err(format!("`{full}`: {why}")))?;
            if let Some(slot) = words.get_mut(i) {
                *slot = w;
            }
        }
    }
    Ok(words)
}

fn word(k: &Key, value: &toml::Value) -> Result<i32, String> {
    let x = match (k.kind, value) {
        (Kind::Int, toml::Value::Integer(n)) => {
            return i32::try_from(*n).map_err(|_| format!("{n} is out of range"))
        }
        (Kind::Int, _) => return Err("must be an integer".into()),
        (_, toml::Value::Float(x)) => *x,
        (_, toml::Value::Integer(n)) => *n as f64,
        _ => return Err(format!("must be a number in {}", unit_or_ratio(k))),
    };
    let w = (x * k.kind.scale()).round();
    if !w.is_finite() || w < f64::from(i32::MIN) || w > f64::from(i32::MAX) {
        return Err(format!(
            "{x} is outside the fixed-point range ±{}",
            f64::from(i32::MAX) / k.kind.scale()
        ));
    }
    Ok(w as i32)
}

fn unit_or_ratio(k: &Key) -> &'static str {
    if k.unit.is_empty() {
        "(a ratio)"
    } else {
        k.unit
    }
}

/// The value of word `w` of key `k` as the shortest decimal that gives the same word.
fn value_text(k: &Key, w: i32) -> String {
    if k.kind == Kind::Int {
        return w.to_string();
    }
    let x = f64::from(w) / k.kind.scale();
    for digits in 0..=12 {
        let t = format!("{x:.digits$}");
        if t.parse::<f64>()
            .is_ok_and(|y| (y * k.kind.scale()).round() == f64::from(w))
        {
            return if t.contains('.') { t } else { format!("{t}.0") };
        }
    }
    format!("{x:?}")
}

/// `s` as a settings file: every key with its unit and meaning, by section in download order
/// (a machine key at its default 0 commented out, so that the file leaves it to the plant).
pub fn to_toml(s: &Settings) -> String {
    let words = to_words(s);
    let mut out = String::from(
        "# SRDC controller settings (`srp settings`): every key the firmware takes, in SI units\n\
         # or the unit its name says, with its meaning and allowed range. `--settings FILE`\n\
         # gives them to every HIL command; the SRC downloads them to the firmware through the\n\
         # protocol (PROTOCOL.md §10) before the table. Keys left out keep these defaults;\n\
         # the strut lengths, commented out, are the plant's.\n",
    );
    let section_of = |k: &Key| k.name.split_once('.').map_or("", |(sec, _)| sec);
    let mut sections: Vec<&str> = Vec::new();
    for k in &KEYS {
        if !sections.contains(&section_of(k)) {
            sections.push(section_of(k));
        }
    }
    for sec in sections {
        let _ = write!(out, "\n[{sec}]\n");
        for (k, w) in KEYS.iter().zip(words).filter(|(k, _)| section_of(k) == sec) {
            write_key(&mut out, k, w);
        }
    }
    out
}

fn write_key(out: &mut String, k: &Key, w: i32) {
    let name = k.name.split_once('.').map_or(k.name, |(_, n)| n);
    let unit = if k.unit.is_empty() {
        String::new()
    } else {
        format!(" [{}]", k.unit)
    };
    let _ = writeln!(out, "# {}{unit}", k.doc);
    let comment = if is_machine_key(k.name) && w == 0 {
        "# "
    } else {
        ""
    };
    let _ = writeln!(out, "{comment}{name} = {}", value_text(k, w));
}

/// The file of the firmware's built-in settings.
pub fn default_file() -> String {
    to_toml(&Settings::default())
}

#[cfg(test)]
mod tests {
    use super::*;
    use firmware::units::PerSecond;

    #[test]
    fn the_default_file_reads_back_to_the_defaults_bit_for_bit() {
        assert_eq!(from_toml_str(&default_file()), Ok(Settings::default()));
        let a = Settings::article_deadband();
        assert_eq!(from_toml_str(&to_toml(&a)), Ok(a));
        assert!(default_file().contains("position_gain_per_s = 10.0"));
        assert!(default_file().contains("torus_radius_m = 1.02\n"));
    }

    #[test]
    fn every_key_is_its_own_word() {
        // one key changed by one LSB changes exactly its word
        let base = to_words(&Settings::default());
        for (i, k) in KEYS.iter().enumerate() {
            let w = base[i] + 1;
            let (sec, name) = k.name.split_once('.').unwrap();
            let value = if k.kind == Kind::Int {
                w.to_string()
            } else {
                format!("{:?}", f64::from(w) / k.kind.scale())
            };
            let mut want = base;
            want[i] = w;
            let text = format!("[{sec}]\n{name} = {value}\n");
            assert_eq!(
                words_of(&Settings::default(), &text),
                Ok(want),
                "{}",
                k.name
            );
        }
    }

    #[test]
    fn protocol_md_lists_every_word_and_every_code() {
        let doc = include_str!("../../firmware/PROTOCOL.md");
        let table = |header: &str| -> Vec<Vec<String>> {
            let start = doc
                .find(header)
                .unwrap_or_else(|| panic!("no table {header}"));
            doc[start..]
                .lines()
                .skip(2)
                .take_while(|l| l.starts_with('|'))
                .map(|l| l.split('|').map(|c| c.trim().to_string()).collect())
                .collect()
        };
        let words = table("| word | key (`srp settings`) | format | unit |");
        assert_eq!(words.len(), SETTINGS_WORDS);
        for (i, (row, k)) in words.iter().zip(KEYS).enumerate() {
            let format = match k.kind {
                Kind::Q24 => "Q8.24",
                Kind::Q16 => "Q16.16",
                Kind::Int => "int",
            };
            assert_eq!(row[1], i.to_string());
            assert_eq!(row[2], format!("`{}`", k.name), "word {i}");
            assert_eq!(row[3], format, "word {i}");
        }
        let codes = table("| code | name | keys |");
        assert_eq!(codes.len(), SettingsError::ALL.len());
        for (row, e) in codes.iter().zip(SettingsError::ALL) {
            assert_eq!(row[1], (64 + e.code()).to_string());
            assert_eq!(row[2], format!("`{e:?}`"));
            let keys: Vec<String> = keys_of(e).iter().map(|k| format!("`{k}`")).collect();
            assert_eq!(row[3], keys.join(", "), "{e:?}");
        }
    }

    #[test]
    fn a_partial_file_changes_only_its_keys() {
        let s = from_toml_str("[position_loop]\nposition_gain_per_s = 3.4\n").unwrap();
        let mut want = Settings::default();
        want.position_loop.kp_per_s = PerSecond::from_f64(3.4);
        assert_eq!(s, want);
    }

    #[test]
    fn a_bad_file_names_the_key() {
        let bad = |t: &str| from_toml_str(t).unwrap_err().0;
        assert!(bad("[position_loop]\nposition_gain_per_s = 0.0\n")
            .contains("`position_loop.position_gain_per_s`"));
        assert!(bad("[position_loop]\nkp_per_s = 5.0\n")
            .contains("`position_loop.kp_per_s` is not a controller setting"));
        assert!(bad("[tolerances]\nstuck_scans = 2.5\n").contains("must be an integer"));
        assert!(bad("[tolerances]\nstuck_scans = 70000\n").contains("`tolerances.stuck_scans`"));
        assert!(bad("[travel]\nx_max_m = 200.0\n").contains("fixed-point range"));
        assert!(
            bad("[dac]\ngear_ratio = 0\n").contains("`dac.gear_ratio`, `dac.jackscrew_rev_per_m`")
        );
        assert!(bad("position_gain_per_s = 5.0\n").contains("not a [section]"));
    }
}

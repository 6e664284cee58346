//! What the spec fixes: interlock bits, flags and error codes (PROTOCOL.md §5, §7), the
//! documented defaults of `Settings::default()`, and the exact conversions of §1.

/// Interlock bits, PROTOCOL.md §5.
pub mod bit {
    /// E-stop loop open.
    pub const ESTOP: u32 = 1 << 0;
    /// Drive-ready lost (any mode but off), or a HAL write failed.
    pub const DRIVE_FAULT: u32 = 1 << 1;
    /// ADC fault code, reading beyond travel ± margin, frozen while driven, home window.
    pub const XDCR_FAULT: u32 = 1 << 2;
    /// A final-limit switch trips: latched on its rising edge, active while held.
    pub const FINAL_LIMIT: u32 = 1 << 3;
    /// Following error.
    pub const FOLLOWING_ERR: u32 = 1 << 4;
    /// y skew.
    pub const SKEW_Y: u32 = 1 << 5;
    /// z skew.
    pub const SKEW_Z: u32 = 1 << 6;
    /// Gap between two scans longer than the watchdog time.
    pub const WATCHDOG: u32 = 1 << 7;
    /// Consecutive overruns.
    pub const SCAN_OVERRUN: u32 = 1 << 8;
    /// A jack's transducer travel disagrees with its motor's resolver speed.
    pub const RESOLVER_MISMATCH: u32 = 1 << 9;
    /// Pre-limit switch tripped.
    pub const PRE_LIMIT: u32 = 1 << 16;
    /// Reading at or beyond its soft travel limit.
    pub const SOFT_LIMIT: u32 = 1 << 17;
    /// No valid SRC command for the SRC timeout.
    pub const SRC_TIMEOUT: u32 = 1 << 18;
    /// Elevation stale.
    pub const ELEV_STALE: u32 = 1 << 19;
    /// Predecessor overran.
    pub const OVERRUN: u32 = 1 << 20;
    /// Target clamped to travel.
    pub const TARGET_CLAMPED: u32 = 1 << 21;
    /// Bits 0-15: safety interlocks (latch, safe state, fault).
    pub const SAFETY: u32 = 0xFFFF;
    /// The bits the model cannot predict from the spec: they depend on the plant's motion.
    pub const PHYSICS: u32 = FOLLOWING_ERR | SKEW_Y | SKEW_Z | RESOLVER_MISMATCH;

    /// §5's names, by bit.
    const NAMES: [(u32, &str); 16] = [
        (ESTOP, "ESTOP"),
        (DRIVE_FAULT, "DRIVE_FAULT"),
        (XDCR_FAULT, "XDCR_FAULT"),
        (FINAL_LIMIT, "FINAL_LIMIT"),
        (FOLLOWING_ERR, "FOLLOWING_ERR"),
        (SKEW_Y, "SKEW_Y"),
        (SKEW_Z, "SKEW_Z"),
        (WATCHDOG, "WATCHDOG"),
        (SCAN_OVERRUN, "SCAN_OVERRUN"),
        (RESOLVER_MISMATCH, "RESOLVER_MISMATCH"),
        (PRE_LIMIT, "PRE_LIMIT"),
        (SOFT_LIMIT, "SOFT_LIMIT"),
        (SRC_TIMEOUT, "SRC_TIMEOUT"),
        (ELEV_STALE, "ELEV_STALE"),
        (OVERRUN, "OVERRUN"),
        (TARGET_CLAMPED, "TARGET_CLAMPED"),
    ];

    /// The §5 names of the bits of `mask` ("none" if empty), for violation messages.
    pub fn names(mask: u32) -> String {
        let mut n: Vec<String> = NAMES
            .iter()
            .filter(|(b, _)| mask & b != 0)
            .map(|(_, name)| (*name).to_string())
            .collect();
        let unnamed = NAMES.iter().fold(mask, |m, (b, _)| m & !b);
        if unnamed != 0 {
            n.push(format!("{unnamed:#x}"));
        }
        if n.is_empty() {
            "none".to_string()
        } else {
            n.join("|")
        }
    }
}

/// Status flag bits, PROTOCOL.md §5.
pub mod flag {
    /// ≥ 1 good elevation sample since start.
    pub const ELEVATION_VALID: u16 = 1 << 0;
    /// The estimate includes extrapolation.
    pub const ELEVATION_EXTRAPOLATED: u16 = 1 << 1;
    /// No good sample for the stale time.
    pub const ELEVATION_STALE: u16 = 1 << 2;
    /// The active table came from a download.
    pub const TABLE_DOWNLOADED: u16 = 1 << 3;
    /// A download is open.
    pub const TABLE_LOADING: u16 = 1 << 4;
    /// No valid position command within the SRC timeout.
    pub const SRC_TIMEOUT: u16 = 1 << 5;
    /// At least one drive enabled.
    pub const DRIVES_ENABLED: u16 = 1 << 6;
    /// At least one brake released.
    pub const BRAKES_RELEASED: u16 = 1 << 7;
    /// Every jack within its deadband.
    pub const IN_POSITION: u16 = 1 << 8;
    /// Rotation at its target.
    pub const ROTATION_IN_POSITION: u16 = 1 << 9;
    /// A position command was accepted since start.
    pub const POSITION_ACCEPTED: u16 = 1 << 10;
    /// The settings in force came from a download.
    pub const SETTINGS_DOWNLOADED: u16 = 1 << 11;
    /// A settings download is open.
    pub const SETTINGS_LOADING: u16 = 1 << 12;
}

/// Error codes, PROTOCOL.md §7.
pub mod code {
    /// CRC mismatch.
    pub const BAD_CRC: u8 = 1;
    /// Broken stuffing.
    pub const BAD_FRAMING: u8 = 2;
    /// Over 128 decoded bytes.
    pub const FRAME_TOO_LONG: u8 = 3;
    /// Short payload or wrong body length.
    pub const BAD_LENGTH: u8 = 4;
    /// Type not accepted on this link.
    pub const UNKNOWN_TYPE: u8 = 5;
    /// A field outside its range.
    pub const FIELD_OUT_OF_RANGE: u8 = 6;
    /// Sequence not newer.
    pub const STALE_SEQUENCE: u8 = 7;
    /// Chunk or commit without a download.
    pub const TABLE_NOT_BEGUN: u8 = 8;
    /// Chunk's first index is not the next.
    pub const CHUNK_OUT_OF_ORDER: u8 = 9;
    /// Elevations not strictly increasing.
    pub const TABLE_NOT_INCREASING: u8 = 10;
    /// Offset outside the offset limits.
    pub const TABLE_OFFSET_OUTSIDE_TRAVEL: u8 = 11;
    /// Commit before all points arrived.
    pub const TABLE_INCOMPLETE: u8 = 12;
    /// Table CRC differs.
    pub const TABLE_CRC_MISMATCH: u8 = 13;
    /// Table elevation outside 0..=90°.
    pub const TABLE_ELEVATION_OUT_OF_RANGE: u8 = 14;
    /// Elevation sample outside 0..=90°.
    pub const ELEVATION_OUT_OF_RANGE: u8 = 15;
    /// Chunk past the point count.
    pub const TABLE_CHUNK_BEYOND_COUNT: u8 = 17;
    /// §10: settings chunk or commit without a begin.
    pub const SETTINGS_NOT_BEGUN: u8 = 18;
    /// §10: settings chunk not at the next word.
    pub const SETTINGS_CHUNK_OUT_OF_ORDER: u8 = 19;
    /// §10: settings chunk past the last word.
    pub const SETTINGS_CHUNK_BEYOND_COUNT: u8 = 20;
    /// §10: settings commit before the last word.
    pub const SETTINGS_INCOMPLETE: u8 = 21;
    /// §10: settings CRC differs.
    pub const SETTINGS_CRC_MISMATCH: u8 = 22;
    /// Not allowed in the present mode.
    pub const NOT_ALLOWED_IN_MODE: u8 = 32;
    /// Outside the travel.
    pub const COMMAND_OUTSIDE_TRAVEL: u8 = 33;
    /// An interlock forbids it.
    pub const INTERLOCK_ACTIVE: u8 = 34;
}

/// §10: words in a settings download, most words in one chunk, the one layout.
pub const SETTINGS_WORDS: usize = 62;
/// §10: most words in one settings chunk.
pub const SETTINGS_CHUNK_WORDS: u8 = 8;
/// §10: the settings layout the begin must name.
pub const SETTINGS_LAYOUT: u16 = 4;
/// `brakes.release_delay_us` = 100 ms: a jack's brake output is on this many scans before
/// its DAC word may leave 0 (§10, `brakes`).
pub const BRAKE_RELEASE_SCANS: u32 = 5;

// ---- Settings::default(), as documented -------------------------------------------------

/// Travel of Table 1 [nm] (x, y, z): the position limits and the default offset limits.
pub const TRAVEL_NM: [(i64, i64); 3] = [
    (-76_200_000, 76_200_000),
    (-177_800_000, 127_000_000),
    (-114_300_000, 106_680_000),
];
/// Axis of each jack (x; y1, y2; z1, z2, z3).
pub const JACK_AXIS: [usize; 6] = [0, 1, 1, 2, 2, 2];
pub const PERIOD_US: u32 = 20_000;
pub const SRC_TIMEOUT_US: u32 = 100_000;
pub const WATCHDOG_US: u32 = 60_000;
pub const OVERRUN_TRIP_SCANS: u32 = 3;
pub const STALE_US: u32 = 250_000;
pub const RESYNC_US: u32 = 1_000_000;
/// Transducer margin beyond the travel: 20 mm.
pub const XDCR_MARGIN_NM: i64 = 20_000_000;
/// Rotation limits ±185° and the encoder margin 5°, home 0° with a 1° window [µdeg].
pub const ROT_LIMIT_UDEG: i64 = 185_000_000;
pub const ROT_MARGIN_UDEG: i64 = 5_000_000;
pub const HOME_WINDOW_UDEG: i64 = 1_000_000;
/// The feed cones 1..=3 at −120°, 0°, +120° (settings docs, illustrative) [µdeg].
pub const FEED_UDEG: [i64; 3] = [-120_000_000, 0, 120_000_000];
/// The rotation accuracy of Table 1, 0.0022° (the settings' in-position band) [µdeg], plus
/// 16 µdeg for the `I16F16` rounding of the angle.
pub const ROT_ACCURACY_UDEG: i64 = 2_200 + 16;
/// A jack held where it was (§3, entering manual) keeps its error (target − measured) within
/// this [nm]: stopping from full speed at the acceleration limit takes three 20 ms scans and
/// under 50 µm, the deadband starts at 8 µm (settings docs; 20 µm before); twice their sum
/// (then 20 µm), rounded up: it holds for the narrower deadband too.
pub const HELD_ERROR_NM: i64 = 150_000;
/// §3 jog: axis 6 is the rotation.
pub const JOG_AXIS_ROTATION: u8 = 6;
/// Extrapolation bound of the elevation estimate: 0.5 deg/s for 100 ms [µdeg].
pub const ELEV_EXTRAP_UDEG: i64 = 50_000;
/// Full speed 0.00127 m/s at 18 643 681 counts per m/s (settings docs): 23 677.5 counts.
pub const JACK_FULL_COUNTS: i32 = 23_678;
/// Rotation (settings and rotation docs): drive A = v + p, drive B = v − p, with the rate
/// demand |v| ≤ 4 deg/s at 4854.5 counts per deg/s and the preload |p| ≤ 1638 counts.
pub const ROT_FULL_COUNTS: i32 = 19_418 + 1;
/// The anti-backlash preload [DAC counts].
pub const ROT_PRELOAD_COUNTS: i32 = 1_638 + 1;
/// Slew limit of a jack's speed demand: 0.025 m/s² × 20 ms = 0.5 mm/s = 9 321.8 counts.
pub const JACK_SLEW_COUNTS: i32 = 9_323;

// ---- Exact conversions of §1 ----------------------------------------------------------------

/// `n / d` rounded to nearest; both neighbours when it is a tie (direction unspecified).
pub fn nearest(n: i128, d: i128) -> (i128, i128) {
    let q = n.div_euclid(d);
    let r = n.rem_euclid(d);
    match (2 * r).cmp(&d) {
        std::cmp::Ordering::Less => (q, q),
        std::cmp::Ordering::Greater => (q + 1, q + 1),
        std::cmp::Ordering::Equal => (q, q + 1),
    }
}

/// nm → `I8F24` bits (`× 2¹⁵ / 5⁹`, odd denominator: never a tie).
pub fn nm_bits(nm: i64) -> i64 {
    nearest(i128::from(nm) << 15, 1_953_125).0 as i64
}

/// Jack ADC word [0.1 µm] → `I8F24` bits (`× 2¹⁷ / 5⁷`).
pub fn jack_bits(word: i32) -> i64 {
    nearest(i128::from(word) << 17, 78_125).0 as i64
}

/// `I8F24` bits → nm, both candidates of a tie.
pub fn bits_nm(bits: i64) -> (i64, i64) {
    let (a, b) = nearest(i128::from(bits) * 1_953_125, 1 << 15);
    (a as i64, b as i64)
}

/// Rotation ADC word [0.0001 deg] → `I16F16` bits (`× 2¹² / 5⁴`).
pub fn rot_bits(word: i32) -> i64 {
    nearest(i128::from(word) << 12, 625).0 as i64
}

/// `I16F16` bits → µdeg, both candidates of a tie.
pub fn bits_udeg(bits: i64) -> (i64, i64) {
    let (a, b) = nearest(i128::from(bits) * 15_625, 1 << 10);
    (a as i64, b as i64)
}

/// µdeg → `I16F16` bits (`× 2¹⁰ / 5⁶`): the table's "after rounding to 15.3 µdeg".
pub fn udeg_bits(udeg: i32) -> i64 {
    nearest(i128::from(udeg) << 10, 15_625).0 as i64
}

/// A 24-bit reading (not the fault code, not beyond 24 bits).
pub fn valid_word(w: i32) -> bool {
    (-0x7F_FFFF..=0x7F_FFFF).contains(&w)
}

pub fn within_travel(axis: usize, nm: i64) -> bool {
    let (lo, hi) = TRAVEL_NM[axis];
    let b = nm_bits(nm);
    b >= nm_bits(lo) && b <= nm_bits(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_conversions_round_to_nearest() {
        // 0.0762 m in I8F24 is 1 278 423.86 bits; −0.1778 m is −2 982 988.99.
        assert_eq!(nm_bits(76_200_000), 1_278_424);
        assert_eq!(nm_bits(-177_800_000), -2_982_989);
        // One jack LSB (0.1 µm) is 1.677 bits.
        assert_eq!(jack_bits(1), 2);
        assert_eq!(jack_bits(-3), -5);
        assert_eq!(bits_nm(1 << 24), (1_000_000_000, 1_000_000_000));
        assert_eq!(rot_bits(10_000), 65_536);
        assert_eq!(udeg_bits(1_000_000), 65_536);
        assert_eq!(nearest(5, 2), (2, 3));
        assert_eq!(nearest(-5, 2), (-3, -2));
    }
}

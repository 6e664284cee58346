//! ADC words to positions: the transducer scalings of [`crate::image`] in fixed point.
//!
//! A jack channel has an LSB of 0.1 µm: `Metres` bits = `raw · 2²⁴ / 10⁷`. A rotation channel
//! has an LSB of 0.0001 deg: `Degrees` bits = `raw · 2¹⁶ / 10⁴`. Both are evaluated on `|raw|`
//! as one widening multiply by a Q-scaled reciprocal and a shift (no division in the scan):
//!
//! | channel | factor | exact factor | worst error over 24-bit words | nearest half-LSB |
//! |---|---|---|---|---|
//! | jack | `1 844 674 407 371 / 2⁴⁰` | `2⁶⁴ / 10⁷ / 2⁴⁰` | +3.4·10⁻⁷ LSB | 1/(2·78 125) = 6.4·10⁻⁶ LSB |
//! | rotation | `112 589 990 684 / 2³⁴` | `2⁵⁰ / 10⁴ / 2³⁴` | −1.3·10⁻⁴ LSB | 1/(2·625) = 8·10⁻⁴ LSB |
//!
//! The exact value `raw · 2¹⁷ / 5⁷` (jack) or `raw · 2¹² / 5⁴` (rotation) has a fractional part
//! that is a multiple of 1/78 125 or 1/625, never exactly ½, so an error smaller than the
//! distance to the nearest half leaves every word correctly rounded (an exhaustive test checks
//! all 2²⁴ words of both channels). `|raw| · factor` stays below 2⁶⁴ for `|raw| < 2²³`.
//! Words outside the 24-bit range, and the fault code, are no reading.

use crate::image::ADC_FAULT_CODE;
use crate::units::{Degrees, Metres};

/// Largest magnitude of a 24-bit two's-complement word other than the fault code.
const RAW_MAX: u32 = 0x7F_FFFF;
/// `round(2⁶⁴ / 10⁷)`: 2²⁴/10⁷ in Q40.
const JACK_Q40: u64 = 1_844_674_407_371;
/// `round(2⁵⁰ / 10⁴)`: 2¹⁶/10⁴ in Q34.
const ROTATION_Q34: u64 = 112_589_990_684;

/// `round(raw · factor / 2^shift)`, sign of `raw`; `None` for the fault code or a word beyond
/// 24 bits.
fn scale(raw: i32, factor: u64, shift: u32) -> Option<i32> {
    if raw == ADC_FAULT_CODE || raw.unsigned_abs() > RAW_MAX {
        return None;
    }
    let magnitude = (u64::from(raw.unsigned_abs()) * factor + (1 << (shift - 1))) >> shift;
    let magnitude = i32::try_from(magnitude).ok()?;
    Some(if raw < 0 { -magnitude } else { magnitude })
}

/// A jack transducer word [0.1 µm] as metres; `None` for the fault code or a word beyond 24 bits.
pub fn jack_position_m(raw: i32) -> Option<Metres> {
    scale(raw, JACK_Q40, 40).map(Metres::from_bits)
}

/// The rotation encoder word [0.0001 deg] as degrees; `None` for the fault code or a word beyond
/// 24 bits.
pub fn rotation_angle_deg(raw: i32) -> Option<Degrees> {
    scale(raw, ROTATION_Q34, 34).map(Degrees::from_bits)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `round(raw · num / den)` exactly, for `den` odd (no exact halves).
    fn exact(raw: i32, num: i64, den: i64) -> i32 {
        let n = i64::from(raw) * num;
        let q = (2 * n.abs() + den) / (2 * den);
        (if n < 0 { -q } else { q }) as i32
    }

    #[test]
    fn test_every_24_bit_word_is_correctly_rounded() {
        for raw in -(RAW_MAX as i32)..=RAW_MAX as i32 {
            assert_eq!(
                jack_position_m(raw).map(Metres::to_bits),
                Some(exact(raw, 1 << 17, 78_125)),
                "jack word {raw}"
            );
            assert_eq!(
                rotation_angle_deg(raw).map(Degrees::to_bits),
                Some(exact(raw, 1 << 12, 625)),
                "rotation word {raw}"
            );
        }
        // The words the truncated factors of an earlier version got 1 LSB wrong.
        assert_eq!(
            rotation_angle_deg(-491_903).map(Degrees::to_bits),
            Some(-3_223_736)
        );
    }

    #[test]
    fn test_fault_code_and_out_of_range_words_are_no_reading() {
        for raw in [ADC_FAULT_CODE, 0x80_0000, -0x80_0001, i32::MAX, i32::MIN] {
            assert_eq!(jack_position_m(raw), None, "{raw}");
            assert_eq!(rotation_angle_deg(raw), None, "{raw}");
        }
    }

    #[test]
    fn test_adc_scaling_matches_documented_lsb() {
        for raw in [-8_388_607, -1_143_000, -1, 0, 1, 254, 1_066_800, 8_388_607] {
            let m: f64 = jack_position_m(raw).unwrap().to_num();
            assert!(
                (m - f64::from(raw) * 1e-7).abs() <= 0.5 / 16_777_216.0,
                "{raw}"
            );
            let d: f64 = rotation_angle_deg(raw).unwrap().to_num();
            assert!((d - f64::from(raw) * 1e-4).abs() <= 0.5 / 65_536.0, "{raw}");
        }
    }
}

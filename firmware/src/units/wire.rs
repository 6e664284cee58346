//! Every conversion between a quantity and a wire integer, in one place: nanometres and
//! micro-degrees (the protocol), ADC words (transducers, rotation encoder) and DAC words
//! (the drives' rate commands).
//!
//! None divides at run time (the Cortex-M4 has no 64-bit divide): a division by a constant
//! is a widening multiply by a Q-scaled reciprocal, checked exact below.
//!
//! # nm and µdeg
//! Into the fixed-point types: rounded to nearest (every `i32` fits: ±2.147 m, ±2147 deg);
//! back out: rounded half up, saturated at the `i32` range.
//!
//! # ADC words
//! A jack channel has an LSB of 0.1 µm: `Metres` bits = `raw · 2²⁴ / 10⁷`. The rotation channel
//! has an LSB of 0.0001 deg: `Degrees` bits = `raw · 2¹⁶ / 10⁴` ([`crate::image`]). Both are
//! evaluated on `|raw|` as one widening multiply by a Q-scaled reciprocal and a shift:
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
//!
//! # DAC words
//! A rate command in counts (±32767 = ±10 V): the jack drives' gain is an exact integer
//! ([`CountsPerMetrePerSecond`]), the rotation drives' an `I16F16` one
//! ([`CountsPerDegreePerSecond`]); both come from [`crate::settings::DacScaling`].

use fixed::types::{I16F16, I8F24};

use super::divide::div_rem_u64_u32;
use super::{saturate_i32, Degrees, DegreesPerSecond, Metres, MetresPerSecond};
use crate::image::ADC_FAULT_CODE;

/// The largest DAC word magnitude written (±10 V; −32768 is not used, so the range is
/// symmetric).
pub const DAC_WORD_MAX: i16 = 32_767;

// ---- nm and µdeg ------------------------------------------------------------------------

/// `round(n / d)` for `n < 2⁶⁴` and `d` odd ≥ 3 (so no exact halves), without a 64-bit division
/// (the Cortex-M4 has none): multiply by `m = ⌊2⁶⁴ / d⌋`, which gives the quotient or one less,
/// and correct once. Callers pass `m` as a constant.
const fn div_round_odd(n: u64, d: u64, m: u64) -> u64 {
    let n = n.wrapping_add(d / 2);
    // q ≤ n / d, and q > n / d − 1 because n < 2⁶⁴: one correction suffices. q · d ≤ n.
    let q = ((n as u128 * m as u128) >> 64) as u64;
    let r = n.wrapping_sub(q.wrapping_mul(d));
    if r >= d {
        q.wrapping_add(1)
    } else {
        q
    }
}

/// 5⁹: nm → 2⁻²⁴ m is × 2²⁴ / 10⁹ = × 2¹⁵ / 5⁹.
const FIVE_POW_9: u64 = 1_953_125;
const FIVE_POW_9_RECIPROCAL: u64 = u64::MAX / FIVE_POW_9;
/// 5⁶: µdeg → 2⁻¹⁶ deg is × 2¹⁶ / 10⁶ = × 2¹⁰ / 5⁶.
const FIVE_POW_6: u64 = 15_625;
const FIVE_POW_6_RECIPROCAL: u64 = u64::MAX / FIVE_POW_6;

/// `round(|v| · 2^shift / d)` with the sign of `v`, saturated to i32.
fn scale_signed(v: i32, shift: u32, d: u64, m: u64) -> i32 {
    let q = div_round_odd(u64::from(v.unsigned_abs()) << shift, d, m);
    let q = i64::try_from(q).unwrap_or(i64::MAX);
    let signed = if v < 0 { -q } else { q };
    saturate_i32(signed)
}

/// `⌊n / 10⁶⌋` without a 64-bit division (same method as [`div_round_odd`]): µs products to
/// seconds.
pub(crate) fn div_million_floor(n: u64) -> u64 {
    const D: u64 = 1_000_000;
    const M: u64 = u64::MAX / D;
    let q = ((n as u128 * M as u128) >> 64) as u64;
    if n.wrapping_sub(q.wrapping_mul(D)) >= D {
        q.wrapping_add(1)
    } else {
        q
    }
}

impl Metres {
    /// From nanometres, rounded to nearest (every `i32` fits: ±2.147 m). Division-free.
    pub fn from_nm(nm: i32) -> Self {
        Self::from_bits(scale_signed(nm, 15, FIVE_POW_9, FIVE_POW_9_RECIPROCAL))
    }

    /// In nanometres, rounded half up; saturates at the `i32` range (±2.147 m).
    pub fn to_nm(self) -> i32 {
        // nm = bits · 10⁹ / 2²⁴; |bits · 10⁹| < 2⁶¹ fits i64. Adding 2²³ then an arithmetic
        // shift rounds half up.
        let nm = (i64::from(self.to_bits()) * 1_000_000_000 + (1 << 23)) >> 24;
        saturate_i32(nm)
    }
}

impl Degrees {
    /// From micro-degrees, rounded to nearest (every `i32` fits). Division-free.
    pub fn from_udeg(udeg: i32) -> Self {
        Self::from_bits(scale_signed(udeg, 10, FIVE_POW_6, FIVE_POW_6_RECIPROCAL))
    }

    /// In micro-degrees, rounded half up; saturates at the `i32` range (±2147 deg).
    pub fn to_udeg(self) -> i32 {
        let udeg = (i64::from(self.to_bits()) * 1_000_000 + (1 << 15)) >> 16;
        saturate_i32(udeg)
    }
}

// ---- ADC words ----------------------------------------------------------------------------

/// Largest magnitude of a 24-bit two's-complement word other than the fault code.
const RAW_MAX: u32 = 0x7F_FFFF;
/// `round(2⁶⁴ / 10⁷)`: 2²⁴/10⁷ in Q40.
const JACK_Q40: u64 = 1_844_674_407_371;
/// `round(2⁵⁰ / 10⁴)`: 2¹⁶/10⁴ in Q34.
const ROTATION_Q34: u64 = 112_589_990_684;

/// `round(raw · factor / 2^shift)`, sign of `raw`; `None` for the fault code or a word beyond
/// 24 bits.
fn scale_adc(raw: i32, factor: u64, shift: u32) -> Option<i32> {
    if raw == ADC_FAULT_CODE || raw.unsigned_abs() > RAW_MAX {
        return None;
    }
    let magnitude = (u64::from(raw.unsigned_abs()) * factor + (1 << (shift - 1))) >> shift;
    let magnitude = i32::try_from(magnitude).ok()?;
    Some(if raw < 0 { -magnitude } else { magnitude })
}

impl Metres {
    /// A jack transducer word [0.1 µm] as a position; `None` for the fault code or a word
    /// beyond 24 bits.
    pub fn from_transducer_word(raw: i32) -> Option<Self> {
        scale_adc(raw, JACK_Q40, 40).map(Self::from_bits)
    }
}

impl Degrees {
    /// The rotation encoder word [0.0001 deg] as an angle; `None` for the fault code or a word
    /// beyond 24 bits.
    pub fn from_encoder_word(raw: i32) -> Option<Self> {
        scale_adc(raw, ROTATION_Q34, 34).map(Self::from_bits)
    }
}

// ---- DAC words ----------------------------------------------------------------------------

/// The DAC gain of a jack drive [counts per m/s]: an exact integer (18 643 681 by default, one
/// count = 0.0536 µm/s).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CountsPerMetrePerSecond(u32);

impl CountsPerMetrePerSecond {
    /// A gain of `counts` per m/s.
    pub const fn new(counts: u32) -> Self {
        Self(counts)
    }

    /// The gain [counts per m/s].
    pub const fn get(self) -> u32 {
        self.0
    }

    /// `round(v · gain)` in counts (half up), not clamped to the DAC range: `|v_bits| ≤ 2³¹`
    /// and the gain `< 2³²`, so the `i64` product cannot overflow.
    pub fn counts(self, v: MetresPerSecond) -> i64 {
        (i64::from(v.to_bits()) * i64::from(self.0) + (1 << (I8F24::FRAC_NBITS - 1)))
            >> I8F24::FRAC_NBITS
    }

    /// The DAC word for a speed demand: [`counts`](Self::counts) saturated to ±32767.
    pub fn dac_word(self, v: MetresPerSecond) -> i16 {
        saturate_dac(self.counts(v))
    }
}

/// The reading of a jack motor's resolver speed channel ([`crate::image::ADC_RESOLVER`]):
/// `v = raw / (256·G)` m/s for the DAC gain `G` ([`CountsPerMetrePerSecond`]), since 256 ADC LSB
/// are one DAC count, the voltage the rate command of that speed would be. As `I8F24` bits
/// that is `raw·2¹⁶ / G`, evaluated as `(raw·q + 2³¹) >> 32` with `q = round(2⁴⁸ / G)`: one
/// `i32 × i32 → i64` multiply a scan, the only division at settings commit. `G ≥ 2¹⁸` (the
/// settings refuse a coarser chain), so `q ≤ 2³⁰` and a reading is at most 2²¹ bits (the
/// ±10 V of the channel, 0.125 m/s). Error: below 1 LSB (0.06 µm/s) against the exact quotient
/// (tested against f64 over the 24-bit words).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ResolverScale {
    q: i32,
}

impl ResolverScale {
    /// The least DAC gain the fixed-point form allows \[counts per m/s].
    pub const GAIN_MIN: u32 = 1 << 18;

    /// The scale of a jack drive with DAC gain `gain`; `None` below [`Self::GAIN_MIN`].
    pub fn new(gain: CountsPerMetrePerSecond) -> Option<Self> {
        let g = gain.get();
        if g < Self::GAIN_MIN {
            return None;
        }
        let (q, _) = div_rem_u64_u32((1_u64 << 48) + u64::from(g / 2), g)?;
        i32::try_from(q).ok().map(|q| Self { q })
    }

    /// The speed a resolver word reads (rounded half up); `None` for the fault code or a word
    /// beyond 24 bits.
    pub fn speed(self, raw: i32) -> Option<MetresPerSecond> {
        if raw == ADC_FAULT_CODE || raw.unsigned_abs() > RAW_MAX {
            return None;
        }
        // |raw·q| < 2⁵³: the shifted value is below 2²¹, so it fits.
        let bits = (i64::from(raw) * i64::from(self.q) + (1 << 31)) >> 32;
        i32::try_from(bits).ok().map(MetresPerSecond::from_bits)
    }
}

/// The DAC gain of a rotation drive [counts per deg/s] (`I16F16`; 4854.5 by default).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CountsPerDegreePerSecond(I16F16);

impl CountsPerDegreePerSecond {
    /// From the raw `I16F16` bits (2⁻¹⁶ count per deg/s).
    pub const fn from_bits(bits: i32) -> Self {
        Self(I16F16::from_bits(bits))
    }

    /// The gain as a float (exact; host-side checks).
    pub fn to_f64(self) -> f64 {
        self.0.to_num()
    }

    /// `v · gain` in counts: the `I16F16` product (truncated, saturating), rounded to the
    /// nearest count (ties away from zero), not clamped to the DAC range.
    pub fn counts(self, v: DegreesPerSecond) -> i32 {
        I16F16::from_bits(v.to_bits())
            .saturating_mul(self.0)
            .saturating_round()
            .saturating_to_num::<i32>()
    }

    /// `v · gain` in whole counts, rounded down; `None` if the `I16F16` product does not fit
    /// (the settings' check that full speed fits the DAC).
    pub fn checked_counts_floor(self, v: DegreesPerSecond) -> Option<i32> {
        I16F16::from_bits(v.to_bits())
            .checked_mul(self.0)
            .map(|c| c.to_num::<i32>())
    }
}

/// A count saturated to a DAC word (±[`DAC_WORD_MAX`]).
pub fn saturate_dac(counts: i64) -> i16 {
    // Lossless after the clamp.
    counts.clamp(-i64::from(DAC_WORD_MAX), i64::from(DAC_WORD_MAX)) as i16
}

#[cfg(test)]
mod tests {
    extern crate std;

    use super::*;
    use proptest::prelude::*;

    /// The exact conversion the division-free ones must match: round half away from zero.
    fn reference_scale(v: i32, num: i128, den: i128) -> i32 {
        let x = i128::from(v) * num;
        let q = (x.abs() * 2 + den) / (2 * den);
        let q = if x < 0 { -q } else { q };
        i32::try_from(q).unwrap()
    }

    #[test]
    fn test_nm_and_udeg_conversions() {
        assert_eq!(Metres::from_nm(1_000_000_000), Metres::lit("1"));
        assert_eq!(Metres::lit("-1").to_nm(), -1_000_000_000);
        assert_eq!(Degrees::from_udeg(90_000_000), Degrees::lit("90"));
        assert_eq!(Degrees::lit("-45").to_udeg(), -45_000_000);
        assert_eq!(Metres::MAX.to_nm(), i32::MAX);
        assert_eq!(Degrees::MIN.to_udeg(), i32::MIN);
        // Round trips through the fixed-point types lose at most half a step.
        for nm in [-177_800_000, -1, 0, 1, 29, 30, 31, 12_345_678, 127_000_000] {
            let back = Metres::from_nm(nm).to_nm();
            assert!((back - nm).abs() <= 30, "{nm} -> {back}");
        }
        for udeg in [-1, 0, 7, 8, 1_234_567, 89_999_999, 90_000_000] {
            let back = Degrees::from_udeg(udeg).to_udeg();
            assert!((back - udeg).abs() <= 8, "{udeg} -> {back}");
        }
    }

    #[test]
    fn test_division_free_conversions_are_exact_at_the_edges() {
        for v in [
            i32::MIN,
            i32::MIN + 1,
            -1_000_000_001,
            -29,
            -1,
            0,
            1,
            29,
            30,
            31,
            89,
            90,
            1_000_000_000,
            i32::MAX,
        ] {
            assert_eq!(
                Metres::from_nm(v).to_bits(),
                reference_scale(v, 1 << 24, 1_000_000_000),
                "nm {v}"
            );
            assert_eq!(
                Degrees::from_udeg(v).to_bits(),
                reference_scale(v, 1 << 16, 1_000_000),
                "udeg {v}"
            );
        }
        for n in [
            0u64,
            1,
            999_999,
            1_000_000,
            1_000_001,
            u64::MAX / 2,
            u64::MAX,
        ] {
            assert_eq!(div_million_floor(n), n / 1_000_000, "{n}");
        }
    }

    proptest! {
        #[test]
        fn division_free_conversions_are_exact(v in any::<i32>(), n in any::<u64>()) {
            let nm = reference_scale(v, 1 << 24, 1_000_000_000);
            prop_assert_eq!(Metres::from_nm(v).to_bits(), nm);
            let udeg = reference_scale(v, 1 << 16, 1_000_000);
            prop_assert_eq!(Degrees::from_udeg(v).to_bits(), udeg);
            prop_assert_eq!(div_million_floor(n), n / 1_000_000);
        }
    }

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
                Metres::from_transducer_word(raw).map(Metres::to_bits),
                Some(exact(raw, 1 << 17, 78_125)),
                "jack word {raw}"
            );
            assert_eq!(
                Degrees::from_encoder_word(raw).map(Degrees::to_bits),
                Some(exact(raw, 1 << 12, 625)),
                "rotation word {raw}"
            );
        }
        // The words the truncated factors of an earlier version got 1 LSB wrong.
        assert_eq!(
            Degrees::from_encoder_word(-491_903).map(Degrees::to_bits),
            Some(-3_223_736)
        );
    }

    #[test]
    fn test_fault_code_and_out_of_range_words_are_no_reading() {
        for raw in [ADC_FAULT_CODE, 0x80_0000, -0x80_0001, i32::MAX, i32::MIN] {
            assert_eq!(Metres::from_transducer_word(raw), None, "{raw}");
            assert_eq!(Degrees::from_encoder_word(raw), None, "{raw}");
        }
    }

    #[test]
    fn test_adc_scaling_matches_documented_lsb() {
        for raw in [-8_388_607, -1_143_000, -1, 0, 1, 254, 1_066_800, 8_388_607] {
            let m = Metres::from_transducer_word(raw).unwrap().to_f64();
            assert!(
                (m - f64::from(raw) * 1e-7).abs() <= 0.5 / 16_777_216.0,
                "{raw}"
            );
            let d = Degrees::from_encoder_word(raw).unwrap().to_f64();
            assert!((d - f64::from(raw) * 1e-4).abs() <= 0.5 / 65_536.0, "{raw}");
        }
    }

    #[test]
    fn test_dac_words_saturate_and_round() {
        let g = CountsPerMetrePerSecond::new(18_643_681);
        assert_eq!(g.dac_word(MetresPerSecond::MAX), DAC_WORD_MAX);
        assert_eq!(g.dac_word(MetresPerSecond::MIN), -DAC_WORD_MAX);
        assert_eq!(g.dac_word(MetresPerSecond::ZERO), 0);
        // 1 LSB (2⁻²⁴ m/s) is 1.11 counts: rounds to 1; −1 LSB is −1.11: rounds to −1.
        assert_eq!(g.dac_word(MetresPerSecond::DELTA), 1);
        assert_eq!(g.dac_word(-MetresPerSecond::DELTA), -1);
        let r = CountsPerDegreePerSecond::from_bits(4854 << 16 | 1 << 15);
        assert_eq!(
            r.counts(DegreesPerSecond::lit("1")),
            4855,
            "4854.5: ties away"
        );
        assert_eq!(r.counts(DegreesPerSecond::lit("-1")), -4855);
        assert_eq!(
            r.checked_counts_floor(DegreesPerSecond::lit("1")),
            Some(4854)
        );
        assert_eq!(r.checked_counts_floor(DegreesPerSecond::MAX), None);
    }

    #[test]
    fn resolver_speed_matches_the_exact_quotient_within_one_lsb() {
        // raw·2¹⁶ / G against f64 over a sweep of 24-bit words, for the default gain and gains
        // across the allowed range.
        for g in [18_643_681_u32, 1 << 18, (1 << 18) + 1, 4_000_000, u32::MAX] {
            let scale = ResolverScale::new(CountsPerMetrePerSecond::new(g)).unwrap();
            for raw in (-0x7F_FFFF..=0x7F_FFFF)
                .step_by(4099)
                .chain([0x7F_FFFF, -0x7F_FFFF, 256])
            {
                let exact = f64::from(raw) * 65_536.0 / f64::from(g);
                let got = f64::from(scale.speed(raw).unwrap().to_bits());
                assert!(
                    (got - exact).abs() <= 1.0,
                    "G {g}, raw {raw}: {got} vs {exact}"
                );
            }
            assert_eq!(scale.speed(ADC_FAULT_CODE), None);
            assert_eq!(scale.speed(0x80_0000), None);
        }
        assert_eq!(
            ResolverScale::new(CountsPerMetrePerSecond::new((1 << 18) - 1)),
            None
        );
        // 256 LSB are one DAC count: the word of a count reads back the count's speed.
        let g = CountsPerMetrePerSecond::new(18_643_681);
        let v = ResolverScale::new(g).unwrap().speed(23_677 * 256).unwrap();
        assert_eq!(g.dac_word(v), 23_677);
    }
}

//! The products and quotients of different units that the controller uses, each with the unit
//! it yields (the rule: [`crate::units`]).

use core::ops::Mul;

use fixed::types::extra::LeEqU32;
use fixed::types::{I16F16, I8F24};
use fixed::FixedI32;

use super::{
    saturate_i32, Degrees, DegreesPerSecond, DegreesPerSecondSquared,
    DegreesSquaredPerSecondSquared, Metres, MetresPerSecond, MetresPerSecondSquared, PerMetre,
    PerSecond, Radians, Ratio, SecondsPerDegree,
};

/// `lhs · rhs` for operands of one format: the `fixed` product, saturating
/// ([`saturating_mul`]).
macro_rules! product {
    ($lhs:ident * $rhs:ident = $out:ident, $doc:literal) => {
        impl Mul<$rhs> for $lhs {
            type Output = $out;
            #[doc = $doc]
            fn mul(self, rhs: $rhs) -> $out {
                $out(saturating_mul(self.0, rhs.0))
            }
        }
    };
}

/// `FixedI32::saturating_mul` bit for bit (the exact 64-bit product shifted down, i.e. rounded
/// toward −∞, then saturated; the tests compare the two), in one 32 × 32 → 64 multiply: the
/// crate's generic form costs about four times as many target instructions, and the scan
/// makes a few dozen of these products.
#[inline(always)]
fn saturating_mul<Frac: LeEqU32>(a: FixedI32<Frac>, b: FixedI32<Frac>) -> FixedI32<Frac> {
    let p = (i64::from(a.to_bits()) * i64::from(b.to_bits())) >> FixedI32::<Frac>::FRAC_NBITS;
    FixedI32::from_bits(saturate_i32(p))
}

product!(Metres * Ratio = Metres, "A length scaled by a pure number.");
product!(
    Metres * PerSecond = MetresPerSecond,
    "A position error times a loop gain: a speed."
);
product!(
    Metres * PerMetre = Radians,
    "A lever length over a lever arm: a small angle."
);
product!(
    Radians * Metres = Metres,
    "A small angle times its lever arm: the arc length."
);
/// A speed scaled by a pure number (a feed-forward gain): the saturating product, except that
/// the unit gain (the feed-forward's default) returns the speed itself, which is that product
/// bit for bit (`v · 2²⁴ >> 24 = v`), without the multiply: ~8 instructions a jack a scan.
impl Mul<Ratio> for MetresPerSecond {
    type Output = MetresPerSecond;
    fn mul(self, rhs: Ratio) -> MetresPerSecond {
        if rhs == Ratio::ONE {
            self
        } else {
            MetresPerSecond(saturating_mul(self.0, rhs.0))
        }
    }
}
product!(
    Degrees * DegreesPerSecondSquared = DegreesSquaredPerSecondSquared,
    "A distance times an acceleration: the speed² of the braking curve `v² = 2·a·d`."
);

impl Mul<PerSecond> for Degrees {
    type Output = DegreesPerSecond;
    /// An angle error times a loop gain: an angular rate. Mixed formats (`I16F16` × `I8F24`):
    /// the exact 64-bit product, truncated toward −∞ to 2⁻¹⁶ deg/s and saturated. For a gain
    /// that is a multiple of 2⁻¹⁶ 1/s (the default 5 1/s) this is bit for bit the `I16F16`
    /// product.
    fn mul(self, k: PerSecond) -> DegreesPerSecond {
        let p = (i64::from(self.to_bits()) * i64::from(k.to_bits())) >> I8F24::FRAC_NBITS;
        DegreesPerSecond::from_bits(saturate_i32(p))
    }
}

impl Mul<SecondsPerDegree> for DegreesPerSecond {
    type Output = Ratio;
    /// A rate times a reciprocal rate: a pure number. Computed as the `I16F16` product
    /// (truncated toward −∞ to 2⁻¹⁶, saturating at ±32768) and widened exactly, so the result
    /// has the 2⁻¹⁶ resolution of its operands; beyond ±128 it saturates.
    fn mul(self, rhs: SecondsPerDegree) -> Ratio {
        let q16 = self.0.saturating_mul(rhs.0).to_bits();
        let shift = I8F24::FRAC_NBITS - I16F16::FRAC_NBITS;
        Ratio::from_bits(saturate_i32(i64::from(q16) << shift))
    }
}

impl Metres {
    /// `1 / self` [1/m], or `None` for zero or a length too short for the format.
    pub fn checked_recip(self) -> Option<PerMetre> {
        checked_quotient::<{ I8F24::FRAC_NBITS }>(I8F24::ONE.to_bits(), self.to_bits())
            .map(PerMetre::from_bits)
    }
}

impl Metres {
    /// `self / whole`, a pure number (`I8F24` quotient, truncated toward zero); `None` for a
    /// zero `whole` or a quotient beyond ±128. A share `|self| ≤ |whole|` always fits. Out of
    /// line: a profiled move takes it only for a jack that does not go its axis's whole way,
    /// and inlined into the move's unrolled jack loop it cost ~1 KB there (`advance` 2,290 →
    /// 1,272 B out of line; the image −212 B).
    #[inline(never)]
    pub fn ratio_to(self, whole: Metres) -> Option<Ratio> {
        checked_quotient::<{ I8F24::FRAC_NBITS }>(self.to_bits(), whole.to_bits())
            .map(Ratio::from_bits)
    }

    /// The speed of a change by `self` over one second [m/s].
    pub fn per_second(self) -> MetresPerSecond {
        MetresPerSecond(self.0)
    }
}

impl MetresPerSecond {
    /// `self² ≤ 2·a·d`: a motion at this speed can stop within `d` decelerating at `a` (the
    /// braking curve), as `⌊self²/2⌋ ≤ a·d` on the raw bits: two `i32 × i32` products, exact
    /// in 64 bits for every operand (each at most 2⁶² in magnitude), no square root, no
    /// division; false for a negative `d` or `a`.
    pub fn stops_within(self, a: MetresPerSecondSquared, d: Metres) -> bool {
        let v = i64::from(self.to_bits());
        (v * v) >> 1 <= i64::from(a.to_bits()) * i64::from(d.to_bits())
    }
}

impl DegreesPerSecond {
    /// `1 / self` [s/deg], or `None` for zero or a rate too slow for the format.
    pub fn checked_recip(self) -> Option<SecondsPerDegree> {
        checked_quotient::<{ I16F16::FRAC_NBITS }>(I16F16::ONE.to_bits(), self.to_bits())
            .map(SecondsPerDegree::from_bits)
    }

    /// `self²` [deg²/s²], or `None` if it does not fit.
    pub fn checked_squared(self) -> Option<DegreesSquaredPerSecondSquared> {
        self.0
            .checked_mul(self.0)
            .map(DegreesSquaredPerSecondSquared)
    }
}

impl DegreesSquaredPerSecondSquared {
    /// `√self` [deg/s] (`fixed`'s exact integer square root, truncated); `None` if negative.
    pub fn checked_sqrt(self) -> Option<DegreesPerSecond> {
        self.0.checked_sqrt().map(DegreesPerSecond)
    }
}

impl Ratio {
    /// `counts · self`, rounded to the nearest count (ties away from zero) and saturated to
    /// `i16`: a DAC bias scaled by a fraction.
    pub fn of_counts(self, counts: i16) -> i16 {
        let p = i64::from(counts) * i64::from(self.to_bits());
        let half = 1i64 << (I8F24::FRAC_NBITS - 1);
        let rounded = if p < 0 {
            -((-p + half) >> I8F24::FRAC_NBITS)
        } else {
            (p + half) >> I8F24::FRAC_NBITS
        };
        i16::try_from(rounded).unwrap_or(if rounded < 0 { i16::MIN } else { i16::MAX })
    }
}

/// The `fixed` crate's `checked_div` of two formats with `F` fraction bits, bit for bit
/// (`a·2^F / b` truncated toward zero; `None` for `b = 0` or a quotient beyond the format), on
/// the 32-bit hardware divider ([`super::divide`]) instead of a 64-bit software division.
fn checked_quotient<const F: u32>(a: i32, b: i32) -> Option<i32> {
    let q = super::divide::div_i64_i32(i64::from(a) << F, b)?;
    i32::try_from(q).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The feed-forward gain's product is `fixed`'s saturating product for every gain, the
    /// unit gain's shortcut included.
    #[test]
    fn test_speed_times_gain_is_the_fixed_product() {
        let vals = [
            i32::MIN,
            i32::MIN + 1,
            -(1 << 24),
            -3,
            -1,
            0,
            1,
            3,
            1 << 24,
            i32::MAX,
        ];
        for v in vals {
            for g in vals.iter().copied().chain([Ratio::ONE.to_bits()]) {
                let want = I8F24::from_bits(v).saturating_mul(I8F24::from_bits(g));
                let got = MetresPerSecond::from_bits(v) * Ratio::from_bits(g);
                assert_eq!(got.to_bits(), want.to_bits(), "{v} × {g}");
            }
        }
    }

    /// The one-multiply product and the quotient on the 32-bit divider are the `fixed`
    /// crate's, for both formats, at the edges and over a spread of values (signs, saturation
    /// and overflow both ways, products and quotients that round).
    #[test]
    fn test_saturating_mul_and_checked_quotient_are_the_fixed_crates() {
        let edges = [
            i32::MIN,
            i32::MIN + 1,
            -(1 << 24) - 1,
            -(1 << 24),
            -(1 << 16),
            -3,
            -1,
            0,
            1,
            3,
            1 << 16,
            1 << 24,
            (1 << 24) + 1,
            i32::MAX - 1,
            i32::MAX,
        ];
        let mut x: u32 = 0x1234_5678;
        let mut values = edges.to_vec();
        for _ in 0..2000 {
            // xorshift32
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            let v = x as i32;
            values.push(v);
            values.push(v >> 12);
            values.push(v >> 20);
        }
        for (k, &a) in values.iter().enumerate() {
            for &b in values.iter().skip(k % 7).step_by(97).chain(edges.iter()) {
                let (fa, fb) = (I8F24::from_bits(a), I8F24::from_bits(b));
                assert_eq!(
                    saturating_mul(fa, fb),
                    fa.saturating_mul(fb),
                    "{a} * {b} Q24"
                );
                let (ga, gb) = (I16F16::from_bits(a), I16F16::from_bits(b));
                assert_eq!(
                    saturating_mul(ga, gb),
                    ga.saturating_mul(gb),
                    "{a} * {b} Q16"
                );
                assert_eq!(
                    checked_quotient::<24>(a, b),
                    fa.checked_div(fb).map(I8F24::to_bits),
                    "{a} / {b} Q24"
                );
                assert_eq!(
                    checked_quotient::<16>(a, b),
                    ga.checked_div(gb).map(I16F16::to_bits),
                    "{a} / {b} Q16"
                );
            }
        }
    }

    #[test]
    fn test_rotation_gain_product_is_the_i16f16_product_for_a_q16_gain() {
        let kp = PerSecond::lit("5");
        let kp16 = I16F16::lit("5");
        for bits in [-(1 << 30), -123_457, -1, 0, 1, 7, 65_536, 1 << 27, i32::MAX] {
            let d = Degrees::from_bits(bits);
            assert_eq!(
                (d * kp).to_bits(),
                I16F16::from_bits(bits).saturating_mul(kp16).to_bits(),
                "{bits}"
            );
        }
    }

    #[test]
    fn test_fade_fraction_has_the_q16_product_bits() {
        let span = DegreesPerSecond::lit("0.5").checked_recip().unwrap();
        for bits in [-70_000, -1, 0, 1, 16_384, 32_767, 32_768, 40_000, 1 << 24] {
            let v = DegreesPerSecond::from_bits(bits);
            let q16 = I16F16::from_bits(bits).saturating_mul(I16F16::from_bits(span.to_bits()));
            let want = (i64::from(q16.to_bits()) << 8).clamp(i32::MIN.into(), i32::MAX.into());
            assert_eq!(i64::from((v * span).to_bits()), want, "{bits}");
        }
    }

    #[test]
    fn test_counts_of_a_fraction_round_half_away_from_zero() {
        let half = Ratio::lit("0.5");
        assert_eq!(half.of_counts(3), 2);
        assert_eq!(half.of_counts(-3), -2);
        assert_eq!(Ratio::ONE.of_counts(1638), 1638);
        assert_eq!(Ratio::ZERO.of_counts(1638), 0);
        assert_eq!(Ratio::MAX.of_counts(i16::MAX), i16::MAX);
        assert_eq!(Ratio::MAX.of_counts(i16::MIN), i16::MIN);
    }

    #[test]
    fn test_lever_products() {
        let r = Metres::lit("1.02");
        let inv = r.checked_recip().unwrap();
        let tilt = Metres::lit("0.00204") * inv;
        assert!((tilt.to_f64() - 0.002).abs() < 1e-7);
        assert!(((tilt * r).to_f64() - 0.00204).abs() < 1e-7);
        assert_eq!(Metres::ZERO.checked_recip(), None);
        assert_eq!(DegreesPerSecond::ZERO.checked_recip(), None);
        let v2 = DegreesPerSecond::lit("3").checked_squared().unwrap();
        assert_eq!(v2.checked_sqrt(), Some(DegreesPerSecond::lit("3")));
        assert_eq!((-v2).checked_sqrt(), None);
    }
}

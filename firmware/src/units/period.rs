//! The scan period, and the products of a quantity with it.

use super::divide::div_rem_u64_u32;
use super::wire::div_million_floor;
use super::{
    Degrees, DegreesPerSecond, DegreesPerSecondSquared, Metres, MetresPerSecond,
    MetresPerSecondSquared, PerSecond,
};

/// Microseconds per second.
const US_PER_S: u64 = 1_000_000;

/// The scan period `T`: the µs count and `T·2³²` (rounded) for division-free products.
///
/// `T` is below one second by construction ([`ScanPeriod::from_us`]), so `T·2³²` fits a `u32`
/// and every per-scan product `x·T` is smaller in magnitude than `x`: it always fits `x`'s
/// format, without saturation.
///
/// Two roundings, both named and both needed for the recorded vectors to replay bit for bit:
/// - **Q32, truncated** ([`travel`](Self::travel), [`turn`](Self::turn),
///   [`speed_step`](Self::speed_step)): `⌊x·(T·2³²) / 2³²⌋`, one 32 × 64-bit multiply and a
///   shift, for the products the scan makes every cycle (and the rotation's acceleration step,
///   derived once the same way);
/// - **exact, rounded** ([`speed_step_exact`](Self::speed_step_exact)): `round(x·T_µs / 10⁶)`
///   with a 64-bit quotient, for the jack's acceleration step, derived once from the settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScanPeriod {
    us: u32,
    q32: u32,
    /// `⌊2²⁴·10⁶ / us⌋`: the rate `1/T` in `I8F24` bits, unsaturated ([`Self::rate`]; its
    /// `I16F16` form for [`Self::rate_of`] is this shifted down by 8, `⌊⌊x⌋/2⁸⌋ = ⌊x/2⁸⌋`).
    rate_q24: u64,
}

impl ScanPeriod {
    /// A period of `us` µs; `None` unless `0 < us < 10⁶` (the settings allow 1-100 ms). The
    /// quotients by `us` are taken here, once: a settings download keeps the board's period
    /// and derives its gains without a division by it.
    pub const fn from_us(us: u32) -> Option<Self> {
        if us == 0 || us as u64 >= US_PER_S {
            return None;
        }
        // < 2³² because us < 10⁶: (us·2³² + 10⁶/2) / 10⁶ ≤ (999 999·2³² + 500 000) / 10⁶.
        let Some((q32, _)) = div_rem_u64_u32(((us as u64) << 32) + US_PER_S / 2, 1_000_000) else {
            return None;
        };
        let Some((rate_q24, _)) = div_rem_u64_u32(US_PER_S << 24, us) else {
            return None;
        };
        Some(Self {
            us,
            q32: q32 as u32,
            rate_q24,
        })
    }

    /// The period \[µs].
    pub const fn us(self) -> u32 {
        self.us
    }

    /// `bits · T`, Q32, truncated toward −∞: `|result| < |bits|`, so the `i32` always holds it.
    const fn times_q32(self, bits: i32) -> i32 {
        // |bits| ≤ 2³¹ and q32 < 2³²: the product fits an i64 exactly; shifted right by 32 it
        // is within ±2³¹, the range of an i32.
        ((bits as i64 * self.q32 as i64) >> 32) as i32
    }

    /// The scan rate `1/T` \[1/s] (`I8F24`, truncated: 50 exactly at 20 ms; at least 1 since
    /// `T < 1 s`, at most 128 as the format saturates, i.e. periods from 7.8 ms up are exact to
    /// the format's resolution).
    pub const fn rate(self) -> PerSecond {
        let bits = self.rate_q24;
        PerSecond::from_bits(if bits > i32::MAX as u64 {
            i32::MAX
        } else {
            bits as i32
        })
    }

    /// The travel of a speed over one scan, `v·T` (Q32, truncated).
    pub const fn travel(self, v: MetresPerSecond) -> Metres {
        Metres::from_bits(self.times_q32(v.to_bits()))
    }

    /// The turn of an angular rate over one scan, `ω·T` (Q32, truncated).
    pub const fn turn(self, w: DegreesPerSecond) -> Degrees {
        Degrees::from_bits(self.times_q32(w.to_bits()))
    }

    /// The turn of a sum of per-scan angular rates `Σω` (raw `DegreesPerSecond` bits, which
    /// may exceed one rate's range), `Σω·T` (Q32, truncated), saturated to the angle range.
    pub fn turn_of_sum(self, rate_bits: i64) -> Degrees {
        let t = (i128::from(rate_bits) * i128::from(self.q32)) >> 32;
        Degrees::from_bits(i32::try_from(t).unwrap_or(if t < 0 { i32::MIN } else { i32::MAX }))
    }

    /// The change of an angular rate over one scan at acceleration `a`, `a·T` (Q32,
    /// truncated).
    pub const fn speed_step(self, a: DegreesPerSecondSquared) -> DegreesPerSecond {
        DegreesPerSecond::from_bits(self.times_q32(a.to_bits()))
    }

    /// The change of a linear speed over one scan at acceleration `a`, `a·T`, exact from the µs
    /// count and rounded to nearest (ties up); `None` if it does not fit.
    pub fn speed_step_exact(self, a: MetresPerSecondSquared) -> Option<MetresPerSecond> {
        let n = i64::from(a.to_bits())
            .checked_mul(i64::from(self.us))?
            .checked_add(500_000)?;
        // Truncated toward zero, as `/`: the floor of the magnitude, with the sign.
        let q = i64::try_from(div_million_floor(n.unsigned_abs())).ok()?;
        let bits = if n < 0 { -q } else { q };
        Some(MetresPerSecond::from_bits(i32::try_from(bits).ok()?))
    }

    /// An angular rate change per scan as an acceleration, `step / T`: `step` times the scan
    /// rate `⌊2¹⁶·10⁶ / T_µs⌋·2⁻¹⁶` 1/s, truncated toward −∞ (`I16F16`); `None` if it does not
    /// fit.
    pub fn rate_of(self, step: DegreesPerSecond) -> Option<DegreesPerSecondSquared> {
        let per_s_bits = i32::try_from(self.rate_q24 >> 8).ok()?;
        let p = (i64::from(step.to_bits()) * i64::from(per_s_bits)) >> 16;
        i32::try_from(p)
            .ok()
            .map(DegreesPerSecondSquared::from_bits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_period_must_be_below_a_second() {
        assert_eq!(ScanPeriod::from_us(0), None);
        assert_eq!(ScanPeriod::from_us(1_000_000), None);
        let longest = ScanPeriod::from_us(999_999).unwrap();
        // The largest speed over the longest scan still fits, and is just below itself.
        let v = MetresPerSecond::MAX;
        assert!(longest.travel(v).to_bits() < v.to_bits());
        assert!(longest.travel(MetresPerSecond::MIN).to_bits() > MetresPerSecond::MIN.to_bits());
        assert_eq!(longest.travel(MetresPerSecond::ZERO), Metres::ZERO);
    }

    #[test]
    fn test_q32_products_truncate_and_exact_step_rounds() {
        let t = ScanPeriod::from_us(20_000).unwrap();
        assert_eq!(t.us(), 20_000);
        // Table 1 speed over 20 ms: 25.4 µm within one LSB (truncated).
        let step = t.travel(MetresPerSecond::lit("0.00127"));
        assert!((step.to_f64() - 0.0000254).abs() < 6e-8);
        // 1 deg/s² × 0.02 s = 1310.72 LSB: truncated to 1310.
        let rot = t.speed_step(DegreesPerSecondSquared::lit("1"));
        assert_eq!(rot.to_bits(), 1310);
        assert_eq!(
            t.turn(DegreesPerSecond::from_bits(-1)).to_bits(),
            -1,
            "toward −∞"
        );
        // 0.025 m/s² × 0.02 s = 8388.608 LSB: rounded to 8389.
        let jack = t.speed_step_exact(MetresPerSecondSquared::lit("0.025"));
        assert_eq!(jack.map(MetresPerSecond::to_bits), Some(8389));
        // 1310 LSB per scan at 50 scans/s: 65 500 LSB/s².
        assert_eq!(
            t.rate_of(rot).map(DegreesPerSecondSquared::to_bits),
            Some(65_500)
        );
    }
}

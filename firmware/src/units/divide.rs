//! Quotients of 64-bit numerators on the Cortex-M4's 32-bit hardware divider.
//!
//! The M4 divides 32 by 32 bits in one instruction (`udiv`) but has no 64-bit divide, so a
//! plain `u64 / u64` calls compiler-builtins' software routine. Turning a settings download
//! into gains takes about a dozen such quotients, and a profiled move one per jack that does
//! not go the axis's whole way. Here a 64-by-32 quotient is two 16-bit digits of long
//! division (Knuth's algorithm D, two `udiv`s and at most two corrections per digit) after one
//! 32-bit division of the high word; a divisor below 2²⁴ takes four 8-bit digits instead,
//! one `udiv` each and no correction (a profiled move's share of a jack, 2026-12-17: the
//! worst scan −155 instructions). Measured with `scripts/scan-profile.py` on the settings
//! apply scan of `worst_case`: its quotients took 1,570 instructions in compiler-builtins and
//! 1,350 here (60-115 a quotient), a modest gain; most of what the change saved came from
//! taking fewer quotients ([`super::ScanPeriod`], [`crate::settings::DacGains`]). The results
//! are the exact quotients of Rust's integer division (the tests compare them over random and
//! edge operands).

/// `(⌊n / d⌋, n mod d)`; `None` for `d = 0`.
pub const fn div_rem_u64_u32(n: u64, d: u32) -> Option<(u64, u32)> {
    if d == 0 {
        return None;
    }
    let hi = (n >> 32) as u32;
    let (q_hi, r_hi) = (udiv(hi, d), urem(hi, d));
    let (q_lo, r) = div_two_words(r_hi, n as u32, d);
    Some((((q_hi as u64) << 32) | q_lo as u64, r))
}

/// `n / d` truncated toward zero (Rust's `/`); `None` for `d = 0`.
pub const fn div_i64_u32(n: i64, d: u32) -> Option<i64> {
    let Some((q, _)) = div_rem_u64_u32(n.unsigned_abs(), d) else {
        return None;
    };
    // q ≤ |n|: for a negative n its negation fits, for a positive one q itself.
    Some(if n < 0 {
        0i64.wrapping_sub(q as i64)
    } else {
        q as i64
    })
}

/// `n / d` truncated toward zero (Rust's `/`); `None` for `d = 0` or a quotient beyond
/// `i64` (`i64::MIN / −1`).
pub const fn div_i64_i32(n: i64, d: i32) -> Option<i64> {
    let Some(q) = div_i64_u32(n, d.unsigned_abs()) else {
        return None;
    };
    if d < 0 {
        q.checked_neg()
    } else {
        Some(q)
    }
}

/// `(u1·2³² + u0) / v` and its remainder for `u1 < v` (so the quotient fits 32 bits). Out of
/// line: inlined at each of its callers it cost ~9 KB of flash.
#[inline(never)]
const fn div_two_words(u1: u32, u0: u32, v: u32) -> (u32, u32) {
    if u1 == 0 {
        return (udiv(u0, v), urem(u0, v));
    }
    if v < 1 << 24 {
        return div_small(u1, u0, v);
    }
    // Normalise: the divisor's top bit set, so each digit's estimate from the divisor's top
    // half is at most two too large. s < 32 since v > u1 ≥ 1.
    let s = v.leading_zeros();
    let v = v << s;
    let (vn1, vn0) = (v >> 16, v & 0xFFFF);
    // u1 < v: the shifted-out bits of u1 are zero, so the shifted numerator fits 64 bits.
    let un32 = if s == 0 {
        u1
    } else {
        (u1 << s) | (u0 >> (32 - s))
    };
    let un10 = u0 << s;
    let (q1, un21) = digit(un32, un10 >> 16, v, vn1, vn0);
    let (q0, r) = digit(un21, un10 & 0xFFFF, v, vn1, vn0);
    ((q1 << 16) | q0, r >> s)
}

/// [`div_two_words`] for `u1 < v < 2²⁴` (a profiled move's distances, up to 0.5 m in
/// `I8F24` bits): school long division in four 8-bit digits, one `udiv` each, with no
/// correction (a partial remainder is below `v`, so shifted by 8 it fits 32 bits): ~30
/// instructions instead of ~100.
const fn div_small(u1: u32, u0: u32, v: u32) -> (u32, u32) {
    let (mut q, mut r) = (0u32, u1);
    let mut shift = 32;
    while shift > 0 {
        shift -= 8;
        let n = (r << 8) | ((u0 >> shift) & 0xFF);
        let d = udiv(n, v);
        r = n.wrapping_sub(d.wrapping_mul(v));
        q = (q << 8) | d;
    }
    (q, r)
}

/// `n / d` on the hardware divider, for a `d` the caller knows is not zero (0 otherwise: a
/// test where the compiler cannot prove it, instead of a panic path).
const fn udiv(n: u32, d: u32) -> u32 {
    match n.checked_div(d) {
        Some(q) => q,
        None => 0,
    }
}

/// `n mod d`, as [`udiv`].
const fn urem(n: u32, d: u32) -> u32 {
    match n.checked_rem(d) {
        Some(r) => r,
        None => 0,
    }
}

/// One 16-bit digit of `(u·2¹⁶ + un) / v` for `u < v` (`v` normalised, halves `vn1`, `vn0`;
/// `un < 2¹⁶`), and the remainder.
const fn digit(u: u32, un: u32, v: u32, vn1: u32, vn0: u32) -> (u32, u32) {
    let mut q = udiv(u, vn1);
    let mut rhat = u - q * vn1;
    // The estimate is at most two too large; rhat < 2¹⁶ wherever the products are formed
    // (q < 2¹⁶ is tested first), so nothing overflows.
    while q >= 1 << 16 || q * vn0 > (rhat << 16) + un {
        q -= 1;
        rhat += vn1;
        if rhat >= 1 << 16 {
            break;
        }
    }
    // The true remainder is below v < 2³²; the terms may wrap on the way.
    let r = (u << 16).wrapping_add(un).wrapping_sub(q.wrapping_mul(v));
    (q, r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const EDGES_U32: [u32; 9] = [
        1,
        2,
        3,
        0xFFFF,
        0x1_0000,
        0x8000_0000,
        0x8000_0001,
        0xFFFF_FFFE,
        u32::MAX,
    ];

    #[test]
    fn test_div_rem_u64_u32_is_rusts_at_the_edges() {
        let ns = [
            0,
            1,
            u64::from(u32::MAX),
            1 << 32,
            (1 << 48) + 12,
            0x7FFF_FFFF_FFFF_FFFF,
            0x8000_0000_0000_0000,
            u64::MAX - 1,
            u64::MAX,
        ];
        for n in ns {
            for d in EDGES_U32 {
                let want = (n / u64::from(d), (n % u64::from(d)) as u32);
                assert_eq!(div_rem_u64_u32(n, d), Some(want), "{n} / {d}");
            }
            assert_eq!(div_rem_u64_u32(n, 0), None);
        }
    }

    #[test]
    fn test_div_i64_i32_truncates_toward_zero() {
        assert_eq!(div_i64_i32(-7, 2), Some(-3));
        assert_eq!(div_i64_i32(7, -2), Some(-3));
        assert_eq!(div_i64_i32(-7, -2), Some(3));
        assert_eq!(div_i64_i32(i64::MIN, 1), Some(i64::MIN));
        assert_eq!(div_i64_i32(i64::MIN, -1), None);
        assert_eq!(div_i64_i32(i64::MAX, -1), Some(-i64::MAX));
        assert_eq!(div_i64_i32(5, 0), None);
    }

    proptest! {
        #[test]
        fn prop_div_rem_u64_u32_is_rusts(n in any::<u64>(), d in 1u32..) {
            let want = (n / u64::from(d), (n % u64::from(d)) as u32);
            prop_assert_eq!(div_rem_u64_u32(n, d), Some(want));
        }

        /// Divisors with long runs of ones and zeros (the corrections' worst cases).
        #[test]
        fn prop_div_rem_u64_u32_near_powers_of_two(n in any::<u64>(), k in 0u32..32, j in 0u32..4) {
            let d = (1u32 << k).wrapping_add(j).wrapping_sub(2).max(1);
            let want = (n / u64::from(d), (n % u64::from(d)) as u32);
            prop_assert_eq!(div_rem_u64_u32(n, d), Some(want));
        }

        /// Divisors below 2²⁴ (the 8-bit digits' path), down to 1.
        #[test]
        fn prop_div_rem_u64_u32_small_divisors(n in any::<u64>(), k in 0u32..24, d in any::<u32>()) {
            let d = (d >> (8 + k)).max(1);
            let want = (n / u64::from(d), (n % u64::from(d)) as u32);
            prop_assert_eq!(div_rem_u64_u32(n, d), Some(want));
        }

        #[test]
        fn prop_div_i64_u32_is_rusts(n in any::<i64>(), d in any::<u32>()) {
            prop_assert_eq!(div_i64_u32(n, d), n.checked_div(i64::from(d)));
        }

        #[test]
        fn prop_div_i64_i32_is_rusts(n in any::<i64>(), d in any::<i32>()) {
            prop_assert_eq!(div_i64_i32(n, d), n.checked_div(i64::from(d)));
        }
    }
}

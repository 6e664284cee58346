//! The settings as the SRC downloads them: [`SETTINGS_WORDS`] signed 32-bit words in a fixed
//! order (PROTOCOL.md §10 lists them with their formats).
//!
//! A quantity travels as its fixed-point bits (`Q8.24` for the `I8F24` types, `Q16.16` for
//! the `I16F16` ones, [`crate::units`]), a count or a time as the plain integer, so a download
//! reproduces the host's settings bit for bit and costs the target no conversion. A word that
//! does not fit its field (a negative period, a scan count above 65 535) is refused with that
//! field's [`SettingsError`], as [`Settings::validate`] refuses a value out of its range.

use super::{Settings, SettingsError};
use crate::units::{
    Degrees, DegreesPerSecond, DegreesPerSecondSquared, Metres, MetresPerSecond,
    MetresPerSecondSquared, PerSecond, Ratio,
};

/// Words in a settings download.
pub const SETTINGS_WORDS: usize = 65;
/// The layout of [`SETTINGS_WORDS`] this firmware reads (the settings begin message names the
/// layout it carries; any other is refused). Layout 2 appended the strut lengths and the
/// feed-forward (words 50-54) to layout 1's 50 words; layout 3 the deadband's filter,
/// persistence and noise, the tracking filter and the brakes (words 55-60); layout 4 the
/// absolute skew limit (word 61); layout 5 the resolver cross-check (words 62-64).
pub const SETTINGS_LAYOUT: u16 = 5;

/// The CRC of a download: the table's CRC-32/ISO-HDLC over the words' little-endian bytes in
/// index order.
pub fn settings_crc(words: &[i32; SETTINGS_WORDS]) -> u32 {
    let mut digest = crate::table::TABLE_CRC.digest();
    for w in words {
        digest.update(&w.to_le_bytes());
    }
    digest.finalize()
}

/// The words of `s`, in download order.
pub fn to_words(s: &Settings) -> [i32; SETTINGS_WORDS] {
    let (g, t, p, d, dac) = (
        &s.geometry,
        &s.travel,
        &s.position_loop,
        &s.deadband,
        &s.dac,
    );
    let (tol, o, r, e) = (&s.tolerances, &s.timeouts, &s.rotation, &s.elevation);
    let ([sx, sy, sz], ff, b) = (g.strut_lengths_m, &s.feed_forward, &s.brakes);
    let [f1, f2, f3] = r.feeds_deg;
    let u = |v: u32| i32::try_from(v).unwrap_or(i32::MAX);
    [
        g.torus_radius_m.to_bits(),
        g.y_jack_half_baseline_m.to_bits(),
        t.x.min_m.to_bits(),
        t.x.max_m.to_bits(),
        t.y.min_m.to_bits(),
        t.y.max_m.to_bits(),
        t.z.min_m.to_bits(),
        t.z.max_m.to_bits(),
        p.kp_per_s.to_bits(),
        p.speed_limit_m_per_s.to_bits(),
        p.accel_limit_m_per_s2.to_bits(),
        u(p.scan_period_us),
        d.start_m.to_bits(),
        d.stop_m.to_bits(),
        u(dac.gear_ratio),
        u(dac.jackscrew_rev_per_m),
        u(dac.resolver_rpm),
        u(dac.resolver_mv),
        u(dac.dac_full_scale_mv),
        tol.skew_m.to_bits(),
        tol.transducer_margin_m.to_bits(),
        tol.driven_speed_m_per_s.to_bits(),
        i32::from(tol.stuck_scans),
        i32::from(tol.following_window_scans),
        tol.following_min_progress.to_bits(),
        u(o.src_command_us),
        u(o.watchdog_us),
        i32::from(o.overrun_trip_scans),
        f1.to_bits(),
        f2.to_bits(),
        f3.to_bits(),
        r.min_deg.to_bits(),
        r.max_deg.to_bits(),
        r.speed_limit_deg_per_s.to_bits(),
        r.accel_deg_per_s2.to_bits(),
        r.in_position_deg.to_bits(),
        r.kp_per_s.to_bits(),
        u(r.gear_ratio),
        i32::from(r.preload_counts),
        r.preload_full_below_deg_per_s.to_bits(),
        r.preload_zero_above_deg_per_s.to_bits(),
        r.following_tolerance_deg.to_bits(),
        r.transducer_margin_deg.to_bits(),
        r.home_deg.to_bits(),
        r.home_window_deg.to_bits(),
        e.max_rate_udeg_per_s,
        u(e.horizon_us),
        u(e.stale_after_us),
        u(e.rate_baseline_min_us),
        u(e.rate_baseline_max_us),
        sx.to_bits(),
        sy.to_bits(),
        sz.to_bits(),
        ff.gain.to_bits(),
        ff.tracking_speed_m_per_s.to_bits(),
        i32::from(d.filter_shift),
        i32::from(d.start_scans),
        d.noise_sigma_m.to_bits(),
        i32::from(ff.tracking_filter_shift),
        u(b.release_delay_us),
        u(b.settle_us),
        tol.skew_abs_m.to_bits(),
        i32::from(tol.resolver_window_scans),
        tol.resolver_mismatch_m.to_bits(),
        tol.resolver_mismatch_ratio.to_bits(),
    ]
}

/// The settings the words describe, converted but not yet validated: a word that does not fit
/// its field is that field's error.
pub fn decode(w: &[i32; SETTINGS_WORDS]) -> Result<Settings, SettingsError> {
    use SettingsError as E;
    let u32_ = |v: i32, e: E| u32::try_from(v).map_err(|_| e);
    let u16_ = |v: i32, e: E| u16::try_from(v).map_err(|_| e);
    let m = Metres::from_bits;
    let deg = Degrees::from_bits;
    let dps = DegreesPerSecond::from_bits;
    let [g0, g1, tx0, tx1, ty0, ty1, tz0, tz1, kp, v, a, scan, db0, db1, ng, nj, rpm, mv, dmv, skew, margin, driven, stuck, window, progress, src_to, wd, overrun, f1, f2, f3, rmin, rmax, rv, ra, rin, rkp, rng, pre, pre_full, pre_zero, rfol, rmargin, home, home_w, el_rate, el_hor, el_stale, el_min, el_max, sx, sy, sz, ffg, ffv, db_k, db_n, db_sigma, ff_k, br_rel, br_set, skew_abs, res_window, res_m, res_ratio] =
        *w;
    let mut s = Settings::default();
    s.geometry.torus_radius_m = m(g0);
    s.geometry.y_jack_half_baseline_m = m(g1);
    s.travel.x.min_m = m(tx0);
    s.travel.x.max_m = m(tx1);
    s.travel.y.min_m = m(ty0);
    s.travel.y.max_m = m(ty1);
    s.travel.z.min_m = m(tz0);
    s.travel.z.max_m = m(tz1);
    let p = &mut s.position_loop;
    p.kp_per_s = PerSecond::from_bits(kp);
    p.speed_limit_m_per_s = MetresPerSecond::from_bits(v);
    p.accel_limit_m_per_s2 = MetresPerSecondSquared::from_bits(a);
    p.scan_period_us = u32_(scan, E::ScanPeriod)?;
    s.deadband.start_m = m(db0);
    s.deadband.stop_m = m(db1);
    let d = &mut s.dac;
    d.gear_ratio = u32_(ng, E::DacScaling)?;
    d.jackscrew_rev_per_m = u32_(nj, E::DacScaling)?;
    d.resolver_rpm = u32_(rpm, E::DacScaling)?;
    d.resolver_mv = u32_(mv, E::DacScaling)?;
    d.dac_full_scale_mv = u32_(dmv, E::DacScaling)?;
    let t = &mut s.tolerances;
    t.skew_m = m(skew);
    t.skew_abs_m = m(skew_abs);
    t.transducer_margin_m = m(margin);
    t.driven_speed_m_per_s = MetresPerSecond::from_bits(driven);
    t.stuck_scans = u16_(stuck, E::StuckScans)?;
    t.following_window_scans = u16_(window, E::Following)?;
    t.following_min_progress = Ratio::from_bits(progress);
    t.resolver_window_scans = u16_(res_window, E::ResolverCheck)?;
    t.resolver_mismatch_m = m(res_m);
    t.resolver_mismatch_ratio = Ratio::from_bits(res_ratio);
    let o = &mut s.timeouts;
    o.src_command_us = u32_(src_to, E::SrcTimeout)?;
    o.watchdog_us = u32_(wd, E::WatchdogTimeout)?;
    o.overrun_trip_scans = u8::try_from(overrun).map_err(|_| E::OverrunTrip)?;
    let r = &mut s.rotation;
    r.feeds_deg = [deg(f1), deg(f2), deg(f3)];
    r.min_deg = deg(rmin);
    r.max_deg = deg(rmax);
    r.speed_limit_deg_per_s = dps(rv);
    r.accel_deg_per_s2 = DegreesPerSecondSquared::from_bits(ra);
    r.in_position_deg = deg(rin);
    r.kp_per_s = PerSecond::from_bits(rkp);
    r.gear_ratio = u32_(rng, E::RotationDac)?;
    r.preload_counts = i16::try_from(pre).map_err(|_| E::RotationPreload)?;
    r.preload_full_below_deg_per_s = dps(pre_full);
    r.preload_zero_above_deg_per_s = dps(pre_zero);
    r.following_tolerance_deg = deg(rfol);
    r.transducer_margin_deg = deg(rmargin);
    r.home_deg = deg(home);
    r.home_window_deg = deg(home_w);
    let e = &mut s.elevation;
    e.max_rate_udeg_per_s = el_rate;
    e.horizon_us = u32_(el_hor, E::Elevation)?;
    e.stale_after_us = u32_(el_stale, E::Elevation)?;
    e.rate_baseline_min_us = u32_(el_min, E::Elevation)?;
    e.rate_baseline_max_us = u32_(el_max, E::Elevation)?;
    s.geometry.strut_lengths_m = [m(sx), m(sy), m(sz)];
    s.feed_forward.gain = Ratio::from_bits(ffg);
    s.feed_forward.tracking_speed_m_per_s = MetresPerSecond::from_bits(ffv);
    let u8_ = |v: i32, e: E| u8::try_from(v).map_err(|_| e);
    s.deadband.filter_shift = u8_(db_k, E::Deadband)?;
    s.deadband.start_scans = u8_(db_n, E::Deadband)?;
    s.deadband.noise_sigma_m = m(db_sigma);
    s.feed_forward.tracking_filter_shift = u8_(ff_k, E::FeedForward)?;
    s.brakes.release_delay_us = u32_(br_rel, E::Brakes)?;
    s.brakes.settle_us = u32_(br_set, E::Brakes)?;
    Ok(s)
}

/// The settings the words describe, converted and validated ([`Settings::validate`]).
pub fn from_words(w: &[i32; SETTINGS_WORDS]) -> Result<Settings, SettingsError> {
    let s = decode(w)?;
    s.validate()?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_round_trip() {
        let s = Settings::default();
        assert_eq!(from_words(&to_words(&s)), Ok(s));
        let a = Settings::article_deadband();
        assert_eq!(from_words(&to_words(&a)), Ok(a));
    }

    #[test]
    fn every_word_is_one_field_of_its_own() {
        // Change one word at a time by one LSB: decoding and encoding again gives back exactly
        // that change, so no word is ignored and no two words share a field.
        let base = to_words(&Settings::default());
        for i in 0..SETTINGS_WORDS {
            let mut w = base;
            if let Some(x) = w.get_mut(i) {
                *x = x.wrapping_add(1);
            }
            let back = decode(&w).map(|s| to_words(&s));
            assert_eq!(back, Ok(w), "word {i}");
        }
    }

    #[test]
    fn a_word_that_does_not_fit_its_field_names_the_field() {
        let base = to_words(&Settings::default());
        let cases = [
            (11, -1, SettingsError::ScanPeriod),
            (14, -16, SettingsError::DacScaling),
            (22, 70_000, SettingsError::StuckScans),
            (23, -1, SettingsError::Following),
            (25, -1, SettingsError::SrcTimeout),
            (26, -1, SettingsError::WatchdogTimeout),
            (27, 256, SettingsError::OverrunTrip),
            (37, -1, SettingsError::RotationDac),
            (38, 40_000, SettingsError::RotationPreload),
            (46, -1, SettingsError::Elevation),
            (55, 256, SettingsError::Deadband),
            (56, -1, SettingsError::Deadband),
            (58, 300, SettingsError::FeedForward),
            (59, -1, SettingsError::Brakes),
            (60, -5, SettingsError::Brakes),
            (62, 65_536, SettingsError::ResolverCheck),
        ];
        for (i, v, e) in cases {
            let mut w = base;
            if let Some(x) = w.get_mut(i) {
                *x = v;
            }
            assert_eq!(decode(&w), Err(e), "word {i} = {v}");
        }
        // in range for the word, out of range for the setting: validation names it
        let mut w = base;
        w[8] = 0;
        assert_eq!(from_words(&w), Err(SettingsError::Kp));
    }

    #[test]
    fn the_crc_covers_every_word() {
        let base = to_words(&Settings::default());
        let c = settings_crc(&base);
        for i in 0..SETTINGS_WORDS {
            let mut w = base;
            w[i] ^= 1;
            assert_ne!(settings_crc(&w), c, "word {i}");
        }
    }
}

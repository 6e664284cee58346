//! Frequency-response searches: log grids refined at lightly damped modes, the first fall
//! through a level, local maxima, and gain/phase margins.
//!
//! The drive train has torsional modes with damping ratios below 10⁻⁴ (208 Hz and 660 Hz, see
//! [`crate::model`]); their peaks are a few mHz wide, so any fixed grid misses or clips them.
//! Every search here therefore takes the system's poles and adds points around each mode's
//! frequency at widths scaled by its own half-power bandwidth ([`refine_grid`]), and then
//! refines crossings by bisection and maxima by golden-section search on the exact response.

use std::f64::consts::PI;

use crate::lti::C64;

/// `n` frequencies \[Hz\] evenly spaced in log from `f_lo_hz` to `f_hi_hz` (both included).
pub fn log_grid(f_lo_hz: f64, f_hi_hz: f64, n: usize) -> Vec<f64> {
    let n = n.max(2);
    let (a, b) = (f_lo_hz.ln(), f_hi_hz.ln());
    (0..n)
        .map(|i| (a + (b - a) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// A mode seen by the frequency searches: its (possibly aliased) frequency and its half-power
/// half-width, both in Hz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Frequency of the peak \[Hz\].
    pub f_hz: f64,
    /// Half-power half-width \[Hz\] (ζ·fn for a continuous mode).
    pub half_width_hz: f64,
}

/// The modes of continuous poles `s` (complex, upper half-plane kept).
pub fn continuous_modes(poles: &[C64]) -> Vec<Mode> {
    poles
        .iter()
        .filter(|p| p.im > 0.0)
        .map(|p| Mode {
            f_hz: p.im / (2.0 * PI),
            half_width_hz: (-p.re).max(0.0) / (2.0 * PI),
        })
        .collect()
}

/// The modes of discrete poles `z` at sample time `dt_s`: frequency `arg z /(2πT)` (the alias
/// in 0..Nyquist) and half-width `−ln|z|/(2πT)`.
pub fn discrete_modes(poles: &[C64], dt_s: f64) -> Vec<Mode> {
    poles
        .iter()
        .filter(|p| p.im > 0.0)
        .map(|p| Mode {
            f_hz: p.arg() / (2.0 * PI * dt_s),
            half_width_hz: (-p.norm().ln()).max(0.0) / (2.0 * PI * dt_s),
        })
        .collect()
}

/// The grid `base` with points added around every mode inside its range: at the mode and at
/// ±{0.25, 0.5, 1, 2, 4, 8, 16, 64}·max(half-width, 10⁻⁹·f) from it. Sorted, duplicates
/// removed.
pub fn refine_grid(base: &[f64], modes: &[Mode]) -> Vec<f64> {
    let (lo, hi) = match (base.first(), base.last()) {
        (Some(a), Some(b)) => (*a, *b),
        _ => return Vec::new(),
    };
    let mut g = base.to_vec();
    for m in modes {
        let w = m.half_width_hz.max(1e-9 * m.f_hz);
        g.push(m.f_hz);
        for k in [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 64.0] {
            g.push(m.f_hz - k * w);
            g.push(m.f_hz + k * w);
        }
    }
    g.retain(|f| *f >= lo && *f <= hi && f.is_finite());
    g.sort_by(f64::total_cmp);
    g.dedup();
    g
}

/// Magnitude \[dB\] of a complex response.
pub fn db(h: C64) -> f64 {
    20.0 * h.norm().log10()
}

/// Bisection on `[a, b]` for a sign change of `g` (60 halvings or 1e-12 relative).
pub fn bisect(mut a: f64, mut b: f64, g: impl Fn(f64) -> f64) -> f64 {
    let mut ga = g(a);
    for _ in 0..80 {
        let m = 0.5 * (a + b);
        if (b - a) <= 1e-13 * m {
            break;
        }
        let gm = g(m);
        if (gm > 0.0) == (ga > 0.0) {
            a = m;
            ga = gm;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// First frequency on `grid` where `mag_db(f)` falls from above to below `level_db`, refined.
pub fn first_fall_through(grid: &[f64], level_db: f64, mag_db: impl Fn(f64) -> f64) -> Option<f64> {
    let mut prev: Option<(f64, f64)> = None;
    for &f in grid {
        let v = mag_db(f) - level_db;
        if let Some((fp, vp)) = prev {
            if vp >= 0.0 && v < 0.0 {
                return Some(bisect(fp, f, |x| mag_db(x) - level_db));
            }
        }
        prev = Some((f, v));
    }
    None
}

/// Golden-section maximization of `g` on `[a, b]`.
pub fn golden_max(mut a: f64, mut b: f64, g: impl Fn(f64) -> f64) -> (f64, f64) {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut gc, mut gd) = (g(c), g(d));
    for _ in 0..200 {
        if (b - a) <= 1e-13 * (a + b) {
            break;
        }
        if gc > gd {
            b = d;
            d = c;
            gd = gc;
            c = b - r * (b - a);
            gc = g(c);
        } else {
            a = c;
            c = d;
            gc = gd;
            d = a + r * (b - a);
            gd = g(d);
        }
    }
    let x = 0.5 * (a + b);
    (x, g(x))
}

/// Local maxima of `mag_db` on `grid` within `[f_lo, f_hi]`, each refined by golden section,
/// largest first: `(f_hz, mag_db)`.
pub fn local_maxima(
    grid: &[f64],
    f_lo: f64,
    f_hi: f64,
    mag_db: impl Fn(f64) -> f64,
) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = grid
        .iter()
        .filter(|f| **f >= f_lo && **f <= f_hi)
        .map(|f| (*f, mag_db(*f)))
        .collect();
    let mut out = Vec::new();
    for w in pts.windows(3) {
        if let [(fa, va), (_, vb), (fc, vc)] = w {
            if vb > va && vb >= vc {
                out.push(golden_max(*fa, *fc, &mag_db));
            }
        }
    }
    out.sort_by(|a, b| b.1.total_cmp(&a.1));
    out
}

/// Phase in degrees unwrapped along a sequence of responses.
pub fn unwrapped_phase_deg(h: &[C64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(h.len());
    let mut offset = 0.0;
    let mut prev: Option<f64> = None;
    for v in h {
        let p = v.arg().to_degrees();
        if let Some(q) = prev {
            let mut d = p + offset - q;
            while d > 180.0 {
                offset -= 360.0;
                d -= 360.0;
            }
            while d < -180.0 {
                offset += 360.0;
                d += 360.0;
            }
        }
        let u = p + offset;
        out.push(u);
        prev = Some(u);
    }
    out
}

/// A crossing found by [`margins`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Crossing {
    /// Frequency \[Hz\].
    pub f_hz: f64,
    /// Phase margin \[deg\] at a gain crossover, or gain margin \[dB\] at a phase crossover.
    pub margin: f64,
}

/// Gain and phase margins of a loop transfer `l(f)`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Margins {
    /// Every gain crossover (|L| = 1), lowest frequency first, with its phase margin
    /// `180° + arg L` wrapped to (−180°, 180°].
    pub gain_crossovers: Vec<Crossing>,
    /// Every phase crossover (arg L = −180°: Im L changes sign with Re L < 0), with its gain
    /// margin `−20 log₁₀|L|` \[dB\].
    pub phase_crossovers: Vec<Crossing>,
}

impl Margins {
    /// Phase margin at the first (main) gain crossover \[deg\].
    pub fn phase_margin_deg(&self) -> Option<f64> {
        self.gain_crossovers.first().map(|c| c.margin)
    }

    /// The smallest gain margin over all phase crossovers \[dB\] (the distance to instability).
    pub fn gain_margin_db(&self) -> Option<f64> {
        self.phase_crossovers
            .iter()
            .map(|c| c.margin)
            .reduce(f64::min)
    }

    /// Frequency of the phase crossover with the smallest gain margin \[Hz\].
    pub fn phase_crossover_hz(&self) -> Option<f64> {
        self.phase_crossovers
            .iter()
            .min_by(|a, b| a.margin.total_cmp(&b.margin))
            .map(|c| c.f_hz)
    }

    /// The smallest phase margin over all gain crossovers \[deg\].
    pub fn worst_phase_margin_deg(&self) -> Option<f64> {
        self.gain_crossovers
            .iter()
            .map(|c| c.margin)
            .reduce(f64::min)
    }
}

/// Margins of the loop `l` on `grid` (which must already be refined at the loop's modes):
/// a gain crossover is a sign change of `|L| − 1`, a phase crossover a sign change of `Im L`
/// where `Re L < 0`; both refined by bisection on the exact response. Working with `Im L`
/// instead of an unwrapped phase keeps the ±360° phase swings at sharp peaks from creating or
/// hiding crossings.
pub fn margins(grid: &[f64], l: impl Fn(f64) -> C64) -> Margins {
    let vals: Vec<C64> = grid.iter().map(|f| l(*f)).collect();
    let mut gain_crossovers = Vec::new();
    let mut phase_crossovers = Vec::new();
    for (i, pair) in vals.windows(2).enumerate() {
        let (fa, fb) = (grid[i], grid[i + 1]);
        let (a, b) = (pair[0], pair[1]);
        if (a.norm() - 1.0).signum() != (b.norm() - 1.0).signum() {
            let f = bisect(fa, fb, |x| l(x).norm() - 1.0);
            let h = l(f);
            let mut pm = 180.0 + h.arg().to_degrees();
            if pm > 180.0 {
                pm -= 360.0;
            }
            gain_crossovers.push(Crossing {
                f_hz: f,
                margin: pm,
            });
        }
        if a.im.signum() != b.im.signum() && (a.re < 0.0 || b.re < 0.0) {
            let f = bisect(fa, fb, |x| l(x).im);
            let h = l(f);
            if h.re < 0.0 {
                phase_crossovers.push(Crossing {
                    f_hz: f,
                    margin: -db(h),
                });
            }
        }
    }
    Margins {
        gain_crossovers,
        phase_crossovers,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// L(s) = K/(s(s+1)(s+2)): the textbook margins (K = 2: GM = 9.54 dB at √2 rad/s).
    #[test]
    fn margins_of_a_third_order_loop() {
        let l = |f: f64| {
            let s = C64::new(0.0, 2.0 * PI * f);
            C64::new(2.0, 0.0) / (s * (s + 1.0) * (s + 2.0))
        };
        let grid = log_grid(1e-3, 10.0, 400);
        let m = margins(&grid, l);
        let gm = m.gain_margin_db().unwrap();
        assert!((gm - 20.0 * 3f64.log10()).abs() < 1e-9, "{gm}");
        assert!((m.phase_crossover_hz().unwrap() - 2f64.sqrt() / (2.0 * PI)).abs() < 1e-9);
        // gain crossover: |L| = 1 at ω = 0.7494 rad/s, PM = 32.6 deg
        assert_eq!(m.gain_crossovers.len(), 1);
        let pm = m.phase_margin_deg().unwrap();
        assert!((pm - 32.61).abs() < 0.01, "{pm}");
    }

    /// A mode with ζ = 1e-6 at 123.4 Hz, scaled so |H| > 1 only within ±0.05 % of it: a
    /// 1000-point log grid (0.7 % spacing) steps over the two crossings, the refined grid
    /// finds both, and the peak height is exact.
    #[test]
    fn refined_grid_finds_a_needle_peak() {
        let (wn, z) = (2.0 * PI * 123.4, 1e-6);
        let pole = C64::new(-z * wn, wn * (1.0 - z * z).sqrt());
        let h = |f: f64| {
            let s = C64::new(0.0, 2.0 * PI * f);
            C64::new(0.001 * wn * wn, 0.0) / (s * s + 2.0 * z * wn * s + wn * wn)
        };
        let base = log_grid(1.0, 1000.0, 1000);
        let fine = refine_grid(&base, &continuous_modes(&[pole]));
        assert_eq!(margins(&base, h).gain_crossovers.len(), 0);
        let m = margins(&fine, h);
        assert_eq!(m.gain_crossovers.len(), 2, "{m:?}");
        for c in &m.gain_crossovers {
            assert!((h(c.f_hz).norm() - 1.0).abs() < 1e-9);
        }
        let peak = local_maxima(&fine, 1.0, 1000.0, |f| db(h(f)));
        let expect = 20.0 * (0.001 / (2.0 * z)).log10();
        assert!((peak[0].1 - expect).abs() < 1e-3, "{:?}", peak[0]);
    }

    #[test]
    fn fall_through_of_first_order() {
        let h = |f: f64| db(C64::new(1.0, 0.0) / C64::new(1.0, f / 3.0));
        let f = first_fall_through(&log_grid(0.01, 100.0, 50), -3.0103, h).unwrap();
        assert!((f - 3.0).abs() < 1e-3, "{f}");
    }

    #[test]
    fn unwrap_follows_a_delay() {
        let h: Vec<C64> = (0..100)
            .map(|i| C64::new(0.0, -0.2 * f64::from(i)).exp())
            .collect();
        let p = unwrapped_phase_deg(&h);
        assert!((p[99] + (0.2f64 * 99.0).to_degrees()).abs() < 1e-9);
    }
}

//! The frequency analyser's signal processing: the excitation it puts out and the response it
//! estimates from what it records, as the HP 3562A of the article's §V did.
//!
//! Two ways, both with a coherence:
//! - **stepped sine, by correlation** ([`correlate`]): one frequency at a time, settled, then
//!   `B` blocks of whole periods, each block's Fourier coefficient at the excitation frequency
//!   (a one-bin DFT). `H = Σ Y·X̄ / Σ |X|²` and the coherence `γ² = |Σ Y·X̄|² / (Σ|X|²·Σ|Y|²)`
//!   over the blocks: 1 for a response that repeats block after block, below 1 where noise,
//!   drift or a transient differs from block to block. Harmonics (friction, a current limit)
//!   do not lower it; the fraction of the output's AC power at the fundamental
//!   ([`Estimate::fundamental_fraction`]) shows them.
//! - **periodic chirp, by FFT** ([`fft_estimate`]): a logarithmic chirp repeated with a fixed
//!   period, the first period discarded, then `H1 = Σ Y·X̄ / Σ |X|²` and `γ²` per FFT bin over
//!   the periods (rustfft). Whole periods of a periodic excitation leave no leakage.
//!
//! The input is the analyser's own output: a sequence held over each sub-step (a staircase).
//! Its Fourier component at ω is the samples' DFT times `(1 − e^{−jωh})/(jωh)` (the
//! zero-order hold), and the output is sampled at the end of each sub-step; with that, a
//! linear plant's estimate is its continuous frequency response exactly
//! ([`zoh_factor`]).

use std::f64::consts::PI;

use plant_sim::lti::C64;
use rustfft::FftPlanner;

/// What one sub-step of the analyser holds on its output line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Excitation {
    /// A sine of `amplitude` at `f_hz`.
    Sine {
        /// Frequency \[Hz\].
        f_hz: f64,
        /// Amplitude (half the peak-to-peak) in the line's unit.
        amplitude: f64,
    },
    /// A logarithmic chirp from `f0_hz` to `f1_hz` over `period_s`, repeated.
    Chirp {
        /// Start frequency \[Hz\].
        f0_hz: f64,
        /// End frequency \[Hz\].
        f1_hz: f64,
        /// Period \[s\].
        period_s: f64,
        /// Amplitude in the line's unit.
        amplitude: f64,
    },
}

impl Excitation {
    /// The value held over the sub-step `[t_s, t_s + h_s)`: the signal at its middle.
    pub fn held(&self, t_s: f64, h_s: f64) -> f64 {
        let t = t_s + 0.5 * h_s;
        match *self {
            Excitation::Sine { f_hz, amplitude } => amplitude * (2.0 * PI * f_hz * t).sin(),
            Excitation::Chirp {
                f0_hz,
                f1_hz,
                period_s,
                amplitude,
            } => {
                let tau = t.rem_euclid(period_s);
                let k = (f1_hz / f0_hz).ln();
                // Phase of f(τ) = f0·(f1/f0)^(τ/T): 2π·f0·T/ln k·((f1/f0)^(τ/T) − 1).
                let phase = 2.0 * PI * f0_hz * period_s / k * ((k * tau / period_s).exp() - 1.0);
                amplitude * phase.sin()
            }
        }
    }
}

/// The zero-order-hold factor `(1 − e^{−jωh})/(jωh)`: the Fourier component of a staircase
/// held over sub-steps of `h_s`, per sample.
pub fn zoh_factor(f_hz: f64, h_s: f64) -> C64 {
    let wh = 2.0 * PI * f_hz * h_s;
    if wh == 0.0 {
        return C64::new(1.0, 0.0);
    }
    (C64::new(1.0, 0.0) - C64::new(0.0, -wh).exp()) / C64::new(0.0, wh)
}

/// One estimated point of a frequency response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Frequency \[Hz\].
    pub f_hz: f64,
    /// The response (output per input).
    pub h: C64,
    /// Coherence γ² over the blocks (0..1).
    pub coherence: f64,
    /// Share of the output's AC power at the excitation frequency (1: a pure sine came back).
    pub fundamental_fraction: f64,
}

impl Estimate {
    /// Gain \[dB\].
    pub fn gain_db(&self) -> f64 {
        20.0 * self.h.norm().log10()
    }
}

/// One block of samples at one frequency: input `x\[k\]` held over `[t_k, t_k + h)`, output
/// `y\[k\]` sampled at `t_k + h`, `t_k = t0 + k·h`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Block {
    /// Time of the first sub-step \[s\].
    pub t0_s: f64,
    /// Input samples.
    pub x: Vec<f64>,
    /// Output samples.
    pub y: Vec<f64>,
}

/// Fourier coefficient of `v` at `f_hz`, the samples taken at `t0 + k·h` (`k` from 0).
fn dft_at(v: &[f64], f_hz: f64, t0_s: f64, h_s: f64) -> C64 {
    let w = 2.0 * PI * f_hz * h_s;
    // A rotating phasor, renormalised now and then, instead of a sin/cos per sample.
    let step = C64::new(0.0, -w).exp();
    let mut p = C64::new(0.0, -2.0 * PI * f_hz * t0_s).exp();
    let mut acc = C64::new(0.0, 0.0);
    for (k, s) in v.iter().enumerate() {
        acc += p * *s;
        p *= step;
        if k % 1024 == 1023 {
            p /= p.norm();
        }
    }
    acc
}

/// How the samples of a [`Block`] relate to the signals.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// The input held over each sub-step (a staircase on an analog line), the output sampled
    /// at the sub-step's end: the estimate is the continuous response.
    Held,
    /// Input and output are sequences of one sampled loop, `y\[k\]` at the same instant as
    /// `x\[k\]`: the estimate is the discrete response (e.g. a 50 Hz position loop).
    Discrete,
}

/// The response at `f_hz` from blocks of whole periods (stepped sine, correlation), the
/// sub-step being `h_s`.
pub fn correlate(blocks: &[Block], f_hz: f64, h_s: f64, sampling: Sampling) -> Estimate {
    let (zoh, y_lag) = match sampling {
        Sampling::Held => (zoh_factor(f_hz, h_s), h_s),
        Sampling::Discrete => (C64::new(1.0, 0.0), 0.0),
    };
    let (mut sxy, mut sxx, mut syy) = (C64::new(0.0, 0.0), 0.0, 0.0);
    let (mut fund, mut total) = (0.0, 0.0);
    for b in blocks {
        let x = dft_at(&b.x, f_hz, b.t0_s, h_s) * zoh;
        let y = dft_at(&b.y, f_hz, b.t0_s + y_lag, h_s);
        sxy += y * x.conj();
        sxx += x.norm_sqr();
        syy += y.norm_sqr();
        // Power of the fundamental against the block's AC power (Parseval: |Y|²·2/N² is the
        // fundamental's mean square for N samples of whole periods).
        let n = b.y.len().max(1) as f64;
        let mean = b.y.iter().sum::<f64>() / n;
        let ac: f64 = b.y.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        fund += 2.0 * y.norm_sqr() / (n * n);
        total += ac;
    }
    let h = if sxx > 0.0 {
        sxy / sxx
    } else {
        C64::new(f64::NAN, f64::NAN)
    };
    let coherence = if sxx > 0.0 && syy > 0.0 {
        (sxy.norm_sqr() / (sxx * syy)).min(1.0)
    } else {
        0.0
    };
    Estimate {
        f_hz,
        h,
        coherence,
        fundamental_fraction: if total > 0.0 {
            (fund / total).min(1.0)
        } else {
            0.0
        },
    }
}

/// H1 and coherence per FFT bin from `periods` records of one chirp period each (equal
/// lengths, sub-step `h_s`), for the bins from `f_lo_hz` to `f_hi_hz`.
pub fn fft_estimate(
    periods: &[Block],
    h_s: f64,
    (f_lo_hz, f_hi_hz): (f64, f64),
    sampling: Sampling,
) -> Vec<Estimate> {
    let Some(n) = periods.first().map(|b| b.x.len()) else {
        return Vec::new();
    };
    if n < 4 || periods.iter().any(|b| b.x.len() != n || b.y.len() != n) {
        return Vec::new();
    }
    let fft = FftPlanner::<f64>::new().plan_fft_forward(n);
    let df = 1.0 / (n as f64 * h_s);
    let bins: Vec<usize> = (1..n / 2)
        .filter(|&k| {
            let f = k as f64 * df;
            f >= f_lo_hz * (1.0 - 1e-9) && f <= f_hi_hz * (1.0 + 1e-9)
        })
        .collect();
    let mut sxy = vec![C64::new(0.0, 0.0); bins.len()];
    let mut sxx = vec![0.0; bins.len()];
    let mut syy = vec![0.0; bins.len()];
    let mut py = vec![0.0; bins.len()];
    let mut ac_total = 0.0;
    for b in periods {
        let mut x: Vec<C64> = b.x.iter().map(|v| C64::new(*v, 0.0)).collect();
        let mut y: Vec<C64> = b.y.iter().map(|v| C64::new(*v, 0.0)).collect();
        fft.process(&mut x);
        fft.process(&mut y);
        ac_total += y.iter().skip(1).map(|c| c.norm_sqr()).sum::<f64>();
        for (i, &k) in bins.iter().enumerate() {
            let f = k as f64 * df;
            let (yk, xk) = match sampling {
                // The output's samples are one sub-step later than the FFT takes them.
                Sampling::Held => (
                    y[k] * C64::new(0.0, -2.0 * PI * f * h_s).exp(),
                    x[k] * zoh_factor(f, h_s),
                ),
                Sampling::Discrete => (y[k], x[k]),
            };
            sxy[i] += yk * xk.conj();
            sxx[i] += xk.norm_sqr();
            syy[i] += yk.norm_sqr();
            py[i] += y[k].norm_sqr();
        }
    }
    let xmax = sxx.iter().copied().fold(0.0, f64::max);
    // A chirp spreads its power over the band: the linearity figure of an FFT estimate is the
    // share of the output's AC power inside the excited band (both sides of the spectrum).
    let in_band = if ac_total > 0.0 {
        (2.0 * py.iter().sum::<f64>() / ac_total).min(1.0)
    } else {
        0.0
    };
    bins.iter()
        .enumerate()
        // Bins the chirp hardly visits carry no estimate worth keeping.
        .filter(|(i, _)| sxx[*i] > 1e-6 * xmax)
        .map(|(i, &k)| Estimate {
            f_hz: k as f64 * df,
            h: sxy[i] / sxx[i],
            coherence: if syy[i] > 0.0 {
                (sxy[i].norm_sqr() / (sxx[i] * syy[i])).min(1.0)
            } else {
                0.0
            },
            fundamental_fraction: in_band,
        })
        .collect()
}

/// The first frequency at which `gain_db` falls through `level_db`, interpolated in log
/// frequency between the two points around it (`None`: it never does).
pub fn fall_through(points: &[(f64, f64)], level_db: f64) -> Option<f64> {
    points.windows(2).find_map(|w| {
        let ((f0, g0), (f1, g1)) = (w[0], w[1]);
        (g0 >= level_db && g1 < level_db).then(|| {
            let a = (g0 - level_db) / (g0 - g1);
            (f0.ln() + a * (f1.ln() - f0.ln())).exp()
        })
    })
}

/// The highest local maximum of `gain_db` between `f_lo` and `f_hi`, refined by a parabola
/// through it and its neighbours in log frequency: `(f_hz, gain_db)`.
pub fn peak(points: &[(f64, f64)], f_lo: f64, f_hi: f64) -> Option<(f64, f64)> {
    let mut best: Option<(f64, f64)> = None;
    for w in points.windows(3) {
        let ((fa, ga), (fb, gb), (fc, gc)) = (w[0], w[1], w[2]);
        if fb < f_lo || fb > f_hi || !(gb > ga && gb >= gc) {
            continue;
        }
        let (xa, xb, xc) = (fa.ln(), fb.ln(), fc.ln());
        let denom = (xa - xb) * (xa - xc) * (xb - xc);
        let cand = if denom.abs() > 0.0 {
            let a = (xc * (gb - ga) + xb * (ga - gc) + xa * (gc - gb)) / denom;
            let b = (xc * xc * (ga - gb) + xb * xb * (gc - ga) + xa * xa * (gb - gc)) / denom;
            let c =
                (xb * xc * (xb - xc) * ga + xc * xa * (xc - xa) * gb + xa * xb * (xa - xb) * gc)
                    / denom;
            if a < 0.0 {
                let x = (-b / (2.0 * a)).clamp(xa, xc);
                (x.exp(), a * x * x + b * x + c)
            } else {
                (fb, gb)
            }
        } else {
            (fb, gb)
        };
        if best.is_none_or(|p| cand.1 > p.1) {
            best = Some(cand);
        }
    }
    best
}

/// Phase \[deg\] of `h` on the branch nearest `reference_deg`.
pub fn phase_near_deg(h: C64, reference_deg: f64) -> f64 {
    let p = h.arg().to_degrees();
    p + 360.0 * ((reference_deg - p) / 360.0).round()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A first-order lag 1/(1 + s/ωc) simulated exactly under a staircase input: the
    /// estimate is its continuous response, not the sampled one.
    fn lag_blocks(
        x_of: impl Fn(f64) -> f64,
        fc: f64,
        h: f64,
        n: usize,
        split: usize,
    ) -> Vec<Block> {
        let a = (-2.0 * PI * fc * h).exp();
        let mut y = 0.0;
        let mut blocks = Vec::new();
        let mut b = Block::default();
        for k in 0..n * split {
            let t = k as f64 * h;
            let x = x_of(t);
            y = a * y + (1.0 - a) * x;
            if k % n == 0 {
                if !b.x.is_empty() {
                    blocks.push(std::mem::take(&mut b));
                }
                b.t0_s = t;
            }
            b.x.push(x);
            b.y.push(y);
        }
        blocks.push(b);
        blocks
    }

    #[test]
    fn correlation_gives_the_continuous_response_of_a_lag() {
        // A 0.1 ms staircase: the lag's response to its images at 10 kHz ± f, aliased back
        // by the sampling, stays below 0.05 % of the fundamental's.
        let (fc, h) = (10.0, 1e-4);
        for f in [1.0, 10.0, 50.0] {
            let sine = Excitation::Sine {
                f_hz: f,
                amplitude: 0.25,
            };
            let per = (1.0 / (f * h)).round() as usize;
            let blocks = lag_blocks(|t| sine.held(t, h), fc, h, per * 4, 6);
            // the first block holds the transient
            let e = correlate(&blocks[2..], f, h, Sampling::Held);
            let want = C64::new(1.0, 0.0) / C64::new(1.0, f / fc);
            assert!(
                (e.h - want).norm() < 1e-3 * want.norm(),
                "{f}: {} vs {want}",
                e.h
            );
            assert!(e.coherence > 0.999_99, "{}", e.coherence);
            assert!(e.fundamental_fraction > 0.999, "{}", e.fundamental_fraction);
        }
    }

    #[test]
    fn noise_lowers_the_coherence() {
        let h = 1e-3;
        let sine = Excitation::Sine {
            f_hz: 20.0,
            amplitude: 1.0,
        };
        let mut state = 12345u64;
        let mut noise = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 8.0
        };
        let blocks: Vec<Block> = (0..6)
            .map(|b| {
                let t0 = b as f64 * 0.05;
                let x: Vec<f64> = (0..50).map(|k| sine.held(t0 + k as f64 * h, h)).collect();
                let y = x.iter().map(|v| v + noise()).collect();
                Block { t0_s: t0, x, y }
            })
            .collect();
        let e = correlate(&blocks, 20.0, h, Sampling::Held);
        assert!(e.coherence < 0.9, "{}", e.coherence);
        assert!((e.h.norm() - 1.0).abs() < 0.3, "{}", e.h);
    }

    #[test]
    fn fft_of_a_periodic_chirp_gives_the_lag_with_unit_coherence() {
        let (fc, h, period) = (5.0, 1e-3, 8.0);
        let chirp = Excitation::Chirp {
            f0_hz: 0.5,
            f1_hz: 50.0,
            period_s: period,
            amplitude: 1.0,
        };
        let n = (period / h).round() as usize;
        let blocks = lag_blocks(|t| chirp.held(t, h), fc, h, n, 4);
        let est = fft_estimate(&blocks[1..], h, (0.5, 50.0), Sampling::Held);
        assert!(est.len() > 300, "{}", est.len());
        for e in est.iter().filter(|e| e.f_hz > 0.8 && e.f_hz < 40.0) {
            let want = C64::new(1.0, 0.0) / C64::new(1.0, e.f_hz / fc);
            assert!((e.h - want).norm() < 2e-3, "{}: {} vs {want}", e.f_hz, e.h);
            assert!(e.coherence > 0.9999, "{}", e.coherence);
        }
    }

    #[test]
    fn crossings_and_peaks_are_interpolated() {
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|i| {
                let f = 10f64.powf(f64::from(i) / 10.0);
                let h =
                    C64::new(1.0, 0.0) / C64::new(1.0 - (f / 20.0).powi(2), 2.0 * 0.2 * f / 20.0);
                (f, 20.0 * h.norm().log10())
            })
            .collect();
        let (fp, gp) = peak(&pts, 1.0, 1000.0).unwrap();
        // ζ = 0.2: peak at 20·√(1 − 2ζ²) = 19.2 Hz, 1/(2ζ√(1 − ζ²)) = 8.14 dB
        assert!((fp - 19.2).abs() < 0.6, "{fp}");
        assert!((gp - 8.14).abs() < 0.3, "{gp}");
        let bw = fall_through(&pts, -3.0).unwrap();
        assert!(bw > 28.0 && bw < 33.0, "{bw}");
        assert_eq!(fall_through(&pts[..5], -3.0), None);
        assert!((phase_near_deg(C64::new(-1.0, -1e-9), -170.0) + 180.0).abs() < 1e-6);
    }
}

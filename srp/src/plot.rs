//! PNG line charts shared by `srp paper` and the HIL reports.
//!
//! Built on `plotters` (the widely used pure-Rust plotting crate) with its bitmap backend and
//! its `ab_glyph` text renderer. The font is the Ubuntu Light TTF shipped inside the
//! `epaint_default_fonts` crate (egui's fonts, OFL/Ubuntu font licence), registered at run
//! time, so charts render on a fresh machine with no system fonts or C libraries.
//!
//! ```ignore
//! let pts: Vec<(f64, f64)> = (0..100).map(|i| (i as f64, (i as f64).sqrt())).collect();
//! plot::line_chart(Path::new("out/a.png"), "title", "t [s]", "x [m]", &[("x", &pts)])?;
//! ```

use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::CliError;

/// Pixel size of every chart.
pub const SIZE_PX: (u32, u32) = (1200, 800);
const FONT: &str = "sans-serif";

/// One named series of `(x, y)` points.
pub type Series<'a> = (&'a str, &'a [(f64, f64)]);

/// One Bode curve: name, frequencies [Hz], magnitudes [dB], phases [deg].
pub type BodeSeries<'a> = (&'a str, &'a [f64], &'a [f64], &'a [f64]);

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn ensure_font() -> Result<(), CliError> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(
                FONT,
                FontStyle::Normal,
                epaint_default_fonts::UBUNTU_LIGHT,
            )
            .map_err(|_| "the built-in chart font could not be loaded".to_string())
        })
        .clone()
        .map_err(CliError::failure)
}

fn fail(path: &Path, e: impl std::fmt::Debug) -> CliError {
    CliError::failure(format!("cannot draw {}: {e:?}", path.display()))
}

/// A line chart with linear axes, written as PNG to `path` (parent folders must exist).
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), CliError> {
    ensure_font()?;
    let root = BitMapBackend::new(path, SIZE_PX).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(path, e))?;
    let (x, y) = ranges(series, false);
    panel(&root, title, x_label, y_label, x, y, series, false).map_err(|e| fail(path, e))?;
    root.present().map_err(|e| fail(path, e))
}

/// A Bode chart: magnitude [dB] above, phase [deg] below, both against log frequency [Hz].
pub fn bode_chart(path: &Path, title: &str, curves: &[BodeSeries]) -> Result<(), CliError> {
    ensure_font()?;
    let mags: Vec<(String, Vec<(f64, f64)>)> = curves
        .iter()
        .map(|(n, f, m, _)| {
            (
                n.to_string(),
                f.iter().copied().zip(m.iter().copied()).collect(),
            )
        })
        .collect();
    let phases: Vec<(String, Vec<(f64, f64)>)> = curves
        .iter()
        .map(|(n, f, _, p)| {
            (
                n.to_string(),
                f.iter().copied().zip(p.iter().copied()).collect(),
            )
        })
        .collect();
    let mag_s: Vec<Series> = mags
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_slice()))
        .collect();
    let ph_s: Vec<Series> = phases
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_slice()))
        .collect();
    let root = BitMapBackend::new(path, (SIZE_PX.0, SIZE_PX.1 * 5 / 4)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(path, e))?;
    let (top, bottom) = root.split_vertically(SIZE_PX.1 * 5 / 8);
    let (x, y) = ranges(&mag_s, true);
    panel(
        &top,
        title,
        "frequency [Hz]",
        "magnitude [dB]",
        x.log_scale(),
        y,
        &mag_s,
        true,
    )
    .map_err(|e| fail(path, e))?;
    let (x, y) = ranges(&ph_s, true);
    panel(
        &bottom,
        "",
        "frequency [Hz]",
        "phase [deg]",
        x.log_scale(),
        y,
        &ph_s,
        true,
    )
    .map_err(|e| fail(path, e))?;
    root.present().map_err(|e| fail(path, e))
}

/// Axis ranges covering every finite point (positive x only for a log axis), padded 5 % in y.
fn ranges(series: &[Series], log_x: bool) -> (Range<f64>, Range<f64>) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, pts) in series {
        for (a, b) in pts.iter() {
            if a.is_finite() && b.is_finite() && (!log_x || *a > 0.0) {
                x = (x.0.min(*a), x.1.max(*a));
                y = (y.0.min(*b), y.1.max(*b));
            }
        }
    }
    if !x.0.is_finite() {
        x = if log_x { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if !y.0.is_finite() {
        y = (0.0, 1.0);
    }
    if x.1 <= x.0 {
        x.1 = if log_x { x.0 * 10.0 } else { x.0 + 1.0 };
    }
    let pad = if y.1 > y.0 {
        0.05 * (y.1 - y.0)
    } else {
        0.5 * y.0.abs().max(1e-12)
    };
    (x.0..x.1, (y.0 - pad)..(y.1 + pad))
}

#[allow(clippy::too_many_arguments)]
fn panel<DB, X>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    x: X,
    y: Range<f64>,
    series: &[Series],
    log_x: bool,
) -> Result<(), String>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 28))
        .margin(16)
        .x_label_area_size(56)
        .y_label_area_size(96)
        .build_cartesian_2d(x, y)
        .map_err(|e| format!("{e:?}"))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style((FONT, 18))
        .axis_desc_style((FONT, 20))
        .draw()
        .map_err(|e| format!("{e:?}"))?;
    for (i, (name, pts)) in series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let finite: Vec<(f64, f64)> = pts
            .iter()
            .copied()
            .filter(|(a, b)| a.is_finite() && b.is_finite() && (!log_x || *a > 0.0))
            .collect();
        chart
            .draw_series(LineSeries::new(finite, color.stroke_width(2)))
            .map_err(|e| format!("{e:?}"))?
            .label(*name)
            .legend(move |(lx, ly)| {
                PathElement::new(vec![(lx, ly), (lx + 24, ly)], color.stroke_width(3))
            });
    }
    if series.len() > 1 || series.first().is_some_and(|s| !s.0.is_empty()) {
        chart
            .configure_series_labels()
            .label_font((FONT, 18))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| format!("{e:?}"))?;
    }
    Ok(())
}

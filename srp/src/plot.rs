//! PNG plots of a [`PlotSpec`]: panels stacked on one x axis, lines in distinct styles (so
//! curves lying on each other stay visible), limit bands, event markers, lanes of states.
//!
//! Built on `plotters` (the widely used pure-Rust plotting crate) with its bitmap backend and
//! its `ab_glyph` text renderer. The font is the Ubuntu Light TTF shipped inside the
//! `epaint_default_fonts` crate (egui's fonts, OFL/Ubuntu font licence), registered at run
//! time, so plots render on a fresh machine with no system fonts or C libraries. Lines are
//! clipped to their panel (a resonance spike stops at the axis), and the legend goes to the
//! corner with the fewest points.

use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use hal_mock::scenario::outcome::{Bars, Line, LineStyle, Marker, Panel, PlotSpec};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Width of every plot \[px\].
pub const WIDTH_PX: u32 = 1200;
/// Height of one weight unit of a panel [px].
const UNIT_PX: u32 = 170;
const FONT: &str = "sans-serif";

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
const GREY: RGBColor = RGBColor(110, 110, 110);

/// Text in glyphs the built-in font has (it has no arrows).
fn glyphs(text: &str) -> String {
    text.replace('→', "->")
}

/// A pixel of the whole image as a pixel of the plotting area whose corner is `base`.
fn local(p: (i32, i32), base: (i32, i32)) -> (i32, i32) {
    (p.0 - base.0, p.1 - base.1)
}

fn ensure_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(
                FONT,
                FontStyle::Normal,
                epaint_default_fonts::UBUNTU_LIGHT,
            )
            .map_err(|_| "the built-in plot font could not be loaded".to_string())
        })
        .clone()
}

/// Draw `spec` as a PNG at `path` (its folder must exist).
pub fn draw(path: &Path, spec: &PlotSpec) -> Result<(), String> {
    ensure_font()?;
    let weights: u32 = spec.panels.iter().map(|p| p.weight.max(1)).sum();
    let height = 56 + weights * UNIT_PX + 48;
    let root = BitMapBackend::new(path, (WIDTH_PX, height)).into_drawing_area();
    let fail = |e: &dyn std::fmt::Debug| format!("cannot draw {}: {e:?}", path.display());
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let root = root.titled(&spec.title, (FONT, 26)).map_err(|e| fail(&e))?;
    let x = x_range(spec);
    let mut rest = root.clone();
    let n = spec.panels.len();
    for (i, panel) in spec.panels.iter().enumerate() {
        let last = i + 1 == n;
        let area = if last {
            rest.clone()
        } else {
            let (a, b) = rest.split_vertically(panel.weight.max(1) * UNIT_PX);
            rest = b;
            a
        };
        draw_panel(&area, spec, panel, x.clone(), i == 0, last).map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))
}

/// The x range covering every line and lane (positive only on a log axis).
fn x_range(spec: &PlotSpec) -> Range<f64> {
    let log = spec.panels.iter().any(|p| p.log_x);
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in &spec.panels {
        for l in &p.lines {
            for (x, y) in &l.points {
                if x.is_finite() && y.is_finite() && (!log || *x > 0.0) {
                    lo = lo.min(*x);
                    hi = hi.max(*x);
                }
            }
        }
        for lane in &p.lanes {
            for (a, b) in &lane.spans {
                lo = lo.min(*a);
                hi = hi.max(*b);
            }
        }
        if let Some(bars) = &p.bars {
            // Bars start at zero; a margin either side keeps the longest off the frame.
            let ends = bars.rows.iter().flat_map(|r| [r.low, r.high]);
            let (a, b) = ends
                .filter(|v| v.is_finite())
                .fold((0.0_f64, 0.0_f64), |(a, b), v| (a.min(v), b.max(v)));
            let pad = 0.08 * (b - a).max(1e-12);
            lo = lo.min(a - pad);
            hi = hi.max(b + pad);
        }
    }
    if !lo.is_finite() {
        return if log { 1.0..10.0 } else { 0.0..1.0 };
    }
    if hi <= lo {
        hi = if log { lo * 10.0 } else { lo + 1.0 };
    }
    lo..hi
}

/// The y range of a line panel: the fixed one, or every finite point and band, padded.
fn y_range(panel: &Panel, x: &Range<f64>) -> Range<f64> {
    if let Some((a, b)) = panel.y_range {
        return a..b;
    }
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for l in &panel.lines {
        for (px, py) in &l.points {
            if px.is_finite() && py.is_finite() && *px >= x.start && *px <= x.end {
                lo = lo.min(*py);
                hi = hi.max(*py);
            }
        }
    }
    for b in &panel.bands {
        lo = lo.min(b.y);
        hi = hi.max(b.y);
    }
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1e-9)
    };
    (lo - pad)..(hi + pad)
}

/// The line cut into pieces inside `y`, each piece ending on the boundary where it leaves.
fn clipped(points: &[(f64, f64)], y: &Range<f64>, log_x: bool) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: &(f64, f64)| p.1 >= y.start && p.1 <= y.end;
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!log_x || p.0 > 0.0);
    let edge = |a: (f64, f64), b: (f64, f64)| -> (f64, f64) {
        let yb = if b.1 > y.end { y.end } else { y.start };
        let f = if b.1 != a.1 {
            (yb - a.1) / (b.1 - a.1)
        } else {
            0.0
        };
        (a.0 + f * (b.0 - a.0), yb)
    };
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    for p in points.iter().copied().filter(ok) {
        match (prev, inside(&p)) {
            (Some(q), true) if !inside(&q) => cur.push(edge(p, q)),
            (Some(q), false) if inside(&q) => {
                cur.push(edge(q, p));
                out.push(std::mem::take(&mut cur));
            }
            _ => {}
        }
        if inside(&p) {
            cur.push(p);
        }
        prev = Some(p);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// The corner with the fewest points, for the legend.
fn legend_corner(panel: &Panel, x: &Range<f64>, y: &Range<f64>) -> SeriesLabelPosition {
    let mut counts = [0usize; 4];
    let (wx, wy) = (x.end - x.start, y.end - y.start);
    for l in &panel.lines {
        for (px, py) in &l.points {
            let fx = if panel.log_x {
                (px.max(1e-300).ln() - x.start.ln()) / (x.end.ln() - x.start.ln())
            } else {
                (px - x.start) / wx
            };
            let fy = (py - y.start) / wy;
            let left = fx < 0.4;
            let right = fx > 0.6;
            let top = fy > 0.55;
            let bottom = fy < 0.45;
            for (i, hit) in [left && top, right && top, left && bottom, right && bottom]
                .into_iter()
                .enumerate()
            {
                if hit {
                    counts[i] += 1;
                }
            }
        }
    }
    let best = (0..4).min_by_key(|&i| (counts[i], i)).unwrap_or(1);
    [
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::LowerLeft,
        SeriesLabelPosition::LowerRight,
    ][best]
        .clone()
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    spec: &PlotSpec,
    panel: &Panel,
    x: Range<f64>,
    first: bool,
    last: bool,
) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Debug| format!("{e:?}");
    if !panel.lanes.is_empty() {
        return draw_lanes(area, spec, panel, x, last).map_err(|m| e(&m));
    }
    if let Some(bars) = &panel.bars {
        return draw_bars(area, spec, bars, x, last).map_err(|m| e(&m));
    }
    let y = y_range(panel, &x);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin_left(16)
        .margin_right(24)
        .margin_top(if first { 8 } else { 4 })
        .x_label_area_size(if last { 48 } else { 22 })
        .y_label_area_size(90);
    if panel.log_x {
        let mut chart = builder
            .build_cartesian_2d(x.clone().log_scale(), y.clone())
            .map_err(|m| e(&m))?;
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(&panel.y_label)
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 18));
        if last {
            mesh.x_desc(&spec.x_label);
        }
        mesh.draw().map_err(|m| e(&m))?;
        lines_bands_markers(&mut chart, spec, panel, &x, &y, first)?;
    } else {
        let mut chart = builder
            .build_cartesian_2d(x.clone(), y.clone())
            .map_err(|m| e(&m))?;
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(&panel.y_label)
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 18));
        if last {
            mesh.x_desc(&spec.x_label);
        }
        mesh.draw().map_err(|m| e(&m))?;
        lines_bands_markers(&mut chart, spec, panel, &x, &y, first)?;
    }
    Ok(())
}

fn lines_bands_markers<'a, DB, X>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, plotters::coord::types::RangedCoordf64>>,
    spec: &PlotSpec,
    panel: &Panel,
    x: &Range<f64>,
    y: &Range<f64>,
    first: bool,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let e = |e: &dyn std::fmt::Debug| format!("{e:?}");
    let base = chart.plotting_area().get_base_pixel();
    // Limit bands: dashed grey, label at the right end.
    for b in &panel.bands {
        if b.y < y.start || b.y > y.end {
            continue;
        }
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x.start, b.y), (x.end, b.y)],
                10,
                6,
                GREY.stroke_width(2),
            ))
            .map_err(|m| e(&m))?;
        if !b.label.is_empty() {
            let pos = local(chart.backend_coord(&(x.end, b.y)), base);
            let text = Text::new(
                glyphs(&b.label),
                (pos.0 - 8 - 8 * b.label.chars().count() as i32, pos.1 + 3),
                (FONT, 16).into_font().color(&GREY),
            );
            chart
                .plotting_area()
                .strip_coord_spec()
                .draw(&text)
                .map_err(|m| e(&m))?;
        }
    }
    // Event markers: dotted verticals; labels on the top panel, stacked where they crowd.
    let mut rows: Vec<i32> = Vec::new();
    let mut sorted: Vec<&Marker> = spec
        .markers
        .iter()
        .filter(|m| m.x >= x.start && m.x <= x.end)
        .collect();
    sorted.sort_by(|a, b| a.x.total_cmp(&b.x));
    for m in sorted {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(m.x, y.start), (m.x, y.end)],
                4,
                4,
                RGBColor(60, 60, 60).stroke_width(1),
            ))
            .map_err(|m| e(&m))?;
        if first {
            let px = local(chart.backend_coord(&(m.x, y.end)), base);
            let w = 8 * m.label.chars().count() as i32 + 10;
            let row = rows
                .iter()
                .position(|&end| end < px.0)
                .unwrap_or(rows.len());
            if row == rows.len() {
                rows.push(px.0 + w);
            } else {
                rows[row] = px.0 + w;
            }
            let text = Text::new(
                glyphs(&m.label),
                (px.0 + 4, px.1 + 4 + 18 * row as i32),
                (FONT, 15).into_font().color(&BLACK),
            );
            chart
                .plotting_area()
                .strip_coord_spec()
                .draw(&text)
                .map_err(|m| e(&m))?;
        }
    }
    // The lines, clipped to the panel; dashed and dotted ones drawn last, over the solid.
    let mut order: Vec<(usize, &Line)> = panel.lines.iter().enumerate().collect();
    order.sort_by_key(|(_, l)| match l.style {
        LineStyle::Reference => 0,
        LineStyle::Solid => 1,
        LineStyle::Dashed => 2,
        LineStyle::Dotted => 3,
    });
    for (i, line) in order {
        let color = match line.style {
            LineStyle::Reference => GREY,
            _ => COLORS[i % COLORS.len()],
        };
        let pieces = clipped(&line.points, y, panel.log_x);
        let mut labelled = false;
        for piece in pieces.into_iter().chain(std::iter::once(Vec::new())) {
            if piece.is_empty() && labelled {
                continue;
            }
            let anno = match line.style {
                LineStyle::Solid => chart
                    .draw_series(LineSeries::new(piece, color.stroke_width(2)))
                    .map_err(|m| e(&m))?,
                LineStyle::Reference => chart
                    .draw_series(LineSeries::new(piece, color.stroke_width(1)))
                    .map_err(|m| e(&m))?,
                LineStyle::Dashed => chart
                    .draw_series(DashedLineSeries::new(piece, 12, 8, color.stroke_width(3)))
                    .map_err(|m| e(&m))?,
                LineStyle::Dotted => chart
                    .draw_series(DottedLineSeries::new(piece, 0, 9, move |c| {
                        Circle::new(c, 2, color.filled())
                    }))
                    .map_err(|m| e(&m))?,
            };
            if !labelled && !line.name.is_empty() {
                let style = line.style;
                anno.label(glyphs(&line.name)).legend(move |(lx, ly)| {
                    let w = if style == LineStyle::Dashed { 3 } else { 2 };
                    PathElement::new(vec![(lx, ly), (lx + 24, ly)], color.stroke_width(w))
                });
            }
            labelled = true;
        }
    }
    if panel.lines.iter().any(|l| !l.name.is_empty()) {
        chart
            .configure_series_labels()
            .label_font((FONT, 16))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .position(legend_corner(panel, x, y))
            .draw()
            .map_err(|m| e(&m))?;
    }
    Ok(())
}

fn lane_color(name: &str) -> RGBColor {
    if name.ends_with("latched") || name == "mode fault" {
        RGBColor(214, 39, 40)
    } else if name.ends_with("active") {
        RGBColor(255, 127, 14)
    } else if name == "mode auto" {
        RGBColor(44, 160, 44)
    } else {
        RGBColor(31, 119, 180)
    }
}

fn draw_lanes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    spec: &PlotSpec,
    panel: &Panel,
    x: Range<f64>,
    last: bool,
) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Debug| format!("{e:?}");
    let n = panel.lanes.len().max(1) as f64;
    let mut chart = ChartBuilder::on(area)
        .margin_left(16)
        .margin_right(24)
        .margin_top(4)
        .x_label_area_size(if last { 48 } else { 22 })
        .y_label_area_size(90)
        .build_cartesian_2d(x.clone(), -0.5..n - 0.5)
        .map_err(|m| e(&m))?;
    let mut mesh = chart.configure_mesh();
    mesh.disable_y_mesh()
        .y_labels(0)
        .y_desc(&panel.y_label)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18));
    if last {
        mesh.x_desc(&spec.x_label);
    }
    mesh.draw().map_err(|m| e(&m))?;
    for (i, lane) in panel.lanes.iter().enumerate() {
        let yc = n - 1.0 - i as f64;
        let color = lane_color(&lane.name);
        chart
            .draw_series(lane.spans.iter().map(|(a, b)| {
                Rectangle::new([(*a, yc - 0.32), (*b, yc + 0.32)], color.mix(0.55).filled())
            }))
            .map_err(|m| e(&m))?;
        let pos = local(
            chart.backend_coord(&(x.start, yc)),
            chart.plotting_area().get_base_pixel(),
        );
        let text = Text::new(
            glyphs(&lane.name),
            (pos.0 + 6, pos.1 - 9),
            (FONT, 16).into_font().color(&BLACK),
        );
        chart
            .plotting_area()
            .strip_coord_spec()
            .draw(&text)
            .map_err(|m| e(&m))?;
    }
    for m in spec
        .markers
        .iter()
        .filter(|m| m.x >= x.start && m.x <= x.end)
    {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(m.x, -0.5), (m.x, n - 0.5)],
                4,
                4,
                RGBColor(60, 60, 60).stroke_width(1),
            ))
            .map_err(|m| e(&m))?;
    }
    Ok(())
}

/// Horizontal bars (a tornado chart): per row the low side's bar in the upper half and the
/// high side's in the lower half, both from zero, the row's name right-aligned left of the axis.
fn draw_bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    spec: &PlotSpec,
    bars: &Bars,
    x: Range<f64>,
    last: bool,
) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Debug| format!("{e:?}");
    let n = bars.rows.len().max(1) as f64;
    let longest = bars
        .rows
        .iter()
        .map(|r| r.name.chars().count())
        .max()
        .unwrap_or(0);
    let label_px = (longest as u32 * 8 + 24).clamp(90, WIDTH_PX / 2);
    let mut chart = ChartBuilder::on(area)
        .margin_left(16)
        .margin_right(24)
        .margin_top(8)
        .x_label_area_size(if last { 48 } else { 22 })
        .y_label_area_size(label_px)
        .build_cartesian_2d(x.clone(), -0.5..n - 0.5)
        .map_err(|m| e(&m))?;
    let mut mesh = chart.configure_mesh();
    mesh.disable_y_mesh()
        .y_labels(0)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18));
    if last {
        mesh.x_desc(&spec.x_label);
    }
    mesh.draw().map_err(|m| e(&m))?;
    let row_y = |i: usize| n - 1.0 - i as f64;
    let (low_c, high_c) = (COLORS[0], COLORS[1]);
    chart
        .draw_series(bars.rows.iter().enumerate().map(|(i, r)| {
            let y = row_y(i);
            Rectangle::new([(0.0, y + 0.02), (r.low, y + 0.4)], low_c.filled())
        }))
        .map_err(|m| e(&m))?
        .label(glyphs(&bars.low_label))
        .legend(move |(lx, ly)| Rectangle::new([(lx, ly - 6), (lx + 20, ly + 6)], low_c.filled()));
    chart
        .draw_series(bars.rows.iter().enumerate().map(|(i, r)| {
            let y = row_y(i);
            Rectangle::new([(0.0, y - 0.4), (r.high, y - 0.02)], high_c.filled())
        }))
        .map_err(|m| e(&m))?
        .label(glyphs(&bars.high_label))
        .legend(move |(lx, ly)| Rectangle::new([(lx, ly - 6), (lx + 20, ly + 6)], high_c.filled()));
    chart
        .draw_series(LineSeries::new(
            vec![(0.0, -0.5), (0.0, n - 0.5)],
            BLACK.stroke_width(1),
        ))
        .map_err(|m| e(&m))?;
    let base = area.get_base_pixel();
    let style = TextStyle::from((FONT, 15).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Right, VPos::Center));
    for (i, r) in bars.rows.iter().enumerate() {
        let p = local(chart.backend_coord(&(x.start, row_y(i))), base);
        area.draw(&Text::new(glyphs(&r.name), (p.0 - 8, p.1), style.clone()))
            .map_err(|m| e(&m))?;
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(|m| e(&m))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_stops_a_spike_at_the_axis() {
        let pts = [(0.0, 0.0), (1.0, 10.0), (2.0, 0.0)];
        let pieces = clipped(&pts, &(-1.0..1.0), false);
        assert_eq!(pieces.len(), 2);
        assert_eq!(pieces[0], vec![(0.0, 0.0), (0.1, 1.0)]);
        assert_eq!(pieces[1], vec![(1.9, 1.0), (2.0, 0.0)]);
    }

    #[test]
    fn a_plot_is_a_png() {
        let dir = std::env::temp_dir().join(format!("srp-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.png");
        let line = Line::new(
            "x",
            (0..50).map(|i| (f64::from(i), f64::from(i % 7))).collect(),
        );
        let spec = PlotSpec::single("a", "t", "time [s]", Panel::lines("x [m]", vec![line]))
            .marked(vec![Marker {
                x: 10.0,
                label: "event".into(),
            }]);
        draw(&path, &spec).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

//! `srp paper`: the article's rate- and position-loop analysis reproduced.
//!
//! Prints the table "quantity | article | this model | note" (at most 100 columns, notes
//! wrapped), writes PNG plots and CSV series into `--out` (default `out/paper/`), and with
//! `--json` prints the one JSON document of every command instead of the table.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use hal_mock::report::Resolution;
use hal_mock::scenario::outcome::{Line, LineStyle, Marker, Panel, PlotSpec};
use plant_sim::analysis::{comparison, paper, Bode, PaperReport, PaperSeries, Row};
use serde_json::json;

use crate::commands::hil::load_params;
use crate::document::{analysis_run, Document, Provenance};
use crate::outdir::{OutDir, SUMMARY};
use crate::params_use::{self, Reader};
use crate::term::{wrap, WIDTH};
use crate::{printer, CliError};

/// Options of `srp paper`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder for the PNG plots and CSV series; it is left holding this run's files.
    #[arg(long, value_name = "DIR", default_value = "out/paper")]
    pub out: PathBuf,
    /// Print the results as the JSON document on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write no PNG plots (CSV only).
    #[arg(long)]
    pub no_plots: bool,
    /// Parameter file (default: the built-in article.toml).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
}

/// Run `srp paper`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let (params, input) = load_params(args.params.as_ref())?;
    let not_used = params_use::not_used(&params, Reader::Analysis);
    printer::err(&params_use::warnings("paper", &not_used));
    let mut out = OutDir::prepare(&args.out, "--out")?;
    let (report, series) = paper(&params);
    let rows = comparison(&params, &report);
    write_csv(&mut out, &series, &rows)?;
    if !args.no_plots {
        for p in plots(&series, &report) {
            let path = out.reserve(&format!("{}.png", p.file))?;
            crate::plot::draw(&path, &p)
                .map_err(|e| CliError::io(format!("--out {}: {e}", path.display())))?;
        }
    }
    let prov = Provenance {
        inputs: vec![input],
        params_not_used: not_used,
        options: json!({}),
        ..Provenance::default()
    };
    let mut doc = Document::new("paper", vec![run_json(&report)], prov);
    doc.files = out.files().to_vec();
    doc.files.push(SUMMARY.into());
    let text = doc.to_text();
    out.write(SUMMARY, text.as_bytes())?;
    if args.json {
        printer::out(&text);
    } else {
        printer::out(&table(&rows));
        printer::err(&format!(
            "outputs in {} ({} files)\n",
            out.root().display(),
            doc.files.len()
        ));
    }
    Ok(ExitCode::SUCCESS)
}

/// The report as one run of the JSON document.
pub fn run_json(report: &PaperReport) -> serde_json::Value {
    analysis_run(
        "paper",
        serde_json::to_value(report).unwrap_or(serde_json::Value::Null),
    )
}

/// The comparison table as aligned text within [`WIDTH`] columns: quantity, article, this
/// model; each row's note on the lines below it, indented.
pub fn table(rows: &[Row]) -> String {
    let w = |f: fn(&Row) -> &str, head: &str, cap: usize| {
        rows.iter()
            .map(|r| f(r).chars().count())
            .chain([head.chars().count()])
            .max()
            .unwrap_or(0)
            .min(cap)
    };
    let (wq, wa) = (
        w(|r| &r.quantity, "quantity", 34),
        w(|r| &r.article, "article", 30),
    );
    let wm = WIDTH - wq - wa - 6;
    let mut s = String::new();
    let _ = writeln!(s, "{:wq$} | {:wa$} | this model", "quantity", "article");
    let _ = writeln!(
        s,
        "{}-|-{}-|-{}",
        "-".repeat(wq),
        "-".repeat(wa),
        "-".repeat(wm)
    );
    for r in rows {
        let cells = [
            wrap(&r.quantity, wq),
            wrap(&r.article, wa),
            wrap(&r.model, wm),
        ];
        let n = cells.iter().map(Vec::len).max().unwrap_or(1);
        for k in 0..n {
            let c = |j: usize| cells[j].get(k).map_or("", String::as_str);
            let line = format!("{:wq$} | {:wa$} | {}", c(0), c(1), c(2));
            let _ = writeln!(s, "{}", line.trim_end());
        }
        if !r.note.is_empty() {
            for l in wrap(&r.note, WIDTH - 6) {
                let _ = writeln!(s, "      {l}");
            }
        }
    }
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn bode_csv(curves: &[Bode]) -> String {
    let (f, m, p) = (
        Resolution::General,
        Resolution::Decimals(4),
        Resolution::Decimals(3),
    );
    let mut s = String::from("variant,f_hz,mag_db,phase_deg\n");
    for b in curves {
        for ((fh, mg), ph) in b.f_hz.iter().zip(&b.mag_db).zip(&b.phase_deg) {
            let _ = writeln!(
                s,
                "{},{},{},{}",
                csv_field(&b.name),
                f.format(*fh),
                m.format(*mg),
                p.format(*ph)
            );
        }
    }
    s
}

fn write_csv(out: &mut OutDir, series: &PaperSeries, rows: &[Row]) -> Result<(), CliError> {
    out.write("rate_loop_bode.csv", bode_csv(&series.rate_bode).as_bytes())?;
    out.write(
        "position_loop_bode.csv",
        bode_csv(&series.position_bode).as_bytes(),
    )?;
    let cols = [
        "size_m",
        "limited",
        "t_s",
        "x_m",
        "motor_speed_rpm",
        "armature_v",
        "current_a",
        "demand_m_per_s",
    ];
    let mut s = cols.join(",") + "\n";
    let res = |c: &str, v: f64| Resolution::of(c).format(v);
    for (r, limited) in &series.steps {
        for i in 0..r.t_s.len() {
            let _ = writeln!(
                s,
                "{},{limited},{},{},{},{},{},{}",
                res("size_m", r.size_m),
                res("t_s", r.t_s[i]),
                res("x_m", r.x_m[i]),
                Resolution::Decimals(2)
                    .format(plant_sim::params::rad_per_s_to_rpm(r.omega_m_rad_per_s[i])),
                Resolution::Decimals(4).format(r.va_v[i]),
                res("current_a", r.ia_a[i]),
                Resolution::Decimals(9).format(r.demand_m_per_s[i]),
            );
        }
    }
    out.write("steps.csv", s.as_bytes())?;
    let mut t = String::from("quantity,article,model,note\n");
    for r in rows {
        let _ = writeln!(
            t,
            "{},{},{},{}",
            csv_field(&r.quantity),
            csv_field(&r.article),
            csv_field(&r.model),
            csv_field(&r.note)
        );
    }
    out.write("table.csv", t.as_bytes())?;
    Ok(())
}

fn bode_plot(
    file: &str,
    title: &str,
    curves: &[Bode],
    dc_db: f64,
    markers: Vec<Marker>,
) -> PlotSpec {
    let styles = [
        LineStyle::Solid,
        LineStyle::Dashed,
        LineStyle::Solid,
        LineStyle::Dotted,
        LineStyle::Dashed,
    ];
    let lines = |pick: fn(&Bode) -> &[f64]| -> Vec<Line> {
        curves
            .iter()
            .zip(styles.iter().cycle())
            .map(|(b, st)| {
                Line::new(
                    b.name.clone(),
                    b.f_hz
                        .iter()
                        .copied()
                        .zip(pick(b).iter().copied())
                        .collect(),
                )
                .styled(*st)
            })
            .collect()
    };
    let mut mag = Panel::lines("magnitude [dB]", lines(|b| &b.mag_db)).limit(dc_db - 3.0, "−3 dB");
    mag.log_x = true;
    let mut phase = Panel::lines("phase [deg]", lines(|b| &b.phase_deg));
    phase.log_x = true;
    PlotSpec {
        file: file.into(),
        title: title.into(),
        x_label: "frequency [Hz]".into(),
        panels: vec![mag, phase],
        markers,
    }
}

fn marker(x: Option<f64>, label: String) -> Option<Marker> {
    x.map(|x| Marker { x, label })
}

/// The article's plots, each showing the figure it is there for.
pub fn plots(series: &PaperSeries, report: &PaperReport) -> Vec<PlotSpec> {
    let r = &report.rate_loop;
    let p = &report.position_loop;
    let mut out = vec![
        bode_plot(
            "rate_loop_bode",
            "Rate loop (Fig. 7): command [V] to motor speed [rad/s]",
            &series.rate_bode,
            r.dc_gain_db,
            [
                marker(
                    r.bandwidth_hz,
                    format!("−3 dB {:.1} Hz", r.bandwidth_hz.unwrap_or(0.0)),
                ),
                marker(Some(38.0), "article 38 Hz".into()),
                marker(
                    r.resonance_hz,
                    format!("peak {:.1} Hz", r.resonance_hz.unwrap_or(0.0)),
                ),
                marker(Some(11.5), "article 11.5 Hz".into()),
            ]
            .into_iter()
            .flatten()
            .collect(),
        ),
        bode_plot(
            "position_loop_bode",
            "Position loop (Fig. 10), discrete T = 0.02 s: command to xo",
            &series.position_bode,
            p.dc_gain_db,
            [
                marker(
                    p.bandwidth_hz,
                    format!("−3 dB {:.2} Hz", p.bandwidth_hz.unwrap_or(0.0)),
                ),
                marker(Some(0.5), "article 0.5 Hz".into()),
                marker(Some(25.0), "Nyquist 25 Hz".into()),
            ]
            .into_iter()
            .flatten()
            .collect(),
        ),
    ];
    // Without limits the loop is linear: every size gives the same normalised curve, so the
    // plot shows the article's Fig. 11 step (0.1 mm) in µm, with its 2 % band and settling.
    let free: Vec<&plant_sim::position_loop::StepResponse> = series
        .steps
        .iter()
        .filter(|(_, l)| !*l)
        .map(|(r, _)| r)
        .collect();
    if let Some(fig11) = free
        .iter()
        .find(|r| (r.size_m - 1e-4).abs() < 1e-12)
        .or(free.first())
    {
        let um = crate::term::number(fig11.size_m * 1e6);
        let size_um = fig11.size_m * 1e6;
        let m = fig11.metrics(false);
        let pts = fig11
            .t_s
            .iter()
            .zip(&fig11.x_m)
            .map(|(t, x)| (*t, x * 1e6))
            .collect();
        out.push(
            PlotSpec::single(
                "steps",
                &format!(
                    "Position-loop step of {um} µm (Fig. 11), Kp = 10, no limits \
                     (every size: the same curve scaled)"
                ),
                "time [s]",
                Panel::lines("xo [µm]", vec![Line::new(format!("{um} µm step"), pts)])
                    .limit(size_um * 1.02, "+2 %")
                    .limit(size_um * 0.98, "−2 %"),
            )
            .marked(
                marker(
                    m.settling_s,
                    format!("settled {:.3} s", m.settling_s.unwrap_or(0.0)),
                )
                .into_iter()
                .collect(),
            ),
        );
    }
    let styles = [
        LineStyle::Solid,
        LineStyle::Dashed,
        LineStyle::Dotted,
        LineStyle::Solid,
    ];
    let limited: Vec<Line> = series
        .steps
        .iter()
        .filter(|(_, l)| *l)
        .zip(styles.iter().cycle())
        .map(|((r, _), st)| {
            let m = r.metrics(true);
            let settle = m
                .settling_s
                .map_or("not settled".into(), |s| format!("settles {s:.2} s"));
            let pts = r
                .t_s
                .iter()
                .zip(&r.x_m)
                .map(|(t, x)| (*t, 100.0 * x / r.size_m))
                .collect();
            Line::new(
                format!("{} mm, {settle}", crate::term::number(r.size_m * 1e3)),
                pts,
            )
            .styled(*st)
        })
        .collect();
    out.push(PlotSpec::single(
        "steps_limited",
        "Position-loop steps with the 0.00127 m/s and 0.025 m/s² limits of Table 1",
        "time [s]",
        Panel::lines("xo [% of step]", limited)
            .limit(102.0, "±2 %")
            .limit(98.0, ""),
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_has_the_keys_of_the_issue() {
        let p = plant_sim::Params::article();
        let (report, _) = paper(&p);
        let v = run_json(&report);
        for k in [
            "dc_gain_db",
            "bandwidth_hz",
            "phase_at_bandwidth_deg",
            "resonance_hz",
            "resonance_rel_dc_db",
        ] {
            assert!(v["rate_loop"][k].is_number(), "rate_loop.{k}");
        }
        for k in [
            "dc_gain_db",
            "bandwidth_hz",
            "gain_margin_db",
            "phase_margin_deg",
        ] {
            assert!(v["position_loop"][k].is_number(), "position_loop.{k}");
        }
        let steps = v["position_loop"]["steps"].as_array().unwrap();
        assert_eq!(steps.len(), 8);
        for s in steps {
            for k in [
                "size_m",
                "settling_s",
                "overshoot_pct",
                "rise_time_s",
                "peak_motor_speed_rpm",
            ] {
                assert!(s[k].is_number(), "steps[].{k}");
            }
            assert!(s["limited"].is_boolean());
        }
        assert_eq!(v["passed"], true);
    }

    #[test]
    fn table_fits_and_files_are_listed() {
        let p = plant_sim::Params::article();
        let (report, series) = paper(&p);
        let rows = comparison(&p, &report);
        let t = table(&rows);
        assert!(t.starts_with("quantity"));
        assert!(t.lines().all(|l| l.chars().count() <= WIDTH), "{t}");
        let dir = std::env::temp_dir().join(format!("srp-paper-test-{}", std::process::id()));
        let mut out = OutDir::prepare(&dir, "--out").unwrap();
        write_csv(&mut out, &series, &rows).unwrap();
        assert_eq!(out.files().len(), 4);
        let steps = std::fs::read_to_string(dir.join("steps.csv")).unwrap();
        assert_eq!(steps.lines().count(), 1 + 8 * 4001);
        assert!(!steps.contains("e-"), "no e-notation in the CSV");
        assert_eq!(plots(&series, &report).len(), 4);
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(csv_field("a,b"), "\"a,b\"");
    }
}

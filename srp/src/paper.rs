//! `srp paper`: the article's rate- and position-loop analysis reproduced.
//!
//! Prints the table "quantity | article | this model | note", writes PNG plots and CSV series
//! into `--out` (default `out/paper/`), and with `--json` prints one JSON object instead of the
//! table (the files are still written; their names go to stderr).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use plant_sim::analysis::{comparison, paper, Bode, PaperReport, PaperSeries, Row};

use crate::plot;
use crate::step::load_params;
use crate::CliError;

/// Options of `srp paper`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder for the PNG plots and CSV series.
    #[arg(long, default_value = "out/paper")]
    pub out: PathBuf,
    /// Print the results as one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write no PNG plots (CSV only).
    #[arg(long)]
    pub no_plots: bool,
    /// Parameter file (default: the built-in article.toml).
    #[arg(long)]
    pub params: Option<PathBuf>,
}

/// Run `srp paper`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let params = load_params(args.params.as_ref())?;
    let (report, series) = paper(&params);
    let rows = comparison(&params, &report);
    std::fs::create_dir_all(&args.out)
        .map_err(|e| CliError::failure(format!("cannot create {}: {e}", args.out.display())))?;
    let mut written = write_csv(&args.out, &series, &rows)?;
    if !args.no_plots {
        written.extend(write_plots(&args.out, &series)?);
    }
    if args.json {
        println!("{}", json(&report)?);
        for f in &written {
            eprintln!("wrote {}", f.display());
        }
    } else {
        print!("{}", table(&rows));
        for f in &written {
            println!("wrote {}", f.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The report as JSON text.
pub fn json(report: &PaperReport) -> Result<String, CliError> {
    serde_json::to_string_pretty(report).map_err(|e| CliError::failure(format!("JSON: {e}")))
}

/// The comparison table as aligned text.
pub fn table(rows: &[Row]) -> String {
    let head = Row {
        quantity: "quantity".into(),
        article: "article".into(),
        model: "this model".into(),
        note: "note".into(),
    };
    let w = |f: fn(&Row) -> &str| {
        rows.iter()
            .chain([&head])
            .map(|r| f(r).chars().count())
            .max()
            .unwrap_or(0)
    };
    let (wq, wa, wm) = (w(|r| &r.quantity), w(|r| &r.article), w(|r| &r.model));
    let mut s = String::new();
    for (i, r) in [&head].into_iter().chain(rows).enumerate() {
        let _ = writeln!(
            s,
            "{:wq$} | {:wa$} | {:wm$} | {}",
            r.quantity, r.article, r.model, r.note
        );
        if i == 0 {
            let _ = writeln!(
                s,
                "{}-|-{}-|-{}-|-{}",
                "-".repeat(wq),
                "-".repeat(wa),
                "-".repeat(wm),
                "-".repeat(4)
            );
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

fn write_file(path: PathBuf, text: &str) -> Result<PathBuf, CliError> {
    std::fs::write(&path, text)
        .map_err(|e| CliError::failure(format!("cannot write {}: {e}", path.display())))?;
    Ok(path)
}

fn bode_csv(curves: &[Bode]) -> String {
    let mut s = String::from("variant,f_hz,mag_db,phase_deg\n");
    for b in curves {
        for ((f, m), p) in b.f_hz.iter().zip(&b.mag_db).zip(&b.phase_deg) {
            let _ = writeln!(s, "{},{f:.9e},{m:.6},{p:.4}", csv_field(&b.name));
        }
    }
    s
}

fn write_csv(dir: &Path, series: &PaperSeries, rows: &[Row]) -> Result<Vec<PathBuf>, CliError> {
    let mut out = vec![
        write_file(dir.join("rate_loop_bode.csv"), &bode_csv(&series.rate_bode))?,
        write_file(
            dir.join("position_loop_bode.csv"),
            &bode_csv(&series.position_bode),
        )?,
    ];
    let mut s = String::from(
        "size_m,limited,t_s,x_m,motor_speed_rpm,armature_v,current_a,demand_m_per_s\n",
    );
    for (r, limited) in &series.steps {
        for i in 0..r.t_s.len() {
            let _ = writeln!(
                s,
                "{},{},{:.4},{:.9e},{:.4},{:.4},{:.5},{:.9e}",
                r.size_m,
                limited,
                r.t_s[i],
                r.x_m[i],
                plant_sim::params::rad_per_s_to_rpm(r.omega_m_rad_per_s[i]),
                r.va_v[i],
                r.ia_a[i],
                r.demand_m_per_s[i]
            );
        }
    }
    out.push(write_file(dir.join("steps.csv"), &s)?);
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
    out.push(write_file(dir.join("table.csv"), &t)?);
    Ok(out)
}

fn curves(bodes: &[Bode]) -> Vec<plot::BodeSeries<'_>> {
    bodes
        .iter()
        .map(|b| {
            (
                b.name.as_str(),
                &b.f_hz[..],
                &b.mag_db[..],
                &b.phase_deg[..],
            )
        })
        .collect()
}

fn write_plots(dir: &Path, series: &PaperSeries) -> Result<Vec<PathBuf>, CliError> {
    let mut out = Vec::new();
    let path = dir.join("rate_loop_bode.png");
    plot::bode_chart(
        &path,
        "Rate loop (Fig. 7): command [V] to motor speed [rad/s]",
        &curves(&series.rate_bode),
    )?;
    out.push(path);
    let path = dir.join("position_loop_bode.png");
    plot::bode_chart(
        &path,
        "Position loop (Fig. 10), discrete T = 0.02 s: command to xo",
        &curves(&series.position_bode),
    )?;
    out.push(path);

    for limited in [false, true] {
        // Normalized to the step size, so every size shares one scale.
        let norm: Vec<(String, Vec<(f64, f64)>)> = series
            .steps
            .iter()
            .filter(|(_, l)| *l == limited)
            .map(|(r, _)| {
                let pts = r
                    .t_s
                    .iter()
                    .zip(&r.x_m)
                    .map(|(t, x)| (*t, x / r.size_m))
                    .collect();
                (format!("{} m", r.size_m), pts)
            })
            .collect();
        let refs: Vec<plot::Series> = norm
            .iter()
            .map(|(n, p)| (n.as_str(), p.as_slice()))
            .collect();
        let (name, title) = if limited {
            (
                "steps_limited.png",
                "Position-loop steps with 0.00127 m/s and 0.025 m/s² limits",
            )
        } else {
            (
                "steps.png",
                "Position-loop steps (Fig. 11), Kp = 10, no limits",
            )
        };
        let path = dir.join(name);
        plot::line_chart(&path, title, "time [s]", "xo / step size", &refs)?;
        out.push(path);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_has_the_keys_of_the_issue() {
        let p = plant_sim::Params::article();
        let (report, _) = paper(&p);
        let v: serde_json::Value = serde_json::from_str(&json(&report).unwrap()).unwrap();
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
    }

    #[test]
    fn table_and_files() {
        let p = plant_sim::Params::article();
        let (report, series) = paper(&p);
        let rows = comparison(&p, &report);
        let t = table(&rows);
        assert!(t.starts_with("quantity"));
        assert!(t.lines().next().unwrap().contains("| article") && t.contains("| this model"));
        let dir = std::env::temp_dir().join(format!("srp-paper-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = write_csv(&dir, &series, &rows).unwrap();
        assert_eq!(files.len(), 4);
        let steps = std::fs::read_to_string(dir.join("steps.csv")).unwrap();
        assert_eq!(steps.lines().count(), 1 + 8 * 4001);
        let png = write_plots(&dir, &series).unwrap();
        for f in &png {
            let bytes = std::fs::read(f).unwrap();
            assert_eq!(&bytes[1..4], b"PNG", "{}", f.display());
        }
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(csv_field("a,b"), "\"a,b\"");
    }
}

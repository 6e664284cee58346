//! `srp report DIR`: one self-contained HTML page for a run folder (its `summary.json`, the
//! plots embedded as data URIs, the checks with their comparisons and reasons, the figures,
//! the interlock events, the CSV files and the provenance), so a result can be mailed.
//!
//! The page needs nothing but itself: no script or style from anywhere else. One inline
//! script only marks `<body data-images-ok="n/m">` once the images have decoded, which the
//! headless-browser check reads.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use base64::Engine as _;
use hal_mock::report::Unit;
use serde_json::Value;

use crate::commands::hil::read_input;
use crate::outdir::{listed_files, SUMMARY};
use crate::term::{figure_text, quantity};
use crate::{printer, CliError};

/// The report's file name inside the run folder.
pub const REPORT: &str = "report.html";

/// Options of `srp report`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The run folder (the `--out` of a run: it holds `summary.json`).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Where to write the page (default: `DIR/report.html`).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn unit_of(v: &Value) -> Unit {
    match v["unit"].as_str() {
        Some("bool") => Unit::Bool,
        Some(s) => Unit::from_symbol(s).unwrap_or(Unit::Count),
        None => Unit::Count,
    }
}

/// A check's value and comparison as the terminal shows them.
fn comparison(c: &Value) -> (String, String) {
    let unit = unit_of(c);
    let num = |k: &str| match &c[k] {
        Value::Bool(b) => f64::from(u8::from(*b)),
        Value::Null => f64::INFINITY,
        v => v.as_f64().unwrap_or(f64::NAN),
    };
    let (value, limit) = (num("value"), num("limit"));
    let shown = quantity(value, unit, limit);
    let cmp = match c["operator"].as_str() {
        Some("<=") => format!("≤ {}", quantity(limit, unit, limit)),
        Some(">=") => format!("≥ {}", quantity(limit, unit, limit)),
        _ => String::new(),
    };
    (shown, cmp)
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1250px;\
color:#222}h1{font-size:1.6em}h2{margin-top:2em;border-bottom:1px solid #ccc}table{border-collapse:\
collapse;margin:.5em 0}td,th{padding:.2em .7em;border-bottom:1px solid #eee;text-align:left;\
vertical-align:top}td.n{text-align:right;white-space:nowrap}.pass{color:#1a7f37;font-weight:bold}\
.fail{color:#c62828;font-weight:bold}.why{color:#8a6d00}img{max-width:100%;border:1px solid #ddd;\
margin:.5em 0}code{font-size:.9em}";

const IMAGE_CHECK: &str = "<script>window.addEventListener('load',function(){var i=\
document.images,n=0;for(var k=0;k<i.length;k++){if(i[k].complete&&i[k].naturalWidth>0)n++;}\
document.body.setAttribute('data-images-ok',n+'/'+i.length);});</script>";

fn verdict(passed: bool) -> &'static str {
    if passed {
        "<span class=\"pass\">PASS</span>"
    } else {
        "<span class=\"fail\">FAIL</span>"
    }
}

/// The page for the run folder `dir` whose summary is `doc`.
pub fn page(dir: &Path, doc: &Value) -> Result<String, CliError> {
    let mut h = String::new();
    let command = doc["command"].as_str().unwrap_or("run");
    let totals = &doc["totals"];
    let _ = write!(
        h,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>srp {} — {}</title>\
         <style>{STYLE}</style></head><body>",
        esc(command),
        esc(&dir.display().to_string())
    );
    let _ = write!(
        h,
        "<h1>srp {} {}</h1><p>{} runs, {} failed; {} checks, {} failed. Run folder <code>{}</code>.</p>",
        esc(command),
        verdict(doc["passed"] == true),
        totals["runs"],
        totals["runs_failed"],
        totals["checks"],
        totals["checks_failed"],
        esc(&dir.display().to_string())
    );
    let files: Vec<String> = doc["files"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|f| f.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    let runs = doc["runs"].as_array().cloned().unwrap_or_default();
    let many = runs.len() > 1;
    for run in &runs {
        let name = run["scenario"].as_str().unwrap_or("run");
        let _ = write!(
            h,
            "<h2 id=\"{0}\">{0} {1}</h2>",
            esc(name),
            verdict(run["passed"] == true)
        );
        if let Some(checks) = run["checks"].as_array().filter(|c| !c.is_empty()) {
            h.push_str("<table><tr><th></th><th>check</th><th>value</th><th>limit</th><th>why it failed</th></tr>");
            for c in checks {
                let (value, cmp) = comparison(c);
                let why = c["why"].as_str().unwrap_or("");
                let _ = write!(
                    h,
                    "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>\
                     <td class=\"why\">{}</td></tr>",
                    if c["passed"] == true {
                        "ok"
                    } else {
                        "<span class=\"fail\">FAIL</span>"
                    },
                    esc(c["name"].as_str().unwrap_or("")),
                    esc(&value),
                    esc(&cmp),
                    esc(why)
                );
            }
            h.push_str("</table>");
        }
        // Figures: every key that is not part of the frame.
        let frame = [
            "scenario",
            "passed",
            "totals",
            "checks",
            "interlocks",
            "events",
            "wall_s",
            "realtime_factor",
            "cpu_s",
            "realtime_factor_cpu",
        ];
        if let Value::Object(m) = run {
            h.push_str("<table>");
            for (k, v) in m.iter().filter(|(k, _)| !frame.contains(&k.as_str())) {
                let (label, text) = figure_text(k, v);
                let text = if text.chars().count() > 400 {
                    format!(
                        "{} … (see summary.json)",
                        text.chars().take(400).collect::<String>()
                    )
                } else {
                    text
                };
                let _ = write!(
                    h,
                    "<tr><td>{}</td><td>{}</td></tr>",
                    esc(&label),
                    esc(&text)
                );
            }
            h.push_str("</table>");
        }
        if let Some(ev) = run["interlocks"].as_array().filter(|e| !e.is_empty()) {
            h.push_str("<p>Interlock events:</p><table><tr><th>t [s]</th><th>interlock</th><th>event</th></tr>");
            for e in ev {
                let _ = write!(
                    h,
                    "<tr><td class=\"n\">{}</td><td>{}</td><td>{}</td></tr>",
                    e["t_s"],
                    esc(e["name"].as_str().unwrap_or("")),
                    esc(e["event"].as_str().unwrap_or(""))
                );
            }
            h.push_str("</table>");
        }
        for f in files.iter().filter(|f| f.ends_with(".png")) {
            let mine = if many {
                f.split('/').rev().nth(1) == Some(name)
            } else {
                true
            };
            if !mine {
                continue;
            }
            let bytes = std::fs::read(dir.join(f)).map_err(|e| {
                CliError::io(format!("DIR {}: cannot read {f}: {e}", dir.display()))
            })?;
            let _ = write!(
                h,
                "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0}</figcaption></figure>",
                esc(f),
                base64::engine::general_purpose::STANDARD.encode(&bytes)
            );
        }
    }
    h.push_str("<h2>Files</h2><table><tr><th>file</th><th>bytes</th></tr>");
    for f in &files {
        let size = std::fs::metadata(dir.join(f)).map_or(0, |m| m.len());
        let _ = write!(
            h,
            "<tr><td><code>{}</code></td><td class=\"n\">{size}</td></tr>",
            esc(f)
        );
    }
    h.push_str("</table><h2>Provenance</h2><table>");
    if let Value::Object(p) = &doc["provenance"] {
        for (k, v) in p {
            let text = match v {
                Value::String(s) => s.clone(),
                other => serde_json::to_string_pretty(other).unwrap_or_default(),
            };
            let _ = write!(
                h,
                "<tr><td>{}</td><td><pre>{}</pre></td></tr>",
                esc(k),
                esc(&text)
            );
        }
    }
    h.push_str("</table>");
    h.push_str(IMAGE_CHECK);
    h.push_str("</body></html>\n");
    Ok(h)
}

/// Run `srp report`.
pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let summary = args.dir.join(SUMMARY);
    if !summary.is_file() {
        return Err(CliError::usage(format!(
            "DIR {}: no {SUMMARY} here; give the --out folder of a run",
            args.dir.display()
        )));
    }
    let text = read_input("DIR", &summary)?;
    let mut doc: Value = serde_json::from_str(&text).map_err(|e| {
        CliError::usage(format!(
            "DIR {}: {SUMMARY} is not valid JSON: {e}",
            args.dir.display()
        ))
    })?;
    if doc.get("provenance").is_none() {
        return Err(CliError::usage(format!(
            "DIR {}: {SUMMARY} is not an srp summary",
            args.dir.display()
        )));
    }
    let html = page(&args.dir, &doc)?;
    let out = args.out.clone().unwrap_or_else(|| args.dir.join(REPORT));
    std::fs::write(&out, &html)
        .map_err(|e| CliError::io(format!("--out {}: cannot write: {e}", out.display())))?;
    if args.out.is_none() && !listed_files(&args.dir).iter().any(|f| f == REPORT) {
        // The page is part of the run folder now: list it, so the next run removes it too.
        if let Some(files) = doc["files"].as_array_mut() {
            files.push(REPORT.into());
        }
        let text = serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n";
        std::fs::write(&summary, text).map_err(|e| {
            CliError::io(format!(
                "DIR {}: cannot update {SUMMARY}: {e}",
                args.dir.display()
            ))
        })?;
    }
    printer::out(&format!(
        "wrote {} ({} kB)\n",
        out.display(),
        html.len() / 1024
    ));
    Ok(ExitCode::SUCCESS)
}

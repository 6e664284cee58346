//! `srp sensitivity` as a user runs it: bad input named with exit 2, the summary's keys, the
//! ranked CSV and the tornado chart, and the exit code following the verdict.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn srp(args: &[&str], out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_srp"))
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .expect("srp runs")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("srp-sens-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn bad_input_is_refused_naming_the_option() {
    let out = temp_dir("bad");
    for (args, option, also) in [
        (vec!["sensitivity", "--variation", "-5"], "--variation", ""),
        (vec!["sensitivity", "--variation", "95"], "--variation", ""),
        (
            vec!["sensitivity", "--only", "motor.no_such_key"],
            "--only",
            "no such number",
        ),
        (
            vec!["sensitivity", "--only", "simulation.jack_substep_s"],
            "--only",
            "not varied",
        ),
        (
            vec!["sensitivity", "--only", "loops.position_gain_per_s"],
            "--only",
            "--settings",
        ),
    ] {
        let r = srp(&args, &out);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(option), "{args:?}: {err}");
        assert!(err.contains(also), "{args:?}: {err}");
        assert!(
            !out.join("summary.json").exists(),
            "{args:?} wrote a summary"
        );
    }
}

#[test]
fn the_summary_has_the_ranking_and_the_exit_code_is_the_verdict() {
    let out = temp_dir("json");
    let r = srp(
        &[
            "sensitivity",
            "--plant",
            "ideal",
            "--variation",
            "10",
            "--only",
            "motor.continuous_power_kw,motor.torque_constant_n_m_per_a",
            "--json",
        ],
        &out,
    );
    let err = String::from_utf8_lossy(&r.stderr);
    let doc: Value = serde_json::from_slice(&r.stdout).expect("JSON on stdout");
    assert_eq!(doc["command"], "sensitivity");
    let run = &doc["runs"][0];
    let want = if run["passed"] == true { 0 } else { 1 };
    assert_eq!(r.status.code(), Some(want), "{err}");
    assert_eq!(run["variation"], 0.1);
    assert_eq!(run["plant"], "ideal");
    let params = run["parameters"].as_array().expect("parameters");
    assert_eq!(params.len(), 2);
    for p in params {
        for k in ["name", "low", "high", "deltas", "rank"] {
            assert!(!p[k].is_null(), "{k} missing in {p}");
        }
        for f in ["rate_bandwidth_hz", "focus_error_true_max_m", "settling_s"] {
            assert!(p["deltas"][f]["low"].is_number(), "{f} in {p}");
        }
    }
    let kt = &params[0];
    assert_eq!(kt["name"], "motor.torque_constant_n_m_per_a");
    assert!((kt["high"].as_f64().unwrap() - 0.85 * 1.1).abs() < 1e-12);
    assert!(kt["deltas"]["rate_bandwidth_hz"]["high"].as_f64().unwrap() > 0.0);
    // Table 2's continuous power enters no equation: last, every change zero.
    assert_eq!(
        run["ranking"],
        serde_json::json!([
            "motor.torque_constant_n_m_per_a",
            "motor.continuous_power_kw"
        ])
    );
    assert_eq!(params[1]["deltas"]["focus_error_true_max_m"]["high"], 0.0);
    assert!(run["skipped"]
        .as_array()
        .expect("skipped")
        .iter()
        .any(|s| s["key"] == "loops.position_gain_per_s"));
    let csv = std::fs::read_to_string(out.join("sensitivity.csv")).expect("the CSV");
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(
        csv.starts_with("rank,parameter,source,base,low,high,"),
        "{csv}"
    );
    let png = std::fs::read(out.join("tornado_focus_error.png")).expect("the tornado chart");
    assert_eq!(&png[1..4], b"PNG");
    let _ = std::fs::remove_dir_all(&out);
}

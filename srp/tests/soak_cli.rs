//! `srp soak` as a user runs it: bad input named with exit 2, the summary's keys and frame
//! accounting under impairments, the day's CSV and plot, and exit 1 when the verdict fails.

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
    let d = std::env::temp_dir().join(format!("srp-soak-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn summary(out: &Path) -> Value {
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary written");
    serde_json::from_str(&text).expect("summary is JSON")
}

#[test]
fn bad_input_is_refused_naming_the_option() {
    let out = temp_dir("bad");
    for (args, option) in [
        (vec!["soak", "--hours", "0"], "--hours"),
        (vec!["soak", "--hours", "200"], "--hours"),
        (vec!["soak", "--faults", "-1"], "--faults"),
        (vec!["soak", "--frame-loss", "2"], "--frame-loss"),
    ] {
        let r = srp(&args, &out);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(option), "{args:?}: {err}");
        assert!(
            !out.join("summary.json").exists(),
            "{args:?} wrote a summary"
        );
    }
}

#[test]
fn an_hour_with_faults_and_impaired_links_accounts_for_every_frame() {
    let out = temp_dir("hour");
    let r = srp(
        &[
            "soak",
            "--hours",
            "1",
            "--faults",
            "2",
            "--bit-error-rate",
            "1e-5",
            "--frame-loss",
            "1e-3",
            "--json",
        ],
        &out,
    );
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(0), "{err}");
    let doc: Value = serde_json::from_slice(&r.stdout).expect("--json prints the summary");
    let run = &doc["runs"][0];
    for key in [
        "hours",
        "passed",
        "spurious_trips",
        "frames_lost",
        "frames_accounted",
        "motor_starts_per_hour",
        "wall_s",
    ] {
        assert!(!run[key].is_null(), "no {key}: {run}");
    }
    assert_eq!(run["hours"], 1.0);
    assert_eq!(run["spurious_trips"], 0);
    let n = |k: &str| run[k].as_u64().unwrap_or(0);
    // the impairments did something, and the receivers' counts explain all of it
    assert!(n("frames_lost") > 0 && n("frames_corrupted") > 0, "{run}");
    assert_eq!(
        n("frames_accounted"),
        n("frames_lost") + n("frames_corrupted")
    );
    assert_eq!(run["faults"].as_array().map(Vec::len), Some(2));
    assert_eq!(
        run["motor_starts_per_hour"].as_array().map(Vec::len),
        Some(6)
    );
    // the files, and the same document on disk
    assert_eq!(summary(&out)["runs"][0]["frames_sent"], run["frames_sent"]);
    let csv = std::fs::read_to_string(out.join("soak.csv")).expect("soak.csv");
    assert_eq!(csv.lines().count(), 1 + 60, "a row a minute");
    assert!(out.join("soak.png").exists());
}

#[test]
fn a_deadband_inside_the_noise_fails_the_verdict_with_exit_1() {
    // 1-3 µm thresholds on raw readings of 1.5 µm noise, the noise check switched off: the
    // jacks chatter, thousands of starts an hour
    let dir = temp_dir("chatter");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let settings = dir.join("chatter.toml");
    std::fs::write(
        &settings,
        "[deadband]\nstart_m = 0.000003\nstop_m = 0.000001\nfilter_shift = 0\n\
         start_scans = 1\nnoise_sigma_m = 0.0\n",
    )
    .expect("settings written");
    let out = dir.join("out");
    let r = srp(
        &[
            "soak",
            "--hours",
            "1",
            "--faults",
            "0",
            "--no-plots",
            "--settings",
            settings.to_str().unwrap_or_default(),
        ],
        &out,
    );
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    let doc = summary(&out);
    let failed: Vec<&str> = doc["runs"][0]["checks"]
        .as_array()
        .map(|c| {
            c.iter()
                .filter(|c| c["passed"] == false)
                .filter_map(|c| c["name"].as_str())
                .collect()
        })
        .unwrap_or_default();
    assert_eq!(
        failed,
        vec!["motor starts per hour per jack while tracking, max"]
    );
}

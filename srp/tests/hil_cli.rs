//! `srp track` and the HIL subcommands as a user runs them: exit codes, files, JSON keys.

use std::path::PathBuf;
use std::process::Command;

fn srp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_srp"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("srp-hil-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn track_with_defaults_passes_and_prints_the_summary_keys() {
    let out = temp_dir("track");
    let r = srp()
        .args(["track", "--json", "--no-plots", "--out"])
        .arg(&out)
        .output()
        .expect("srp runs");
    assert!(
        r.status.success(),
        "exit {:?}: {}",
        r.status,
        String::from_utf8_lossy(&r.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&r.stdout).expect("JSON on stdout");
    for key in ["command", "passed", "totals", "runs", "provenance", "files"] {
        assert!(doc.get(key).is_some(), "missing key {key} in the document");
    }
    assert_eq!(doc["command"], "track");
    assert_eq!(doc["totals"]["runs"], 1);
    let prov = &doc["provenance"];
    assert_eq!(prov["seed"], 1);
    assert_eq!(prov["inputs"][0]["option"], "--params");
    assert_eq!(prov["inputs"][0]["sha256"].as_str().map(str::len), Some(64));
    assert!(prov["impairments"]["latency_ms"].is_number());
    let v = &doc["runs"][0];
    for c in v["checks"].as_array().expect("checks") {
        for k in ["name", "passed", "value", "limit", "operator", "unit"] {
            assert!(c.get(k).is_some(), "check without {k}: {c}");
        }
    }
    for key in [
        "scenario",
        "passed",
        "sim_duration_s",
        "wall_s",
        "focus_error_max_m",
        "focus_error_rms_m",
        "final_limit_violations",
        "interlocks",
        "realtime_factor",
    ] {
        assert!(v.get(key).is_some(), "missing key {key} in {v}");
    }
    assert_eq!(v["scenario"], "track");
    assert_eq!(v["passed"], true);
    assert_eq!(v["plant"], "realistic", "realistic is the default plant");
    assert!(v["focus_error_max_m"].as_f64().unwrap() <= 0.00005);
    assert!(v["sim_duration_s"].as_f64().unwrap() > 600.0);
    assert!(out.join("track.csv").is_file());
    assert!(out.join("summary.json").is_file());
    let listed: Vec<&str> = doc["files"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|f| f.as_str())
        .collect();
    assert!(listed.contains(&"track.csv") && listed.contains(&"summary.json"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn track_on_the_realistic_plant_reports_the_plant_figures() {
    let out = temp_dir("track-realistic");
    let r = srp()
        .args([
            "track",
            "--plant",
            "realistic",
            "--seed",
            "3",
            "--json",
            "--no-plots",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("srp runs");
    // a verdict either way (0 pass, 1 a check failed), never a usage or run error
    assert!(
        matches!(r.status.code(), Some(0 | 1)),
        "exit {:?}: {}",
        r.status,
        String::from_utf8_lossy(&r.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&r.stdout).expect("JSON on stdout");
    assert_eq!(doc["provenance"]["seed"], 3);
    let v = &doc["runs"][0];
    assert_eq!(v["plant"], "realistic");
    for key in [
        "focus_error_true_max_m",
        "focus_error_true_rms_m",
        "focus_error_true_x_max_m",
        "servo_error_max_m",
    ] {
        assert!(v[key].is_number(), "{key} in {v}");
    }
    assert!(v["gain_loss_db"]["x_band"].is_number());
    assert!(v["gain_loss_db"]["ka_band"].is_number());
    // the realistic plant's strut geometry is not the firmware's small-angle map
    let kin = v["kinematics_error_max_m"]
        .as_array()
        .expect("kinematics error");
    assert!(kin.iter().any(|e| e.as_f64().unwrap() > 0.0), "{kin:?}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_options_and_files_name_the_key_and_exit_2() {
    // A file that cannot be read is an I/O error: exit 3, the option named, the path once.
    let r = srp()
        .args(["track", "--params", "/nonexistent/p.toml"])
        .output()
        .expect("srp runs");
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(3), "{err}");
    assert!(err.contains("--params /nonexistent/p.toml"), "{err}");
    assert_eq!(err.matches("/nonexistent/p.toml").count(), 1, "{err}");
    let dir = temp_dir("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    let text = plant_sim::params::ARTICLE_TOML.replace("gear_ratio = 16.0", "gear_ratio = -16.0");
    assert_ne!(
        text,
        plant_sim::params::ARTICLE_TOML,
        "the edit must change the file"
    );
    std::fs::write(&bad, text).unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["track".into(), "--params".into(), bad.display().to_string()],
            "gear_ratio",
        ),
        (
            vec!["track".into(), "--duration".into(), "10".into()],
            "--duration",
        ),
        (
            vec!["track".into(), "--bit-error-rate".into(), "2".into()],
            "--bit-error-rate",
        ),
        (
            vec!["faults".into(), "--latency-ms=-1".into()],
            "--latency-ms",
        ),
        (
            vec!["track".into(), "--plant".into(), "perfect".into()],
            "--plant",
        ),
    ];
    for (args, key) in cases {
        let r = srp()
            .args(&args)
            .arg("--out")
            .arg(&dir)
            .output()
            .expect("srp runs");
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(key), "{args:?}: {err} does not name {key}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_json_has_the_issue_keys_and_exit_codes_follow_the_verdict() {
    let out = temp_dir("sweep");
    let short = [
        "sweep",
        "--json",
        "--no-plots",
        "--elevation",
        "45",
        "--f-min",
        "1",
        "--f-max",
        "50",
        "--points-per-decade",
        "5",
    ];
    // The linear plant matches the model: exit 0, the issue's keys in every run's summary.
    let r = srp()
        .args(short)
        .args(["--friction", "off", "--out"])
        .arg(&out)
        .output()
        .expect("srp runs");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&r.stdout).expect("JSON on stdout");
    let run = &doc["runs"][0];
    for key in [
        "bandwidth_hz",
        "model_bandwidth_hz",
        "resonance_hz",
        "max_gain_diff_db",
        "max_phase_diff_deg",
        "min_coherence",
    ] {
        assert!(run[key].is_number(), "{key}: {}", run[key]);
    }
    assert!(out.join("response.csv").exists());
    // Table 2's friction on (the ideal plant's default): 0.6 dB off the model, exit 1.
    let r = srp()
        .args(short)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("srp runs");
    assert_eq!(r.status.code(), Some(1));
    // A band upside down is bad input, named.
    let r = srp()
        .args(["sweep", "--f-min", "5", "--f-max", "2", "--out"])
        .arg(&out)
        .output()
        .expect("srp runs");
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--f-max"));
    let _ = std::fs::remove_dir_all(&out);
}

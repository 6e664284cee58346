//! The controller settings as a user gives them: `srp settings` prints the file, `--settings`
//! downloads an edited one to the firmware in the loop (and it changes the run), a bad one and
//! a controller-owned `--params` edit are refused naming the key.

use std::path::PathBuf;
use std::process::{Command, Output};

fn srp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_srp"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("srp-settings-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn stderr(r: &Output) -> String {
    String::from_utf8_lossy(&r.stderr).into_owned()
}

/// The default track pass with `extra` options; its JSON document.
fn track(dir: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    let r = srp()
        .args(["track", "--json", "--no-plots", "--out"])
        .arg(dir.join("out"))
        .args(extra)
        .output()
        .expect("srp runs");
    assert!(
        r.status.success() || r.status.code() == Some(1),
        "{}",
        stderr(&r)
    );
    serde_json::from_slice(&r.stdout).expect("JSON on stdout")
}

#[test]
fn the_printed_file_checks_back_unchanged() {
    let r = srp().arg("settings").output().expect("srp runs");
    assert!(r.status.success(), "{}", stderr(&r));
    let text = String::from_utf8_lossy(&r.stdout).into_owned();
    assert!(text.contains("[position_loop]\n"));
    assert!(text.contains("position_gain_per_s = 10.0"));
    let dir = temp_dir("check");
    let f = dir.join("settings.toml");
    std::fs::write(&f, &text).expect("write");
    let r = srp()
        .args(["settings", "--check"])
        .arg(&f)
        .output()
        .expect("srp runs");
    assert!(r.status.success(), "{}", stderr(&r));
    assert_eq!(String::from_utf8_lossy(&r.stdout), text);
}

#[test]
fn an_edited_gain_reaches_the_firmware_and_changes_the_pass() {
    let dir = temp_dir("gain");
    // the pure P loop (feed-forward off), so that the lag is v/Kp
    let (p10, p34) = (dir.join("kp10.toml"), dir.join("kp34.toml"));
    std::fs::write(&p10, "[feed_forward]\ngain = 0.0\n").expect("write");
    std::fs::write(
        &p34,
        "[feed_forward]\ngain = 0.0\n[position_loop]\nposition_gain_per_s = 3.4\n",
    )
    .expect("write");
    let default = track(&dir, &["--settings", p10.to_str().expect("utf-8 path")]);
    let edited = track(&dir, &["--settings", p34.to_str().expect("utf-8 path")]);
    let servo = |d: &serde_json::Value| d["runs"][0]["servo_error_max_m"].as_f64().unwrap_or(0.0);
    assert!(
        servo(&edited) > 1.5 * servo(&default),
        "Kp 3.4 lags more than Kp 10: {} vs {}",
        servo(&edited),
        servo(&default)
    );
    let checks = edited["runs"][0]["checks"].as_array().expect("checks");
    let downloaded = checks
        .iter()
        .find(|c| c["name"] == "controller settings downloaded and in force")
        .expect("the settings check");
    assert_eq!(downloaded["passed"], true);
    let inputs = edited["provenance"]["inputs"].as_array().expect("inputs");
    let s = inputs
        .iter()
        .find(|i| i["option"] == "--settings")
        .expect("the settings file in the provenance");
    assert_eq!(s["sha256"].as_str().map(str::len), Some(64));
}

#[test]
fn a_bad_settings_file_and_a_controller_owned_params_edit_are_refused_naming_the_key() {
    let dir = temp_dir("bad");
    let f = dir.join("settings.toml");
    std::fs::write(&f, "[position_loop]\nposition_gain_per_s = 0.0\n").expect("write");
    let r = srp()
        .args(["track", "--settings"])
        .arg(&f)
        .output()
        .expect("srp runs");
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    assert!(
        stderr(&r).contains("`position_loop.position_gain_per_s`"),
        "{}",
        stderr(&r)
    );

    let p = dir.join("article.toml");
    let text = plant_sim::params::ARTICLE_TOML
        .replace("position_gain_per_s = 10.0", "position_gain_per_s = 5.0");
    std::fs::write(&p, text).expect("write");
    let r = srp()
        .args(["track", "--params"])
        .arg(&p)
        .output()
        .expect("srp runs");
    assert_eq!(r.status.code(), Some(2), "{}", stderr(&r));
    let e = stderr(&r);
    assert!(e.contains("loops.position_gain_per_s"), "{e}");
    assert!(e.contains("--settings"), "{e}");
}

//! The terminal output of `srp track`, `srp sweep`, `srp campaign`, `srp sensitivity` and
//! `srp scenarios` as a person sees it (no colour when not a terminal; at most 100 columns),
//! against the recorded snapshots in `srp/tests/snapshots/`. Timing figures vary from run to
//! run and are masked.
//!
//! When the physics or the presentation changes on purpose, re-record and review the diff:
//!
//! ```sh
//! SRP_UPDATE_SNAPSHOTS=1 cargo test -p srp --test snapshots
//! git diff srp/tests/snapshots/
//! ```

use std::path::PathBuf;
use std::process::Command;

/// The text with wall-clock figures masked: the numbers in "… simulated in 0.18 s (3,931×
/// real time …)" lines.
fn masked(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("simulated in") {
            Some(i) => format!("{}simulated in <timing>", &l[..i]),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

fn check(name: &str, args: &[&str]) {
    let out = std::env::temp_dir().join(format!("srp-snap-{name}-{}", std::process::id()));
    let r = Command::new(env!("CARGO_BIN_EXE_srp"))
        .args(args)
        .arg("--no-plots")
        .arg("--out")
        .arg(&out)
        .env("NO_COLOR", "1")
        .output()
        .expect("srp runs");
    let _ = std::fs::remove_dir_all(&out);
    let text = String::from_utf8_lossy(&r.stdout).to_string();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for l in text.lines() {
        assert!(l.chars().count() <= 100, "wider than 100 columns: {l}");
        assert!(!l.contains('\u{1b}'), "colour without a terminal: {l}");
    }
    let got = masked(&text);
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/snapshots")
        .join(format!("{name}.txt"));
    if std::env::var_os("SRP_UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&path, &got).expect("snapshot written");
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        got == want,
        "the output of `srp {}` changed; if on purpose, re-record with \
         SRP_UPDATE_SNAPSHOTS=1 cargo test -p srp --test snapshots\n--- got ---\n{got}\n--- want ---\n{want}",
        args.join(" ")
    );
}

#[test]
fn track_output_at_100_columns() {
    check("track", &["track"]);
}

#[test]
fn sweep_output_at_100_columns() {
    // The linear plant (Table 2's friction off): the run that matches the model and passes.
    check("sweep", &["sweep", "--friction", "off"]);
}

#[test]
fn campaign_output_at_100_columns() {
    // The ideal plant (no tolerances), which passes; two runs keep it short.
    check("campaign", &["campaign", "--plant", "ideal", "--runs", "2"]);
}

#[test]
fn scenarios_output_at_100_columns() {
    check("scenarios", &["scenarios"]);
}

#[test]
fn sensitivity_output_at_100_columns() {
    // The ideal plant, which passes; two parameters (one that moves the rate loop, one that
    // no equation reads) keep it short.
    check(
        "sensitivity",
        &[
            "sensitivity",
            "--plant",
            "ideal",
            "--only",
            "motor.torque_constant_n_m_per_a,motor.continuous_power_kw",
        ],
    );
}

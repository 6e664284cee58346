//! The example pass shipped in `examples/` (an hour of a real track, the offset table in mm,
//! a feed change to feed 3 half-way) runs and passes, and its inputs are in the provenance.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn the_example_profile_and_table_run_and_pass() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = std::env::temp_dir().join(format!("srp-example-{}", std::process::id()));
    let r = Command::new(env!("CARGO_BIN_EXE_srp"))
        .arg("track")
        // The example table is the article's focus curve: it is the truth of the ideal plant.
        // On the realistic plant a table comes from its survey (`hal-mock/src/survey.rs`);
        // a table from elsewhere is off by the structure's sag (about 0.5 mm), as on an antenna.
        .args(["--plant", "ideal"])
        .arg("--profile")
        .arg(root.join("examples/elevation_profile.csv"))
        .arg("--table")
        .arg(root.join("examples/offset_table.csv"))
        .args([
            "--feed-change-at",
            "1800",
            "--feed-target",
            "3",
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("srp runs");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&r.stdout).expect("JSON");
    assert_eq!(doc["passed"], true);
    let run = &doc["runs"][0];
    assert_eq!(run["user_table"], true);
    assert_eq!(run["feed_target"], 3);
    assert!(run["sim_duration_s"].as_f64().unwrap() > 3600.0);
    let inputs: Vec<&str> = doc["provenance"]["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|i| i["option"].as_str())
        .collect();
    assert_eq!(
        inputs,
        [
            "--params",
            "--assembly",
            "--settings",
            "--profile",
            "--table"
        ]
    );
    // The run folder holds what the document lists, and a second run with --no-plots leaves
    // no plot of the first behind.
    for f in doc["files"].as_array().unwrap() {
        assert!(out.join(f.as_str().unwrap()).is_file(), "{f}");
    }
    let r = Command::new(env!("CARGO_BIN_EXE_srp"))
        .args(["track", "--no-plots", "--quiet", "--out"])
        .arg(&out)
        .output()
        .expect("srp runs");
    assert!(r.status.success());
    assert!(r.stdout.is_empty(), "--quiet prints nothing when all pass");
    let pngs = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "png"))
        })
        .count();
    assert_eq!(pngs, 0, "old plots left behind");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_bad_profile_names_the_option_and_the_line() {
    let dir = std::env::temp_dir().join(format!("srp-badprofile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("p.csv");
    std::fs::write(&f, "t_s,elevation_deg\n0,10\n10,15\n").unwrap();
    let r = Command::new(env!("CARGO_BIN_EXE_srp"))
        .arg("track")
        // The example table is the article's focus curve: it is the truth of the ideal plant.
        // On the realistic plant a table comes from its survey (`hal-mock/src/survey.rs`);
        // a table from elsewhere is off by the structure's sag (about 0.5 mm), as on an antenna.
        .args(["--plant", "ideal"])
        .arg("--profile")
        .arg(&f)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .expect("srp runs");
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("--profile") && err.contains("line 3"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

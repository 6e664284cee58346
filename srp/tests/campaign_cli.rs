//! `srp campaign` as a user runs it: the summary's keys, the verdict's exit code, and shards
//! that merge into exactly the unsharded campaign (or are refused, naming the file).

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
    let d = std::env::temp_dir().join(format!("srp-campaign-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn summary(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("JSON")
}

/// The campaign's run with the timing (which differs from run to run) taken out.
fn without_timing(doc: &Value) -> Value {
    let mut run = doc["runs"][0].clone();
    for k in ["wall_s", "realtime_factor", "cpu_s", "realtime_factor_cpu"] {
        run.as_object_mut().expect("an object").remove(k);
    }
    run
}

#[test]
fn a_sharded_campaign_merged_is_the_unsharded_one() {
    let whole = temp_dir("whole");
    let parts = temp_dir("parts");
    let merged = temp_dir("merged");
    let base = ["campaign", "--runs", "3", "--seed", "5"];
    // Realistic (the default): the verdict fails today (Table 1 on the true focus), exit 1.
    let r = srp(&[&base[..], &["--json"]].concat(), &whole);
    assert_eq!(
        r.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let doc: Value = serde_json::from_slice(&r.stdout).expect("JSON on stdout");
    assert_eq!(doc["command"], "campaign");
    let run = &doc["runs"][0];
    assert_eq!(run["runs"], 3);
    assert_eq!(run["seed"], 5);
    assert_eq!(run["passed"], false);
    assert!(run["runs_passed"].is_u64() && run["spurious_trips"].is_u64());
    for m in [
        "focus_error_true_max_m",
        "servo_error_max_m",
        "motor_starts_per_hour",
        "peak_current_a",
        "feed_settle_s",
    ] {
        for p in ["p50", "p90", "p99", "max"] {
            assert!(run["percentiles"][m][p].is_number(), "{m} {p}");
        }
    }
    let csv = std::fs::read_to_string(whole.join("runs.csv")).expect("runs.csv");
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(
        csv.lines().nth(1).is_some_and(|l| l.starts_with("0,5,")),
        "{csv}"
    );

    // Two shards (runs 0, 2 and run 1), then the merge.
    for k in ["1/2", "2/2"] {
        let r = srp(&[&base[..], &["--shard", k]].concat(), &parts);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    let p1 = parts.join("part-1-of-2.json");
    let p2 = parts.join("part-2-of-2.json");
    let merge = |files: &[&Path], out: &Path| -> Output {
        Command::new(env!("CARGO_BIN_EXE_srp"))
            .args(["campaign", "merge"])
            .args(files)
            .arg("--out")
            .arg(out)
            .output()
            .expect("srp runs")
    };
    let r = merge(&[&p2, &p1], &merged);
    assert_eq!(
        r.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let (a, b) = (summary(&whole), summary(&merged));
    assert_eq!(without_timing(&a), without_timing(&b));
    for k in [
        "seed",
        "inputs",
        "impairments",
        "options",
        "params_not_used",
    ] {
        assert_eq!(a["provenance"][k], b["provenance"][k], "provenance.{k}");
    }
    assert_eq!(a["files"], b["files"]);
    for f in a["files"].as_array().expect("files") {
        let f = f.as_str().expect("a name");
        if f != "summary.json" {
            let same = std::fs::read(whole.join(f)).ok() == std::fs::read(merged.join(f)).ok();
            assert!(
                same,
                "{f} differs between the unsharded and the merged campaign"
            );
        }
    }

    // Refused, naming the file: a part twice, a part missing, a part of another seed.
    let r = merge(&[&p1, &p2, &p1], &merged);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("part-1-of-2.json") && err.contains("also in"),
        "{err}"
    );
    let r = merge(&[&p1], &merged);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("missing") && err.contains("run 1"), "{err}");
    let mut other: Value =
        serde_json::from_str(&std::fs::read_to_string(&p2).expect("part")).expect("JSON");
    other["seed"] = 6.into();
    let p3 = parts.join("other-seed.json");
    std::fs::write(&p3, other.to_string()).expect("written");
    let r = merge(&[&p1, &p3], &merged);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("other-seed.json") && err.contains("seed 6"),
        "{err}"
    );
    std::fs::write(&p3, "{}").expect("written");
    let r = merge(&[&p3], &merged);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("PARTS") && err.contains("other-seed.json"),
        "{err}"
    );
    for d in [whole, parts, merged] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn the_ideal_plant_passes_and_bad_input_is_named() {
    let out = temp_dir("ideal");
    let r = srp(
        &["campaign", "--plant", "ideal", "--runs", "2", "--no-plots"],
        &out,
    );
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stdout));
    let doc = summary(&out);
    assert_eq!(doc["runs"][0]["passed"], true);
    assert_eq!(doc["runs"][0]["spurious_trips"], 0);
    // No tolerances, no noise: every run the same pass.
    let focus = &doc["runs"][0]["percentiles"]["focus_error_true_max_m"];
    assert_eq!(focus["p50"], focus["max"]);
    // A seed whose last run is past 2^53 (runs.csv's exact integers): bad input, nothing run.
    let r = srp(
        &["campaign", "--runs", "2", "--seed", "9007199254740992"],
        &temp_dir("seed"),
    );
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("--seed"), "{err}");
    let r = srp(&["campaign", "--shard", "3/2"], &temp_dir("shard"));
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("--shard"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

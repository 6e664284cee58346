//! Every numeric option, fed an out-of-range, negative, zero, huge, NaN and non-numeric value:
//! exit 2, the option named in the message, nothing run. The list of options comes from the
//! command definition itself, so a new option without bounds fails here.

use std::collections::BTreeMap;
use std::process::Command;

/// Values that are *valid* for an option, by class, with the reason (everything else must be
/// refused).
fn valid_classes(option: &str) -> &'static [&'static str] {
    match option {
        // A seed of 0 is a seed; the link impairments and latency may be 0 (a clean link).
        "seed" => &["zero"],
        "bit-error-rate" | "frame-loss" | "latency-ms" => &["zero"],
        // A step may go down (negative): within the travel, at least 1 nm in size.
        "size" => &["negative"],
        // The feed change may come at the start.
        "feed-change-at" => &["zero"],
        // An antenna may be measured at the horizon.
        "elevation" => &["zero"],
        // A soak may run without faults.
        "faults" => &["zero"],
        _ => &[],
    }
}

fn out_of_range(sub: &str, option: &str) -> &'static str {
    match (sub, option) {
        ("step", "duration") => return "601",
        ("step", "size") => return "0.2",
        _ => {}
    }
    match option {
        "seed" => "18446744073709551616",
        "decimate" => "100001",
        "bit-error-rate" | "frame-loss" => "1.5",
        "latency-ms" => "1001",
        "duration" => "10",
        "size" => "0.5",
        "grid" => "0.05",
        "time" => "100001",
        "feed-change-at" => "90000",
        "feed-target" => "4",
        "answer-timeout-s" => "3601",
        _ => "1e9",
    }
}

#[test]
fn every_numeric_option_refuses_bad_values_naming_itself() {
    let cmd = srp::cli::command();
    let mut tested: BTreeMap<String, usize> = BTreeMap::new();
    let srp = env!("CARGO_BIN_EXE_srp");
    let out = std::env::temp_dir().join(format!("srp-options-{}", std::process::id()));
    for sub in cmd.get_subcommands() {
        for arg in sub.get_arguments() {
            let Some(long) = arg.get_long() else { continue };
            let takes_value = arg.get_action().takes_values();
            let names = arg
                .get_value_names()
                .map(|v| v.iter().map(|s| s.to_string()).collect::<Vec<_>>())
                .unwrap_or_default();
            let non_numeric = names
                .iter()
                .any(|n| n == "FILE" || n == "DIR" || n == "PROGRAM");
            if !takes_value || non_numeric || arg.is_positional() {
                continue;
            }
            let classes = [
                ("out-of-range", out_of_range(sub.get_name(), long)),
                ("negative", "-1"),
                ("zero", "0"),
                ("huge", "1e300"),
                ("nan", "NaN"),
                ("non-numeric", "abc"),
            ];
            for (class, value) in classes {
                if valid_classes(long).contains(&class) {
                    continue;
                }
                let mut c = Command::new(srp);
                c.arg(sub.get_name());
                if sub.get_name() == "step" && long != "size" {
                    c.args(["--size", "0.0001"]);
                }
                c.arg(format!("--{long}")).arg(value);
                if sub.get_name() != "step" && sub.get_name() != "paper" {
                    c.arg("--out").arg(&out);
                }
                let r = c.output().expect("srp runs");
                let err = String::from_utf8_lossy(&r.stderr);
                assert_eq!(
                    r.status.code(),
                    Some(2),
                    "srp {} --{long} {value} ({class}): {err}",
                    sub.get_name()
                );
                assert!(
                    err.contains(&format!("--{long}")),
                    "srp {} --{long} {value} ({class}) does not name the option: {err}",
                    sub.get_name()
                );
                *tested
                    .entry(format!("{} --{long}", sub.get_name()))
                    .or_default() += 1;
            }
        }
    }
    assert!(!out.exists(), "a refused option must write nothing");
    // The options of the issue, at least, are all there.
    for must in [
        "step --size",
        "step --grid",
        "step --duration",
        "track --duration",
        "track --frame-loss",
        "track --latency-ms",
        "track --bit-error-rate",
        "track --seed",
        "track --decimate",
        "track --feed-change-at",
        "track --feed-target",
        "scenarios --duration",
        "sweep --amplitude-vpp",
        "sweep --elevation",
        "sweep --f-max",
        "sweep --min-coherence",
        "sweep --friction",
        "campaign --runs",
        "campaign --shard",
        "campaign --duration",
        "sensitivity --variation",
        "sensitivity --only",
        "sensitivity --duration",
    ] {
        assert!(tested.contains_key(must), "{must} not tested: {tested:?}");
    }
}

#[test]
fn a_missing_or_unwritable_folder_is_an_io_error_naming_the_option() {
    let srp = env!("CARGO_BIN_EXE_srp");
    let r = Command::new(srp)
        .args(["track", "--no-plots", "--out", "/proc/srp-cannot-be-here"])
        .output()
        .expect("srp runs");
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(3), "{err}");
    assert!(err.contains("--out"), "{err}");
    // An --out that is a file is bad input.
    let file = std::env::temp_dir().join(format!("srp-out-file-{}", std::process::id()));
    std::fs::write(&file, "x").unwrap();
    let r = Command::new(srp)
        .args(["track", "--out"])
        .arg(&file)
        .output()
        .expect("srp runs");
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("--out") && err.contains("is a file"), "{err}");
    let _ = std::fs::remove_file(&file);
}

#[test]
fn help_documents_the_exit_codes() {
    let r = Command::new(env!("CARGO_BIN_EXE_srp"))
        .args(["track", "--help"])
        .output()
        .expect("srp runs");
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success());
    for code in [
        "0  every check passed",
        "1  a check failed",
        "2  bad input",
        "3  I/O",
    ] {
        assert!(out.contains(code), "{out}");
    }
}

//! The one JSON shape of every command (`--json` on stdout, `summary.json` in the run folder):
//!
//! ```json
//! { "command": "track", "passed": true,
//!   "totals": { "runs": 1, "runs_failed": 0, "checks": 11, "checks_failed": 0 },
//!   "runs": [ { "scenario": "track", "passed": true, "checks": [ { "name": "…",
//!       "passed": true, "value": 2.5e-5, "limit": 5e-5, "operator": "<=", "unit": "m",
//!       "why": null } ], "…figures…": 0 } ],
//!   "provenance": { "srp_version": "0.1.0", "git_commit": "…", "command_line": ["…"],
//!       "started_utc": "…", "seed": 1, "inputs": [ { "option": "--params", "path": null,
//!       "builtin": "plant-sim/params/article.toml", "sha256": "…" } ],
//!       "impairments": { … }, "params_not_used": [ … ] },
//!   "files": [ "track.csv", "…", "summary.json" ] }
//! ```
//!
//! A run is an [`Outcome`](hal_mock::scenario::Outcome)'s summary, or for the analysis
//! commands (`paper`, `step`) the same frame around their figures with no checks.

use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};
use sha2::{Digest, Sha256};

/// One input of a run: a file the user gave, or the built-in one used in its place.
/// (Read back from a campaign part file, so that a merge keeps the shards' provenance.)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Input {
    /// The option (`--params`, `--assembly`, `--profile`, `--table`).
    pub option: String,
    /// The file given (`None`: the built-in one).
    pub path: Option<String>,
    /// The built-in file used instead (`None` when a file was given).
    pub builtin: Option<String>,
    /// SHA-256 of the bytes read, hex.
    pub sha256: String,
}

impl Input {
    /// An input read from `path` with content `bytes`.
    pub fn file(option: &'static str, path: &std::path::Path, bytes: &[u8]) -> Self {
        Self {
            option: option.to_string(),
            path: Some(path.display().to_string()),
            builtin: None,
            sha256: sha256_hex(bytes),
        }
    }

    /// The built-in `name` with content `text`, used for `option`.
    pub fn builtin(option: &'static str, name: &'static str, text: &str) -> Self {
        Self {
            option: option.to_string(),
            path: None,
            builtin: Some(name.to_string()),
            sha256: sha256_hex(text.as_bytes()),
        }
    }
}

/// SHA-256 of `bytes` in lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Where a result came from: enough to run it again and to know it is the same.
#[derive(Clone, Debug, Default)]
pub struct Provenance {
    /// Seed of the link impairments and the plant's noise (`None`: the command has none).
    pub seed: Option<u64>,
    /// Every input file, given or built in.
    pub inputs: Vec<Input>,
    /// Link impairments and other deliberate deviations (`None`: the command has none).
    pub impairments: Option<Value>,
    /// `--params` entries the command does not read (see [`crate::params_use`]).
    pub params_not_used: Vec<Value>,
    /// The options that shaped the result (durations, feed change, CSV decimation).
    pub options: Value,
}

/// The git commit srp was built from (`None` if unknown), `-dirty` if the tree had changes.
pub fn git_commit() -> Option<&'static str> {
    let c = env!("SRP_GIT_COMMIT");
    (!c.is_empty()).then_some(c)
}

/// UTC time now as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// A command's result document.
#[derive(Clone, Debug)]
pub struct Document {
    /// The subcommand (`track`, `scenarios`, …).
    pub command: String,
    /// One entry per run (an outcome's summary, or an analysis' figures).
    pub runs: Vec<Value>,
    /// Where it came from.
    pub provenance: Provenance,
    /// The files written, relative to the run folder (filled by the writer).
    pub files: Vec<String>,
}

/// An analysis run (no checks): `name`, `passed: true`, zero totals, and `figures` merged in.
pub fn analysis_run(name: &str, figures: Value) -> Value {
    let mut m = Map::new();
    m.insert("scenario".into(), name.into());
    m.insert("passed".into(), true.into());
    m.insert("totals".into(), json!({"checks": 0, "checks_failed": 0}));
    m.insert("checks".into(), Value::Array(Vec::new()));
    if let Value::Object(f) = figures {
        m.extend(f);
    }
    Value::Object(m)
}

impl Document {
    /// A document of `runs` for `command`.
    pub fn new(command: &str, runs: Vec<Value>, provenance: Provenance) -> Self {
        Self {
            command: command.to_string(),
            runs,
            provenance,
            files: Vec::new(),
        }
    }

    /// Every run passed.
    pub fn passed(&self) -> bool {
        self.runs.iter().all(|r| r["passed"] == true)
    }

    /// The document as JSON.
    pub fn to_json(&self) -> Value {
        let count = |key: &str| -> u64 {
            self.runs
                .iter()
                .map(|r| r["totals"][key].as_u64().unwrap_or(0))
                .sum()
        };
        let runs_failed = self.runs.iter().filter(|r| r["passed"] != true).count();
        let p = &self.provenance;
        json!({
            "command": self.command,
            "passed": self.passed(),
            "totals": {
                "runs": self.runs.len(),
                "runs_failed": runs_failed,
                "checks": count("checks"),
                "checks_failed": count("checks_failed"),
            },
            "runs": self.runs,
            "provenance": {
                "srp_version": env!("CARGO_PKG_VERSION"),
                "git_commit": git_commit(),
                "command_line": std::env::args().collect::<Vec<_>>(),
                "started_utc": utc_now(),
                "seed": p.seed,
                "inputs": p.inputs,
                "impairments": p.impairments,
                "params_not_used": p.params_not_used,
                "options": p.options,
            },
            "files": self.files,
        })
    }

    /// The document as pretty JSON text with a final newline.
    pub fn to_text(&self) -> String {
        serde_json::to_string_pretty(&self.to_json()).unwrap_or_default() + "\n"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn totals_add_up_over_runs() {
        let ok = analysis_run("a", json!({"x": 1}));
        let bad = json!({"scenario": "b", "passed": false,
            "totals": {"checks": 3, "checks_failed": 1}});
        let d = Document::new("t", vec![ok, bad], Provenance::default());
        let v = d.to_json();
        assert_eq!(v["passed"], false);
        assert_eq!(v["totals"]["runs_failed"], 1);
        assert_eq!(v["totals"]["checks"], 3);
        assert_eq!(v["runs"][0]["x"], 1);
        assert_eq!(v["provenance"]["srp_version"], env!("CARGO_PKG_VERSION"));
        assert_eq!(sha256_hex(b"abc").len(), 64);
        assert!(sha256_hex(b"abc").starts_with("ba7816bf"));
        assert_eq!(utc_now().len(), 20);
    }
}

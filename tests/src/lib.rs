//! Shared helpers of the closed-loop integration tests in `tests/tests/`.

use hal_mock::scenario::Outcome;

/// Panics with every failed check (name, value, limit) unless the outcome passed; prints the
/// summary either way so `cargo test -- --nocapture` shows the figures.
pub fn assert_passed(o: &Outcome) {
    println!(
        "{}",
        serde_json::to_string_pretty(&o.summary()).unwrap_or_default()
    );
    let failed: Vec<String> = o
        .failures()
        .iter()
        .map(|c| format!("{}: {} (limit {})", c.name, c.value, c.limit))
        .collect();
    assert!(
        o.passed,
        "{} failed:\n  {}",
        o.scenario,
        failed.join("\n  ")
    );
}

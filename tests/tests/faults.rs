//! One scenario per injected fault.

use hal_mock::scenario::faults::{cases, limit_switch_failed_open, run_case};
use hal_mock::scenario::Options;
use srp_tests::assert_passed;

#[test]
fn every_fault_trips_safely_and_work_resumes_after_acknowledge() {
    let opts = Options::default();
    let mut failed = Vec::new();
    for c in cases() {
        let o = run_case(&opts, &c).expect("fault scenario runs");
        if !o.passed {
            failed.push(o);
        }
    }
    for o in &failed {
        for c in o.failures() {
            println!(
                "{}: {}: {} (limit {})",
                o.scenario, c.name, c.value, c.limit
            );
        }
    }
    assert!(failed.is_empty(), "{} fault scenarios failed", failed.len());
}

#[test]
fn failed_open_limit_switch_is_covered_by_the_soft_limit() {
    let o = limit_switch_failed_open(&Options::default()).expect("runs");
    assert_passed(&o);
}

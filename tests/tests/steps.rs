//! The article's four steps per axis with the firmware in the loop, and the single-jack check
//! against plant-sim's own analysis of the same chain.

use hal_mock::scenario::manual::PoseAxis;
use hal_mock::scenario::steps::{compare_step, steps, AGREEMENT_FRACTION, ARTICLE_STEPS_M};
use hal_mock::scenario::Options;
use srp_tests::assert_passed;

#[test]
fn single_z_jack_step_agrees_with_plant_sim_within_2_percent_at_every_sample() {
    let opts = Options::default();
    for size in ARTICLE_STEPS_M {
        let c = compare_step(&opts, PoseAxis::Z, size).expect("step runs");
        assert_eq!(c.t_s.len(), 201, "4 s of 20 ms samples");
        println!(
            "z {size} m: max |HIL - model| = {:.3e} m ({:.3} % of step) at {:.2} s",
            c.max_diff_m,
            100.0 * c.max_diff_m / size,
            c.max_diff_at_s
        );
        assert!(
            c.max_diff_m <= AGREEMENT_FRACTION * size,
            "z {size} m: {} m > 2 % of step at {} s",
            c.max_diff_m,
            c.max_diff_at_s
        );
        // The comparison is not vacuous: the jack really made the step.
        let last = *c.hil_m.last().unwrap();
        assert!((last - size).abs() < 0.02 * size, "final {last} vs {size}");
    }
}

#[test]
fn article_steps_on_every_axis_pass() {
    let o = steps(&Options::default(), &mut |_| {}).expect("steps run");
    assert_passed(&o);
}

//! The per-scan observer hook sees exactly the images the firmware read and wrote.

use std::cell::RefCell;
use std::rc::Rc;

use firmware::image::{InputImage, OutputImage};
use firmware::protocol::Mode;
use hal_mock::scenario::manual::standing_hil;
use hal_mock::scenario::Options;

#[test]
fn observer_sees_every_scan_and_the_outputs_reach_the_harness() {
    let opts = Options::default();
    let mut hil = standing_hil(&opts, opts.settings, false, 0.0, 2, Mode::Manual).expect("hil");
    let seen: Rc<RefCell<Vec<(InputImage, OutputImage)>>> = Rc::default();
    let s = seen.clone();
    hil.set_observer(Box::new(move |i, o| {
        s.borrow_mut().push((i.clone(), o.clone()))
    }));
    let mut harness_outputs = Vec::new();
    for _ in 0..100 {
        hil.step().expect("step");
        let h = hil.harness.borrow();
        harness_outputs.push((h.dac_words, h.enables, h.brakes_released));
    }
    let seen = seen.borrow();
    assert_eq!(seen.len(), 100);
    for (k, ((i, o), (dac, en, br))) in seen.iter().zip(&harness_outputs).enumerate() {
        // Input images are 20 ms apart on the board clock.
        if k > 0 {
            assert_eq!(i.now_us.wrapping_sub(seen[k - 1].0.now_us), 20_000);
        }
        assert_eq!(
            (&o.dac_words, o.enables.bits(), o.brakes_released.bits()),
            (dac, *en, *br),
            "scan {k}"
        );
    }
    // The controller came up: drives enabled and the SRC's frames arrived.
    assert!(!seen.last().unwrap().1.enables.is_empty());
    assert!(seen.iter().any(|(i, _)| !i.src_rx.is_empty()));
    assert!(seen.iter().any(|(i, _)| !i.asc_rx.is_empty()));
}

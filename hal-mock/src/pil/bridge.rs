//! The virtual cabinet's devices as frames: what the target's board reads, and where what it
//! wrote goes.
//!
//! [`sample`] performs on the host's devices the reads `Cabinet::scan` makes at the start of a
//! scan (the ADC's read-all transaction, every input pin, draining both links) and packs the
//! answers into the scan's [`Inputs`]; [`apply`] performs the writes the target's scan made
//! (each DAC transaction's bytes, every output pin written, the bytes sent to the SRC, the
//! watchdog feeds). The devices are the same objects the HIL's cabinet uses, wired to the same
//! harness and links, so the plant, the SRC and the antenna servo controller see a PIL scan
//! exactly as they see a HIL one.

use board_pil::frame::{inputs_of, outputs_of, Inputs, Outputs, ADC_BYTES};
use firmware::hal::{serial, InputPin, Operation, OutputPin, SpiDevice, Watchdog};
use firmware::image::{ADC_CMD_READ_ALL, LINK_BYTES};

use crate::hil::VirtualCabinet;

/// The device words of scan `scan`, read from `cabinet`'s devices now.
pub fn sample(cabinet: &mut VirtualCabinet, scan: u32) -> Inputs {
    let mut inputs = Inputs::empty(scan);
    let mut adc = [0u8; ADC_BYTES];
    let read_all = cabinet.adc.transaction(&mut [
        Operation::Write(&[ADC_CMD_READ_ALL]),
        Operation::Read(&mut adc),
    ]);
    inputs.adc = read_all.is_ok().then_some(adc);
    for (i, pin) in inputs_of(&mut cabinet.pins).enumerate() {
        match level(pin) {
            Some(true) => inputs.pin_levels |= 1 << i,
            Some(false) => {}
            None => inputs.pin_errors |= 1 << i,
        }
    }
    drain(&mut cabinet.src, &mut inputs.src_rx);
    drain(&mut cabinet.asc, &mut inputs.asc_rx);
    inputs
}

/// Applies what the target's scan wrote to `cabinet`'s devices.
pub fn apply(cabinet: &mut VirtualCabinet, out: &Outputs) {
    for transaction in &out.dac {
        // The DAC model decides what the bytes mean (it ignores a malformed frame).
        let _ = cabinet.dac.write(transaction);
    }
    for (i, pin) in outputs_of(&mut cabinet.pins).enumerate() {
        let mask = 1u16 << i;
        if out.pins_written & mask != 0 {
            drive(pin, out.pin_levels & mask != 0);
        }
    }
    for &b in &out.src_tx {
        let _ = serial::Write::write(&mut cabinet.src, b);
    }
    let _ = serial::Write::flush(&mut cabinet.src);
    for _ in 0..out.watchdog_feeds {
        cabinet.watchdog.feed();
    }
}

fn level<P: InputPin>(pin: &mut P) -> Option<bool> {
    pin.is_high().ok()
}

fn drive<P: OutputPin>(pin: &mut P, high: bool) {
    let _ = if high { pin.set_high() } else { pin.set_low() };
}

/// What has arrived on `link`, at most [`LINK_BYTES`] (as the cabinet drains it).
fn drain<R: serial::Read<u8>>(link: &mut R, out: &mut heapless::Vec<u8, LINK_BYTES>) {
    while !out.is_full() {
        match link.read() {
            Ok(b) => {
                let _ = out.push(b);
            }
            Err(_) => break,
        }
    }
}

//! An STM32F405 board for the SRDC: the drive cabinet's devices on the chip's peripherals,
//! through `stm32f4xx-hal` 0.23 (embedded-hal 1.0 and embedded-hal-nb 1.0 traits), so
//! `Cabinet::scan` and the image's scan loop run on it unchanged.
//!
//! Part: STM32F405VG (LQFP100: ports A–E, 1 MiB flash, 192 KiB RAM; `memory.x` declares the
//! 128 KiB of SRAM1/2). The same die in LQFP64 is QEMU's `netduinoplus2`, where `.ci/run`
//! boots the image to its banner.
//!
//! # Wiring
//!
//! | signal | peripheral / pins | notes |
//! |---|---|---|
//! | transducer ADC | SPI1: SCK PA5, MISO PA6, MOSI PA7; CS PA4 | mode 0, 1 MHz; read-all transaction of `firmware::image` |
//! | rate DAC | SPI2: SCK PB13, MISO PB14, MOSI PB15; CS PB12 | mode 0, 1 MHz; write-all transaction |
//! | SRC link | USART1: TX PA9, RX PA10 | 115 200 8N1; the start-up banner goes out here |
//! | elevation (ASC) link | USART2: RX PA3 | 115 200 8N1, receive only |
//! | limit switches x, y1, y2, z1 | PE0–PE3, PE4–PE7, PE8–PE11, PE12–PE15 | each `[pre+, pre−, final+, final−]`, pull-down inputs |
//! | limit switches z2, z3, rotation | PD0–PD3, PD4–PD7, PD8–PD11 | as above |
//! | drive ready 0–7 (six jacks, rotation A, B) | PC0–PC7 | pull-down inputs |
//! | e-stop loop, rotation home | PD12, PD13 | pull-down inputs |
//! | drive enables 0–7 | PB0, PB1, PB4–PB9 | push-pull outputs, low at reset |
//! | brake releases 0–7 | PB10, PB11, PC8–PC12, PD14 | push-pull outputs, low at reset |
//! | watchdog | IWDG (LSI) | the controller's `timeouts.watchdog_us`, 100 ms by default |
//! | scan tick and clock | SysTick on the core clock | 20 ms tick, microseconds from the counter |
//! | SPI device delays | TIM5 (ADC), TIM2 (DAC) | `embedded-hal-bus` devices need one; the cabinet asks for none |
//! | debug | SWD: PA13, PA14 | probe-rs |
//!
//! Inputs use the chip's pull-downs: the normally closed loops (limits, e-stop, drive ready)
//! arrive through opto-couplers that drive the pin high while the loop is closed, so a broken
//! wire or a missing field supply reads as tripped. The enable and brake-release lines need
//! pull-downs on the board as well, so that a processor in reset (pins floating) leaves every
//! drive off and every brake set; the image drives them low before anything else.
//!
//! # Clock
//!
//! The 16 MHz internal HSI oscillator, no PLL (±1 % at 25 °C): the clock tree as reset leaves
//! it, taken with `RCC.constrain()`. A crystal and the PLL (168 MHz) would need
//! `RCC.freeze(Config)`, whose PLL search in stm32f4xx-hal 0.23 keeps panic paths (divisions by
//! computed values, `unwrap`) that the optimiser cannot remove, so the image would not link
//! with panic-never; QEMU, which does not emulate the RCC, would also hang polling a ready flag
//! that never sets. At 16 MHz the scan's 4,000-7,000 instructions take well under 1 ms and its
//! two SPI transfers at 1 MHz (22 and 17 bytes) 0.3 ms of the 20 ms period; the ±1 % of the
//! period is within what the controller's timing checks allow (a gap beyond the watchdog time,
//! a scan longer than the period), and the elevation estimate stamps the samples and the scans
//! with this one clock.
//!
//! # Flashing
//!
//! `cargo run -p srdc --target thumbv7em-none-eabihf --release --no-default-features
//! --features stm32f4` with the runner `probe-rs run --chip STM32F405VGTx` (see the README);
//! not tried here: there is no board on this machine.
#![no_std]

#[cfg(target_os = "none")]
mod target;

#[cfg(target_os = "none")]
pub use target::{halt, take, Board, Devices, Hooks};

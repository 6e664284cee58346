//! SRDC controller firmware for the 70-m antenna subreflector positioner.
//!
//! A PLC-style cyclic executive: every 20 ms one [`scan`](crate) reads the input image, decides
//! everything, and writes the output image. All hardware sits behind the traits of [`hal`]
//! (embedded-hal 1.0 plus two small traits of our own), so the same code runs on the host, in the
//! hardware-in-the-loop tests and on the Cortex-M target.
//!
//! `#![no_std]`, no heap, no `unsafe`, no panics: the crate denies the clippy lints that would let
//! one in, and the target binary links with a panic handler that cannot link if a panic path
//! remains.
#![no_std]
#![forbid(unsafe_code)]
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::unreachable,
    clippy::todo,
    clippy::unimplemented
)]
#![cfg_attr(
    test,
    allow(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]

pub mod brake;
pub mod cabinet;
pub mod controller;
pub mod deadband;
pub mod elevation;
pub mod hal;
pub mod image;
pub mod interlocks;
pub mod kinematics;
pub mod log;
pub mod mode;
pub mod position_loop;
pub mod protocol;
pub mod replay;
pub mod rotation;
pub mod settings;
pub mod stats;
pub mod table;
pub mod units;

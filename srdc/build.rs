//! Links the images with the memory map of the board they are built for (`boards/<board>/
//! memory.x`, where cortex-m-rt's `link.x` looks for `memory.x`), for target builds only.

use std::{env, fs, path::PathBuf};

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("none") {
        return;
    }
    let board = match (
        env::var_os("CARGO_FEATURE_PIL").is_some(),
        env::var_os("CARGO_FEATURE_STM32F4").is_some(),
    ) {
        (true, false) => "pil",
        (false, true) => "stm32f4",
        _ => panic!("build srdc for exactly one board: feature `pil` or `stm32f4`"),
    };
    let map = PathBuf::from("..")
        .join("boards")
        .join(board)
        .join("memory.x");
    println!("cargo:rerun-if-changed={}", map.display());
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy(&map, out.join("memory.x")).expect("copy the board's memory.x into OUT_DIR");
    println!("cargo:rustc-link-search={}", out.display());
}

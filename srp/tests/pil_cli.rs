//! `srp pil` as a user runs it with a bad option: the key named, exit 2, no emulator started.
//! (The pass itself runs in `scripts/pil.sh` and `tests/tests/pil.rs`: it needs the image.)

use std::process::Command;

#[test]
fn bad_options_name_the_key_and_exit_2() {
    let elf = std::env::current_exe().expect("this test's own path, an existing file");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["pil".into(), "--elf".into(), "/nonexistent/srdc".into()],
            "--elf",
        ),
        (
            vec![
                "pil".into(),
                "--elf".into(),
                elf.display().to_string(),
                "--answer-timeout-s".into(),
                "0".into(),
            ],
            "--answer-timeout-s",
        ),
    ];
    for (args, key) in cases {
        let r = Command::new(env!("CARGO_BIN_EXE_srp"))
            .args(&args)
            .output()
            .expect("srp runs");
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(key), "{args:?}: {err} does not name {key}");
    }
}

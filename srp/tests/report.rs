//! `srp report` turns a run folder into one self-contained HTML page, and a headless Chromium
//! renders it with every embedded plot decoded. Without Chromium on the machine the browser
//! part is skipped with a note, unless `SRP_REQUIRE_CHROMIUM` is set (as
//! `scripts/check-report.sh` does after installing Debian's `chromium`).

use std::path::Path;
use std::process::Command;

fn chromium() -> Option<&'static str> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .into_iter()
        .find(|p| Path::new(p).is_file())
}

#[test]
fn report_is_one_self_contained_page_that_chromium_renders() {
    let dir = std::env::temp_dir().join(format!("srp-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let srp = env!("CARGO_BIN_EXE_srp");
    let r = Command::new(srp)
        .args(["track", "--quiet", "--out"])
        .arg(&dir)
        .output()
        .expect("srp runs");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let r = Command::new(srp)
        .arg("report")
        .arg(&dir)
        .output()
        .expect("srp runs");
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let page = dir.join("report.html");
    let html = std::fs::read_to_string(&page).expect("report.html");
    assert_eq!(
        html.matches("data:image/png;base64,").count(),
        5,
        "five track plots (focus against the table, true focus, elevation, jacks, rotation)"
    );
    assert!(
        !html.contains("src=\"http") && !html.contains("href=\"http"),
        "no outside resource"
    );
    assert!(html.contains("focus error y, max (Table 1)") && html.contains("≤ 50 µm"));
    assert!(html.contains("sha256"));
    // The next run in the folder removes the page with the rest of the old run.
    let listed = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(listed.contains("\"report.html\""));

    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("SRP_REQUIRE_CHROMIUM").is_none(),
            "SRP_REQUIRE_CHROMIUM is set but no chromium is installed"
        );
        eprintln!("note: no chromium here; the browser check of the report was skipped");
        return;
    };
    let profile = dir.join("chromium-profile");
    let flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--virtual-time-budget=5000",
    ];
    let dom = Command::new(browser)
        .args(flags)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(
        dom.contains("data-images-ok=\"5/5\""),
        "chromium did not decode every plot: {}",
        dom.chars().take(300).collect::<String>()
    );
    let shot = dir.join("report.png");
    let r = Command::new(browser)
        .args(flags)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--window-size=1280,2400")
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    assert!(shot.is_file(), "{}", String::from_utf8_lossy(&r.stderr));
    if let Some(keep) = std::env::var_os("SRP_REPORT_SCREENSHOT") {
        let _ = std::fs::copy(&shot, keep);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

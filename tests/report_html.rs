//! report.html in a real browser: headless Chromium (installed by scripts/setup.sh) loads the
//! page of a real sweep from disk, with the network off, and we check that it loaded, that
//! every figure is in the page, and that the screenshot is not blank.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn sweep(spec: &str, out: &Path) {
    let status = Command::new(env!("CARGO_BIN_EXE_srl-sweep"))
        .args(["run", spec, "--out"])
        .arg(out)
        .arg("--quiet")
        .status()
        .unwrap();
    assert!(status.success());
}

fn figures(dir: &Path) -> usize {
    std::fs::read_dir(dir.join("figures")).unwrap().count()
}

#[test]
fn the_page_is_self_contained_and_holds_every_figure() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sf");
    sweep(
        repo("sweeps/supervisor_fraction.toml").to_str().unwrap(),
        &out,
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert_eq!(html.matches("<svg").count(), figures(&out));
    assert_eq!(
        html.matches("<figure>").count(),
        md.matches("](figures/").count()
    );
    // Nothing is fetched: no scripts, no stylesheets or images by URL.
    for needle in ["<script", "<link", "src=\"http", "href=\"http", "<img"] {
        assert!(!html.contains(needle), "report.html contains {needle}");
    }
    // Every section of report.md has its entry in the table of contents.
    let sections = md
        .lines()
        .filter(|l| l.starts_with("## ") || l.starts_with("### "))
        .count();
    let nav = &html[html.find("<nav>").unwrap()..html.find("</nav>").unwrap()];
    assert_eq!(nav.matches("<li").count(), sections);
    for heading in md
        .lines()
        .filter(|l| l.starts_with("## ") && !l.contains('`'))
    {
        let text = heading.trim_start_matches("## ");
        assert!(nav.contains(&format!(">{text}</a></li>")), "{text}");
    }
}

#[test]
fn chromium_renders_the_page_with_its_figures() {
    let chromium = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|c| Command::new(c).arg("--version").output().is_ok());
    let Some(chromium) = chromium else {
        match std::fs::read_to_string(repo("target/setup-skipped/chromium")) {
            Ok(reason) => {
                eprintln!(
                    "SKIPPED: Chromium could not be installed: {}",
                    reason.trim()
                );
                return;
            }
            Err(_) => {
                panic!("Chromium is not installed: run scripts/setup.sh first (README, Setup)")
            }
        }
    };
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("smoke");
    sweep(repo("sweeps/smoke.toml").to_str().unwrap(), &out);
    let page = format!("file://{}", out.join("report.html").display());
    let flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--no-first-run",
        "--disable-extensions",
        "--window-size=1200,3000",
    ];
    let profile = format!("--user-data-dir={}", tmp.path().join("profile").display());
    let dom = Command::new(chromium)
        .args(flags)
        .arg(&profile)
        .arg("--dump-dom")
        .arg(&page)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&dom.stderr);
    assert!(dom.status.success(), "{stderr}");
    assert!(!stderr.contains("Page load failed"), "{stderr}");
    let dom = String::from_utf8_lossy(&dom.stdout);
    // The browser parsed every inline SVG as SVG, with its drawing inside.
    assert_eq!(dom.matches("<svg").count(), figures(&out), "{dom:.2000}");
    assert!(dom.matches("<polyline").count() + dom.matches("<path").count() > 0);
    assert!(dom.contains("<nav>"));

    let png = tmp.path().join("report.png");
    let shot = Command::new(chromium)
        .args(flags)
        .arg(&profile)
        .arg(format!("--screenshot={}", png.display()))
        .arg(&page)
        .output()
        .unwrap();
    assert!(
        shot.status.success(),
        "{}",
        String::from_utf8_lossy(&shot.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    // A blank 1200 × 3000 page compresses to a few kilobytes; text and figures do not.
    assert!(
        bytes.len() > 60_000,
        "screenshot only {} bytes",
        bytes.len()
    );
}

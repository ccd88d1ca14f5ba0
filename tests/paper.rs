//! The committed paper reproduction (reports/paper/) is what srl computes: the grid sweep is run
//! again from its committed spec and compared byte for byte; the balance report is rebuilt from
//! its committed runs and compared.

mod common;

use std::path::{Path, PathBuf};

use common::Run;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn srl(args: &[&std::ffi::OsStr]) {
    common::srl().args(args).assert().success();
}

fn same(committed: &Path, fresh: &Path, files: &[&str]) {
    let mut files: Vec<String> = files.iter().map(|s| s.to_string()).collect();
    for e in std::fs::read_dir(committed.join("figures")).unwrap() {
        files.push(format!(
            "figures/{}",
            e.unwrap().file_name().to_string_lossy()
        ));
    }
    for f in &files {
        assert_eq!(
            std::fs::read(committed.join(f)).unwrap(),
            std::fs::read(fresh.join(f)).unwrap_or_default(),
            "{f} of {} is not what srl computes now",
            committed.display()
        );
    }
    let fresh_figures = std::fs::read_dir(fresh.join("figures")).unwrap().count();
    assert_eq!(
        fresh_figures,
        files.iter().filter(|f| f.starts_with("figures/")).count()
    );
}

const REPORT: [&str; 7] = [
    "summary.csv",
    "summary_long.csv",
    "comparisons.csv",
    "report.md",
    "report.json",
    "report.html",
    "spec.toml",
];

#[test]
fn the_committed_grid_reproduction_is_regenerated_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("grid");
    srl(&[
        "run".as_ref(),
        repo("sweeps/paper-grid.toml").as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--quiet".as_ref(),
    ]);
    let mut files = vec!["runs.csv", "curves.csv"];
    files.extend(REPORT);
    same(&repo("reports/paper/grid"), &out, &files);
}

#[test]
fn the_committed_balance_report_is_rebuilt_from_its_committed_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("balance");
    std::fs::create_dir_all(&out).unwrap();
    let committed = repo("reports/paper/balance");
    for f in [
        "spec.toml",
        "runs.csv",
        "curves.csv",
        "impulse.csv",
        ".srl-files",
    ] {
        std::fs::copy(committed.join(f), out.join(f)).unwrap();
    }
    srl(&["report".as_ref(), out.as_os_str()]);
    same(&committed, &out, &REPORT);
}

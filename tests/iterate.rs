//! Iterating on sweeps through the real binary: `compare`, `--draft`, `validate --json`, and
//! the command-line conventions (`--version` everywhere, completions, the man page).

mod common;

use std::path::{Path, PathBuf};

use common::{Run, predicate, srl};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn sweep(out: &Path, extra: &[&str]) {
    srl()
        .arg("run")
        .arg(repo("sweeps/smoke.toml"))
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .assert()
        .success();
}

fn rows(path: &Path) -> Vec<csv::StringRecord> {
    let mut reader = csv::Reader::from_path(path).unwrap();
    reader.records().map(|r| r.unwrap()).collect()
}

/// `srl-sweep compare A B --out OUT`, which must succeed; its compare.csv as the header and the
/// rows.
fn compare(a: &Path, b: &Path, out: &Path) -> (csv::StringRecord, Vec<csv::StringRecord>) {
    srl()
        .arg("compare")
        .arg(a)
        .arg(b)
        .arg("--out")
        .arg(out)
        .assert()
        .success();
    let path = out.join("compare.csv");
    let header = csv::Reader::from_path(&path)
        .unwrap()
        .headers()
        .unwrap()
        .clone();
    (header, rows(&path))
}

/// The position of column `name` in `header`.
fn column(header: &csv::StringRecord, name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn a_sweep_compared_with_itself_differs_by_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    sweep(&a, &[]);
    let out = tmp.path().join("cmp");
    let (header, table) = compare(&a, &a, &out);
    // Two cells × two metrics, all matched.
    assert_eq!(table.len(), 4);
    let col = |name: &str| column(&header, name);
    for r in &table {
        // Identical samples: no difference, P(sooner) exactly ½, log-rank statistic 0.
        assert_eq!(&r[col("delta_rmst")], "0.0");
        assert_eq!(&r[col("delta_median")], "0.0");
        assert_eq!(&r[col("prob_b_sooner")], "0.5");
        assert_eq!(&r[col("logrank_p")], "1.0");
    }
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(md.contains("# srl comparison: smoke (B) against smoke (A)"));
}

#[test]
fn compare_matches_cells_by_parameters_and_says_what_has_no_match() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    sweep(&a, &[]);
    // B: another master seed, and ε = 0.2 instead of 0.1 — no cell matches.
    sweep(&b, &["--set", "agent.epsilon=0.2"]);
    srl()
        .arg("compare")
        .arg(&a)
        .arg(&b)
        .arg("--out")
        .arg(tmp.path().join("x"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("nothing to compare"));
    // A third sweep with a different seed matches cell for cell, with real differences.
    let c = tmp.path().join("c");
    sweep(&c, &["--set", "seed=8"]);
    let (header, table) = compare(&a, &c, &tmp.path().join("ac"));
    assert_eq!(table.len(), 4);
    let delta_rmst = column(&header, "delta_rmst");
    assert!(
        table.iter().any(|r| &r[delta_rmst] != "0.0"),
        "some Δ RMST differs"
    );
    // A comparison is never written over a sweep directory.
    srl()
        .arg("compare")
        .arg(&a)
        .arg(&c)
        .arg("--out")
        .arg(&a)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("a sweep directory"));
}

#[test]
fn a_draft_says_so_and_the_final_report_replaces_it() {
    let tmp = tempfile::tempdir().unwrap();
    let (draft, full) = (tmp.path().join("d"), tmp.path().join("f"));
    sweep(&draft, &["--draft"]);
    sweep(&full, &[]);
    let md = std::fs::read_to_string(draft.join("report.md")).unwrap();
    assert!(md.contains("**DRAFT**: 1000 bootstrap resamples"));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(draft.join("report.json")).unwrap()).unwrap();
    assert!(json.to_string().contains("B = 1000"));
    // `report DIR` without --draft gives exactly the report of a full run.
    srl().arg("report").arg(&draft).assert().success();
    for f in ["report.md", "summary.csv", "comparisons.csv"] {
        assert_eq!(
            std::fs::read(draft.join(f)).unwrap(),
            std::fs::read(full.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn validate_json_counts_the_runs_and_estimates_the_time() {
    let out = srl()
        .args(["validate", "--json"])
        .arg(repo("sweeps/epsilon.toml"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // 5 ε × (baseline + paper waypoints) × 1 000 replicates.
    assert_eq!(v["runs"], 10_000);
    assert_eq!(v["cells"].as_array().unwrap().len(), 10);
    assert!(
        v["master_seed"].is_string(),
        "u64 seeds are strings in JSON"
    );
    assert!(v["estimate"]["calibration_runs"].as_u64().unwrap() >= 1);
    let wall = v["estimate"]["wall_seconds"].as_f64().unwrap();
    assert!(wall > 0.0 && wall.is_finite());
}

#[test]
fn every_subcommand_prints_the_version() {
    for sub in [
        "run", "validate", "report", "compare", "merge", "train", "lq",
    ] {
        srl()
            .args([sub, "--version"])
            .assert()
            .success()
            .stdout(predicate::str::contains(env!("CARGO_PKG_VERSION")));
    }
}

#[test]
fn completions_and_the_man_page_cover_every_subcommand() {
    let bash = srl().args(["completions", "bash"]).output().unwrap();
    assert!(bash.status.success());
    let bash = String::from_utf8(bash.stdout).unwrap();
    let man = srl().arg("man").output().unwrap();
    assert!(man.status.success());
    let man = String::from_utf8(man.stdout).unwrap();
    assert!(man.starts_with(".ie") || man.contains(".TH srl-sweep 1"));
    for sub in [
        "run", "validate", "report", "compare", "merge", "slurm", "status",
    ] {
        assert!(bash.contains(sub), "bash completion lacks {sub}");
        assert!(man.contains(sub), "man page lacks {sub}");
    }
}

#[test]
fn sweeps_with_different_budgets_are_compared_at_the_shorter_one() {
    let tmp = tempfile::tempdir().unwrap();
    let (long, short) = (tmp.path().join("long"), tmp.path().join("short"));
    sweep(&long, &[]);
    sweep(&short, &["--set", "episodes=30"]);
    let (header, table) = compare(&long, &short, &tmp.path().join("cmp"));
    let col = |name: &str| column(&header, name);
    assert_eq!(table.len(), 4);
    for r in &table {
        assert_eq!(&r[col("horizon")], "30.0");
        // The first 30 episodes of a run are the same whatever the budget, so the first optimal
        // path, restricted to 30 episodes, is the same in both sweeps.
        if &r[col("metric")] == "e_find" {
            assert_eq!(&r[col("delta_rmst")], "0.0");
            assert_eq!(&r[col("prob_b_sooner")], "0.5");
        }
    }
}

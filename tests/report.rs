//! Reports through the real binary: the files a sweep ends with, their columns, and
//! byte-identical output for the same runs whatever jobs, shards or reruns.

mod common;

use std::path::{Path, PathBuf};

use common::{Run, predicate, srl};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

const REPORT_FILES: [&str; 6] = [
    "summary.csv",
    "summary_long.csv",
    "comparisons.csv",
    "report.md",
    "report.json",
    "report.html",
];

fn report_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = REPORT_FILES
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
        .collect();
    let mut figures: Vec<PathBuf> = std::fs::read_dir(dir.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    figures.sort();
    for f in figures {
        files.push((
            f.file_name().unwrap().to_string_lossy().to_string(),
            std::fs::read(&f).unwrap(),
        ));
    }
    files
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

#[test]
fn a_sweep_ends_with_its_report_and_the_columns_are_there() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    sweep(&out, &[]);
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let header = summary.lines().next().unwrap();
    for column in [
        "cell_id",
        "epsilon",
        "supervisor_fraction",
        "waypoints",
        "n",
        "n_converged",
        "converged_fraction",
        "converged_fraction_lo",
        "converged_fraction_hi",
        "km_median",
        "km_median_lo",
        "km_median_hi",
        "rmst",
        "rmst_lo",
        "rmst_hi",
        "ert",
        "mean_observed",
        "e_find_km_median",
        "e_find_rmst",
    ] {
        assert!(
            header.split(',').any(|c| c == column),
            "summary.csv lacks {column}"
        );
    }
    assert_eq!(summary.lines().count(), 3);
    let comparisons = std::fs::read_to_string(out.join("comparisons.csv")).unwrap();
    let header = comparisons.lines().next().unwrap();
    for column in [
        "delta_median",
        "delta_median_lo",
        "delta_median_hi",
        "delta_rmst",
        "delta_rmst_lo",
        "delta_rmst_hi",
        "prob_improvement",
        "prob_improvement_lo",
        "prob_improvement_hi",
        "logrank_p",
        "welch_p",
        "p_holm",
        "seeds_for_80pct_power",
    ] {
        assert!(
            header.split(',').any(|c| c == column),
            "comparisons.csv lacks {column}"
        );
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for section in [
        "## What was run",
        "## Findings",
        "Paper vs here",
        "## Cells",
        "## Figures",
        "## Methods",
        "A/A check",
    ] {
        assert!(md.contains(section), "report.md lacks {section}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["bootstrap"]["resamples"], 10_000);
    // Seeds are strings: JavaScript and jq round 64-bit integers.
    let seed = json["bootstrap"]["seed"].as_str().unwrap();
    assert!(seed.parse::<u64>().is_ok(), "{seed}");
    assert!(json["master_seed"].as_str().unwrap().parse::<u64>().is_ok());
    assert_eq!(
        json["cells"][0]["metrics"]["e_conv"]["km_median"]["interval"],
        "Brookmeyer-Crowley, log-log pointwise bands"
    );
    assert!(
        json["comparisons"][0]["delta_rmst"]["interval"]
            .as_str()
            .unwrap()
            .contains("BCa")
    );
    assert!(json["aa_check"]["splits"].is_u64());
    // Every figure the markdown shows exists and has a title and axis labels.
    for line in md.lines().filter(|l| l.starts_with("![")) {
        let file = &line[line.find("(figures/").unwrap() + 1..line.len() - 1];
        let svg = std::fs::read_to_string(out.join(file)).unwrap();
        assert!(svg.starts_with("<svg"), "{file}");
        assert!(
            svg.matches("<text").count() >= 5,
            "{file} has too little text"
        );
    }
    assert!(out.join("figures/km_e_conv_cell001.svg").exists());
    assert!(
        out.join("figures/learning_curve_steps_cell001.svg")
            .exists()
    );
}

#[test]
fn reports_are_byte_identical_across_jobs_reruns_and_shards() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one");
    let two = dir.path().join("two");
    let sharded = dir.path().join("sharded");
    sweep(&one, &["--jobs", "1"]);
    sweep(&two, &["--jobs", "2"]);
    let reference = report_bytes(&one);
    assert_eq!(reference, report_bytes(&two));
    srl()
        .arg("report")
        .arg(&one)
        .assert()
        .success()
        .stderr(predicate::str::contains("report.md"));
    assert_eq!(reference, report_bytes(&one));
    for k in 0..2 {
        sweep(&sharded, &["--shard", &format!("{k}/2")]);
    }
    srl().arg("merge").arg(&sharded).assert().success();
    assert_eq!(reference, report_bytes(&sharded));
}

#[test]
fn report_refuses_a_directory_without_a_sweep() {
    let dir = tempfile::tempdir().unwrap();
    srl()
        .arg("report")
        .arg(dir.path())
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no spec.toml"));
    let out = dir.path().join("r");
    sweep(&out, &[]);
    std::fs::write(out.join("runs.csv"), "run_id,cell_id\n0,zero\n").unwrap();
    srl()
        .arg("report")
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("runs.csv"));
}

#[test]
fn cartpole_reports_have_the_impulse_figures() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("cp.toml");
    std::fs::write(&spec, "name = \"cp\"\ntask = \"cartpole-balance\"\nseed = 1\nreplicates = 6\nepisodes = 200\n[sweep]\nsupervisor_fraction = [0.0, 1.0]\n[cartpole]\neval_every = 50\n[report]\naa_splits = 50\n").unwrap();
    let out = dir.path().join("out");
    srl()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .assert()
        .success();
    for f in [
        "impulse_theta.svg",
        "impulse_x.svg",
        "distribution_catch_steps.svg",
        "distribution_tolerance_pos.svg",
        "learning_curve_eval_score_cell001.svg",
        "learning_curve_steps_upright_cell001.svg",
        "learning_curve_longest_upright_cell001.svg",
    ] {
        assert!(out.join("figures").join(f).exists(), "{f}");
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    // The clamped LQ's recovery is the reference 73 / 52 steps.
    let clamped = md
        .lines()
        .find(|l| l.starts_with("| LQ clamped to ±10 N | 250 (\"limited\" LQ) |"))
        .unwrap_or_else(|| panic!("no clamped LQ row in {md}"));
    assert!(clamped.ends_with("| 73 | 52 |"), "{clamped}");
    // Its battery: docs/method.md §3 measures a tolerance of 110°/s for the clamped LQ.
    let battery = md
        .lines()
        .rfind(|l| l.starts_with("| LQ clamped to ±10 N |"))
        .unwrap();
    assert!(battery.contains("| 110 | 110 |"), "{battery}");
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert!(
        runs.lines()
            .next()
            .unwrap()
            .contains("auc,final_score,balance_steps,impulse_failed,catch_steps,recovery_2deg,recovery_5deg,tolerance_pos,tolerance_neg")
    );
    let impulse = std::fs::read_to_string(out.join("impulse.csv")).unwrap();
    // Two cells, 501 states each.
    assert_eq!(impulse.lines().count(), 1 + 2 * 501);
}

#[test]
fn a_new_report_removes_the_figures_it_no_longer_draws_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s");
    // Two supervised values of f: the figures across the axis replace the per-cell ones,
    // which are drawn only with --per-cell-figures.
    sweep(
        &out,
        &[
            "--per-cell-figures",
            "--set",
            "sweep.supervisor_fraction=[0.0, 0.5, 1.0]",
        ],
    );
    let per_cell = out.join("figures/km_e_conv_cell001.svg");
    assert!(per_cell.exists());
    let mine = out.join("figures/my-notes.svg");
    std::fs::write(&mine, "<svg/>").unwrap();
    srl().arg("report").arg(&out).assert().success();
    assert!(
        !per_cell.exists(),
        "a per-cell figure of the earlier report is left"
    );
    assert!(mine.exists(), "a file srl did not write was removed");
    assert!(out.join("figures/distribution_e_conv.svg").exists());
}

#[test]
fn a_heat_map_is_drawn_only_when_some_median_is_reached() {
    let dir = tempfile::tempdir().unwrap();
    let two_axes = ["--set", "sweep.epsilon=[0.1, 0.2]"];
    let reached = dir.path().join("reached");
    sweep(&reached, &two_axes);
    assert!(reached.join("figures/heatmap_e_conv.svg").exists());
    // Three episodes: no run converges, every median is "not reached".
    let none = dir.path().join("none");
    sweep(&none, &[two_axes[0], two_axes[1], "--set", "episodes=3"]);
    assert!(!none.join("figures/heatmap_e_conv.svg").exists());
    let md = std::fs::read_to_string(none.join("report.md")).unwrap();
    assert!(!md.contains("heatmap_e_conv.svg"));
}

//! A world outside srl's sources (`examples/chain_walk.rs`, registered beside the built-in
//! ones) runs end to end through srl's own command line: a sweep, its report, a rebuilt
//! report, `validate`, `train` and positioned errors in its own table. Its numbers are checked
//! against what the chain walk must do, worked out by hand.

mod common;

use std::path::Path;

use common::{Run, example, predicate};

fn chain() -> std::process::Command {
    std::process::Command::new(example("chain_walk"))
}

fn spec() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/chain_walk.toml"
    ))
}

/// runs.csv as rows of (column → field).
fn rows(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            header
                .iter()
                .cloned()
                .zip(r.iter().map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn a_third_world_runs_through_the_sweep_and_the_report() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("chain");
    chain()
        .arg("run")
        .arg(spec())
        .args(["--set", "replicates=30", "--jobs", "2", "--quiet", "--out"])
        .arg(&out)
        .assert()
        .success();
    let runs = rows(&out.join("runs.csv"));
    assert_eq!(runs.len(), 6 * 30);
    assert!(runs.iter().all(|r| r["task"] == "chain-walk"));
    for r in &runs {
        let f: f64 = r["supervisor_fraction"].parse().unwrap();
        if f == 1.0 {
            // Always advised right: never a step left, every episode the 9 steps of the walk,
            // and the goal's value reaches state 0 after exactly 9 episodes (one state per
            // episode: Q(9 − k, right) > 0 = Q(9 − k, left) from episode k on).
            assert_eq!(r["left_steps"], "0");
            assert_eq!(r["total_steps"], (60 * 9).to_string());
            assert_eq!((r["e_find"].as_str(), r["e_conv"].as_str()), ("9", "9"));
        }
        // No episode reaches the goal in fewer than its 9 steps (or is cut off sooner than
        // at 200).
        let total: u64 = r["total_steps"].parse().unwrap();
        assert!(total >= 60 * 9, "{r:?}");
    }
    // The manifest records the run record's schema, its own column included.
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let columns = manifest["runs_columns"].as_array().unwrap();
    assert_eq!(
        columns.last().unwrap(),
        &serde_json::json!({"name": "left_steps", "dtype": "Int64"})
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("**the right-pointing supervisor (f = 1)**, ε = 0.05"));
    assert!(report.contains("**Steps to the left over the training**"));
    assert!(
        out.join("figures/learning_curve_steps_by_supervisor_fraction_02.svg")
            .exists()
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["task"], "chain-walk");

    // The report rebuilt from the directory alone is the same, byte for byte; so is the sweep
    // on one worker.
    let again = tmp.path().join("again");
    chain()
        .arg("run")
        .arg(spec())
        .args(["--set", "replicates=30", "--jobs", "1", "--quiet", "--out"])
        .arg(&again)
        .assert()
        .success();
    chain().arg("report").arg(&out).assert().success();
    // In two shards merged, and resumed from 20 replicates to 30: the same again.
    let sharded = tmp.path().join("sharded");
    for shard in ["0/2", "1/2"] {
        chain()
            .arg("run")
            .arg(spec())
            .args([
                "--set",
                "replicates=30",
                "--quiet",
                "--shard",
                shard,
                "--out",
            ])
            .arg(&sharded)
            .assert()
            .success();
    }
    chain()
        .arg("status")
        .arg(&sharded)
        .assert()
        .success()
        .stdout(predicate::str::contains("every shard is complete"));
    chain().arg("merge").arg(&sharded).assert().success();
    let resumed = tmp.path().join("resumed");
    for (replicates, resume) in [("replicates=20", false), ("replicates=30", true)] {
        let mut run = chain();
        run.arg("run")
            .arg(spec())
            .args(["--set", replicates, "--quiet", "--out"])
            .arg(&resumed);
        if resume {
            run.arg("--resume");
        }
        run.assert().success();
    }
    for dir in [&again, &sharded, &resumed] {
        for file in [
            "runs.csv",
            "curves.csv",
            "report.md",
            "report.json",
            "summary.csv",
        ] {
            assert_eq!(
                std::fs::read(out.join(file)).unwrap(),
                std::fs::read(dir.join(file)).unwrap(),
                "{file} of {}",
                dir.display()
            );
        }
    }
}

#[test]
fn the_third_world_validates_trains_and_reports_its_own_tables_errors() {
    chain()
        .arg("validate")
        .arg(spec())
        .assert()
        .success()
        .stdout(predicate::str::contains("task chain-walk, 6 cells"));
    chain()
        .args(["train", "--spec"])
        .arg(spec())
        .args(["--supervisor-fraction", "1"])
        .assert()
        .success()
        .stderr(predicate::str::contains("# e_conv: 9"));
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    std::fs::write(
        &bad,
        "task = \"chain-walk\"\n[chain]\nlength = 1\nmax_step = 3\n",
    )
    .unwrap();
    chain()
        .arg("run")
        .arg(&bad)
        .arg("--out")
        .arg(tmp.path().join("out"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "bad.toml:3:10: chain.length: 1 is outside",
        ))
        .stderr(predicate::str::contains(
            "bad.toml:4:1: unknown key `max_step` in [chain]; did you mean `max_steps`?",
        ));
    assert!(!tmp.path().join("out").exists());
    // The built-in binary does not know the task.
    common::srl()
        .arg("validate")
        .arg(spec())
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown task \"chain-walk\""));
}

//! Replicates as a sample size, not part of the experiment: a sweep resumed with more replicates
//! keeps every run it has, and sequential replication (`[sweep] target_halfwidth`) runs batches
//! until each comparison's interval is narrow enough — the same bytes whatever `--jobs` or how
//! the batches were split over invocations. Each case drives the real binary.

mod common;

use std::path::{Path, PathBuf};

use common::{Run, predicate, srl};

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn text(path: &Path) -> String {
    String::from_utf8(read(path)).unwrap()
}

fn write_spec(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, body).unwrap();
    path
}

fn grid(replicates: u32, extra_sweep: &str) -> String {
    format!(
        "name = \"g\"\ntask = \"gridworld\"\nseed = 11\nreplicates = {replicates}\nepisodes = 120\n\
         [sweep]\nepsilon = [0.1, 0.3]\nsupervisor_fraction = [0.0, 1.0]\nwaypoints = [\"paper\"]\n{extra_sweep}\
         [report]\naa_splits = 200\n"
    )
}

fn run(spec: &Path, out: &Path, extra: &[&str]) -> String {
    let output = srl()
        .arg("run")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stderr).unwrap()
}

const OUTPUTS: [&str; 5] = [
    "runs.csv",
    "curves.csv",
    "summary.csv",
    "comparisons.csv",
    "report.md",
];

fn assert_same_outputs(a: &Path, b: &Path) {
    for name in OUTPUTS {
        assert!(read(&a.join(name)) == read(&b.join(name)), "{name} differs");
    }
}

#[test]
fn resuming_with_more_replicates_keeps_every_run_and_matches_a_fresh_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let small = write_spec(dir.path(), "small", &grid(10, ""));
    let large = write_spec(dir.path(), "large", &grid(25, ""));
    let out = dir.path().join("out");
    run(&small, &out, &[]);
    let stderr = run(&large, &out, &["--resume"]);
    // 4 cells × 15 new replicates; the 40 runs already there are kept.
    assert!(stderr.contains("100 runs (60 now)"), "{stderr}");
    assert!(text(&out.join("spec.toml")).contains("replicates = 25"));
    // Both invocations are on record, oldest first, with what each computed.
    let m: serde_json::Value = serde_json::from_str(&text(&out.join("manifest.json"))).unwrap();
    let computed: Vec<u64> = m["invocations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["runs_this_invocation"].as_u64().unwrap())
        .collect();
    assert_eq!(computed, [40, 60], "{m}");
    assert_eq!(m["runs_unrecorded"], 0);
    assert_eq!(m["runs_completed"], 100);
    let fresh = dir.path().join("fresh");
    run(&large, &fresh, &[]);
    assert_same_outputs(&out, &fresh);
    // The report rebuilds from the directory alone.
    srl().arg("report").arg(&out).assert().success();
    assert!(read(&out.join("report.md")) == read(&fresh.join("report.md")));
}

#[test]
fn resuming_with_fewer_replicates_is_refused_and_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let large = write_spec(dir.path(), "large", &grid(12, ""));
    let small = write_spec(dir.path(), "small", &grid(6, ""));
    let out = dir.path().join("out");
    run(&large, &out, &[]);
    let before: Vec<Vec<u8>> = OUTPUTS.iter().map(|n| read(&out.join(n))).collect();
    let ledger = read(&out.join("ledger.jsonl"));
    // Workers append in the order runs finish, so which line holds the first replicate beyond
    // 0..6 depends on the scheduling: find it, and expect the error to name that line.
    let (line, replicate) = text(&out.join("ledger.jsonl"))
        .lines()
        .enumerate()
        .find_map(|(i, record)| {
            let v: serde_json::Value = serde_json::from_str(record).unwrap();
            let r = v["replicate"].as_u64().unwrap();
            (r >= 6).then_some((i + 1, r))
        })
        .expect("the 12-replicate sweep holds replicates beyond 6");
    srl()
        .arg("run")
        .arg(&small)
        .arg("--out")
        .arg(&out)
        .arg("--resume")
        .arg("--quiet")
        .assert()
        .failure()
        .stderr(predicate::str::contains(format!(
            "ledger.jsonl:{line}:1: replicate: {replicate} is beyond this spec's replicates 0..6",
        )));
    for (name, bytes) in OUTPUTS.iter().zip(before) {
        assert!(read(&out.join(name)) == bytes, "{name} changed");
    }
    assert!(read(&out.join("ledger.jsonl")) == ledger);
}

#[test]
fn sequential_replication_gives_the_same_bytes_whatever_the_jobs_or_the_invocations() {
    let dir = tempfile::tempdir().unwrap();
    let target =
        "target_halfwidth = { metric = \"e_conv\", delta_rmst = 1.5 }\nmax_replicates = 300\n";
    let sequential = write_spec(dir.path(), "seq", &grid(20, target));
    let pilot = write_spec(dir.path(), "pilot", &grid(20, ""));
    let (one, two, split) = (
        dir.path().join("one"),
        dir.path().join("two"),
        dir.path().join("split"),
    );
    let stderr = run(&sequential, &one, &["--jobs", "1"]);
    assert!(
        stderr.contains("sequential replication: done after"),
        "{stderr}"
    );
    run(&sequential, &two, &["--jobs", "2", "--quiet"]);
    assert_same_outputs(&one, &two);
    // The pilot alone (the same experiment), then the batches on resume.
    run(&pilot, &split, &["--quiet"]);
    run(&sequential, &split, &["--resume", "--quiet"]);
    assert_same_outputs(&one, &split);

    let md = text(&one.join("report.md"));
    assert!(md.contains("### Sequential replication"), "{md}");
    assert!(md.contains("| yes |"), "{md}");
    // Cells ran more than the pilot, and runs.csv holds each cell's replicates 0..k.
    let runs = text(&one.join("runs.csv"));
    assert!(runs.lines().count() - 1 > 4 * 20, "{runs}");
    let json: serde_json::Value = serde_json::from_str(&text(&one.join("report.json"))).unwrap();
    let per_cell = json["sequential"]["replicates_per_cell"]
        .as_array()
        .unwrap();
    assert!(per_cell.iter().all(|n| n.as_u64().unwrap() >= 20));
    for c in json["sequential"]["comparisons"].as_array().unwrap() {
        assert!(c["final_halfwidth"].as_f64().unwrap() <= 1.5);
    }
}

#[test]
fn a_report_refuses_a_sequential_sweep_missing_its_last_batch() {
    let dir = tempfile::tempdir().unwrap();
    let target =
        "target_halfwidth = { metric = \"e_conv\", delta_rmst = 1.5 }\nmax_replicates = 300\n";
    let sequential = write_spec(dir.path(), "seq", &grid(20, target));
    let out = dir.path().join("out");
    run(&sequential, &out, &["--quiet"]);
    // Drop every replicate of cell 1 beyond the pilot: the file is consistent but short.
    let runs = text(&out.join("runs.csv"));
    let header = runs.lines().next().unwrap();
    let replicate = header.split(',').position(|c| c == "replicate").unwrap();
    let cell = header.split(',').position(|c| c == "cell_id").unwrap();
    let kept: Vec<&str> = runs
        .lines()
        .enumerate()
        .filter(|(i, l)| {
            let f: Vec<&str> = l.split(',').collect();
            *i == 0 || f[cell] != "1" || f[replicate].parse::<u32>().unwrap() < 20
        })
        .map(|(_, l)| l)
        .collect();
    std::fs::write(out.join("runs.csv"), kept.join("\n") + "\n").unwrap();
    srl()
        .arg("report")
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains("cell 1 has 20 replicates"));
}

#[test]
fn sequential_settings_are_checked_where_they_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "max_replicates = 50\n",
            "sweep.max_replicates: only means something with `target_halfwidth`",
        ),
        (
            "target_halfwidth = { metric = \"auc\", delta_rmst = 1.0 }\n",
            "sweep.target_halfwidth.metric: \"auc\" is not a time-to-event metric",
        ),
        (
            "target_halfwidth = { metric = \"e_conv\", delta_rmst = 1.0 }\nmax_replicates = 5\n",
            "sweep.max_replicates: 5 is below replicates = 20",
        ),
        (
            "target_halfwidth = { metric = \"e_conv\", delta_rmst = -1.0 }\n",
            "sweep.target_halfwidth.delta_rmst",
        ),
    ];
    for (i, (extra, message)) in cases.iter().enumerate() {
        let spec = write_spec(dir.path(), &format!("bad{i}"), &grid(20, extra));
        srl()
            .arg("validate")
            .arg(&spec)
            .assert()
            .failure()
            .stderr(predicate::str::contains(*message))
            .stderr(predicate::str::contains(format!("bad{i}.toml:")));
    }
    let spec = write_spec(
        dir.path(),
        "sharded",
        &grid(
            20,
            "target_halfwidth = { metric = \"e_conv\", delta_rmst = 1.0 }\n",
        ),
    );
    srl()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(dir.path().join("o"))
        .arg("--shard")
        .arg("0/2")
        .assert()
        .failure()
        .stderr(predicate::str::contains("run it without --shard"));
}

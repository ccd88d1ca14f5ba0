//! The sweep engine through the real binary: determinism across jobs, shards and resumes; bad
//! input; refusing to overwrite.

mod common;

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{Run, predicate, srl};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn run_sweep(spec: &Path, out: &Path, extra: &[&str]) {
    srl()
        .arg("run")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .assert()
        .success();
}

#[test]
fn jobs_1_and_jobs_2_give_identical_runs_and_curves() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    run_sweep(&spec, &dir.path().join("j1"), &["--jobs", "1"]);
    run_sweep(&spec, &dir.path().join("j2"), &["--jobs", "2"]);
    // Three workers' curve sums are merged in a tree of two rounds (one pair, then the odd one).
    run_sweep(&spec, &dir.path().join("j3"), &["--jobs", "3"]);
    for f in ["runs.csv", "curves.csv"] {
        for other in ["j2", "j3"] {
            assert_eq!(
                read(&dir.path().join("j1").join(f)),
                read(&dir.path().join(other).join(f)),
                "{f} of {other}"
            );
        }
    }
    let runs = String::from_utf8(read(&dir.path().join("j1/runs.csv"))).unwrap();
    assert!(runs.starts_with("run_id,cell_id,task,epsilon,alpha,gamma,supervisor_fraction,advice_episodes,waypoints,replicate,seed,episodes,converged,e_conv,e_find,total_steps\n"));
    assert_eq!(runs.lines().count(), 41);
    // Sorted by run id.
    let ids: Vec<u64> = runs
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(ids, (0..40).collect::<Vec<_>>());
    // The default alias: `srl-sweep SPEC` is `srl-sweep run SPEC`.
    srl()
        .arg(&spec)
        .arg("--out")
        .arg(dir.path().join("alias"))
        .arg("--quiet")
        .assert()
        .success();
    assert_eq!(
        read(&dir.path().join("alias/runs.csv")),
        read(&dir.path().join("j1/runs.csv"))
    );
}

#[test]
fn three_shards_merged_equal_the_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let whole = dir.path().join("whole");
    let sharded = dir.path().join("sharded");
    run_sweep(&spec, &whole, &[]);
    for k in 0..3 {
        run_sweep(&spec, &sharded, &["--shard", &format!("{k}/3")]);
        assert!(sharded.join(format!("shards/shard-{k}-of-3.csv")).exists());
    }
    // A complete shard run again (a requeued task) does nothing.
    let before = read(&sharded.join("shards/shard-1-of-3.jsonl"));
    srl()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&sharded)
        .args(["--shard", "1/3"])
        .assert()
        .success()
        .stderr(
            predicate::str::contains("shard 1/3").and(predicate::str::contains("already complete")),
        );
    assert_eq!(before, read(&sharded.join("shards/shard-1-of-3.jsonl")));
    srl().arg("merge").arg(&sharded).assert().success();
    for f in ["runs.csv", "curves.csv"] {
        assert_eq!(read(&whole.join(f)), read(&sharded.join(f)), "{f}");
    }
}

#[test]
fn merge_refuses_a_missing_shard() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let out = dir.path().join("s");
    run_sweep(&spec, &out, &["--shard", "0/2"]);
    srl()
        .arg("merge")
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not every shard is complete"))
        .stderr(predicate::str::contains("--array=1"));
    assert!(!out.join("runs.csv").exists());
}

/// A spec slow enough (a few seconds on one core) to interrupt mid-way.
fn slow_spec(dir: &Path) -> PathBuf {
    let spec = dir.join("slow.toml");
    std::fs::write(
        &spec,
        "name = \"slow\"\ntask = \"cartpole-swingup\"\nseed = 3\nreplicates = 30\nepisodes = 3000\n\
         [sweep]\nsupervisor_fraction = [0.0, 1.0]\n[cartpole]\neval_every = 500\n",
    )
    .unwrap();
    spec
}

fn ledger_lines(out: &Path) -> usize {
    std::fs::read_to_string(out.join("ledger.jsonl")).map_or(0, |t| t.matches('\n').count())
}

/// Starts `srl-sweep run SPEC --out OUT --quiet ARGS` in the background, stderr piped.
fn start(spec: &Path, out: &Path, args: &[&str]) -> std::process::Child {
    srl()
        .arg("run")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn start_slow(spec: &Path, out: &Path) -> std::process::Child {
    start(spec, out, &["--jobs", "1"])
}

/// Sends SIGINT to `child`.
fn interrupt(child: &std::process::Child) {
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

fn wait_for_runs(out: &Path, n: usize) {
    let start = Instant::now();
    while ledger_lines(out) < n {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the sweep did not progress"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_sweep_killed_with_sigkill_and_resumed_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let spec = slow_spec(dir.path());
    let whole = dir.path().join("whole");
    run_sweep(&spec, &whole, &["--jobs", "2"]);
    let killed = dir.path().join("killed");
    let mut child = start_slow(&spec, &killed);
    wait_for_runs(&killed, 5);
    child.kill().unwrap(); // SIGKILL
    let _ = child.wait();
    let saved = ledger_lines(&killed);
    assert!((5..60).contains(&saved), "{saved} runs saved");
    assert!(!killed.join("runs.csv").exists());
    // Without --resume the directory is refused, and nothing is lost.
    srl()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&killed)
        .arg("--quiet")
        .assert()
        .code(2);
    assert!(ledger_lines(&killed) >= saved);
    run_sweep(&spec, &killed, &["--resume", "--jobs", "2"]);
    for f in ["runs.csv", "curves.csv"] {
        assert_eq!(read(&whole.join(f)), read(&killed.join(f)), "{f}");
    }
    // The killed invocation wrote no manifest: its runs are counted as unrecorded, and the
    // resuming one is the only invocation listed.
    let m: serde_json::Value =
        serde_json::from_slice(&read(&killed.join("manifest.json"))).unwrap();
    let invocations = m["invocations"].as_array().unwrap();
    assert_eq!(invocations.len(), 1, "{m}");
    let now = invocations[0]["runs_this_invocation"].as_u64().unwrap();
    let unrecorded = m["runs_unrecorded"].as_u64().unwrap();
    assert_eq!(now + unrecorded, 60, "{m}");
    assert!(unrecorded >= saved as u64, "{m}");
    assert_eq!(invocations[0]["jobs"], 2);
}

#[test]
fn sigint_stops_cleanly_and_prints_the_resume_command() {
    let dir = tempfile::tempdir().unwrap();
    let spec = slow_spec(dir.path());
    let out = dir.path().join("int");
    let child = start_slow(&spec, &out);
    wait_for_runs(&out, 3);
    interrupt(&child);
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(130));
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert!(stderr.contains("--resume"), "{stderr}");
    let saved = ledger_lines(&out);
    assert!(saved >= 3);
    run_sweep(&spec, &out, &["--resume"]);
    assert_eq!(
        String::from_utf8(read(&out.join("runs.csv")))
            .unwrap()
            .lines()
            .count(),
        61
    );
}

/// Grid runs finish every few microseconds and each worker appends them every 20 ms: a stop
/// must still leave every run it counts as saved in the ledger, and nothing else.
#[test]
fn sigint_amid_fast_runs_saves_exactly_the_runs_it_reports() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/epsilon.toml");
    let more = ["--set", "replicates=3000", "--no-report", "--jobs", "2"];
    let whole = dir.path().join("whole");
    run_sweep(&spec, &whole, &more);
    let out = dir.path().join("int");
    let child = start(&spec, &out, &more);
    wait_for_runs(&out, 1);
    interrupt(&child);
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    let saved: usize = stderr
        .split("interrupted: ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count of saved runs in {stderr}"));
    assert_eq!(saved, ledger_lines(&out), "{stderr}");
    assert!((1..30_000).contains(&saved), "{saved} runs saved");
    run_sweep(&spec, &out, &[&more[..], &["--resume"]].concat());
    for f in ["runs.csv", "curves.csv"] {
        assert_eq!(read(&whole.join(f)), read(&out.join(f)), "{f}");
    }
}

#[test]
fn resume_refuses_a_different_spec() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    run_sweep(&repo("sweeps/smoke.toml"), &out, &[]);
    let other = dir.path().join("other.toml");
    let text = std::fs::read_to_string(repo("sweeps/smoke.toml"))
        .unwrap()
        .replace("seed = 7", "seed = 8");
    std::fs::write(&other, text).unwrap();
    srl()
        .arg("run")
        .arg(&other)
        .arg("--out")
        .arg(&out)
        .arg("--resume")
        .assert()
        .code(2)
        .stderr(predicate::str::contains("the spec differs"));
    // --force discards and recomputes.
    run_sweep(&other, &out, &["--force"]);
}

#[test]
fn an_existing_output_directory_is_refused_before_computing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    run_sweep(&repo("sweeps/smoke.toml"), &out, &[]);
    let before = read(&out.join("runs.csv"));
    srl()
        .arg("run")
        .arg(repo("sweeps/smoke.toml"))
        .arg("--out")
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("already holds a sweep"));
    assert_eq!(before, read(&out.join("runs.csv")));
}

#[test]
fn every_shipped_spec_validates() {
    let mut n = 0;
    for entry in std::fs::read_dir(repo("sweeps")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            srl()
                .arg("validate")
                .arg(&path)
                .assert()
                .success()
                .stdout(predicate::str::contains(": ok"));
            n += 1;
        }
    }
    assert!(n >= 6, "only {n} specs");
}

#[test]
fn validate_lists_cells_and_runs() {
    srl()
        .arg("validate")
        .arg(repo("sweeps/epsilon.toml"))
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "10 cells × 1000 replicates = 10000 runs",
        ));
}

/// Each bad spec, with the position and words its error must have.
const BAD_SPECS: &[(&str, &str, &str)] = &[
    ("syntax", "task = \"gridworld\"\nseed = = 3\n", ":2:"),
    (
        "unknown key",
        "task = \"gridworld\"\nreplicate = 3\n",
        ":2:1: unknown key `replicate` at the top level; did you mean `replicates`?",
    ),
    (
        "wrong type",
        "task = \"gridworld\"\nepisodes = \"many\"\n",
        ":2:12: episodes: expected an integer, found string",
    ),
    (
        "epsilon",
        "task = \"gridworld\"\n[agent]\nepsilon = 1.5\n",
        ":3:11: agent.epsilon: 1.5 is outside [0, 1]",
    ),
    (
        "fraction",
        "task = \"gridworld\"\n[sweep]\nsupervisor_fraction = [0.5, -0.1]\n",
        ":3:29: sweep.supervisor_fraction: -0.1 is outside [0, 1]",
    ),
    (
        "gamma",
        "task = \"gridworld\"\n[agent]\ngamma = 2\n",
        ":3:9: agent.gamma: 2 is outside [0, 1]",
    ),
    (
        "alpha",
        "task = \"gridworld\"\n[sweep]\nalpha = [0.0]\n",
        ":3:10: sweep.alpha: 0 is outside (0, 1]",
    ),
    (
        "replicates",
        "task = \"gridworld\"\nreplicates = 0\n",
        ":2:14: replicates: 0 is outside 1..=",
    ),
    (
        "episodes",
        "task = \"gridworld\"\nepisodes = 0\n",
        ":2:12: episodes: 0 is outside 1..=",
    ),
    (
        "max_steps",
        "task = \"gridworld\"\n[gridworld]\nmax_steps = 0\n",
        ":3:13: gridworld.max_steps: 0 is outside 1..=",
    ),
    (
        "empty axis",
        "task = \"gridworld\"\n[sweep]\nepsilon = []\n",
        ":3:11: sweep.epsilon: the axis is empty",
    ),
    (
        "duplicate axis",
        "task = \"gridworld\"\n[sweep]\nepsilon = [0.1, 0.2, 0.1]\n",
        ":3:22: sweep.epsilon: 0.1 is listed twice",
    ),
    (
        "unknown task",
        "task = \"gridwrld\"\n",
        ":1:8: task: unknown task \"gridwrld\"",
    ),
    (
        "unknown map",
        "task = \"gridworld\"\n[gridworld]\nmap = \"maze\"\n",
        ":3:7: gridworld.map: unknown built-in map \"maze\"",
    ),
    (
        "unknown set",
        "task = \"gridworld\"\n[sweep]\nwaypoints = [\"paper\", \"papr\"]\n",
        ":3:23: sweep.waypoints: unknown waypoint set \"papr\"",
    ),
    (
        "unknown action",
        "task = \"gridworld\"\n[waypoints.a]\nadvice = [[6, 0, \"rigth\"]]\n",
        ":3:11: waypoints.a.advice[0]: unknown action \"rigth\"",
    ),
    (
        "waypoint on obstacle",
        "task = \"gridworld\"\n[waypoints.a]\nadvice = [[1, 6, \"up\"]]\n",
        ":3:11: waypoints.a: waypoint 1: (1, 6) is an obstacle",
    ),
    (
        "cartpole waypoints",
        "task = \"cartpole-swingup\"\n[sweep]\nwaypoints = [\"paper\"]\n",
        ":3:13: sweep.waypoints: waypoints are grid-world advice",
    ),
    (
        "run limit",
        "task = \"gridworld\"\nreplicates = 500\nmax_runs = 1000\n[sweep]\nepsilon = [0.1, 0.2]\nsupervisor_fraction = [0.0, 1.0]\n",
        ":2:14: the sweep has 2000 runs, over the limit of 1000",
    ),
    (
        "ragged map",
        "task = \"gridworld\"\n[gridworld]\nmap = \"\"\"\nS...\n..\n...G\n\"\"\"\n",
        ":5:1: gridworld.map: ragged row",
    ),
];

#[test]
fn each_bad_spec_exits_2_with_its_position_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    for (i, (what, text, expected)) in BAD_SPECS.iter().enumerate() {
        let spec = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&spec, text).unwrap();
        let out = dir.path().join(format!("out{i}"));
        let assert = srl()
            .arg("run")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .assert()
            .code(2);
        let stderr = String::from_utf8(assert.get_output().stderr.clone()).unwrap();
        let located = format!("bad{i}.toml{expected}");
        assert!(
            stderr.contains(&located),
            "{what}: expected {located:?} in {stderr:?}"
        );
        assert!(!out.exists(), "{what}: wrote {}", out.display());
        srl().arg("validate").arg(&spec).assert().code(2);
    }
}

#[test]
fn all_problems_of_a_spec_are_reported_together() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("many.toml");
    std::fs::write(
        &spec,
        "task = \"gridworld\"\nepisodez = 3\n[agent]\nepsilon = 2\n[sweep]\ngamma = []\n",
    )
    .unwrap();
    srl()
        .arg("validate")
        .arg(&spec)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("many.toml:2:1:"))
        .stderr(predicate::str::contains("many.toml:4:11:"))
        .stderr(predicate::str::contains("many.toml:6:9:"));
}

#[test]
fn bad_command_lines_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    for shard in ["3/3", "1", "a/b", "0/0"] {
        srl()
            .arg("run")
            .arg(&spec)
            .arg("--out")
            .arg(dir.path().join("s"))
            .args(["--shard", shard])
            .assert()
            .code(2)
            .stderr(predicate::str::contains("--shard"));
    }
    srl()
        .arg("run")
        .arg(dir.path().join("missing.toml"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("no such spec file"));
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    srl()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&file)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("not a directory"));
    srl()
        .arg("run")
        .arg(&spec)
        .args(["--jobs", "0"])
        .arg("--out")
        .arg(dir.path().join("j"))
        .assert()
        .code(2);
    assert!(!dir.path().join("s").exists());
}

#[test]
fn save_curves_writes_every_runs_curve_in_long_format() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    run_sweep(&repo("sweeps/smoke.toml"), &out, &["--save-curves"]);
    let text = String::from_utf8(read(&out.join("curves_runs.csv"))).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("run_id,cell_id,replicate,metric,block,episode_first,episode_last,value")
    );
    // 40 runs × 60 episodes (60 ≤ curve_points, so one episode per block).
    assert_eq!(lines.count(), 40 * 60);
    // The per-cell curve is the mean of the runs' curves: check block 0 of cell 0.
    let first: Vec<f64> = text
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(1) == Some("0") && l.split(',').nth(4) == Some("0"))
        .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(first.len(), 20);
    let curves = String::from_utf8(read(&out.join("curves.csv"))).unwrap();
    let row = curves.lines().nth(1).unwrap();
    // cell_id, 6 axis columns, metric, block, episode_first, episode_last, n, mean
    let mean: f64 = row.split(',').nth(12).unwrap().parse().unwrap();
    assert!((mean - first.iter().sum::<f64>() / 20.0).abs() < 1e-9);
}

#[test]
fn manifest_records_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m");
    run_sweep(&repo("sweeps/smoke.toml"), &out, &["--jobs", "2"]);
    let m: serde_json::Value = serde_json::from_slice(&read(&out.join("manifest.json"))).unwrap();
    for key in [
        "srl_version",
        "git_commit",
        "spec_hash",
        "master_seed",
        "jobs",
        "start_time",
        "end_time",
        "wall_seconds",
        "runs_completed",
    ] {
        assert!(m.get(key).is_some(), "manifest lacks {key}");
    }
    assert_eq!(m["jobs"], 2);
    assert_eq!(m["runs_completed"], 40);
    assert_eq!(m["master_seed"], "7");
    assert_eq!(m["runs_unrecorded"], 0);
    let invocations = m["invocations"].as_array().unwrap();
    assert_eq!(invocations.len(), 1);
    assert_eq!(invocations[0]["runs_this_invocation"], 40);
    assert_eq!(invocations[0]["start_time"], m["start_time"]);
}

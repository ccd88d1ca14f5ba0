//! A sweep directory is a small database: one writer at a time, every record checked against
//! the spec, nothing of the user's deleted, every stop a clean stop. Each case drives the real
//! binary the way a hostile (or unlucky) user would.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use common::{Run, predicate, srl};

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_srl-sweep"))
}

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn text(path: &Path) -> String {
    String::from_utf8(read(path)).unwrap()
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

/// A spec slow enough (several seconds on one core) to act on while it runs.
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

fn start(args: &[&str], spec: &Path, out: &Path) -> Child {
    std::process::Command::new(bin())
        .arg("run")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn lines(path: &Path) -> usize {
    std::fs::read_to_string(path).map_or(0, |t| t.matches('\n').count())
}

fn wait_until(what: &str, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "timed out: {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &Child, name: &str) {
    let status = std::process::Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// Every complete line of a ledger is a record (nothing torn).
fn assert_untorn(ledger: &Path) {
    let t = text(ledger);
    for (i, line) in t.lines().enumerate() {
        let v: serde_json::Value = serde_json::from_str(line)
            .unwrap_or_else(|e| panic!("{}:{}: torn line: {e}", ledger.display(), i + 1));
        assert!(v["run_id"].is_u64());
    }
}

// ---------------------------------------------------------------------------------------------
// One writer
// ---------------------------------------------------------------------------------------------

#[test]
fn a_second_writer_is_refused_at_once_and_the_first_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let spec = slow_spec(dir.path());
    let out = dir.path().join("out");
    let first = start(&["--jobs", "1", "--quiet"], &spec, &out);
    wait_until("the first run's ledger", || {
        lines(&out.join("ledger.jsonl")) >= 2
    });
    let started = Instant::now();
    srl()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--resume", "--quiet"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("is being written by pid"))
        .stderr(predicate::str::contains(" since "));
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "refused at once"
    );
    // Nor can a report or a merge write into it meanwhile.
    srl().arg("report").arg(&out).assert().code(2);
    let output = first.wait_with_output().unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert_untorn(&out.join("ledger.jsonl"));
    assert_eq!(text(&out.join("runs.csv")).lines().count(), 61);
}

#[test]
fn two_writers_started_together_one_runs_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let out = dir.path().join("out");
    let a = start(&["--quiet"], &spec, &out);
    let b = start(&["--quiet"], &spec, &out);
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let codes = [a.status.code(), b.status.code()];
    assert!(codes.contains(&Some(0)), "{codes:?}");
    assert!(codes.contains(&Some(2)), "the second is refused: {codes:?}");
    let refused = if a.status.code() == Some(2) { &a } else { &b };
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.contains("is being written by") || stderr.contains("already holds a sweep"),
        "{stderr}"
    );
    assert_untorn(&out.join("ledger.jsonl"));
    let whole = dir.path().join("whole");
    run_sweep(&spec, &whole, &[]);
    assert_eq!(read(&whole.join("runs.csv")), read(&out.join("runs.csv")));
}

#[test]
fn two_processes_on_one_shard_the_second_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let spec = slow_spec(dir.path());
    let out = dir.path().join("out");
    let first = start(&["--jobs", "1", "--quiet", "--shard", "0/2"], &spec, &out);
    let ledger = out.join("shards/shard-0-of-2.jsonl");
    wait_until("the shard's ledger", || lines(&ledger) >= 1);
    srl()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--shard", "0/2", "--quiet"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("shard 0/2"))
        .stderr(predicate::str::contains("is being written by pid"));
    // The other shard runs beside it.
    let other = start(&["--jobs", "1", "--quiet", "--shard", "1/2"], &spec, &out);
    assert!(first.wait_with_output().unwrap().status.success());
    assert!(other.wait_with_output().unwrap().status.success());
    assert_untorn(&ledger);
}

#[test]
fn shards_started_together_write_the_spec_once_and_merge_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let out = dir.path().join("out");
    let children: Vec<Child> = (0..8)
        .map(|k| start(&["--quiet", "--shard", &format!("{k}/8")], &spec, &out))
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    srl().arg("merge").arg(&out).assert().success();
    let whole = dir.path().join("whole");
    run_sweep(&spec, &whole, &[]);
    for f in ["runs.csv", "curves.csv", "report.md"] {
        assert_eq!(read(&whole.join(f)), read(&out.join(f)), "{f}");
    }
    // No temporary file is left behind.
    let leftovers: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn planted_symlinks_are_never_followed() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let out = dir.path().join("out");
    let outside = dir.path().join("precious.txt");
    std::fs::write(&outside, "keep me").unwrap();
    // A ledger replaced by a symlink: the resume refuses instead of appending through it.
    std::fs::create_dir_all(&out).unwrap();
    std::os::unix::fs::symlink(&outside, out.join("ledger.jsonl")).unwrap();
    srl()
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--resume", "--quiet"])
        .assert()
        .failure();
    assert_eq!(text(&outside), "keep me");
    std::fs::remove_file(out.join("ledger.jsonl")).unwrap();
    // A report file replaced by a symlink is replaced, not written through.
    run_sweep(&spec, &out, &["--resume"]);
    std::fs::remove_file(out.join("report.md")).unwrap();
    std::os::unix::fs::symlink(&outside, out.join("report.md")).unwrap();
    srl().arg("report").arg(&out).assert().success();
    assert_eq!(text(&outside), "keep me");
    assert!(text(&out.join("report.md")).starts_with("# srl report"));
}

// ---------------------------------------------------------------------------------------------
// Every record checked
// ---------------------------------------------------------------------------------------------

fn smoke_with(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let spec = dir.join(format!("{name}.toml"));
    std::fs::write(&spec, edit(text(&repo("sweeps/smoke.toml")))).unwrap();
    spec
}

fn resume_fails_at(spec: &Path, out: &Path, expected: &[&str]) {
    let assert = srl()
        .arg("run")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(["--resume", "--quiet"])
        .assert()
        .code(2);
    let stderr = String::from_utf8_lossy(&assert.get_output().stderr).to_string();
    for e in expected {
        assert!(stderr.contains(e), "expected {e:?} in {stderr:?}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// A sweep with its first `keep` ledger lines only (as after a kill), plus `extra` lines.
fn truncated_sweep(spec: &Path, out: &Path, keep: usize, extra: &[String]) {
    run_sweep(spec, out, &[]);
    truncate(out, keep, extra);
}

/// The sweep in `out` with its first `keep` ledger lines only, plus `extra` lines.
fn truncate(out: &Path, keep: usize, extra: &[String]) {
    let ledger = out.join("ledger.jsonl");
    let mut t: Vec<String> = text(&ledger).lines().take(keep).map(String::from).collect();
    t.extend(extra.iter().cloned());
    std::fs::write(&ledger, t.join("\n") + "\n").unwrap();
    for f in ["runs.csv", "manifest.json"] {
        let _ = std::fs::remove_file(out.join(f));
    }
}

#[test]
fn a_record_from_another_sweep_is_refused_at_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let seed8 = smoke_with(dir.path(), "seed8", |t| t.replace("seed = 7", "seed = 8"));
    let other = dir.path().join("other");
    run_sweep(&seed8, &other, &[]);
    let foreign = text(&other.join("ledger.jsonl"))
        .lines()
        .nth(3)
        .unwrap()
        .to_string();
    let out = dir.path().join("out");
    truncated_sweep(&repo("sweeps/smoke.toml"), &out, 10, &[foreign]);
    resume_fails_at(
        &repo("sweeps/smoke.toml"),
        &out,
        &["ledger.jsonl:11:1: spec_hash", "another sweep"],
    );
}

#[test]
fn a_record_with_another_budget_is_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let out = dir.path().join("out");
    run_sweep(&spec, &out, &[]);
    let line = text(&out.join("ledger.jsonl"))
        .lines()
        .nth(5)
        .unwrap()
        .to_string();
    let forged = line.replace("\"episodes\":60", "\"episodes\":150");
    assert_ne!(line, forged);
    truncate(&out, 5, &[forged]);
    resume_fails_at(
        &spec,
        &out,
        &["ledger.jsonl:6:1: episodes: 150", "episodes 60"],
    );
}

#[test]
fn editing_the_recorded_spec_does_not_mix_budgets() {
    let dir = tempfile::tempdir().unwrap();
    let spec60 = repo("sweeps/smoke.toml");
    let out = dir.path().join("out");
    truncated_sweep(&spec60, &out, 12, &[]);
    // The user edits the recorded spec to 80 episodes and resumes with an 80-episode spec.
    let spec80 = smoke_with(dir.path(), "smoke80", |t| {
        t.replace("episodes = 60", "episodes = 80")
    });
    std::fs::copy(&spec80, out.join("spec.toml")).unwrap();
    resume_fails_at(&spec80, &out, &["ledger.jsonl:1:1: spec_hash"]);
}

#[test]
fn a_record_of_a_cell_outside_the_sweep_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let out = dir.path().join("out");
    run_sweep(&spec, &out, &[]);
    let line = text(&out.join("ledger.jsonl"))
        .lines()
        .next()
        .unwrap()
        .to_string();
    let v: serde_json::Value = serde_json::from_str(&line).unwrap();
    let id = v["run_id"].as_u64().unwrap();
    let forged = line
        .replace(&format!("\"run_id\":{id},"), "\"run_id\":4000,")
        .replace("\"cell_id\":0", "\"cell_id\":99")
        .replace("\"cell_id\":1", "\"cell_id\":99");
    truncate(&out, 3, &[forged]);
    resume_fails_at(
        &spec,
        &out,
        &["ledger.jsonl:4:1: cell_id: 99 is outside this sweep's cells"],
    );
}

#[test]
fn merge_checks_every_shard_record() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let out = dir.path().join("out");
    for k in 0..2 {
        run_sweep(&spec, &out, &["--shard", &format!("{k}/2")]);
    }
    let ledger = out.join("shards/shard-1-of-2.jsonl");
    let t = text(&ledger);
    let line = t.lines().next().unwrap();
    let first: serde_json::Value = serde_json::from_str(line).unwrap();
    let forged = line.replace(&format!("\"seed\":{}", first["seed"]), "\"seed\":12345");
    assert_ne!(forged, line);
    std::fs::write(&ledger, format!("{t}{forged}\n")).unwrap();
    srl()
        .arg("merge")
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "shard-1-of-2.jsonl:21:1: seed: 12345",
        ));
    assert!(!out.join("runs.csv").exists());
}

#[test]
fn every_shipped_spec_hash_is_pinned() {
    // Changing one of these is a visible, value-breaking decision: the canonical encoding
    // (src/spec/canonical.rs) or a shipped spec changed.
    let pinned = [
        ("cartpole-balance.toml", "0de4bf9badba416f"),
        ("cartpole-swingup.toml", "fc9de38ac54b3e61"),
        ("epsilon.toml", "7d2c3a0e25a66ba2"),
        ("smoke.toml", "3f658b20e8733019"),
        ("supervisor_fraction.toml", "3f3e5904d4df61f7"),
        ("waypoints.toml", "a087468c933f8fd3"),
    ];
    for (file, hash) in pinned {
        let spec = srl::spec::Spec::from_file(
            &repo(&format!("sweeps/{file}")),
            &srl::spec::Section::ALL,
            &[],
        )
        .unwrap();
        assert_eq!(srl::spec::canonical::hash(&spec), hash, "{file}");
    }
}

fn report_fails_at(out: &Path, expected: &str) {
    srl()
        .arg("report")
        .arg(out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(expected));
}

#[test]
fn report_checks_runs_csv_before_computing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    run_sweep(&repo("sweeps/smoke.toml"), &out, &[]);
    let runs = out.join("runs.csv");
    let good = text(&runs);
    let set = |t: String| std::fs::write(&runs, t).unwrap();
    let field = |n: usize, f: &dyn Fn(&mut Vec<String>)| {
        set(good
            .lines()
            .enumerate()
            .map(|(i, l)| {
                let mut fields: Vec<String> = l.split(',').map(String::from).collect();
                if i + 1 == n {
                    f(&mut fields);
                }
                fields.join(",")
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n")
    };
    // runs.csv columns: run_id,cell_id,task,epsilon,alpha,gamma,supervisor_fraction,
    // advice_episodes,waypoints,replicate,seed,episodes,converged,e_conv,e_find,total_steps
    set(good.replacen("e_find", "e_fnd", 1));
    report_fails_at(&out, "runs.csv:1: missing column `e_find`");
    field(3, &|f| {
        f[0] = "0".into();
        f[9] = "0".into();
    });
    report_fails_at(&out, "runs.csv:3: run_id: run 0 appears twice");
    set(good.lines().take(30).collect::<Vec<_>>().join("\n") + "\n");
    report_fails_at(&out, "cell 1 has 9 of the spec's 20 replicates");
    field(4, &|f| f[12] = "0".into());
    report_fails_at(&out, "runs.csv:4: converged: 0, but e_conv is");
    field(5, &|f| f[13] = "61".into());
    report_fails_at(&out, "runs.csv:5: e_conv: 61 is outside the budget 1..=60");
    field(6, &|f| {
        let e_conv: u32 = f[13].parse().unwrap();
        f[14] = (e_conv + 1).to_string();
    });
    report_fails_at(&out, "runs.csv:6: e_find:");
    field(7, &|f| f[1] = "1".into());
    report_fails_at(&out, "runs.csv:7: cell_id: 1, but run 5 belongs to cell 0");
    field(8, &|f| f[3] = "0.2".into());
    report_fails_at(&out, "runs.csv:8: epsilon: \"0.2\", but cell 0 has \"0.1\"");
    std::fs::write(&runs, &good).unwrap();
    let curves = out.join("curves.csv");
    let header = text(&curves).lines().next().unwrap().to_string();
    std::fs::write(&curves, header + "\n").unwrap();
    report_fails_at(&out, "curves.csv: has no rows");
    std::fs::write(&curves, "").unwrap();
    report_fails_at(&out, "curves.csv");
}

// ---------------------------------------------------------------------------------------------
// Nothing of the user's deleted
// ---------------------------------------------------------------------------------------------

#[test]
fn a_directory_with_only_a_spec_is_not_a_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    // The user copied the spec ahead of time: the run adopts it.
    std::fs::copy(repo("sweeps/smoke.toml"), out.join("spec.toml")).unwrap();
    run_sweep(&repo("sweeps/smoke.toml"), &out, &[]);
    assert!(out.join("runs.csv").exists());
    // Another spec in a fresh directory's spec.toml is refused, not overwritten.
    let other = dir.path().join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("spec.toml"), "task = \"gridworld\"\nseed = 99\n").unwrap();
    srl()
        .arg("run")
        .arg(repo("sweeps/smoke.toml"))
        .arg("--out")
        .arg(&other)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("the spec differs"));
    assert_eq!(
        text(&other.join("spec.toml")),
        "task = \"gridworld\"\nseed = 99\n"
    );
}

#[test]
fn force_removes_only_what_srl_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let out = dir.path().join("out");
    run_sweep(&spec, &out, &[]);
    for k in 0..2 {
        run_sweep(&spec, &out, &["--shard", &format!("{k}/2")]);
    }
    let mine = [
        "figures/cell1.png",
        "shards/README",
        "notes.txt",
        "figures/notes.md",
    ];
    for f in mine {
        std::fs::write(out.join(f), "the user's").unwrap();
    }
    run_sweep(&spec, &out, &["--force"]);
    for f in mine {
        assert_eq!(text(&out.join(f)), "the user's", "{f}");
    }
    assert!(!out.join("shards/shard-0-of-2.jsonl").exists());
    assert!(out.join("runs.csv").exists());
    assert!(out.join("figures/km_e_conv_cell001.svg").exists());
}

#[test]
fn a_run_never_overwrites_a_file_srl_did_not_write() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("report.md"), "my own notes").unwrap();
    for force in [false, true] {
        let mut c = srl();
        c.arg("run")
            .arg(repo("sweeps/smoke.toml"))
            .arg("--out")
            .arg(&out);
        if force {
            c.arg("--force");
        }
        c.assert().code(2).stderr(predicate::str::contains(
            "report.md exists but was not written by srl",
        ));
        assert_eq!(text(&out.join("report.md")), "my own notes");
    }
}

#[test]
fn names_that_are_not_plain_directory_names_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let dots = dir.path().join("...toml");
    std::fs::write(
        &dots,
        "task = \"gridworld\"\nreplicates = 2\nepisodes = 5\n",
    )
    .unwrap();
    srl()
        .current_dir(dir.path())
        .arg("run")
        .arg(&dots)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "...toml:1:1: name: the spec's file name gives the name \"..\"",
        ));
    assert!(!dir.path().join("figures").exists());
    assert!(!dir.path().join("runs.csv").exists());
    for (name, expected) in [
        ("\"..\"", "is not a directory name"),
        ("\"a/b\"", "contains a path separator"),
        ("\"\"", "is empty"),
        ("\".hidden\"", "starts with '.'"),
    ] {
        let spec = dir.path().join("named.toml");
        std::fs::write(&spec, format!("task = \"gridworld\"\nname = {name}\n")).unwrap();
        srl()
            .arg("validate")
            .arg(&spec)
            .assert()
            .code(2)
            .stderr(predicate::str::contains("named.toml:2:8: name:"))
            .stderr(predicate::str::contains(expected));
    }
    let long = dir.path().join("long.toml");
    std::fs::write(
        &long,
        format!("task = \"gridworld\"\nname = \"{}\"\n", "x".repeat(256)),
    )
    .unwrap();
    srl()
        .arg("validate")
        .arg(&long)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("longer than 255 bytes"));
}

// ---------------------------------------------------------------------------------------------
// Every stop a clean stop
// ---------------------------------------------------------------------------------------------

fn stops_cleanly_on(sig: &str) {
    let dir = tempfile::tempdir().unwrap();
    let spec = slow_spec(dir.path());
    let out = dir.path().join("out");
    let child = start(&["--jobs", "1"], &spec, &out);
    wait_until("two runs", || lines(&out.join("ledger.jsonl")) >= 2);
    signal(&child, sig);
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{sig}: {stderr}");
    assert!(stderr.contains("stopping:"), "{sig}: {stderr}");
    assert!(stderr.contains("--resume"), "{sig}: {stderr}");
    assert_untorn(&out.join("ledger.jsonl"));
    let saved = lines(&out.join("ledger.jsonl"));
    assert!(saved >= 2);
    run_sweep(&spec, &out, &["--resume"]);
    assert_eq!(text(&out.join("runs.csv")).lines().count(), 61);
}

#[test]
fn sigterm_stops_cleanly_like_sigint() {
    stops_cleanly_on("TERM");
}

#[test]
fn sighup_stops_cleanly_like_sigint() {
    stops_cleanly_on("HUP");
}

#[test]
fn a_second_signal_stops_at_once() {
    let dir = tempfile::tempdir().unwrap();
    // One long run: the first signal abandons it or waits for it; the second exits now.
    let spec = dir.path().join("long.toml");
    std::fs::write(
        &spec,
        "task = \"cartpole-swingup\"\nreplicates = 2\nepisodes = 200000\n[cartpole]\neval_every = 1000\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let child = start(&["--jobs", "1"], &spec, &out);
    wait_until("the run starts", || out.join("ledger.jsonl").exists());
    std::thread::sleep(Duration::from_millis(300));
    signal(&child, "INT");
    std::thread::sleep(Duration::from_millis(100));
    signal(&child, "INT");
    let started = Instant::now();
    let output = child.wait_with_output().unwrap();
    assert!(started.elapsed() < Duration::from_secs(5));
    assert_eq!(output.status.code(), Some(130));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("stopping"), "{stderr}");
}

#[test]
fn long_runs_in_flight_are_abandoned_on_the_first_signal() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("long.toml");
    std::fs::write(
        &spec,
        "task = \"cartpole-swingup\"\nreplicates = 2\nepisodes = 400000\n[cartpole]\neval_every = 1000\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let child = start(&["--jobs", "1"], &spec, &out);
    wait_until("the run starts", || out.join("ledger.jsonl").exists());
    std::thread::sleep(Duration::from_millis(5_500));
    signal(&child, "TERM");
    let started = Instant::now();
    let output = child.wait_with_output().unwrap();
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "abandoned, not finished"
    );
    assert_eq!(output.status.code(), Some(130));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("abandoning"), "{stderr}");
}

#[test]
fn a_signal_during_the_report_stops_it_and_report_rebuilds_it() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("heavy.toml");
    std::fs::write(
        &spec,
        "task = \"gridworld\"\nreplicates = 300\nepisodes = 60\n[sweep]\nsupervisor_fraction = [0.0, 1.0]\n\
         [report]\nbootstrap_resamples = 1000000\naa_splits = 10\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let child = start(&["--jobs", "1"], &spec, &out);
    wait_until("the report phase", || out.join("runs.csv").exists());
    std::thread::sleep(Duration::from_millis(200));
    signal(&child, "TERM");
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("srl-sweep report"), "{stderr}");
    assert!(!out.join("report.md").exists());
    srl().arg("report").arg(&out).assert().success();
    assert!(out.join("report.md").exists());
}

#[test]
fn jobs_are_capped_at_the_runs_and_warned_above_the_cores() {
    let dir = tempfile::tempdir().unwrap();
    let started = Instant::now();
    srl()
        .arg("run")
        .arg(repo("sweeps/smoke.toml"))
        .arg("--out")
        .arg(dir.path().join("out"))
        .args(["--jobs", "100000"])
        .assert()
        .success()
        .stderr(predicate::str::contains("--jobs 100000 is more than"))
        .stderr(predicate::str::contains("using 40"));
    assert!(started.elapsed() < Duration::from_secs(30));
}

// ---------------------------------------------------------------------------------------------
// Degenerate data reported, not misreported
// ---------------------------------------------------------------------------------------------

#[test]
fn one_replicate_gives_comparisons_without_intervals_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let spec = smoke_with(dir.path(), "one", |t| {
        t.replace("replicates = 20", "replicates = 1")
    });
    let out = dir.path().join("out");
    run_sweep(&spec, &out, &[]);
    let comparisons = text(&out.join("comparisons.csv"));
    assert_eq!(comparisons.lines().count(), 3, "{comparisons}");
    assert!(comparisons.contains(",one_replicate,"), "{comparisons}");
    let md = text(&out.join("report.md"));
    assert!(md.contains("one replicate per cell"), "{md}");
    assert!(!md.contains("No supervised cell has a baseline"));
}

#[test]
fn a_custom_map_is_judged_by_the_sets_its_cells_use() {
    let dir = tempfile::tempdir().unwrap();
    // 4×4, with a wall where the paper's first waypoint (6, 0) would be irrelevant anyway.
    let spec = dir.path().join("small.toml");
    std::fs::write(
        &spec,
        "task = \"gridworld\"\nreplicates = 3\nepisodes = 30\n[gridworld]\nmap = \"\"\"\nS...\n.##.\n....\n...G\n\"\"\"\nwaypoints = \"mine\"\n\
         [waypoints.mine]\nadvice = [[0, 0, \"right\"]]\n[sweep]\nsupervisor_fraction = [0.0, 1.0]\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    run_sweep(&spec, &out, &[]);
    assert!(!text(&out.join("report.md")).contains("Paper vs here"));
    // The paper's set on a map it does not fit is refused where a cell uses it.
    let uses_paper = dir.path().join("paper-set.toml");
    std::fs::write(
        &uses_paper,
        "task = \"gridworld\"\n[gridworld]\nmap = \"\"\"\nS...\n.##.\n....\n...G\n\"\"\"\n",
    )
    .unwrap();
    srl()
        .arg("validate")
        .arg(&uses_paper)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "the built-in waypoint set \"paper\" does not fit this map",
        ));
    // A user-defined set named `paper` does not silently replace the built-in one.
    let shadow = dir.path().join("shadow.toml");
    std::fs::write(
        &shadow,
        "task = \"gridworld\"\n[waypoints.paper]\nadvice = [[9, 0, \"up\"]]\n",
    )
    .unwrap();
    srl()
        .arg("validate")
        .arg(&shadow)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "shadow.toml:2:12: waypoints.paper: \"paper\" is the built-in set",
        ));
}

// ---------------------------------------------------------------------------------------------
// Shards for job arrays
// ---------------------------------------------------------------------------------------------

#[test]
fn auto_shards_take_k_from_the_job_array_and_rerun_without_resume() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let out = dir.path().join("out");
    for (var, k) in [("SLURM_ARRAY_TASK_ID", "0"), ("JOB_COMPLETION_INDEX", "1")] {
        srl()
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env(var, k)
            .arg("run")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .args(["--shard", "auto/3"])
            .assert()
            .success()
            .stderr(predicate::str::contains(format!(
                "shard {k}/3 (from {var}={k})"
            )));
    }
    // Shard 2 of 3 as task 0 of a second array with offset 2.
    srl()
        .env("SLURM_ARRAY_TASK_ID", "0")
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--shard", "auto/3", "--shard-offset", "2", "--quiet"])
        .assert()
        .success();
    assert!(out.join("shards/shard-2-of-3.json").exists());
    // A task index without N, or outside it, is refused.
    srl()
        .env("SLURM_ARRAY_TASK_ID", "5")
        .arg("run")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args(["--shard", "auto/3"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("must be less than N"));
    srl().arg("merge").arg(&out).assert().success();
    let manifest: serde_json::Value =
        serde_json::from_str(&text(&out.join("manifest.json"))).unwrap();
    let shards = manifest["shards"].as_array().unwrap();
    assert_eq!(shards.len(), 3);
    for s in shards {
        assert!(s["host"].is_string() && s["jobs"].as_u64().unwrap() >= 1);
        assert!(s["start_time"].is_string() && s["wall_seconds"].is_f64());
    }
    assert!(manifest["jobs"].as_u64().unwrap() >= 3);
}

#[test]
fn an_interrupted_shard_continues_when_run_again() {
    let dir = tempfile::tempdir().unwrap();
    let spec = slow_spec(dir.path());
    let out = dir.path().join("out");
    let child = start(&["--jobs", "1", "--shard", "0/2"], &spec, &out);
    let ledger = out.join("shards/shard-0-of-2.jsonl");
    wait_until("two runs", || lines(&ledger) >= 2);
    signal(&child, "TERM");
    assert_eq!(child.wait_with_output().unwrap().status.code(), Some(130));
    let saved = lines(&ledger);
    // Requeued: the same command, no --resume.
    run_sweep(&spec, &out, &["--shard", "0/2"]);
    assert!(lines(&ledger) == 30 && saved < 30);
}

#[test]
fn status_lists_what_to_resubmit_and_merge_refuses_with_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let spec = repo("sweeps/smoke.toml");
    let out = dir.path().join("out");
    for k in [0, 2] {
        run_sweep(&spec, &out, &["--shard", &format!("{k}/4")]);
    }
    let status = srl()
        .arg("status")
        .arg(&out)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let status = String::from_utf8(status).unwrap();
    assert!(
        status.contains("2 shards to resubmit: --array=1,3"),
        "{status}"
    );
    assert!(
        status.contains("--shard 1/4") && status.contains("--shard 3/4"),
        "{status}"
    );
    srl()
        .arg("merge")
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--array=1,3"))
        .stderr(predicate::str::contains("--shard 3/4"));
    // With the slurm scripts written, the resubmission command is the slurm one.
    srl()
        .arg("slurm")
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .args([
            "--shards",
            "4",
            "--cpus-per-task",
            "2",
            "--time",
            "00:10:00",
        ])
        .assert()
        .success()
        .stdout(predicate::str::contains("--dependency=afterok:"))
        .stdout(predicate::str::contains("--kill-on-invalid-dep=yes"));
    let array = text(&out.join("slurm/array.sbatch"));
    assert!(array.contains("#SBATCH --requeue"), "{array}");
    assert!(array.contains("#SBATCH --cpus-per-task=2") && array.contains("--time=00:10:00"));
    assert!(array.contains("--shard auto/4"), "{array}");
    srl()
        .arg("status")
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "--shards 4 --cpus-per-task 2 --time 00:10:00 --array 1,3 --submit",
        ));
}

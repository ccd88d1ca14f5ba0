//! A sharded sweep as a real SLURM job array, end to end: `srl-sweep slurm --submit` on a
//! single-node cluster started by `scripts/slurm-cluster.sh`, one task requeued while it runs,
//! another cancelled and resubmitted from `srl-sweep status`, the merge job waited for, and the
//! merged outputs compared byte for byte with a local run.
//!
//! Needs Debian's `slurmd slurmctld slurm-client munge` (installed by `scripts/setup.sh`) and
//! root. Where the setup could not install them it leaves its reason in
//! `target/setup-skipped/slurm` and this test says so and skips; without that note a missing
//! SLURM is a failure, never a silent pass.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_srl-sweep"))
}

fn have(program: &str) -> bool {
    [
        "/usr/sbin",
        "/usr/bin",
        "/sbin",
        "/bin",
        "/usr/local/bin",
        "/usr/local/sbin",
    ]
    .iter()
    .any(|d| Path::new(d).join(program).exists())
}

/// A running single-node cluster, stopped (every daemon by its pid) when dropped.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        let out = Command::new("bash")
            .arg(repo("scripts/slurm-cluster.sh"))
            .arg("start")
            .arg(dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "the cluster did not start: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        Cluster {
            dir: dir.to_path_buf(),
            conf: dir.join("slurm.conf"),
        }
    }

    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn output(&self, program: &str, args: &[&str]) -> String {
        let out = self.cmd(program).args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{program} {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).to_string()
    }

    /// The state of a job (or array task) in the queue, if it is still there.
    fn queued_state(&self, job: &str) -> Option<String> {
        let out = self
            .cmd("squeue")
            .args(["-h", "-j", job, "-o", "%T"])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).trim().to_string();
        (!text.is_empty()).then_some(text)
    }

    /// `JobState` as `scontrol show job` reports it (finished jobs stay for MinJobAge).
    fn final_state(&self, job: &str) -> String {
        let text = self.output("scontrol", &["show", "job", job]);
        text.split_whitespace()
            .find_map(|w| w.strip_prefix("JobState="))
            .unwrap_or("")
            .to_string()
    }

    fn wait(&self, what: &str, timeout: Duration, mut done: impl FnMut() -> bool) {
        let start = Instant::now();
        while !done() {
            if start.elapsed() > timeout {
                let squeue = self.output("squeue", &[]);
                panic!("timed out waiting for {what}\n{squeue}");
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(repo("scripts/slurm-cluster.sh"))
            .arg("stop")
            .arg(&self.dir)
            .status();
    }
}

fn lines(path: &Path) -> usize {
    std::fs::read_to_string(path).map_or(0, |t| t.matches('\n').count())
}

const SPEC: &str = "name = \"e2e\"\ntask = \"cartpole-swingup\"\nseed = 11\nreplicates = 100\n\
episodes = 12000\n[sweep]\nsupervisor_fraction = [0.0, 1.0]\n[cartpole]\neval_every = 1000\n\
[report]\naa_splits = 50\n";

#[test]
fn a_sharded_sweep_runs_as_a_slurm_job_array_and_merges_to_the_local_result() {
    if !have("slurmctld") || !have("slurmd") || !have("sbatch") || !have("munged") {
        let note = repo("target/setup-skipped/slurm");
        match std::fs::read_to_string(&note) {
            Ok(reason) => {
                eprintln!(
                    "SKIPPED: SLURM could not be installed here: {}",
                    reason.trim()
                );
                return;
            }
            Err(_) => panic!(
                "SLURM (slurmd, slurmctld, slurm-client, munge) is not installed: run scripts/setup.sh first (README, Setup)"
            ),
        }
    }
    let tmp = tempfile::tempdir().unwrap();
    let spec = tmp.path().join("e2e.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let out = tmp.path().join("out");
    let cluster = Cluster::start(&tmp.path().join("cluster"));

    let submitted = cluster.output(
        bin().to_str().unwrap(),
        &[
            "slurm",
            spec.to_str().unwrap(),
            "--shards",
            "4",
            "--out",
            out.to_str().unwrap(),
            "--submit",
        ],
    );
    let job_of = |prefix: &str, text: &str| -> String {
        text.lines()
            .find_map(|l| l.strip_prefix(prefix))
            .and_then(|l| l.split(':').next())
            .unwrap_or_else(|| panic!("no {prefix:?} in {text}"))
            .trim()
            .to_string()
    };
    let array = job_of("array job ", &submitted);
    let merge = job_of("merge job ", &submitted);
    let shard_ledger = |k: u64| out.join(format!("shards/shard-{k}-of-4.jsonl"));

    // Requeue task 1 while it runs: it is stopped and starts again from its ledger.
    let task1 = format!("{array}_1");
    cluster.wait(
        "task 1 running with runs saved",
        Duration::from_secs(60),
        || {
            cluster.queued_state(&task1).as_deref() == Some("RUNNING")
                && lines(&shard_ledger(1)) >= 2
        },
    );
    cluster.output("scontrol", &["requeue", &task1]);
    cluster.wait("task 1 back in the queue", Duration::from_secs(60), || {
        cluster.queued_state(&task1).as_deref() == Some("PENDING")
    });
    // SLURM holds a requeued job back for a while; let it start at once.
    cluster.output(
        "scontrol",
        &["update", &format!("JobId={task1}"), "StartTime=now"],
    );

    // Cancel task 2 while it runs: the merge job's dependency can then never be satisfied.
    let task2 = format!("{array}_2");
    cluster.wait(
        "task 2 running with runs saved",
        Duration::from_secs(60),
        || {
            cluster.queued_state(&task2).as_deref() == Some("RUNNING")
                && lines(&shard_ledger(2)) >= 2
        },
    );
    cluster.output("scancel", &[&task2]);
    cluster.wait(
        "the array to leave the queue",
        Duration::from_secs(180),
        || cluster.queued_state(&array).is_none(),
    );
    cluster.wait(
        "the first merge job to be cancelled",
        Duration::from_secs(30),
        || cluster.queued_state(&merge).is_none(),
    );
    assert_eq!(cluster.final_state(&merge), "CANCELLED");
    assert_eq!(cluster.final_state(&task1), "COMPLETED");
    assert!(!out.join("runs.csv").exists());

    // `status` names the cancelled shard and the exact command that resubmits it.
    let status = cluster.output(bin().to_str().unwrap(), &["status", out.to_str().unwrap()]);
    assert!(
        status.contains("1 shards to resubmit: --array=2"),
        "{status}"
    );
    let command = status
        .lines()
        .skip_while(|l| !l.starts_with("resubmit them"))
        .nth(1)
        .unwrap_or_else(|| panic!("no resubmission command in {status}"))
        .trim()
        .to_string();
    assert!(command.starts_with("srl-sweep slurm ") && command.contains("--array 2"));
    let bin_dir = bin().parent().unwrap().to_path_buf();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let resubmitted = cluster
        .cmd("sh")
        .args(["-c", &command])
        .env("PATH", path)
        .output()
        .unwrap();
    assert!(
        resubmitted.status.success(),
        "{}",
        String::from_utf8_lossy(&resubmitted.stderr)
    );
    let resubmitted = String::from_utf8_lossy(&resubmitted.stdout).to_string();
    let merge2 = job_of("merge job ", &resubmitted);
    cluster.wait("the second merge job", Duration::from_secs(180), || {
        cluster.queued_state(&merge2).is_none()
    });
    assert_eq!(
        cluster.final_state(&merge2),
        "COMPLETED",
        "{}",
        std::fs::read_to_string(out.join(format!("slurm/logs/merge-{merge2}.out")))
            .unwrap_or_default()
    );

    // The merged sweep is the local one, byte for byte.
    let local = tmp.path().join("local");
    let status = Command::new(bin())
        .args([
            "run",
            spec.to_str().unwrap(),
            "--out",
            local.to_str().unwrap(),
            "--quiet",
        ])
        .status()
        .unwrap();
    assert!(status.success());
    let mut files: Vec<String> = [
        "runs.csv",
        "curves.csv",
        "summary.csv",
        "comparisons.csv",
        "report.md",
        "report.json",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for e in std::fs::read_dir(local.join("figures")).unwrap() {
        files.push(format!(
            "figures/{}",
            e.unwrap().file_name().to_string_lossy()
        ));
    }
    for f in &files {
        let (a, b) = (
            std::fs::read(local.join(f)).unwrap(),
            std::fs::read(out.join(f)).unwrap(),
        );
        if a != b {
            let (a, b) = (String::from_utf8_lossy(&a), String::from_utf8_lossy(&b));
            let first = a.lines().zip(b.lines()).position(|(x, y)| x != y);
            let line = first.map_or(a.lines().count().min(b.lines().count()), |i| i);
            panic!(
                "{f} differs between the SLURM sweep and the local run at line {}:\n  local: {}\n  slurm: {}",
                line + 1,
                a.lines().nth(line).unwrap_or("(end of file)"),
                b.lines().nth(line).unwrap_or("(end of file)")
            );
        }
    }
    // The merged manifest says where the shards ran.
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["shards"].as_array().unwrap().len(), 4);
    drop(cluster);
}

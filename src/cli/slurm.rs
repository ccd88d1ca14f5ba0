//! `srl-sweep slurm`: writes a sweep's SLURM job-array script and merge script into its output
//! directory, prints the commands that submit them, and with `--submit` submits them.
//!
//! Each array task runs `srl-sweep run --shard auto/N`, which takes its shard from
//! `SLURM_ARRAY_TASK_ID` and continues from its ledger when requeued; SIGTERM (time limit,
//! `scancel`, preemption) stops it cleanly. The merge job runs after every task succeeded
//! (`--dependency=afterok`, cancelled if one fails for good) and waits for shards still running.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::error::{Error, Result};
use crate::files::{write_atomic, write_new};
use crate::spec::canonical;
use crate::sweep::{Experiment, SweepDir};
use crate::world::Worlds;
use serde::{Deserialize, Serialize};

/// SLURM's default `MaxArraySize`: task ids 0–1000.
pub const DEFAULT_MAX_ARRAY_SIZE: u64 = 1001;

/// Arguments of `srl-sweep slurm`.
#[derive(Debug, clap::Args)]
pub struct SlurmArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Number of shards (array tasks).
    #[arg(long)]
    pub shards: u64,
    /// Output directory shared by every task (default: `reports/<name>/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// CPUs per task (`sbatch -c`); each task runs that many worker threads.
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: u32,
    /// Time limit per task (`sbatch --time`, e.g. 01:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// Partition (`sbatch --partition`).
    #[arg(long)]
    pub partition: Option<String>,
    /// Run at most this many tasks at once (the array's `%` throttle).
    #[arg(long)]
    pub max_parallel: Option<u64>,
    /// The cluster's MaxArraySize: more shards are split over several arrays.
    #[arg(long, default_value_t = DEFAULT_MAX_ARRAY_SIZE)]
    pub max_array_size: u64,
    /// Submit only these shards, e.g. 2,5 (what `srl-sweep status` says to resubmit).
    #[arg(long, value_name = "LIST")]
    pub array: Option<String>,
    /// Set a spec key, e.g. --set agent.epsilon=0.2 (TOML syntax; repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Submit the array and the merge job with `sbatch`.
    #[arg(long)]
    pub submit: bool,
}

/// What `slurm` wrote, kept in `DIR/slurm/slurm.json` so that `status` can print the exact
/// resubmission command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlurmConfig {
    /// Number of shards.
    pub shards: u64,
    /// The sweep directory (absolute).
    pub dir: PathBuf,
    /// CPUs per task.
    pub cpus_per_task: u32,
    /// Time limit.
    pub time: Option<String>,
    /// Partition.
    pub partition: Option<String>,
    /// Throttle.
    pub max_parallel: Option<u64>,
    /// MaxArraySize.
    pub max_array_size: u64,
}

impl SlurmConfig {
    /// The configuration recorded in `dir`, if `slurm` wrote one.
    pub fn read(dir: &SweepDir) -> Option<SlurmConfig> {
        let text = std::fs::read_to_string(dir.file("slurm/slurm.json")).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// The `srl-sweep slurm` command that (re)submits `array` (all shards when `None`).
    pub fn command(&self, array: Option<&str>, submit: bool) -> String {
        let dir = self.dir.display().to_string();
        let mut c = format!(
            "srl-sweep slurm {} --out {} --shards {} --cpus-per-task {}",
            quote(&format!("{dir}/spec.toml")),
            quote(&dir),
            self.shards,
            self.cpus_per_task
        );
        if let Some(t) = &self.time {
            let _ = write!(c, " --time {}", quote(t));
        }
        if let Some(p) = &self.partition {
            let _ = write!(c, " --partition {}", quote(p));
        }
        if let Some(m) = self.max_parallel {
            let _ = write!(c, " --max-parallel {m}");
        }
        if self.max_array_size != DEFAULT_MAX_ARRAY_SIZE {
            let _ = write!(c, " --max-array-size {}", self.max_array_size);
        }
        if let Some(a) = array {
            let _ = write!(c, " --array {a}");
        }
        if submit {
            c.push_str(" --submit");
        }
        c
    }
}

/// A word for a POSIX shell: single-quoted unless it is plainly safe.
fn quote(word: &str) -> String {
    let safe = !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+:=@%,".contains(c));
    if safe {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

fn absolute(path: &Path) -> Result<PathBuf> {
    std::path::absolute(path).map_err(|e| Error::io(format!("resolving {}", path.display()), e))
}

/// Parses `2,5,7-9` into shard ids below `n`.
fn parse_list(text: &str, n: u64) -> Result<Vec<u64>> {
    let bad = |why: &str| Error::Input(format!("--array {text:?}: {why} (e.g. 2,5 or 0-3)"));
    let mut out = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (a, b) = part.split_once('-').unwrap_or((part, part));
        let (a, b): (u64, u64) = (
            a.parse().map_err(|_| bad("not a shard number"))?,
            b.parse().map_err(|_| bad("not a shard number"))?,
        );
        if a > b || b >= n {
            return Err(bad(&format!("shards are 0..{n}")));
        }
        out.extend(a..=b);
    }
    out.sort_unstable();
    out.dedup();
    if out.is_empty() {
        return Err(bad("no shard"));
    }
    Ok(out)
}

/// `0-3,7`: shard ids in SLURM's `--array` syntax, as task ids relative to `offset`.
fn ranges(ids: &[u64], offset: u64) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        let (a, b) = (ids[i] - offset, ids[j] - offset);
        parts.push(if a == b {
            a.to_string()
        } else {
            format!("{a}-{b}")
        });
        i = j + 1;
    }
    parts.join(",")
}

/// One `sbatch` of the array script: its task ids and the offset added to them.
struct ArrayPart {
    tasks: String,
    offset: u64,
}

fn array_parts(ids: &[u64], max_array_size: u64, throttle: Option<u64>) -> Vec<ArrayPart> {
    let mut parts = Vec::new();
    let mut start = 0;
    while start < ids.len() {
        let offset = ids[start] / max_array_size * max_array_size;
        let end = ids[start..]
            .iter()
            .position(|&k| k >= offset + max_array_size)
            .map_or(ids.len(), |p| start + p);
        let mut tasks = ranges(&ids[start..end], offset);
        if let Some(m) = throttle {
            let _ = write!(tasks, "%{m}");
        }
        parts.push(ArrayPart { tasks, offset });
        start = end;
    }
    parts
}

fn array_script(config: &SlurmConfig, name: &str, hash: &str, binary: &Path) -> String {
    let dir = config.dir.display().to_string();
    let mut s = String::new();
    let _ = writeln!(s, "#!/bin/bash");
    let _ = writeln!(
        s,
        "# srl sweep {name:?} (spec hash {hash}): one array task per shard, {} shards.",
        config.shards
    );
    let _ = writeln!(
        s,
        "# Written by `srl-sweep slurm`; submit with the commands it prints. A requeued or"
    );
    let _ = writeln!(
        s,
        "# resubmitted task continues from its shard's ledger; SIGTERM stops it cleanly."
    );
    let _ = writeln!(s, "#SBATCH --job-name={}", quote(&format!("srl-{name}")));
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", config.cpus_per_task);
    if let Some(t) = &config.time {
        let _ = writeln!(s, "#SBATCH --time={t}");
    }
    if let Some(p) = &config.partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    let _ = writeln!(s, "#SBATCH --requeue");
    let _ = writeln!(s, "#SBATCH --open-mode=append");
    let _ = writeln!(s, "#SBATCH --output={dir}/slurm/logs/%A_%a.out");
    let _ = writeln!(
        s,
        "exec {} run {} --out {} --shard auto/{} --shard-offset \"${{SRL_SHARD_OFFSET:-0}}\" --wait-lock 120",
        quote(&binary.display().to_string()),
        quote(&format!("{dir}/spec.toml")),
        quote(&dir),
        config.shards
    );
    s
}

fn merge_script(config: &SlurmConfig, name: &str, binary: &Path) -> String {
    let dir = config.dir.display().to_string();
    let mut s = String::new();
    let _ = writeln!(s, "#!/bin/bash");
    let _ = writeln!(
        s,
        "# srl sweep {name:?}: merges the shards and writes the report once every array task"
    );
    let _ = writeln!(
        s,
        "# succeeded (submitted with --dependency=afterok:ARRAY --kill-on-invalid-dep=yes)."
    );
    let _ = writeln!(
        s,
        "#SBATCH --job-name={}",
        quote(&format!("srl-{name}-merge"))
    );
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", config.cpus_per_task);
    if let Some(p) = &config.partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    let _ = writeln!(s, "#SBATCH --output={dir}/slurm/logs/merge-%j.out");
    let _ = writeln!(
        s,
        "exec {} merge {} --wait 600",
        quote(&binary.display().to_string()),
        quote(&dir)
    );
    s
}

fn sbatch(args: &[String]) -> Result<String> {
    let output = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .map_err(|e| Error::Failed(format!("running sbatch: {e} (is SLURM installed?)")))?;
    if !output.status.success() {
        return Err(Error::Failed(format!(
            "sbatch {} failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&output.stderr).trim()
        )));
    }
    let text = String::from_utf8_lossy(&output.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() {
        return Err(Error::Failed(format!("sbatch printed no job id: {text:?}")));
    }
    Ok(id)
}

/// `srl-sweep slurm`.
pub fn slurm(args: &SlurmArgs, worlds: &Worlds) -> Result<()> {
    let overrides = super::run::overrides(&args.set)?;
    let (spec, text) = super::read_sweep_spec(&args.spec, &overrides, worlds)?;
    let experiment = Experiment::new_in(spec, worlds)?;
    if let Some(seq) = &experiment.spec().sequential {
        return Err(Error::Input(format!(
            "{}: sequential replication (sweep.target_halfwidth on {}) plans each batch from every run before it, which a job array of shards does not have; run it with `srl-sweep run` in one job",
            args.spec.display(),
            seq.metric
        )));
    }
    let runs = experiment.n_runs();
    if args.shards == 0 || args.shards > runs {
        return Err(Error::Input(format!(
            "--shards {}: must be between 1 and the sweep's {runs} runs",
            args.shards
        )));
    }
    if args.max_array_size == 0 {
        return Err(Error::Input("--max-array-size must be at least 1".into()));
    }
    let ids = match &args.array {
        Some(list) => parse_list(list, args.shards)?,
        None => (0..args.shards).collect(),
    };
    let dir = SweepDir::new(absolute(
        SweepDir::for_spec(experiment.spec(), args.out.as_deref()).root(),
    )?);
    dir.create()?;
    dir.check_recorded(experiment.spec(), worlds)?;
    if write_new(&dir.spec_path(), text.as_bytes())? {
        dir.own("spec.toml")?;
    }
    let config = SlurmConfig {
        shards: args.shards,
        dir: dir.root().to_path_buf(),
        cpus_per_task: args.cpus_per_task.max(1),
        time: args.time.clone(),
        partition: args.partition.clone(),
        max_parallel: args.max_parallel,
        max_array_size: args.max_array_size,
    };
    let binary =
        std::env::current_exe().map_err(|e| Error::io("finding the srl-sweep binary", e))?;
    let slurm_dir = dir.file("slurm");
    std::fs::create_dir_all(slurm_dir.join("logs"))
        .map_err(|e| Error::io(format!("creating {}", slurm_dir.display()), e))?;
    let name = &experiment.spec().name;
    let hash = canonical::hash(experiment.spec());
    let array_path = slurm_dir.join("array.sbatch");
    let merge_path = slurm_dir.join("merge.sbatch");
    write_atomic(
        &array_path,
        array_script(&config, name, &hash, &binary).as_bytes(),
    )?;
    write_atomic(&merge_path, merge_script(&config, name, &binary).as_bytes())?;
    let mut json = serde_json::to_string_pretty(&config).expect("serialisable");
    json.push('\n');
    write_atomic(&slurm_dir.join("slurm.json"), json.as_bytes())?;

    let parts = array_parts(&ids, config.max_array_size, config.max_parallel);
    let part_args = |p: &ArrayPart| -> Vec<String> {
        vec![
            format!("--array={}", p.tasks),
            format!("--export=ALL,SRL_SHARD_OFFSET={}", p.offset),
            array_path.display().to_string(),
        ]
    };
    let merge_args = |deps: &str| -> Vec<String> {
        vec![
            format!("--dependency=afterok:{deps}"),
            "--kill-on-invalid-dep=yes".into(),
            merge_path.display().to_string(),
        ]
    };
    if !args.submit {
        let mut out = format!(
            "wrote {} and {}\nsubmit with:\n",
            array_path.display(),
            merge_path.display()
        );
        let mut deps = Vec::new();
        for (i, p) in parts.iter().enumerate() {
            let words: Vec<String> = part_args(p).iter().map(|w| quote(w)).collect();
            let _ = writeln!(out, "  a{i}=$(sbatch --parsable {})", words.join(" "));
            deps.push(format!("${{a{i}%%;*}}"));
        }
        let words: Vec<String> = merge_args(&deps.join(":"))
            .iter()
            .map(|w| {
                if w.contains('$') {
                    format!("\"{w}\"")
                } else {
                    quote(w)
                }
            })
            .collect();
        let _ = writeln!(out, "  sbatch {}", words.join(" "));
        let _ = writeln!(
            out,
            "or run: {}",
            config.command(args.array.as_deref(), true)
        );
        let _ = writeln!(
            out,
            "then follow it with: srl-sweep status {}",
            quote(&dir.root().display().to_string())
        );
        return super::write_stdout(out.as_bytes());
    }
    let mut jobs = Vec::new();
    for p in &parts {
        jobs.push(sbatch(&part_args(p))?);
    }
    let merge_job = sbatch(&merge_args(&jobs.join(":")))?;
    let mut out = String::new();
    for (job, p) in jobs.iter().zip(&parts) {
        let _ = writeln!(
            out,
            "array job {job}: tasks {} (shard offset {})",
            p.tasks, p.offset
        );
    }
    let _ = writeln!(out, "merge job {merge_job}: after {}", jobs.join(", "));
    let _ = writeln!(
        out,
        "follow it with: srl-sweep status {}",
        quote(&dir.root().display().to_string())
    );
    super::write_stdout(out.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_lists_become_array_ranges_split_at_the_array_size() {
        assert_eq!(parse_list("2,5,7-9", 10).unwrap(), vec![2, 5, 7, 8, 9]);
        assert!(parse_list("10", 10).is_err());
        assert_eq!(ranges(&[0, 1, 2, 5, 7, 8], 0), "0-2,5,7-8");
        let parts = array_parts(&(0..2500).collect::<Vec<_>>(), 1001, Some(8));
        let shown: Vec<(String, u64)> = parts.into_iter().map(|p| (p.tasks, p.offset)).collect();
        assert_eq!(
            shown,
            vec![
                ("0-1000%8".to_string(), 0),
                ("0-1000%8".to_string(), 1001),
                ("0-497%8".to_string(), 2002)
            ]
        );
        let parts = array_parts(&[3, 1500], 1001, None);
        assert_eq!(parts[1].tasks, "499");
        assert_eq!(parts[1].offset, 1001);
    }

    #[test]
    fn words_are_quoted_for_the_shell() {
        assert_eq!(quote("/tmp/a-b.toml"), "/tmp/a-b.toml");
        assert_eq!(quote("my dir"), "'my dir'");
        assert_eq!(quote("it's"), "'it'\\''s'");
    }
}

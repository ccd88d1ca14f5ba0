//! `srl-sweep status DIR`: where each shard of a sharded sweep stands, and the exact command
//! that resubmits the ones that are neither complete nor running.

use std::fmt::Write as _;
use std::path::PathBuf;

use crate::error::Result;
use crate::format::utc_timestamp;
use crate::sweep::SweepDir;
use crate::sweep::merge::{self as shard, SweepStatus};
use crate::world::Worlds;

use super::slurm::SlurmConfig;

/// Arguments of `srl-sweep status`.
#[derive(Debug, clap::Args)]
pub struct StatusArgs {
    /// The sweep's output directory.
    pub dir: PathBuf,
    /// Number of shards (needed only when no shard has written anything yet and the directory
    /// has no `slurm/` scripts).
    #[arg(long)]
    pub shards: Option<u64>,
}

/// `srl-sweep status`.
pub fn status(args: &StatusArgs, worlds: &Worlds) -> Result<()> {
    let dir = SweepDir::new(&args.dir);
    let experiment = dir.recorded_experiment(worlds)?;
    let n = args
        .shards
        .or_else(|| SlurmConfig::read(&dir).map(|c| c.shards));
    let status = shard::status(&dir, &experiment, n)?;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: sweep {:?}, {} runs in {} shards",
        dir.root().display(),
        experiment.spec().name,
        experiment.n_runs(),
        status.n
    );
    out.push_str(&describe(&dir, &status));
    super::write_stdout(out.as_bytes())
}

/// The table of shards and, when some must be resubmitted, the commands that do it.
pub fn describe(dir: &SweepDir, status: &SweepStatus) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "shard  runs done / total  state     last write");
    for s in &status.shards {
        let state = if s.complete {
            "complete"
        } else if s.running {
            "running"
        } else if s.done == 0 {
            "missing"
        } else {
            "stopped"
        };
        let last = s.last_write.map_or("-".into(), utc_timestamp);
        let _ = writeln!(
            out,
            "{:>5}  {:>10} / {:<5}  {state:<8}  {last}",
            s.shard.k, s.done, s.total
        );
    }
    let resubmit = status.to_resubmit();
    let running = status.shards.iter().filter(|s| s.running).count();
    if resubmit.is_empty() {
        if status.complete() {
            let _ = writeln!(
                out,
                "every shard is complete; merge with: srl-sweep merge {}",
                dir.root().display()
            );
        } else {
            let _ = writeln!(out, "{running} shards are running; nothing to resubmit");
        }
        return out;
    }
    let list = SweepStatus::array_list(&resubmit);
    let _ = writeln!(out, "{} shards to resubmit: --array={list}", resubmit.len());
    match SlurmConfig::read(dir) {
        Some(config) => {
            let _ = writeln!(
                out,
                "resubmit them (and a merge job that waits for them) with:\n  {}",
                config.command(Some(&list), true)
            );
        }
        None => {
            let _ = writeln!(out, "run them with:");
            for k in &resubmit {
                let _ = writeln!(
                    out,
                    "  srl-sweep run {} --out {} --shard {k}/{}",
                    dir.spec_path().display(),
                    dir.root().display(),
                    status.n
                );
            }
        }
    }
    out
}

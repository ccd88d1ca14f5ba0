//! `srl-sweep merge DIR`: checks and merges the shards of a sharded sweep, then reports.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::sweep::SweepDir;
use crate::sweep::merge as shard;
use crate::world::Worlds;

use super::signal::Signals;

/// Arguments of `srl-sweep merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The sweep's output directory (holding shards/).
    pub dir: PathBuf,
    /// Wait up to this many seconds for shards that are still running (a merge job started
    /// while a requeued task finishes).
    #[arg(long, value_name = "SECONDS", default_value_t = 0)]
    pub wait: u64,
    /// Write runs.csv, curves.csv and manifest.json only; `srl-sweep report DIR` later.
    #[arg(long)]
    pub no_report: bool,
    /// How the report looks.
    #[command(flatten)]
    pub look: super::report::LookArgs,
}

/// `srl-sweep merge`.
pub fn merge(args: &MergeArgs, worlds: &Worlds) -> Result<()> {
    let signals = Signals::install();
    let dir = SweepDir::new(&args.dir);
    let experiment = dir.recorded_experiment(worlds)?;
    let started = Instant::now();
    shard::wait_for_shards(&dir, &experiment, Duration::from_secs(args.wait))?;
    // Shards release the directory's shared lock as they exit.
    let left = Duration::from_secs(args.wait).saturating_sub(started.elapsed());
    let _lock = dir.lock_exclusive(left.max(Duration::from_secs(5)))?;
    match shard::merge(&dir, &experiment)? {
        Ok(merged) => {
            eprintln!(
                "merged {} shards: {} runs into {}",
                merged.shards,
                merged.runs,
                dir.file("runs.csv").display()
            );
            if args.no_report {
                return Ok(());
            }
            super::report::write_report(&dir, false, None, &args.look.options(), &signals, worlds)
        }
        Err(shard::Unfinished(status)) => Err(Error::Input(format!(
            "{}: not every shard is complete; nothing was merged\n{}",
            dir.root().display(),
            super::status::describe(&dir, &status)
        ))),
    }
}

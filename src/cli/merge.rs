//! `srl-sweep merge DIR`: checks and merges the shards of a sharded sweep, then reports.

use std::path::PathBuf;

use srl::error::Result;
use srl::sweep::SweepDir;
use srl::sweep::shard;

/// Arguments of `srl-sweep merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The sweep's output directory (holding shards/).
    pub dir: PathBuf,
}

/// `srl-sweep merge`.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let dir = SweepDir::new(&args.dir);
    let merged = shard::merge(&dir)?;
    eprintln!(
        "merged {} shards: {} runs into {}",
        merged.shards,
        merged.runs,
        dir.file("runs.csv").display()
    );
    super::report::write_report(&dir, false, None)
}

//! `srl-sweep report DIR`: recomputes every report file of a sweep directory.

use std::path::PathBuf;

use srl::error::{Error, Result};
use srl::report::{self, ReportModel};
use srl::sweep::SweepDir;

/// Arguments of `srl-sweep report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The sweep's output directory.
    pub dir: PathBuf,
    /// Worker threads (default: SLURM_CPUS_PER_TASK if set, else the available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
}

/// `srl-sweep report`.
pub fn report(args: &ReportArgs) -> Result<()> {
    write_report(&SweepDir::new(&args.dir), false, args.jobs)
}

/// Writes the report of `dir` and says where it is (unless `quiet`). The bootstrap work runs on
/// a pool of `jobs` threads (resolved like `run --jobs`).
pub fn write_report(dir: &SweepDir, quiet: bool, jobs: Option<usize>) -> Result<()> {
    let started = std::time::Instant::now();
    let jobs = super::resolve_jobs(jobs)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Failed(format!("starting {jobs} worker threads: {e}")))?;
    pool.install(|| {
        let inputs = report::load(dir)?;
        let model = ReportModel::build(&inputs.experiment, &inputs.runs, &inputs.curves);
        report::write(dir, &model)
    })?;
    if !quiet {
        eprintln!(
            "report: {} ({:.2} s)",
            dir.file("report.md").display(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

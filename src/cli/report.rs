//! `srl-sweep report DIR`: recomputes every report file of a sweep directory.

use std::path::PathBuf;
use std::time::Duration;

use crate::error::{Error, Result};
use crate::report::{self, ReportModel, ReportOptions};
use crate::sweep::SweepDir;
use crate::world::Worlds;

use super::signal::Signals;

/// Arguments of `srl-sweep report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The sweep's output directory.
    pub dir: PathBuf,
    /// Worker threads (default: SLURM_CPUS_PER_TASK if set, else the available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// How the report looks.
    #[command(flatten)]
    pub look: LookArgs,
}

/// How the report looks: options of `run`, `merge` and `report`.
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct LookArgs {
    /// Also draw every supervised cell's learning and Kaplan–Meier curves against its baseline.
    #[arg(long)]
    pub per_cell_figures: bool,
    /// A quick draft: 1 000 bootstrap resamples instead of the spec's, marked DRAFT in the
    /// report; `srl-sweep report DIR` without it writes the final one.
    #[arg(long)]
    pub draft: bool,
}

impl LookArgs {
    /// The report options these flags ask for.
    pub fn options(&self) -> ReportOptions {
        ReportOptions {
            per_cell_figures: self.per_cell_figures,
            draft_resamples: self.draft.then_some(DRAFT_RESAMPLES),
        }
    }
}

/// Bootstrap resamples of a `--draft` report.
pub const DRAFT_RESAMPLES: u32 = 1_000;

/// `srl-sweep report`.
pub fn report(args: &ReportArgs, worlds: &Worlds) -> Result<()> {
    let signals = Signals::install();
    let dir = SweepDir::new(&args.dir);
    if !dir.spec_path().exists() {
        return Err(Error::Input(format!(
            "{}: no spec.toml; is this a sweep directory?",
            dir.root().display()
        )));
    }
    let _lock = dir.lock_exclusive(Duration::ZERO)?;
    write_report(
        &dir,
        false,
        args.jobs,
        &args.look.options(),
        &signals,
        worlds,
    )
}

/// Writes the report of `dir` and says where it is (unless `quiet`); the caller holds the
/// directory's lock. The bootstrap work runs on a pool of `jobs` threads (resolved like
/// `run --jobs`); a signal stops it with exit code 130.
pub fn write_report(
    dir: &SweepDir,
    quiet: bool,
    jobs: Option<usize>,
    options: &ReportOptions,
    signals: &Signals,
    worlds: &Worlds,
) -> Result<()> {
    signals.reporting();
    let started = std::time::Instant::now();
    let jobs = super::resolve_jobs(jobs)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Failed(format!("starting {jobs} worker threads: {e}")))?;
    pool.install(|| {
        let inputs = report::load(dir, worlds)?;
        if !quiet {
            let resamples = options
                .draft_resamples
                .unwrap_or(inputs.experiment.spec().report.bootstrap_resamples);
            eprintln!(
                "report: {} runs in {} cells, {resamples} bootstrap resamples{} ...",
                inputs.runs.len(),
                inputs.experiment.cells().len(),
                if options.draft_resamples.is_some() { " (draft)" } else { "" }
            );
        }
        let model = ReportModel::build(
            &inputs.experiment,
            &inputs.runs,
            &inputs.curves,
            &inputs.trace,
            options,
            &signals.flags.stop,
        )
        .ok_or_else(|| {
            Error::Interrupted(format!(
                "interrupted: the report was not written; the runs are complete; rebuild it with:\n  srl-sweep report {}",
                dir.root().display()
            ))
        })?;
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

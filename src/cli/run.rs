//! `srl-sweep run`: the arguments of a sweep ([`crate::sweep::run()`]), its events as text,
//! then its report.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

use crate::error::{Error, Result};
use crate::report::sequential::SequentialPlanner;
use crate::spec::Override;
use crate::sweep::shard::{Shard, TASK_INDEX_VARIABLES};
use crate::sweep::{Event, Experiment, Finish, RunOptions, SweepDir};
use crate::world::Worlds;

use super::progress::ProgressDisplay;
use super::signal::Signals;

/// Arguments of `srl-sweep run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Output directory (default: `reports/<name>/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: SLURM_CPUS_PER_TASK if set, else the available cores; never
    /// more than the runs to do).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Continue a sweep in an existing directory, skipping finished runs.
    #[arg(long)]
    pub resume: bool,
    /// Discard the sweep in an existing directory (only the files srl wrote) and start over.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Run only shard K of N (0 ≤ K < N), e.g. 2/8; `auto/N` takes K from the job array
    /// (SLURM_ARRAY_TASK_ID, or JOB_COMPLETION_INDEX). A shard run again continues from its
    /// ledger without --resume.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Added to K (for sweeps split over several job arrays of at most 1 001 tasks).
    #[arg(long, value_name = "OFFSET", default_value_t = 0, requires = "shard")]
    pub shard_offset: u64,
    /// Wait up to this many seconds for another process writing the same directory or shard to
    /// finish (a requeued task whose stale copy is still stopping), instead of refusing at once.
    #[arg(long, value_name = "SECONDS", default_value_t = 0)]
    pub wait_lock: u64,
    /// Set a spec key, e.g. --set agent.epsilon=0.2 (TOML syntax; repeatable; recorded in the
    /// stored spec.toml).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Also write every run's learning curve (curves_runs.csv, long format).
    #[arg(long)]
    pub save_curves: bool,
    /// Skip the report (runs.csv, curves.csv and manifest.json only; `srl-sweep report DIR`
    /// writes it later).
    #[arg(long)]
    pub no_report: bool,
    /// How the report looks.
    #[command(flatten)]
    pub look: super::report::LookArgs,
}

/// The overrides of `--set`.
pub fn overrides(set: &[String]) -> Result<Vec<Override>> {
    set.iter()
        .map(|s| Override::parse_set(s).map_err(Error::Input))
        .collect()
}

/// `srl-sweep run`.
pub fn run(args: &RunArgs, worlds: &Worlds) -> Result<()> {
    let signals = Signals::install();
    let overrides = overrides(&args.set)?;
    let (spec, spec_text) = super::read_sweep_spec(&args.spec, &overrides, worlds)?;
    let shard = args
        .shard
        .as_deref()
        .map(|s| Shard::parse(s, args.shard_offset))
        .transpose()?;
    if let (Some(s), Some(text)) = (&shard, &args.shard)
        && text.starts_with("auto")
        && !args.quiet
    {
        let source = TASK_INDEX_VARIABLES
            .iter()
            .find_map(|v| std::env::var(v).ok().map(|x| format!("{v}={x}")))
            .unwrap_or_default();
        eprintln!("shard {}/{} (from {source})", s.k, s.n);
    }
    let jobs = super::resolve_jobs(args.jobs)?;
    let dir = SweepDir::for_spec(&spec, args.out.as_deref());
    let experiment = Experiment::new_in(spec, worlds)?;
    let options = RunOptions {
        jobs,
        resume: args.resume,
        force: args.force,
        shard,
        wait_lock: Duration::from_secs(args.wait_lock),
        save_curves: args.save_curves,
        spec_text,
    };
    let display: Mutex<Option<ProgressDisplay>> = Mutex::new(None);
    let quiet = args.quiet;
    let on_event = |event: Event| match event {
        Event::TooManyJobs {
            requested,
            cores,
            jobs,
        } => {
            if !quiet {
                eprintln!(
                    "warning: --jobs {requested} is more than the {cores} available cores; using {jobs}"
                );
            }
        }
        Event::StageStarted { pending, .. } => {
            *display.lock().expect("display") = ProgressDisplay::new(quiet, pending);
        }
        Event::Progress { jobs, progress } => {
            signals.progress(jobs, progress.done, progress.in_flight);
            if let Some(d) = &*display.lock().expect("display") {
                d.update(progress);
            }
        }
        Event::StageEnded => {
            if let Some(d) = display.lock().expect("display").take() {
                d.finish();
            }
        }
        Event::Planned {
            batches,
            runs,
            lo,
            hi,
            complete,
        } => {
            if !quiet {
                if complete {
                    eprintln!(
                        "sequential replication: done after {batches} batches, {runs} runs ({lo}–{hi} per cell)"
                    );
                } else {
                    eprintln!(
                        "sequential replication, batch {batches}: {runs} runs ({lo}–{hi} per cell)"
                    );
                }
            }
        }
    };
    let finish = crate::sweep::run(
        &experiment,
        &dir,
        &options,
        worlds,
        &SequentialPlanner,
        &signals.flags,
        &on_event,
    )?;
    match finish {
        Finish::AlreadyComplete => {
            if let (Some(s), false) = (shard, quiet) {
                eprintln!(
                    "shard {}/{} of {} is already complete; nothing to do",
                    s.k,
                    s.n,
                    dir.root().display()
                );
            }
        }
        Finish::Interrupted {
            saved,
            planned,
            ledger,
        } => {
            let mut again = format!(
                "srl-sweep run {} --out {}",
                args.spec.display(),
                dir.root().display()
            );
            if shard.is_none() {
                again.push_str(" --resume");
            }
            for s in &args.set {
                again.push_str(&format!(" --set {s}"));
            }
            if let Some(s) = &shard {
                again.push_str(&format!(" --shard {}/{}", s.k, s.n));
            }
            return Err(Error::Interrupted(format!(
                "interrupted: {saved} of {planned} runs are saved in {}; continue with:\n  {again}",
                ledger.display()
            )));
        }
        Finish::ShardComplete { runs, wall_seconds } => {
            if let (Some(s), false) = (shard, quiet) {
                eprintln!(
                    "shard {}/{}: {runs} runs in {wall_seconds:.2} s; when every shard is done: srl-sweep merge {}",
                    s.k,
                    s.n,
                    dir.root().display()
                );
            }
        }
        Finish::Complete {
            runs,
            computed,
            wall_seconds,
            jobs,
        } => {
            if !args.no_report {
                super::report::write_report(
                    &dir,
                    args.quiet,
                    Some(jobs),
                    &args.look.options(),
                    &signals,
                    worlds,
                )?;
            }
            if !quiet {
                eprintln!(
                    "{runs} runs ({computed} now) in {wall_seconds:.2} s wall with {jobs} jobs; results in {}",
                    dir.root().display()
                );
            }
        }
    }
    Ok(())
}

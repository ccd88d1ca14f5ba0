//! `srl-sweep run`: the parallel, resumable, shardable sweep, then its report.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Instant, SystemTime};

use srl::error::{Error, Result};
use srl::files::write_atomic;
use srl::spec::Override;
use srl::spec::document::apply_overrides;
use srl::sweep::finalize::{Timing, finalize};
use srl::sweep::ledger::{LedgerEntry, LedgerWriter, read_ledger};
use srl::sweep::shard::Shard;
use srl::sweep::{Experiment, SweepDir, execute};

use super::progress::ProgressDisplay;

/// Arguments of `srl-sweep run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Output directory (default: `reports/<name>/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: SLURM_CPUS_PER_TASK if set, else the available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Continue a sweep in an existing directory, skipping finished runs.
    #[arg(long)]
    pub resume: bool,
    /// Discard the sweep in an existing directory and start over.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Run only shard K of N (0 ≤ K < N), e.g. 2/8.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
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
}

/// The overrides of `--set`.
pub fn overrides(set: &[String]) -> Result<Vec<Override>> {
    set.iter()
        .map(|s| Override::parse_set(s).map_err(Error::Input))
        .collect()
}

/// `srl-sweep run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let overrides = overrides(&args.set)?;
    let spec = super::load_sweep_spec(&args.spec, &overrides)?;
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let jobs = super::resolve_jobs(args.jobs)?;
    let dir = SweepDir::for_spec(&spec, args.out.as_deref());
    if dir.root().exists() && !dir.root().is_dir() {
        return Err(Error::Input(format!(
            "{}: the output path exists and is not a directory",
            dir.root().display()
        )));
    }
    let spec_text = std::fs::read_to_string(&args.spec)
        .map_err(|e| Error::io(format!("reading {}", args.spec.display()), e))?;
    let spec_text = apply_overrides(&spec_text, &overrides)
        .map_err(|e| Error::Input(format!("{}: {e}", args.spec.display())))?;
    let experiment = Experiment::new(spec)?;

    let ledger_path = match &shard {
        None => dir.ledger_path(),
        Some(s) => s.ledger_path(&dir),
    };
    // Refuse before computing anything.
    let owned_exists = match &shard {
        None => dir.holds_sweep(),
        Some(s) => s.ledger_path(&dir).exists() || s.csv_path(&dir).exists(),
    };
    if owned_exists && !args.resume && !args.force {
        let what = match &shard {
            None => format!("{} already holds a sweep", dir.root().display()),
            Some(s) => format!("{} already exists", s.csv_path(&dir).display()),
        };
        return Err(Error::Input(format!(
            "{what}; use --resume to continue it or --force to discard it (or choose another --out)"
        )));
    }
    if args.force && owned_exists {
        match &shard {
            None => dir.remove_sweep_files()?,
            Some(s) => s.remove_files(&dir)?,
        }
    }
    // The spec recorded in the directory must match (for a resume, and for every shard).
    let recorded = if args.force && shard.is_none() {
        false
    } else {
        dir.check_recorded(experiment.spec())?
    };
    std::fs::create_dir_all(dir.root())
        .map_err(|e| Error::io(format!("creating {}", dir.root().display()), e))?;
    if shard.is_some() {
        std::fs::create_dir_all(dir.shards_dir())
            .map_err(|e| Error::io(format!("creating {}", dir.shards_dir().display()), e))?;
    }
    if !recorded {
        write_atomic(&dir.spec_path(), spec_text.as_bytes())?;
    }

    let ledger = read_ledger(&ledger_path)?;
    let total = experiment.n_runs();
    let mine: Vec<u64> = (0..total)
        .filter(|id| shard.as_ref().is_none_or(|s| s.owns(*id)))
        .collect();
    let pending: Vec<u64> = mine
        .iter()
        .copied()
        .filter(|id| !ledger.entries.contains_key(id))
        .collect();
    let already = (mine.len() - pending.len()) as u64;

    let start_time = SystemTime::now();
    let started = Instant::now();
    let mut writer = LedgerWriter::open(&ledger_path, ledger.complete_len)?;
    drop(ledger);
    let stop = Arc::new(AtomicBool::new(false));
    let on_signal = Arc::clone(&stop);
    let _ = ctrlc::set_handler(move || on_signal.store(true, Ordering::SeqCst));

    let display = ProgressDisplay::new(args.quiet, pending.len() as u64);
    let executed = execute(&experiment, &pending, jobs, &mut writer, &stop, &|p| {
        if let Some(d) = &display {
            d.update(p);
        }
    });
    if let Some(d) = &display {
        d.finish();
    }
    let executed = executed?;
    let wall = started.elapsed().as_secs_f64();
    if executed.stopped {
        let mut resume = format!(
            "srl-sweep run {} --out {} --resume",
            args.spec.display(),
            dir.root().display()
        );
        for s in &args.set {
            resume.push_str(&format!(" --set {s}"));
        }
        if let Some(s) = &args.shard {
            resume.push_str(&format!(" --shard {s}"));
        }
        return Err(Error::Interrupted(format!(
            "interrupted: {} of {} runs are saved in {}; resume with:\n  {resume}",
            already + executed.runs,
            mine.len(),
            ledger_path.display()
        )));
    }

    let timing = Timing {
        start_time,
        end_time: SystemTime::now(),
        wall_seconds: wall,
        runs_this_invocation: executed.runs,
        env_steps_this_invocation: executed.env_steps,
        jobs,
    };
    match &shard {
        Some(s) => {
            s.finish(&dir, &experiment, &timing)?;
            if !args.quiet {
                eprintln!(
                    "shard {}/{}: {} runs in {:.2} s; when every shard is done: srl-sweep merge {}",
                    s.k,
                    s.n,
                    mine.len(),
                    wall,
                    dir.root().display()
                );
            }
        }
        None => {
            let ledger = read_ledger(&ledger_path)?;
            let entries: Vec<&LedgerEntry> = ledger.entries.values().collect();
            finalize(&dir, &experiment, &entries, &timing, args.save_curves)?;
            drop(ledger);
            super::report::write_report(&dir, args.quiet, Some(jobs))?;
            if !args.quiet {
                eprintln!(
                    "{} runs ({} now) in {:.2} s wall with {jobs} jobs; results in {}",
                    total,
                    executed.runs,
                    wall,
                    dir.root().display()
                );
            }
        }
    }
    Ok(())
}

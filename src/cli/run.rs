//! `srl-sweep run`: the parallel, resumable, shardable sweep, then its report.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

use srl::error::{Error, Result};
use srl::files::{write_atomic, write_new};
use srl::report::analysis::bootstrap_config;
use srl::report::sequential::{self, SequentialPlan};
use srl::spec::Override;
use srl::spec::document::apply_overrides;
use srl::sweep::finalize::{Collection, Timing, WorkerFold, finalize, manifest, with_history};
use srl::sweep::ledger::{Expectation, LedgerWriter, scan};
use srl::sweep::lock::{Lock, Mode};
use srl::sweep::merge::ShardFiles;
use srl::sweep::shard::{Shard, TASK_INDEX_VARIABLES};
use srl::sweep::{CacheLine, Experiment, Plan, SweepDir, WorkerEvent, execute};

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
    #[command(flatten)]
    pub look: super::report::LookArgs,
}

/// The overrides of `--set`.
pub fn overrides(set: &[String]) -> Result<Vec<Override>> {
    set.iter()
        .map(|s| Override::parse_set(s).map_err(Error::Input))
        .collect()
}

/// The worker count for `pending` runs: never more than the runs, and a warning above the
/// machine's cores.
fn cap_jobs(requested: usize, pending: usize, quiet: bool) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = requested.min(pending.max(1));
    if requested > cores && !quiet {
        eprintln!(
            "warning: --jobs {requested} is more than the {cores} available cores; using {jobs}"
        );
    }
    jobs
}

/// `srl-sweep run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let signals = Signals::install();
    let overrides = overrides(&args.set)?;
    let spec = super::load_sweep_spec(&args.spec, &overrides)?;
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
    if shard.is_some()
        && let Some(seq) = &spec.sequential
    {
        return Err(Error::Input(format!(
            "{}: sequential replication (sweep.target_halfwidth on {}) plans its second stage from every pilot run, which one shard does not have; run it without --shard",
            args.spec.display(),
            seq.metric
        )));
    }
    let requested_jobs = super::resolve_jobs(args.jobs)?;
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

    // One writer: lock first, then look at the directory.
    let wait = Duration::from_secs(args.wait_lock);
    let _dir_lock = match shard {
        None => dir.lock_exclusive(wait)?,
        Some(_) => dir.lock_shared(wait)?,
    };
    let files = shard.map(|s| ShardFiles::new(&dir, s));
    let _shard_lock = match (&shard, &files) {
        (Some(s), Some(files)) => {
            std::fs::create_dir_all(dir.shards_dir())
                .map_err(|e| Error::io(format!("creating {}", dir.shards_dir().display()), e))?;
            let path = files.lock_path();
            Some(Lock::take(&path, Mode::Exclusive, wait)?.ok_or_else(|| {
                Error::Input(format!(
                    "shard {}/{} of {} is being written by {}",
                    s.k,
                    s.n,
                    dir.root().display(),
                    Lock::holder(&path)
                ))
            })?)
        }
        _ => None,
    };

    let recorded = match &shard {
        None => {
            let holds = dir.holds_sweep();
            if holds && !args.resume && !args.force {
                return Err(Error::Input(format!(
                    "{} already holds a sweep; use --resume to continue it or --force to discard it (or choose another --out)",
                    dir.root().display()
                )));
            }
            if args.force && holds {
                dir.remove_sweep_files()?;
            }
            if !(args.resume && holds) {
                let foreign = dir.foreign_files();
                if let Some(first) = foreign.first() {
                    return Err(Error::Input(format!(
                        "{} exists but was not written by srl; move it (or choose another --out): srl never overwrites files it did not write",
                        first.display()
                    )));
                }
            }
            !args.force && dir.check_recorded(experiment.spec())?
        }
        Some(s) => {
            let files = files.expect("a shard has files");
            if args.force {
                files.remove_files()?;
            } else if files.completed(&experiment).is_some() {
                if !args.quiet {
                    eprintln!(
                        "shard {}/{} of {} is already complete; nothing to do",
                        s.k,
                        s.n,
                        dir.root().display()
                    );
                }
                return Ok(());
            }
            dir.check_recorded(experiment.spec())?
        }
    };
    dir.create()?;
    if !recorded || shard.is_none() {
        match shard {
            None => {
                // The spec as run: a resume with more replicates (the same experiment) records
                // the new count.
                dir.own("spec.toml")?;
                write_atomic(&dir.spec_path(), spec_text.as_bytes())?;
            }
            Some(_) => {
                // Shards started together: the first writes the spec, the others check it.
                if write_new(&dir.spec_path(), spec_text.as_bytes())? {
                    dir.own("spec.toml")?;
                }
                dir.check_recorded(experiment.spec())?;
            }
        }
    }

    let ledger_path = files.map_or_else(|| dir.ledger_path(), |f| f.ledger_path());
    if shard.is_none() {
        dir.own("ledger.jsonl")?;
    }
    let expect = Expectation::new(&experiment, shard);
    let base_plan = experiment.base_plan();
    let start_time = SystemTime::now();
    let started = Instant::now();
    // The ledger is read once, into what the outputs need; new runs are folded in as they are
    // written, so nothing is read back at the end.
    let mut collection = Collection::new(&experiment, args.save_curves && shard.is_none());
    let scanned = scan(&ledger_path, &expect, |e| {
        collection.add(e);
        Ok(())
    })?;
    let writer = LedgerWriter::open(&ledger_path, scanned.complete_len)?;
    let mut stage = Stage {
        experiment: &experiment,
        shard,
        writer,
        collection: Mutex::new(collection),
        signals: &signals,
        requested_jobs,
        quiet: args.quiet,
        executed_runs: 0,
        executed_steps: 0,
        jobs: 1,
    };
    let mut outcome = stage.run(&base_plan)?;
    let mut plan = base_plan;
    // Sequential replication: each batch's runs plan the next, until none asks for more.
    while outcome.complete
        && let Some(next) = {
            let collection = stage.collection.lock().expect("collection");
            sequential_plan(&experiment, &collection)
        }
    {
        if !args.quiet {
            let per_cell = next.plan.per_cell();
            let (lo, hi) = (
                per_cell.iter().min().copied().unwrap_or(0),
                per_cell.iter().max().copied().unwrap_or(0),
            );
            if next.complete {
                eprintln!(
                    "sequential replication: done after {} batches, {} runs ({lo}–{hi} per cell)",
                    next.batches,
                    next.plan.total()
                );
            } else {
                eprintln!(
                    "sequential replication, batch {}: {} runs ({lo}–{hi} per cell)",
                    next.batches,
                    next.plan.total()
                );
            }
        }
        plan = next.plan;
        if next.complete {
            break;
        }
        outcome = stage.run(&plan)?;
    }
    let wall = started.elapsed().as_secs_f64();
    let jobs = stage.jobs;
    if !outcome.complete || signals.stopped() {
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
            "interrupted: {} of {} runs are saved in {}; continue with:\n  {again}",
            outcome.saved,
            outcome.planned,
            ledger_path.display()
        )));
    }

    let timing = Timing {
        start_time,
        end_time: SystemTime::now(),
        wall_seconds: wall,
        runs_this_invocation: stage.executed_runs,
        env_steps_this_invocation: stage.executed_steps,
        jobs,
    };
    match (&shard, &files) {
        (Some(s), Some(files)) => {
            let collection = stage.collection.into_inner().expect("collection");
            files.finish(&experiment, &collection, &timing)?;
            if !args.quiet {
                eprintln!(
                    "shard {}/{}: {} runs in {:.2} s; when every shard is done: srl-sweep merge {}",
                    s.k,
                    s.n,
                    outcome.planned,
                    wall,
                    dir.root().display()
                );
            }
        }
        _ => {
            let collection = stage.collection.into_inner().expect("collection");
            let previous = std::fs::read_to_string(dir.file("manifest.json"))
                .ok()
                .and_then(|text| serde_json::from_str(&text).ok());
            let m = with_history(
                manifest(
                    &experiment,
                    &plan,
                    &timing,
                    collection.runs(),
                    collection.env_steps(),
                    None,
                ),
                previous.as_ref(),
            );
            finalize(&dir, &experiment, &plan, collection, &m)?;
            if !args.no_report {
                super::report::write_report(
                    &dir,
                    args.quiet,
                    Some(jobs),
                    &args.look.options(),
                    &signals,
                )?;
            }
            if !args.quiet {
                eprintln!(
                    "{} runs ({} now) in {:.2} s wall with {jobs} jobs; results in {}",
                    plan.total(),
                    stage.executed_runs,
                    wall,
                    dir.root().display()
                );
            }
        }
    }
    Ok(())
}

/// Where one stage of a run stands.
struct Outcome {
    /// Runs of the stage's plan (of this shard) saved in the ledger.
    saved: u64,
    /// Runs the stage's plan holds (of this shard).
    planned: u64,
    /// Whether every one is saved.
    complete: bool,
}

/// Runs the pending runs of a plan into the ledger; called once per stage.
struct Stage<'a> {
    experiment: &'a Experiment,
    shard: Option<Shard>,
    writer: LedgerWriter,
    /// Every run of the ledger, read at the start and added to as runs are written.
    collection: Mutex<Collection>,
    signals: &'a Signals,
    requested_jobs: usize,
    quiet: bool,
    executed_runs: u64,
    executed_steps: u64,
    jobs: usize,
}

impl Stage<'_> {
    fn run(&mut self, plan: &Plan) -> Result<Outcome> {
        let e = self.experiment;
        let mine: Vec<u64> = e
            .planned_ids(plan)
            .into_iter()
            .filter(|(index, _)| self.shard.as_ref().is_none_or(|s| s.owns(*index)))
            .map(|(_, id)| id)
            .collect();
        let pending: Vec<u64> = {
            let collection = self.collection.lock().expect("collection");
            mine.iter()
                .copied()
                .filter(|&id| !collection.has(id))
                .collect()
        };
        let already = (mine.len() - pending.len()) as u64;
        if pending.is_empty() {
            return Ok(Outcome {
                saved: already,
                planned: mine.len() as u64,
                complete: true,
            });
        }
        let jobs = cap_jobs(self.requested_jobs, pending.len(), self.quiet);
        self.jobs = self.jobs.max(jobs);
        let display = ProgressDisplay::new(self.quiet, pending.len() as u64);
        let signals = self.signals;
        let collection = &self.collection;
        // The threads start while the folds are set up.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs)
            .build()
            .map_err(|e| Error::Failed(format!("starting {jobs} worker threads: {e}")))?;
        // Each worker folds its runs apart (its own cache lines, never waited on) and hands
        // them to the shared collection a batch at a time.
        let folds: Vec<CacheLine<Mutex<WorkerFold>>> = (0..jobs)
            .map(|_| CacheLine(Mutex::new(WorkerFold::new(e))))
            .collect();
        let executed = execute(
            e,
            &pending,
            &pool,
            &mut self.writer,
            &signals.flags,
            &|p| {
                signals.progress(jobs, p.done, p.in_flight);
                if let Some(d) = &display {
                    d.update(p);
                }
            },
            &|worker, event| {
                let mut fold = folds[worker].0.lock().expect("worker fold");
                let hand_over = match event {
                    WorkerEvent::Finished(entry) => fold.add(entry),
                    // A worker that ends first folds its last, partial batch while the others
                    // still train; only the last to end does so on the stage's tail.
                    WorkerEvent::Ended => true,
                };
                if hand_over {
                    let entries = fold.take_batch();
                    collection.lock().expect("collection").take(entries);
                }
            },
        );
        let folds = folds
            .into_iter()
            .map(|fold| fold.0.into_inner().expect("worker fold"))
            .collect();
        pool.install(|| collection.lock().expect("collection").merge(folds));
        if let Some(d) = &display {
            d.finish();
        }
        let executed = executed?;
        self.executed_runs += executed.runs;
        self.executed_steps += executed.env_steps;
        Ok(Outcome {
            saved: already + executed.runs,
            planned: mine.len() as u64,
            complete: !executed.stopped && !signals.stopped(),
        })
    }
}

/// Where a sequential spec stands, from the runs collected so far.
fn sequential_plan(experiment: &Experiment, collection: &Collection) -> Option<SequentialPlan> {
    experiment.spec().sequential.as_ref()?;
    let runs: Vec<_> = collection.records().cloned().collect();
    let cfg = bootstrap_config(experiment.spec());
    sequential::plan(experiment, &runs, &cfg)
}

//! A sweep as one library call: [`run`] locks the directory, checks it against the spec, reads
//! the ledger, runs the pending runs in parallel stage by stage (sequential replication plans
//! each next stage from the runs before it) and writes `runs.csv`, `curves.csv` and
//! `manifest.json` (a shard writes its own files). What it does is told through events;
//! printing them, drawing progress and handling signals is the caller's (the command line, the
//! Python package), and so is the report, which comes after.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant, SystemTime};

use crate::error::{Error, Result};
use crate::files::{write_atomic, write_new};
use crate::world::Worlds;

use super::execute::{CacheLine, Progress, StopFlags, WorkerEvent, execute};
use super::experiment::{Experiment, Plan};
use super::finalize::{Collection, Timing, WorkerFold, finalize, manifest, with_history};
use super::ledger::{Expectation, LedgerWriter, scan};
use super::lock::{Lock, Mode};
use super::merge::ShardFiles;
use super::shard::Shard;
use super::{RunRecord, SweepDir};

/// How a sweep is run, beyond its spec: what `srl-sweep run`'s flags set.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads (at most the runs to do).
    pub jobs: usize,
    /// Continue a sweep in an existing directory, skipping finished runs.
    pub resume: bool,
    /// Discard the sweep in an existing directory (only the files srl wrote) and start over.
    pub force: bool,
    /// Run only this shard.
    pub shard: Option<Shard>,
    /// How long to wait for another process writing the directory or shard.
    pub wait_lock: Duration,
    /// Also keep every run's learning curve (`curves_runs.csv`).
    pub save_curves: bool,
    /// The spec's text as run (any overrides applied): recorded as `spec.toml`.
    pub spec_text: String,
}

/// Plans the next stage of a sequential sweep from the runs so far (implemented by the
/// report's sequential replication, whose statistics the engine does not know).
pub trait Planner: Sync {
    /// The next stage, or `None` when the spec is not sequential.
    fn next(&self, experiment: &Experiment, records: &[RunRecord]) -> Option<Stage>;
}

/// What a [`Planner`] asks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stage {
    /// Replicates per cell to have.
    pub plan: Plan,
    /// Batches planned so far (the pilot is batch 1).
    pub batches: u32,
    /// Whether every run of `plan` is present and none asks for more: the sweep is done.
    pub complete: bool,
}

/// What a sweep tells its caller while it runs.
#[derive(Debug, Clone, Copy)]
pub enum Event {
    /// More workers were asked for than the machine has cores.
    TooManyJobs {
        /// Asked for.
        requested: usize,
        /// The machine's.
        cores: usize,
        /// Used.
        jobs: usize,
    },
    /// A stage of `pending` runs starts on `jobs` workers.
    StageStarted {
        /// Runs to compute.
        pending: u64,
        /// Workers.
        jobs: usize,
    },
    /// The workers' progress (each worker reports whenever it appends to the ledger).
    Progress {
        /// Workers.
        jobs: usize,
        /// Where the stage stands.
        progress: Progress,
    },
    /// The stage ended.
    StageEnded,
    /// Sequential replication planned batch `batches`: `runs` in all, `lo`–`hi` per cell.
    Planned {
        /// Batches so far.
        batches: u32,
        /// Runs of the plan.
        runs: u64,
        /// Fewest replicates in a cell.
        lo: u32,
        /// Most.
        hi: u32,
        /// Whether it is the last.
        complete: bool,
    },
}

/// How a sweep ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Finish {
    /// Every run is in; `runs.csv`, `curves.csv` and `manifest.json` are written.
    Complete {
        /// Runs of the sweep.
        runs: u64,
        /// Runs computed by this call.
        computed: u64,
        /// Wall seconds.
        wall_seconds: f64,
        /// Workers used.
        jobs: usize,
    },
    /// The shard's runs are in and its files written.
    ShardComplete {
        /// Runs of the shard.
        runs: u64,
        /// Wall seconds.
        wall_seconds: f64,
    },
    /// The shard was complete already: nothing was done.
    AlreadyComplete,
    /// Stopped before the end: every finished run is saved in `ledger`.
    Interrupted {
        /// Runs saved.
        saved: u64,
        /// Runs planned.
        planned: u64,
        /// The ledger that holds them.
        ledger: PathBuf,
    },
}

/// Runs the sweep of `experiment` into `dir` (see the module's documentation). `worlds` read
/// the directory's recorded spec; `planner` plans the stages of sequential replication.
pub fn run(
    experiment: &Experiment,
    dir: &SweepDir,
    options: &RunOptions,
    worlds: &Worlds,
    planner: &dyn Planner,
    flags: &StopFlags,
    on_event: &(dyn Fn(Event) + Sync),
) -> Result<Finish> {
    let shard = options.shard;
    if shard.is_some()
        && let Some(seq) = &experiment.spec().sequential
    {
        return Err(Error::Input(format!(
            "{}: sequential replication (sweep.target_halfwidth on {}) plans its second stage from every pilot run, which one shard does not have; run it without --shard",
            experiment.spec().name,
            seq.metric
        )));
    }
    if dir.root().exists() && !dir.root().is_dir() {
        return Err(Error::Input(format!(
            "{}: the output path exists and is not a directory",
            dir.root().display()
        )));
    }
    // One writer: lock first, then look at the directory.
    let wait = options.wait_lock;
    let _dir_lock = match shard {
        None => dir.lock_exclusive(wait)?,
        Some(_) => dir.lock_shared(wait)?,
    };
    let files = shard.map(|s| ShardFiles::new(dir, s));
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
    let recorded = match &files {
        None => {
            let holds = dir.holds_sweep();
            if holds && !options.resume && !options.force {
                return Err(Error::Input(format!(
                    "{} already holds a sweep; use --resume to continue it or --force to discard it (or choose another --out)",
                    dir.root().display()
                )));
            }
            if options.force && holds {
                dir.remove_sweep_files()?;
            }
            if !(options.resume && holds) {
                let foreign = dir.foreign_files();
                if let Some(first) = foreign.first() {
                    return Err(Error::Input(format!(
                        "{} exists but was not written by srl; move it (or choose another --out): srl never overwrites files it did not write",
                        first.display()
                    )));
                }
            }
            !options.force && dir.check_recorded(experiment.spec(), worlds)?
        }
        Some(files) => {
            if options.force {
                files.remove_files()?;
            } else if files.completed(experiment).is_some() {
                return Ok(Finish::AlreadyComplete);
            }
            dir.check_recorded(experiment.spec(), worlds)?
        }
    };
    dir.create()?;
    let spec_text = options.spec_text.as_bytes();
    if !recorded || shard.is_none() {
        match shard {
            None => {
                // The spec as run: a resume with more replicates (the same experiment) records
                // the new count.
                dir.own("spec.toml")?;
                write_atomic(&dir.spec_path(), spec_text)?;
            }
            Some(_) => {
                // Shards started together: the first writes the spec, the others check it.
                if write_new(&dir.spec_path(), spec_text)? {
                    dir.own("spec.toml")?;
                }
                dir.check_recorded(experiment.spec(), worlds)?;
            }
        }
    }

    let ledger_path = files
        .as_ref()
        .map_or_else(|| dir.ledger_path(), |f| f.ledger_path());
    if shard.is_none() {
        dir.own("ledger.jsonl")?;
    }
    let expect = Expectation::new(experiment, shard);
    let start_time = SystemTime::now();
    let started = Instant::now();
    // The ledger is read once, into what the outputs need; new runs are folded in as they are
    // written, so nothing is read back at the end.
    let mut collection = Collection::new(experiment, options.save_curves && shard.is_none());
    let scanned = scan(&ledger_path, &expect, |e| {
        collection.add(e);
        Ok(())
    })?;
    let mut stages = Stages {
        experiment,
        shard,
        writer: LedgerWriter::open(&ledger_path, scanned.complete_len)?,
        collection: Mutex::new(collection),
        flags,
        on_event,
        requested_jobs: options.jobs,
        executed_runs: 0,
        executed_steps: 0,
        jobs: 1,
    };
    let mut plan = experiment.base_plan();
    let mut outcome = stages.run(&plan)?;
    // Sequential replication: each batch's runs plan the next, until none asks for more.
    while outcome.complete
        && let Some(next) = {
            let collection = stages.collection.lock().expect("collection");
            let records: Vec<RunRecord> = collection.records().cloned().collect();
            planner.next(experiment, &records)
        }
    {
        let per_cell = next.plan.per_cell();
        on_event(Event::Planned {
            batches: next.batches,
            runs: next.plan.total(),
            lo: per_cell.iter().min().copied().unwrap_or(0),
            hi: per_cell.iter().max().copied().unwrap_or(0),
            complete: next.complete,
        });
        plan = next.plan;
        if next.complete {
            break;
        }
        outcome = stages.run(&plan)?;
    }
    let wall = started.elapsed().as_secs_f64();
    let jobs = stages.jobs;
    if !outcome.complete || flags.stopped() {
        return Ok(Finish::Interrupted {
            saved: outcome.saved,
            planned: outcome.planned,
            ledger: ledger_path,
        });
    }
    let timing = Timing {
        start_time,
        end_time: SystemTime::now(),
        wall_seconds: wall,
        runs_this_invocation: stages.executed_runs,
        env_steps_this_invocation: stages.executed_steps,
        jobs,
    };
    let collection = stages.collection.into_inner().expect("collection");
    match &files {
        Some(files) => {
            files.finish(experiment, &collection, &timing)?;
            Ok(Finish::ShardComplete {
                runs: outcome.planned,
                wall_seconds: wall,
            })
        }
        None => {
            let previous = std::fs::read_to_string(dir.file("manifest.json"))
                .ok()
                .and_then(|text| serde_json::from_str(&text).ok());
            let m = with_history(
                manifest(
                    experiment,
                    &plan,
                    &timing,
                    collection.runs(),
                    collection.env_steps(),
                    None,
                ),
                previous.as_ref(),
            );
            finalize(dir, experiment, &plan, collection, &m)?;
            Ok(Finish::Complete {
                runs: plan.total(),
                computed: timing.runs_this_invocation,
                wall_seconds: wall,
                jobs,
            })
        }
    }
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
struct Stages<'a> {
    experiment: &'a Experiment,
    shard: Option<Shard>,
    writer: LedgerWriter,
    /// Every run of the ledger, read at the start and added to as runs are written.
    collection: Mutex<Collection>,
    flags: &'a StopFlags,
    on_event: &'a (dyn Fn(Event) + Sync),
    requested_jobs: usize,
    executed_runs: u64,
    executed_steps: u64,
    jobs: usize,
}

impl Stages<'_> {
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
        let on_event = self.on_event;
        // Never more workers than runs; more than the machine's cores are allowed, and said.
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let jobs = self.requested_jobs.min(pending.len().max(1));
        if self.requested_jobs > cores {
            on_event(Event::TooManyJobs {
                requested: self.requested_jobs,
                cores,
                jobs,
            });
        }
        self.jobs = self.jobs.max(jobs);
        on_event(Event::StageStarted {
            pending: pending.len() as u64,
            jobs,
        });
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
            self.flags,
            &|progress| on_event(Event::Progress { jobs, progress }),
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
        on_event(Event::StageEnded);
        let executed = executed?;
        self.executed_runs += executed.runs;
        self.executed_steps += executed.env_steps;
        Ok(Outcome {
            saved: already + executed.runs,
            planned: mine.len() as u64,
            complete: !executed.stopped && !self.flags.stopped(),
        })
    }
}

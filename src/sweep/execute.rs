//! Running the pending runs of an experiment in parallel into a ledger. Nothing here prints,
//! installs a signal handler or owns global state: the caller hands in the stop flags and a
//! progress callback.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

use crate::error::{Error, Result};
use crate::spec::canonical;

use super::experiment::{Experiment, FinishedRun};
use super::ledger::{LedgerEntry, LedgerWriter};

/// How a caller stops an execution: `stop` starts no new run (the runs in flight finish and are
/// written); `abandon` also drops the runs in flight at their next episode.
#[derive(Debug, Default)]
pub struct StopFlags {
    /// Start no new run.
    pub stop: AtomicBool,
    /// Drop the runs in flight.
    pub abandon: AtomicBool,
}

impl StopFlags {
    /// Whether a stop was asked for.
    pub fn stopped(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }
}

/// How far an execution has got; passed to the progress callback after every run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Runs finished and written.
    pub done: u64,
    /// Runs being computed right now.
    pub in_flight: u64,
    /// Environment steps of the finished runs.
    pub env_steps: u64,
}

/// What an execution did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Executed {
    /// Runs finished and written.
    pub runs: u64,
    /// Their environment steps.
    pub env_steps: u64,
    /// Whether it stopped before every pending run was done.
    pub stopped: bool,
}

/// Runs `pending` on a pool of `jobs` threads, appending each finished run to `ledger` at once
/// and then handing it to `on_written` (to fold into what the outputs need, so the ledger is
/// never read back). A write error stops the execution and is returned.
pub fn execute(
    experiment: &Experiment,
    pending: &[u64],
    jobs: usize,
    ledger: &mut LedgerWriter,
    flags: &StopFlags,
    on_progress: &(dyn Fn(Progress) + Sync),
    on_written: &(dyn Fn(LedgerEntry) + Sync),
) -> Result<Executed> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Failed(format!("starting {jobs} worker threads: {e}")))?;
    let hash = canonical::hash(experiment.spec());
    let done = AtomicU64::new(0);
    let started = AtomicU64::new(0);
    let env_steps = AtomicU64::new(0);
    let write_error: Mutex<Option<std::io::Error>> = Mutex::new(None);
    let path = ledger.path().to_path_buf();
    let ledger = Mutex::new(ledger);
    // Appends a finished run to the ledger and reports it; `false` when the write failed.
    let write = |run: FinishedRun| {
        let steps = run.record.total_steps;
        // Serialise outside the lock: the lock is held only for the write.
        let entry = LedgerEntry::new(&hash, run);
        let line = entry.to_line();
        let written = ledger.lock().expect("ledger lock").append(&line);
        if let Err(e) = written {
            *write_error.lock().expect("error lock") = Some(e);
            flags.stop.store(true, Ordering::SeqCst);
            return false;
        }
        on_written(entry);
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        let total_steps = env_steps.fetch_add(steps, Ordering::Relaxed) + steps;
        let in_flight = started.load(Ordering::Relaxed).saturating_sub(n);
        on_progress(Progress {
            done: n,
            in_flight,
            env_steps: total_steps,
        });
        true
    };
    let start = |_run_id| {
        if flags.stop.load(Ordering::Relaxed) {
            return false;
        }
        started.fetch_add(1, Ordering::Relaxed);
        true
    };
    pool.install(|| {
        // Each worker trains its runs in lanes, taking the next pending run whenever a lane is
        // free.
        let cartpole = experiment.cartpole_trainings();
        let grid = experiment.grid_trainings();
        let cursor = AtomicUsize::new(0);
        rayon::scope(|scope| {
            for _ in 0..jobs {
                scope.spawn(|_| {
                    let mut taken = 0u64;
                    let mut written = 0u64;
                    let mut next = || {
                        let id = *pending.get(cursor.fetch_add(1, Ordering::Relaxed))?;
                        start(id).then(|| {
                            taken += 1;
                            id
                        })
                    };
                    let mut done_one = |run| written += u64::from(write(run));
                    if experiment.is_cartpole() {
                        experiment.run_lanes(&cartpole, &mut next, &flags.abandon, &mut done_one);
                    } else {
                        experiment.run_grid_lanes(&grid, &mut next, &flags.abandon, &mut done_one);
                    }
                    // Runs dropped (abandoned, or their write failed) are no longer in flight.
                    started.fetch_sub(taken - written, Ordering::Relaxed);
                });
            }
        });
    });
    if let Some(e) = write_error.into_inner().expect("error lock") {
        return Err(Error::io(format!("appending to {}", path.display()), e));
    }
    let runs = done.load(Ordering::SeqCst);
    Ok(Executed {
        runs,
        env_steps: env_steps.load(Ordering::SeqCst),
        stopped: runs < pending.len() as u64,
    })
}

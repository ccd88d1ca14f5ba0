//! Running the pending runs of an experiment in parallel into a ledger. Nothing here prints,
//! installs a signal handler or owns global state: the caller hands in the stop flags and a
//! progress callback.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::spec::canonical;

use super::experiment::Experiment;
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
    pool.install(|| {
        pending.par_iter().for_each(|&run_id| {
            if flags.stop.load(Ordering::Relaxed) {
                return;
            }
            started.fetch_add(1, Ordering::Relaxed);
            let Some(run) = experiment.run(run_id, &flags.abandon) else {
                started.fetch_sub(1, Ordering::Relaxed);
                return;
            };
            let steps = run.record.total_steps;
            // Serialise outside the lock: the lock is held only for the write.
            let entry = LedgerEntry::new(&hash, run);
            let line = entry.to_line();
            let written = ledger.lock().expect("ledger lock").append(&line);
            if let Err(e) = written {
                *write_error.lock().expect("error lock") = Some(e);
                flags.stop.store(true, Ordering::SeqCst);
                started.fetch_sub(1, Ordering::Relaxed);
                return;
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

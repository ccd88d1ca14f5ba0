//! Running the pending runs of an experiment in parallel into a ledger. Nothing here prints,
//! installs a signal handler or owns global state: the caller hands in the stop flags and a
//! progress callback.

use std::cell::{Cell, RefCell};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::spec::canonical;

use super::experiment::Experiment;
use super::ledger::{LedgerEntry, LedgerWriter};
use crate::world::FinishedRun;

/// How a caller stops an execution: `stop` starts no new run (the runs in flight finish and are
/// written); `abandon` also drops the runs in flight at their next episode. The workers read
/// both at every run and episode, so the flags sit on cache lines of their own: what is stored
/// beside them never takes the lines from the readers.
#[derive(Debug, Default)]
#[repr(align(128))]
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

/// How far an execution has got; passed to the progress callback by each worker whenever it
/// appends to the ledger (every [`FLUSH_EVERY`] of its time, and when it ends), with the runs
/// of every worker so far.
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

/// How often a worker appends its finished runs to the ledger, adds them to the shared counts
/// and reports progress: once per this much of its time (or [`FLUSH_BYTES`] of lines) rather
/// than after every run. Appends from two cores to one file cost each core twice what they
/// cost one (the kernel's file and page state moves between them with every `write`), and
/// between appends the workers write nothing another worker reads. A run whose training took
/// longer is appended as soon as it finishes; a kill that allows no clean stop (SIGKILL)
/// loses at most this much of each worker's computing.
pub const FLUSH_EVERY: Duration = Duration::from_millis(20);

/// The most lines (in bytes) a worker holds before appending them, whatever the time.
pub const FLUSH_BYTES: usize = 1 << 20;

/// A value on cache lines of its own (128 bytes: adjacent lines are fetched in pairs), so
/// that writes to it never take a line another thread is reading for something else.
#[repr(align(128))]
#[derive(Debug, Default)]
pub struct CacheLine<T>(pub T);

/// The counts every worker adds its runs to, a flush at a time.
#[derive(Debug, Default)]
struct Counters {
    /// Runs taken (those dropped are taken off again).
    started: AtomicU64,
    /// Runs written.
    done: AtomicU64,
    /// Their environment steps.
    env_steps: AtomicU64,
}

/// One worker's state (its own thread's, hence cells): the lines of its finished runs not
/// yet in the ledger, its runs taken and written in all, and what of these it has added to
/// the shared [`Counters`].
#[derive(Debug)]
struct Worker {
    lines: RefCell<String>,
    /// Runs in `lines`, and their steps.
    queued: Cell<(u64, u64)>,
    taken: Cell<u64>,
    written: Cell<u64>,
    steps: Cell<u64>,
    /// (taken, written, steps) when it last published.
    published: Cell<(u64, u64, u64)>,
    /// When it last flushed.
    since: Cell<Instant>,
}

impl Worker {
    fn new() -> Self {
        Worker {
            lines: RefCell::new(String::new()),
            queued: Cell::new((0, 0)),
            taken: Cell::new(0),
            written: Cell::new(0),
            steps: Cell::new(0),
            published: Cell::new((0, 0, 0)),
            since: Cell::new(Instant::now()),
        }
    }

    /// Queues a finished run's ledger line; whether it is time to flush.
    fn queue(&self, line: &str, steps: u64) -> bool {
        let mut lines = self.lines.borrow_mut();
        lines.push_str(line);
        let (runs, queued_steps) = self.queued.get();
        self.queued.set((runs + 1, queued_steps + steps));
        lines.len() >= FLUSH_BYTES || self.since.get().elapsed() >= FLUSH_EVERY
    }

    /// Appends the queued lines with `append` (one `write`) and counts them as written if it
    /// succeeded (else they are dropped).
    fn flush(&self, append: &dyn Fn(&str) -> bool) {
        let mut lines = self.lines.borrow_mut();
        let (runs, steps) = self.queued.replace((0, 0));
        if !lines.is_empty() && append(&lines) {
            self.written.set(self.written.get() + runs);
            self.steps.set(self.steps.get() + steps);
        }
        lines.clear();
        self.since.set(Instant::now());
    }

    /// Adds what changed since the last publication to `counters` and reports the totals.
    fn publish(&self, counters: &CacheLine<Counters>, on_progress: &(dyn Fn(Progress) + Sync)) {
        let (taken, written, steps) = (self.taken.get(), self.written.get(), self.steps.get());
        let (taken_0, written_0, steps_0) = self.published.replace((taken, written, steps));
        let c = &counters.0;
        // `taken` falls back to `written` at the end (the dropped runs).
        let started = if taken >= taken_0 {
            c.started.fetch_add(taken - taken_0, Ordering::Relaxed) + (taken - taken_0)
        } else {
            c.started.fetch_sub(taken_0 - taken, Ordering::Relaxed) - (taken_0 - taken)
        };
        let done = c.done.fetch_add(written - written_0, Ordering::Relaxed) + (written - written_0);
        let env_steps =
            c.env_steps.fetch_add(steps - steps_0, Ordering::Relaxed) + (steps - steps_0);
        on_progress(Progress {
            done,
            in_flight: started.saturating_sub(done),
            env_steps,
        });
    }
}

/// What a worker hands to the caller of [`execute()`], with its index.
#[derive(Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "moved once per run, as the entry alone was; a box would allocate per run"
)]
pub enum WorkerEvent {
    /// A finished run (its line is queued for the ledger).
    Finished(LedgerEntry),
    /// The worker has ended: it hands over no more runs, and its queued lines are appended.
    /// What the caller holds for it can be finished now, while other workers still train,
    /// rather than at the end of the execution.
    Ended,
}

/// Runs `pending` on `pool`, one worker per thread. Each finished run is handed to
/// `on_event` with its worker's index, `0..` the pool's threads (to fold into what the
/// outputs need, each worker apart, so the ledger is never read back), and its line queued;
/// each worker appends its queued lines to `ledger` every [`FLUSH_EVERY`] and when it ends,
/// whatever stopped it, and then says so with [`WorkerEvent::Ended`]. A write error stops the
/// execution and is returned.
/// The caller owns the pool, so that what it does with the runs afterwards (merging the
/// workers' folds) runs on the same threads.
pub fn execute(
    experiment: &Experiment,
    pending: &[u64],
    pool: &rayon::ThreadPool,
    ledger: &mut LedgerWriter,
    flags: &StopFlags,
    on_progress: &(dyn Fn(Progress) + Sync),
    on_event: &(dyn Fn(usize, WorkerEvent) + Sync),
) -> Result<Executed> {
    let hash = canonical::hash(experiment.spec());
    let counters = CacheLine(Counters::default());
    let write_error: Mutex<Option<std::io::Error>> = Mutex::new(None);
    let path = ledger.path().to_path_buf();
    let ledger = Mutex::new(ledger);
    // Appends whole lines in one `write`; `false` (and a stop) when it failed.
    let append = |lines: &str| match ledger.lock().expect("ledger lock").append(lines) {
        Ok(()) => true,
        Err(e) => {
            *write_error.lock().expect("error lock") = Some(e);
            flags.stop.store(true, Ordering::SeqCst);
            false
        }
    };
    // Every thread of the pool is a worker, started at once (a broadcast, not jobs to steal):
    // it trains its runs in lanes, taking the next pending run whenever a lane is free.
    let columns = experiment.columns();
    let cursor = CacheLine(AtomicUsize::new(0));
    pool.broadcast(|context| {
        let worker = Worker::new();
        let mut next = || {
            let id = *pending.get(cursor.0.fetch_add(1, Ordering::Relaxed))?;
            if flags.stop.load(Ordering::Relaxed) {
                return None;
            }
            worker.taken.set(worker.taken.get() + 1);
            Some(id)
        };
        let mut done_one = |run: FinishedRun| {
            let steps = run.record.total_steps;
            // Serialised apart: the ledger's lock is held only for the write.
            let entry = LedgerEntry::new(&hash, run);
            let flush = worker.queue(&entry.to_line(columns), steps);
            on_event(context.index(), WorkerEvent::Finished(entry));
            if flush {
                worker.flush(&append);
                worker.publish(&counters, on_progress);
            }
        };
        experiment.run_lanes(&mut next, &flags.abandon, &mut done_one);
        // Whatever stopped it, the queued lines go in; runs dropped (abandoned, or their write
        // failed) are no longer in flight.
        worker.flush(&append);
        worker.taken.set(worker.written.get());
        worker.publish(&counters, on_progress);
        on_event(context.index(), WorkerEvent::Ended);
    });
    if let Some(e) = write_error.into_inner().expect("error lock") {
        return Err(Error::io(format!("appending to {}", path.display()), e));
    }
    let runs = counters.0.done.load(Ordering::SeqCst);
    Ok(Executed {
        runs,
        env_steps: counters.0.env_steps.load(Ordering::SeqCst),
        stopped: runs < pending.len() as u64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two workers publishing at different moments: the shared counts and the progress
    /// reported are the sums of what each has published, and a worker that ends with runs
    /// dropped takes them off the runs in flight.
    #[test]
    fn publications_add_up_and_dropped_runs_leave_the_runs_in_flight() {
        let counters = CacheLine(Counters::default());
        let seen = Mutex::new(Vec::new());
        let on_progress = |p: Progress| seen.lock().unwrap().push(p);
        let (a, b) = (Worker::new(), Worker::new());
        // a: 3 taken, 2 written (10 and 20 steps).
        a.taken.set(3);
        a.written.set(2);
        a.steps.set(30);
        a.publish(&counters, &on_progress);
        // b: 5 taken, 1 written (7 steps).
        b.taken.set(5);
        b.written.set(1);
        b.steps.set(7);
        b.publish(&counters, &on_progress);
        // a again: one more written (5 steps), then nothing new: publishing twice adds nothing.
        a.written.set(3);
        a.steps.set(35);
        a.publish(&counters, &on_progress);
        a.publish(&counters, &on_progress);
        // b ends with 4 of its runs dropped (abandoned): taken falls back to written.
        b.taken.set(b.written.get());
        b.publish(&counters, &on_progress);
        let seen = seen.into_inner().unwrap();
        let expected = [
            Progress {
                done: 2,
                in_flight: 1,
                env_steps: 30,
            },
            Progress {
                done: 3,
                in_flight: 5,
                env_steps: 37,
            },
            Progress {
                done: 4,
                in_flight: 4,
                env_steps: 42,
            },
            Progress {
                done: 4,
                in_flight: 4,
                env_steps: 42,
            },
            Progress {
                done: 4,
                in_flight: 0,
                env_steps: 42,
            },
        ];
        assert_eq!(seen, expected);
        assert_eq!(counters.0.started.load(Ordering::SeqCst), 4);
    }

    /// Queued lines go out in one append and count as written only when it succeeds.
    #[test]
    fn queued_lines_are_appended_at_once_and_dropped_if_the_append_fails() {
        let appended = Mutex::new(Vec::new());
        let ok = |lines: &str| {
            appended.lock().unwrap().push(lines.to_string());
            true
        };
        let worker = Worker::new();
        worker.taken.set(3);
        assert!(!worker.queue("{\"run_id\":1}\n", 10));
        assert!(!worker.queue("{\"run_id\":2}\n", 20));
        worker.flush(&ok);
        assert_eq!(
            appended.lock().unwrap().as_slice(),
            ["{\"run_id\":1}\n{\"run_id\":2}\n"]
        );
        assert_eq!((worker.written.get(), worker.steps.get()), (2, 30));
        // Nothing queued: nothing appended.
        worker.flush(&ok);
        assert_eq!(appended.lock().unwrap().len(), 1);
        // A failed append drops its runs.
        worker.queue("{\"run_id\":3}\n", 5);
        worker.flush(&|_| false);
        assert_eq!((worker.written.get(), worker.steps.get()), (2, 30));
        assert_eq!(worker.queued.get(), (0, 0));
        assert!(worker.lines.borrow().is_empty());
        // Time to flush once FLUSH_EVERY has passed since the last one.
        worker.since.set(Instant::now() - FLUSH_EVERY);
        assert!(worker.queue("{\"run_id\":4}\n", 1));
    }

    #[test]
    fn the_stop_flags_and_the_counters_have_cache_lines_of_their_own() {
        assert_eq!(std::mem::align_of::<StopFlags>(), 128);
        assert_eq!(std::mem::size_of::<StopFlags>(), 128);
        assert_eq!(std::mem::align_of::<CacheLine<Counters>>(), 128);
    }
}

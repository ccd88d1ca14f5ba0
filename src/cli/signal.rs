//! Signals: SIGINT, SIGTERM (SLURM's time limit, `scancel`, preemption) and SIGHUP all stop a
//! sweep cleanly — the finished runs are kept and the resume command printed — and a second
//! signal stops at once.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use crate::sweep::StopFlags;

/// Runs in flight that would take longer than this are abandoned on the first signal rather
/// than finished (SLURM kills 30 s after its SIGTERM).
const FINISH_WITHIN_SECONDS: f64 = 5.0;

/// What the process is doing, for the message a signal prints.
pub struct Signals {
    /// The flags the library's loops watch.
    pub flags: StopFlags,
    signals: AtomicU64,
    reporting: AtomicBool,
    started: Instant,
    jobs: AtomicU64,
    done: AtomicU64,
    in_flight: AtomicU64,
}

impl Signals {
    /// Installs the handler (once per process) and returns its state.
    pub fn install() -> Arc<Signals> {
        let signals = Arc::new(Signals {
            flags: StopFlags::default(),
            signals: AtomicU64::new(0),
            reporting: AtomicBool::new(false),
            started: Instant::now(),
            jobs: AtomicU64::new(1),
            done: AtomicU64::new(0),
            in_flight: AtomicU64::new(0),
        });
        let state = Arc::clone(&signals);
        let _ = ctrlc::set_handler(move || state.on_signal());
        signals
    }

    /// Records the progress of the runs (for the estimate of how long the runs in flight take).
    pub fn progress(&self, jobs: usize, done: u64, in_flight: u64) {
        self.jobs.store(jobs as u64, Ordering::Relaxed);
        self.done.store(done, Ordering::Relaxed);
        self.in_flight.store(in_flight, Ordering::Relaxed);
    }

    /// From now on a signal stops the report.
    pub fn reporting(&self) {
        self.reporting.store(true, Ordering::SeqCst);
    }

    /// Whether a signal arrived.
    pub fn stopped(&self) -> bool {
        self.flags.stopped()
    }

    fn on_signal(&self) {
        if self.signals.fetch_add(1, Ordering::SeqCst) >= 1 {
            eprintln!("srl-sweep: second signal: stopping now; the finished runs are saved");
            std::process::exit(130);
        }
        self.flags.stop.store(true, Ordering::SeqCst);
        if self.reporting.load(Ordering::SeqCst) {
            eprintln!(
                "srl-sweep: stopping the report; rebuild it later with `srl-sweep report DIR`"
            );
            return;
        }
        let elapsed = self.started.elapsed().as_secs_f64();
        let jobs = self.jobs.load(Ordering::Relaxed).max(1) as f64;
        let done = self.done.load(Ordering::Relaxed);
        let in_flight = self.in_flight.load(Ordering::Relaxed).max(jobs as u64);
        // A run takes about elapsed · jobs / done; with none done yet, at least `elapsed`.
        let per_run = if done > 0 {
            elapsed * jobs / done as f64
        } else {
            f64::INFINITY
        };
        let abandon = if done > 0 {
            per_run > FINISH_WITHIN_SECONDS
        } else {
            elapsed > FINISH_WITHIN_SECONDS
        };
        if abandon {
            self.flags.abandon.store(true, Ordering::SeqCst);
            eprintln!(
                "srl-sweep: stopping: abandoning up to {in_flight} runs in flight (each takes about {}); the finished runs are saved",
                if per_run.is_finite() {
                    format!("{per_run:.0} s")
                } else {
                    format!("more than {elapsed:.0} s")
                }
            );
        } else {
            eprintln!(
                "srl-sweep: stopping: finishing up to {in_flight} runs in flight (about {:.1} s); a second signal stops at once",
                if per_run.is_finite() { per_run } else { 0.0 }
            );
        }
    }
}

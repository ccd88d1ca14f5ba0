//! `srl.sweep` in-process: the library's sweep ([`srl::sweep::run()`]) and report on a thread
//! of their own, the GIL released, while the calling thread waits for them, forwards their
//! progress to an optional Python callable and watches for Ctrl-C. An interrupt stops the
//! sweep the way the command line's first Ctrl-C does: no new run starts, the runs in flight
//! finish and are saved, and Python gets `KeyboardInterrupt`.

use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::Ordering;
use std::sync::mpsc;
use std::time::Duration;

use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use srl::error::Error;
use srl::report::sequential::SequentialPlanner;
use srl::report::{self, ReportModel, ReportOptions};
use srl::spec::{Override, Spec};
use srl::sweep::{Event, Experiment, Finish, RunOptions, StopFlags, SweepDir};
use srl::world::Worlds;

/// How often the waiting thread looks for Ctrl-C and passes progress on.
const POLL: Duration = Duration::from_millis(50);

/// What the sweep's thread did: the sweep's end and whether the report was written (`false`
/// when none was asked for or it was stopped first).
type Ended = Result<(Finish, bool), Error>;

fn runtime(e: Error) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// Where a stage stands: runs done and runs of the stage.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
struct Seen {
    done: u64,
    total: u64,
}

/// Runs the sweep of the spec file `spec` into `out` (`sets`: `KEY=VALUE` overrides) and, when
/// `report` is set and every run is in, its report. Returns a dict: `status` ("complete", with
/// `runs`, `computed`, `wall_seconds`, `jobs`; or "interrupted", with `saved`, `planned` and
/// the `ledger` that holds them), `report` (whether it was written) and `interrupted` (Ctrl-C
/// came: the Python side raises `KeyboardInterrupt` with the resume hint). An exception of
/// `progress(done, total)` stops the sweep the same way and is raised once the runs in flight
/// are saved. `progress` is called on the calling thread with the GIL held, at most every
/// 50 ms, while a stage runs.
#[pyfunction]
#[pyo3(signature = (spec, out, sets, jobs=None, resume=false, force=false, save_curves=false, report=true, draft=false, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn run_sweep(
    py: Python<'_>,
    spec: PathBuf,
    out: PathBuf,
    sets: Vec<String>,
    jobs: Option<usize>,
    resume: bool,
    force: bool,
    save_curves: bool,
    report: bool,
    draft: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    let worlds = Worlds::default();
    let overrides = sets
        .iter()
        .map(|s| Override::parse_set(s).map_err(PyValueError::new_err))
        .collect::<PyResult<Vec<_>>>()?;
    let (parsed, spec_text) =
        Spec::read_sweep(&spec, &overrides, &worlds.spec_worlds()).map_err(runtime)?;
    let jobs = srl::cli::resolve_jobs(jobs).map_err(runtime)?;
    let experiment = Experiment::new_in(parsed, &worlds).map_err(|d| runtime(d.into()))?;
    let dir = SweepDir::new(out);
    let options = RunOptions {
        jobs,
        resume,
        force,
        shard: None,
        wait_lock: Duration::ZERO,
        save_curves,
        spec_text,
    };
    let look = ReportOptions {
        per_cell_figures: false,
        draft_resamples: draft.then_some(srl::cli::report::DRAFT_RESAMPLES),
    };
    let flags = StopFlags::default();
    let seen = Mutex::new((Seen::default(), false));
    let on_event = |event: Event| {
        let mut s = seen.lock().expect("progress");
        match event {
            Event::StageStarted { pending, .. } => {
                *s = (
                    Seen {
                        done: 0,
                        total: pending,
                    },
                    true,
                )
            }
            Event::Progress { progress, .. } => {
                s.0.done = progress.done;
                s.1 = true;
            }
            Event::TooManyJobs { .. } | Event::StageEnded | Event::Planned { .. } => {}
        }
    };
    let (tx, rx) = mpsc::channel::<Ended>();
    // Behind a lock only so that a reference to it may cross into `detach`.
    let rx = Mutex::new(rx);
    let mut raised: Option<PyErr> = None;
    let ended = std::thread::scope(|scope| {
        scope.spawn(|| {
            let ended = (|| -> Ended {
                let finish = srl::sweep::run(
                    &experiment,
                    &dir,
                    &options,
                    &worlds,
                    &SequentialPlanner,
                    &flags,
                    &on_event,
                )?;
                let wrote = match finish {
                    Finish::Complete { .. } if report => {
                        write_report(&dir, &worlds, jobs, &look, &flags)?
                    }
                    _ => false,
                };
                Ok((finish, wrote))
            })();
            let _ = tx.send(ended);
        });
        loop {
            match py.detach(|| rx.lock().expect("receiver").recv_timeout(POLL)) {
                Ok(ended) => return ended,
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(Error::Failed(
                        "the sweep's thread ended without a result".into(),
                    ));
                }
            }
            if raised.is_some() {
                continue;
            }
            if let Err(e) = py.check_signals() {
                flags.stop.store(true, Ordering::SeqCst);
                raised = Some(e);
                continue;
            }
            let update = {
                let mut s = seen.lock().expect("progress");
                std::mem::replace(&mut s.1, false).then_some(s.0)
            };
            if let (Some(callable), Some(now)) = (&progress, update) {
                // A signal that arrived while the callable ran is taken now, before the
                // next wait (the sweep could end within it).
                if let Err(e) = callable
                    .call1(py, (now.done, now.total))
                    .and_then(|_| py.check_signals())
                {
                    flags.stop.store(true, Ordering::SeqCst);
                    raised = Some(e);
                }
            }
        }
    });
    let (finish, wrote) = ended.map_err(runtime)?;
    let interrupted = match raised {
        Some(e) if e.is_instance_of::<PyKeyboardInterrupt>(py) => true,
        // The progress callable's own exception, once the runs in flight are saved.
        Some(e) => return Err(e),
        None => false,
    };
    let outcome = PyDict::new(py);
    outcome.set_item("interrupted", interrupted)?;
    outcome.set_item("report", wrote)?;
    match finish {
        Finish::Complete {
            runs,
            computed,
            wall_seconds,
            jobs,
        } => {
            outcome.set_item("status", "complete")?;
            outcome.set_item("runs", runs)?;
            outcome.set_item("computed", computed)?;
            outcome.set_item("wall_seconds", wall_seconds)?;
            outcome.set_item("jobs", jobs)?;
        }
        Finish::Interrupted {
            saved,
            planned,
            ledger,
        } => {
            outcome.set_item("status", "interrupted")?;
            outcome.set_item("saved", saved)?;
            outcome.set_item("planned", planned)?;
            outcome.set_item("ledger", ledger)?;
        }
        Finish::ShardComplete { .. } | Finish::AlreadyComplete => {
            unreachable!("a sweep without a shard ends complete or interrupted")
        }
    }
    Ok(outcome.into_any().unbind())
}

/// Computes and writes the report of the complete sweep in `dir` on `jobs` threads; `false`
/// when `flags.stop` was set before it was written.
fn write_report(
    dir: &SweepDir,
    worlds: &Worlds,
    jobs: usize,
    options: &ReportOptions,
    flags: &StopFlags,
) -> Result<bool, Error> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Failed(format!("starting {jobs} worker threads: {e}")))?;
    pool.install(|| {
        let inputs = report::load(dir, worlds)?;
        let Some(model) = ReportModel::build(
            &inputs.experiment,
            &inputs.runs,
            &inputs.curves,
            &inputs.trace,
            options,
            &flags.stop,
        ) else {
            return Ok(false);
        };
        report::write(dir, &model)?;
        Ok(true)
    })
}

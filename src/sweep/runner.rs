//! `srl-sweep run` and `srl-sweep validate`: the parallel, resumable, shardable sweep.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant, SystemTime};

use rayon::prelude::*;

use crate::error::{Diagnostic, Diagnostics, Error, Result};
use crate::report::write_atomic;
use crate::seed::stable_key;
use crate::spec::Spec;

use super::cell::Experiment;
use super::curve::{CurveAccumulator, CurveLayout};
use super::output::{
    LedgerEntry, LedgerWriter, curves_csv, curves_runs_csv, read_ledger, runs_csv,
};
use super::shard::Shard;

/// Arguments of `srl-sweep run`.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Output directory (default: reports/<name>/).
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
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Also write every run's learning curve (curves_runs.csv, long format).
    #[arg(long)]
    pub save_curves: bool,
}

/// Set by SIGINT: workers start no new run.
static STOP: AtomicBool = AtomicBool::new(false);

/// The file names a sweep owns inside its output directory.
pub const SWEEP_FILES: [&str; 12] = [
    "spec.toml",
    "ledger.jsonl",
    "runs.csv",
    "curves.csv",
    "curves_runs.csv",
    "manifest.json",
    "summary.csv",
    "comparisons.csv",
    "report.md",
    "report.json",
    "figures",
    "shards",
];

/// Reads a sweep spec: every section, and `task` must be given.
pub fn load_sweep_spec(path: &Path) -> Result<Spec> {
    if !path.exists() {
        return Err(Error::Input(format!(
            "{}: no such spec file",
            path.display()
        )));
    }
    let text = std::fs::read_to_string(path).map_err(|e| {
        Error::Input(format!(
            "{}: cannot read the spec file: {e}",
            path.display()
        ))
    })?;
    let spec = Spec::parse(&text, path, &Spec::ALL_SECTIONS)?;
    if !spec.task_given {
        return Err(Diagnostics(vec![Diagnostic {
            path: path.to_path_buf(),
            line: 1,
            column: 1,
            message: "task: missing; a sweep needs `task = \"gridworld\"`, \"cartpole-swingup\" or \"cartpole-balance\"".into(),
        }])
        .into());
    }
    Ok(spec)
}

/// The spec's hash as recorded in manifests: the stable key of its canonical text.
pub fn spec_hash(spec: &Spec) -> String {
    format!("{:016x}", stable_key(&spec.canonical()))
}

/// The worker count: `requested`, else `SLURM_CPUS_PER_TASK`, else the available cores.
pub fn resolve_jobs(requested: Option<usize>) -> Result<usize> {
    if let Some(j) = requested {
        if j == 0 {
            return Err(Error::Input("--jobs must be at least 1".into()));
        }
        return Ok(j);
    }
    if let Ok(v) = std::env::var("SLURM_CPUS_PER_TASK") {
        if let Ok(j) = v.trim().parse::<usize>() {
            if j > 0 {
                return Ok(j);
            }
        }
    }
    Ok(std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `srl-sweep validate`: checks the spec and prints its cells.
pub fn validate(path: &Path) -> Result<()> {
    let spec = load_sweep_spec(path)?;
    let experiment = Experiment::new(spec)?;
    let spec = experiment.spec();
    let mut out = String::new();
    use std::fmt::Write as _;
    let _ = writeln!(
        out,
        "{}: ok — task {}, {} cells × {} replicates = {} runs of {} episodes (master seed {})",
        path.display(),
        spec.task.name(),
        experiment.cells().len(),
        spec.replicates,
        experiment.n_runs(),
        spec.episodes,
        spec.seed
    );
    let _ = writeln!(
        out,
        "cell  epsilon  alpha  gamma  supervisor_fraction  waypoints  role"
    );
    for c in experiment.cells() {
        let _ = writeln!(
            out,
            "{:>4}  {:>7}  {:>5}  {:>5}  {:>19}  {:>9}  {}",
            c.id,
            c.epsilon,
            c.alpha,
            c.gamma,
            c.supervisor_fraction,
            c.waypoints.as_deref().unwrap_or("-"),
            if c.is_baseline() {
                "baseline"
            } else {
                "supervised"
            }
        );
    }
    crate::cli::write_stdout(out.as_bytes())
}

/// The output directory: `--out`, else `reports/<name>`.
pub fn output_dir(spec: &Spec, out: Option<&Path>) -> PathBuf {
    out.map_or_else(|| Path::new("reports").join(&spec.name), Path::to_path_buf)
}

fn holds_sweep(dir: &Path) -> bool {
    ["spec.toml", "ledger.jsonl", "runs.csv"]
        .iter()
        .any(|f| dir.join(f).exists())
}

/// The experiment recorded in a sweep directory (its `spec.toml`).
pub fn recorded_experiment(dir: &Path) -> Result<Experiment> {
    let spec_path = dir.join("spec.toml");
    if !spec_path.exists() {
        return Err(Error::Input(format!(
            "{}: no spec.toml; is this a sweep directory?",
            dir.display()
        )));
    }
    Experiment::new(Spec::from_file(&spec_path, &Spec::ALL_SECTIONS)?)
}

/// Checks that the spec recorded in `dir` runs the same experiment as `spec`.
pub fn check_recorded_spec(dir: &Path, spec: &Spec) -> Result<bool> {
    let recorded = dir.join("spec.toml");
    if !recorded.exists() {
        return Ok(false);
    }
    let old = Spec::from_file(&recorded, &Spec::ALL_SECTIONS)?;
    if old.canonical() != spec.canonical() {
        return Err(Error::Input(format!(
            "{}: the spec differs from the one this directory was run with ({}); use another --out, or --force to discard the old results",
            dir.display(),
            recorded.display()
        )));
    }
    Ok(true)
}

/// `srl-sweep run`.
pub fn run(args: &RunArgs) -> Result<()> {
    let spec = load_sweep_spec(&args.spec)?;
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let jobs = resolve_jobs(args.jobs)?;
    let dir = output_dir(&spec, args.out.as_deref());
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Input(format!(
            "{}: the output path exists and is not a directory",
            dir.display()
        )));
    }
    let spec_text = std::fs::read_to_string(&args.spec)
        .map_err(|e| Error::io(format!("reading {}", args.spec.display()), e))?;
    let experiment = Experiment::new(spec)?;

    let ledger_path = match &shard {
        None => dir.join("ledger.jsonl"),
        Some(s) => s.ledger_path(&dir),
    };
    // Refuse before computing anything.
    let owned_exists = match &shard {
        None => holds_sweep(&dir),
        Some(s) => s.ledger_path(&dir).exists() || s.csv_path(&dir).exists(),
    };
    if owned_exists && !args.resume && !args.force {
        let what = match &shard {
            None => format!("{} already holds a sweep", dir.display()),
            Some(s) => format!("{} already exists", s.csv_path(&dir).display()),
        };
        return Err(Error::Input(format!(
            "{what}; use --resume to continue it or --force to discard it (or choose another --out)"
        )));
    }
    if args.force && owned_exists {
        match &shard {
            None => {
                for f in SWEEP_FILES {
                    let p = dir.join(f);
                    let removed = if p.is_dir() {
                        std::fs::remove_dir_all(&p)
                    } else {
                        std::fs::remove_file(&p)
                    };
                    if let Err(e) = removed {
                        if e.kind() != std::io::ErrorKind::NotFound {
                            return Err(Error::io(format!("removing {}", p.display()), e));
                        }
                    }
                }
            }
            Some(s) => s.remove_files(&dir)?,
        }
    }
    // The spec recorded in the directory must match (for a resume, and for every shard).
    let recorded = if args.force && shard.is_none() {
        false
    } else {
        check_recorded_spec(&dir, experiment.spec())?
    };
    std::fs::create_dir_all(&dir)
        .map_err(|e| Error::io(format!("creating {}", dir.display()), e))?;
    if let Some(s) = &shard {
        std::fs::create_dir_all(s.dir(&dir))
            .map_err(|e| Error::io(format!("creating {}", s.dir(&dir).display()), e))?;
    }
    if !recorded {
        write_atomic(&dir.join("spec.toml"), spec_text.as_bytes())?;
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
    let already = mine.len() - pending.len();

    let start_time = SystemTime::now();
    let started = Instant::now();
    let mut writer = LedgerWriter::open(&ledger_path, ledger.complete_len)?;
    drop(ledger);
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::SeqCst));

    let layout = CurveLayout::new(experiment.spec().episodes, experiment.spec().curve_points);
    let n_metrics = experiment.curve_metrics().len();
    let done = AtomicU64::new(0);
    let steps = AtomicU64::new(0);
    let write_error: Mutex<Option<std::io::Error>> = Mutex::new(None);
    let writer_lock = Mutex::new(&mut writer);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Failed(format!("starting {jobs} worker threads: {e}")))?;
    let finished = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let progress = scope.spawn(|| {
            progress_loop(
                args.quiet,
                pending.len() as u64,
                &done,
                &steps,
                &finished,
                started,
            )
        });
        pool.install(|| {
            pending.par_iter().for_each(|&run_id| {
                if STOP.load(Ordering::Relaxed) {
                    return;
                }
                let mut curves: Vec<CurveAccumulator> = (0..n_metrics)
                    .map(|_| CurveAccumulator::new(layout))
                    .collect();
                let record = experiment.run(run_id, &mut curves);
                steps.fetch_add(record.total_steps, Ordering::Relaxed);
                let entry = LedgerEntry {
                    record,
                    curves: curves.into_iter().map(CurveAccumulator::finish).collect(),
                };
                let mut w = writer_lock.lock().expect("ledger lock");
                if let Err(e) = w.append(&entry) {
                    *write_error.lock().expect("error lock") = Some(e);
                    STOP.store(true, Ordering::SeqCst);
                    return;
                }
                drop(w);
                done.fetch_add(1, Ordering::Relaxed);
            });
        });
        finished.store(true, Ordering::SeqCst);
        let _ = progress.join();
    });
    if let Some(e) = write_error.into_inner().expect("error lock") {
        return Err(Error::io(
            format!("appending to {}", ledger_path.display()),
            e,
        ));
    }
    let ran = done.load(Ordering::SeqCst);
    let wall = started.elapsed().as_secs_f64();
    if STOP.load(Ordering::SeqCst) {
        let mut resume = format!(
            "srl-sweep run {} --out {} --resume",
            args.spec.display(),
            dir.display()
        );
        if let Some(s) = &args.shard {
            resume.push_str(&format!(" --shard {s}"));
        }
        return Err(Error::Interrupted(format!(
            "interrupted: {} of {} runs are saved in {}; resume with:\n  {resume}",
            already as u64 + ran,
            mine.len(),
            ledger_path.display()
        )));
    }

    let timing = Timing {
        start_time,
        end_time: SystemTime::now(),
        wall_seconds: wall,
        runs_this_invocation: ran,
        env_steps_this_invocation: steps.load(Ordering::SeqCst),
        jobs,
    };
    match &shard {
        Some(s) => {
            s.finish(&dir, &experiment, &ledger_path, &timing)?;
            if !args.quiet {
                eprintln!(
                    "shard {}/{}: {} runs in {:.2} s; when every shard is done: srl-sweep merge {}",
                    s.k,
                    s.n,
                    mine.len(),
                    wall,
                    dir.display()
                );
            }
        }
        None => {
            let ledger = read_ledger(&ledger_path)?;
            finalize(
                &dir,
                &experiment,
                &ledger.entries.values().collect::<Vec<_>>(),
                &timing,
                args.save_curves,
            )?;
            crate::cli::report(&dir, args.quiet, Some(jobs))?;
            if !args.quiet {
                eprintln!(
                    "{} runs ({} now) in {:.2} s wall with {jobs} jobs; results in {}",
                    total,
                    ran,
                    wall,
                    dir.display()
                );
            }
        }
    }
    Ok(())
}

/// Timing of one invocation, for manifest.json.
#[derive(Debug, Clone, Copy)]
pub struct Timing {
    /// When it started.
    pub start_time: SystemTime,
    /// When it ended.
    pub end_time: SystemTime,
    /// Wall seconds.
    pub wall_seconds: f64,
    /// Runs computed by this invocation.
    pub runs_this_invocation: u64,
    /// Environment steps of those runs.
    pub env_steps_this_invocation: u64,
    /// Worker threads.
    pub jobs: usize,
}

/// Checks that every run is present, then writes runs.csv, curves.csv and manifest.json.
pub fn finalize(
    dir: &Path,
    experiment: &Experiment,
    entries: &[&LedgerEntry],
    timing: &Timing,
    save_curves: bool,
) -> Result<()> {
    let total = experiment.n_runs();
    if entries.len() as u64 != total {
        return Err(Error::Failed(format!(
            "{}: {} of {} runs are present",
            dir.display(),
            entries.len(),
            total
        )));
    }
    write_atomic(&dir.join("runs.csv"), &runs_csv(experiment, entries)?)?;
    write_atomic(&dir.join("curves.csv"), &curves_csv(experiment, entries)?)?;
    if save_curves {
        write_atomic(
            &dir.join("curves_runs.csv"),
            &curves_runs_csv(experiment, entries)?,
        )?;
    }
    let env_steps: u64 = entries.iter().map(|e| e.record.total_steps).sum();
    let manifest = manifest_json(experiment, timing, total, env_steps, None);
    write_atomic(&dir.join("manifest.json"), manifest.as_bytes())?;
    Ok(())
}

/// The manifest's JSON text.
pub fn manifest_json(
    experiment: &Experiment,
    timing: &Timing,
    runs_completed: u64,
    env_steps_total: u64,
    shard: Option<(u64, u64)>,
) -> String {
    let spec = experiment.spec();
    let commit = env!("SRL_GIT_COMMIT");
    let per_s = |x: u64| {
        if timing.wall_seconds > 0.0 {
            x as f64 / timing.wall_seconds
        } else {
            0.0
        }
    };
    let value = serde_json::json!({
        "srl_version": env!("CARGO_PKG_VERSION"),
        "git_commit": if commit.is_empty() { serde_json::Value::Null } else { commit.into() },
        "spec_hash": spec_hash(spec),
        "name": spec.name,
        "task": spec.task.name(),
        "master_seed": spec.seed,
        "cells": experiment.cells().len(),
        "replicates": spec.replicates,
        "episodes": spec.episodes,
        "runs_total": experiment.n_runs(),
        "runs_completed": runs_completed,
        "env_steps_total": env_steps_total,
        "shard": shard.map(|(k, n)| serde_json::json!({"k": k, "n": n})),
        "jobs": timing.jobs,
        "start_time": utc_timestamp(timing.start_time),
        "end_time": utc_timestamp(timing.end_time),
        "wall_seconds": timing.wall_seconds,
        "runs_this_invocation": timing.runs_this_invocation,
        "trainings_per_second": per_s(timing.runs_this_invocation),
        "env_steps_per_second": per_s(timing.env_steps_this_invocation),
    });
    let mut s = serde_json::to_string_pretty(&value).expect("serialisable");
    s.push('\n');
    s
}

/// RFC 3339 UTC time of `t`, to the second.
pub fn utc_timestamp(t: SystemTime) -> String {
    let secs = t
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

fn progress_loop(
    quiet: bool,
    total: u64,
    done: &AtomicU64,
    steps: &AtomicU64,
    finished: &AtomicBool,
    started: Instant,
) {
    if quiet || total == 0 {
        return;
    }
    let terminal = std::io::stderr().is_terminal();
    let bar = terminal.then(|| {
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40.cyan/blue} {pos}/{len} runs  ETA {eta}  {msg}",
            )
            .expect("valid template"),
        );
        bar
    });
    let mut last_line = Instant::now();
    while !finished.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(100));
        let n = done.load(Ordering::Relaxed);
        if let Some(bar) = &bar {
            bar.set_position(n);
            let elapsed = started.elapsed().as_secs_f64().max(1e-9);
            let env_rate = steps.load(Ordering::Relaxed) as f64 / elapsed;
            bar.set_message(format!(
                "{:.0} runs/s, {:.1} M env steps/s",
                n as f64 / elapsed,
                env_rate / 1e6
            ));
        } else if last_line.elapsed() >= Duration::from_secs(5) {
            last_line = Instant::now();
            let elapsed = started.elapsed().as_secs_f64();
            let rate = n as f64 / elapsed.max(1e-9);
            let eta = if rate > 0.0 {
                (total - n) as f64 / rate
            } else {
                f64::INFINITY
            };
            eprintln!("{n}/{total} runs, {rate:.1} runs/s, ETA {eta:.0} s");
        }
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timestamps_are_rfc3339_utc() {
        let t = SystemTime::UNIX_EPOCH + Duration::from_secs(1_797_138_037);
        assert_eq!(utc_timestamp(t), "2026-12-13T05:00:37Z");
        assert_eq!(
            utc_timestamp(SystemTime::UNIX_EPOCH),
            "1970-01-01T00:00:00Z"
        );
        let leap = SystemTime::UNIX_EPOCH + Duration::from_secs(951_782_400);
        assert_eq!(utc_timestamp(leap), "2000-02-29T00:00:00Z");
    }
}

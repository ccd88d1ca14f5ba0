//! `srl-sweep validate`: checks a spec and prints its cells; computes nothing.

use std::fmt::Write as _;
use std::path::PathBuf;

use crate::error::Result;
use crate::named::Named;
use crate::spec::{Axis, Cell};
use crate::sweep::Experiment;
use crate::world::Worlds;

/// Arguments of `srl-sweep validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Set a spec key, e.g. --set agent.epsilon=0.2 (TOML syntax; repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print JSON: the cells, the run count and an estimated run time from a short
    /// calibration (a few real runs, about a second at most).
    #[arg(long)]
    pub json: bool,
}

/// Runs a few real runs of `experiment` (replicates 0, 1, … of every cell in turn, until about
/// `budget` has passed or four replicates of each ran) and returns (runs timed, mean seconds per
/// run). Supervised cells and baselines alternate in the order, so both kinds are timed.
fn calibrate(experiment: &Experiment, budget: std::time::Duration) -> (u32, f64) {
    let never = std::sync::atomic::AtomicBool::new(false);
    let plan = experiment.base_plan();
    let started = std::time::Instant::now();
    let mut timed = 0u32;
    'timing: for replicate in 0..4 {
        for cell in experiment.cells() {
            if replicate >= plan.replicates(cell.id) {
                continue;
            }
            if experiment
                .run(experiment.run_id(cell, replicate), &never)
                .is_some()
            {
                timed += 1;
            }
            if started.elapsed() >= budget {
                break 'timing;
            }
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    (
        timed,
        if timed > 0 {
            seconds / f64::from(timed)
        } else {
            f64::NAN
        },
    )
}

fn json(args: &ValidateArgs, experiment: &Experiment) -> Result<()> {
    let spec = experiment.spec();
    let (timed, per_run) = calibrate(experiment, std::time::Duration::from_millis(1000));
    let jobs = super::resolve_jobs(None)?;
    let runs = experiment.n_runs();
    let cpu = per_run * runs as f64;
    let cells: Vec<serde_json::Value> = experiment
        .cells()
        .iter()
        .map(|c| {
            let mut cell = serde_json::Map::new();
            cell.insert("cell_id".into(), c.id.into());
            for &axis in Axis::for_task(spec.task) {
                let value = match axis {
                    Axis::Waypoints | Axis::Boxes => c.value_text(axis, spec.episodes).into(),
                    Axis::AdviceEpisodes => c.advice_episodes.into(),
                    Axis::Epsilon | Axis::Alpha | Axis::Gamma | Axis::SupervisorFraction => {
                        c.number(axis).into()
                    }
                };
                cell.insert(axis.name().into(), value);
            }
            cell.insert("role".into(), role(c).into());
            serde_json::Value::Object(cell)
        })
        .collect();
    let value = serde_json::json!({
        "spec": args.spec.display().to_string(),
        "name": spec.name,
        "task": spec.task.name(),
        "master_seed": spec.seed.to_string(),
        "spec_hash": crate::spec::canonical::hash(spec),
        "replicates": spec.replicates,
        "episodes": spec.episodes,
        "runs": runs,
        "cells": cells,
        "estimate": {
            "calibration_runs": timed,
            "seconds_per_run": per_run,
            "cpu_seconds": cpu,
            "jobs": jobs,
            "wall_seconds": cpu / jobs as f64,
            "note": "from replicate 0.. of the first cells, timed on this machine; early runs of a cell are not always typical of its later ones",
        },
    });
    let mut text = serde_json::to_string_pretty(&value).expect("serialisable");
    text.push('\n');
    super::write_stdout(text.as_bytes())
}

/// `srl-sweep validate`.
pub fn validate(args: &ValidateArgs, worlds: &Worlds) -> Result<()> {
    let overrides = super::run::overrides(&args.set)?;
    let experiment = Experiment::new_in(
        super::read_sweep_spec(&args.spec, &overrides, worlds)?.0,
        worlds,
    )?;
    if args.json {
        return json(args, &experiment);
    }
    let spec = experiment.spec();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: ok — task {}, {} cells × {} replicates = {} runs of {} episodes (master seed {}, spec hash {})",
        args.spec.display(),
        spec.task.name(),
        experiment.cells().len(),
        spec.replicates,
        experiment.n_runs(),
        spec.episodes,
        spec.seed,
        crate::spec::canonical::hash(spec)
    );
    if let Some(seq) = &spec.sequential {
        let _ = writeln!(
            out,
            "sequential replication: the {} replicates are a pilot; batches follow until each comparison's 95% interval of Δ RMST on {} has a half-width of at most {} (at most {} replicates per cell, {} runs)",
            spec.replicates,
            seq.metric,
            seq.delta_rmst,
            experiment.width(),
            experiment.id_space()
        );
    }
    // The task's axes, each as wide as its name or its widest value.
    let axes = Axis::for_task(spec.task);
    let rows: Vec<Vec<String>> = experiment
        .cells()
        .iter()
        .map(|c| {
            axes.iter()
                .map(|&a| match a {
                    Axis::Epsilon | Axis::Alpha | Axis::Gamma | Axis::SupervisorFraction => {
                        c.number(a).to_string()
                    }
                    Axis::AdviceEpisodes => c.advice_episodes.map_or("-".into(), |k| k.to_string()),
                    Axis::Waypoints => c.waypoints.clone().unwrap_or_else(|| "-".into()),
                    Axis::Boxes => c.value_text(a, spec.episodes),
                })
                .collect()
        })
        .collect();
    let widths: Vec<usize> = axes
        .iter()
        .enumerate()
        .map(|(i, a)| {
            rows.iter()
                .map(|r| r[i].chars().count())
                .chain([a.name().len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let _ = write!(out, "cell");
    for (a, w) in axes.iter().zip(&widths) {
        let _ = write!(out, "  {:>w$}", a.name());
    }
    let _ = writeln!(out, "  role");
    for (c, row) in experiment.cells().iter().zip(&rows) {
        let _ = write!(out, "{:>4}", c.id);
        for (v, w) in row.iter().zip(&widths) {
            let _ = write!(out, "  {v:>w$}");
        }
        let _ = writeln!(out, "  {}", role(c));
    }
    super::write_stdout(out.as_bytes())
}

/// A cell's role, as the tables say it.
fn role(c: &Cell) -> &'static str {
    if c.is_baseline() {
        "baseline"
    } else {
        "supervised"
    }
}

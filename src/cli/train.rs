//! `srl-sweep train`: one training run, episode by episode, then its metrics. Its flags are
//! overrides of the spec's keys, applied before validation, so ranges, defaults and messages
//! are the spec's own.

use std::io::Write;
use std::path::PathBuf;

use crate::error::{Error, Result};
use crate::spec::document::toml_string;
use crate::spec::{Axes, Override, Section};
use crate::sweep::Experiment;
use crate::world::Worlds;

/// Arguments of `train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Spec file (everything but `[sweep]` and `[report]` is read; the `[agent]` values define the
    /// run).
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// gridworld | cartpole-swingup | cartpole-balance (the spec's `task`).
    #[arg(long)]
    pub task: Option<String>,
    /// Master seed (the spec's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Replicate index: `train` reproduces run (cell, replicate) of a sweep exactly.
    #[arg(long, default_value_t = 0)]
    pub replicate: u32,
    /// Training budget in episodes (the spec's `episodes`).
    #[arg(long)]
    pub episodes: Option<u64>,
    /// Exploration probability ε (`agent.epsilon`).
    #[arg(long, allow_hyphen_values = true)]
    pub epsilon: Option<f64>,
    /// Supervisor fraction f, 0 = plain Q-learning (`agent.supervisor_fraction`).
    #[arg(long, allow_hyphen_values = true)]
    pub supervisor_fraction: Option<f64>,
    /// Waypoint set, grid world (`gridworld.waypoints`).
    #[arg(long)]
    pub waypoints: Option<String>,
    /// Set any other spec key, e.g. --set agent.alpha=0.5 (TOML syntax; repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl TrainArgs {
    /// The flags as spec overrides.
    fn overrides(&self) -> Result<Vec<Override>> {
        let mut o = Vec::new();
        if let Some(task) = &self.task {
            o.push(Override::flag("--task", task, "task", toml_string(task)));
        }
        if let Some(seed) = self.seed {
            o.push(Override::flag(
                "--seed",
                &seed.to_string(),
                "seed",
                seed.to_string(),
            ));
        }
        if let Some(e) = self.episodes {
            o.push(Override::flag(
                "--episodes",
                &e.to_string(),
                "episodes",
                e.to_string(),
            ));
        }
        if let Some(e) = self.epsilon {
            o.push(Override::flag(
                "--epsilon",
                &e.to_string(),
                "agent.epsilon",
                format!("{e:?}"),
            ));
        }
        if let Some(f) = self.supervisor_fraction {
            o.push(Override::flag(
                "--supervisor-fraction",
                &f.to_string(),
                "agent.supervisor_fraction",
                format!("{f:?}"),
            ));
        }
        if let Some(w) = &self.waypoints {
            o.push(Override::flag(
                "--waypoints",
                w,
                "gridworld.waypoints",
                toml_string(w),
            ));
        }
        o.extend(super::run::overrides(&self.set)?);
        Ok(o)
    }
}

/// `srl-sweep train`.
pub fn train(args: &TrainArgs, worlds: &Worlds) -> Result<()> {
    let mut spec = super::load_spec(
        args.spec.as_deref(),
        &Section::TRAINING,
        &args.overrides()?,
        worlds,
    )?;
    // One run of the [agent] values: the axes are not read.
    spec.axes = Axes::default();
    let experiment = Experiment::new_in(spec, worlds)?;
    let cell = experiment
        .cells()
        .last()
        .expect("an experiment has a cell")
        .clone();
    let spec = experiment.spec();
    // The table alone goes to standard output (any CSV reader takes it as it is); what the run
    // was and what it found go to standard error.
    eprintln!(
        "# srl train: task {}, {}, seed {}, replicate {}",
        spec.task.name(),
        cell.label(),
        spec.seed,
        args.replicate
    );
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let io = |e| Error::io("writing to stdout", e);
    let world = experiment.world();
    writeln!(out, "{}", world.episode_columns().join(",")).map_err(io)?;
    let mut failed = Ok(());
    let replay = experiment.replay(&cell, args.replicate, |row| {
        if failed.is_ok() {
            failed = writeln!(out, "{}", row.join(","));
        }
    });
    failed.map_err(io)?;
    out.flush().map_err(io)?;
    for (name, value) in world.summary(&replay.record) {
        eprintln!("# {name}: {value}");
    }
    Ok(())
}

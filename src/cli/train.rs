//! `srl-sweep train`: one training run, episode by episode, then its metrics. Its flags are
//! overrides of the spec's keys, applied before validation, so ranges, defaults and messages
//! are the spec's own.

use std::io::Write;
use std::path::PathBuf;

use srl::error::{Error, Result};
use srl::named::Named;
use srl::spec::document::toml_string;
use srl::spec::{Axes, Override, Section};
use srl::sweep::{Episode, Experiment};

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
pub fn train(args: &TrainArgs) -> Result<()> {
    let mut spec = super::load_spec(args.spec.as_deref(), &Section::TRAINING, &args.overrides()?)?;
    // One run of the [agent] values: the axes are not read.
    spec.axes = Axes::default();
    let experiment = Experiment::new(spec)?;
    let cell = experiment
        .cells()
        .last()
        .expect("an experiment has a cell")
        .clone();
    let spec = experiment.spec();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let io = |e| Error::io("writing to stdout", e);
    writeln!(
        out,
        "# srl train: task {}, {}, seed {}, replicate {}",
        spec.task.name(),
        cell.label(),
        spec.seed,
        args.replicate
    )
    .map_err(io)?;
    let grid = experiment.grid_training(&cell).is_some();
    if grid {
        writeln!(out, "episode,steps,return,eval_length").map_err(io)?;
    } else {
        writeln!(out, "episode,steps,return,steps_upright,longest_upright,eval_steps_upright,eval_longest_upright").map_err(io)?;
    }
    let mut failed = Ok(());
    let replay = experiment.replay(&cell, args.replicate, |episode| {
        if failed.is_err() {
            return;
        }
        failed = match episode {
            Episode::Grid(e) => {
                let eval = e.eval_length.map_or(String::new(), |n| n.to_string());
                writeln!(
                    out,
                    "{},{},{},{}",
                    e.episode, e.steps, e.episode_return, eval
                )
            }
            Episode::CartPole(e) => {
                let t = &e.training;
                let (a, b) = e.evaluation.map_or((String::new(), String::new()), |v| {
                    (v.steps_upright.to_string(), v.longest_upright.to_string())
                });
                writeln!(
                    out,
                    "{},{},{},{},{},{a},{b}",
                    e.episode, t.steps, t.episode_return, t.steps_upright, t.longest_upright
                )
            }
        };
    });
    failed.map_err(io)?;
    let r = &replay.record;
    if let Some(training) = experiment.grid_training(&cell) {
        let show =
            |v: Option<u32>| v.map_or(format!("censored (> {})", spec.episodes), |n| n.to_string());
        writeln!(out, "# optimal_length: {}", training.world.optimal_length()).map_err(io)?;
        writeln!(out, "# e_find: {}", show(r.e_find)).map_err(io)?;
        writeln!(out, "# e_conv: {}", show(r.e_conv)).map_err(io)?;
        writeln!(out, "# total_steps: {}", r.total_steps).map_err(io)?;
    } else if let Some(c) = &r.cartpole {
        let show = |v: Option<u32>| v.map_or("censored".to_string(), |n| n.to_string());
        writeln!(out, "# e_conv: {}", show(r.e_conv)).map_err(io)?;
        writeln!(out, "# e_find: {}", show(r.e_find)).map_err(io)?;
        writeln!(out, "# total_steps: {}", r.total_steps).map_err(io)?;
        let never = |v: Option<u32>| v.map_or("never".to_string(), |n| n.to_string());
        writeln!(out, "# recovery_2deg: {}", never(c.recovery_2deg)).map_err(io)?;
        writeln!(out, "# recovery_5deg: {}", never(c.recovery_5deg)).map_err(io)?;
        writeln!(out, "# perturbation_failed: {}", c.perturbation_failed).map_err(io)?;
    }
    out.flush().map_err(io)
}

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
    let grid = experiment.grid_training(&cell).is_some();
    if grid {
        writeln!(out, "episode,steps,return,eval_length").map_err(io)?;
    } else {
        writeln!(
            out,
            "episode,steps,return,steps_upright,longest_upright,eval_score"
        )
        .map_err(io)?;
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
                let score = e
                    .evaluation
                    .map_or(String::new(), |v| format!("{:?}", v.score()));
                writeln!(
                    out,
                    "{},{},{},{},{},{score}",
                    e.episode, t.steps, t.episode_return, t.steps_upright, t.longest_upright
                )
            }
        };
    });
    failed.map_err(io)?;
    out.flush().map_err(io)?;
    let r = &replay.record;
    let show = |v: Option<u32>| v.map_or("censored".to_string(), |n| n.to_string());
    if let Some(training) = experiment.grid_training(&cell) {
        eprintln!("# optimal_length: {}", training.world.optimal_length());
        eprintln!("# e_find: {}", show(r.e_find));
        eprintln!("# e_conv: {}", show(r.e_conv));
        eprintln!("# total_steps: {}", r.total_steps);
    } else if let Some(c) = &r.cartpole {
        let never = |v: Option<u32>| v.map_or("never".to_string(), |n| n.to_string());
        eprintln!("# e_find: {}", show(r.e_find));
        eprintln!("# e_conv: {}", show(r.e_conv));
        eprintln!("# auc: {}", c.auc);
        eprintln!("# final_score: {}", c.final_score);
        eprintln!("# total_steps: {}", r.total_steps);
        eprintln!("# balance_steps: {}", c.balance_steps);
        eprintln!("# impulse_failed: {}", c.impulse_failed);
        eprintln!("# catch_steps: {}", never(c.catch_steps));
        eprintln!("# recovery_2deg: {}", never(c.recovery_2deg));
        eprintln!("# recovery_5deg: {}", never(c.recovery_5deg));
        eprintln!("# tolerance_pos: {}", c.tolerance_pos);
        eprintln!("# tolerance_neg: {}", c.tolerance_neg);
        eprintln!("# swingup_steps_upright: {}", c.swingup_steps_upright);
        eprintln!(
            "# entry_lq_command: {}",
            c.entry_lq_command
                .map_or("never in U".to_string(), |u| u.to_string())
        );
    }
    Ok(())
}

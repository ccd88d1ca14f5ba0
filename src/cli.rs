//! The `srl-sweep` command line: argument parsing and the commands that are not the sweep
//! itself (`lq`, `rollout`, `train`). `main.rs` only calls [`main_with_args`].

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand, ValueEnum};

use crate::control::RecoveryTracker;
use crate::control::lq::{LqController, LqDesign, LqVariant, design};
use crate::env::cartpole::{CartPoleParams, CartPoleState};
use crate::error::{Error, Result};
use crate::spec::{Section, Spec, Task};
use crate::sweep::{Cell, Experiment};
use crate::train::{CartPoleEpisode, GridEpisode};

/// srl: how much does a supervisor speed up Q-learning?
#[derive(Debug, Parser)]
#[command(name = "srl-sweep", version, about, long_about = None)]
#[command(
    after_help = "Run a sweep with `srl-sweep SPEC.toml` (the same as `srl-sweep run SPEC.toml`)."
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a sweep: every cell × replicate of SPEC, in parallel, then its report.
    Run(crate::sweep::runner::RunArgs),
    /// Check a spec, print its cells and the number of runs; computes nothing.
    Validate {
        /// The spec file.
        spec: PathBuf,
    },
    /// Merge the shards of a sharded sweep into runs.csv and curves.csv.
    Merge {
        /// The sweep's output directory (holding shards/).
        dir: PathBuf,
    },
    /// Recompute the report (summary.csv, comparisons.csv, report.md, report.json, figures/)
    /// from a sweep directory's spec.toml, runs.csv and curves.csv.
    Report {
        /// The sweep's output directory.
        dir: PathBuf,
        /// Worker threads (default: SLURM_CPUS_PER_TASK if set, else the available cores).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Print the LQ design for the spec's cart-pole and [lq] weights (defaults without a spec).
    Lq {
        /// Spec file ([cartpole] and [lq] are read).
        #[arg(long)]
        spec: Option<PathBuf>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Simulate the cart-pole under a controller and write its trajectory as CSV.
    Rollout(RolloutArgs),
    /// One training run, printed episode by episode, then its metrics.
    Train(TrainArgs),
}

/// Controllers for `rollout`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Controller {
    /// LQ, unclamped.
    Lq,
    /// LQ clamped to ±force.
    LqClamped,
    /// LQ's nearest available action (−F, 0, +F).
    LqNearest,
    /// Forces read from --forces, one per line.
    OpenLoop,
}

/// Arguments of `rollout`.
#[derive(Debug, clap::Args)]
pub struct RolloutArgs {
    /// Spec file ([cartpole] and [lq] are read).
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// The controller.
    #[arg(long, value_enum)]
    pub controller: Controller,
    /// Text file of forces (N), one per line, for open-loop.
    #[arg(long)]
    pub forces: Option<PathBuf>,
    /// Initial state X,XDOT,THETA,THETADOT in SI units and radians.
    #[arg(long, allow_hyphen_values = true)]
    pub init: String,
    /// Number of steps.
    #[arg(long)]
    pub steps: usize,
    /// Write the CSV here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Spec file (everything but [sweep] is read; the [agent] values are the defaults here).
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// gridworld | cartpole-swingup | cartpole-balance (default: the spec's, else gridworld).
    #[arg(long)]
    pub task: Option<String>,
    /// Master seed (default: the spec's, else 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Replicate index: `train` reproduces run (cell, replicate) of a sweep exactly.
    #[arg(long, default_value_t = 0)]
    pub replicate: u32,
    /// Training budget in episodes.
    #[arg(long)]
    pub episodes: Option<u32>,
    /// Exploration probability ε.
    #[arg(long)]
    pub epsilon: Option<f64>,
    /// Supervisor fraction f (0 = plain Q-learning).
    #[arg(long)]
    pub supervisor_fraction: Option<f64>,
    /// Waypoint set (grid world).
    #[arg(long)]
    pub waypoints: Option<String>,
}

/// Parses `args` (program name first), runs the command and returns the exit code.
pub fn main_with_args(args: Vec<String>) -> i32 {
    let args = insert_default_subcommand(args);
    let cli = match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match run(cli) {
        Ok(()) => 0,
        // A closed pipe (`srl-sweep validate s.toml | head`) is not a failure.
        Err(Error::Io { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}

/// Writes `bytes` to standard output.
pub fn write_stdout(bytes: &[u8]) -> Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(bytes)
        .and_then(|()| out.flush())
        .map_err(|e| Error::io("writing to standard output", e))
}

/// `srl-sweep SPEC.toml ...` means `srl-sweep run SPEC.toml ...`.
fn insert_default_subcommand(mut args: Vec<String>) -> Vec<String> {
    const COMMANDS: [&str; 9] = [
        "run", "validate", "merge", "report", "lq", "rollout", "train", "help", "-h",
    ];
    if let Some(first) = args.get(1) {
        let is_flag = first.starts_with('-');
        if !is_flag && !COMMANDS.contains(&first.as_str()) {
            args.insert(1, "run".into());
        }
    }
    args
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(args) => crate::sweep::runner::run(&args),
        Command::Validate { spec } => crate::sweep::runner::validate(&spec),
        Command::Merge { dir } => crate::sweep::shard::merge(&dir),
        Command::Report { dir, jobs } => report(&dir, false, jobs),
        Command::Lq { spec, json } => lq(spec.as_deref(), json),
        Command::Rollout(args) => rollout(&args),
        Command::Train(args) => train(&args),
    }
}

/// Writes the report of `dir` and says where it is (unless `quiet`).
/// The bootstrap work runs on a pool of `jobs` threads (resolved like `run --jobs`).
pub fn report(dir: &Path, quiet: bool, jobs: Option<usize>) -> Result<()> {
    let started = std::time::Instant::now();
    let jobs = crate::sweep::runner::resolve_jobs(jobs)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Failed(format!("starting {jobs} worker threads: {e}")))?;
    pool.install(|| crate::report::write_report(dir))?;
    if !quiet {
        eprintln!(
            "report: {} ({:.2} s)",
            dir.join("report.md").display(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// Reads only `sections` of an optional spec (defaults without one).
fn load_spec(path: Option<&Path>, sections: &[Section]) -> Result<Spec> {
    match path {
        Some(p) => Ok(Spec::from_file(p, sections)?),
        None => Ok(Spec::defaults()),
    }
}

fn lq_design(spec: &Spec) -> Result<LqDesign> {
    design(&spec.cartpole.params, &spec.lq).map_err(|e| Error::Input(e.to_string()))
}

fn lq(spec: Option<&Path>, json: bool) -> Result<()> {
    let spec = load_spec(spec, &[Section::Cartpole, Section::Lq])?;
    let d = lq_design(&spec)?;
    let rows = |m: &nalgebra::Matrix4<f64>| -> Vec<Vec<f64>> {
        (0..4)
            .map(|i| (0..4).map(|j| m[(i, j)]).collect())
            .collect()
    };
    if json {
        let value = serde_json::json!({
            "A": rows(&d.a),
            "B": d.b.iter().copied().collect::<Vec<_>>(),
            "A_d": rows(&d.a_d),
            "B_d": d.b_d.iter().copied().collect::<Vec<_>>(),
            "Q_diag": d.weights.q_diag,
            "R": d.weights.r,
            "K": d.k.iter().copied().collect::<Vec<_>>(),
            "P": rows(&d.p),
            "closed_loop_eigenvalues": d.closed_loop_eigenvalues.iter().map(|z| [z.0, z.1]).collect::<Vec<_>>(),
            "max_abs_eigenvalue": d.max_abs_eigenvalue,
            "dt": spec.cartpole.params.dt,
            "riccati_iterations": d.iterations,
        });
        let mut text = serde_json::to_string_pretty(&value).expect("serialisable");
        text.push('\n');
        return write_stdout(text.as_bytes());
    }
    write_stdout(format_design(&d, &spec.cartpole.params).as_bytes())
}

fn format_design(d: &LqDesign, p: &CartPoleParams) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let matrix = |s: &mut String, name: &str, m: &nalgebra::Matrix4<f64>| {
        let _ = writeln!(s, "{name} =");
        for i in 0..4 {
            let _ = writeln!(
                s,
                "  [{:>16.9e} {:>16.9e} {:>16.9e} {:>16.9e}]",
                m[(i, 0)],
                m[(i, 1)],
                m[(i, 2)],
                m[(i, 3)]
            );
        }
    };
    let _ = writeln!(
        s,
        "LQ design about upright, state (x, x_dot, theta, theta_dot), Euler dt = {} s",
        p.dt
    );
    matrix(&mut s, "A_d", &d.a_d);
    let _ = writeln!(s, "B_d = {:?}", d.b_d.iter().collect::<Vec<_>>());
    let _ = writeln!(s, "Q = diag{:?}, R = {}", d.weights.q_diag, d.weights.r);
    matrix(&mut s, "P", &d.p);
    let _ = writeln!(
        s,
        "K = [{:.10}, {:.10}, {:.10}, {:.10}]   (u = -K s)",
        d.k[0], d.k[1], d.k[2], d.k[3]
    );
    let _ = writeln!(s, "closed-loop eigenvalues of A_d - B_d K:");
    for (re, im) in &d.closed_loop_eigenvalues {
        let _ = writeln!(s, "  {re:.12} {im:+.12}i   |z| = {:.12}", re.hypot(*im));
    }
    let _ = writeln!(
        s,
        "max |eigenvalue| = {:.12} (Riccati iterations: {})",
        d.max_abs_eigenvalue, d.iterations
    );
    s
}

fn parse_init(text: &str) -> Result<CartPoleState> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 4 {
        return Err(Error::Input(format!(
            "--init: expected X,XDOT,THETA,THETADOT (four numbers), got {text:?}"
        )));
    }
    let mut v = [0.0; 4];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                Error::Input(format!(
                    "--init: component {} ({p:?}) is not a finite number",
                    i + 1
                ))
            })?;
    }
    Ok(CartPoleState::new(v[0], v[1], v[2], v[3]))
}

fn read_forces(path: &Path, steps: usize) -> Result<Vec<f64>> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Error::Input(format!(
            "{}: cannot read the forces file: {e}",
            path.display()
        ))
    })?;
    let mut forces = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let f = t
            .parse::<f64>()
            .ok()
            .filter(|f| f.is_finite())
            .ok_or_else(|| {
                let column = line.len() - line.trim_start().len() + 1;
                Error::Input(format!(
                    "{}:{}:{column}: {t:?} is not a force in newtons",
                    path.display(),
                    i + 1
                ))
            })?;
        forces.push(f);
    }
    if forces.len() < steps {
        return Err(Error::Input(format!(
            "{}: has {} forces, but --steps {steps} needs one per step",
            path.display(),
            forces.len()
        )));
    }
    Ok(forces)
}

fn rollout(args: &RolloutArgs) -> Result<()> {
    let spec = load_spec(args.spec.as_deref(), &[Section::Cartpole, Section::Lq])?;
    let params = spec.cartpole.params;
    let init = parse_init(&args.init)?;
    let forces = match (args.controller, &args.forces) {
        (Controller::OpenLoop, Some(path)) => Some(read_forces(path, args.steps)?),
        (Controller::OpenLoop, None) => {
            return Err(Error::Input(
                "--controller open-loop needs --forces FILE".into(),
            ));
        }
        (_, Some(_)) => {
            return Err(Error::Input(
                "--forces is only used with --controller open-loop".into(),
            ));
        }
        _ => None,
    };
    let lq = match args.controller {
        Controller::OpenLoop => None,
        _ => Some(LqController::new(
            &lq_design(&spec)?,
            params.force_magnitude,
        )),
    };
    let variant = match args.controller {
        Controller::LqClamped => LqVariant::Clamped,
        Controller::LqNearest => LqVariant::Nearest,
        _ => LqVariant::Unclamped,
    };
    let mut csv = String::new();
    csv.push_str("step,t,x,x_dot,theta,theta_dot,force");
    if lq.is_some() {
        csv.push_str(",u_lq_raw");
    }
    csv.push('\n');
    let mut state = init;
    let mut tracker = RecoveryTracker::new(params.track_limit);
    for k in 0..=args.steps {
        tracker.observe(&state);
        let (force, raw) = if k == args.steps {
            (f64::NAN, f64::NAN)
        } else if let Some(f) = &forces {
            (f[k], f64::NAN)
        } else {
            let c = lq.as_ref().expect("an LQ controller");
            (c.force(&state, variant), c.command(&state))
        };
        use std::fmt::Write as _;
        let t = k as f64 * params.dt;
        let _ = write!(
            csv,
            "{k},{t:?},{:?},{:?},{:?},{:?},{}",
            state.x,
            state.x_dot,
            state.theta,
            state.theta_dot,
            fmt_force(force)
        );
        if lq.is_some() {
            let _ = write!(csv, ",{}", fmt_force(raw));
        }
        csv.push('\n');
        if k < args.steps {
            state = params.step(&state, force);
        }
    }
    let upright = crate::env::cartpole::wrap_angle(init.theta).abs()
        <= crate::control::recovery::FALL_DEG.to_radians();
    let summary = if upright {
        let r = tracker.finish();
        let show = |v: Option<u32>| v.map_or("never".to_string(), |n| n.to_string());
        Some(format!(
            "recovery (steps until |theta| stays within the band): 2 deg: {}, 5 deg: {}{}",
            show(r.steps_2deg),
            show(r.steps_5deg),
            if r.failed {
                " (failed: the pole passed 15 deg or the cart left the track)"
            } else {
                ""
            }
        ))
    } else {
        None
    };
    match &args.out {
        Some(path) => {
            crate::report::write_atomic(path, csv.as_bytes())?;
            let mut text = format!("wrote {} ({} steps)\n", path.display(), args.steps);
            if let Some(s) = summary {
                text.push_str(&s);
                text.push('\n');
            }
            write_stdout(text.as_bytes())?;
        }
        None => {
            write_stdout(csv.as_bytes())?;
            if let Some(s) = summary {
                eprintln!("{s}");
            }
        }
    }
    Ok(())
}

fn fmt_force(f: f64) -> String {
    if f.is_nan() {
        "nan".into()
    } else {
        format!("{f:?}")
    }
}

fn train(args: &TrainArgs) -> Result<()> {
    let sections = [
        Section::Top,
        Section::Agent,
        Section::Gridworld,
        Section::Waypoints,
        Section::Cartpole,
        Section::Lq,
    ];
    let mut spec = load_spec(args.spec.as_deref(), &sections)?;
    if let Some(name) = &args.task {
        let task = Task::from_name(name).ok_or_else(|| {
            Error::Input(format!(
                "--task: unknown task {name:?} (expected gridworld, cartpole-swingup or cartpole-balance)"
            ))
        })?;
        if task != spec.task && args.spec.is_none() {
            // Without a spec, take the new task's defaults.
            let mut fresh = Spec::defaults();
            if task != Task::Gridworld {
                fresh.agent.params = crate::agent::AgentParams::CARTPOLE;
                fresh.episodes = 2_000;
            }
            spec = fresh;
        }
        spec.task = task;
    }
    spec.axes = Default::default();
    if let Some(seed) = args.seed {
        spec.seed = seed;
    }
    if let Some(e) = args.episodes {
        if e == 0 {
            return Err(Error::Input("--episodes must be at least 1".into()));
        }
        spec.episodes = e;
    }
    let unit = |name: &str, v: f64| {
        if (0.0..=1.0).contains(&v) {
            Ok(v)
        } else {
            Err(Error::Input(format!("{name}: {v} is outside [0, 1]")))
        }
    };
    if let Some(e) = args.epsilon {
        spec.agent.params.epsilon = unit("--epsilon", e)?;
    }
    if let Some(f) = args.supervisor_fraction {
        spec.agent.supervisor_fraction = unit("--supervisor-fraction", f)?;
    }
    if let Some(w) = &args.waypoints {
        if spec.task != Task::Gridworld {
            return Err(Error::Input(
                "--waypoints: waypoints are grid-world advice".into(),
            ));
        }
        if !spec.waypoint_sets.contains_key(w) {
            let known: Vec<&str> = spec.waypoint_sets.keys().map(String::as_str).collect();
            return Err(Error::Input(format!(
                "--waypoints: unknown set {w:?} (known: {})",
                known.join(", ")
            )));
        }
        spec.gridworld.waypoints = w.clone();
    }
    let f = spec.agent.supervisor_fraction;
    let cell = Cell {
        id: 0,
        epsilon: spec.agent.params.epsilon,
        alpha: spec.agent.params.alpha,
        gamma: spec.agent.params.gamma,
        supervisor_fraction: f,
        waypoints: (spec.task == Task::Gridworld && f > 0.0)
            .then(|| spec.gridworld.waypoints.clone()),
    };
    let experiment = Experiment::new(spec)?;
    let seeds = experiment.seeds(&cell, args.replicate);
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let io = |e| Error::io("writing to stdout", e);
    writeln!(
        out,
        "# srl train: task {}, {}, seed {}, replicate {}",
        experiment.spec().task.name(),
        cell.label(),
        experiment.spec().seed,
        args.replicate
    )
    .map_err(io)?;
    if let Some(training) = experiment.grid_training(&cell) {
        writeln!(out, "episode,steps,return,eval_length").map_err(io)?;
        let mut failed = Ok(());
        let o = training.run(&seeds, |e: &GridEpisode| {
            let eval = e.eval_length.map_or(String::new(), |n| n.to_string());
            if failed.is_ok() {
                failed = writeln!(
                    out,
                    "{},{},{},{}",
                    e.episode, e.steps, e.episode_return, eval
                );
            }
        });
        failed.map_err(io)?;
        let show = |v: Option<u32>| {
            v.map_or(
                format!("censored (> {})", experiment.spec().episodes),
                |n| n.to_string(),
            )
        };
        writeln!(out, "# optimal_length: {}", training.world.optimal_length()).map_err(io)?;
        writeln!(out, "# e_find: {}", show(o.e_find)).map_err(io)?;
        writeln!(out, "# e_conv: {}", show(o.e_conv)).map_err(io)?;
        writeln!(out, "# total_steps: {}", o.total_steps).map_err(io)?;
    } else if let Some(training) = experiment.cartpole_training(&cell) {
        writeln!(out, "episode,steps,return,steps_upright,longest_upright,eval_steps_upright,eval_longest_upright").map_err(io)?;
        let mut failed = Ok(());
        let o = training.run(&seeds, |e: &CartPoleEpisode| {
            let t = &e.training;
            let (a, b) = e.evaluation.map_or((String::new(), String::new()), |v| {
                (v.steps_upright.to_string(), v.longest_upright.to_string())
            });
            if failed.is_ok() {
                failed = writeln!(
                    out,
                    "{},{},{},{},{},{a},{b}",
                    e.episode, t.steps, t.episode_return, t.steps_upright, t.longest_upright
                );
            }
        });
        failed.map_err(io)?;
        let show = |v: Option<u32>| v.map_or("censored".to_string(), |n| n.to_string());
        writeln!(out, "# e_conv: {}", show(o.e_conv)).map_err(io)?;
        writeln!(out, "# e_find: {}", show(o.e_find)).map_err(io)?;
        writeln!(out, "# total_steps: {}", o.total_steps).map_err(io)?;
        let never = |v: Option<u32>| v.map_or("never".to_string(), |n| n.to_string());
        writeln!(out, "# recovery_2deg: {}", never(o.recovery.steps_2deg)).map_err(io)?;
        writeln!(out, "# recovery_5deg: {}", never(o.recovery.steps_5deg)).map_err(io)?;
        writeln!(out, "# perturbation_failed: {}", o.recovery.failed).map_err(io)?;
    }
    out.flush().map_err(io)
}

//! The `srl-sweep` command line: one file per command. This is the only part of the program
//! that prints, draws progress or installs signal handlers; everything it runs is the `srl`
//! library's.

pub mod compare;
pub mod docs;
pub mod lq;
pub mod merge;
pub mod progress;
pub mod report;
pub mod rollout;
pub mod run;
pub mod signal;
pub mod slurm;
pub mod status;
pub mod train;
pub mod validate;

use std::io::Write;
use std::path::Path;

use clap::{Parser, Subcommand};
use srl::error::{Error, Result};
use srl::spec::{Override, Section, Spec};

/// srl: how much does a supervisor speed up Q-learning?
#[derive(Debug, Parser)]
#[command(name = "srl-sweep", version, about, long_about = None, propagate_version = true)]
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
    Run(run::RunArgs),
    /// Check a spec, print its cells and the number of runs; computes nothing.
    Validate(validate::ValidateArgs),
    /// Merge the shards of a sharded sweep into runs.csv and curves.csv, then report.
    Merge(merge::MergeArgs),
    /// Where each shard of a sharded sweep stands, and how to resubmit the missing ones.
    Status(status::StatusArgs),
    /// Write (and with --submit, submit) the SLURM job array and merge job of a sweep.
    Slurm(slurm::SlurmArgs),
    /// Recompute the report (summary.csv, comparisons.csv, report.md, report.json, figures/)
    /// from a sweep directory's spec.toml, runs.csv and curves.csv.
    Report(report::ReportArgs),
    /// Compare sweep B with sweep A cell by cell (cells matched by their parameters); writes
    /// compare.md and compare.csv.
    Compare(compare::CompareArgs),
    /// Print the LQ design for the spec's cart-pole and `[lq]` weights (defaults without a spec).
    Lq(lq::LqArgs),
    /// Simulate the cart-pole under a controller and write its trajectory as CSV.
    Rollout(rollout::RolloutArgs),
    /// One training run, printed episode by episode, then its metrics.
    Train(train::TrainArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    Completions(docs::CompletionsArgs),
    /// Print the man page (roff).
    Man,
}

/// Parses `args` (the program name first), runs the command, prints any error and returns the
/// exit code: the whole program, for `main` and for the Python package's `python -m srl`.
pub fn main_with(args: Vec<String>) -> i32 {
    let args = insert_default_subcommand(args);
    let cli = match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let result = match cli.command {
        Command::Run(args) => run::run(&args),
        Command::Validate(args) => validate::validate(&args),
        Command::Merge(args) => merge::merge(&args),
        Command::Status(args) => status::status(&args),
        Command::Slurm(args) => slurm::slurm(&args),
        Command::Report(args) => report::report(&args),
        Command::Compare(args) => compare::compare(&args),
        Command::Lq(args) => lq::lq(&args),
        Command::Rollout(args) => rollout::rollout(&args),
        Command::Train(args) => train::train(&args),
        Command::Completions(args) => docs::completions(&args),
        Command::Man => docs::man(),
    };
    match result {
        Ok(()) => 0,
        // A closed pipe (`srl-sweep validate s.toml | head`) is not a failure.
        Err(Error::Io { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}

/// `srl-sweep SPEC.toml ...` means `srl-sweep run SPEC.toml ...`.
pub fn insert_default_subcommand(mut args: Vec<String>) -> Vec<String> {
    const COMMANDS: [&str; 15] = [
        "run",
        "validate",
        "merge",
        "status",
        "slurm",
        "report",
        "compare",
        "lq",
        "rollout",
        "train",
        "completions",
        "man",
        "help",
        "-h",
        "-V",
    ];
    if let Some(first) = args.get(1) {
        let is_flag = first.starts_with('-');
        if !is_flag && !COMMANDS.contains(&first.as_str()) {
            args.insert(1, "run".into());
        }
    }
    args
}

/// Writes `bytes` to standard output.
pub fn write_stdout(bytes: &[u8]) -> Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(bytes)
        .and_then(|()| out.flush())
        .map_err(|e| Error::io("writing to standard output", e))
}

/// The worker count: `requested`, else `SLURM_CPUS_PER_TASK`, else the available cores.
pub fn resolve_jobs(requested: Option<usize>) -> Result<usize> {
    if let Some(j) = requested {
        if j == 0 {
            return Err(Error::Input("--jobs must be at least 1".into()));
        }
        return Ok(j);
    }
    if let Ok(v) = std::env::var("SLURM_CPUS_PER_TASK")
        && let Ok(j) = v.trim().parse::<usize>()
        && j > 0
    {
        return Ok(j);
    }
    Ok(std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// Reads a sweep spec: every section, `task` required, `--set` overrides applied.
pub fn load_sweep_spec(path: &Path, overrides: &[Override]) -> Result<Spec> {
    let spec = Spec::from_file(path, &Section::ALL, overrides)?;
    spec.require_task()?;
    Ok(spec)
}

/// Reads only `sections` of an optional spec (defaults without one).
pub fn load_spec(
    path: Option<&Path>,
    sections: &[Section],
    overrides: &[Override],
) -> Result<Spec> {
    Ok(match path {
        Some(p) => Spec::from_file(p, sections, overrides)?,
        None => Spec::parse("", Path::new("srl"), sections, overrides)?,
    })
}

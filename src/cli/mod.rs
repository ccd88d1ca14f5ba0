//! The `srl-sweep` command line: one file per command, mapping arguments to library calls and
//! their results and events to text. This is the only part of the library that prints, draws
//! progress or installs signal handlers.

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

use clap::{CommandFactory, Parser, Subcommand};

use crate::error::{Error, Result};
use crate::spec::{Override, Section, Spec};
use crate::world::Worlds;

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

/// The whole program over `worlds`, for `main` (and for a program that registers a world
/// beside the built-in ones, as `examples/chain_walk.rs` does): parses the arguments (the
/// program name first), runs the command, prints any error and gives the exit code.
pub fn main(
    args: impl IntoIterator<Item = std::ffi::OsString>,
    worlds: &Worlds,
) -> std::process::ExitCode {
    let args: Vec<String> = args
        .into_iter()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    std::process::ExitCode::from(main_with(args, worlds))
}

/// [`main`], returning the exit code as a number (for the Python package's `python -m srl`).
pub fn main_with(args: Vec<String>, worlds: &Worlds) -> u8 {
    let args = insert_default_subcommand(args);
    let cli = match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    if let Err(e) = check_isa_variable() {
        eprintln!("error: {e}");
        return e.exit_code() as u8;
    }
    let result = match cli.command {
        Command::Run(args) => run::run(&args, worlds),
        Command::Validate(args) => validate::validate(&args, worlds),
        Command::Merge(args) => merge::merge(&args, worlds),
        Command::Status(args) => status::status(&args, worlds),
        Command::Slurm(args) => slurm::slurm(&args, worlds),
        Command::Report(args) => report::report(&args, worlds),
        Command::Compare(args) => compare::compare(&args, worlds),
        Command::Lq(args) => lq::lq(&args),
        Command::Rollout(args) => rollout::rollout(&args),
        Command::Train(args) => train::train(&args, worlds),
        Command::Completions(args) => docs::completions(&args),
        Command::Man => docs::man(),
    };
    match result {
        Ok(()) => 0,
        // A closed pipe (`srl-sweep validate s.toml | head`) is not a failure.
        Err(Error::Io { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code() as u8
        }
    }
}

/// `SRL_ISA` may only name an instruction set srl offers (`baseline`): a misspelt value would
/// silently run the fastest.
fn check_isa_variable() -> Result<()> {
    match std::env::var(crate::lanes::ISA_VARIABLE) {
        Ok(v) if !v.eq_ignore_ascii_case("baseline") => Err(Error::Input(format!(
            "{}={v:?}: the only instruction set it can name is \"baseline\" (unset it to use the fastest there is)",
            crate::lanes::ISA_VARIABLE
        ))),
        _ => Ok(()),
    }
}

/// The names of the subcommands, as clap knows them (and `help`).
pub fn subcommand_names() -> Vec<String> {
    Cli::command()
        .get_subcommands()
        .map(|c| c.get_name().to_string())
        .chain(["help".to_string()])
        .collect()
}

/// `srl-sweep SPEC.toml ...` means `srl-sweep run SPEC.toml ...`.
pub fn insert_default_subcommand(mut args: Vec<String>) -> Vec<String> {
    if let Some(first) = args.get(1) {
        let is_flag = first.starts_with('-');
        if !is_flag && !subcommand_names().contains(first) {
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

/// Reads a sweep spec of a task of one of `worlds` once: every section, `task` required,
/// `--set` overrides applied; with the text as run.
pub fn read_sweep_spec(
    path: &Path,
    overrides: &[Override],
    worlds: &Worlds,
) -> Result<(Spec, String)> {
    Spec::read_sweep(path, overrides, &worlds.spec_worlds())
}

/// Reads only `sections` of an optional spec (defaults without one).
pub fn load_spec(
    path: Option<&Path>,
    sections: &[Section],
    overrides: &[Override],
    worlds: &Worlds,
) -> Result<Spec> {
    let spec_worlds = worlds.spec_worlds();
    Ok(match path {
        Some(p) => Spec::from_file_with(p, sections, overrides, &spec_worlds)?,
        None => Spec::parse_with("", Path::new("srl"), sections, overrides, &spec_worlds)?,
    })
}

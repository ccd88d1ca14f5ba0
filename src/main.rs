//! `srl-sweep`: parse, dispatch, print the error, choose the exit code
//! (0 ok, 1 a run or an I/O operation failed, 2 bad input or usage, 130 interrupted).

mod cli;

use clap::Parser;

use cli::{Cli, Command};
use srl::error::Error;

fn main() {
    let args = cli::insert_default_subcommand(std::env::args().collect());
    let cli = match Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            std::process::exit(if e.use_stderr() { 2 } else { 0 });
        }
    };
    let result = match cli.command {
        Command::Run(args) => cli::run::run(&args),
        Command::Validate(args) => cli::validate::validate(&args),
        Command::Merge(args) => cli::merge::merge(&args),
        Command::Status(args) => cli::status::status(&args),
        Command::Slurm(args) => cli::slurm::slurm(&args),
        Command::Report(args) => cli::report::report(&args),
        Command::Compare(args) => cli::compare::compare(&args),
        Command::Lq(args) => cli::lq::lq(&args),
        Command::Rollout(args) => cli::rollout::rollout(&args),
        Command::Train(args) => cli::train::train(&args),
        Command::Completions(args) => cli::docs::completions(&args),
        Command::Man => cli::docs::man(),
    };
    let code = match result {
        Ok(()) => 0,
        // A closed pipe (`srl-sweep validate s.toml | head`) is not a failure.
        Err(Error::Io { source, .. }) if source.kind() == std::io::ErrorKind::BrokenPipe => 0,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    };
    std::process::exit(code);
}

//! `srl-sweep completions SHELL` and `srl-sweep man`: shell completions and a man page,
//! generated from the same command-line definition the program parses.

use crate::error::{Error, Result};
use clap::CommandFactory;

use super::Cli;

/// Arguments of `srl-sweep completions`.
#[derive(Debug, clap::Args)]
pub struct CompletionsArgs {
    /// The shell: bash, zsh, fish, elvish or powershell.
    pub shell: clap_complete::Shell,
}

/// Prints the completion script for `args.shell` (e.g. `srl-sweep completions bash >
/// ~/.local/share/bash-completion/completions/srl-sweep`).
pub fn completions(args: &CompletionsArgs) -> Result<()> {
    let mut command = Cli::command();
    let mut out = Vec::new();
    clap_complete::generate(args.shell, &mut command, "srl-sweep", &mut out);
    super::write_stdout(&out)
}

/// Prints the man page (roff), e.g. `srl-sweep man > srl-sweep.1 && man ./srl-sweep.1`.
pub fn man() -> Result<()> {
    let mut out = Vec::new();
    clap_mangen::Man::new(Cli::command())
        .render(&mut out)
        .map_err(|e| Error::io("rendering the man page".to_string(), e))?;
    super::write_stdout(&out)
}

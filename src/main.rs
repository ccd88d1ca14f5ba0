//! `srl-sweep`: the command line of the `srl` library, over the built-in worlds.

fn main() -> std::process::ExitCode {
    srl::cli::main(std::env::args_os(), &srl::world::Worlds::builtin())
}

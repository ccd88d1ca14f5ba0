//! `srl-sweep`: the command line of the `srl` library, over the worlds it ships.

fn main() -> std::process::ExitCode {
    srl::cli::main(std::env::args_os(), &srl::world::Worlds::default())
}

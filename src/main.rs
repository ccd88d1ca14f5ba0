//! `srl-sweep`: parse, run, print the error chain, choose the exit code.

fn main() {
    let code = srl::cli::main_with_args(std::env::args().collect());
    std::process::exit(code);
}

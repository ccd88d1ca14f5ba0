//! `srl-sweep`: parse, dispatch, print the error, choose the exit code
//! (0 ok, 1 a run or an I/O operation failed, 2 bad input or usage, 130 interrupted).

mod cli;

fn main() {
    std::process::exit(cli::main_with(std::env::args().collect()));
}

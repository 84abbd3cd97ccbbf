//! The `uavcoop` command: a thin layer over the library. It parses arguments, loads the scenario,
//! calls the library, and writes the outputs atomically. Exit codes: 0 done, 2 bad input,
//! 1 internal error.

mod cli;

fn main() {
    std::process::exit(cli::main());
}

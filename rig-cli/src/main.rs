//! `rig`: the hanging-tether test-rig controller. A thin entry point: parse the command line, set
//! up logging, hand over to one function per subcommand (in `cli`), map the outcome to an exit
//! code (see `cli::exit` and the README).

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    cli::init_logging(args.quiet);
    match cli::dispatch(args) {
        Ok(code) => code,
        Err(error) => cli::report_error(&error),
    }
}

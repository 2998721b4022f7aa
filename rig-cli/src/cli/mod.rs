//! The command line: one module per subcommand, each with its clap `Args` and a `run` function.

pub mod choice;
pub mod estimate;
pub mod kinematics;
pub mod link;
pub mod link_can;
pub mod link_wire;
pub mod out;
pub mod plant;
pub mod profile;
pub mod profile_check;
pub mod profile_generate;
pub mod profile_show;
pub mod replay;
pub mod run;
pub mod surrogate;
pub mod tether;
pub mod tether_simulate;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit codes. They are part of the command line's contract (README, "Exit codes").
pub mod exit {
    /// Success: the command did what was asked, every check passed.
    pub const OK: u8 = 0;
    /// The command ran but its answer is "no": a profile is infeasible, a pose is unreachable.
    pub const CHECK_FAILED: u8 = 1;
    /// Bad input: command line, configuration, experiment or data file. Nothing moved.
    pub const BAD_INPUT: u8 = 2;
    /// A run stopped in a controlled way because of a fault (a limit tripped, a drive fault, a
    /// lost device, stale relative position, plant divergence). Samples and summary are written.
    pub const FAULT_STOP: u8 = 3;
    /// A run stopped in a controlled way on SIGINT, SIGTERM or SIGHUP. Samples and summary are written.
    pub const INTERRUPTED: u8 = 4;
    /// An I/O or internal error (results folder not writable, device could not be opened,
    /// standard output closed or full: see [`super::out`]).
    pub const IO_ERROR: u8 = 5;
}

/// An error that carries its exit code; any other error maps to [`exit::IO_ERROR`].
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct CodedError {
    /// The exit code.
    pub code: u8,
    /// What to print.
    pub message: String,
}

/// An error with the bad-input exit code.
pub fn bad_input(message: impl std::fmt::Display) -> anyhow::Error {
    CodedError {
        code: exit::BAD_INPUT,
        message: message.to_string(),
    }
    .into()
}

/// `rig --version`: the crate version and the commit the binary was built from (see `build.rs`),
/// e.g. `0.1.0 (commit 0123456789ab, dirty)`.
pub const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (",
    env!("RIG_BUILD_COMMIT"),
    ")"
);

/// The hanging-tether test-rig controller.
#[derive(Debug, Parser)]
#[command(name = "rig", version = VERSION, about, long_about = None)]
pub struct Cli {
    /// No progress bars and no informational output (logs still follow RUST_LOG).
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Wave profiles: generate, check against the rig, show.
    #[command(subcommand)]
    Profile(profile::ProfileCommand),
    /// Inverse kinematics of one pose: heave, pitch, roll → slider positions.
    Ik(kinematics::IkArgs),
    /// Forward kinematics: slider positions → pose.
    Fk(kinematics::FkArgs),
    /// Tether statics and dynamics.
    #[command(subcommand)]
    Tether(tether::TetherCommand),
    /// Run an experiment or a campaign.
    Run(run::RunArgs),
    /// Re-derive the summaries of result folders from their samples.
    Summarize(run::SummarizeArgs),
    /// Feed a run's recorded readings through the tick again, as it was or with overrides.
    Replay(replay::ReplayArgs),
    /// Tune the Kalman filter's standard deviations over a run with ground truth (Twiddle).
    Tune(estimate::TuneArgs),
    /// Run the relative-altitude Kalman filter offline over a trace.
    Estimate(estimate::EstimateArgs),
    /// Lab diagnostics for device links.
    #[command(subcommand)]
    Link(link::LinkCommand),
    /// The UAV-surrogate program: read the load cell and the angle, send datagrams.
    Surrogate(surrogate::SurrogateArgs),
    /// The simulated plant as its own real-time process, speaking the real wire protocols.
    Plant(plant::PlantArgs),
}

/// Runs the chosen subcommand.
pub fn dispatch(cli: Cli) -> anyhow::Result<ExitCode> {
    let quiet = cli.quiet;
    match cli.command {
        Command::Profile(cmd) => profile::run(cmd, quiet),
        Command::Ik(args) => kinematics::run_ik(args),
        Command::Fk(args) => kinematics::run_fk(args),
        Command::Tether(cmd) => tether::run(cmd),
        Command::Run(args) => run::run(args, quiet),
        Command::Summarize(args) => run::summarize(args, quiet),
        Command::Replay(args) => replay::run(args, quiet),
        Command::Tune(args) => estimate::run_tune(args, quiet),
        Command::Estimate(args) => estimate::run_estimate(args),
        Command::Link(cmd) => link::run(cmd),
        Command::Surrogate(args) => surrogate::run(args),
        Command::Plant(args) => plant::run(args, quiet),
    }
}

/// Logs go to standard error through tracing; `RUST_LOG` sets the filter (default `warn`, or
/// `info` when not quiet). Colour (ANSI escapes) only when standard error is a terminal and
/// `NO_COLOR` is unset or empty, so that logs captured to a file or a pipe stay plain text.
pub fn init_logging(quiet: bool) {
    use std::io::IsTerminal;
    use tracing_subscriber::EnvFilter;
    let default = if quiet { "warn" } else { "info" };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default));
    let colour = log_colour(
        std::io::stderr().is_terminal(),
        std::env::var_os("NO_COLOR").as_deref(),
    );
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(colour)
        .with_target(false)
        // Its report of a failed write is an `eprintln!`, which panics on a closed stderr.
        .log_internal_errors(false)
        .try_init();
}

/// Whether logs get ANSI colour: on a terminal, unless `NO_COLOR` is set to a non-empty value.
fn log_colour(stderr_is_terminal: bool, no_color: Option<&std::ffi::OsStr>) -> bool {
    stderr_is_terminal && no_color.is_none_or(|v| v.is_empty())
}

/// Prints an error chain (except for a closed standard output, which ends quietly) and returns
/// its exit code.
pub fn report_error(error: &anyhow::Error) -> ExitCode {
    let code = error
        .chain()
        .find_map(|e| e.downcast_ref::<CodedError>().map(|c| c.code))
        .unwrap_or(exit::IO_ERROR);
    if !out::is_closed_pipe(error) {
        out::note!("error: {}", error_chain(error));
    }
    ExitCode::from(code)
}

/// The error and its causes joined with `: `, each said once: a library error whose message
/// already ends with its cause's (`{path}: {source}`) does not repeat it
/// (`x.csv: No such file or directory (os error 2)`, not `…(os error 2): No such file …`).
pub fn error_chain(error: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in error.chain() {
        let message = cause.to_string();
        if !text.is_empty() && text.ends_with(&message) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&message);
    }
    text
}

/// The error of a subcommand that this build does not provide yet.
#[allow(dead_code)] // no subcommand needs it at the moment (`rig plant --config` was the last)
pub fn not_yet(what: &str) -> anyhow::Error {
    CodedError {
        code: exit::IO_ERROR,
        message: format!("`{what}` is not available in this build yet"),
    }
    .into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("{path}: {source}")]
    struct Wrapped {
        path: String,
        source: std::io::Error,
    }

    #[test]
    fn an_os_error_is_said_once() {
        let io = std::io::Error::from(std::io::ErrorKind::NotFound);
        let once = io.to_string();
        let error = anyhow::Error::new(Wrapped {
            path: "x.csv".into(),
            source: io,
        })
        .context("reading the trace");
        assert_eq!(
            error_chain(&error),
            format!("reading the trace: x.csv: {once}")
        );
        let plain = anyhow::anyhow!("a").context("b");
        assert_eq!(error_chain(&plain), "b: a");
    }

    #[test]
    fn logs_are_coloured_only_on_a_terminal_without_no_color() {
        use std::ffi::OsStr;
        assert!(log_colour(true, None));
        assert!(log_colour(true, Some(OsStr::new(""))));
        assert!(!log_colour(true, Some(OsStr::new("1"))));
        assert!(!log_colour(false, None));
    }
}

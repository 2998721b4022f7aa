//! `rig replay`: a run's recorded readings through the same tick again (docs/replay.md).

use std::path::PathBuf;
use std::process::ExitCode;

use rig::replay::overrides::Override;
use rig::replay::rerun::{ReplayError, ReplayOutcome, ReplayRequest, replay};

use super::out::{Out, StdoutError};
use super::{CodedError, exit};

/// Arguments of `rig replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// A run folder (it holds config.toml and the recording replay.mcap).
    pub run_dir: PathBuf,
    /// The folder the replay's run folder `<run>-replay-<UTC time>` goes into (default: the
    /// one RUN_DIR is in).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Overrides a key of the run's configuration, e.g. `catenary.gains[0].kp_v_per_m=300`,
    /// `controller=taut` (keys of catenary, taut, filter, gate, safety, `[i]` into arrays;
    /// controller, feedback); repeatable, applied
    /// after --experiment and --filter.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// A filter file (the `rig estimate --filter` format) whose keys replace the run's filter's.
    #[arg(long, value_name = "FILE.toml")]
    pub filter: Option<PathBuf>,
    /// An experiment file whose controller, feedback and [catenary], [taut], [filter], [gate]
    /// replace the run's (its profile, rates, plant and faults are not used).
    #[arg(long, value_name = "FILE.toml")]
    pub experiment: Option<PathBuf>,
}

/// Replays a run into a new run folder and compares the two; the exit code is the replayed
/// run's, as `rig run` gives it (0 completed, 3 fault stop, 4 stop on a recorded signal).
pub fn run(args: ReplayArgs, quiet: bool) -> anyhow::Result<ExitCode> {
    let mut overrides = Vec::new();
    overrides.extend(args.experiment.clone().map(Override::Experiment));
    overrides.extend(args.filter.clone().map(Override::Filter));
    overrides.extend(args.set.iter().cloned().map(Override::Set));
    let command_line: Vec<String> = std::env::args().collect();
    let stop_flag = std::sync::atomic::AtomicBool::new(false);
    let request = ReplayRequest {
        run_dir: &args.run_dir,
        out: args.out.as_deref(),
        overrides: &overrides,
        command_line: &command_line,
        stop_flag: &stop_flag,
    };
    let outcome = replay(&request, &mut |_| {}).map_err(coded)?;
    let mut out = Out::new();
    if !quiet {
        out.inform(|o| print_outcome(o, &args, &outcome));
    }
    if let Err(e) = &outcome.summary {
        return Err(anyhow::anyhow!(
            "the summary of {}: {e}",
            outcome.record.dir.display()
        ));
    }
    if let Err(e) = &outcome.comparison {
        return Err(anyhow::anyhow!("the comparison: {e}"));
    }
    out.finish()?;
    Ok(ExitCode::from(match outcome.record.result.stop.outcome() {
        "interrupted" => exit::INTERRUPTED,
        "fault" => exit::FAULT_STOP,
        _ => exit::OK,
    }))
}

fn coded(e: ReplayError) -> anyhow::Error {
    CodedError {
        code: if e.is_bad_input() {
            exit::BAD_INPUT
        } else {
            exit::IO_ERROR
        },
        message: e.to_string(),
    }
    .into()
}

fn print_outcome(out: &mut Out, args: &ReplayArgs, o: &ReplayOutcome) -> Result<(), StdoutError> {
    let p = &o.record.provenance;
    writeln!(out, "replay: {}", o.record.dir.display())?;
    writeln!(
        out,
        "  of: {} (open loop: recorded readings, new commands)",
        args.run_dir.display()
    )?;
    if let Some(r) = &p.replay_of {
        for line in &r.overrides {
            writeln!(out, "  override: {line}")?;
        }
    }
    super::run::print_end_and_timing(out, p, "replayed")?;
    if o.comparison.is_ok() {
        writeln!(
            out,
            "  comparison: {}",
            o.record.dir.join("comparison.md").display()
        )?;
    }
    Ok(())
}

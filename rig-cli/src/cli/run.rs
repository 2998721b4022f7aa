//! `rig run` and `rig summarize`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use rig::report as crate_report;
use rig::report::targets::Verdict;
use std::process::ExitCode;
use std::time::SystemTime;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rig::config::load_validated;
use rig::devices::DevicesFile;
use rig::experiment::ExperimentFile;
use rig::experiment::campaign::{PlannedRun, expand, is_campaign};
use rig::experiment::execute::{
    ExecOptions, ExperimentError, PreparedRun, ResolvedRun, RigBuilder, RunRecord,
    check_fault_times, execute, resolve,
};
use rig::experiment::hw::HwBuilder;
use rig::experiment::results::{create_run_folder, utc_stamp};
use rig::experiment::sim::SimBuilder;
use rig::experiment::spec::{BackendKind, MAX_SEED, repeat_seed};
use rig::rt::ShutdownFlag;

use super::out::{Out, StdoutError, note};
use super::{CodedError, exit};

/// Arguments of `rig run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// An experiment or campaign file (TOML; a campaign has a `[campaign]` table).
    pub file: PathBuf,
    /// The results root: each run writes `<out>/<UTC time>-<name>/`.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Overrides the seed, 0 to 9223372036854775807 (2^63 − 1, the largest TOML integer); a
    /// campaign's repeats use seed, seed+1, …, which must stay in that range.
    #[arg(long, value_parser = clap::value_parser!(u64).range(..=MAX_SEED))]
    pub seed: Option<u64>,
    /// Overrides the experiment's `backend`: `sim` (lock step) or `hw` (real devices in real
    /// time; needs --devices).
    #[arg(long, value_enum)]
    pub backend: Option<BackendArg>,
    /// The devices file of the `hw` backend (docs/realtime.md; `rig plant --devices-out` writes one).
    #[arg(long, value_name = "FILE.toml")]
    pub devices: Option<PathBuf>,
}

/// `rig run --backend`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendArg {
    /// The simulated plant in lock step.
    Sim,
    /// Real devices (a devices file) in real time.
    Hw,
}

/// Arguments of `rig summarize`.
#[derive(Debug, clap::Args)]
pub struct SummarizeArgs {
    /// Result folders: a run folder (holds samples.csv), or a campaign folder whose sub-folders
    /// are runs (each is summarized, then the campaign's comparison is written).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Seconds left out of the metrics at the start of each run.
    #[arg(long, default_value_t = crate_report::DEFAULT_SETTLING_S)]
    pub settling_s: f64,
    /// Do not write plots/*.svg.
    #[arg(long)]
    pub no_plots: bool,
    /// Also write the campaign beside the paper's numbers (markdown) to this file; needs exactly
    /// one DIR, a campaign folder.
    #[arg(long, value_name = "FILE")]
    pub paper: Option<PathBuf>,
}

/// Runs an experiment or campaign.
///
/// SIGINT, SIGTERM and SIGHUP (an ssh disconnect) are caught from the start, before any file is
/// read: during a run they end it through the controlled stop (exit 4, samples, stop event and
/// summary written); during preparation, before anything moved, they end the command with exit 4
/// and no run (nothing moved, no results folder); between the runs of a campaign they skip the
/// rest (exit 4).
pub fn run(args: RunArgs, quiet: bool) -> anyhow::Result<ExitCode> {
    let shutdown =
        ShutdownFlag::on_signals().context("installing the SIGINT/SIGTERM/SIGHUP handlers")?;
    let stop_flag = shutdown.flag();
    let campaign = is_campaign(&args.file).map_err(super::bad_input)?;
    let (campaign_name, mut planned) = if campaign {
        let (file, runs) = expand(&args.file).map_err(super::bad_input)?;
        (Some(file.campaign.name), runs)
    } else {
        let experiment: ExperimentFile = load_validated(&args.file).map_err(super::bad_input)?;
        let run = PlannedRun {
            run_name: experiment.name.clone(),
            source: args.file.clone(),
            experiment,
            repeat: 0,
        };
        (None, vec![run])
    };
    if let Some(seed) = args.seed {
        override_seed(&mut planned, seed)?;
    }
    if let Some(b) = args.backend {
        let kind = match b {
            BackendArg::Sim => BackendKind::Sim,
            BackendArg::Hw => BackendKind::Hw,
        };
        for p in &mut planned {
            p.experiment.backend = kind;
        }
    }
    // Everything is read, resolved and checked before anything moves.
    let builder = builder(&planned, args.devices.as_deref())?;
    let builder = builder.as_ref();
    let mut prepared: Vec<(ResolvedRun, PreparedRun)> = Vec::with_capacity(planned.len());
    for p in &planned {
        let run = resolve(p, campaign_name.as_deref()).map_err(map_error)?;
        let parts = builder.prepare(&run).map_err(map_error)?;
        check_fault_times(&run, parts.models.ramp_in_s).map_err(map_error)?;
        prepared.push((run, parts));
    }
    if shutdown.is_requested() {
        note!("interrupted (SIGINT, SIGTERM or SIGHUP) during preparation: nothing moved");
        return Ok(ExitCode::from(exit::INTERRUPTED));
    }

    let command_line: Vec<String> = std::env::args().collect();
    let stamp = utc_stamp(SystemTime::now());
    let show_progress = !quiet && std::io::stderr().is_terminal();
    let (run_root, campaign_dir) = match &campaign_name {
        Some(name) => {
            let dir = create_run_folder(&args.out, &stamp, name).with_context(|| {
                format!("creating the campaign folder in {}", args.out.display())
            })?;
            (dir.clone(), Some(dir))
        }
        None => (args.out.clone(), None),
    };
    if let (Some(dir), Some(name)) = (&campaign_dir, &campaign_name) {
        write_manifest(dir, name, &args.file, &planned)?;
    }

    // Standard output is informational here: once it fails (closed, full) printing stops, every
    // run and the comparison are still written, and the command then exits 5 (cli::out).
    let mut out = Out::new();
    let mut records: Vec<RunRecord> = Vec::new();
    let mut unwritten: Vec<String> = Vec::new();
    let total = prepared.len();
    for (index, (run, parts)) in prepared.into_iter().enumerate() {
        if shutdown.is_requested() {
            break;
        }
        let options = ExecOptions {
            out_dir: &run_root,
            stamp: campaign_dir.is_none().then_some(stamp.as_str()),
            command_line: &command_line,
            stop_flag,
        };
        let bar = progress_bar(show_progress, &run.run_name, index, total);
        let mut on_progress = |fraction: f64| bar.set_position((fraction * 1000.0) as u64);
        let record = execute(&run, parts, &options, &mut on_progress).map_err(map_error)?;
        bar.finish_and_clear();
        let summary = crate_report::summarize_dir(&record.dir);
        if !quiet {
            out.inform(|o| print_record(o, &record, summary.as_ref().ok()));
        }
        if let Err(e) = summary {
            unwritten.push(format!("the summary of {}: {e}", record.dir.display()));
        }
        records.push(record);
    }
    if let Some(dir) = &campaign_dir {
        let runs: Vec<PathBuf> = records.iter().map(|r| r.dir.clone()).collect();
        let compared = if runs.is_empty() {
            Ok(()) // interrupted before the first run: nothing to compare
        } else {
            crate_report::compare_campaign(dir, &runs).map(|_| ())
        };
        if let Err(e) = compared {
            unwritten.push(format!("the comparison of {}: {e}", dir.display()));
        }
        if !quiet {
            out.inform(|o| writeln!(o, "campaign: {}", dir.display()));
        }
    }
    if !unwritten.is_empty() {
        return Err(unwritten_error(&unwritten));
    }
    out.finish()?;
    if records.len() < total {
        note!("interrupted (SIGINT, SIGTERM or SIGHUP): the remaining runs were not run");
        return Ok(ExitCode::from(exit::INTERRUPTED));
    }
    Ok(ExitCode::from(exit_code(&records)))
}

/// Writes the campaign folder's `campaign.json` (every planned run), so that a summary of the
/// folder can tell a missing run from one that was never planned.
fn write_manifest(
    dir: &Path,
    name: &str,
    file: &Path,
    planned: &[PlannedRun],
) -> anyhow::Result<()> {
    crate_report::campaign::CampaignManifest {
        campaign: name.to_owned(),
        file: file.display().to_string(),
        runs: planned.iter().map(|p| p.run_name.clone()).collect(),
    }
    .write(dir)
    .context("writing the campaign manifest")
}

/// Exit 5 when a summary or comparison could not be written after the runs stopped (in a
/// controlled way): the samples and events are complete, `rig summarize` redoes the rest.
fn unwritten_error(unwritten: &[String]) -> anyhow::Error {
    CodedError {
        code: exit::IO_ERROR,
        message: format!(
            "I/O error: could not write {}; samples.csv and events.csv are complete, \
             `rig summarize DIR` writes the summary again",
            unwritten.join("; and ")
        ),
    }
    .into()
}

/// `--seed S`: repeat `k` gets `S + k`; refused (before anything is written) when that passes
/// [`MAX_SEED`].
fn override_seed(planned: &mut [PlannedRun], seed: u64) -> anyhow::Result<()> {
    let last = planned.iter().map(|p| p.repeat).max().unwrap_or(0);
    if repeat_seed(seed, last).is_none() {
        return Err(super::bad_input(format!(
            "--seed {seed}: the campaign's {} repeats use the seeds {seed} to {seed} + {last}, \
             above the largest seed {MAX_SEED}",
            u64::from(last) + 1
        )));
    }
    for p in planned {
        p.experiment.seed = seed + u64::from(p.repeat);
    }
    Ok(())
}

/// The builder of the runs' backend: the simulation, or the hardware over `--devices`.
fn builder(planned: &[PlannedRun], devices: Option<&Path>) -> anyhow::Result<Box<dyn RigBuilder>> {
    let hw = planned
        .iter()
        .find(|p| p.experiment.backend == BackendKind::Hw);
    match (hw, devices) {
        (None, _) => Ok(Box::new(SimBuilder)),
        (Some(p), None) => Err(super::bad_input(format!(
            "{}: `backend` = \"hw\" needs --devices FILE (a devices file, docs/realtime.md)",
            p.source.display()
        ))),
        (Some(_), Some(path)) => {
            if planned
                .iter()
                .any(|p| p.experiment.backend != BackendKind::Hw)
            {
                return Err(super::bad_input(
                    "a campaign cannot mix `backend` = \"sim\" and \"hw\" runs",
                ));
            }
            let devices = DevicesFile::load(path).map_err(super::bad_input)?;
            Ok(Box::new(HwBuilder {
                devices,
                devices_path: path.to_owned(),
            }))
        }
    }
}

/// The exit code of a set of runs: interrupted (4) over fault (3) over success (0).
fn exit_code(records: &[RunRecord]) -> u8 {
    let outcomes: Vec<&str> = records.iter().map(|r| r.result.stop.outcome()).collect();
    if outcomes.contains(&"interrupted") {
        exit::INTERRUPTED
    } else if outcomes.contains(&"fault") {
        exit::FAULT_STOP
    } else {
        exit::OK
    }
}

fn map_error(e: ExperimentError) -> anyhow::Error {
    let code = match &e {
        ExperimentError::Infeasible { .. } => exit::CHECK_FAILED,
        e if e.is_bad_input() => exit::BAD_INPUT,
        _ => exit::IO_ERROR,
    };
    CodedError {
        code,
        message: e.to_string(),
    }
    .into()
}

fn progress_bar(show: bool, name: &str, index: usize, total: usize) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template("{prefix} [{bar:40}] {percent:>3}% {elapsed}")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
    bar.set_style(style);
    bar.set_prefix(if total > 1 {
        format!("{name} ({}/{total})", index + 1)
    } else {
        name.to_owned()
    });
    bar
}

/// The `  end:` line and the `  N ticks, T s <verb> in W s wall (F× real time)` line of a run
/// (`rig run`, `rig replay`).
pub fn print_end_and_timing(
    out: &mut Out,
    p: &rig::experiment::results::Provenance,
    verb: &str,
) -> Result<(), StdoutError> {
    writeln!(
        out,
        "  end: {}",
        p.stop_reason.as_deref().unwrap_or("unknown")
    )?;
    if let Some(t) = &p.timing {
        writeln!(
            out,
            "  {} ticks, {:.1} s {verb} in {:.3} s wall ({:.0}× real time)",
            t.ticks, t.run_time_s, t.wall_time_s, t.real_time_factor
        )?;
    }
    Ok(())
}

fn print_record(
    out: &mut Out,
    record: &RunRecord,
    summary: Option<&crate_report::Summary>,
) -> Result<(), StdoutError> {
    let p = &record.provenance;
    writeln!(out, "results: {}", record.dir.display())?;
    print_end_and_timing(out, p, "simulated")?;
    let Some(s) = summary else { return Ok(()) };
    if let Some(e) = s.length.vs_model_m {
        writeln!(
            out,
            "  length vs model: mean |e| {:.4} m, RMSE {:.4} m",
            e.mean_abs, e.rmse
        )?;
    }
    if let Some(t) = s.tension.measured_n {
        writeln!(
            out,
            "  tension: mean {:.2} N, sd {:.2} N, peak-to-peak {:.2} N",
            t.mean,
            t.sd,
            t.max - t.min
        )?;
    }
    if let Some(e) = s.tension.error_vs_theory_n {
        writeln!(
            out,
            "  tension − theory: mean {:.3} N, sd {:.3} N",
            e.mean, e.sd
        )?;
    }
    if let (Some(k), Some(f)) = (s.estimator.kalman_m, s.estimator.foh_m) {
        writeln!(
            out,
            "  estimator RMSE: Kalman {:.4} m, first-order hold {:.4} m",
            k.rmse, f.rmse
        )?;
    }
    for t in &s.targets {
        writeln!(out, "  [{}] {}: {}", t.verdict.label(), t.name, t.detail)?;
    }
    Ok(())
}

/// Re-derives every summary (and a campaign's comparison) from the folders' samples.csv.
pub fn summarize(args: SummarizeArgs, quiet: bool) -> anyhow::Result<ExitCode> {
    if !args.settling_s.is_finite() || args.settling_s < 0.0 {
        return Err(super::bad_input(format!(
            "--settling-s {}: must be finite and ≥ 0",
            args.settling_s
        )));
    }
    if args.paper.is_some() && args.dirs.len() != 1 {
        return Err(super::bad_input(
            "--paper needs exactly one DIR, a campaign folder",
        ));
    }
    let options = crate_report::SummaryOptions {
        settling_s: args.settling_s,
        plots: !args.no_plots,
    };
    // Informational, as in `rig run`: a failed standard output stops the printing, not the work.
    let mut out = Out::new();
    for dir in &args.dirs {
        let comparison = summarize_one(&mut out, dir, &options, quiet)?;
        if let Some(path) = &args.paper {
            let Some(comparison) = comparison else {
                return Err(super::bad_input(format!(
                    "--paper: {} is a run folder, not a campaign",
                    dir.display()
                )));
            };
            std::fs::write(path, crate_report::paper_comparison(&comparison))
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        }
    }
    out.finish()?;
    Ok(ExitCode::from(super::exit::OK))
}

/// Summarizes a run folder (→ `None`) or a campaign folder (→ its comparison).
fn summarize_one(
    out: &mut Out,
    dir: &Path,
    options: &crate_report::SummaryOptions,
    quiet: bool,
) -> anyhow::Result<Option<crate_report::Comparison>> {
    let samples = dir.join("samples.csv");
    if samples.is_file() || !dir.is_dir() {
        let summary = crate_report::summarize_dir_with(dir, options).map_err(report_error)?;
        if !quiet {
            out.inform(|o| writeln!(o, "{}", one_line(dir, &summary)));
        }
        return Ok(None);
    }
    let runs = crate_report::campaign::run_dirs(dir).map_err(report_error)?;
    if runs.is_empty() {
        return Err(super::bad_input(format!(
            "{}: missing (not a run folder, and no sub-folder holds a samples.csv)",
            samples.display()
        )));
    }
    let bar = progress(runs.len() as u64, quiet);
    for run in &runs {
        bar.set_message(
            run.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
        );
        let summary = crate_report::summarize_dir_with(run, options).map_err(report_error)?;
        bar.suspend(|| {
            if !quiet {
                out.inform(|o| writeln!(o, "{}", one_line(run, &summary)));
            }
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    let comparison = crate_report::compare_campaign(dir, &runs).map_err(report_error)?;
    if !quiet {
        let failed = comparison
            .targets
            .iter()
            .filter(|t| t.verdict == Verdict::Fail)
            .count();
        out.inform(|o| {
            writeln!(
                o,
                "{}: {} runs compared, {} campaign targets failed → comparison.md",
                dir.display(),
                comparison.runs.len(),
                failed
            )
        });
    }
    Ok(Some(comparison))
}

/// `DIR: completed, length RMSE 0.0123 m, tension 2.41 N, targets 3 pass / 0 fail`.
fn one_line(dir: &Path, s: &crate_report::Summary) -> String {
    let count = |v: Verdict| s.targets.iter().filter(|t| t.verdict == v).count();
    let rmse = s
        .length
        .vs_model_m
        .map_or("—".into(), |e| format!("{:.4} m", e.rmse));
    let tension = s
        .tension
        .measured_n
        .map_or("—".into(), |t| format!("{:.2} N", t.mean));
    format!(
        "{}: {}, length RMSE {rmse}, tension mean {tension}, targets {} pass / {} fail",
        dir.display(),
        s.end.describe(),
        count(Verdict::Pass),
        count(Verdict::Fail)
    )
}

/// A report error with its exit code: bad input → 2, anything else → 5.
fn report_error(error: crate_report::ReportError) -> anyhow::Error {
    if error.is_bad_input() {
        super::bad_input(error)
    } else {
        anyhow::Error::new(error)
    }
}

/// A progress bar on a terminal, hidden when quiet or not a TTY.
fn progress(len: u64, quiet: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal as _;
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("summarizing {bar:30} {pos}/{len} {msg}")
    {
        bar.set_style(style);
    }
    bar
}

//! `rig run` and `rig summarize`.

use std::path::{Path, PathBuf};

use rig::report as crate_report;
use rig::report::targets::Verdict;
use std::process::ExitCode;

/// Arguments of `rig run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// An experiment or campaign file.
    pub file: PathBuf,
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
pub fn run(_args: RunArgs, _quiet: bool) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig run"))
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
    for dir in &args.dirs {
        let comparison = summarize_one(dir, &options, quiet)?;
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
    Ok(ExitCode::from(super::exit::OK))
}

/// Summarizes a run folder (→ `None`) or a campaign folder (→ its comparison).
fn summarize_one(
    dir: &Path,
    options: &crate_report::SummaryOptions,
    quiet: bool,
) -> anyhow::Result<Option<crate_report::Comparison>> {
    let samples = dir.join("samples.csv");
    if samples.is_file() || !dir.is_dir() {
        let summary = crate_report::summarize_dir_with(dir, options).map_err(report_error)?;
        if !quiet {
            println!("{}", one_line(dir, &summary));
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
                println!("{}", one_line(run, &summary));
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
        println!(
            "{}: {} runs compared, {} campaign targets failed → comparison.md",
            dir.display(),
            comparison.runs.len(),
            failed
        );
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

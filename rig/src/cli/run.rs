//! `rig run` and `rig summarize`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::SystemTime;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rig::config::load_validated;
use rig::experiment::ExperimentFile;
use rig::experiment::campaign::{PlannedRun, expand, is_campaign};
use rig::experiment::execute::{
    ExecOptions, ExperimentError, PreparedRun, ResolvedRun, RigBuilder, RunRecord, execute, resolve,
};
use rig::experiment::results::{create_run_folder, utc_stamp};
use rig::experiment::sim::SimBuilder;

use super::{CodedError, exit};

/// Arguments of `rig run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// An experiment or campaign file (TOML; a campaign has a `[campaign]` table).
    pub file: PathBuf,
    /// The results root: each run writes `<out>/<UTC time>-<name>/`.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Overrides the seed (a campaign's repeats use seed, seed+1, …).
    #[arg(long)]
    pub seed: Option<u64>,
}

/// Arguments of `rig summarize`.
#[derive(Debug, clap::Args)]
pub struct SummarizeArgs {
    /// Result folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
}

/// Runs an experiment or campaign.
pub fn run(args: RunArgs, quiet: bool) -> anyhow::Result<ExitCode> {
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
        for p in &mut planned {
            p.experiment.seed = seed.wrapping_add(u64::from(p.repeat));
        }
    }
    // Everything is read, resolved and checked before anything moves.
    let builder = SimBuilder;
    let mut prepared: Vec<(ResolvedRun, PreparedRun)> = Vec::with_capacity(planned.len());
    for p in &planned {
        let run = resolve(p, campaign_name.as_deref()).map_err(map_error)?;
        let parts = builder.prepare(&run).map_err(map_error)?;
        prepared.push((run, parts));
    }

    let stop_flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop_flag))
            .context("installing the SIGINT/SIGTERM handler")?;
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

    let mut records: Vec<RunRecord> = Vec::new();
    let total = prepared.len();
    for (index, (run, parts)) in prepared.into_iter().enumerate() {
        if stop_flag.load(Ordering::Relaxed) {
            break;
        }
        let options = ExecOptions {
            out_dir: &run_root,
            stamp: campaign_dir.is_none().then_some(stamp.as_str()),
            command_line: &command_line,
            stop_flag: &stop_flag,
        };
        let bar = progress_bar(show_progress, &run.run_name, index, total);
        let mut on_progress = |fraction: f64| bar.set_position((fraction * 1000.0) as u64);
        let record = execute(&run, parts, &options, &mut on_progress).map_err(map_error)?;
        bar.finish_and_clear();
        summarize_run(&record.dir, quiet);
        if !quiet {
            print_record(&record);
        }
        records.push(record);
    }
    if let Some(dir) = &campaign_dir {
        compare(dir, &records, quiet);
        if !quiet {
            println!("campaign: {}", dir.display());
        }
    }
    Ok(ExitCode::from(exit_code(&records)))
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

fn print_record(record: &RunRecord) {
    let p = &record.provenance;
    println!("results: {}", record.dir.display());
    println!(
        "  outcome: {}",
        p.stop_reason.as_deref().unwrap_or("unknown")
    );
    if let Some(t) = &p.timing {
        println!(
            "  {} ticks, {:.1} s simulated in {:.3} s wall ({:.0}× real time)",
            t.ticks, t.run_time_s, t.wall_time_s, t.real_time_factor
        );
    }
    for line in key_figures(&record.dir) {
        println!("  {line}");
    }
}

/// The summary's key figures, when the report has written one.
fn key_figures(dir: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) else {
        return Vec::new();
    };
    let Ok(json) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut find = |label: &str, keys: &[&str]| {
        for key in keys {
            if let Some(v) = lookup(&json, key).and_then(serde_json::Value::as_f64) {
                out.push(format!("{label}: {v:.4}"));
                return;
            }
        }
    };
    find(
        "length RMSE vs model (m)",
        &["length.rmse_m", "length_error.rmse_m"],
    );
    find(
        "tension mean (N)",
        &["tension.mean_n", "tension.measured.mean_n"],
    );
    find(
        "tension peak-to-peak (N)",
        &["tension.peak_to_peak_n", "tension.measured.peak_to_peak_n"],
    );
    find(
        "estimator RMSE (m)",
        &["estimator.rmse_m", "estimator.kalman_rmse_m"],
    );
    out
}

fn lookup<'a>(json: &'a serde_json::Value, dotted: &str) -> Option<&'a serde_json::Value> {
    dotted.split('.').try_fold(json, |v, k| v.get(k))
}

/// Writes the run's summary (the report module) — a failure there is reported, not fatal: the
/// samples are on disk and `rig summarize` can redo it.
fn summarize_run(dir: &Path, quiet: bool) {
    if let Err(e) = report_summary(dir) {
        if !quiet {
            eprintln!("warning: {}: no summary: {e}", dir.display());
        }
    }
}

fn compare(dir: &Path, records: &[RunRecord], quiet: bool) {
    let runs: Vec<PathBuf> = records.iter().map(|r| r.dir.clone()).collect();
    if let Err(e) = report_comparison(dir, &runs) {
        if !quiet {
            eprintln!("warning: {}: no comparison: {e}", dir.display());
        }
    }
}

fn report_summary(_dir: &Path) -> Result<(), String> {
    Err("the report module is not in this build yet (rig summarize will do it)".into())
}

fn report_comparison(_dir: &Path, _runs: &[PathBuf]) -> Result<(), String> {
    Err("the report module is not in this build yet".into())
}

/// Re-derives summaries.
pub fn summarize(_args: SummarizeArgs, _quiet: bool) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig summarize"))
}

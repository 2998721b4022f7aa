//! `rig estimate` and `rig tune`: the relative-altitude Kalman filter offline, and Twiddle tuning of
//! its standard deviations over a run with ground truth. See `docs/estimator.md`.
//!
//! Trace files are CSV with `#` comment lines allowed; columns are found by name (others are
//! ignored): `t_s`, `dgps_dz_m` (empty where there is no sample), `acc1_mps2`, `acc2_mps2`, and for
//! `rig tune` also `true_dz_m`. The filter period is inferred from `t_s` (uniform sampling is
//! required, each interval within 1 % of the mean) unless `--rate-hz` is given.

use std::fmt::Write as _;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use reel::estimate::{
    KalmanSigmas, RelativeAltitudeFilter, TwiddleParams, TwiddleResult, TwiddleTrace,
    rmse_against_truth, run_first_order_hold, run_rmse, twiddle,
};
use serde::{Deserialize, Serialize};

mod plain;

use super::out::Out;
use super::{bad_input, exit};
use rig::config::{InvalidValue, Validate, load_validated, positive};

/// Arguments of `rig estimate`.
#[derive(Debug, clap::Args)]
pub struct EstimateArgs {
    /// Input trace CSV: `t_s`, `dgps_dz_m` (empty where none), `acc1_mps2`, `acc2_mps2`.
    #[arg(long)]
    pub input: PathBuf,
    /// Output CSV: `t_s` and the `est_*` columns.
    #[arg(long)]
    pub output: PathBuf,
    /// TOML with `sigma_z, sigma_zdot, sigma_zddot, sigma_mu1, sigma_mu2, sigma_acc1,
    /// sigma_acc2, sigma_dgps` (missing keys take the paper's values). Default: the paper's.
    #[arg(long)]
    pub filter: Option<PathBuf>,
    /// Filter rate (Hz). Default: inferred from `t_s`.
    #[arg(long)]
    pub rate_hz: Option<f64>,
}

/// Arguments of `rig tune`.
#[derive(Debug, clap::Args)]
pub struct TuneArgs {
    /// A result folder with `samples.csv` (`t_s`, `dgps_dz_m`, `acc1_mps2`, `acc2_mps2`,
    /// `true_dz_m`).
    pub dir: PathBuf,
    /// Where to write the tuned standard deviations (default `DIR/kalman_tuned.toml`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Starting standard deviations (same keys as `rig estimate --filter`). Default: the paper's.
    #[arg(long)]
    pub start: Option<PathBuf>,
    /// Stop after this many Twiddle passes even if not converged.
    #[arg(long, default_value_t = 1000)]
    pub max_passes: usize,
    /// Filter rate (Hz). Default: inferred from `t_s`.
    #[arg(long)]
    pub rate_hz: Option<f64>,
}

/// The `--filter` / `rig tune` TOML file: the eight standard deviations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterFile {
    /// σz (m).
    pub sigma_z: f64,
    /// σż (m/s).
    pub sigma_zdot: f64,
    /// σz̈ (m/s²).
    pub sigma_zddot: f64,
    /// σμ1 (m/s²).
    pub sigma_mu1: f64,
    /// σμ2 (m/s²).
    pub sigma_mu2: f64,
    /// σAcc1 (m/s²).
    pub sigma_acc1: f64,
    /// σAcc2 (m/s²).
    pub sigma_acc2: f64,
    /// σdGPS (m).
    pub sigma_dgps: f64,
}

impl From<KalmanSigmas> for FilterFile {
    fn from(s: KalmanSigmas) -> Self {
        FilterFile {
            sigma_z: s.z,
            sigma_zdot: s.zdot,
            sigma_zddot: s.zddot,
            sigma_mu1: s.mu1,
            sigma_mu2: s.mu2,
            sigma_acc1: s.acc1,
            sigma_acc2: s.acc2,
            sigma_dgps: s.dgps,
        }
    }
}

impl From<FilterFile> for KalmanSigmas {
    fn from(f: FilterFile) -> Self {
        KalmanSigmas {
            z: f.sigma_z,
            zdot: f.sigma_zdot,
            zddot: f.sigma_zddot,
            mu1: f.sigma_mu1,
            mu2: f.sigma_mu2,
            acc1: f.sigma_acc1,
            acc2: f.sigma_acc2,
            dgps: f.sigma_dgps,
        }
    }
}

impl Default for FilterFile {
    fn default() -> Self {
        KalmanSigmas::default().into()
    }
}

impl Validate for FilterFile {
    fn validate(&self) -> Result<(), InvalidValue> {
        let values = KalmanSigmas::from(*self).to_array();
        for (key, value) in KalmanSigmas::NAMES.iter().zip(values) {
            positive(key, value)?;
        }
        Ok(())
    }
}

impl FilterFile {
    /// The file's TOML text (the eight keys, one a line).
    pub fn to_toml(self) -> String {
        let values = KalmanSigmas::from(self).to_array();
        let mut text = String::new();
        for (key, value) in KalmanSigmas::NAMES.iter().zip(values) {
            let _ = writeln!(text, "{key} = {value:e}");
        }
        text
    }
}

fn load_sigmas(path: Option<&Path>) -> anyhow::Result<KalmanSigmas> {
    match path {
        None => Ok(KalmanSigmas::default()),
        Some(p) => Ok(load_validated::<FilterFile>(p).map_err(bad_input)?.into()),
    }
}

/// A trace read from CSV: the times and the filter inputs (and truth when asked for).
struct LoadedTrace {
    t_s: Vec<f64>,
    trace: TwiddleTrace,
}

/// Column positions in the header.
struct Columns {
    t: usize,
    dgps: usize,
    acc1: usize,
    acc2: usize,
    truth: Option<usize>,
}

fn find_columns(path: &Path, headers: &csv::ByteRecord, truth: bool) -> anyhow::Result<Columns> {
    let at = |e: rig::csv_columns::ColumnError| {
        let line = headers.position().map_or(1, |p| p.line());
        bad_input(format!("{}:{line}: {e}", path.display()))
    };
    let columns = rig::csv_columns::Columns::new(headers.iter()).map_err(at)?;
    let find = |name: &str| columns.require(name).map_err(at);
    Ok(Columns {
        t: find("t_s")?,
        dgps: find("dgps_dz_m")?,
        acc1: find("acc1_mps2")?,
        acc2: find("acc2_mps2")?,
        truth: if truth {
            Some(find("true_dz_m")?)
        } else {
            None
        },
    })
}

/// Reads a trace; every malformed cell is an exit-2 error naming `file:line` and the column, and
/// so is a trace without a single dGPS sample (the filter would integrate the accelerometers
/// from its initial state alone and drift without bound).
///
/// The file is read whole; a plain file (no quotes, no carriage returns, no blank lines, every
/// row as wide as the header, every cell a finite number) is read in one pass
/// ([`plain::plain_trace`]),
/// anything else goes through the csv crate ([`csv_trace`]), which also words every error.
fn read_trace(path: &Path, truth: bool, rate_hz: Option<f64>) -> anyhow::Result<LoadedTrace> {
    // An input that cannot be read is bad input (exit 2), like every input file.
    let bytes = std::fs::read(path)
        .map_err(|e| bad_input(format!("cannot read {}: {e}", path.display())))?;
    let text = rig::csv_columns::strip_bom_bytes(&bytes);
    let mut out = match plain::plain_trace(text, truth) {
        Some(out) => out,
        None => csv_trace(path, text, truth)?,
    };
    if !out.trace.dgps_dz_m.iter().any(Option::is_some) {
        return Err(bad_input(format!(
            "{}: column `dgps_dz_m` has no sample: the filter needs at least one dGPS fix",
            path.display()
        )));
    }
    out.trace.dt_s = filter_period(path, &out.t_s, rate_hz)?;
    if !truth {
        // The library's trace wants a truth channel; `rig estimate` never reads it.
        out.trace.true_dz_m = vec![0.0; out.t_s.len()];
    }
    Ok(out)
}

/// A finite number in `cell` (ASCII blanks around it allowed).
fn finite(cell: &[u8]) -> Option<f64> {
    let v: f64 = std::str::from_utf8(cell).ok()?.trim_ascii().parse().ok()?;
    v.is_finite().then_some(v)
}

/// Reads a trace through the csv crate (comments, quoting, ragged rows), naming `file:line` and
/// the column of every malformed cell.
fn csv_trace(path: &Path, text: &[u8], truth: bool) -> anyhow::Result<LoadedTrace> {
    let mut reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::Headers)
        .from_reader(text);
    let headers = reader
        .byte_headers()
        .map_err(|e| bad_input(format!("{}: {e}", path.display())))?
        .clone();
    let cols = find_columns(path, &headers, truth)?;
    let mut out = LoadedTrace {
        t_s: Vec::new(),
        trace: TwiddleTrace::default(),
    };
    let mut record = csv::ByteRecord::new();
    loop {
        let more = reader
            .read_byte_record(&mut record)
            .map_err(|e| bad_input(format!("{}: {e}", path.display())))?;
        if !more {
            break;
        }
        let line = record.position().map_or(0, |p| p.line());
        let cell = |i: usize, name: &str| -> anyhow::Result<f64> {
            let bytes = record.get(i).unwrap_or(b"").trim_ascii();
            finite(bytes).ok_or_else(|| {
                bad_input(format!(
                    "{}:{line}: column `{name}`: `{}` is not a finite number",
                    path.display(),
                    String::from_utf8_lossy(bytes)
                ))
            })
        };
        out.t_s.push(cell(cols.t, "t_s")?);
        let dgps = record.get(cols.dgps).unwrap_or(b"").trim_ascii();
        let dgps = if dgps.is_empty() {
            None
        } else {
            Some(cell(cols.dgps, "dgps_dz_m")?)
        };
        out.trace.dgps_dz_m.push(dgps);
        out.trace.acc1_mps2.push(cell(cols.acc1, "acc1_mps2")?);
        out.trace.acc2_mps2.push(cell(cols.acc2, "acc2_mps2")?);
        if let Some(i) = cols.truth {
            out.trace.true_dz_m.push(cell(i, "true_dz_m")?);
        }
    }
    Ok(out)
}

/// The filter period: 1/`rate_hz` if given, else the mean interval of `t_s`; every interval must
/// be within 1 % of it.
fn filter_period(path: &Path, t_s: &[f64], rate_hz: Option<f64>) -> anyhow::Result<f64> {
    let shown = path.display();
    if t_s.len() < 2 {
        return Err(bad_input(format!("{shown}: needs at least two rows")));
    }
    let dt = match rate_hz {
        Some(r) if r.is_finite() && r > 0.0 => 1.0 / r,
        Some(r) => return Err(bad_input(format!("--rate-hz {r}: must be finite and > 0"))),
        None => (t_s[t_s.len() - 1] - t_s[0]) / (t_s.len() - 1) as f64,
    };
    if dt.is_nan() || dt <= 0.0 {
        return Err(bad_input(format!("{shown}: t_s does not increase")));
    }
    if let Some(k) = t_s
        .windows(2)
        .position(|w| ((w[1] - w[0]) - dt).abs() > 0.01 * dt)
    {
        return Err(bad_input(format!(
            "{shown}: row {} (t_s = {}): interval {} s differs from the filter period {dt} s by \
             more than 1 %; resample the trace or pass --rate-hz",
            k + 2,
            t_s[k + 1],
            t_s[k + 1] - t_s[k]
        )));
    }
    Ok(dt)
}

/// The output's header line.
const ESTIMATE_HEADER: &[u8] =
    b"t_s,est_dz_m,est_dzdot_mps,est_dzddot_mps2,est_mu1_mps2,est_mu2_mps2\n";

/// Output is formatted into a buffer of about this size and written to the file in such chunks.
const OUTPUT_CHUNK: usize = 1 << 16;

/// Runs the filter offline: each step's estimate is formatted as soon as it is computed and the
/// text goes to the file in [`OUTPUT_CHUNK`] pieces (no estimate vector, no second buffer).
pub fn run_estimate(args: EstimateArgs) -> anyhow::Result<ExitCode> {
    let sigmas = load_sigmas(args.filter.as_deref())?;
    let loaded = read_trace(&args.input, false, args.rate_hz)?;
    let trace = &loaded.trace;
    // What `run_filter` checks and builds, without collecting its estimates.
    trace.validate().map_err(bad_input)?;
    let mut filter = RelativeAltitudeFilter::new(&sigmas, trace.dt_s, trace.initial_dz_m())
        .map_err(bad_input)?;
    let shown = args.output.display();
    let mut file = std::fs::File::create(&args.output).with_context(|| format!("{shown}"))?;
    let mut text = Vec::with_capacity(OUTPUT_CHUNK + 256);
    text.extend_from_slice(ESTIMATE_HEADER);
    let mut decimal = rig::decimal::Decimal::default();
    let steps = trace
        .dgps_dz_m
        .iter()
        .zip(&trace.acc1_mps2)
        .zip(&trace.acc2_mps2);
    for (t, ((dgps, acc1), acc2)) in loaded.t_s.iter().zip(steps) {
        let e = filter.step(*dgps, *acc1, *acc2);
        for v in [*t, e.dz_m, e.dz_dot_mps, e.dz_ddot_mps2, e.mu1_mps2] {
            push_number(&mut text, &mut decimal, v);
            text.push(b',');
        }
        push_number(&mut text, &mut decimal, e.mu2_mps2);
        text.push(b'\n');
        if text.len() > OUTPUT_CHUNK {
            file.write_all(&text).with_context(|| format!("{shown}"))?;
            text.clear();
        }
    }
    file.write_all(&text).with_context(|| format!("{shown}"))?;
    Ok(ExitCode::from(exit::OK))
}

/// Appends `v` in its shortest round-trip form, as ryu writes it (exponent notation when very
/// small or large; `NaN`, `inf` and `-inf` for non-finite values).
fn push_number(out: &mut Vec<u8>, decimal: &mut rig::decimal::Decimal, v: f64) {
    if v.is_finite() {
        decimal.push_shortest(out, v);
    } else if v.is_nan() {
        out.extend_from_slice(b"NaN");
    } else if v > 0.0 {
        out.extend_from_slice(b"inf");
    } else {
        out.extend_from_slice(b"-inf");
    }
}

/// Runs Twiddle over `DIR/samples.csv` and writes the tuned standard deviations.
pub fn run_tune(args: TuneArgs, quiet: bool) -> anyhow::Result<ExitCode> {
    let start = load_sigmas(args.start.as_deref())?;
    let samples = args.dir.join("samples.csv");
    let loaded = read_trace(&samples, true, args.rate_hz)?;
    let trace = &loaded.trace;
    let params = TwiddleParams {
        max_iterations: args.max_passes,
        ..TwiddleParams::default()
    };
    let spinner = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new_spinner();
        bar.set_message(format!("Twiddle over {} steps", trace.len()));
        bar.enable_steady_tick(Duration::from_millis(120));
        bar
    });
    let result = twiddle(trace, &start, &params).map_err(bad_input)?;
    if let Some(bar) = spinner {
        bar.finish_and_clear();
    }
    let foh = rmse_against_truth(trace, &run_first_order_hold(trace));
    let tuned_cost = run_rmse(trace, &result.sigmas).map_err(bad_input)?;
    let report = tune_report(&samples, trace, &result, tuned_cost, foh);
    let out = args
        .out
        .unwrap_or_else(|| args.dir.join("kalman_tuned.toml"));
    let mut text = String::new();
    for line in report.lines() {
        let _ = writeln!(text, "# {line}");
    }
    text.push_str(&FilterFile::from(result.sigmas).to_toml());
    std::fs::write(&out, text).with_context(|| format!("{}", out.display()))?;
    let mut stdout = Out::new();
    write!(stdout, "{report}")?;
    write!(stdout, "{}", FilterFile::from(result.sigmas).to_toml())?;
    writeln!(stdout, "wrote {}", out.display())?;
    stdout.finish()?;
    Ok(ExitCode::from(exit::OK))
}

/// The human-readable summary of a Twiddle run (also the TOML file's comment header).
fn tune_report(
    samples: &Path,
    trace: &TwiddleTrace,
    result: &TwiddleResult,
    tuned_cost: f64,
    foh: Option<f64>,
) -> String {
    let mut r = String::new();
    let _ = writeln!(
        r,
        "Twiddle (Algorithm 1) over {}: {} steps at {:.6} Hz; sigma_dgps fixed",
        samples.display(),
        trace.len(),
        1.0 / trace.dt_s
    );
    let _ = writeln!(
        r,
        "passes {}, filter runs {}, converged {}, gain-cache hits {:.1} %",
        result.iterations,
        result.filter_runs,
        result.converged,
        100.0 * result.cached_fraction
    );
    let history: Vec<String> = result
        .cost_history
        .iter()
        .map(|c| format!("{c:.6e}"))
        .collect();
    let _ = writeln!(
        r,
        "cost history (RMSE of est_dz_m, m): {}",
        history.join(" ")
    );
    let _ = writeln!(
        r,
        "rmse_start_m = {:.6e}, rmse_tuned_m = {tuned_cost:.6e}, rmse_first_order_hold_m = {}",
        result.cost_history[0],
        foh.map_or("none".to_string(), |v| format!("{v:.6e}"))
    );
    r
}

//! `rig profile generate jonswap|hpr|still [options] --out FILE`.
//!
//! Every generated file starts with `#` metadata: the generator, every parameter (defaults
//! resolved), the seed, the resulting statistics, and last the exact command that regenerates it
//! (`# command: rig profile generate ... --out FILE`), written with every option explicit so that
//! a change of defaults cannot change what the command produces.

use std::fmt::Display;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Subcommand};

use rig::profile::Profile;
use rig::profile::hpr::{self, HprOptions, HprTargets};
use rig::profile::jonswap::{self, HeaveScaling, JonswapOptions};
use rig::profile::response::{self, ResponseTable};
use rig::profile::spectrum::Jonswap;
use rig::profile::stats::ProfileStats;
use rig::profile::still::{self, MinimalMotionOptions};
use rig::profile::waves::{Band, Timing};

use super::out::Out;

/// Profile generators.
#[derive(Debug, Subcommand)]
pub enum GenerateCommand {
    /// Heave only, from a JONSWAP spectrum (sum of sinusoids with random phases).
    Jonswap(JonswapArgs),
    /// Heave, pitch and roll of a small boat: JONSWAP waves through response tables.
    Hpr(HprArgs),
    /// Stationary (all zeros) or minimal motion.
    Still(StillArgs),
}

/// Options every generator shares.
#[derive(Debug, Args)]
pub struct CommonArgs {
    /// Duration (s).
    #[arg(long, default_value_t = 240.0)]
    pub duration: f64,
    /// Sampling rate (Hz).
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// Cosine ramp in and out (s): the profile starts and ends at rest.
    #[arg(long, default_value_t = 10.0)]
    pub ramp: f64,
    /// Seed of the random phases (ChaCha8).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The most sinusoids: they sit on the record's grid k/P (P = duration − 2·ramp); when the
    /// band holds more grid frequencies than this, every m-th is used.
    #[arg(long, default_value_t = 1000)]
    pub components: usize,
    /// Lowest component frequency (Hz); default 0.5/Tp.
    #[arg(long)]
    pub f_min: Option<f64>,
    /// Highest component frequency (Hz); default 3/Tp.
    #[arg(long)]
    pub f_max: Option<f64>,
    /// The profile file to write (folders are created).
    #[arg(long)]
    pub out: PathBuf,
}

/// Options of `rig profile generate jonswap`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct JonswapArgs {
    /// Significant wave height (m); exact: 4·√m0 of the non-ramp part of the record.
    #[arg(long, conflicts_with = "peak_amplitude")]
    pub hs: Option<f64>,
    /// Scale the series so that its largest |heave| is this (m) instead of fixing Hs.
    #[arg(long, conflicts_with = "peak_to_peak")]
    pub peak_amplitude: Option<f64>,
    /// Scale the series so that max − min of heave is this (m) instead of fixing Hs.
    #[arg(long, conflicts_with = "hs")]
    pub peak_to_peak: Option<f64>,
    /// Peak period (s).
    #[arg(long, default_value_t = 10.0)]
    pub tp: f64,
    /// Peak enhancement factor γ.
    #[arg(long, default_value_t = 3.3)]
    pub gamma: f64,
    /// Shared options.
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Options of `rig profile generate hpr`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct HprArgs {
    /// Significant wave height (m) of the sea (sea state 4).
    #[arg(long, default_value_t = 1.9)]
    pub hs: f64,
    /// Peak period (s).
    #[arg(long, default_value_t = 9.0)]
    pub tp: f64,
    /// Peak enhancement factor γ.
    #[arg(long, default_value_t = 3.3)]
    pub gamma: f64,
    /// Heave range (m): heave is scaled to max |heave| = range/2 about neutral.
    #[arg(long, default_value_t = 2.2)]
    pub max_heave_range: f64,
    /// Largest |pitch| (deg) the pitch is scaled to.
    #[arg(long, default_value_t = 18.0)]
    pub max_pitch: f64,
    /// Largest |roll| (deg) the roll is scaled to.
    #[arg(long, default_value_t = 21.0)]
    pub max_roll: f64,
    /// Response table (file, or folder holding small-boat.csv); default the built-in table.
    #[arg(long)]
    pub response: Option<PathBuf>,
    /// Shared options.
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Options of `rig profile generate still`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct StillArgs {
    /// Small slow motion instead of none.
    #[arg(long)]
    pub minimal_motion: bool,
    /// Minimal motion: largest |heave| (m).
    #[arg(long, default_value_t = 0.02)]
    pub heave_amplitude: f64,
    /// Minimal motion: largest |pitch| and |roll| (deg).
    #[arg(long, default_value_t = 0.3)]
    pub angle_amplitude: f64,
    /// Minimal motion: peak period (s).
    #[arg(long, default_value_t = 10.0)]
    pub tp: f64,
    /// Shared options.
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Runs a generator.
pub fn run(cmd: GenerateCommand, quiet: bool) -> anyhow::Result<ExitCode> {
    let (mut profile, out) = match cmd {
        GenerateCommand::Jonswap(a) => (run_jonswap(&a)?, a.common.out),
        GenerateCommand::Hpr(a) => (run_hpr(&a)?, a.common.out),
        GenerateCommand::Still(a) => (run_still(&a)?, a.common.out),
    };
    write(&mut profile, &out)?;
    if !quiet {
        let mut stdout = Out::new();
        writeln!(stdout, "wrote {}", out.display())?;
        for line in ProfileStats::of(&profile).lines() {
            writeln!(stdout, "  {line}")?;
        }
        stdout.finish()?;
    }
    Ok(ExitCode::from(super::exit::OK))
}

fn write(profile: &mut Profile, out: &Path) -> anyhow::Result<()> {
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| anyhow::anyhow!("{}: cannot create the folder: {e}", parent.display()))?;
    }
    profile.write(out)?;
    Ok(())
}

fn timing(c: &CommonArgs) -> Timing {
    Timing {
        duration_s: c.duration,
        rate_hz: c.rate,
        ramp_s: c.ramp,
    }
}

fn band(c: &CommonArgs, tp_s: f64) -> Band {
    let default = Band::default_for(tp_s, c.components);
    Band {
        f_min_hz: c.f_min.unwrap_or(default.f_min_hz),
        f_max_hz: c.f_max.unwrap_or(default.f_max_hz),
        components: c.components,
    }
}

fn run_jonswap(a: &JonswapArgs) -> anyhow::Result<Profile> {
    let options = JonswapOptions {
        spectrum: Jonswap {
            hs_m: a.hs.unwrap_or(1.0),
            tp_s: a.tp,
            gamma: a.gamma,
        },
        scaling: match (a.peak_amplitude, a.peak_to_peak) {
            (Some(peak), _) => HeaveScaling::PeakAmplitude(peak),
            (None, Some(height)) => HeaveScaling::PeakToPeak(height),
            (None, None) => HeaveScaling::ExactHs,
        },
        timing: timing(&a.common),
        band: band(&a.common, a.tp),
        seed: a.common.seed,
    };
    let mut profile = jonswap::generate(&options)
        .map_err(super::bad_input)?
        .profile;
    let mut cmd = Command::new("jonswap");
    match options.scaling {
        HeaveScaling::PeakAmplitude(peak) => cmd.opt("peak-amplitude", peak),
        HeaveScaling::PeakToPeak(height) => cmd.opt("peak-to-peak", height),
        HeaveScaling::ExactHs => cmd.opt("hs", options.spectrum.hs_m),
    };
    cmd.opt("tp", a.tp).opt("gamma", a.gamma);
    cmd.common(&a.common, &options.band);
    profile.metadata.push(cmd.line());
    Ok(profile)
}

fn run_hpr(a: &HprArgs) -> anyhow::Result<Profile> {
    let (table, name) = match &a.response {
        Some(path) => (
            ResponseTable::read(path).map_err(super::bad_input)?,
            path.display().to_string(),
        ),
        None => (
            ResponseTable::default_table(),
            response::DEFAULT_NAME.to_owned(),
        ),
    };
    let options = HprOptions {
        spectrum: Jonswap {
            hs_m: a.hs,
            tp_s: a.tp,
            gamma: a.gamma,
        },
        timing: timing(&a.common),
        band: band(&a.common, a.tp),
        seed: a.common.seed,
        targets: HprTargets {
            max_heave_range_m: a.max_heave_range,
            max_pitch_rad: a.max_pitch.to_radians(),
            max_roll_rad: a.max_roll.to_radians(),
        },
        response: table,
        response_name: name,
    };
    let mut profile = hpr::generate(&options).map_err(super::bad_input)?.profile;
    let mut cmd = Command::new("hpr");
    cmd.opt("hs", a.hs).opt("tp", a.tp).opt("gamma", a.gamma);
    cmd.opt("max-heave-range", a.max_heave_range)
        .opt("max-pitch", a.max_pitch)
        .opt("max-roll", a.max_roll);
    if let Some(path) = &a.response {
        cmd.opt("response", quote(&path.display().to_string()));
    }
    cmd.common(&a.common, &options.band);
    profile.metadata.push(cmd.line());
    Ok(profile)
}

fn run_still(a: &StillArgs) -> anyhow::Result<Profile> {
    let c = &a.common;
    let mut cmd = Command::new("still");
    let mut profile = if a.minimal_motion {
        let options = MinimalMotionOptions {
            timing: timing(c),
            heave_amplitude_m: a.heave_amplitude,
            angle_amplitude_rad: a.angle_amplitude.to_radians(),
            tp_s: a.tp,
            components: c.components,
            seed: c.seed,
        };
        cmd.flag("minimal-motion")
            .opt("heave-amplitude", a.heave_amplitude)
            .opt("angle-amplitude", a.angle_amplitude)
            .opt("tp", a.tp);
        cmd.opt("duration", c.duration)
            .opt("rate", c.rate)
            .opt("ramp", c.ramp)
            .opt("components", c.components)
            .opt("seed", c.seed);
        let profile = still::minimal_motion(&options).map_err(super::bad_input)?;
        cmd.opt("out", quote(&c.out.display().to_string()));
        profile
    } else {
        cmd.opt("duration", c.duration).opt("rate", c.rate);
        cmd.opt("out", quote(&c.out.display().to_string()));
        still::stationary(&timing(c)).map_err(super::bad_input)?
    };
    profile.metadata.push(cmd.line());
    Ok(profile)
}

/// The regenerating command, built from the resolved options.
struct Command(Vec<String>);

impl Command {
    fn new(generator: &str) -> Command {
        Command(vec![format!("rig profile generate {generator}")])
    }

    fn opt(&mut self, name: &str, value: impl Display) -> &mut Command {
        self.0.push(format!("--{name} {value}"));
        self
    }

    fn flag(&mut self, name: &str) -> &mut Command {
        self.0.push(format!("--{name}"));
        self
    }

    fn common(&mut self, c: &CommonArgs, band: &Band) {
        self.opt("duration", c.duration)
            .opt("rate", c.rate)
            .opt("ramp", c.ramp)
            .opt("components", band.components)
            .opt("f-min", band.f_min_hz)
            .opt("f-max", band.f_max_hz)
            .opt("seed", c.seed)
            .opt("out", quote(&c.out.display().to_string()));
    }

    fn line(&self) -> String {
        format!("command: {}", self.0.join(" "))
    }
}

/// Single-quotes a shell word unless it is made only of safe characters.
fn quote(word: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_./+=:,@".contains(c);
    if !word.is_empty() && word.chars().all(safe) {
        word.to_owned()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

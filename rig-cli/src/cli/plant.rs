//! `rig plant`: the simulated plant as a real-time process that speaks the real wire protocols
//! (see `rig::plant_process` and docs/realtime.md).

use std::io::IsTerminal;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;

use super::out::note;
use super::{CodedError, bad_input, exit};
use rig::config::Validate;
use rig::config::load_validated;
use rig::devices::UpAxis;
use rig::experiment::campaign::{PlannedRun, is_campaign};
use rig::experiment::execute::resolve;
use rig::experiment::sim::initial_plant;
use rig::experiment::spec::ExperimentFile;
use rig::plant::{Plant, PlantConfig};
use rig::plant_process::{
    self, CanNodes, DriveUnits, FakeSource, PlantProcessConfig, PlantProcessReport, PlantSource,
    WireSetup, Wires,
};
use rig::rigfile::RigConfig;
use rig::rt::{LoopEnd, RealtimeOptions, ShutdownFlag};

/// Which simulation feeds the wires.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SourceKind {
    /// A deterministic stand-in: smooth heave, every sensor at its exact rate (tests the wires).
    Fake,
    /// The simulated plant (`rig::plant`), commanded by its four CAN drives (holding until a
    /// master enables them).
    Plant,
}

/// Arguments of `rig plant`.
#[derive(Debug, clap::Args)]
pub struct PlantArgs {
    /// Where to write the devices file that points at this process's wires.
    #[arg(long = "devices-out", value_name = "FILE.toml")]
    pub devices_out: PathBuf,
    /// Stop after this many seconds (default: run until SIGINT/SIGTERM/SIGHUP).
    #[arg(long = "duration", value_name = "S")]
    pub duration_s: Option<f64>,
    /// Loop rate, Hz (10..=2000; 1000 or 100 in practice).
    #[arg(long = "rate", value_name = "HZ", default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Seed of the simulation (default: the experiment's with --config, else 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Which simulation feeds the wires.
    #[arg(long, value_enum, default_value_t = SourceKind::Plant)]
    pub source: SourceKind,
    /// Experiment file: serve its plant (its rig file with its `[plant]` overrides) in the same
    /// initial state as the lock-step run of it, with its seed (unless --seed). Replaces --rig.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// The rig file (with `--source plant`, without --config).
    #[arg(long, value_name = "FILE.toml", default_value = "profiles/rig.toml")]
    pub rig: PathBuf,
    /// Send the surrogate datagrams here (default: a free loopback port).
    #[arg(long = "surrogate-to", value_name = "ADDR")]
    pub surrogate_to: Option<SocketAddr>,
    /// Send the NatNet frames here (default: a free loopback port).
    #[arg(
        long = "mocap-to",
        value_name = "ADDR",
        conflicts_with = "mocap_multicast"
    )]
    pub mocap_to: Option<SocketAddr>,
    /// Send the NatNet frames to this multicast group and port instead, e.g. 239.255.42.99:1511.
    #[arg(long = "mocap-multicast", value_name = "GROUP:PORT")]
    pub mocap_multicast: Option<SocketAddrV4>,
    /// The NatNet stream's up axis (`y` streams like Motive on its default); the devices file
    /// written gets the matching `[mocap] up_axis`.
    #[arg(
        long = "mocap-up-axis",
        value_parser = super::choice::parser::<UpAxis>(),
        value_name = "AXIS",
        default_value = "z"
    )]
    pub mocap_up_axis: UpAxis,
    /// The interface address for multicast.
    #[arg(long, value_name = "IP", default_value_t = Ipv4Addr::LOCALHOST)]
    pub interface: Ipv4Addr,
    /// Ask for SCHED_FIFO at this priority (1..=99) for the loop thread.
    #[arg(long = "sched-fifo", value_name = "PRIO")]
    pub sched_fifo: Option<u8>,
    /// Ask to lock the process's memory (mlockall).
    #[arg(long = "lock-memory")]
    pub lock_memory: bool,
    /// No CAN drives: no SLCAN pty and no `[can]` in the devices file (the plant holds, as
    /// when no master enables its drives); for hosts that only read the sensors.
    #[arg(long = "no-can")]
    pub no_can: bool,
    /// Also write the final report (timing, wire counters) as JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
}

fn validate(args: &PlantArgs) -> anyhow::Result<RealtimeOptions> {
    if !(args.rate_hz.is_finite() && (10.0..=2000.0).contains(&args.rate_hz)) {
        return Err(bad_input(format!(
            "--rate {}: must be in [10, 2000] Hz",
            args.rate_hz
        )));
    }
    if let Some(d) = args.duration_s
        && !(d.is_finite() && d > 0.0)
    {
        return Err(bad_input(format!("--duration {d}: must be > 0 seconds")));
    }
    if let Some(m) = args.mocap_multicast
        && !m.ip().is_multicast()
    {
        return Err(bad_input(format!(
            "--mocap-multicast {m}: {} is not an IPv4 multicast group",
            m.ip()
        )));
    }
    if args.config.is_some() && args.source == SourceKind::Fake {
        return Err(bad_input(
            "--config needs --source plant (the fake source has no plant to configure)",
        ));
    }
    let realtime = RealtimeOptions::with_privileges(args.sched_fifo, args.lock_memory);
    realtime
        .validate()
        .map_err(|e| bad_input(format!("--sched-fifo: {}", e.reason)))?;
    Ok(realtime)
}

fn wait_with_progress(
    handle: std::thread::JoinHandle<PlantProcessReport>,
    progress: &plant_process::Progress,
    total_ticks: Option<u64>,
    show: bool,
) -> anyhow::Result<PlantProcessReport> {
    let bar = match total_ticks {
        Some(total) if show => Some(indicatif::ProgressBar::new(total)),
        _ => None,
    };
    while !handle.is_finished() {
        if let Some(bar) = &bar {
            bar.set_position(progress.periods());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    handle
        .join()
        .map_err(|_| anyhow::anyhow!("the plant loop thread panicked"))
}

/// The plant of an experiment file, as `rig run` resolves it and the lock-step run starts it.
fn experiment_plant(path: &std::path::Path, seed: Option<u64>) -> anyhow::Result<Plant> {
    if is_campaign(path).map_err(bad_input)? {
        return Err(bad_input(format!(
            "{}: a campaign; rig plant --config takes one experiment file",
            path.display()
        )));
    }
    let mut experiment: ExperimentFile = load_validated(path).map_err(bad_input)?;
    if let Some(seed) = seed {
        experiment.seed = seed;
    }
    let planned = PlannedRun {
        run_name: experiment.name.clone(),
        source: path.to_owned(),
        experiment,
        repeat: 0,
    };
    let run = resolve(&planned, None).map_err(bad_input)?;
    initial_plant(&run).map_err(bad_input)
}

fn plant_source(args: &PlantArgs) -> anyhow::Result<PlantSource> {
    if let Some(path) = &args.config {
        return Ok(PlantSource::from_plant(experiment_plant(path, args.seed)?));
    }
    let rig = RigConfig::load(&args.rig).map_err(bad_input)?;
    let mechanism = rig.mechanism(&args.rig).map_err(bad_input)?;
    PlantSource::new(&mechanism, &rig.plant, args.seed.unwrap_or(1)).map_err(bad_input)
}

/// Runs the plant process.
pub fn run(args: PlantArgs, quiet: bool) -> anyhow::Result<ExitCode> {
    let realtime = validate(&args)?;
    let shutdown = ShutdownFlag::on_signals().context("installing the signal handlers")?;
    let setup = WireSetup {
        surrogate_to: args.surrogate_to,
        mocap_to: args.mocap_to,
        mocap_multicast: args
            .mocap_multicast
            .map(|m| (*m.ip(), m.port(), args.interface)),
        uav_body_id: 1,
        reel_body_id: 2,
        mocap_up_axis: args.mocap_up_axis,
    };
    // Build the source first: a bad rig file is bad input, before any wire exists.
    let plant_source = match args.source {
        SourceKind::Fake => None,
        SourceKind::Plant => Some(plant_source(&args)?),
    };
    let mut wires =
        Wires::open(&setup).context("opening the plant's pseudo-terminals and sockets")?;
    let plant_config = plant_source
        .as_ref()
        .map_or_else(PlantConfig::default, |s| s.plant().config().clone());
    if !args.no_can {
        let can = CanNodes::open(DriveUnits::for_plant(&plant_config))
            .context("opening the CAN drives' pseudo-terminal")?;
        wires.attach_can(can);
    }
    let devices = wires.devices();
    devices
        .write(&args.devices_out)
        .with_context(|| format!("writing {}", args.devices_out.display()))?;
    let config = PlantProcessConfig {
        rate_hz: args.rate_hz,
        duration_s: args.duration_s,
        realtime,
    };
    let (handle, progress) = match plant_source {
        None => plant_process::spawn(
            config,
            FakeSource::new(args.seed.unwrap_or(1)),
            wires,
            shutdown,
        )?,
        Some(source) => plant_process::spawn(config, source, wires, shutdown)?,
    };
    if !quiet {
        note!(
            "rig plant: devices file {} (surrogate → {}, dGPS {}, IMU2 {}, CAN {})",
            args.devices_out.display(),
            devices
                .surrogate
                .as_ref()
                .map_or(String::new(), |s| s.listen.to_string()),
            devices.dgps.as_ref().map_or("", |d| d.port.as_str()),
            devices.imu2.as_ref().map_or("", |d| d.port.as_str()),
            devices
                .can
                .as_ref()
                .and_then(|c| c.slcan.as_deref())
                .unwrap_or(""),
        );
    }
    let total = args
        .duration_s
        .map(|d| (d * args.rate_hz).round() as u64 + 1);
    let show = !quiet && std::io::stderr().is_terminal();
    let report = wait_with_progress(handle, &progress, total, show)?;
    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, json).with_context(|| format!("writing {}", path.display()))?;
    }
    if !quiet {
        let w = report.wires;
        note!("rig plant: loop {}", report.timing);
        note!(
            "rig plant: sent {} surrogate, {} mocap, {} dGPS, {} IMU2; {} UDP errors, {} pty bytes dropped",
            w.surrogate_sent,
            w.mocap_sent,
            w.dgps_sent,
            w.imu2_sent,
            w.udp_errors,
            w.pty_dropped_bytes
        );
        let c = w.can.adapter;
        note!(
            "rig plant: CAN {} frames in, {} out, {} SYNCs; {} refused, {} bad lines, {} pty bytes dropped",
            c.frames_in,
            c.frames_out,
            w.can.syncs,
            c.frames_refused,
            c.malformed + c.resyncs,
            w.can.pty_dropped_bytes
        );
    }
    if let Some(reason) = &report.source_error {
        return Err(CodedError {
            code: exit::FAULT_STOP,
            message: reason.clone(),
        }
        .into());
    }
    Ok(ExitCode::from(match report.end() {
        LoopEnd::Shutdown => exit::INTERRUPTED,
        LoopEnd::Finished | LoopEnd::TickLimit => exit::OK,
    }))
}

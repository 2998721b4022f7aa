//! `rig surrogate`: the UAV-surrogate program for the BeagleBone.
//!
//! A reader thread streams the Loadstar load cell (`WC` command, ASCII lines, see
//! `rig::link::loadstar`); the main thread wakes on absolute deadlines at `--rate` Hz, reads the
//! angle potentiometer from a Linux IIO sysfs file (`in_voltageN_raw`, an integer count), converts
//! it with `angle_rad = (raw − offset_counts) · scale_rad_per_count`, and sends one surrogate
//! datagram (`rig::link::datagram`) to `--to`. A late wake-up does not send a burst: missed
//! periods are skipped and counted. Status bits say whether the load reading is fresh, whether the
//! angle read succeeded, whether the load cell sent garbage, and whether the datagram is late.

use std::io::{Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context;

use super::link_wire::{Stop, StopArgs};
use super::out::note;
use super::{bad_input, exit};
use rig::link::datagram::{self, SurrogateSample, status};
use rig::link::loadstar::{self, LoadUnit, LoadstarCounters, LoadstarParser};

/// Default angle scale: a 300° single-turn potentiometer across the BeagleBone's 12-bit ADC
/// (4096 counts), in rad per count.
pub const DEFAULT_SCALE_RAD_PER_COUNT: f64 = 300.0 * std::f64::consts::PI / 180.0 / 4096.0;

/// Arguments of `rig surrogate`.
#[derive(Debug, clap::Args)]
pub struct SurrogateArgs {
    /// Serial port of the Loadstar load-cell interface.
    #[arg(long, value_name = "PORT")]
    pub loadcell: String,
    /// Baud rate of the load-cell port.
    #[arg(long, default_value_t = 9600)]
    pub baud: u32,
    /// Unit the load-cell interface prints (lines without a unit token).
    #[arg(long, value_parser = super::choice::parser::<LoadUnit>(), default_value = "lb")]
    pub unit: LoadUnit,
    /// IIO sysfs file of the angle potentiometer, e.g.
    /// /sys/bus/iio/devices/iio:device0/in_voltage0_raw.
    #[arg(long = "angle-iio", value_name = "PATH")]
    pub angle_iio: PathBuf,
    /// ADC count at which the arrival angle is zero (tether horizontal).
    #[arg(long, default_value_t = 2048.0)]
    pub angle_offset_counts: f64,
    /// Angle per ADC count, rad (positive: more counts = tether further above the horizontal).
    #[arg(long, default_value_t = DEFAULT_SCALE_RAD_PER_COUNT)]
    pub angle_scale_rad_per_count: f64,
    /// Where to send the datagrams, e.g. 192.0.2.10:9870.
    #[arg(long, value_name = "ADDR")]
    pub to: SocketAddr,
    /// Datagram rate, Hz.
    #[arg(long = "rate", value_name = "HZ", default_value_t = 100.0)]
    pub rate_hz: f64,
    /// A load reading older than this is not fresh (status bit LOAD_OK cleared), s.
    #[arg(long, default_value_t = 0.1)]
    pub load_stale_s: f64,
    /// When to stop (`--count` counts datagrams sent).
    #[command(flatten)]
    pub stop: StopArgs,
}

/// What the load-cell reader thread shares with the sender.
#[derive(Debug, Default)]
struct LoadState {
    newest_n: Option<f64>,
    newest_at: Option<Instant>,
    garbage_since_sent: bool,
    counters: LoadstarCounters,
    error: Option<String>,
}

fn validate(args: &SurrogateArgs) -> anyhow::Result<()> {
    if !(args.rate_hz.is_finite() && args.rate_hz > 0.0 && args.rate_hz <= 1000.0) {
        return Err(bad_input(format!(
            "--rate {}: must be in (0, 1000] Hz",
            args.rate_hz
        )));
    }
    if !(args.load_stale_s.is_finite() && args.load_stale_s > 0.0) {
        return Err(bad_input(
            "--load-stale-s must be a positive number of seconds",
        ));
    }
    if !args.angle_scale_rad_per_count.is_finite() || !args.angle_offset_counts.is_finite() {
        return Err(bad_input("angle calibration must be finite numbers"));
    }
    Ok(())
}

/// Locks the shared load state. The state is plain values that every writer leaves whole, so a
/// lock poisoned by a panic elsewhere is still safe to read and write; the panic itself is
/// reported where it happened.
fn lock(state: &Mutex<LoadState>) -> MutexGuard<'_, LoadState> {
    state.lock().unwrap_or_else(PoisonError::into_inner)
}

fn read_loadcell(
    mut port: Box<dyn serialport::SerialPort>,
    unit: LoadUnit,
    state: &Mutex<LoadState>,
    quit: &AtomicBool,
) {
    let mut parser = LoadstarParser::new(unit);
    let mut buf = [0u8; 256];
    while !quit.load(Ordering::Relaxed) {
        let n = match port.read(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
            Err(e) => {
                lock(state).error = Some(e.to_string());
                return;
            }
        };
        let mut newest = None;
        parser.push(&buf[..n], &mut |newtons| newest = Some(newtons));
        let mut s = lock(state);
        if parser.counters().bad_lines_since_good > 0 {
            s.garbage_since_sent = true;
        }
        if let Some(newtons) = newest {
            s.newest_n = Some(newtons);
            s.newest_at = Some(Instant::now());
        }
        s.counters = parser.counters();
    }
    let _ = port.write_all(loadstar::CMD_STOP);
}

/// Reads one IIO raw value (an integer count, as sysfs prints it).
pub fn read_iio_counts(path: &Path) -> Result<i64, String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    text.trim()
        .parse()
        .map_err(|_| format!("not an integer count: {:?}", text.trim()))
}

/// Sender-side statistics.
#[derive(Debug, Default)]
struct SendStats {
    sent: u64,
    late: u64,
    skipped_periods: u64,
    angle_errors: u64,
}

struct Sender<'a> {
    args: &'a SurrogateArgs,
    socket: UdpSocket,
    state: &'a Mutex<LoadState>,
    last_angle_rad: f64,
    stats: SendStats,
}

impl Sender<'_> {
    fn sample(&mut self, late: bool) -> SurrogateSample {
        let mut st = if late { status::LATE } else { 0 };
        match read_iio_counts(&self.args.angle_iio) {
            Ok(raw) => {
                self.last_angle_rad = (raw as f64 - self.args.angle_offset_counts)
                    * self.args.angle_scale_rad_per_count;
                st |= status::ANGLE_OK;
            }
            Err(_) => self.stats.angle_errors += 1,
        }
        let mut load = lock(self.state);
        let fresh = load
            .newest_at
            .is_some_and(|t| t.elapsed().as_secs_f64() <= self.args.load_stale_s);
        if fresh {
            st |= status::LOAD_OK;
        }
        if std::mem::take(&mut load.garbage_since_sent) {
            st |= status::LOAD_GARBAGE;
        }
        let sender_time_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        SurrogateSample {
            sequence: self.stats.sent as u32,
            sender_time_ns,
            load_n: load.newest_n.unwrap_or(f64::NAN),
            arrival_angle_rad: self.last_angle_rad,
            status: st,
        }
    }

    fn send(&mut self, late: bool) -> anyhow::Result<()> {
        let sample = self.sample(late);
        let bytes = datagram::encode(&sample);
        self.socket
            .send_to(&bytes, self.args.to)
            .with_context(|| format!("sending to {}", self.args.to))?;
        self.stats.sent += 1;
        self.stats.late += u64::from(late);
        Ok(())
    }
}

/// Sleeps to absolute deadlines and sends; returns when the stop rule says so.
fn send_loop(sender: &mut Sender<'_>, stop: &Stop) -> anyhow::Result<()> {
    let period = Duration::from_secs_f64(1.0 / sender.args.rate_hz);
    let start = Instant::now();
    let mut tick: u32 = 0;
    while !stop.done(sender.stats.sent) {
        let deadline = start + period * tick;
        let now = Instant::now();
        if let Some(wait) = deadline.checked_duration_since(now) {
            std::thread::sleep(wait);
        }
        let lateness = Instant::now().saturating_duration_since(deadline);
        sender.send(lateness > period / 2)?;
        // Skip whole periods already past instead of sending a burst.
        let behind = (lateness.as_secs_f64() / period.as_secs_f64()) as u32;
        sender.stats.skipped_periods += u64::from(behind);
        tick += 1 + behind;
    }
    Ok(())
}

/// Runs the surrogate program.
pub fn run(args: SurrogateArgs) -> anyhow::Result<ExitCode> {
    validate(&args)?;
    let stop = Stop::new(&args.stop)?;
    let mut port = serialport::new(&args.loadcell, args.baud)
        .timeout(Duration::from_millis(50))
        .open()
        .with_context(|| format!("opening load-cell port {}", args.loadcell))?;
    port.write_all(loadstar::CMD_STREAM)
        .with_context(|| format!("starting the load-cell stream on {}", args.loadcell))?;
    let socket = UdpSocket::bind(if args.to.is_ipv4() {
        "0.0.0.0:0"
    } else {
        "[::]:0"
    })
    .context("binding the sending UDP socket")?;
    let state = Mutex::new(LoadState::default());
    let quit = AtomicBool::new(false);
    let stats = std::thread::scope(|scope| {
        let reader = scope.spawn(|| read_loadcell(port, args.unit, &state, &quit));
        let mut sender = Sender {
            args: &args,
            socket,
            state: &state,
            last_angle_rad: f64::NAN,
            stats: SendStats::default(),
        };
        let result = send_loop(&mut sender, &stop);
        quit.store(true, Ordering::Relaxed);
        let _ = reader.join();
        result.map(|()| sender.stats)
    })?;
    let load = state.into_inner().unwrap_or_else(PoisonError::into_inner);
    note!(
        "surrogate: sent: {}, late: {}, skipped_periods: {}, angle_errors: {}; load cell {}",
        stats.sent,
        stats.late,
        stats.skipped_periods,
        stats.angle_errors,
        load.counters
    );
    if let Some(e) = load.error {
        return Err(anyhow::anyhow!(
            "reading load-cell port {}: {e}",
            args.loadcell
        ));
    }
    Ok(ExitCode::from(exit::OK))
}

//! `rig link gnss`, `rig link surrogate`, `rig link mocap`: decode a device's wire and print what
//! arrives, then the link counters (to standard error) at the end.

use std::io::Read;
use std::net::{Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::Context;

use super::out::{Out, StdoutError, note};
use super::{bad_input, exit};
use rig::link::{datagram, natnet, ubx, ubx_csv, udp};

/// When a listener stops: after `count` items, after `duration_s`, or on SIGINT/SIGTERM/SIGHUP.
#[derive(Debug, Clone, clap::Args)]
pub struct StopArgs {
    /// Stop after this many decoded items (fixes, datagrams, frames).
    #[arg(long)]
    pub count: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long = "duration", value_name = "S")]
    pub duration_s: Option<f64>,
}

/// The stop rule in force.
pub struct Stop {
    count: Option<u64>,
    deadline: Option<Instant>,
    interrupted: rig::rt::ShutdownFlag,
}

impl Stop {
    /// From the arguments; registers SIGINT, SIGTERM and SIGHUP.
    pub fn new(args: &StopArgs) -> anyhow::Result<Self> {
        let deadline = match args.duration_s {
            Some(s) if !(s.is_finite() && s >= 0.0) => {
                return Err(bad_input(format!("--duration {s}: must be ≥ 0 seconds")));
            }
            Some(s) => Some(Instant::now() + Duration::from_secs_f64(s)),
            None => None,
        };
        let interrupted =
            rig::rt::ShutdownFlag::on_signals().context("installing the signal handler")?;
        Ok(Self {
            count: args.count,
            deadline,
            interrupted,
        })
    }

    /// Whether to stop after `done` items.
    pub fn done(&self, done: u64) -> bool {
        self.count.is_some_and(|c| done >= c)
            || self.deadline.is_some_and(|d| Instant::now() >= d)
            || self.interrupted.is_requested()
    }

    /// The wait for the next read: until the deadline, at most 200 ms (to notice signals).
    pub fn next_wait(&self) -> Instant {
        let soon = Instant::now() + Duration::from_millis(200);
        self.deadline.map_or(soon, |d| d.min(soon))
    }
}

/// Arguments of `rig link gnss`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["serial", "file"])))]
pub struct GnssArgs {
    /// Serial port of the u-blox receiver (e.g. /dev/ttyACM0).
    #[arg(long, value_name = "PORT")]
    pub serial: Option<String>,
    /// A recorded UBX stream.
    #[arg(long, value_name = "FILE.ubx")]
    pub file: Option<PathBuf>,
    /// Baud rate of the serial port (ignored for USB CDC ports).
    #[arg(long, default_value_t = 38_400)]
    pub baud: u32,
    /// Print CSV rows exactly in the golden fixtures' columns, number format and line ends
    /// (CRLF, RFC 4180, as Python's csv module writes them).
    #[arg(long)]
    pub csv: bool,
    /// When to stop: after `--count` fixes printed or `--duration` seconds, for a file (or FIFO)
    /// as for a serial port; the end of a file also stops.
    #[command(flatten)]
    pub stop: StopArgs,
}

fn print_fix(out: &mut Out, m: &ubx::RelPosNed, csv: bool) -> Result<(), StdoutError> {
    if csv {
        return write!(out, "{}\r\n", ubx_csv::row(m));
    }
    let carr = ["none", "float", "fixed", "?"][usize::from(m.carr_soln & 3)];
    writeln!(
        out,
        "itow {} ms  N {:+.4} E {:+.4} D {:+.4} m  acc {:.4}/{:.4}/{:.4} m  fix_ok {} diff {} \
         valid {} carrier {carr} moving {}",
        m.itow_ms,
        m.rel_n_m,
        m.rel_e_m,
        m.rel_d_m,
        m.acc_n_m,
        m.acc_e_m,
        m.acc_d_m,
        u8::from(m.gnss_fix_ok),
        u8::from(m.diff_soln),
        u8::from(m.rel_pos_valid),
        u8::from(m.is_moving),
    )
}

/// Prints the fixes the decoder hands over, at most `limit` of them, until a write fails.
struct FixPrinter {
    out: Out,
    csv: bool,
    limit: Option<u64>,
    printed: u64,
}

impl FixPrinter {
    fn event(&mut self, event: ubx::UbxEvent) {
        let ubx::UbxEvent::RelPosNed(m) = event else {
            return;
        };
        if self.out.has_failed() || self.limit.is_some_and(|n| self.printed >= n) {
            return;
        }
        // A failed write stays in `out`: the loop ends and `finish` returns it.
        if print_fix(&mut self.out, &m, self.csv).is_ok() {
            self.printed += 1;
        }
    }
}

/// What one wait on a GNSS source gave.
enum Chunk {
    /// Bytes arrived.
    Bytes(Vec<u8>),
    /// Nothing before the wait ended.
    Nothing,
    /// The end of the stream (the end of a file, a FIFO's writer closed).
    End,
}

/// Where `rig link gnss` reads its bytes.
enum GnssSource {
    /// A file, FIFO or character device, read by its own thread so that a reader blocked in
    /// `open` or `read` (a FIFO whose writer sends nothing) never holds up `--duration`.
    File {
        path: PathBuf,
        chunks: mpsc::Receiver<std::io::Result<Vec<u8>>>,
    },
    /// A serial port with a 100 ms read timeout.
    Serial {
        port: String,
        serial: Box<dyn serialport::SerialPort>,
    },
}

impl GnssSource {
    fn open(args: &GnssArgs) -> anyhow::Result<Self> {
        if let Some(path) = &args.file {
            std::fs::metadata(path)
                .map_err(|e| bad_input(format!("{}: cannot read: {e}", path.display())))?;
            return Ok(Self::File {
                path: path.clone(),
                chunks: spawn_file_reader(path.clone()),
            });
        }
        let port = args.serial.clone().unwrap_or_default();
        let serial = serialport::new(&port, args.baud)
            .timeout(Duration::from_millis(100))
            .open()
            .with_context(|| format!("opening serial port {port}"))?;
        Ok(Self::Serial { port, serial })
    }

    /// The next bytes, waiting until `until` at most (a serial read: 100 ms at most).
    fn next(&mut self, until: Instant) -> anyhow::Result<Chunk> {
        match self {
            Self::File { path, chunks } => {
                let wait = until.saturating_duration_since(Instant::now());
                match chunks.recv_timeout(wait) {
                    Ok(Ok(bytes)) => Ok(Chunk::Bytes(bytes)),
                    Ok(Err(e)) => Err(bad_input(format!("{}: cannot read: {e}", path.display()))),
                    Err(mpsc::RecvTimeoutError::Timeout) => Ok(Chunk::Nothing),
                    Err(mpsc::RecvTimeoutError::Disconnected) => Ok(Chunk::End),
                }
            }
            Self::Serial { port, serial } => {
                let mut buf = [0u8; 4096];
                match serial.read(&mut buf) {
                    Ok(n) => Ok(Chunk::Bytes(buf[..n].to_vec())),
                    Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(Chunk::Nothing),
                    Err(e) => Err(e).with_context(|| format!("reading {port}")),
                }
            }
        }
    }
}

/// Reads `path` in 64 KiB chunks on a thread of its own; the channel closes at the end of the
/// file. The thread may stay blocked (a silent FIFO) when the command ends: it ends with the
/// process.
fn spawn_file_reader(path: PathBuf) -> mpsc::Receiver<std::io::Result<Vec<u8>>> {
    let (tx, rx) = mpsc::sync_channel(4);
    std::thread::spawn(move || {
        let mut file = match std::fs::File::open(&path) {
            Ok(f) => f,
            Err(e) => {
                let _ = tx.send(Err(e));
                return;
            }
        };
        let mut buf = vec![0u8; 1 << 16];
        loop {
            let chunk = match file.read(&mut buf) {
                Ok(0) => return,
                Ok(n) => Ok(buf[..n].to_vec()),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => Err(e),
            };
            let failed = chunk.is_err();
            if tx.send(chunk).is_err() || failed {
                return;
            }
        }
    });
    rx
}

/// Decodes GNSS messages from a serial port or a file: one line per NAV-RELPOSNED fix, until the
/// end of the file, `--count` fixes printed, `--duration` seconds or SIGINT/SIGTERM.
pub fn run_gnss(args: GnssArgs) -> anyhow::Result<ExitCode> {
    let stop = Stop::new(&args.stop)?;
    let mut source = GnssSource::open(&args)?;
    let mut printer = FixPrinter {
        out: Out::new(),
        csv: args.csv,
        limit: args.stop.count,
        printed: 0,
    };
    if args.csv {
        write!(printer.out, "{}\r\n", ubx_csv::HEADER)?;
    }
    let mut decoder = ubx::UbxDecoder::new();
    let mut ended = false;
    while !ended && !printer.out.has_failed() && !stop.done(printer.printed) {
        match source.next(stop.next_wait())? {
            Chunk::Bytes(bytes) => decoder.push(&bytes, &mut |e| printer.event(e)),
            Chunk::Nothing => {}
            Chunk::End => ended = true,
        }
    }
    decoder.finish(&mut |e| printer.event(e));
    printer.out.finish()?;
    note!("ubx counters: {}", decoder.counters());
    Ok(ExitCode::from(exit::OK))
}

/// Arguments of `rig link surrogate`.
#[derive(Debug, clap::Args)]
pub struct SurrogateListenArgs {
    /// Address to listen on, e.g. 0.0.0.0:9870.
    #[arg(long, value_name = "ADDR")]
    pub listen: SocketAddr,
    /// When to stop.
    #[command(flatten)]
    pub stop: StopArgs,
}

/// Listens for surrogate datagrams: one CSV row per accepted datagram, counters at the end.
pub fn run_surrogate(args: SurrogateListenArgs) -> anyhow::Result<ExitCode> {
    let stop = Stop::new(&args.stop)?;
    let socket =
        udp::bind_unicast(args.listen).with_context(|| format!("binding UDP {}", args.listen))?;
    let mut out = Out::new();
    writeln!(
        out,
        "sequence,sender_time_ns,load_n,arrival_angle_rad,status,arrival"
    )?;
    let mut tracker = datagram::SequenceTracker::new();
    let mut buf = vec![0u8; udp::MAX_DATAGRAM];
    while !stop.done(tracker.counters().accepted) {
        let Some((n, from)) = udp::recv_until(&socket, &mut buf, stop.next_wait())? else {
            continue;
        };
        match tracker.receive(&buf[..n]) {
            Ok((_, datagram::Arrival::Duplicate)) => {}
            Ok((s, arrival)) => writeln!(
                out,
                "{},{},{},{},{:#04x},{arrival}",
                s.sequence, s.sender_time_ns, s.load_n, s.arrival_angle_rad, s.status
            )?,
            Err(e) => tracing::warn!("datagram from {from} dropped: {e}"),
        }
    }
    out.finish()?;
    note!("surrogate counters: {}", tracker.counters());
    Ok(ExitCode::from(exit::OK))
}

/// Arguments of `rig link mocap` (prints the stream frame, raw).
#[derive(Debug, clap::Args)]
pub struct MocapListenArgs {
    /// Address to listen on (with --multicast only its port is used).
    #[arg(long, value_name = "ADDR", default_value = "0.0.0.0:1511")]
    pub listen: SocketAddr,
    /// Join this IPv4 multicast group (Motive's default is 239.255.42.99).
    #[arg(long, value_name = "GROUP")]
    pub multicast: Option<Ipv4Addr>,
    /// Address of the interface to join the group on (127.0.0.1 for loopback).
    #[arg(long, value_name = "IP", default_value = "0.0.0.0")]
    pub interface: Ipv4Addr,
    /// Decode a capture instead of listening: a pcap file of NatNet datagrams (a hw run's
    /// `mocap.pcap`, link type USER0: one datagram per record).
    #[arg(long, value_name = "FILE.pcap", conflicts_with = "multicast")]
    pub file: Option<std::path::PathBuf>,
    /// When to stop.
    #[command(flatten)]
    pub stop: StopArgs,
}

/// Counters of the mocap listener beyond the frame-number tracker's.
#[derive(Debug, Default)]
struct MocapCounters {
    other_messages: u64,
    malformed: u64,
}

/// What `rig link mocap` says on stderr before the rows: the frame of the numbers it prints.
pub const MOCAP_FRAME_NOTE: &str = "rig link mocap: positions and quaternions in the stream's own \
     frame, as Motive sends them (y up on Motive's default), not the rig's world frame (a run \
     converts them with the devices file's [mocap] up_axis)";

/// Listens for motion-capture frames: one CSV row per rigid body, raw in the stream frame (no
/// conversion to the world frame; [`MOCAP_FRAME_NOTE`] on stderr says so), counters at the end.
pub fn run_mocap(args: MocapListenArgs) -> anyhow::Result<ExitCode> {
    if let Some(path) = &args.file {
        return decode_mocap_file(path, &args.stop);
    }
    let stop = Stop::new(&args.stop)?;
    let socket = match args.multicast {
        Some(group) => udp::bind_multicast(group, args.listen.port(), args.interface)
            .with_context(|| format!("joining {group} on {}", args.interface))?,
        None => udp::bind_unicast(args.listen)
            .with_context(|| format!("binding UDP {}", args.listen))?,
    };
    let mut rows = MocapRows::start()?;
    let mut buf = vec![0u8; udp::MAX_DATAGRAM];
    while !stop.done(rows.tracker.counters().accepted) {
        let Some((n, from)) = udp::recv_until(&socket, &mut buf, stop.next_wait())? else {
            continue;
        };
        rows.datagram(&buf[..n], &from.to_string())?;
    }
    rows.finish()
}

/// `rig link mocap --file F.pcap`: the same rows from a capture, to its end or `--count`.
fn decode_mocap_file(path: &std::path::Path, stop: &StopArgs) -> anyhow::Result<ExitCode> {
    let bytes =
        std::fs::read(path).map_err(|e| super::bad_input(format!("{}: {e}", path.display())))?;
    let records = rig::devices::capture::read_pcap(&bytes)
        .map_err(|e| super::bad_input(format!("{}: {e}", path.display())))?;
    let mut rows = MocapRows::start()?;
    for (i, r) in records.iter().enumerate() {
        if stop
            .count
            .is_some_and(|n| rows.tracker.counters().accepted >= n)
        {
            break;
        }
        rows.datagram(r.data, &format!("{} record {}", path.display(), i + 1))?;
    }
    rows.finish()
}

/// The CSV rows of `rig link mocap` and its counters.
struct MocapRows {
    out: Out,
    tracker: datagram::SequenceTracker,
    extra: MocapCounters,
}

impl MocapRows {
    fn start() -> anyhow::Result<MocapRows> {
        note!("{MOCAP_FRAME_NOTE}");
        let mut out = Out::new();
        writeln!(
            out,
            "frame_number,timestamp_s,id,x_m,y_m,z_m,qx,qy,qz,qw,mean_error_m,tracking_valid"
        )?;
        Ok(MocapRows {
            out,
            tracker: datagram::SequenceTracker::new(),
            extra: MocapCounters::default(),
        })
    }

    /// One datagram from `from`: a row per rigid body of a new frame.
    fn datagram(&mut self, bytes: &[u8], from: &str) -> anyhow::Result<()> {
        let frame = match natnet::decode(bytes) {
            Ok(f) => f,
            Err(natnet::NatNetError::NotFrame(_)) => {
                self.extra.other_messages += 1;
                return Ok(());
            }
            Err(e) => {
                self.extra.malformed += 1;
                tracing::warn!("NatNet datagram from {from} dropped: {e}");
                return Ok(());
            }
        };
        if self.tracker.track(frame.frame_number as u32) == datagram::Arrival::Duplicate {
            return Ok(());
        }
        let out = &mut self.out;
        for rb in &frame.rigid_bodies {
            let [x, y, z] = rb.position_m;
            let [qx, qy, qz, qw] = rb.orientation_xyzw;
            writeln!(
                out,
                "{},{},{},{x},{y},{z},{qx},{qy},{qz},{qw},{},{}",
                frame.frame_number,
                frame.timestamp_s,
                rb.id,
                rb.mean_error_m,
                u8::from(rb.tracking_valid)
            )?;
        }
        Ok(())
    }

    fn finish(self) -> anyhow::Result<ExitCode> {
        let MocapRows {
            out,
            tracker,
            extra,
        } = self;
        out.finish()?;
        let c = tracker.counters();
        note!(
            "mocap counters: frames {} lost {} gaps {} duplicates {} reordered {} restarts {} \
         malformed {} other_messages {}",
            c.accepted,
            c.lost,
            c.gaps,
            c.duplicates,
            c.reordered,
            c.restarts,
            extra.malformed,
            extra.other_messages
        );
        Ok(ExitCode::from(exit::OK))
    }
}

//! `rig link can --slcan PORT | --socketcan IFACE scan | status NODE`: CANopen bus diagnostics.
//!
//! * `scan`: NMT-less discovery. An SDO read of 0x1000 (device type) goes to every node id
//!   1..=127 at once; the command then listens for `--listen-ms` to SDO answers and heartbeats
//!   and prints one line per node heard. Nothing is started or stopped. Exit 1 when no node
//!   answered.
//! * `status NODE`: SDO reads of 0x1000 device type, 0x1017 heartbeat time, 0x6041 statusword
//!   (decoded into the CiA 402 state), 0x6061 mode display, 0x6502 supported modes, 0x603F error
//!   code, 0x1001 error register, the strings 0x1008 device name, 0x1009 hardware version and
//!   0x100A software version (segmented SDO when longer than 4 bytes) and the identity 0x1018:01..04
//!   (vendor, product, revision, serial), each with `--timeout-ms` per answer. An abort (a missing
//!   object, say) is printed with its CiA 301 name. Exit 1 when the node does not answer the
//!   statusword read.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use canopen::NodeId;
use canopen::cia402::{Cia402State, mode_name, statusword};
use canopen::master::{SdoError, SdoValue};
use canopen::objects::{self, Index};
use rig::link::can::driver::{FoundNode, scan, sdo_read_blocking};
use rig::link::can::{CanBus, SlcanBus, SocketCanBus};

use super::out::{Out, StdoutError};
use super::{bad_input, exit};

/// Arguments of `rig link can`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("bus").required(true).args(["slcan", "socketcan", "file"])))]
pub struct CanArgs {
    /// An SLCAN (Lawicel) adapter's serial port, e.g. /dev/ttyACM0.
    #[arg(long, value_name = "PORT")]
    pub slcan: Option<String>,
    /// A SocketCAN interface, e.g. can0.
    #[arg(long, value_name = "IFACE")]
    pub socketcan: Option<String>,
    /// A `candump -l` log (a hw run's `can.log`), for `decode`.
    #[arg(long, value_name = "FILE.log")]
    pub file: Option<std::path::PathBuf>,
    /// CAN bitrate in bit/s for SLCAN (SocketCAN interfaces are configured with `ip link`).
    #[arg(long, default_value_t = 500_000)]
    pub bitrate: u32,
    /// SDO timeout in `status` (ms), per answer (each segment of a long value restarts it).
    #[arg(long, default_value_t = 200)]
    pub timeout_ms: u64,
    /// How long `scan` listens for answers and heartbeats (ms).
    #[arg(long, default_value_t = 1500)]
    pub listen_ms: u64,
    /// What to do.
    #[command(subcommand)]
    pub action: CanAction,
}

/// The diagnostic to run.
#[derive(Debug, clap::Subcommand)]
pub enum CanAction {
    /// Find nodes: SDO read of 0x1000 to ids 1..=127, and heartbeats.
    Scan,
    /// Read and decode a node's statusword, mode and error objects.
    Status {
        /// Node id 1..=127.
        node: u8,
    },
    /// Print every frame of a `candump -l` log (--file) with its CANopen function and node.
    Decode,
}

/// Runs a CAN diagnostic.
pub fn run(args: CanArgs) -> anyhow::Result<ExitCode> {
    match (&args.file, &args.action) {
        (Some(path), CanAction::Decode) => return decode_file(path),
        (Some(_), _) => return Err(bad_input("--file FILE.log works with `decode` only")),
        (None, CanAction::Decode) => {
            return Err(bad_input(
                "`decode` reads a candump log: give --file FILE.log",
            ));
        }
        (None, _) => {}
    }
    let node = match args.action {
        CanAction::Status { node } => Some(NodeId::new(node).map_err(bad_input)?),
        CanAction::Scan | CanAction::Decode => None,
    };
    if let Some(port) = &args.slcan {
        let bus = SlcanBus::open(port, args.bitrate).map_err(|e| match e {
            rig::link::can::slcan_bus::SlcanBusError::UnsupportedBitrate(_) => bad_input(e),
            e => anyhow::Error::new(e),
        })?;
        return run_on(bus, &args, node);
    }
    let iface = args.socketcan.as_deref().unwrap_or_default();
    let bus = SocketCanBus::open(iface).context("opening the CAN interface")?;
    run_on(bus, &args, node)
}

/// `rig link can --file F decode`: one CSV row per frame of a `candump -l` log
/// (`t_s,interface,id,function,node,data`); a malformed line is bad input naming file and line.
fn decode_file(path: &std::path::Path) -> anyhow::Result<ExitCode> {
    use rig::devices::capture::{canopen_function, parse_candump};
    let text =
        std::fs::read_to_string(path).map_err(|e| bad_input(format!("{}: {e}", path.display())))?;
    let mut out = Out::new();
    writeln!(out, "t_s,interface,id,function,node,data")?;
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let l = parse_candump(line)
            .map_err(|e| bad_input(format!("{}:{}: {e}", path.display(), i + 1)))?;
        let id = l.frame.id();
        let (function, node) = canopen_function(id);
        let data: String = if l.frame.is_remote() {
            format!("R{}", l.frame.dlc())
        } else {
            l.frame.data().iter().map(|b| format!("{b:02X}")).collect()
        };
        writeln!(
            out,
            "{:.6},{},{:X},{function},{},{data}",
            l.t_s,
            l.interface,
            id.raw(),
            node.map_or(String::new(), |n| n.to_string())
        )?;
    }
    out.finish()?;
    Ok(ExitCode::from(exit::OK))
}

fn run_on<B: CanBus>(
    mut bus: B,
    args: &CanArgs,
    status_node: Option<NodeId>,
) -> anyhow::Result<ExitCode> {
    // `status_node` is the checked node of `status`; None is `scan`.
    match status_node {
        None => {
            let found = scan(&mut bus, Duration::from_millis(args.listen_ms))?;
            let mut out = Out::new();
            for f in &found {
                writeln!(out, "{}", describe_found(f))?;
            }
            if found.is_empty() {
                writeln!(out, "no node answered within {} ms", args.listen_ms)?;
                out.finish()?;
                return Ok(ExitCode::from(exit::CHECK_FAILED));
            }
            out.finish()?;
            Ok(ExitCode::from(exit::OK))
        }
        Some(node) => status(&mut bus, node, Duration::from_millis(args.timeout_ms)),
    }
}

fn describe_found(f: &FoundNode) -> String {
    let device = match f.device_type {
        Some(Ok(v)) => format!("device_type=0x{v:08X} (profile {})", v & 0xFFFF),
        Some(Err(e)) => format!("device_type: {e}"),
        None => "device_type: no SDO answer".to_owned(),
    };
    let hb = match f.heartbeat {
        Some(s) => format!("heartbeat={s:?}"),
        None => "heartbeat: none heard".to_owned(),
    };
    format!("node {:3}  {device}  {hb}", f.node)
}

fn status<B: CanBus>(bus: &mut B, node: NodeId, timeout: Duration) -> anyhow::Result<ExitCode> {
    let mut read_sub = |index: Index, sub: u8| sdo_read_blocking(bus, node, index, sub, timeout);
    let mut read = |index: Index| read_sub(index, 0);
    let mut out = Out::new();
    let sw = read(objects::STATUSWORD)?;
    if sw == Err(SdoError::Timeout) {
        writeln!(
            out,
            "node {node} did not answer an SDO read of 0x{:04X} within {} ms",
            objects::STATUSWORD,
            timeout.as_millis()
        )?;
        out.finish()?;
        return Ok(ExitCode::from(exit::CHECK_FAILED));
    }
    writeln!(out, "node {node}")?;
    show(
        &mut out,
        &label("statusword", objects::STATUSWORD),
        &sw,
        &|v| {
            let w = v.as_u32() as u16;
            let mut flags = Vec::new();
            for (bit, name) in [
                (statusword::VOLTAGE_ENABLED, "voltage_enabled"),
                (statusword::WARNING, "warning"),
                (statusword::REMOTE, "remote"),
                (statusword::TARGET_REACHED, "target_reached"),
                (statusword::INTERNAL_LIMIT, "internal_limit"),
            ] {
                if w & bit != 0 {
                    flags.push(name);
                }
            }
            format!(
                "0x{w:04X} {} [{}]",
                Cia402State::from_statusword(w).name(),
                flags.join(" ")
            )
        },
    )?;
    let display = objects::MODES_OF_OPERATION_DISPLAY;
    let mode = read(display)?;
    show(&mut out, &label("mode display", display), &mode, &|v| {
        let m = v.as_i32() as i8;
        format!("{m} ({})", mode_name(m))
    })?;
    let supported = objects::SUPPORTED_DRIVE_MODES;
    show(
        &mut out,
        &label("supported modes", supported),
        &read(supported)?,
        &|v| {
            let bits = v.as_u32();
            let names: Vec<&str> = [
                (0, 1),
                (1, 2),
                (2, 3),
                (3, 4),
                (5, 6),
                (6, 7),
                (7, 8),
                (8, 9),
                (9, 10),
            ]
            .iter()
            .filter(|(bit, _)| bits & (1 << bit) != 0)
            .map(|(_, code)| mode_name(*code))
            .collect();
            format!("0x{bits:08X} ({})", names.join(", "))
        },
    )?;
    let code = objects::ERROR_CODE;
    show(&mut out, &label("error code", code), &read(code)?, &|v| {
        format!("0x{:04X}", v.as_u32())
    })?;
    let register = objects::ERROR_REGISTER;
    show(
        &mut out,
        &label("error register", register),
        &read(register)?,
        &|v| format!("0x{:02X}", v.as_u32()),
    )?;
    let device_type = objects::DEVICE_TYPE;
    show(
        &mut out,
        &label("device type", device_type),
        &read(device_type)?,
        &|v| format!("0x{:08X}", v.as_u32()),
    )?;
    let heartbeat = objects::PRODUCER_HEARTBEAT_TIME;
    show(
        &mut out,
        &label("heartbeat time", heartbeat),
        &read(heartbeat)?,
        &|v| format!("{} ms", v.as_u32()),
    )?;
    for (name, index) in [
        ("device name", objects::DEVICE_NAME),
        ("hw version", objects::HARDWARE_VERSION),
        ("sw version", objects::SOFTWARE_VERSION),
    ] {
        show(&mut out, &label(name, index), &read(index)?, &text)?;
    }
    for (sub, name) in [
        (1, "vendor"),
        (2, "product"),
        (3, "revision"),
        (4, "serial"),
    ] {
        let name = format!("{}:{sub:02X}", label(name, objects::IDENTITY));
        show(&mut out, &name, &read_sub(objects::IDENTITY, sub)?, &|v| {
            format!("0x{:08X}", v.as_u32())
        })?;
    }
    out.finish()?;
    Ok(ExitCode::from(exit::OK))
}

/// An object's name in `rig link can status`: `statusword 0x6041`.
fn label(name: &str, index: Index) -> String {
    format!("{name} 0x{index:04X}")
}

/// One line of `rig link can status`: the object's name and its value or the SDO error.
fn show(
    out: &mut Out,
    name: &str,
    r: &Result<SdoValue, SdoError>,
    fmt: &dyn Fn(SdoValue) -> String,
) -> Result<(), StdoutError> {
    match r {
        Ok(v) => writeln!(out, "{name:<22} {}", fmt(*v)),
        Err(e) => writeln!(out, "{name:<22} {e}"),
    }
}

/// A VISIBLE_STRING value, quoted, with control characters escaped.
fn text(v: SdoValue) -> String {
    format!("{:?}", v.to_text())
}

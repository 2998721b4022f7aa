//! Standard output closed (`| head -1`, a reader that exits) or full (`> /dev/full`), and a
//! closed standard error: no command panics (exit 101). A closed standard output ends the command
//! quietly with exit 5, a full one with exit 5 and a message; `rig run` and `rig summarize` still
//! write every result file first. Also `rig link gnss --file` with `--count` and `--duration`.

mod common;

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

/// Held while a child starts and while a pipe end is closed. A child forked by another test
/// thread holds a copy of every pipe end until it execs, so a write into a pipe whose read end
/// the test closed could still succeed. `Command::spawn` returns only after the exec: with
/// starts and closes under one lock, no copy is in flight when a pipe end is closed.
static SPAWN: Mutex<()> = Mutex::new(());

/// The write end of a pipe whose read end is already closed: every write fails with EPIPE.
fn closed_pipe() -> Stdio {
    use std::os::fd::{FromRawFd, OwnedFd};
    let _one = SPAWN.lock().unwrap_or_else(PoisonError::into_inner);
    let mut fds = [0 as libc::c_int; 2];
    // SAFETY: `fds` has room for the two descriptors pipe2 writes.
    assert_eq!(unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) }, 0);
    // SAFETY: both descriptors are fresh and owned by nothing else.
    let (reader, writer) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    drop(reader);
    writer.into()
}

/// Starts `cmd` (see [`SPAWN`]).
fn start(cmd: &mut Command) -> Child {
    let _one = SPAWN.lock().unwrap_or_else(PoisonError::into_inner);
    cmd.spawn().expect("the command starts")
}

/// Closes a pipe end (see [`SPAWN`]).
fn close<T>(end: T) {
    let _one = SPAWN.lock().unwrap_or_else(PoisonError::into_inner);
    drop(end);
}

/// `rig ARGS` from the repository root.
fn rig_cmd(args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_rig"));
    cmd.args(args).current_dir(common::repo_root());
    cmd
}

/// `rig ARGS` with stdout and stderr piped.
fn spawn(args: &[&str]) -> Child {
    start(rig_cmd(args).stdout(Stdio::piped()).stderr(Stdio::piped()))
}

/// `rig ARGS`, its stdout and stderr read to the end.
fn rig(args: &[&str]) -> Output {
    spawn(args).wait_with_output().unwrap()
}

/// `rig ARGS` with stdout a pipe whose read end is closed before it starts.
fn closed_stdout(args: &[&str]) -> Output {
    start(rig_cmd(args).stdout(closed_pipe()).stderr(Stdio::piped()))
        .wait_with_output()
        .unwrap()
}

/// `rig ARGS | head -1`: one line read, then the pipe closed. Returns the line too.
fn head_1(args: &[&str]) -> (String, Output) {
    let mut child = spawn(args);
    let mut line = String::new();
    let mut reader = std::io::BufReader::new(child.stdout.take().unwrap());
    reader.read_line(&mut line).unwrap();
    close(reader);
    (line, child.wait_with_output().unwrap())
}

/// `rig ARGS > /dev/full`.
fn full_stdout(args: &[&str]) -> Output {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    start(rig_cmd(args).stdout(full).stderr(Stdio::piped()))
        .wait_with_output()
        .unwrap()
}

/// `rig ARGS` with stdout discarded and stderr a pipe whose read end is closed.
fn closed_stderr(args: &[&str]) -> Output {
    start(rig_cmd(args).stdout(Stdio::null()).stderr(closed_pipe()))
        .wait_with_output()
        .unwrap()
}

fn assert_no_panic(what: &str, out: &Output) {
    let stderr = common::stderr(out);
    assert_ne!(out.status.code(), Some(101), "{what}: panicked: {stderr}");
    assert!(!stderr.contains("panicked"), "{what}: {stderr}");
}

/// Exit 5 and no error message: a closed pipe is the reader's choice.
fn assert_quiet_5(what: &str, out: &Output) {
    assert_no_panic(what, out);
    let stderr = common::stderr(out);
    assert_eq!(out.status.code(), Some(5), "{what}: {stderr}");
    assert!(
        !stderr.contains("error"),
        "{what}: quiet on EPIPE: {stderr}"
    );
}

/// Exit 5 with the reason.
fn assert_full_5(what: &str, out: &Output) {
    assert_no_panic(what, out);
    let stderr = common::stderr(out);
    assert_eq!(out.status.code(), Some(5), "{what}: {stderr}");
    assert!(
        stderr.contains("error: writing to standard output")
            && stderr.contains("No space left on device"),
        "{what}: {stderr}"
    );
}

/// Commands that print and need nothing but the stored profiles.
const PRINTERS: &[&[&str]] = &[
    &["profile", "show", "profiles/waves/heave-only.csv"],
    &["profile", "check", "profiles/waves/heave-only.csv"],
    &["profile", "check", "profiles/waves/hpr-1.csv"],
    &["ik", "--heave", "0.3", "--pitch", "5", "--roll", "-4"],
    &[
        "ik", "--heave", "0.3", "--pitch", "5", "--roll", "-4", "--json",
    ],
    &["fk", "--sliders", "1.2,1.3,1.1"],
    &["fk", "--sliders", "1.2,1.3,1.1", "--json"],
];

#[test]
fn printing_commands_end_quietly_with_exit_5_on_a_closed_stdout() {
    for args in PRINTERS {
        let what = args.join(" ");
        // They do print (exit 0) on an open stdout.
        let open = rig(args);
        assert_eq!(
            open.status.code(),
            Some(0),
            "{what}: {}",
            common::stderr(&open)
        );
        assert!(!open.stdout.is_empty(), "{what}");
        assert_quiet_5(&what, &closed_stdout(args));
    }
}

#[test]
fn printing_commands_exit_5_with_a_message_on_a_full_stdout() {
    for args in PRINTERS {
        assert_full_5(&args.join(" "), &full_stdout(args));
    }
}

#[test]
fn profile_show_writes_its_plot_even_when_stdout_is_closed() {
    let dir = common::scratch("cli_stdout_plot");
    let plot = dir.join("p.svg");
    let args = [
        "profile",
        "show",
        "profiles/waves/heave-only.csv",
        "--plot",
        plot.to_str().unwrap(),
    ];
    assert_quiet_5("profile show --plot", &closed_stdout(&args));
    assert!(plot.is_file());
}

#[test]
fn a_closed_stderr_does_not_panic() {
    // The error message itself cannot be written; the exit code still says bad input.
    let out = closed_stderr(&["profile", "show", "no/such/profile.csv"]);
    assert_no_panic("profile show missing", &out);
    assert_eq!(out.status.code(), Some(2));
    // An unreachable pose: its reason goes to stderr, the answer is still "no".
    let out = closed_stderr(&["ik", "--heave", "9", "--pitch", "0", "--roll", "0"]);
    assert_no_panic("ik unreachable", &out);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn a_closed_stderr_loses_the_logs_and_nothing_else() {
    // `rig tether solve` logs its count through tracing (info) and prints nothing else.
    let dir = common::scratch("cli_stdout_tether");
    let input = dir.join("in.csv");
    let output = dir.join("out.csv");
    std::fs::write(
        &input,
        "dr_m,dz_m,length_m,weight_n_per_m,ea_n\n2.3,5,5.6,0.4,1e5\n",
    )
    .unwrap();
    let out = closed_stderr(&[
        "tether",
        "solve",
        "--input",
        input.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ]);
    assert_no_panic("tether solve", &out);
    assert_eq!(out.status.code(), Some(0));
    assert!(output.is_file());
}

/// A 3-run campaign on the stored heave-only profile, `duration_s` seconds each, in `dir`.
fn small_campaign(dir: &Path, duration_s: f64) -> PathBuf {
    let root = common::repo_root();
    for (name, controller, feedback) in [
        ("cat", "catenary", "mocap"),
        ("taut", "taut", "mocap"),
        ("kf", "catenary", "mocap-derated-kf"),
    ] {
        let text = format!(
            "name = \"{name}\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"{controller}\"\n\
             feedback = \"{feedback}\"\nseed = 42\n",
            root.join("profiles/waves/heave-only.csv").display(),
            root.join("profiles/rig.toml").display(),
        );
        std::fs::write(dir.join(format!("{name}.toml")), text).unwrap();
    }
    let campaign = dir.join("c.toml");
    std::fs::write(
        &campaign,
        format!(
            "[campaign]\nname = \"trio\"\nexperiments = [\"cat.toml\", \"taut.toml\", \
             \"kf.toml\"]\nduration_s = {duration_s}\n"
        ),
    )
    .unwrap();
    campaign
}

/// Every run of the campaign folder has its summary, and the campaign its comparison.
fn assert_campaign_complete(campaign_dir: &Path) {
    for run in ["cat", "taut", "kf"] {
        let p = campaign_dir.join(run);
        assert!(
            p.join("samples.csv").is_file() && p.join("summary.json").is_file(),
            "{}",
            p.display()
        );
    }
    assert!(
        campaign_dir.join("comparison.json").is_file()
            && campaign_dir.join("comparison.md").is_file()
    );
}

#[test]
fn a_campaign_piped_into_head_finishes_every_run_and_the_comparison() {
    let dir = common::scratch("cli_stdout_campaign");
    let campaign = small_campaign(&dir, 10.0);
    let out_dir = dir.join("results");
    let (line, out) = head_1(&[
        "run",
        campaign.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(line.starts_with("results: "), "{line}");
    assert_quiet_5("rig run campaign | head -1", &out);
    let campaign_dir = common::only_subfolder(&out_dir);
    assert_campaign_complete(&campaign_dir);

    // `rig summarize` of the campaign with its stdout closed redoes every file all the same.
    for run in ["cat", "taut", "kf"] {
        std::fs::remove_file(campaign_dir.join(run).join("summary.json")).unwrap();
    }
    std::fs::remove_file(campaign_dir.join("comparison.json")).unwrap();
    let out = closed_stdout(&["summarize", campaign_dir.to_str().unwrap(), "--no-plots"]);
    assert_quiet_5("rig summarize campaign, stdout closed", &out);
    assert_campaign_complete(&campaign_dir);

    let out = full_stdout(&["summarize", campaign_dir.to_str().unwrap(), "--no-plots"]);
    assert_full_5("rig summarize campaign > /dev/full", &out);
}

#[test]
fn a_run_into_a_full_stdout_writes_its_results_and_exits_5() {
    let dir = common::scratch("cli_stdout_full_run");
    let campaign = small_campaign(&dir, 5.0);
    let out_dir = dir.join("results");
    let out = full_stdout(&[
        "run",
        campaign.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_full_5("rig run campaign > /dev/full", &out);
    assert_campaign_complete(&common::only_subfolder(&out_dir));
}

#[test]
fn a_run_with_a_closed_stderr_does_not_panic() {
    // Not quiet: tracing logs at info level to the closed stderr.
    let dir = common::scratch("cli_stdout_closed_stderr");
    let campaign = small_campaign(&dir, 5.0);
    let out_dir = dir.join("results");
    let out = closed_stderr(&[
        "run",
        campaign.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_no_panic("rig run, stderr closed", &out);
    assert_eq!(out.status.code(), Some(0));
    assert_campaign_complete(&common::only_subfolder(&out_dir));
}

/// Runs `rig tune` into a closed and a full stdout: the tuned file is written first.
#[test]
fn tune_ends_with_exit_5_on_a_closed_or_full_stdout() {
    let dir = common::scratch("cli_stdout_tune");
    let campaign = small_campaign(&dir, 5.0);
    let out_dir = dir.join("results");
    let run = rig(&[
        "run",
        campaign.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(run.status.code(), Some(0), "{}", common::stderr(&run));
    let run_dir = common::only_subfolder(&out_dir).join("kf");
    let tuned = dir.join("tuned.toml");
    let args = [
        "tune",
        run_dir.to_str().unwrap(),
        "--max-passes",
        "1",
        "--out",
        tuned.to_str().unwrap(),
    ];
    assert_quiet_5("tune, stdout closed", &closed_stdout(&args));
    assert!(tuned.is_file());
    assert_full_5("tune > /dev/full", &full_stdout(&args));
}

#[test]
fn link_listeners_end_quietly_with_exit_5_on_a_closed_stdout() {
    let ubx = common::fixtures().join("relposned_clean.ubx");
    let ubx = ubx.to_str().unwrap();
    assert_quiet_5(
        "link gnss --file",
        &closed_stdout(&["link", "gnss", "--file", ubx]),
    );
    assert_full_5(
        "link gnss --file --csv",
        &full_stdout(&["link", "gnss", "--file", ubx, "--csv"]),
    );
    // The surrogate listener prints its CSV header first.
    let args = [
        "link",
        "surrogate",
        "--listen",
        "127.0.0.1:0",
        "--duration",
        "5",
    ];
    assert_quiet_5("link surrogate", &closed_stdout(&args));
    assert_full_5("link surrogate", &full_stdout(&args));
}

#[test]
fn link_can_scan_ends_quietly_with_exit_5_on_a_closed_stdout() {
    use serialport::SerialPort as _;
    // An SLCAN adapter (a pseudo-terminal) on a bus where no node answers: "no node answered".
    let (_master, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    let name = slave.name().expect("the slave's device path");
    let args = [
        "link",
        "can",
        "--slcan",
        &name,
        "--listen-ms",
        "100",
        "scan",
    ];
    let open = rig(&args);
    assert_eq!(open.status.code(), Some(1), "{}", common::stderr(&open));
    assert!(common::stdout(&open).contains("no node answered"));
    assert_quiet_5("link can scan", &closed_stdout(&args));
}

#[test]
fn the_plant_process_with_a_closed_stderr_does_not_panic() {
    let dir = common::scratch("cli_stdout_plant");
    let devices = dir.join("devices.toml");
    let out = closed_stderr(&[
        "plant",
        "--devices-out",
        devices.to_str().unwrap(),
        "--duration",
        "1",
        "--no-can",
    ]);
    assert_no_panic("plant, stderr closed", &out);
    assert_eq!(out.status.code(), Some(0));
}

/// The fixture's number of NAV-RELPOSNED fixes (one per CSV row).
fn fixture_fixes(name: &str) -> usize {
    let csv = std::fs::read_to_string(common::fixtures().join(format!("{name}.csv"))).unwrap();
    csv.lines().filter(|l| !l.starts_with('#')).count() - 1
}

#[test]
fn gnss_file_honours_count_and_duration() {
    let ubx = common::fixtures().join("relposned_clean.ubx");
    let ubx = ubx.to_str().unwrap();
    assert!(fixture_fixes("relposned_clean") > 3);
    let out = rig(&["link", "gnss", "--file", ubx, "--count", "3"]);
    assert_eq!(out.status.code(), Some(0), "{}", common::stderr(&out));
    assert_eq!(common::stdout(&out).lines().count(), 3);
    let out = rig(&["link", "gnss", "--file", ubx, "--csv", "--count", "3"]);
    assert_eq!(common::stdout(&out).lines().count(), 4, "header + 3 rows");
    // --duration 0: the time is up before the first read.
    let out = rig(&["link", "gnss", "--file", ubx, "--duration", "0"]);
    assert_eq!(out.status.code(), Some(0), "{}", common::stderr(&out));
    assert_eq!(common::stdout(&out), "");
    // Without them, the whole file.
    let out = rig(&["link", "gnss", "--file", ubx]);
    assert_eq!(
        common::stdout(&out).lines().count(),
        fixture_fixes("relposned_clean")
    );
}

/// Waits for `child` at most `limit`; kills it and fails when it is still running.
fn wait_at_most(mut child: Child, limit: Duration, what: &str) -> (Duration, Output) {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    (t0.elapsed(), child.wait_with_output().unwrap())
}

#[test]
fn gnss_on_a_silent_fifo_stops_after_duration() {
    use std::os::unix::fs::OpenOptionsExt;
    let dir = common::scratch("cli_stdout_fifo");
    let fifo = dir.join("gnss.fifo");
    let status = start(Command::new("mkfifo").arg(&fifo)).wait().unwrap();
    assert!(status.success());
    let fifo_s = fifo.to_str().unwrap();
    let args = ["link", "gnss", "--file", fifo_s, "--duration", "1"];

    // No writer at all: the open itself would block.
    let (took, out) = wait_at_most(spawn(&args), Duration::from_secs(10), "no writer");
    assert_eq!(out.status.code(), Some(0), "{}", common::stderr(&out));
    assert!(took < Duration::from_secs(4), "{took:?}");

    // A writer that opens the FIFO and never writes nor closes it.
    let child = spawn(&args);
    let t0 = Instant::now();
    let writer = loop {
        // Non-blocking: fails (ENXIO) until rig has opened the reading end.
        match std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(&fifo)
        {
            Ok(w) => break Some(w),
            Err(_) if t0.elapsed() < Duration::from_secs(3) => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(_) => break None,
        }
    };
    assert!(writer.is_some(), "rig never opened the FIFO");
    let (took, out) = wait_at_most(child, Duration::from_secs(10), "silent writer");
    assert_eq!(out.status.code(), Some(0), "{}", common::stderr(&out));
    assert!(took < Duration::from_secs(4), "{took:?}");
}

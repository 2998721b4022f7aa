//! `rig replay` end to end: every run records `replay.mcap`; replaying it with the run's own
//! configuration writes a `samples.csv` equal to the original byte for byte (sim runs of every
//! kind, a run stopped by SIGINT, a hw run against `rig plant`); overrides answer "what would
//! this controller have done" beside the original; bad folders and damaged recordings are bad
//! input; the file is valid MCAP for an independent reader (Python `mcap`).

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

fn experiment(dir: &Path, name: &str, controller: &str, feedback: &str, extra: &str) -> PathBuf {
    let root = common::repo_root();
    let text = format!(
        "name = \"{name}\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"{controller}\"\n\
         feedback = \"{feedback}\"\nseed = 42\n{extra}",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display(),
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// `rig run FILE --out DIR --quiet`: (exit code, the run folder).
fn run_sim(file: &Path, out: &Path) -> (Option<i32>, PathBuf) {
    let o = common::rig(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    (o.status.code(), common::only_subfolder(out))
}

fn replay(args: &[&str]) -> Output {
    let mut all = vec!["replay"];
    all.extend_from_slice(args);
    common::rig(&all)
}

/// Replays `run_dir` into `out` with `extra` and returns (exit code, the replay's folder).
fn replay_into(run_dir: &Path, out: &Path, extra: &[&str]) -> (Option<i32>, PathBuf, Output) {
    let mut args = vec![run_dir.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = replay(&args);
    let dir = std::fs::read_dir(out)
        .map(|d| {
            d.map(|e| e.unwrap().path())
                .find(|p| p.join("provenance.json").is_file())
        })
        .ok()
        .flatten();
    let dir = dir.unwrap_or_else(|| {
        panic!(
            "no replay folder: {}\n{}",
            common::stdout(&o),
            common::stderr(&o)
        )
    });
    (o.status.code(), dir, o)
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The first line where two samples.csv differ, for a readable failure.
fn first_difference(a: &[u8], b: &[u8]) -> String {
    let (a, b) = (String::from_utf8_lossy(a), String::from_utf8_lossy(b));
    for (i, (x, y)) in a.lines().zip(b.lines()).enumerate() {
        if x != y {
            return format!("line {}:\n  run:    {x}\n  replay: {y}", i + 1);
        }
    }
    format!("{} lines against {}", a.lines().count(), b.lines().count())
}

/// Replays `run_dir` with its own configuration and asserts samples.csv is byte-equal; returns
/// the replay's folder.
fn assert_byte_exact(run_dir: &Path, out: &Path, want_code: Option<i32>) -> PathBuf {
    let (code, dir, o) = replay_into(run_dir, out, &[]);
    assert_eq!(
        code,
        want_code,
        "{}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
    let (a, b) = (
        read(&run_dir.join("samples.csv")),
        read(&dir.join("samples.csv")),
    );
    assert!(a == b, "samples.csv differs: {}", first_difference(&a, &b));
    let provenance = String::from_utf8(read(&dir.join("provenance.json"))).unwrap();
    assert!(provenance.contains("\"replay\": true"), "{provenance}");
    assert!(provenance.contains("\"replay_of\""), "{provenance}");
    let summary = String::from_utf8(read(&dir.join("summary.md"))).unwrap();
    assert!(summary.contains("Open-loop replay"), "{summary}");
    dir
}

#[test]
fn sim_runs_replay_byte_for_byte() {
    let dir = common::scratch("cli_replay_sim");
    let cases = [
        (
            "catenary",
            "catenary",
            "mocap",
            "duration_s = 20.0\n",
            Some(0),
        ),
        ("taut", "taut", "mocap", "duration_s = 20.0\n", Some(0)),
        (
            "kf-faults",
            "catenary",
            "mocap-derated-kf",
            "duration_s = 20.0\n[[faults]]\nat_s = 5.0\nkind = \"sensor-dropout\"\nsensor = \"imu1\"\nduration_s = 1.0\n\
             [[faults]]\nat_s = 8.0\nkind = \"dgps-burst\"\nduration_s = 2.0\n",
            Some(0),
        ),
        (
            "fault-stop",
            "catenary",
            "mocap",
            "duration_s = 20.0\n[[faults]]\nat_s = 8.0\nkind = \"spool-drive\"\n",
            Some(3),
        ),
    ];
    for (name, controller, feedback, extra, code) in cases {
        let file = experiment(&dir, name, controller, feedback, extra);
        let out = dir.join(format!("{name}-run"));
        let (run_code, run_dir) = run_sim(&file, &out);
        assert_eq!(run_code, code, "{name}");
        assert!(run_dir.join("replay.mcap").is_file(), "{name}: recorded");
        let replay_dir = assert_byte_exact(&run_dir, &dir.join(format!("{name}-replay")), code);
        // The events too, but for the start event's run name.
        let events = |dir: &Path| -> Vec<u8> {
            let text = String::from_utf8(read(&dir.join("events.csv"))).unwrap();
            text.lines()
                .filter(|l| !l.starts_with("0,start,"))
                .flat_map(|l| format!("{l}\n").into_bytes())
                .collect()
        };
        let (ea, eb) = (events(&run_dir), events(&replay_dir));
        assert!(
            ea == eb,
            "{name}: events.csv differs: {}",
            first_difference(&ea, &eb)
        );
    }
}

#[test]
fn a_run_stopped_by_sigint_replays_byte_for_byte() {
    let dir = common::scratch("cli_replay_sigint");
    let file = experiment(&dir, "long", "catenary", "mocap", "");
    let out = dir.join("run");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_rig"))
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .current_dir(common::repo_root())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !(out.exists() && std::fs::read_dir(&out).unwrap().next().is_some()) {
        assert!(
            std::time::Instant::now() < deadline,
            "the run never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    std::thread::sleep(std::time::Duration::from_millis(50));
    // SAFETY: kill(2) on our own child's pid with SIGINT.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
    let status = child.wait().unwrap();
    let run_dir = common::only_subfolder(&out);
    if status.code() == Some(0) {
        eprintln!("note: the run completed before SIGINT arrived; replaying the completed run");
        assert_byte_exact(&run_dir, &dir.join("replay"), Some(0));
        return;
    }
    assert_eq!(status.code(), Some(4));
    let replay_dir = assert_byte_exact(&run_dir, &dir.join("replay"), Some(4));
    let events = String::from_utf8(read(&replay_dir.join("events.csv"))).unwrap();
    assert!(events.contains(",signal,"), "{events}");
}

#[test]
fn an_override_is_compared_beside_the_original_as_open_loop() {
    let dir = common::scratch("cli_replay_override");
    let file = experiment(&dir, "base", "catenary", "mocap", "duration_s = 20.0\n");
    let (_, run_dir) = run_sim(&file, &dir.join("run"));
    let filter = dir.join("filter.toml");
    std::fs::write(&filter, "sigma_dgps = 0.5\n").unwrap();
    let (code, replay_dir, o) = replay_into(
        &run_dir,
        &dir.join("replay"),
        &[
            "--set",
            "catenary.gains[0].kp_v_per_m=100",
            "--filter",
            filter.to_str().unwrap(),
        ],
    );
    assert_eq!(code, Some(0), "{}", common::stderr(&o));
    let stdout = common::stdout(&o);
    assert!(
        stdout.contains("override: catenary.gains[0].kp_v_per_m = 100"),
        "{stdout}"
    );
    let (a, b) = (
        read(&run_dir.join("samples.csv")),
        read(&replay_dir.join("samples.csv")),
    );
    assert!(a != b, "a different kp commands differently");
    // The readings are the run's: the measured length is the same, the commands are not.
    let column = |bytes: &[u8], name: &str| -> Vec<String> {
        let text = String::from_utf8_lossy(bytes).into_owned();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let i = header.iter().position(|h| *h == name).unwrap();
        lines
            .map(|l| l.split(',').nth(i).unwrap_or("").to_owned())
            .collect()
    };
    assert_eq!(column(&a, "length_m"), column(&b, "length_m"), "open loop");
    assert_ne!(column(&a, "kp"), column(&b, "kp"));
    let comparison = String::from_utf8(read(&replay_dir.join("comparison.md"))).unwrap();
    let source_name = run_dir.file_name().unwrap().to_string_lossy().into_owned();
    assert!(comparison.contains(&source_name), "{comparison}");
    let replay_name = replay_dir
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    assert!(comparison.contains(&replay_name), "{comparison}");
    let summary = String::from_utf8(read(&replay_dir.join("summary.md"))).unwrap();
    assert!(
        summary.contains("Open-loop replay")
            && summary.contains("catenary.gains[0].kp_v_per_m = 100"),
        "{summary}"
    );
    let provenance = String::from_utf8(read(&replay_dir.join("provenance.json"))).unwrap();
    assert!(
        provenance.contains("catenary.gains[0].kp_v_per_m = 100"),
        "{provenance}"
    );
    // --experiment: the taut controller on the same readings.
    let other = experiment(&dir, "other", "taut", "mocap", "");
    let (code, taut_dir, o) = replay_into(
        &run_dir,
        &dir.join("replay-taut"),
        &["--experiment", other.to_str().unwrap()],
    );
    assert_eq!(code, Some(0), "{}", common::stderr(&o));
    let samples = read(&taut_dir.join("samples.csv"));
    assert!(
        column(&samples, "kp").iter().all(String::is_empty),
        "taut logs no kp"
    );
}

/// Asserts `rig replay ARGS` exits 2 naming `names` and writes nothing into `out`.
fn expect_bad(args: &[&str], out: &Path, names: &[&str]) {
    let o = replay(args);
    let stderr = common::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
    for n in names {
        assert!(stderr.contains(n), "{args:?}: names {n}: {stderr}");
    }
    assert!(!out.exists(), "{args:?}: nothing written");
}

#[test]
fn bad_folders_recordings_and_overrides_are_bad_input() {
    let dir = common::scratch("cli_replay_bad");
    let file = experiment(&dir, "short", "catenary", "mocap", "duration_s = 5.0\n");
    let (_, run_dir) = run_sim(&file, &dir.join("run"));
    let out = dir.join("never");
    let o = out.to_str().unwrap();
    let missing = dir.join("no-such-run");
    expect_bad(
        &[missing.to_str().unwrap(), "--out", o],
        &out,
        &["no-such-run"],
    );
    let r = run_dir.to_str().unwrap();
    expect_bad(
        &[r, "--out", o, "--set", "catenary.kp=1"],
        &out,
        &["catenary.kp", "unknown key `kp`", "gains"],
    );
    expect_bad(
        &[r, "--out", o, "--set", "rates.tick_rate_hz=50"],
        &out,
        &["rates", "cannot change"],
    );
    expect_bad(
        &[r, "--out", o, "--set", "plant.seed=3"],
        &out,
        &["plant", "no plant"],
    );
    expect_bad(
        &[r, "--out", o, "--set", "catenary.max_voltage_v=-1"],
        &out,
        &["config.toml", "catenary"],
    );

    let recording = run_dir.join("replay.mcap");
    let good = read(&recording);
    let mut damaged: Vec<(String, Vec<u8>)> = vec![
        ("truncated".into(), good[..good.len() / 2].to_vec()),
        ("empty".into(), Vec::new()),
        ("not mcap".into(), b"t_s,heave_m\n0,0\n".to_vec()),
    ];
    let mut flipped = good.clone();
    let middle = flipped.len() / 2;
    for b in &mut flipped[middle..middle + 64] {
        *b ^= 0x5a;
    }
    damaged.push(("garbled".into(), flipped));
    for (what, bytes) in damaged {
        std::fs::write(&recording, &bytes).unwrap();
        let o = replay(&[r, "--out", out.to_str().unwrap()]);
        let stderr = common::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{what}: {stderr}");
        assert!(
            stderr.contains("replay.mcap"),
            "{what}: names the file: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{what}: {stderr}");
        assert!(!out.exists(), "{what}: nothing written");
    }
    std::fs::remove_file(&recording).unwrap();
    expect_bad(&[r, "--out", o], &out, &["replay.mcap", "missing"]);
}

#[test]
fn the_recording_is_valid_mcap_for_python_mcap() {
    if !common::require_peer("mcap", "the Python mcap reader") {
        return;
    }
    let dir = common::scratch("cli_replay_python");
    let file = experiment(&dir, "py", "catenary", "mocap", "duration_s = 5.0\n");
    let (_, run_dir) = run_sim(&file, &dir.join("run"));
    let script = r#"
import sys, struct
from mcap.reader import make_reader
counts = {}
ticks = []
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f)
    meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    assert meta["rig.run"]["format"] == "rig.replay.v1", meta
    attachments = [a.name for a in reader.iter_attachments()]
    assert attachments == ["profile"], attachments
    for schema, channel, message in reader.iter_messages():
        assert channel.message_encoding == "rig.replay.v1"
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic == "/rig/reel":
            tick, length = struct.unpack_from("<Qd", message.data)
            ticks.append((tick, length))
print(counts["/rig/tick"], counts["/rig/reel"], counts.get("/rig/truth", 0))
for tick, length in ticks:
    print(tick, repr(length))
"#;
    let o = std::process::Command::new("python3")
        .args(["-c", script, run_dir.join("replay.mcap").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let mut lines = text.lines();
    let counts: Vec<usize> = lines
        .next()
        .unwrap()
        .split(' ')
        .map(|c| c.parse().unwrap())
        .collect();
    let samples = String::from_utf8(read(&run_dir.join("samples.csv"))).unwrap();
    let rows: Vec<&str> = samples.lines().skip(1).collect();
    assert_eq!(
        counts,
        vec![rows.len(); 3],
        "one tick, reel and truth message per row"
    );
    // The reel's length as Python decodes it is samples.csv's length_m of the same tick.
    let header: Vec<&str> = samples.lines().next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == "length_m").unwrap();
    for (line, row) in lines.zip(&rows) {
        let (tick, length) = line.split_once(' ').unwrap();
        let cell: f64 = row.split(',').nth(i).unwrap().parse().unwrap();
        let length: f64 = length.parse().unwrap();
        assert!(
            (cell - length).abs() <= 1e-9 * length.abs().max(1.0),
            "tick {tick}: {cell} vs {length}"
        );
    }
}

#[test]
fn a_hil_run_against_rig_plant_replays_byte_for_byte() {
    let dir = common::scratch("cli_replay_hil");
    let devices = dir.join("devices.toml");
    let plant = common::start_plant(&["--duration", "40"], &devices);
    common::widen_watchdogs(&devices);
    let root = common::repo_root();
    let text = format!(
        "name = \"hil\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"catenary\"\n\
         feedback = \"mocap\"\nseed = 101\nduration_s = 5.0\n",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display()
    );
    let file = dir.join("hil.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("run");
    let run = common::run_hw(&file, &devices, &out, &["--quiet"]);
    drop(plant);
    let run_dir = common::completed_run_dir(&run, &out);
    let replay_dir = assert_byte_exact(&run_dir, &dir.join("replay"), Some(0));
    let provenance = String::from_utf8(read(&replay_dir.join("provenance.json"))).unwrap();
    assert!(provenance.contains("\"backend\": \"hw\""), "{provenance}");
    let config = String::from_utf8(read(&replay_dir.join("config.toml"))).unwrap();
    assert!(
        config.contains("[devices"),
        "the replay keeps the devices table: {config}"
    );
    wire_captures_decode_again(&run_dir);
}

/// A hw run's raw captures are read back by `rig link`: the dGPS bytes by `gnss --file`, the
/// NatNet datagrams by `mocap --file`, the CAN frames by `can --file … decode`.
fn wire_captures_decode_again(run_dir: &Path) {
    let path = |f: &str| run_dir.join(f).to_str().unwrap().to_owned();
    let rows = |o: &Output| common::stdout(o).lines().skip(1).count();
    let gnss = common::rig(&["link", "gnss", "--file", &path("dgps.ubx"), "--csv"]);
    assert_eq!(gnss.status.code(), Some(0), "{}", common::stderr(&gnss));
    // 4 Hz for the 5 s run and its ramp and stop.
    assert!(rows(&gnss) >= 15, "{}", common::stdout(&gnss));
    let mocap = common::rig(&["link", "mocap", "--file", &path("mocap.pcap")]);
    assert_eq!(mocap.status.code(), Some(0), "{}", common::stderr(&mocap));
    // 120 Hz, two rigid bodies.
    assert!(rows(&mocap) >= 1000, "{} rows", rows(&mocap));
    let can = common::rig(&["link", "can", "--file", &path("can.log"), "decode"]);
    assert_eq!(can.status.code(), Some(0), "{}", common::stderr(&can));
    let text = common::stdout(&can);
    for function in [",rpdo1,", ",tpdo1,", ",heartbeat,", ",sdo-rx,"] {
        assert!(
            text.contains(function),
            "can.log has {function}: {}",
            &text[..text.len().min(2000)]
        );
    }
    // A damaged line is bad input naming the file and the line.
    let bad = run_dir.join("bad.log");
    std::fs::write(
        &bad,
        "(1700000000.000001) can0 123#DEADBEEF\n(oops) can0 1#00\n",
    )
    .unwrap();
    let o = common::rig(&["link", "can", "--file", bad.to_str().unwrap(), "decode"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        common::stderr(&o).contains("bad.log:2"),
        "{}",
        common::stderr(&o)
    );
}

/// Regression: a replay built its models from a temporary copy of the run's `[rig]` table, so a
/// bad value there was blamed on `/tmp/rig-replay-…-rig.toml`; the error now names the run's
/// `config.toml` and the key as it reads there (`rig.plant.reel.drum_radius_m`).
#[test]
fn a_bad_rig_table_in_config_toml_is_blamed_on_config_toml() {
    let dir = common::scratch("cli_replay_bad_rig");
    let file = experiment(&dir, "short", "catenary", "mocap", "duration_s = 2.0\n");
    let (code, run_dir) = run_sim(&file, &dir.join("run"));
    assert_eq!(code, Some(0));
    let config_path = run_dir.join("config.toml");
    let text = std::fs::read_to_string(&config_path).unwrap();
    let mut config: toml::Table = toml::from_str(&text).unwrap();
    let reel = config["rig"]["plant"]["reel"].clone();
    let mut reel = reel.as_table().cloned().unwrap();
    reel.insert("drum_radius_m".into(), toml::Value::Float(-0.1));
    let plant = config["rig"]
        .as_table_mut()
        .and_then(|r| r.get_mut("plant"))
        .and_then(toml::Value::as_table_mut)
        .unwrap();
    plant.insert("reel".into(), toml::Value::Table(reel));
    std::fs::write(&config_path, toml::to_string(&config).unwrap()).unwrap();
    let out = dir.join("never");
    expect_bad(
        &[run_dir.to_str().unwrap(), "--out", out.to_str().unwrap()],
        &out,
        &[
            "config.toml: key `rig.plant.reel.drum_radius_m`",
            "must be a finite number > 0",
        ],
    );
    let o = replay(&[run_dir.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(
        !common::stderr(&o).contains("rig-replay-"),
        "no temporary file: {}",
        common::stderr(&o)
    );
}

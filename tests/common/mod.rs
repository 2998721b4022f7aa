//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (where `profiles/` lives).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_owned()
}

/// The golden fixtures inside the repository (`tests/fixtures`, copied from the shared set).
pub fn fixtures() -> PathBuf {
    repo_root().join("tests/fixtures")
}

/// Runs the `rig` binary from the repository root and waits for it.
pub fn rig(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(args)
        .current_dir(repo_root())
        .output()
        .expect("rig runs")
}

/// A command's standard output as text (lossy UTF-8).
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A command's standard error as text (lossy UTF-8).
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A fresh scratch folder under the target directory, removed and recreated.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Whether `python3` can import `modules` (comma-separated, e.g. `"pyubx2, pynmeagps"`), for the
/// interop tests against Python peers. When it cannot, prints `SKIPPED: {what} not available` and
/// returns false (the test then passes), unless the environment variable RIG_REQUIRE_PEERS=1
/// (set by CI), in which case it panics.
pub fn require_peer(modules: &str, what: &str) -> bool {
    let ok = Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        skip(&format!("{what} not available (python3 with {modules})"));
    }
    ok
}

/// A test cannot run here because something it needs from the machine is missing (`why`, e.g.
/// "loopback multicast is not available"). Prints `SKIPPED: {why}` so that the test can return and
/// pass, unless RIG_REQUIRE_PEERS=1 (set by CI), in which case it panics: in CI a skip is a failure.
pub fn skip(why: &str) {
    if std::env::var("RIG_REQUIRE_PEERS").as_deref() == Ok("1") {
        panic!("RIG_REQUIRE_PEERS=1 but {why}: CI must run this test, not skip it");
    }
    eprintln!("SKIPPED: {why}");
}

/// The one folder in `dir` (a run or campaign folder under `--out`); panics unless exactly one.
pub fn only_subfolder(dir: &Path) -> PathBuf {
    let entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(entries.len(), 1, "{entries:?}");
    entries[0].clone()
}

/// A `rig plant` process, killed when dropped (however the test ends).
pub struct PlantProcess(std::process::Child);

impl Drop for PlantProcess {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `rig plant ARGS --devices-out DEVICES` from the repository root (stdout discarded,
/// stderr kept in DEVICES with the extension `stderr.txt`) and waits up to 20 s for the devices
/// file it writes.
pub fn start_plant(args: &[&str], devices: &Path) -> PlantProcess {
    let stderr = std::fs::File::create(devices.with_extension("stderr.txt")).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_rig"))
        .arg("plant")
        .args(args)
        .arg("--devices-out")
        .arg(devices)
        .current_dir(repo_root())
        .stdout(std::process::Stdio::null())
        .stderr(stderr)
        .spawn()
        .expect("rig plant starts");
    let plant = PlantProcess(child);
    let t0 = std::time::Instant::now();
    while !devices.is_file() {
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(20),
            "rig plant wrote no devices file"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    plant
}

/// `rig run EXPERIMENT --backend hw --devices DEVICES --out OUT EXTRA...` from the repository root.
pub fn run_hw(experiment: &Path, devices: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        experiment.to_str().unwrap(),
        "--backend",
        "hw",
        "--devices",
        devices.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    rig(&args)
}

/// Widens the watchdog limits of a devices file `rig plant` wrote, for HIL tests on a shared VM:
/// every sensor stream 0.5 s instead of about ten periods, the drives' heartbeat timeout 0.5 s
/// instead of 150 ms. Measured on the development VM (docs/realtime.md "The closed-loop HIL
/// test"): the hypervisor freezes both processes for up to ~110 ms every few minutes, even idle
/// and under SCHED_FIFO, which trips the lab defaults and would make CI flaky. The defaults stay
/// what they are for a lab machine.
pub fn widen_watchdogs(devices: &Path) {
    let text = std::fs::read_to_string(devices).unwrap();
    assert!(
        !text.contains("[watchdog"),
        "the plant wrote watchdog limits already"
    );
    let mut text = text.replace(
        "heartbeat_timeout_ms = 150.0",
        "heartbeat_timeout_ms = 500.0",
    );
    for stream in ["surrogate", "mocap", "imu1", "imu2"] {
        text.push_str(&format!("\n[watchdog.{stream}]\nmax_age_s = 0.5\n"));
    }
    std::fs::write(devices, text).unwrap();
}

/// Asserts that the `rig run` that wrote into `out` exited 0, and returns its run folder (the
/// first folder in `out` with a `provenance.json`).
pub fn completed_run_dir(run: &Output, out: &Path) -> PathBuf {
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}\n{}",
        stdout(run),
        stderr(run)
    );
    std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.join("provenance.json").is_file())
        .expect("a run folder")
}

/// The tension a run's stop put on the tether, from its `samples.csv`: (the largest `tension_n`
/// in the rows with mode `run`, the largest in the rows with mode `stopping` or `stopped`) (N).
pub fn stop_tension(run_dir: &Path) -> (f64, f64) {
    let path = run_dir.join("samples.csv");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let index = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{}: no column {name}", path.display()))
    };
    let (mode, tension) = (index("mode"), index("tension_n"));
    let (mut before, mut during) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let Ok(t) = cells[tension].parse::<f64>() else {
            continue;
        };
        match cells[mode] {
            "run" => before = before.max(t),
            "stopping" | "stopped" => during = during.max(t),
            other => panic!("{}: mode {other}", path.display()),
        }
    }
    assert!(
        before.is_finite() && during.is_finite(),
        "{}: no tension in the run or in the stop",
        path.display()
    );
    (before, during)
}

/// Asserts that a run's stop kept the tension below the run's own maximum + 1 N (issue #8
/// item 2: the stop once held length while the platform ramped, 2 N → 80 N on a catenary run).
pub fn assert_stop_within_run(run_dir: &Path) {
    let (before, during) = stop_tension(run_dir);
    assert!(
        during < before + 1.0,
        "{}: the stop reached {during:.2} N, the run itself {before:.2} N",
        run_dir.display()
    );
}

/// The `controller` a run's `provenance.json` names (`catenary`, `taut`).
pub fn run_controller(run_dir: &Path) -> String {
    let path = run_dir.join("provenance.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let value: serde_json::Value =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    value["controller"]
        .as_str()
        .unwrap_or_else(|| panic!("{}: no controller", path.display()))
        .to_owned()
}

/// One column of samples.csv, by name (NaN for an empty cell).
pub fn samples_column(dir: &Path, name: &str) -> Vec<f64> {
    let mut reader = csv::Reader::from_path(dir.join("samples.csv")).unwrap();
    let i = reader
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    reader
        .records()
        .map(|r| r.unwrap()[i].parse().unwrap_or(f64::NAN))
        .collect()
}

//! The closed-loop HIL test (issue 4, item 8): `rig plant --config EXP` (the simulated plant in
//! real time, serving the four CiA 402 drives on an SLCAN pseudo-terminal and every sensor on its
//! wire) plus `rig run EXP --backend hw` for a 30 s surrogate experiment, against the lock-step
//! run of the same experiment and seed.
//!
//! What must agree, and why these tolerances (docs/realtime.md "HIL test"):
//! - the hw run completes with every control tick run and logged (one row per 10 ms tick); its
//!   deadline misses, tick lateness and datagram-to-command latency are printed (measured, not
//!   asserted);
//! - both runs meet the paper's length target (RMSE of length against the model ≤ 0.03 m) and their
//!   RMSEs differ by ≤ 5 mm: the real-time loop adds up to two ticks of actuation latency
//!   (RPDO at the tick, applied by the plant at its next 1 ms step) and sensor phases differ;
//! - the mean tension agrees within 0.1 N and each run's tension stays within 0.2 N of theory
//!   (the paper's target);
//! - tick by tick, the measured tether length of the two runs differs by ≤ 2 cm RMS and the
//!   MoCap Δz by ≤ 1 cm RMS (the profile is the same; the hw plant lags by the CAN latency).
//!
//! The devices file's watchdog limits are widened to 0.5 s (`common::widen_watchdogs`): this VM
//! freezes both processes for up to ~110 ms every few minutes, which trips the lab defaults.
//!
//! `hil_ten_minutes` (ignored; run it with `cargo test -p rig --test hil_closed_loop -- --ignored`)
//! is the 10-minute no-miss run of the target.

mod common;

use std::path::{Path, PathBuf};

fn start_plant(experiment: &Path, devices: &Path, duration_s: f64) -> common::PlantProcess {
    let report = devices.with_extension("report.json");
    let args = [
        "--quiet",
        "--config",
        experiment.to_str().unwrap(),
        "--duration",
        &format!("{duration_s}"),
        "--report",
        report.to_str().unwrap(),
    ];
    let plant = common::start_plant(&args, devices);
    common::widen_watchdogs(devices);
    plant
}

fn write_experiment(dir: &Path, duration_s: f64) -> PathBuf {
    let root = common::repo_root();
    let text = format!(
        "name = \"hil\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"catenary\"\n\
         feedback = \"mocap\"\nseed = 101\nduration_s = {duration_s:.1}\n",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display()
    );
    let path = dir.join("hil.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs `rig run` with `extra` arguments into `out`; returns the run folder.
fn run(experiment: &Path, out: &Path, extra: &[&str]) -> PathBuf {
    let mut args = vec![
        "run",
        experiment.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let done = common::rig(&args);
    let stdout = common::stdout(&done);
    assert_eq!(
        done.status.code(),
        Some(0),
        "{stdout}\n{}",
        common::stderr(&done)
    );
    std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.join("summary.json").is_file())
        .expect("a run folder")
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn number(v: &serde_json::Value, pointer: &str) -> f64 {
    v.pointer(pointer)
        .and_then(serde_json::Value::as_f64)
        .unwrap_or_else(|| panic!("no number at {pointer} in {v}"))
}

/// RMS of the tick-by-tick difference of a column, over the rows both runs have from `from_row`.
fn rms_difference(a: &Path, b: &Path, name: &str, from_row: usize) -> f64 {
    let (x, y) = (
        common::samples_column(a, name),
        common::samples_column(b, name),
    );
    let pairs: Vec<f64> = x
        .iter()
        .zip(&y)
        .skip(from_row)
        .filter(|(p, q)| p.is_finite() && q.is_finite())
        .map(|(p, q)| (p - q).powi(2))
        .collect();
    assert!(
        pairs.len() > 1000,
        "{name}: only {} common rows",
        pairs.len()
    );
    (pairs.iter().sum::<f64>() / pairs.len() as f64).sqrt()
}

struct Pair {
    sim: PathBuf,
    hw: PathBuf,
}

fn sim_and_hw(name: &str, duration_s: f64) -> Pair {
    let dir = common::scratch(name);
    let experiment = write_experiment(&dir, duration_s);
    let sim = run(&experiment, &dir.join("sim"), &[]);
    let devices = dir.join("devices.toml");
    let plant = start_plant(&experiment, &devices, duration_s + 60.0);
    let hw = run(
        &experiment,
        &dir.join("hw"),
        &["--backend", "hw", "--devices", devices.to_str().unwrap()],
    );
    drop(plant);
    Pair { sim, hw }
}

/// No control tick lost: the run ran one tick per 10 ms of run time, every one logged. Late
/// ticks (deadline misses) are reported, not asserted: timing is measured, never a test
/// assertion (the brief); the figures are printed and in provenance.json.
fn check_no_lost_tick(hw: &Path, duration_s: f64) {
    let provenance = json(&hw.join("provenance.json"));
    let ticks = number(&provenance, "/timing/ticks");
    let run_time = number(&provenance, "/timing/run_time_s");
    assert!(run_time >= duration_s, "{provenance}");
    assert!(
        (ticks - run_time * 100.0).abs() <= 1.0,
        "{ticks} ticks in {run_time} s"
    );
    assert_eq!(
        number(&provenance, "/logged_rows"),
        ticks,
        "every tick logged: {provenance}"
    );
    println!(
        "hw timing: {}",
        provenance.pointer("/timing").expect("timing")
    );
}

#[test]
fn hw_run_against_rig_plant_agrees_with_the_lock_step_run() {
    let duration_s = 30.0;
    let Pair { sim, hw } = sim_and_hw("hil_closed_loop", duration_s);
    check_no_lost_tick(&hw, duration_s);
    let (s, h) = (
        json(&sim.join("summary.json")),
        json(&hw.join("summary.json")),
    );
    let rmse = |v: &serde_json::Value| number(v, "/length/vs_model_m/rmse");
    assert!(rmse(&s) <= 0.03 && rmse(&h) <= 0.03, "sim {s}\nhw {h}");
    assert!((rmse(&s) - rmse(&h)).abs() <= 0.005, "sim {s}\nhw {h}");
    let tension = |v: &serde_json::Value| number(v, "/tension/measured_n/mean");
    assert!((tension(&s) - tension(&h)).abs() <= 0.1, "sim {s}\nhw {h}");
    for v in [&s, &h] {
        let e = number(v, "/tension/error_vs_theory_n/mean").abs();
        assert!(e <= 0.2, "{v}");
    }
    // Tick by tick, after the first 5 s (the ramp in and the controller settling).
    let length = rms_difference(&sim, &hw, "length_m", 500);
    assert!(length <= 0.02, "length differs by {length} m RMS");
    let dz = rms_difference(&sim, &hw, "mocap_dz_m", 500);
    assert!(dz <= 0.01, "MoCap Δz differs by {dz} m RMS");
    println!("length RMSE sim {} hw {}", rmse(&s), rmse(&h));
    println!("length differs by {length} m RMS, MoCap Δz by {dz} m RMS");
}

#[test]
#[ignore = "10 minutes of real time: the issue's no-miss target (run with --ignored)"]
fn hil_ten_minutes() {
    let duration_s = 600.0;
    let Pair { hw, .. } = sim_and_hw("hil_ten_minutes", duration_s);
    check_no_lost_tick(&hw, duration_s);
    let provenance = std::fs::read_to_string(hw.join("provenance.json")).unwrap();
    println!("{provenance}");
}

//! The MoCap stream's frame end to end (issue 8, item 4).
//!
//! - `rig plant --mocap-up-axis y` streams NatNet y-up, like Motive on its default, and writes
//!   `up_axis = "y"` into its devices file; a 10 s hw run on MoCap feedback against it gives the
//!   same `mocap_dz_m` and `mocap_dr_m`, tick by tick, as the lock-step run of the same
//!   experiment (≤ 1 cm RMS, the tolerance of `hil_closed_loop`, whose z-up stream is the
//!   other half of the comparison). A receiver that took the y-up positions for world positions
//!   would log Δz ≈ 0 (the height is on the stream's y) and fail by metres.
//! - A devices file whose `[mocap]` has no `up_axis` refuses a hw run: exit 2, the message names
//!   the file and `mocap.up_axis`, nothing runs. A catenary run on MoCap feedback without
//!   `[mocap]` is refused the same way, naming `mocap`.

mod common;

use std::net::UdpSocket;
use std::path::{Path, PathBuf};

fn write_experiment(dir: &Path, duration_s: f64) -> PathBuf {
    let root = common::repo_root();
    let text = format!(
        "name = \"frame\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"catenary\"\n\
         feedback = \"mocap\"\nseed = 101\nduration_s = {duration_s:.1}\n",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display()
    );
    let path = dir.join("frame.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// RMS of the tick-by-tick difference of a column over the rows both runs have from `from_row`,
/// and the mean of the column in `a` over those rows.
fn rms_difference(a: &Path, b: &Path, name: &str, from_row: usize) -> (f64, f64) {
    let (x, y) = (
        common::samples_column(a, name),
        common::samples_column(b, name),
    );
    let pairs: Vec<(f64, f64)> = x
        .iter()
        .zip(&y)
        .skip(from_row)
        .filter(|(p, q)| p.is_finite() && q.is_finite())
        .map(|(p, q)| (*p, *q))
        .collect();
    assert!(
        pairs.len() > 500,
        "{name}: only {} common rows",
        pairs.len()
    );
    let n = pairs.len() as f64;
    let rms = (pairs.iter().map(|(p, q)| (p - q).powi(2)).sum::<f64>() / n).sqrt();
    (rms, pairs.iter().map(|(p, _)| p).sum::<f64>() / n)
}

#[test]
fn a_y_up_stream_gives_the_lock_step_runs_dz_and_dr() {
    let duration_s = 10.0;
    let dir = common::scratch("hil_mocap_frame");
    let experiment = write_experiment(&dir, duration_s);
    let sim_out = dir.join("sim");
    let sim = common::rig(&[
        "run",
        experiment.to_str().unwrap(),
        "--quiet",
        "--out",
        sim_out.to_str().unwrap(),
    ]);
    let sim = common::completed_run_dir(&sim, &sim_out);

    let devices = dir.join("devices.toml");
    let plant = common::start_plant(
        &[
            "--quiet",
            "--config",
            experiment.to_str().unwrap(),
            "--duration",
            &format!("{}", duration_s + 60.0),
            "--mocap-up-axis",
            "y",
        ],
        &devices,
    );
    let text = std::fs::read_to_string(&devices).unwrap();
    assert!(text.contains("up_axis = \"y\""), "{text}");
    common::widen_watchdogs(&devices);
    let hw_out = dir.join("hw");
    let hw = common::run_hw(&experiment, &devices, &hw_out, &["--quiet"]);
    drop(plant);
    let hw = common::completed_run_dir(&hw, &hw_out);

    // After the first 3 s (the ramp in and the controller settling).
    let (dz, dz_mean) = rms_difference(&hw, &sim, "mocap_dz_m", 300);
    let (dr, dr_mean) = rms_difference(&hw, &sim, "mocap_dr_m", 300);
    println!(
        "y-up hw vs lock-step: Δz {dz} m RMS (mean {dz_mean} m), Δr {dr} m RMS (mean {dr_mean} m)"
    );
    assert!((3.0..8.0).contains(&dz_mean), "hw Δz mean {dz_mean} m");
    assert!(dz <= 0.01, "MoCap Δz differs by {dz} m RMS");
    assert!(dr <= 0.01, "MoCap Δr differs by {dr} m RMS");
}

fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A devices file with the surrogate and, unless `mocap` is None, `[mocap]` with these extra
/// lines; nothing listens or sends on its ports.
fn write_devices(dir: &Path, mocap: Option<&str>) -> PathBuf {
    let mut text = format!("[surrogate]\nlisten = \"127.0.0.1:{}\"\n", free_port());
    if let Some(extra) = mocap {
        text.push_str(&format!(
            "\n[mocap]\nlisten = \"127.0.0.1:{}\"\n{extra}",
            free_port()
        ));
    }
    let path = dir.join("devices.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn assert_refused(dir: &Path, devices: &Path, wants: &[&str]) {
    let experiment = write_experiment(dir, 2.0);
    let out = dir.join("results");
    let run = common::run_hw(&experiment, devices, &out, &["--quiet"]);
    let stderr = common::stderr(&run);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    for want in wants {
        assert!(stderr.contains(want), "{want} in: {stderr}");
    }
    let folders = std::fs::read_dir(&out).map_or(0, |d| d.count());
    assert_eq!(folders, 0, "no run folder: {stderr}");
}

#[test]
fn a_mocap_section_without_up_axis_refuses_the_run() {
    let dir = common::scratch("hil_mocap_frame_no_up_axis");
    let devices = write_devices(&dir, Some(""));
    assert_refused(
        &dir,
        &devices,
        &["devices.toml", "`mocap.up_axis`", "Motive streams y-up"],
    );
}

#[test]
fn mocap_feedback_without_a_mocap_section_refuses_the_run() {
    let dir = common::scratch("hil_mocap_frame_no_mocap");
    let devices = write_devices(&dir, None);
    assert_refused(&dir, &devices, &["devices.toml", "`mocap`", "[mocap]"]);
}

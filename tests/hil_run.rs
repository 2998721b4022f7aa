//! HIL over loopback: `rig plant --devices-out F` plus `rig run --backend hw --devices F` on a
//! short surrogate experiment (10 s of the heave-only profile, catenary control on full-rate
//! MoCap). Checks that the run completes, that samples.csv holds finite sensor values at the
//! streams' rates (surrogate 100 Hz, MoCap 120 Hz, IMU 2 100 Hz: nearly every 100 Hz tick; dGPS
//! 4 Hz), and that the summary reports the loop timing. Bounded: the plant stops by itself
//! after 40 s and is killed when the test ends.

mod common;

use std::path::Path;
use std::sync::Mutex;

/// The real-time tests of this file run one at a time: two plants and two real-time runs at once
/// on a 2-core VM drop sensor samples.
static REAL_TIME: Mutex<()> = Mutex::new(());

fn write_experiment(dir: &Path) -> std::path::PathBuf {
    let root = common::repo_root();
    let text = format!(
        "name = \"hil\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"catenary\"\n\
         feedback = \"mocap\"\nseed = 101\nduration_s = 10.0\n",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display()
    );
    let path = dir.join("hil.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The rows of a CSV file as (header, rows of cells).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

/// How many rows have a finite number in `column`.
fn finite_count(header: &[String], rows: &[Vec<String>], column: &str) -> usize {
    let i = header
        .iter()
        .position(|h| h == column)
        .unwrap_or_else(|| panic!("no column {column}"));
    rows.iter()
        .filter(|r| {
            r.get(i)
                .and_then(|c| c.parse::<f64>().ok())
                .is_some_and(f64::is_finite)
        })
        .count()
}

#[test]
fn hw_run_against_rig_plant_completes_with_live_sensors_and_loop_timing() {
    let _serial = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = common::scratch("hil_run");
    let devices = dir.join("devices.toml");
    let plant = common::start_plant(&["--duration", "40"], &devices);
    common::widen_watchdogs(&devices);
    let experiment = write_experiment(&dir);
    let out = dir.join("results");
    let run = common::run_hw(&experiment, &devices, &out, &[]);
    drop(plant);
    let run_dir = common::completed_run_dir(&run, &out);
    let stdout = common::stdout(&run);
    assert!(stdout.contains("end: completed"), "{stdout}");

    let (header, rows) = read_csv(&run_dir.join("samples.csv"));
    let ticks = rows.len();
    // 10 s of profile plus the ramp in, at 100 Hz.
    assert!(ticks >= 1000, "{ticks} ticks");
    let nearly_every_tick = ticks * 95 / 100;
    for column in ["load_n", "arrival_angle_deg", "mocap_dz_m", "acc2_mps2"] {
        let n = finite_count(&header, &rows, column);
        assert!(n >= nearly_every_tick, "{column}: {n} of {ticks} ticks");
    }
    // dGPS at 4 Hz: about 4 per 100 ticks.
    let dgps = finite_count(&header, &rows, "dgps_raw_dz_m");
    let expected = ticks * 4 / 100;
    assert!(
        dgps >= expected * 8 / 10 && dgps <= expected * 12 / 10 + 2,
        "dGPS {dgps} messages in {ticks} ticks (expected about {expected})"
    );
    let lateness = finite_count(&header, &rows, "tick_lateness_s");
    assert_eq!(lateness, ticks, "every tick's lateness is logged");

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap())
            .unwrap();
    let text = summary.to_string();
    for key in ["lateness_p99_s", "lateness_max_s"] {
        assert!(text.contains(key), "summary has {key}: {text}");
    }
    let provenance = std::fs::read_to_string(run_dir.join("provenance.json")).unwrap();
    assert!(provenance.contains("\"deadline_misses\""), "{provenance}");
    assert!(provenance.contains("\"backend\": \"hw\""), "{provenance}");
}

#[test]
fn hw_backend_without_devices_is_bad_input() {
    let dir = common::scratch("hil_run_no_devices");
    let experiment = write_experiment(&dir);
    let out = dir.join("results");
    let run = common::rig(&[
        "run",
        experiment.to_str().unwrap(),
        "--backend",
        "hw",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(run.status.code(), Some(2));
    assert!(common::stderr(&run).contains("--devices"));
    assert!(!out.exists());
}

/// Regression (issue #8 M): short hw runs against `rig plant` failed the data-quality target by
/// chance ("4 bad cells (first: model_length_m: 1 empty cells)" in 3 of 5): tick 0 may come
/// before the first MoCap frame, so the MoCap-derived model and theory columns of row 0 are
/// empty. The quality check now covers each stream column from its first sample (a late first
/// sample fails it separately), so every run must pass: 20 runs of 2 s, one campaign.
#[test]
fn twenty_short_hw_runs_all_pass_the_data_quality_target() {
    let _serial = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = common::scratch("hil_run_quality");
    let devices = dir.join("devices.toml");
    let plant = common::start_plant(&["--duration", "300"], &devices);
    common::widen_watchdogs(&devices);
    let experiment = write_experiment(&dir);
    let text = std::fs::read_to_string(&experiment).unwrap().replace(
        "duration_s = 10.0\n",
        "duration_s = 2.0\n[safety]\nstop_ramp_s = 0.5\nstopped_hold_s = 0.0\n",
    );
    std::fs::write(&experiment, text).unwrap();
    let campaign = dir.join("twenty.toml");
    std::fs::write(
        &campaign,
        "[campaign]\nname = \"twenty\"\nexperiments = [\"hil.toml\"]\nrepeats = 20\n",
    )
    .unwrap();
    let out = dir.join("results");
    let run = common::run_hw(&campaign, &devices, &out, &["--quiet"]);
    drop(plant);
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}\n{}",
        common::stdout(&run),
        common::stderr(&run)
    );
    let campaign_dir = std::fs::read_dir(&out)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    for repeat in 0..20 {
        let run_dir = campaign_dir.join(format!("hil-r{repeat}"));
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).unwrap())
                .unwrap();
        let quality = summary["targets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["name"] == "no NaN, no empty required cell")
            .unwrap();
        assert_eq!(
            quality["verdict"],
            "pass",
            "{}: {quality}",
            run_dir.display()
        );
    }
    let late = summary_rows_before(&campaign_dir);
    println!("runs whose row 0 lacked a MoCap-derived value: {late} of 20");
}

/// How many of the campaign's runs report a stream column first filled after row 0.
fn summary_rows_before(campaign_dir: &Path) -> usize {
    (0..20)
        .filter(|repeat| {
            let text = std::fs::read_to_string(
                campaign_dir
                    .join(format!("hil-r{repeat}"))
                    .join("summary.json"),
            )
            .unwrap();
            text.contains("\"rows_before\"")
        })
        .count()
}

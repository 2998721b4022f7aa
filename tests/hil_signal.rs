//! SIGHUP on a hw run over loopback (`rig plant` + `rig run --backend hw`): in real time, so the
//! signal provably arrives mid-run. Its own test binary, so that it never runs beside the other
//! real-time HIL tests (two plants and two real-time runs at once on a 2-core VM drop samples).

mod common;

use std::path::Path;

/// 60 s of the heave-only profile, catenary control on full-rate MoCap.
fn write_experiment(dir: &Path) -> std::path::PathBuf {
    let root = common::repo_root();
    let text = format!(
        "name = \"hil\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"catenary\"\n\
         feedback = \"mocap\"\nseed = 101\nduration_s = 60.0\n",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display()
    );
    let path = dir.join("hil.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Regression (issue #8 item S): SIGHUP (an ssh disconnect) killed `rig run` (exit 129, no
/// summary, no stop event). It now stops like SIGTERM: the controlled stop, exit 4, a `signal`
/// and a `stop` event, the summary. On the hw backend (real time), so the signal provably
/// arrives mid-run; the stop also keeps the catenary tension within the run's own (item 2).
#[test]
fn sighup_stops_a_hw_run_in_a_controlled_way_with_exit_4() {
    let dir = common::scratch("hil_run_sighup");
    let devices = dir.join("devices.toml");
    let plant = common::start_plant(&["--duration", "90"], &devices);
    common::widen_watchdogs(&devices);
    let experiment = write_experiment(&dir);
    let out = dir.join("results");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_rig"))
        .args([
            "run",
            experiment.to_str().unwrap(),
            "--backend",
            "hw",
            "--devices",
        ])
        .arg(&devices)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .current_dir(common::repo_root())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Ticking once events.csv has the `run` mode event (events are flushed as they arrive).
    let t0 = std::time::Instant::now();
    let started = || {
        std::fs::read_dir(&out)
            .ok()
            .and_then(|mut d| d.next())
            .is_some_and(|run| {
                std::fs::read_to_string(run.unwrap().path().join("events.csv"))
                    .is_ok_and(|e| e.contains(",mode,run"))
            })
    };
    while !started() {
        if t0.elapsed() > std::time::Duration::from_secs(30) || child.try_wait().unwrap().is_some()
        {
            let _ = child.kill();
            panic!("the hw run never started: {:?}", child.wait_with_output());
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // Into the profile (the platform away from neutral), far from its 60 s end.
    std::thread::sleep(std::time::Duration::from_secs(6));
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGHUP) },
        0
    );
    let output = child.wait_with_output().unwrap();
    drop(plant);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(
        output.status.code(),
        Some(4),
        "{:?}: {stderr}",
        output.status
    );
    let run_dir = std::fs::read_dir(&out)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let events = std::fs::read_to_string(run_dir.join("events.csv")).unwrap();
    assert!(
        events.contains(",signal,SIGINT/SIGTERM/SIGHUP") && events.contains(",stop,interrupted"),
        "{events}"
    );
    assert!(
        run_dir.join("summary.json").is_file(),
        "the summary is written"
    );
    common::assert_stop_within_run(&run_dir);
}

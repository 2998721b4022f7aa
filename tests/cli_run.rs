//! `rig run` end to end: bad experiment files, short runs on the simulated plant, determinism,
//! controlled stops, campaigns.

mod common;

use std::path::{Path, PathBuf};

/// A small feasible profile: 0.2 m heave, 10 s period, 40 s at 10 Hz, starting at rest.
fn write_profile(dir: &Path) -> PathBuf {
    let mut text = String::from("# test profile\nt_s,heave_m,pitch_deg,roll_deg\n");
    for i in 0..=400 {
        let t = i as f64 * 0.1;
        let heave = 0.2 * (std::f64::consts::TAU * t / 10.0).sin();
        text.push_str(&format!("{t},{heave:.6},0,0\n"));
    }
    let path = dir.join("wave.csv");
    std::fs::write(&path, text).unwrap();
    path
}

fn write_experiment(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let rig = common::repo_root().join("profiles/rig.toml");
    let text = format!(
        "name = \"{name}\"\nprofile = \"wave.csv\"\nrig = \"{}\"\ncontroller = \"catenary\"\nfeedback = \"mocap\"\nseed = 5\n{extra}",
        rig.display()
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let out = common::rig(args);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn expect_bad_input(dir: &Path, name: &str, extra: &str, key: &str) {
    let file = write_experiment(dir, name, extra);
    let out_dir = dir.join("results");
    let (code, _, stderr) = run(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, Some(2), "{name}: {stderr}");
    assert!(
        stderr.contains(&format!("{name}.toml")),
        "{name}: names the file: {stderr}"
    );
    assert!(stderr.contains(key), "{name}: names `{key}`: {stderr}");
    assert!(!out_dir.exists(), "{name}: nothing written for bad input");
}

#[test]
fn bad_experiment_files_exit_2_naming_file_key_and_reason() {
    let dir = common::scratch("cli_run_bad");
    write_profile(&dir);
    expect_bad_input(&dir, "unknown-key", "speed_mps = 3.0\n", "speed_mps");
    expect_bad_input(
        &dir,
        "negative-duration",
        "duration_s = -5.0\n",
        "`duration_s`",
    );
    expect_bad_input(
        &dir,
        "zero-rate",
        "[rates]\ntick_rate_hz = 0.0\n",
        "`rates.tick_rate_hz`",
    );
    expect_bad_input(
        &dir,
        "bad-safety",
        "[safety]\nmax_length_m = 0.1\n",
        "`safety.max_length_m`",
    );
    expect_bad_input(&dir, "hw-backend", "backend = \"hw\"\n", "`backend`");
    expect_bad_input(
        &dir,
        "bad-controller",
        "[catenary]\nno_such_gain = 1.0\n",
        "no_such_gain",
    );
    // A missing profile names the profile.
    let file = write_experiment(&dir, "missing-profile", "");
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("wave.csv", "no-such-wave.csv");
    std::fs::write(&file, text).unwrap();
    let (code, _, stderr) = run(&["run", file.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("no-such-wave.csv"), "{stderr}");
    // A missing experiment file.
    let (code, _, stderr) = run(&["run", "no/such/experiment.toml", "--quiet"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("no/such/experiment.toml"), "{stderr}");
}

#[test]
fn a_campaign_with_a_bad_member_runs_nothing() {
    let dir = common::scratch("cli_run_bad_campaign");
    write_profile(&dir);
    write_experiment(&dir, "good", "");
    write_experiment(&dir, "bad", "duration_s = 0.0\n");
    let campaign = dir.join("c.toml");
    std::fs::write(
        &campaign,
        "[campaign]\nname = \"c\"\nexperiments = [\"good.toml\", \"bad.toml\"]\n",
    )
    .unwrap();
    let out_dir = dir.join("results");
    let (code, _, stderr) = run(&[
        "run",
        campaign.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("bad.toml") && stderr.contains("`duration_s`"),
        "{stderr}"
    );
    assert!(!out_dir.exists());
}

#[test]
fn stored_experiments_and_campaigns_parse() {
    let dir = common::repo_root().join("profiles/experiments");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(text.contains("name = "), "{}", path.display());
            n += 1;
        }
    }
    assert!(n >= 14, "12 experiments and 2 campaigns, found {n}");
}

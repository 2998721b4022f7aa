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

/// `rig run FILE --out OUT_DIR EXTRA...`.
fn run_into(file: &Path, out_dir: &Path, extra: &[&str]) -> (Option<i32>, String, String) {
    let mut args = vec![
        "run",
        file.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

fn expect_bad_input(dir: &Path, name: &str, extra: &str, key: &str) {
    let file = write_experiment(dir, name, extra);
    let out_dir = dir.join("results");
    let (code, _, stderr) = run_into(&file, &out_dir, &["--quiet"]);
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
    let (code, _, stderr) = run_into(&campaign, &out_dir, &[]);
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

#[test]
fn an_infeasible_profile_exits_1_and_nothing_moves() {
    let dir = common::scratch("cli_run_infeasible");
    let mut text = String::from("t_s,heave_m,pitch_deg,roll_deg\n");
    for i in 0..=100 {
        let t = i as f64 * 0.1;
        text.push_str(&format!("{t},{:.4},0,0\n", 3.0 * t / 10.0));
    }
    std::fs::write(dir.join("wave.csv"), text).unwrap();
    let file = write_experiment(&dir, "too-high", "");
    let out_dir = dir.join("results");
    let (code, stdout, stderr) = run_into(&file, &out_dir, &[]);
    assert_eq!(code, Some(1), "{stdout}{stderr}");
    assert!(
        stderr.contains("not feasible") && stderr.contains("t = "),
        "{stderr}"
    );
    assert!(!out_dir.exists());
}

/// An experiment on the stored heave-only profile (absolute paths), `duration_s` seconds.
fn stored_profile_experiment(
    dir: &Path,
    name: &str,
    controller: &str,
    feedback: &str,
    extra: &str,
) -> PathBuf {
    let root = common::repo_root();
    let text = format!(
        "name = \"{name}\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"{controller}\"\nfeedback = \"{feedback}\"\nseed = 42\n{extra}",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display(),
    );
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_short_run_writes_every_file_without_nan_and_is_deterministic() {
    let dir = common::scratch("cli_run_short");
    let file = stored_profile_experiment(
        &dir,
        "short",
        "catenary",
        "mocap-derated-kf",
        "duration_s = 20.0\n",
    );
    let mut samples = Vec::new();
    for attempt in ["a", "b"] {
        let out_dir = dir.join(attempt);
        let (code, stdout, stderr) = run_into(&file, &out_dir, &[]);
        assert_eq!(code, Some(0), "{stdout}{stderr}");
        let run_dir = common::only_subfolder(&out_dir);
        let name = run_dir.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.ends_with("Z-short") && name.len() == "YYYYMMDDTHHMMSSZ-short".len(),
            "{name}"
        );
        assert!(
            stdout.contains(&run_dir.display().to_string()),
            "prints the folder: {stdout}"
        );
        for f in [
            "config.toml",
            "provenance.json",
            "samples.csv",
            "events.csv",
            "summary.json",
            "summary.md",
        ] {
            assert!(
                run_dir.join(f).is_file(),
                "{f} missing in {}",
                run_dir.display()
            );
        }
        let text = std::fs::read_to_string(run_dir.join("samples.csv")).unwrap();
        let header = text.lines().next().unwrap();
        assert_eq!(header, rig::experiment::sample::HEADER);
        assert!(!text.to_lowercase().contains("nan") && !text.contains("inf"));
        let rows = text.lines().count() - 1;
        let run_rows = text.lines().filter(|l| l.contains(",run,")).count();
        assert_eq!(run_rows, 2000, "20 s at 100 Hz in run mode");
        // Then the deceleration (0.5 s), the ramp to neutral (4 s) and 0.5 s at rest.
        assert_eq!(rows, 2000 + 50 + 400 + 49, "{rows} rows");
        let cells = header.split(',').count();
        assert!(text.lines().all(|l| l.split(',').count() == cells));
        let provenance: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(run_dir.join("provenance.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(provenance["seed"], 42);
        assert_eq!(provenance["outcome"], "completed");
        assert!(provenance["timing"]["real_time_factor"].as_f64().unwrap() > 1.0);
        let config = std::fs::read_to_string(run_dir.join("config.toml")).unwrap();
        let config: toml::Table = toml::from_str(&config).unwrap();
        for table in ["experiment", "rig", "catenary", "filter", "gate"] {
            assert!(config.contains_key(table), "config.toml lacks [{table}]");
        }
        samples.push(text);
    }
    assert!(
        samples[0] == samples[1],
        "same seed → identical samples.csv"
    );
}

#[test]
fn a_drive_fault_stops_in_a_controlled_way_with_exit_3() {
    let dir = common::scratch("cli_run_fault");
    let file = stored_profile_experiment(
        &dir,
        "fault",
        "catenary",
        "mocap",
        "duration_s = 20.0\n[[faults]]\nat_s = 8.0\nkind = \"spool-drive\"\n",
    );
    let out_dir = dir.join("results");
    let (code, stdout, stderr) = run_into(&file, &out_dir, &[]);
    assert_eq!(code, Some(3), "{stdout}{stderr}");
    let run_dir = common::only_subfolder(&out_dir);
    let events = std::fs::read_to_string(run_dir.join("events.csv")).unwrap();
    assert!(
        events.contains(",fault,") && events.contains("drive-fault"),
        "{events}"
    );
    let samples = std::fs::read_to_string(run_dir.join("samples.csv")).unwrap();
    assert!(
        samples.lines().count() > 800,
        "the samples up to the fault are there"
    );
    assert!(samples.contains(",stopping,") && samples.contains(",stopped,"));
    let provenance = std::fs::read_to_string(run_dir.join("provenance.json")).unwrap();
    assert!(
        provenance.contains("\"outcome\": \"fault\"") && provenance.contains("drive-fault"),
        "{provenance}"
    );
    let summary = std::fs::read_to_string(run_dir.join("summary.json")).unwrap();
    assert!(
        summary.contains("drive-fault") || summary.contains("drive fault"),
        "the summary says why: {summary}"
    );
}

#[test]
fn a_tiny_tension_limit_stops_with_exit_3() {
    let dir = common::scratch("cli_run_tension");
    let file = stored_profile_experiment(
        &dir,
        "tension",
        "taut",
        "mocap",
        "duration_s = 10.0\n[safety]\ntension_limit_n = 0.2\ntension_stop_n = 0.5\n",
    );
    let out_dir = dir.join("results");
    let (code, stdout, stderr) = run_into(&file, &out_dir, &["--quiet"]);
    assert_eq!(code, Some(3), "{stdout}{stderr}");
    let run_dir = common::only_subfolder(&out_dir);
    let events = std::fs::read_to_string(run_dir.join("events.csv")).unwrap();
    assert!(events.contains("tension-limit"), "{events}");
    assert!(run_dir.join("samples.csv").is_file() && run_dir.join("summary.json").is_file());
}

#[test]
fn a_campaign_writes_its_runs_and_the_comparison() {
    let dir = common::scratch("cli_run_campaign");
    stored_profile_experiment(&dir, "cat", "catenary", "mocap", "");
    stored_profile_experiment(&dir, "taut", "taut", "mocap", "");
    let campaign = dir.join("c.toml");
    std::fs::write(
        &campaign,
        "[campaign]\nname = \"pair\"\nexperiments = [\"cat.toml\", \"taut.toml\"]\nduration_s = 10.0\n",
    )
    .unwrap();
    let out_dir = dir.join("results");
    let (code, stdout, stderr) = run_into(&campaign, &out_dir, &["--seed", "9"]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    let campaign_dir = common::only_subfolder(&out_dir);
    assert!(campaign_dir.to_string_lossy().ends_with("Z-pair"));
    for run in ["cat", "taut"] {
        let p = campaign_dir.join(run);
        assert!(
            p.join("samples.csv").is_file() && p.join("summary.json").is_file(),
            "{}",
            p.display()
        );
        let provenance = std::fs::read_to_string(p.join("provenance.json")).unwrap();
        assert!(
            provenance.contains("\"seed\": 9") && provenance.contains("\"campaign\": \"pair\"")
        );
    }
    assert!(
        campaign_dir.join("comparison.json").is_file()
            && campaign_dir.join("comparison.md").is_file()
    );
}

#[test]
fn sigint_stops_in_a_controlled_way_with_exit_4() {
    let dir = common::scratch("cli_run_sigint");
    let file = stored_profile_experiment(&dir, "long", "catenary", "mocap", "");
    let out_dir = dir.join("results");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_rig"))
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
            "--quiet",
        ])
        .current_dir(common::repo_root())
        .spawn()
        .unwrap();
    // Wait until the run folder exists (setup done, ticking), then interrupt.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !(out_dir.exists() && std::fs::read_dir(&out_dir).unwrap().next().is_some()) {
        assert!(
            std::time::Instant::now() < deadline,
            "the run never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    // SAFETY: kill(2) on our own child's pid with SIGINT.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
    let status = child.wait().unwrap();
    let run_dir = common::only_subfolder(&out_dir);
    if status.code() == Some(0) {
        // The whole 240 s profile finished before the signal arrived: nothing to check.
        eprintln!("note: the run completed before SIGINT arrived");
        return;
    }
    assert_eq!(status.code(), Some(4));
    let events = std::fs::read_to_string(run_dir.join("events.csv")).unwrap();
    assert!(
        events.contains(",signal,") && events.contains("interrupted"),
        "{events}"
    );
    assert!(run_dir.join("summary.json").is_file());
}

/// Regression (issue #8 item 2): the README's main command. Every 60 s run ends away from
/// neutral; the stop used to hold the reel's length while the platform ramped to neutral, which
/// took heave-only-catenary(-kf) from 2 N to 80 N (and heave-only-taut from 38 N to 104 N).
/// Every run's stop now stays below the run's own maximum tension + 1 N (the bound for
/// the catenary runs; the taut run meets it too).
#[test]
fn the_demo_stops_without_loading_the_tether() {
    let out_dir = common::scratch("cli_run_demo_stop");
    let (code, stdout, stderr) = run(&[
        "run",
        "profiles/experiments/demo.toml",
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    let campaign = common::only_subfolder(&out_dir);
    let mut catenary = 0;
    for entry in std::fs::read_dir(&campaign).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.join("samples.csv").is_file() {
            continue;
        }
        let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
        assert!(
            events.contains(",mode,stopping"),
            "{}: {events}",
            dir.display()
        );
        common::assert_stop_within_run(&dir);
        if common::run_controller(&dir) == "catenary" {
            catenary += 1;
        }
    }
    assert_eq!(
        catenary, 2,
        "heave-only-catenary and heave-only-catenary-kf"
    );
}

/// Whether process `pid` has `path` open (Linux: /proc/PID/fd).
fn has_open(pid: libc::pid_t, path: &Path) -> bool {
    let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) else {
        return false;
    };
    fds.filter_map(Result::ok)
        .any(|fd| std::fs::read_link(fd.path()).is_ok_and(|target| target == path))
}

/// Serves `text` to each opening of the FIFO at `path` by `pid` until `done` is set (one writer
/// per opening: write, close, wait until the reader closed it). Before the first reader gets its
/// bytes, sends SIGHUP to `pid`, so it arrives while `rig run` reads its files.
fn serve_fifo(
    path: &Path,
    text: &str,
    pid: libc::pid_t,
    done: &std::sync::atomic::AtomicBool,
) -> usize {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let pause = || std::thread::sleep(std::time::Duration::from_millis(2));
    let mut served = 0;
    let done_now = || done.load(std::sync::atomic::Ordering::Relaxed);
    while !done_now() {
        // Opening for writing without blocking succeeds only while a reader has the FIFO open.
        let Ok(mut fifo) = std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path)
        else {
            pause();
            continue;
        };
        if served == 0 {
            // SAFETY: kill(2) on our own child's pid.
            assert_eq!(unsafe { libc::kill(pid, libc::SIGHUP) }, 0);
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        fifo.write_all(text.as_bytes()).unwrap();
        drop(fifo);
        served += 1;
        // The reader's descriptor shows once its open returned (within 1 s, unless it read
        // everything and closed already); then wait until it is closed.
        let t0 = std::time::Instant::now();
        while !has_open(pid, path) && t0.elapsed().as_secs_f64() < 1.0 && !done_now() {
            pause();
        }
        while has_open(pid, path) && !done_now() {
            pause();
        }
    }
    served
}

/// Regression (issue #8 item S): the handlers were installed only after preparation, so a
/// signal while `rig run` read its files killed it (SIGHUP: exit 129). The experiment file is a
/// FIFO, so the signal provably arrives while it is being read: exit 4, nothing moved.
#[test]
fn sighup_during_preparation_exits_4_with_nothing_moved() {
    let dir = common::scratch("cli_run_sighup_prepare");
    write_profile(&dir);
    let text = std::fs::read_to_string(write_experiment(&dir, "e", "")).unwrap();
    let fifo = dir.canonicalize().unwrap().join("fifo.toml");
    let c_path = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo(3) with a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c_path.as_ptr(), 0o600) }, 0);
    let out_dir = dir.join("results");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_rig"))
        .args([
            "run",
            fifo.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ])
        .current_dir(common::repo_root())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let done = std::sync::atomic::AtomicBool::new(false);
    let (served, output) = std::thread::scope(|s| {
        let server = s.spawn(|| serve_fifo(&fifo, &text, pid, &done));
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
        while child.try_wait().unwrap().is_none() {
            if std::time::Instant::now() > deadline {
                let _ = child.kill();
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        (server.join().unwrap(), child.wait_with_output().unwrap())
    });
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(served >= 1, "rig never read the experiment file");
    assert_eq!(
        output.status.code(),
        Some(4),
        "{:?}: {stderr}",
        output.status
    );
    assert!(
        stderr.contains("during preparation: nothing moved"),
        "{stderr}"
    );
    assert!(!out_dir.exists(), "no results folder");
}

/// `rig run ARGS` expecting exit 2 with nothing written; returns stderr.
fn refused(args: &[&str], out_dir: &Path) -> String {
    let mut all = args.to_vec();
    all.extend_from_slice(&["--out", out_dir.to_str().unwrap(), "--quiet"]);
    let (code, _, stderr) = run(&all);
    assert_eq!(code, Some(2), "{args:?}: {stderr}");
    assert!(!out_dir.exists(), "{args:?}: nothing written: {stderr}");
    stderr
}

/// Regression: `[[faults]] at_s = 500.0` in a 30 s run exited 0 and never injected the fault.
#[test]
fn a_fault_after_the_end_of_the_run_is_refused() {
    let dir = common::scratch("cli_run_late_fault");
    write_profile(&dir);
    let late = "duration_s = 30.0\n[[faults]]\nat_s = 500.0\nkind = \"spool-drive\"\n";
    let file = write_experiment(&dir, "late-fault", late);
    let out_dir = dir.join("results");
    let stderr = refused(&["run", file.to_str().unwrap()], &out_dir);
    assert!(
        stderr.contains("late-fault.toml: key `faults[0].at_s`: 500 s is not before the end")
            && stderr.contains("duration_s = 30 s"),
        "{stderr}"
    );
    // A campaign's shorter duration_s moves the end before an otherwise good fault.
    let good = "[[faults]]\nat_s = 20.0\nkind = \"spool-drive\"\n";
    write_experiment(&dir, "fault-at-20", good);
    let campaign = dir.join("short.toml");
    std::fs::write(
        &campaign,
        "[campaign]\nname = \"short\"\nexperiments = [\"fault-at-20.toml\"]\nduration_s = 10.0\n",
    )
    .unwrap();
    let stderr = refused(&["run", campaign.to_str().unwrap()], &out_dir);
    assert!(
        stderr.contains("fault-at-20.toml: key `faults[0].at_s`: 20 s")
            && stderr.contains("duration_s = 10 s"),
        "{stderr}"
    );
}

/// Regression: `--seed 18446744073709551615` exited 2 blaming the experiment file ("u64 value
/// was too large", the seed did not fit config.toml) after creating an empty run folder, and a
/// campaign with `repeats = 3` and `--seed 9223372036854775807` ran r0, then failed on r1.
#[test]
fn every_seed_the_command_line_accepts_works() {
    let dir = common::scratch("cli_run_seeds");
    write_profile(&dir);
    let file = write_experiment(&dir, "seeded", "duration_s = 0.5\n");
    let file = file.to_str().unwrap();
    let out_dir = dir.join("results");
    let (code, _, stderr) = run_into(
        Path::new(file),
        &out_dir,
        &["--quiet", "--seed", "9223372036854775807"],
    );
    assert_eq!(code, Some(0), "{stderr}");
    let config =
        std::fs::read_to_string(common::only_subfolder(&out_dir).join("config.toml")).unwrap();
    assert!(config.contains("seed = 9223372036854775807"), "{config}");

    let stderr = refused(
        &["run", file, "--seed", "18446744073709551615"],
        &dir.join("r2"),
    );
    assert!(
        stderr.contains("--seed") && stderr.contains("9223372036854775807"),
        "{stderr}"
    );

    let campaign = dir.join("repeats.toml");
    std::fs::write(
        &campaign,
        "[campaign]\nname = \"repeats\"\nexperiments = [\"seeded.toml\"]\nrepeats = 3\n",
    )
    .unwrap();
    let campaign = campaign.to_str().unwrap();
    let stderr = refused(
        &["run", campaign, "--seed", "9223372036854775807"],
        &dir.join("r3"),
    );
    assert!(
        stderr.contains("--seed 9223372036854775807") && stderr.contains("3 repeats"),
        "{stderr}"
    );
    let out_dir = dir.join("r4");
    let (code, _, stderr) = run_into(
        Path::new(campaign),
        &out_dir,
        &["--quiet", "--seed", "9223372036854775805"],
    );
    assert_eq!(code, Some(0), "{stderr}");
    let runs = common::only_subfolder(&out_dir);
    for (r, seed) in [
        "9223372036854775805",
        "9223372036854775806",
        "9223372036854775807",
    ]
    .iter()
    .enumerate()
    {
        let p = std::fs::read_to_string(runs.join(format!("seeded-r{r}/provenance.json"))).unwrap();
        assert!(p.contains(&format!("\"seed\": {seed}")), "r{r}: {p}");
    }
}

/// Regression: `[plant.reel] drum_radius_m = -0.1` in an experiment was blamed on
/// `profiles/rig.toml`; the error now names the file the value came from.
#[test]
fn a_bad_plant_override_is_blamed_on_the_experiment_file() {
    let dir = common::scratch("cli_run_plant_blame");
    write_profile(&dir);
    let out_dir = dir.join("results");
    for (name, extra, want) in [
        (
            "negative-drum",
            "[plant.reel]\ndrum_radius_m = -0.1\n",
            "negative-drum.toml: key `plant.reel.drum_radius_m`: must be a finite number > 0",
        ),
        (
            "unknown-plant-key",
            "[plant.reel]\ndrum_radius = 0.1\n",
            "unknown-plant-key.toml: [plant]: ",
        ),
    ] {
        let file = write_experiment(&dir, name, extra);
        let stderr = refused(&["run", file.to_str().unwrap()], &out_dir);
        assert!(stderr.contains(want), "{name}: {stderr}");
        assert!(!stderr.contains("rig.toml"), "{name}: {stderr}");
    }
    // A bad value in the rig file itself is still the rig file's.
    let rig = std::fs::read_to_string(common::repo_root().join("profiles/rig.toml")).unwrap();
    let bad_rig = dir.join("bad-rig.toml");
    let bad = rig.replacen("drum_radius_m = 0.10", "drum_radius_m = -0.1", 1);
    assert_ne!(bad, rig);
    std::fs::write(&bad_rig, bad).unwrap();
    let text = format!(
        "name = \"own-rig\"\nprofile = \"wave.csv\"\nrig = \"{}\"\ncontroller = \"catenary\"\nfeedback = \"mocap\"\n",
        bad_rig.display()
    );
    let file = dir.join("own-rig.toml");
    std::fs::write(&file, text).unwrap();
    let stderr = refused(&["run", file.to_str().unwrap()], &out_dir);
    assert!(
        stderr.contains("bad-rig.toml: key `plant.reel.drum_radius_m`"),
        "{stderr}"
    );
}

/// Regression: a campaign listing a campaign (itself or another) said "unknown field campaign".
#[test]
fn campaigns_do_not_nest() {
    let dir = common::scratch("cli_run_nested");
    write_profile(&dir);
    write_experiment(&dir, "one", "");
    let inner = dir.join("inner.toml");
    std::fs::write(
        &inner,
        "[campaign]\nname = \"inner\"\nexperiments = [\"one.toml\"]\n",
    )
    .unwrap();
    let outer = dir.join("outer.toml");
    std::fs::write(
        &outer,
        "[campaign]\nname = \"outer\"\nexperiments = [\"one.toml\", \"inner.toml\"]\n",
    )
    .unwrap();
    let stderr = refused(&["run", outer.to_str().unwrap()], &dir.join("results"));
    assert!(
        stderr.contains(
            "outer.toml: key `campaign.experiments[1]`: campaigns do not nest: \"inner.toml\" is \
             itself a campaign"
        ),
        "{stderr}"
    );
    let own = dir.join("own.toml");
    std::fs::write(
        &own,
        "[campaign]\nname = \"own\"\nexperiments = [\"own.toml\"]\n",
    )
    .unwrap();
    let stderr = refused(&["run", own.to_str().unwrap()], &dir.join("results"));
    assert!(
        stderr.contains("campaigns do not nest: \"own.toml\" is this campaign itself"),
        "{stderr}"
    );
}

/// Regression: a run folder that became unwritable mid-run (`chmod 555` as an unprivileged
/// user) gave "warning: no summary" and exit 0. The summary must fail the run with exit 5 once
/// the run has stopped, with samples and events complete. As root a `chmod` does not stop the
/// writes, so the test puts a directory where `summary.json` goes while the run is ticking.
#[test]
fn an_unwritable_summary_exits_5_and_keeps_the_samples() {
    let dir = common::scratch("cli_run_unwritable");
    let file = stored_profile_experiment(&dir, "long", "catenary", "mocap", "");
    let out_dir = dir.join("results");
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_rig"))
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
            "--quiet",
        ])
        .current_dir(common::repo_root())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The run folder gets its samples.csv before the first tick.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let run_dir = loop {
        let found = std::fs::read_dir(&out_dir)
            .ok()
            .and_then(|mut d| d.next())
            .map(|e| e.unwrap().path())
            .filter(|p| p.join("samples.csv").exists());
        if let Some(d) = found {
            break d;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "the run never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(1));
    };
    std::fs::create_dir(run_dir.join("summary.json"))
        .expect("the run was still ticking (summary.json not yet written)");
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(5), "{stderr}");
    assert!(
        stderr.contains("I/O error: could not write the summary of")
            && stderr.contains("summary.json"),
        "{stderr}"
    );
    let events = std::fs::read_to_string(run_dir.join("events.csv")).unwrap();
    assert!(events.contains(",stop,completed"), "{events}");
    let samples = std::fs::read_to_string(run_dir.join("samples.csv")).unwrap();
    let provenance = std::fs::read_to_string(run_dir.join("provenance.json")).unwrap();
    let rows = samples.lines().count() - 1;
    assert!(
        provenance.contains(&format!("\"logged_rows\": {rows}")),
        "every logged row on disk: {rows} rows, {provenance}"
    );
}

//! Where a run's tether starts (docs/controller.md, "Taut start"): a taut run at its own
//! equilibrium, the elastic catenary whose reel-exit tension is the reel-in torque's static
//! tension `−torque_nm / drum_radius_m`; a catenary run at the paper's reference length; and a
//! whole taut run on the simulated plant has no start-up snap.

mod common;

use reel::control::TautParams;
use reel::tether::{Span, TetherProperties};
use rig::config::load_validated;
use rig::experiment::execute::{PreparedRun, RigBuilder, resolve};
use rig::experiment::sim::SimBuilder;
use rig::experiment::{ExperimentFile, PlannedRun};

/// The default drum radius of profiles/rig.toml (m).
const DRUM_RADIUS_M: f64 = 0.10;
/// The pinned tolerance: the plant starts at the static tension within this (N).
const START_TOLERANCE_N: f64 = 1e-6;

fn experiment(file: &str) -> (std::path::PathBuf, ExperimentFile) {
    let source = common::repo_root().join("profiles/experiments").join(file);
    let experiment = load_validated(&source).unwrap();
    (source, experiment)
}

fn prepare(source: std::path::PathBuf, experiment: ExperimentFile) -> PreparedRun {
    let planned = PlannedRun {
        run_name: experiment.name.clone(),
        source,
        experiment,
        repeat: 0,
    };
    let run = resolve(&planned, None).unwrap();
    SimBuilder.prepare(&run).unwrap()
}

fn start_truth(file: &str, edit: impl FnOnce(&mut ExperimentFile)) -> rig::msg::GroundTruth {
    let (source, mut e) = experiment(file);
    edit(&mut e);
    prepare(source, e).backend.truth().unwrap()
}

#[test]
fn taut_runs_start_at_the_torques_static_tension() {
    let static_n = TautParams::default().static_tension_n(DRUM_RADIUS_M);
    assert_eq!(static_n, 26.0);
    for file in [
        "heave-only-taut.toml",
        "hpr-1-taut.toml",
        "hpr-2-taut.toml",
        "still-taut.toml",
    ] {
        let t = start_truth(file, |_| {});
        assert!(
            (t.tension_bottom_n - static_n).abs() < START_TOLERANCE_N,
            "{file}: starts at {} N, static {static_n} N",
            t.tension_bottom_n
        );
        // The hanging tether's weight adds w·Δz at the UAV: dT = w·dz / (1 + T/EA) along an
        // elastic catenary, so T_top − T_bottom = w·Δz to within w·Δz·T/EA (4e-4 N here).
        let weight_n = 0.40 * t.dz_m;
        let stretch_share_n = weight_n * t.tension_top_n / 1.0e5;
        let gain_n = t.tension_top_n - t.tension_bottom_n;
        assert!(
            (gain_n - weight_n).abs() <= stretch_share_n,
            "{file}: {gain_n} N vs w·Δz {weight_n} N"
        );
    }
}

#[test]
fn the_start_follows_the_torque_and_the_drum() {
    let t = start_truth("still-taut.toml", |e| {
        e.taut.insert("torque_nm".into(), toml::Value::Float(-1.2));
    });
    assert!(
        (t.tension_bottom_n - 12.0).abs() < START_TOLERANCE_N,
        "{t:?}"
    );
    // A 0.2 m drum halves the line pull of the default torque.
    let t = start_truth("still-taut.toml", |e| {
        let reel: toml::Table = toml::from_str("drum_radius_m = 0.2").unwrap();
        e.plant.insert("reel".into(), toml::Value::Table(reel));
    });
    assert!(
        (t.tension_bottom_n - 13.0).abs() < START_TOLERANCE_N,
        "{t:?}"
    );
}

#[test]
fn catenary_runs_start_at_the_reference_length() {
    let t = start_truth("heave-only-catenary.toml", |_| {});
    let length_m = reel::reference::reference_length_m(t.dr_m, t.dz_m).unwrap();
    let span = Span {
        dr_m: t.dr_m,
        dz_m: t.dz_m,
        length_m,
    };
    let props = TetherProperties::new(0.40, 1.0e5).unwrap();
    let theory = reel::tether::solve(&span, &props).unwrap();
    assert!(
        (t.tension_top_n - theory.tension_top_n).abs() < 1e-9,
        "{} vs {}",
        t.tension_top_n,
        theory.tension_top_n
    );
    assert!(t.tension_top_n < 3.0, "a hanging catenary, not taut");
}

/// Column `name` of every row of a samples.csv, with `t_s`.
fn column(samples: &str, name: &str) -> Vec<(f64, Option<f64>)> {
    let mut lines = samples.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|line| {
            let cells: Vec<&str> = line.split(',').collect();
            (cells[0].parse().unwrap(), cells[i].parse().ok())
        })
        .collect()
}

#[test]
fn a_taut_run_has_no_start_up_snap() {
    let out = common::scratch("taut_start");
    let root = common::repo_root();
    let file = out.join("still-taut-10s.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"still-taut-10s\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"taut\"\n\
             feedback = \"mocap\"\nseed = 131\nduration_s = 10.0\n",
            root.join("profiles/waves/still.csv").display(),
            root.join("profiles/rig.toml").display()
        ),
    )
    .unwrap();
    let results = out.join("results");
    let run = common::rig(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        results.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(run.status.success(), "{}", common::stderr(&run));
    let dir = std::fs::read_dir(&results)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    assert!(
        !events.contains(",limit,") && !events.contains(",fault,"),
        "{events}"
    );
    let samples = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let static_n = TautParams::default().static_tension_n(DRUM_RADIUS_M);
    // The first tick runs under the runner's default 0 V demand before the controller's first
    // torque (docs/controller.md): the spool slips for 10 ms and rings back, ≈ +12 N for
    // ≈ 0.1 s. Before the fix the slack start snapped to 150–250 N (the 200 N stop).
    for (t_s, tension_n) in column(&samples, "true_tension_bottom_n") {
        let tension_n = tension_n.unwrap();
        assert!(tension_n < static_n + 15.0, "t = {t_s} s: {tension_n} N");
        // Then the stuck spool holds it inside the stiction band, ±breakaway/r = ±1.5 N.
        if (1.0..10.0).contains(&t_s) {
            assert!(
                (tension_n - static_n).abs() <= 1.5 + 1e-6,
                "t = {t_s} s: {tension_n} N"
            );
        }
    }
}

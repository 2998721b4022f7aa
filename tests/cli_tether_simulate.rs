//! `rig tether simulate` end to end: agreement with MoorDyn-C on the committed fixture
//! (tests/fixtures/tether_dynamic/, MoorDyn's OUT.csv and how it was made) and on an unseen
//! scenario run through MoorDyn itself (tests/peers/moordyn_tether_peer.py, PyPI `moordyn`),
//! plus the command's input contract (unknown keys, located errors, `--nodes`).

mod common;

use std::f64::consts::PI;
use std::path::Path;

/// Agreement required by issue #10: tensions within 2 % RMS of the mean tension, angles 0.5°.
const TENSION_RMS_OF_MEAN: f64 = 0.02;
const ANGLE_RMS_DEG: f64 = 0.5;

/// The named columns of an OUT.csv.
fn read_columns(path: &Path) -> Vec<(String, Vec<f64>)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut columns: Vec<(String, Vec<f64>)> = header.into_iter().map(|h| (h, vec![])).collect();
    for line in lines {
        for (field, (_, column)) in line.split(',').zip(columns.iter_mut()) {
            column.push(field.parse().unwrap());
        }
    }
    columns
}

fn column<'a>(columns: &'a [(String, Vec<f64>)], name: &str) -> &'a [f64] {
    &columns.iter().find(|(n, _)| n == name).unwrap().1
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

/// Compares our OUT.csv with MoorDyn's, prints the figures and asserts the tolerances.
fn assert_agrees(ours: &Path, moordyn: &Path, what: &str) {
    let (a, b) = (read_columns(ours), read_columns(moordyn));
    assert_eq!(column(&a, "t_s"), column(&b, "t_s"), "{what}: rows differ");
    for name in ["tension_top_n", "tension_bottom_n"] {
        let reference = column(&b, name);
        let mean = reference.iter().sum::<f64>() / reference.len() as f64;
        let err = rms(column(&a, name), reference) / mean.abs();
        eprintln!(
            "{what}: {name} RMS {:.3} % of the mean {mean:.4} N",
            err * 100.0
        );
        assert!(
            err <= TENSION_RMS_OF_MEAN,
            "{what}: {name} {:.3} %",
            err * 100.0
        );
    }
    for name in ["arrival_angle_deg", "departure_angle_deg"] {
        let err = rms(column(&a, name), column(&b, name));
        eprintln!("{what}: {name} RMS {err:.4}°");
        assert!(err <= ANGLE_RMS_DEG, "{what}: {name} {err}°");
    }
}

fn simulate(line: &Path, motion: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "tether",
        "simulate",
        "--line",
        line.to_str().unwrap(),
        "--motion",
        motion.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    common::rig(&args)
}

#[test]
fn agrees_with_moordyn_on_the_fixture() {
    let fixture = common::fixtures().join("tether_dynamic");
    let out = common::scratch("cli_tether_simulate_fixture").join("out.csv");
    let started = std::time::Instant::now();
    let run = simulate(
        &fixture.join("LINE.toml"),
        &fixture.join("MOTION.csv"),
        &out,
        &[],
    );
    eprintln!(
        "fixture: 60 s simulated in {:.3} s wall (this build)",
        started.elapsed().as_secs_f64()
    );
    assert!(run.status.success(), "{}", common::stderr(&run));
    assert_agrees(&out, &fixture.join("OUT.csv"), "fixture");
}

/// A 36 m outdoor tether to a wandering UAV, 40 segments, the reel keeping 5 % slack over the
/// chord; 20 s at 100 Hz, faded in over 2 s from rest. Not the fixture's kind of numbers: longer,
/// lighter damped segments (ζ_seg ≈ 0.26), a three-dimensional top motion.
fn outdoor_motion() -> String {
    let mut text =
        String::from("t_s,bottom_x_m,bottom_y_m,bottom_z_m,top_x_m,top_y_m,top_z_m,length_m\n");
    for k in 0..=2000 {
        let t = k as f64 * 0.01;
        let s = (t / 2.0).min(1.0);
        let ramp = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let top = [
            22.0 + ramp * (1.2 * (2.0 * PI * t / 13.0).sin() + 0.3 * (2.0 * PI * t / 3.1).sin()),
            ramp * 0.9 * (2.0 * PI * t / 17.0 + 0.7).sin(),
            26.0 + ramp * 0.7 * (2.0 * PI * t / 9.0 + 1.9).sin(),
        ];
        let chord = (top[0] * top[0] + top[1] * top[1] + top[2] * top[2]).sqrt();
        text.push_str(&format!(
            "{t:.2},0,0,0,{:.10},{:.10},{:.10},{:.10}\n",
            top[0],
            top[1],
            top[2],
            1.05 * chord
        ));
    }
    text
}

const OUTDOOR_LINE: &str = "# a 36 m outdoor tether (the fixture's cable)\n\
    mass_kg_per_m = 0.0408\ndiameter_m = 0.0045\nea_n = 100000.0\ndamping_ns = 15.0\n\
    cd_normal = 1.2\ncd_axial = 0.008\nca_normal = 1.0\nca_axial = 0.0\nsegments = 40\n";

#[test]
fn agrees_with_moordyn_run_here_on_an_outdoor_tether() {
    if !common::require_peer("moordyn", "MoorDyn-C (PyPI moordyn)") {
        return;
    }
    let dir = common::scratch("cli_tether_simulate_outdoor");
    let (line, motion) = (dir.join("LINE.toml"), dir.join("MOTION.csv"));
    std::fs::write(&line, OUTDOOR_LINE).unwrap();
    std::fs::write(&motion, outdoor_motion()).unwrap();
    let script = common::repo_root().join("tests/peers/moordyn_tether_peer.py");
    let reference = dir.join("moordyn.csv");
    let peer = std::process::Command::new("python3")
        .arg(&script)
        .args([&line, &motion, &reference])
        .output()
        .unwrap();
    eprintln!("{}", String::from_utf8_lossy(&peer.stderr).trim());
    assert!(peer.status.success(), "MoorDyn peer failed");
    let ours = dir.join("ours.csv");
    let run = simulate(&line, &motion, &ours, &[]);
    assert!(run.status.success(), "{}", common::stderr(&run));
    assert_agrees(&ours, &reference, "outdoor 36 m, 40 segments");
}

#[test]
fn nodes_and_segments_options_shape_the_output() {
    let fixture = common::fixtures().join("tether_dynamic");
    let dir = common::scratch("cli_tether_simulate_nodes");
    let motion = dir.join("MOTION.csv");
    let text = std::fs::read_to_string(fixture.join("MOTION.csv")).unwrap();
    let head: Vec<&str> = text.lines().take(51).collect();
    std::fs::write(&motion, head.join("\n")).unwrap();
    let out = dir.join("out.csv");
    let run = simulate(
        &fixture.join("LINE.toml"),
        &motion,
        &out,
        &["--segments", "7", "--nodes"],
    );
    assert!(run.status.success(), "{}", common::stderr(&run));
    let columns = read_columns(&out);
    assert_eq!(columns.len(), 5 + 3 * 8);
    assert_eq!(columns[5].0, "node0_x_m");
    assert_eq!(columns[28].0, "node7_z_m");
    assert_eq!(columns[0].1.len(), 50);
    // Node 7 is the top end, fixed at (2.6, 0, 5.0).
    assert!(column(&columns, "node7_z_m").iter().all(|z| *z == 5.0));
}

#[test]
fn bad_input_exits_2_naming_the_file_and_the_key_or_line() {
    let fixture = common::fixtures().join("tether_dynamic");
    let dir = common::scratch("cli_tether_simulate_bad");
    let line = dir.join("LINE.toml");
    let good = std::fs::read_to_string(fixture.join("LINE.toml")).unwrap();
    std::fs::write(&line, format!("{good}colour = \"red\"\n")).unwrap();
    let out = dir.join("out.csv");
    let run = simulate(&line, &fixture.join("MOTION.csv"), &out, &[]);
    assert_eq!(run.status.code(), Some(2));
    let err = common::stderr(&run);
    assert!(
        err.contains("LINE.toml") && err.contains("unknown field `colour`"),
        "{err}"
    );

    std::fs::write(&line, good.replace("ea_n = 100000.0", "ea_n = -1.0")).unwrap();
    let run = simulate(&line, &fixture.join("MOTION.csv"), &out, &[]);
    assert_eq!(run.status.code(), Some(2));
    assert!(
        common::stderr(&run).contains("ea_n must be > 0"),
        "{}",
        common::stderr(&run)
    );

    let motion = dir.join("MOTION.csv");
    std::fs::write(
        &motion,
        "t_s,bottom_x_m,bottom_y_m,bottom_z_m,top_x_m,top_y_m,top_z_m,length_m\n\
         0,0,0,0,2.6,0,5,5.8\n0.01,0,0,0,2.6,0,5,5.8\n0.03,0,0,0,2.6,0,5,5.8\n",
    )
    .unwrap();
    let run = simulate(&fixture.join("LINE.toml"), &motion, &out, &[]);
    assert_eq!(run.status.code(), Some(2));
    let err = common::stderr(&run);
    assert!(
        err.contains("MOTION.csv:4: the rows are not at a fixed step"),
        "{err}"
    );
}

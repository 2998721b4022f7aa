//! `rig ik`, `rig fk` and `rig profile check` end to end, on `profiles/rig.toml`.

mod common;

use std::path::Path;

use common::{stderr, stdout};

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "{}{}", stdout(out), stderr(out));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), 3, "{v}");
    [f(&a[0]), f(&a[1]), f(&a[2])]
}

#[test]
fn ik_json_has_every_key_and_consistent_values() {
    let doc = json(&common::rig(&[
        "ik", "--heave", "0.5", "--pitch", "10", "--roll", "-5", "--json",
    ]));
    let keys = [
        "slider_m",
        "pose",
        "rail_xy_m",
        "slider_joint_m",
        "platform_joint_m",
        "revolute_axis",
        "link_length_m",
    ];
    let obj = doc.as_object().unwrap();
    assert_eq!(obj.len(), keys.len(), "{doc}");
    for k in keys {
        assert!(obj.contains_key(k), "missing {k}: {doc}");
    }
    let pose = &doc["pose"];
    for k in ["x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad"] {
        assert!(pose[k].is_f64(), "pose.{k}: {doc}");
    }
    assert!((f(&pose["pitch_rad"]) - 10f64.to_radians()).abs() < 1e-12);
    assert!((f(&pose["roll_rad"]) + 5f64.to_radians()).abs() < 1e-12);
    let link = f(&doc["link_length_m"]);
    let sliders = vec3(&doc["slider_m"]);
    for i in 0..3 {
        let s = vec3(&doc["slider_joint_m"][i]);
        let b = vec3(&doc["platform_joint_m"][i]);
        let u = vec3(&doc["revolute_axis"][i]);
        let rail = doc["rail_xy_m"][i].as_array().unwrap();
        // S joint on its rail at the slider height; link length; link in the R joint's plane.
        assert!((s[0] - f(&rail[0])).abs() < 1e-12 && (s[1] - f(&rail[1])).abs() < 1e-12);
        assert!((s[2] - sliders[i]).abs() < 1e-12);
        let d = [s[0] - b[0], s[1] - b[1], s[2] - b[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        assert!((len - link).abs() < 1e-9, "leg {i}: {len} vs {link}");
        assert!((d[0] * u[0] + d[1] * u[1] + d[2] * u[2]).abs() < 1e-9);
    }
}

#[test]
fn ik_of_pure_heave_moves_every_slider_by_the_heave() {
    let a = json(&common::rig(&[
        "ik", "--heave", "0", "--pitch", "0", "--roll", "0", "--json",
    ]));
    let b = json(&common::rig(&[
        "ik",
        "--heave=-0.75",
        "--pitch",
        "0",
        "--roll",
        "0",
        "--json",
    ]));
    let (sa, sb) = (vec3(&a["slider_m"]), vec3(&b["slider_m"]));
    for i in 0..3 {
        assert!((sb[i] - sa[i] + 0.75).abs() < 1e-12, "{sa:?} {sb:?}");
    }
}

#[test]
fn fk_round_trips_the_ik_sliders() {
    let ik = json(&common::rig(&[
        "ik", "--heave", "-0.8", "--pitch", "-15", "--roll", "20", "--json",
    ]));
    let s = vec3(&ik["slider_m"]);
    let arg = format!("{:.17},{:.17},{:.17}", s[0], s[1], s[2]);
    let fk = json(&common::rig(&["fk", "--sliders", &arg, "--json"]));
    for k in ["x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad"] {
        assert!(
            (f(&fk[k]) - f(&ik["pose"][k])).abs() < 1e-9,
            "{k}: fk {fk} ik {}",
            ik["pose"]
        );
    }
    // The readable form runs too.
    let out = common::rig(&["fk", "--sliders", &arg]);
    assert!(
        out.status.success() && stdout(&out).contains("pitch -15.0000°"),
        "{}",
        stdout(&out)
    );
}

#[test]
fn unreachable_pose_exits_1_naming_the_limit() {
    let out = common::rig(&["ik", "--heave", "2.5", "--pitch", "0", "--roll", "0"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("slider travel max") && err.contains("0.5000 m beyond"),
        "{err}"
    );
}

#[test]
fn a_bad_rig_file_exits_2_naming_file_and_key() {
    let dir = common::scratch("cli_kinematics_bad_rig");
    let text = std::fs::read_to_string(common::repo_root().join("profiles/rig.toml")).unwrap();
    let bad = dir.join("rig.toml");
    std::fs::write(&bad, text.replace("max_speed_mps = ", "max_speed_mps = -")).unwrap();
    let out = common::rig(&[
        "ik",
        "--heave",
        "0",
        "--pitch",
        "0",
        "--roll",
        "0",
        "--rig",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("rig.toml") && err.contains("mechanism.limits.max_speed_mps"),
        "{err}"
    );
}

/// Writes a profile of `rows` (t_s, heave_m, pitch_deg, roll_deg).
fn write_profile(path: &Path, rows: impl Iterator<Item = (f64, f64, f64, f64)>) {
    let mut text = String::from("# generator: test\nt_s,heave_m,pitch_deg,roll_deg\n");
    for (t, h, p, r) in rows {
        text.push_str(&format!("{t:.2},{h:.6},{p:.6},{r:.6}\n"));
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn profile_check_passes_a_feasible_profile() {
    let dir = common::scratch("cli_kinematics_feasible");
    let path = dir.join("ok.csv");
    let w = 2.0 * std::f64::consts::PI / 10.0;
    write_profile(
        &path,
        (0..=3000).map(|k| {
            let t = k as f64 * 0.01;
            (
                t,
                1.0 * (w * t).sin(),
                17.0 * (w * t).sin(),
                21.0 * (0.8 * w * t).sin(),
            )
        }),
    );
    let out = common::rig(&["profile", "check", path.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    assert!(
        stdout(&out).contains("3001 setpoints") && stdout(&out).contains("feasible"),
        "{}",
        stdout(&out)
    );
}

#[test]
fn profile_check_reports_every_violation_first_one_first() {
    let dir = common::scratch("cli_kinematics_infeasible");
    let path = dir.join("bad.csv");
    // Heave 2.3 m amplitude over a 5 s period: past the travel at both ends, and too fast.
    let w = 2.0 * std::f64::consts::PI / 5.0;
    write_profile(
        &path,
        (0..=2000).map(|k| (k as f64 * 0.01, 2.3 * (w * k as f64 * 0.01).sin(), 0.0, 0.0)),
    );
    let out = common::rig(&["profile", "check", path.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    let text = stdout(&out);
    assert!(text.contains("INFEASIBLE"), "{text}");
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| l.trim_start().starts_with("t = "))
        .collect();
    assert!(
        lines.iter().any(|l| l.contains("slider travel max")),
        "{text}"
    );
    assert!(
        lines.iter().any(|l| l.contains("slider travel min")),
        "{text}"
    );
    assert!(
        lines.iter().any(|l| l.contains("slider speed max")),
        "{text}"
    );
    // Long runs are grouped into one line each, with their extent and worst value.
    assert!(lines.len() < 40, "{text}");
    assert!(lines.iter().any(|l| l.contains("setpoints):")), "{text}");
    let times: Vec<f64> = lines
        .iter()
        .map(|l| {
            l.trim_start()["t = ".len()..]
                .split(' ')
                .next()
                .unwrap()
                .parse()
                .unwrap()
        })
        .collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
}

#[test]
fn profile_check_of_a_malformed_file_exits_2_with_file_and_line() {
    let dir = common::scratch("cli_kinematics_malformed");
    let path = dir.join("broken.csv");
    std::fs::write(
        &path,
        "t_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n0.01,abc,0,0\n",
    )
    .unwrap();
    let out = common::rig(&["profile", "check", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("broken.csv:3"), "{}", stderr(&out));
}

#[test]
fn every_stored_wave_profile_passes_the_check() {
    let dir = common::repo_root().join("profiles/waves");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "csv") {
            let out = common::rig(&["profile", "check", path.to_str().unwrap()]);
            assert_eq!(
                out.status.code(),
                Some(0),
                "{}:\n{}{}",
                path.display(),
                stdout(&out),
                stderr(&out)
            );
            checked += 1;
        }
    }
    assert!(checked >= 6, "only {checked} profiles in {}", dir.display());
}

#[test]
fn profile_check_of_an_absurd_duration_exits_2_instead_of_walking_it() {
    // Two rows 1e8 s apart (the format refuses times beyond ±1e9 s): without the bound the check
    // would walk ~1e10 setpoints.
    let dir = common::scratch("cli_kinematics_absurd_duration");
    let path = dir.join("forever.csv");
    std::fs::write(
        &path,
        "t_s,heave_m,pitch_deg,roll_deg\n0,0,0,0\n1e8,0,0,0\n",
    )
    .unwrap();
    let out = common::rig(&["profile", "check", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("forever.csv") && stderr(&out).contains("setpoints"),
        "{}",
        stderr(&out)
    );
}

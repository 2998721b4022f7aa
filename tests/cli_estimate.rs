//! `rig estimate` against the filterpy fixtures, its bad-input handling, and `rig tune` on a
//! synthetic run with ground truth.

mod common;

use std::fmt::Write as _;
use std::path::Path;

use reel::estimate::{
    KalmanSigmas, TwiddleTrace, rmse_against_truth, run_first_order_hold, run_rmse,
};

/// Reads a CSV (skipping `#` lines) into its header and rows of strings.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap()
}

fn compare_with_fixture(name: &str, filter: Option<&Path>) {
    let dir = common::scratch(&format!("cli_estimate_{name}"));
    let input = common::fixtures().join(name);
    let output = dir.join("out.csv");
    let mut args = vec![
        "estimate",
        "--input",
        input.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ];
    if let Some(f) = filter {
        args.extend(["--filter", f.to_str().unwrap()]);
    }
    let run = common::rig(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (want_h, want) = read_csv(&input);
    let (got_h, got) = read_csv(&output);
    assert_eq!(
        got_h,
        [
            "t_s",
            "est_dz_m",
            "est_dzdot_mps",
            "est_dzddot_mps2",
            "est_mu1_mps2",
            "est_mu2_mps2"
        ]
    );
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        for (j, name) in got_h.iter().enumerate() {
            let gv: f64 = g[j].parse().unwrap();
            let wv: f64 = w[column(&want_h, name)].parse().unwrap();
            assert!(
                (gv - wv).abs() <= 1e-9,
                "{name} row {i} column {name}: {gv} vs {wv}"
            );
        }
    }
}

#[test]
fn estimate_matches_the_paper_sigmas_fixture() {
    compare_with_fixture("kalman_paper_sigmas.csv", None);
}

#[test]
fn estimate_matches_the_soft_sigmas_fixture_with_a_filter_file() {
    let dir = common::scratch("cli_estimate_soft_filter");
    let f = dir.join("soft.toml");
    std::fs::write(
        &f,
        "sigma_z = 0.002\nsigma_zdot = 0.01\nsigma_zddot = 0.5\nsigma_mu1 = 0.001\n\
         sigma_mu2 = 0.001\nsigma_acc1 = 0.05\nsigma_acc2 = 0.03\nsigma_dgps = 0.01\n",
    )
    .unwrap();
    compare_with_fixture("kalman_soft_sigmas.csv", Some(&f));
}

fn estimate_fails(dir: &Path, input_text: &str, filter_text: Option<&str>) -> String {
    let input = dir.join("in.csv");
    std::fs::write(&input, input_text).unwrap();
    let output = dir.join("out.csv");
    let mut args = vec![
        "estimate".to_string(),
        "--input".into(),
        input.display().to_string(),
        "--output".into(),
        output.display().to_string(),
    ];
    if let Some(f) = filter_text {
        let path = dir.join("f.toml");
        std::fs::write(&path, f).unwrap();
        args.extend(["--filter".into(), path.display().to_string()]);
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let run = common::rig(&args);
    assert_eq!(run.status.code(), Some(2), "{run:?}");
    String::from_utf8_lossy(&run.stderr).into_owned()
}

#[test]
fn bad_input_exits_2_naming_file_line_and_key() {
    let dir = common::scratch("cli_estimate_bad");
    let head = "# comment\nt_s,dgps_dz_m,acc1_mps2,acc2_mps2\n0,5,0,0\n";
    let e = estimate_fails(&dir, &format!("{head}0.01,,abc,0\n"), None);
    assert!(e.contains("in.csv:4") && e.contains("acc1_mps2"), "{e}");
    let e = estimate_fails(&dir, &format!("{head}0.01,NaN,0,0\n"), None);
    assert!(e.contains("in.csv:4") && e.contains("dgps_dz_m"), "{e}");
    let e = estimate_fails(&dir, "t_s,dgps_dz_m,acc2_mps2\n0,1,0\n", None);
    assert!(e.contains("acc1_mps2"), "{e}");
    let e = estimate_fails(&dir, &format!("{head}0.01,,0,0\n0.5,,0,0\n"), None);
    assert!(e.contains("interval"), "{e}");
    let ok = format!("{head}0.01,,0,0\n");
    let e = estimate_fails(&dir, &ok, Some("sigma_z = 0.1\nsigma_zz = 1\n"));
    assert!(e.contains("f.toml") && e.contains("sigma_zz"), "{e}");
    let e = estimate_fails(&dir, &ok, Some("sigma_acc1 = -1\n"));
    assert!(e.contains("f.toml") && e.contains("sigma_acc1"), "{e}");
}

/// A deterministic standard normal (LCG + Box–Muller), so the test needs no RNG crate.
struct Gauss(u64);

impl Gauss {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// 120 s at 100 Hz of a two-tone heave, accelerometers with bias and noise, 4 Hz dGPS with noise.
fn synthetic_run(dir: &Path) -> TwiddleTrace {
    let dt = 0.01;
    let mut g = Gauss(7);
    let mut trace = TwiddleTrace {
        dt_s: dt,
        ..TwiddleTrace::default()
    };
    let mut csv = String::from("t_s,dgps_dz_m,acc1_mps2,acc2_mps2,true_dz_m,other\n");
    let tones = [
        (0.8, std::f64::consts::TAU / 9.0),
        (0.25, std::f64::consts::TAU / 3.7),
    ];
    for k in 0..12_000 {
        let t = k as f64 * dt;
        let z = 5.0 + tones.iter().map(|(a, w)| a * (w * t).sin()).sum::<f64>();
        let acc = -tones
            .iter()
            .map(|(a, w)| a * w * w * (w * t).sin())
            .sum::<f64>();
        let dgps = (k % 25 == 0).then(|| z + 0.01 * g.next());
        let a1 = acc + 0.15 + 0.05 * g.next();
        let a2 = acc - 0.08 + 0.03 * g.next();
        let d = dgps.map_or(String::new(), |v| format!("{v}"));
        let _ = writeln!(csv, "{t},{d},{a1},{a2},{z},x");
        trace.dgps_dz_m.push(dgps);
        trace.acc1_mps2.push(a1);
        trace.acc2_mps2.push(a2);
        trace.true_dz_m.push(z);
    }
    std::fs::write(dir.join("samples.csv"), csv).unwrap();
    // `{}` round-trips f64 exactly, so the file holds the same values as `trace`.
    trace
}

#[test]
fn tune_lowers_the_cost_and_beats_a_first_order_hold() {
    let dir = common::scratch("cli_estimate_tune");
    let trace = synthetic_run(&dir);
    let out = dir.join("tuned.toml");
    let run = common::rig(&[
        "tune",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains("cost history"), "{stdout}");
    // The written file is a valid --filter file (the comments are TOML comments).
    let text = std::fs::read_to_string(&out).unwrap();
    let value: toml::Table = toml::from_str(&text).unwrap();
    let get = |k: &str| value[k].as_float().unwrap();
    let tuned = KalmanSigmas {
        z: get("sigma_z"),
        zdot: get("sigma_zdot"),
        zddot: get("sigma_zddot"),
        mu1: get("sigma_mu1"),
        mu2: get("sigma_mu2"),
        acc1: get("sigma_acc1"),
        acc2: get("sigma_acc2"),
        dgps: get("sigma_dgps"),
    };
    assert_eq!(value.len(), 8);
    assert_eq!(tuned.dgps, 0.01);
    let start_cost = run_rmse(&trace, &KalmanSigmas::default()).unwrap();
    let tuned_cost = run_rmse(&trace, &tuned).unwrap();
    let foh = rmse_against_truth(&trace, &run_first_order_hold(&trace)).unwrap();
    eprintln!("start {start_cost:.5} m, tuned {tuned_cost:.5} m, first-order hold {foh:.5} m");
    assert!(tuned_cost <= start_cost, "{tuned_cost} > {start_cost}");
    assert!(tuned_cost < foh, "tuned {tuned_cost} vs FOH {foh}");
    // The tuned file drives `rig estimate`.
    let est = dir.join("est.csv");
    let run = common::rig(&[
        "estimate",
        "--input",
        dir.join("samples.csv").to_str().unwrap(),
        "--output",
        est.to_str().unwrap(),
        "--filter",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

#[test]
fn tune_without_truth_exits_2() {
    let dir = common::scratch("cli_estimate_tune_no_truth");
    std::fs::write(
        dir.join("samples.csv"),
        "t_s,dgps_dz_m,acc1_mps2,acc2_mps2\n0,1,0,0\n0.01,,0,0\n",
    )
    .unwrap();
    let run = common::rig(&["tune", dir.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("true_dz_m"));
}

/// A 2 s trace at 100 Hz with accelerometers and truth but no dGPS sample at all.
fn trace_without_dgps(truth: bool) -> String {
    let mut text = String::from("t_s,dgps_dz_m,acc1_mps2,acc2_mps2");
    text.push_str(if truth { ",true_dz_m\n" } else { "\n" });
    for i in 0..200 {
        let t = i as f64 * 0.01;
        let acc = 0.3 * (2.0 * t).sin();
        text.push_str(&format!("{t},,{acc},{acc}"));
        text.push_str(if truth { ",3.6\n" } else { "\n" });
    }
    text
}

/// Regression (issue #8 J): a trace whose `dgps_dz_m` is entirely empty was filtered from the
/// initial state alone (exit 0, Δz drifting to −6.16 m against a true 3.6 m).
#[test]
fn estimate_without_any_dgps_sample_exits_2() {
    let dir = common::scratch("cli_estimate_no_dgps");
    let e = estimate_fails(&dir, &trace_without_dgps(false), None);
    assert!(
        e.contains(
            "in.csv: column `dgps_dz_m` has no sample: the filter needs at least one dGPS fix"
        ),
        "{e}"
    );
    assert!(!dir.join("out.csv").exists(), "no output written");
}

/// Regression (issue #8 J): `rig tune` on such a folder wrote sigmas tuned to an RMSE of 4.08 m.
#[test]
fn tune_without_any_dgps_sample_exits_2() {
    let dir = common::scratch("cli_estimate_tune_no_dgps");
    std::fs::write(dir.join("samples.csv"), trace_without_dgps(true)).unwrap();
    let run = common::rig(&["tune", dir.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(2), "{run:?}");
    let e = String::from_utf8_lossy(&run.stderr);
    assert!(
        e.contains("samples.csv: column `dgps_dz_m` has no sample"),
        "{e}"
    );
    assert!(!dir.join("kalman_tuned.toml").exists());
}

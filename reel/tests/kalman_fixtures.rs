//! Golden tests: the relative-altitude filter against filterpy 2.0.0
//! (`tests/fixtures/kalman_*.csv`, copied from the shared fixtures), every state of every row to
//! 1e-9 absolute.

use reel::estimate::{KalmanSigmas, RelativeAltitudeFilter};

const TOLERANCE: f64 = 1e-9;

/// One fixture row: t, dGPS sample, acc1, acc2 and the five expected states.
type Row = (f64, Option<f64>, f64, f64, [f64; 5]);

struct Fixture {
    sigmas: KalmanSigmas,
    rows: Vec<Row>,
}

fn load(name: &str) -> Fixture {
    let path = format!("{}/../tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut sigmas = None;
    let mut rows = Vec::new();
    let mut header_seen = false;
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("# sigmas:") {
            sigmas = Some(parse_sigmas(rest));
            continue;
        }
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        if !header_seen {
            assert_eq!(
                line,
                "t_s,dgps_dz_m,acc1_mps2,acc2_mps2,true_dz_m,est_dz_m,est_dzdot_mps,\
                 est_dzddot_mps2,est_mu1_mps2,est_mu2_mps2"
            );
            header_seen = true;
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| f[i].parse::<f64>().unwrap();
        let dgps = (!f[1].is_empty()).then(|| num(1));
        rows.push((
            num(0),
            dgps,
            num(2),
            num(3),
            [num(5), num(6), num(7), num(8), num(9)],
        ));
    }
    Fixture {
        sigmas: sigmas.expect("sigmas line"),
        rows,
    }
}

/// Parses `{"z": 0.0133, "zd": ..., ...}` from the fixture header.
fn parse_sigmas(json: &str) -> KalmanSigmas {
    let body = json.trim().trim_start_matches('{').trim_end_matches('}');
    let mut s = KalmanSigmas::default();
    let mut seen = 0;
    for pair in body.split(',') {
        let (k, v) = pair.split_once(':').unwrap();
        let v: f64 = v.trim().parse().unwrap();
        match k.trim().trim_matches('"') {
            "z" => s.z = v,
            "zd" => s.zdot = v,
            "zdd" => s.zddot = v,
            "mu1" => s.mu1 = v,
            "mu2" => s.mu2 = v,
            "acc1" => s.acc1 = v,
            "acc2" => s.acc2 = v,
            "dgps" => s.dgps = v,
            other => panic!("unknown sigma {other}"),
        }
        seen += 1;
    }
    assert_eq!(seen, 8);
    s
}

fn check(name: &str) -> Fixture {
    let fx = load(name);
    assert_eq!(fx.rows.len(), 3000, "{name}: rows");
    let initial = fx.rows[0].1.expect("row 0 has a dGPS sample");
    let mut f = RelativeAltitudeFilter::new(&fx.sigmas, 0.01, initial).unwrap();
    let mut worst = 0.0f64;
    for (i, (t, dgps, a1, a2, want)) in fx.rows.iter().enumerate() {
        let e = f.step(*dgps, *a1, *a2);
        let got = [e.dz_m, e.dz_dot_mps, e.dz_ddot_mps2, e.mu1_mps2, e.mu2_mps2];
        for s in 0..5 {
            let err = (got[s] - want[s]).abs();
            worst = worst.max(err);
            assert!(
                err <= TOLERANCE,
                "{name} row {i} (t = {t}) state {s}: got {} want {} (|err| {err:e})",
                got[s],
                want[s]
            );
        }
    }
    eprintln!("{name}: worst |error| over all states and rows = {worst:e}");
    fx
}

#[test]
fn paper_sigmas_match_filterpy() {
    let fx = check("kalman_paper_sigmas.csv");
    assert_eq!(
        fx.sigmas,
        KalmanSigmas::default(),
        "Default is the paper's set"
    );
}

#[test]
fn soft_sigmas_match_filterpy() {
    check("kalman_soft_sigmas.csv");
}

use super::equilibrium::discrete_equilibrium;
use super::*;
use crate::tether::{self, Span, TetherProperties};

/// The fixture's line (tests/fixtures/tether_dynamic/LINE.toml).
fn line() -> LineProperties {
    LineProperties {
        mass_kg_per_m: 0.0408,
        diameter_m: 0.0045,
        ea_n: 1e5,
        damping_ns: 15.0,
        cd_normal: 1.2,
        cd_axial: 0.008,
        ca_normal: 1.0,
        ca_axial: 0.0,
        air_density_kg_m3: 1.225,
        gravity_mps2: 9.80665,
        wind_mps: [0.0; 3],
    }
}

fn ends(length_m: f64) -> EndPoints {
    EndPoints {
        bottom_m: [0.0, 0.0, 0.0],
        top_m: [2.6, 0.0, 5.0],
        length_m,
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn the_discrete_equilibrium_tends_to_the_elastic_catenary() {
    // Compared: H and the end tensions of the discrete chain (V at the end segments' mid-points
    // extrapolated by half a segment's weight) against `tether::solve`; O(1/N²).
    let p = line();
    let e = ends(5.8);
    let span = Span {
        dr_m: 2.6,
        dz_m: 5.0,
        length_m: 5.8,
    };
    let cat = tether::solve(
        &span,
        &TetherProperties::new(p.weight_n_per_m(), p.ea_n).unwrap(),
    )
    .unwrap();
    let mut previous = f64::INFINITY;
    for n in [20, 200, 4000] {
        let eq = discrete_equilibrium(&e, n, p.ea_n, p.weight_n_per_m()).unwrap();
        let wl = p.weight_n_per_m() * 5.8 / n as f64;
        let v_bottom = eq.v_bottom_segment_n - 0.5 * wl;
        let err = rel(eq.horizontal_tension_n, cat.horizontal_tension_n)
            .max(rel(v_bottom, cat.v_bottom_n));
        assert!(err < previous / 50.0, "N = {n}: {err:e} after {previous:e}");
        previous = err;
        assert!(eq.closure_m < 1e-12, "{}", eq.closure_m);
    }
    assert!(previous < 1e-6, "N = 4000: {previous:e}");
}

#[test]
fn at_rest_in_equilibrium_it_stays_there() {
    let mut t = LumpedMassTether::in_equilibrium(line(), 20, &ends(5.8), 1e-3).unwrap();
    let start: Vec<[f64; 3]> = (0..=20).map(|i| t.node_position_m(i)).collect();
    let tension = t.tension_top_n();
    for _ in 0..200 {
        t.advance(&ends(5.8), 0.01).unwrap();
    }
    for (i, p) in start.iter().enumerate() {
        let q = t.node_position_m(i);
        let d = (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max);
        assert!(d < 1e-9, "node {i} moved {d} m");
    }
    assert!(rel(t.tension_top_n(), tension) < 1e-9);
}

#[test]
fn from_a_disturbed_start_it_settles_to_the_discrete_equilibrium() {
    // Start in the equilibrium of a 5.85 m tether, then hold the length at 5.8 m (a sudden
    // reel-in of 5 cm): the chain must settle to the 5.8 m discrete equilibrium, every segment's
    // tension to 1e-6. The sag and pendulum modes have almost no physical damping (quadratic air
    // drag, axial-only BA); 0.1 s implicit steps damp them numerically within 300 s simulated.
    let p = line();
    let mut t = LumpedMassTether::in_equilibrium(p, 20, &ends(5.85), 0.1).unwrap();
    for _ in 0..3000 {
        t.advance(&ends(5.8), 0.1).unwrap();
    }
    let eq = discrete_equilibrium(&ends(5.8), 20, p.ea_n, p.weight_n_per_m()).unwrap();
    for (j, expected) in eq.segment_tensions_n.iter().enumerate() {
        let got = t.segment_tension_n(j);
        assert!(
            rel(got, *expected) < 1e-6,
            "segment {j}: {got} vs {expected}"
        );
    }
    for i in 0..=20 {
        let (a, b) = (t.node_position_m(i), eq.nodes_m[i]);
        let d = (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max);
        assert!(d < 1e-9, "node {i}: {d} m");
    }
}

#[test]
fn with_fixed_ends_the_energy_never_grows() {
    let mut p = line();
    p.cd_normal = 0.0;
    p.cd_axial = 0.0;
    let mut t = LumpedMassTether::in_equilibrium(p, 20, &ends(6.0), 1e-3).unwrap();
    // A sudden shorter length stores elastic energy; it must only be dissipated.
    t.advance(&ends(5.7), 0.01).unwrap();
    let mut energy = t.energy_j();
    let first = energy;
    for _ in 0..500 {
        t.advance(&ends(5.7), 0.01).unwrap();
        let now = t.energy_j();
        assert!(now <= energy + 1e-12 * first.abs(), "{now} after {energy}");
        energy = now;
    }
    assert!(energy < first, "no dissipation: {energy} vs {first}");
}

#[test]
fn the_mass_follows_the_unstretched_length() {
    let p = line();
    let mut t = LumpedMassTether::in_equilibrium(p, 20, &ends(5.8), 1e-3).unwrap();
    for k in 1..=100 {
        let length = 5.8 + 0.004 * k as f64;
        t.advance(&ends(length), 0.01).unwrap();
        assert!(rel(t.total_mass_kg(), p.mass_kg_per_m * length) < 1e-12);
        assert_eq!(t.length_m(), length);
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let mut p = line();
    p.mass_kg_per_m = 0.0;
    let err = LumpedMassTether::in_equilibrium(p, 20, &ends(5.8), 1e-3).unwrap_err();
    assert!(
        matches!(
            err,
            DynamicsError::OutOfRange {
                name: "mass_kg_per_m",
                ..
            }
        ),
        "{err}"
    );
    let mut p = line();
    p.ea_n = f64::NAN;
    let err = LumpedMassTether::in_equilibrium(p, 20, &ends(5.8), 1e-3).unwrap_err();
    assert!(
        matches!(err, DynamicsError::NonFinite { name: "ea_n", .. }),
        "{err}"
    );
    let err = LumpedMassTether::in_equilibrium(line(), 0, &ends(5.8), 1e-3).unwrap_err();
    assert_eq!(err, DynamicsError::NoSegments);
    let err = LumpedMassTether::in_equilibrium(line(), 20, &ends(-1.0), 1e-3).unwrap_err();
    assert!(
        matches!(
            err,
            DynamicsError::OutOfRange {
                name: "length_m",
                ..
            }
        ),
        "{err}"
    );
    let err = LumpedMassTether::in_equilibrium(line(), 20, &ends(5.8), 0.0).unwrap_err();
    assert!(matches!(err, DynamicsError::BadStep { .. }), "{err}");
    let vertical = EndPoints {
        bottom_m: [0.0; 3],
        top_m: [0.0, 0.0, 5.0],
        length_m: 5.8,
    };
    let err = LumpedMassTether::in_equilibrium(line(), 20, &vertical, 1e-3).unwrap_err();
    assert!(matches!(err, DynamicsError::NoEquilibrium { .. }), "{err}");
    let mut t = LumpedMassTether::in_equilibrium(line(), 20, &ends(5.8), 1e-3).unwrap();
    let mut bad = ends(5.8);
    bad.top_m[2] = f64::INFINITY;
    assert!(matches!(
        t.advance(&bad, 0.01),
        Err(DynamicsError::NonFinite { .. })
    ));
    assert!(matches!(
        t.advance(&ends(5.8), -0.01),
        Err(DynamicsError::BadStep { .. })
    ));
}

#[test]
fn one_segment_has_no_free_node_and_its_tension_is_the_chord_stretch() {
    let mut t = LumpedMassTether::in_equilibrium(line(), 1, &ends(5.0), 1e-3).unwrap();
    let chord = 2.6_f64.hypot(5.0);
    t.advance(&ends(5.0), 0.01).unwrap();
    assert!(rel(t.tension_top_n(), 1e5 * (chord / 5.0 - 1.0)) < 1e-12);
}

#[test]
fn angles_are_the_end_chords_signed() {
    let t = LumpedMassTether::in_equilibrium(line(), 20, &ends(5.8046691551), 1e-3).unwrap();
    let n = t.segments();
    let a = t.node_position_m(n - 1);
    let b = t.node_position_m(n);
    let expected = (b[2] - a[2]).atan2((b[0] - a[0]).hypot(b[1] - a[1]));
    assert_eq!(t.arrival_angle_rad(), expected);
    // The fixture's first row: a sagging span leaves the reel upwards at 27.7°, arrives at 76.8°.
    assert!((t.departure_angle_rad().to_degrees() - 27.704159).abs() < 1e-5);
    assert!((t.arrival_angle_rad().to_degrees() - 76.815682).abs() < 1e-5);
    assert!(t.arrival_angle_rad() > t.departure_angle_rad());
}

/// The fixture's motion rows (tests/fixtures/tether_dynamic/MOTION.csv).
fn fixture_rows() -> Vec<EndPoints> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/tether_dynamic/MOTION.csv"
    );
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
            EndPoints {
                bottom_m: [v[1], v[2], v[3]],
                top_m: [v[4], v[5], v[6]],
                length_m: v[7],
            }
        })
        .collect()
}

#[test]
fn long_steps_iterate_and_stay_stable_on_the_fixture() {
    // Regression: one linearised iteration per 1 ms step blew the bottom tension up to 14-21 N
    // (MoorDyn: at most 1.6 N) around t = 19.9 s while the reel hauled in at 0.7 m/s.
    let rows = fixture_rows();
    let mut t = LumpedMassTether::in_equilibrium(line(), 20, &rows[0], 1e-3).unwrap();
    let mut largest = 0.0_f64;
    for r in &rows[1..2100] {
        t.advance(r, 0.01).unwrap();
        largest = largest.max(t.tension_bottom_n().abs());
    }
    assert!(largest < 2.0, "bottom tension reached {largest} N");
}

#[test]
fn bdf2_restarts_at_every_row_to_agree_with_moordyn() {
    // Regression: BDF2 with its history carried across the rows (where the ends' velocities
    // jump) was 3.7 % RMS of the mean bottom tension off MoorDyn at the default 0.2 ms step over
    // 60 s, 4.0 % over the first 30 s compared here with MoorDyn's OUT.csv (restarted: 1.3 %).
    let rows = fixture_rows();
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/tether_dynamic/OUT.csv"
    );
    let reference: Vec<f64> = std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let mut t = LumpedMassTether::in_equilibrium(line(), 20, &rows[0], 2e-4).unwrap();
    let (mut sum_sq, mut sum) = (0.0, reference[0]);
    for (r, expected) in rows[1..3001].iter().zip(&reference[1..]) {
        t.advance(r, 0.01).unwrap();
        sum_sq += (t.tension_bottom_n() - expected).powi(2);
        sum += expected;
    }
    let error = (sum_sq / 3001.0).sqrt() / (sum / 3001.0);
    assert!(
        error < 0.02,
        "bottom tension {:.2} % RMS of the mean",
        error * 100.0
    );
}

/// The agreement with MoorDyn's OUT.csv over the fixture for the steps in PROBE_STEPS_S
/// (comma-separated, s; default 2e-4), printed with the wall time: the study behind
/// `rig tether simulate`'s default step (`cargo test --release -p reel --lib probe_fixture --
/// --ignored --nocapture`). The asserted agreement is in tests/cli_tether_simulate.rs.
#[test]
#[ignore]
fn probe_fixture() {
    let dir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/tether_dynamic/"
    );
    let read = |name: &str| -> Vec<Vec<f64>> {
        std::fs::read_to_string(format!("{dir}{name}"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|f| f.parse().unwrap()).collect())
            .collect()
    };
    let (motion, reference) = (read("MOTION.csv"), read("OUT.csv"));
    let e = |r: &[f64]| EndPoints {
        bottom_m: [r[1], r[2], r[3]],
        top_m: [r[4], r[5], r[6]],
        length_m: r[7],
    };
    let hs: Vec<f64> = std::env::var("PROBE_STEPS_S")
        .unwrap_or("2e-4".into())
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    for h in hs {
        let started = std::time::Instant::now();
        let mut t = LumpedMassTether::in_equilibrium(line(), 20, &e(&motion[0]), h).unwrap();
        let (mut et, mut eb, mut ea, mut ed) = (0.0, 0.0, 0.0, 0.0);
        for (k, r) in motion.iter().enumerate().skip(1) {
            t.advance(&e(r), 0.01).unwrap();
            let o = &reference[k];
            et += (t.tension_top_n() - o[1]).powi(2);
            eb += (t.tension_bottom_n() - o[2]).powi(2);
            ea += (t.arrival_angle_rad().to_degrees() - o[3]).powi(2);
            ed += (t.departure_angle_rad().to_degrees() - o[4]).powi(2);
        }
        let n = motion.len() as f64;
        eprintln!(
            "h {h}: top {:.3} % bottom {:.3} % arrival {:.3} deg departure {:.3} deg ({:.2} s, {} iterations)",
            100.0 * (et / n).sqrt() / 2.657,
            100.0 * (eb / n).sqrt() / 0.7288,
            (ea / n).sqrt(),
            (ed / n).sqrt(),
            started.elapsed().as_secs_f64(),
            t.newton_iterations()
        );
    }
}

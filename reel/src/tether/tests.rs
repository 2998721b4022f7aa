//! Unit tests of the solver against the MoorPy fixture and against its own equations.

use super::*;

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/fixtures/catenary.csv"
);

/// One fixture row: the span, the properties and MoorPy's outputs.
struct Row {
    line: usize,
    span: Span,
    props: TetherProperties,
    expected: [f64; 6],
}

fn fixture_rows() -> Vec<Row> {
    let text = std::fs::read_to_string(FIXTURE).expect("fixture readable");
    let mut rows = Vec::new();
    for (index, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.starts_with("dr_m") || line.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
        rows.push(Row {
            line: index + 1,
            span: Span {
                dr_m: v[0],
                dz_m: v[1],
                length_m: v[2],
            },
            props: TetherProperties {
                weight_n_per_m: v[3],
                ea_n: v[4],
            },
            expected: [v[5], v[6], v[7], v[8], v[9], v[10]],
        });
    }
    rows
}

fn outputs(s: &CatenarySolution) -> [f64; 6] {
    [
        s.horizontal_tension_n,
        s.v_top_n,
        s.tension_top_n,
        s.arrival_angle_rad.to_degrees(),
        s.tension_bottom_n,
        s.departure_angle_rad.to_degrees(),
    ]
}

const NAMES: [&str; 6] = [
    "h_top_n",
    "v_top_n",
    "tension_top_n",
    "arrival_angle_deg",
    "tension_bottom_n",
    "departure_angle_deg",
];

fn worst_relative_error(got: &[f64; 6], expected: &[f64; 6]) -> (usize, f64) {
    (0..6)
        .map(|i| (i, (got[i] - expected[i]).abs() / expected[i].abs()))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a })
}

#[test]
fn every_fixture_row_agrees_with_moorpy_to_1e_6() {
    let rows = fixture_rows();
    assert!(rows.len() >= 40, "fixture has {} rows", rows.len());
    let mut worst = 0.0_f64;
    for row in &rows {
        let got = outputs(&solve(&row.span, &row.props).unwrap());
        let (i, err) = worst_relative_error(&got, &row.expected);
        assert!(
            err <= 1e-6,
            "line {}: {} = {} vs MoorPy {} (rel {err:e})",
            row.line,
            NAMES[i],
            got[i],
            row.expected[i]
        );
        worst = worst.max(err);
    }
    eprintln!("worst relative error over {} rows: {worst:e}", rows.len());
}

#[test]
fn warm_start_from_a_neighbour_gives_the_same_solution() {
    let rows = fixture_rows();
    for pair in rows.windows(2) {
        let guess = solve(&pair[0].span, &pair[0].props).unwrap();
        let cold = solve(&pair[1].span, &pair[1].props).unwrap();
        let warm = solve_near(&pair[1].span, &pair[1].props, &guess).unwrap();
        let (_, err) = worst_relative_error(&outputs(&warm), &outputs(&cold));
        assert!(
            err <= 1e-9,
            "line {}: warm differs by {err:e}",
            pair[1].line
        );
    }
}

#[test]
fn invalid_input_is_a_typed_error() {
    let props = TetherProperties::new(0.4, 1e5).unwrap();
    let ok = Span {
        dr_m: 2.0,
        dz_m: 5.0,
        length_m: 6.0,
    };
    let bad_spans = [
        Span {
            dr_m: f64::NAN,
            ..ok
        },
        Span {
            dz_m: f64::INFINITY,
            ..ok
        },
        Span {
            length_m: 0.0,
            ..ok
        },
        Span {
            length_m: -1.0,
            ..ok
        },
        Span { dr_m: -0.1, ..ok },
    ];
    for span in &bad_spans {
        assert!(solve(span, &props).is_err(), "{span:?}");
    }
    assert!(TetherProperties::new(0.0, 1e5).is_err());
    assert!(TetherProperties::new(0.4, -1.0).is_err());
    assert!(TetherProperties::new(f64::NAN, 1e5).is_err());
    let bad_props = TetherProperties {
        weight_n_per_m: -0.4,
        ea_n: 1e5,
    };
    assert!(matches!(
        solve(&ok, &bad_props),
        Err(TetherError::NotPositive { .. })
    ));
}

/// dr = 0 is solved in closed form and tiny dr approaches it continuously, without NaN.
#[test]
fn vertical_and_nearly_vertical_spans() {
    let props = TetherProperties::new(0.4, 1e5).unwrap();
    for &(dz, length) in &[
        (5.0, 8.0),
        (5.0, 4.99),
        (5.0, 5.0),
        (-3.0, 4.0),
        (-5.0, 4.9),
    ] {
        let vertical = solve(
            &Span {
                dr_m: 0.0,
                dz_m: dz,
                length_m: length,
            },
            &props,
        )
        .unwrap();
        assert_eq!(vertical.horizontal_tension_n, 0.0);
        let diff = vertical.v_top_n - vertical.v_bottom_n - 0.4 * length;
        assert!(diff.abs() < 1e-12);
        for &dr in &[1e-3, 1e-6, 1e-9] {
            let near = solve(
                &Span {
                    dr_m: dr,
                    dz_m: dz,
                    length_m: length,
                },
                &props,
            )
            .unwrap();
            for value in outputs(&near) {
                assert!(value.is_finite(), "dr {dr}: {near:?}");
            }
            let tolerance = 1e-3 * vertical.tension_top_n.max(1.0) + 2e3 * dr.sqrt();
            assert!(
                (near.v_top_n - vertical.v_top_n).abs() < tolerance,
                "dz {dz} L {length} dr {dr}: {} vs {}",
                near.v_top_n,
                vertical.v_top_n
            );
        }
    }
}

#[test]
fn shape_runs_from_the_reel_exit_to_the_uav() {
    let props = TetherProperties::new(0.4, 1e5).unwrap();
    let span = Span {
        dr_m: 2.3,
        dz_m: 5.0,
        length_m: 6.0,
    };
    let solution = solve(&span, &props).unwrap();
    let shape = solution.shape(&span, &props, 21);
    assert_eq!(shape.len(), 21);
    assert_eq!(shape[0], [0.0, 0.0]);
    let [r, z] = shape[20];
    assert!(
        (r - 2.3).abs() < 1e-12 && (z - 5.0).abs() < 1e-12,
        "{r} {z}"
    );
    let arc: f64 = shape
        .windows(2)
        .map(|p| (p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1]))
        .sum();
    assert!(arc <= solution.stretched_length_m && arc > 0.99 * solution.stretched_length_m);
    assert_eq!(solution.shape(&span, &props, 1), vec![[0.0, 0.0]]);
    assert!(solution.shape(&span, &props, 0).is_empty());
}

/// Extreme but valid spans converge to finite solutions that close the end point.
#[test]
fn extreme_spans_converge() {
    let cases = [
        (1e-12, 10.0, 30.0, 0.4, 1e5),
        (1e-9, 10.0, 9.0, 0.4, 1e12),
        (50.0, 0.0, 5000.0, 0.4, 1e5),
        (50.0, -20.0, 53.0, 2.0, 1e9),
        (0.5, 60.0, 60.0000001, 0.01, 1e9),
        (30.0, 40.0, 10.0, 0.4, 1e3),
        (60.0, 1.0, 60.0, 1e-4, 1e12),
        (1e-3, 1e-3, 1e-3, 0.4, 1e5),
    ];
    for (dr, dz, length, w, ea) in cases {
        let span = Span {
            dr_m: dr,
            dz_m: dz,
            length_m: length,
        };
        let props = TetherProperties::new(w, ea).unwrap();
        let s = solve(&span, &props).unwrap_or_else(|e| panic!("{span:?} {props:?}: {e}"));
        assert!(outputs(&s).iter().all(|v| v.is_finite()), "{s:?}");
        let end = *s.shape(&span, &props, 2).last().unwrap();
        let scale = length.max(dr.hypot(dz));
        assert!(
            (end[0] - dr).abs() <= 1e-9 * scale && (end[1] - dz).abs() <= 1e-9 * scale,
            "{span:?}: {end:?}"
        );
    }
}

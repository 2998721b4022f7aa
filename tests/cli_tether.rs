//! `rig tether solve` end to end: the fixture's input columns in, MoorPy's outputs back out.

mod common;

use std::path::Path;

/// The fixture's lines: the comment lines, the header, and the rows split into fields.
fn fixture() -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(common::fixtures().join("catenary.csv")).unwrap();
    let (comments, data): (Vec<&str>, Vec<&str>) = text.lines().partition(|l| l.starts_with('#'));
    let rows = data
        .iter()
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (comments.into_iter().map(String::from).collect(), rows)
}

fn read_output(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes());
    reader
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect()
}

#[test]
fn solves_the_fixture_inputs_to_moorpy_outputs() {
    let (comments, rows) = fixture();
    let dir = common::scratch("cli_tether_fixture");
    let input = dir.join("in.csv");
    let mut text: String = comments.iter().map(|c| format!("{c}\n")).collect();
    for row in &rows {
        text.push_str(&row[..5].join(","));
        text.push('\n');
    }
    std::fs::write(&input, text).unwrap();
    let output = dir.join("out.csv");
    let out = common::rig(&[
        "tether",
        "solve",
        "--input",
        input.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = read_output(&output);
    let header = "dr_m,dz_m,length_m,weight_n_per_m,ea_n,h_top_n,v_top_n,tension_top_n,\
                  arrival_angle_deg,tension_bottom_n,departure_angle_deg,error";
    assert_eq!(got[0].join(","), header);
    assert_eq!(got.len(), rows.len());
    for (line, (g, e)) in got.iter().zip(&rows).enumerate().skip(1) {
        assert_eq!(g[..5], e[..5], "row {line}: inputs echoed");
        assert_eq!(g[11], "", "row {line}: {}", g[11]);
        for col in 5..11 {
            let (gv, ev): (f64, f64) = (g[col].parse().unwrap(), e[col].parse().unwrap());
            assert!(
                (gv - ev).abs() <= 1e-6 * ev.abs(),
                "row {line} {}: {gv} vs {ev}",
                e[col]
            );
        }
    }
}

#[test]
fn bad_rows_get_a_reason_and_the_others_still_come_out() {
    let dir = common::scratch("cli_tether_bad_rows");
    let input = dir.join("in.csv");
    let text = "# bad rows\ndr_m,dz_m,length_m,weight_n_per_m,ea_n\n\
                2.3,5,5.76,0.4,1e5\n-1,5,6,0.4,1e5\n2,5,6,0,1e5\nnan,5,6,0.4,1e5\nx,5,6,0.4,1e5\n";
    std::fs::write(&input, text).unwrap();
    let output = dir.join("out.csv");
    let out = common::rig(&[
        "tether",
        "solve",
        "--input",
        input.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = read_output(&output);
    assert_eq!(got.len(), 6);
    assert_eq!(got[1][11], "");
    let tension: f64 = got[1][7].parse().unwrap();
    assert!((tension - 2.4).abs() < 0.1, "{tension}");
    for (row, needle) in [
        (2, "dr_m must be >= 0"),
        (3, "weight_n_per_m"),
        (4, "not finite"),
        (5, "not a number"),
    ] {
        assert!(got[row][11].contains(needle), "row {row}: {:?}", got[row]);
        assert!(got[row][5..11].iter().all(String::is_empty));
    }
}

#[test]
fn malformed_file_exits_2_with_file_and_line() {
    let dir = common::scratch("cli_tether_malformed");
    let input = dir.join("in.csv");
    std::fs::write(
        &input,
        "# no ea\ndr_m,dz_m,length_m,weight_n_per_m\n1,2,3,0.4\n",
    )
    .unwrap();
    let output = dir.join("out.csv");
    let args = [
        "tether",
        "solve",
        "--input",
        input.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ];
    let out = common::rig(&args);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("in.csv:2: missing column `ea_n`"),
        "{stderr}"
    );
    std::fs::write(
        &input,
        "dr_m,dz_m,length_m,weight_n_per_m,ea_n\n1,2,3,0.4,1e5\n1,2\n",
    )
    .unwrap();
    let out = common::rig(&args);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("in.csv:3:"));
    let missing = dir.join("none.csv");
    let out = common::rig(&[
        "tether",
        "solve",
        "--input",
        missing.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
}

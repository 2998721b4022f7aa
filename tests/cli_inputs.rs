//! Input files across the command line: one exit code for an input that does not exist (2, bad
//! input), each OS error said once, a UTF-8 byte-order mark accepted and a duplicate column
//! refused by every reader that finds columns by name.

mod common;

use std::path::Path;

const BOM: &str = "\u{feff}";

/// A short feasible profile (0.1 m heave, 4 s at 10 Hz).
fn profile_text() -> String {
    let mut text = String::from("# test\nt_s,heave_m,pitch_deg,roll_deg\n");
    for i in 0..=40 {
        let t = f64::from(i) * 0.1;
        let heave = 0.1 * (std::f64::consts::TAU * t / 4.0).sin();
        text.push_str(&format!("{t},{heave:.6},0,0\n"));
    }
    text
}

/// A uniform 100 Hz trace for `rig estimate` / `rig tune` (with truth).
fn trace_text() -> String {
    let mut text = String::from("t_s,dgps_dz_m,acc1_mps2,acc2_mps2,true_dz_m\n");
    for i in 0..200 {
        let t = f64::from(i) * 0.01;
        let dgps = if i % 25 == 0 { "5" } else { "" };
        text.push_str(&format!("{t},{dgps},0,0,5\n"));
    }
    text
}

/// `rig ARGS` → (exit code, stderr).
fn rig(args: &[&str]) -> (Option<i32>, String) {
    let out = common::rig(args);
    (out.status.code(), common::stderr(&out))
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Regression: a missing input gave exit 5 for `estimate`/`tune` but 2 for the others, and the
/// OS error was printed twice (`…: No such file or directory (os error 2): No such file …`).
#[test]
fn a_missing_input_exits_2_for_every_command_and_says_the_os_error_once() {
    let dir = common::scratch("cli_inputs_missing");
    let missing = dir.join("no-such-file.csv");
    let out = dir.join("out.csv");
    let no_run = dir.join("no-such-run");
    let good_profile = dir.join("p.csv");
    std::fs::write(&good_profile, profile_text()).unwrap();
    let cases: Vec<Vec<&str>> = vec![
        vec!["estimate", "--input", s(&missing), "--output", s(&out)],
        vec!["tune", s(&no_run)],
        vec!["profile", "check", s(&missing)],
        vec!["profile", "check", s(&good_profile), "--rig", s(&missing)],
        vec!["profile", "show", s(&missing)],
        vec!["summarize", s(&no_run)],
        vec!["link", "gnss", "--file", s(&missing)],
        vec![
            "tether",
            "solve",
            "--input",
            s(&missing),
            "--output",
            s(&out),
        ],
        vec!["run", s(&missing), "--out", s(&dir)],
        vec![
            "ik",
            "--rig",
            s(&missing),
            "--heave",
            "0",
            "--pitch",
            "0",
            "--roll",
            "0",
        ],
    ];
    for args in &cases {
        let (code, stderr) = rig(args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("no-such-"),
            "{args:?} names the file: {stderr}"
        );
        let os = "No such file or directory";
        assert!(
            stderr.matches(os).count() <= 1,
            "{args:?}: the OS error said once: {stderr}"
        );
    }
    assert!(!out.exists());
}

/// Regression: an I/O error from a library error that shows its cause (`{path}: {source}`) was
/// printed with the cause twice (`…: Is a directory (os error 21): Is a directory (os error 21)`).
#[test]
fn an_os_error_is_printed_once() {
    let dir = common::scratch("cli_inputs_os_error_once");
    let taken = dir.join("taken.csv");
    std::fs::create_dir_all(&taken).unwrap();
    let (code, stderr) = rig(&["profile", "generate", "still", "--out", s(&taken)]);
    assert_eq!(code, Some(5), "writing an output is I/O: {stderr}");
    assert_eq!(
        stderr.matches("(os error 21)").count(),
        1,
        "the OS error once: {stderr}"
    );
    assert!(stderr.contains("taken.csv: Is a directory"), "{stderr}");
}

/// Regression: a UTF-8 byte-order mark (as spreadsheet programs write it) made the first column
/// `\u{feff}t_s` (profiles: "missing column `t_s`"), and one before a TOML file's first key.
#[test]
fn a_byte_order_mark_is_accepted_by_every_reader() {
    let dir = common::scratch("cli_inputs_bom");
    let profile = dir.join("p.csv");
    std::fs::write(&profile, format!("{BOM}{}", profile_text())).unwrap();
    let rig_text = std::fs::read_to_string(common::repo_root().join("profiles/rig.toml")).unwrap();
    let rig_toml = dir.join("rig.toml");
    std::fs::write(&rig_toml, format!("{BOM}{rig_text}")).unwrap();
    let (code, stderr) = rig(&["profile", "check", s(&profile), "--rig", s(&rig_toml)]);
    assert_eq!(code, Some(0), "profile check: {stderr}");

    let tether_in = dir.join("tether.csv");
    std::fs::write(
        &tether_in,
        format!("{BOM}dr_m,dz_m,length_m,weight_n_per_m,ea_n\n2.3,5,6,0.4,1e5\n"),
    )
    .unwrap();
    let tether_out = dir.join("tether-out.csv");
    let (code, stderr) = rig(&[
        "tether",
        "solve",
        "--input",
        s(&tether_in),
        "--output",
        s(&tether_out),
    ]);
    assert_eq!(code, Some(0), "tether solve: {stderr}");

    let trace = dir.join("trace.csv");
    std::fs::write(&trace, format!("{BOM}# a comment first\n{}", trace_text())).unwrap();
    let est = dir.join("est.csv");
    let (code, stderr) = rig(&["estimate", "--input", s(&trace), "--output", s(&est)]);
    assert_eq!(code, Some(0), "estimate: {stderr}");

    let filter = dir.join("filter.toml");
    std::fs::write(&filter, format!("{BOM}sigma_z = 0.1\n")).unwrap();
    let (code, stderr) = rig(&[
        "estimate",
        "--input",
        s(&trace),
        "--output",
        s(&est),
        "--filter",
        s(&filter),
    ]);
    assert_eq!(code, Some(0), "estimate --filter: {stderr}");

    let experiment = dir.join("e.toml");
    std::fs::write(
        &experiment,
        format!(
            "{BOM}name = \"bom\"\nprofile = \"p.csv\"\nrig = \"rig.toml\"\ncontroller = \
             \"catenary\"\nfeedback = \"mocap\"\nduration_s = 2.0\n"
        ),
    )
    .unwrap();
    let results = dir.join("results");
    let (code, stderr) = rig(&["run", s(&experiment), "--out", s(&results), "--quiet"]);
    assert_eq!(code, Some(0), "run: {stderr}");
    let run_dir = std::fs::read_dir(&results)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let samples = std::fs::read_to_string(run_dir.join("samples.csv")).unwrap();
    std::fs::write(run_dir.join("samples.csv"), format!("{BOM}{samples}")).unwrap();
    let (code, stderr) = rig(&["summarize", s(&run_dir), "--no-plots"]);
    assert_eq!(code, Some(0), "summarize: {stderr}");
    let (code, stderr) = rig(&["tune", s(&run_dir), "--max-passes", "1"]);
    assert_eq!(code, Some(0), "tune: {stderr}");
}

/// Regression: `rig tether solve` with two `dr_m` columns silently used the first; every reader
/// by name now refuses a duplicate, naming the file, the line, the column and both positions.
#[test]
fn a_duplicate_column_exits_2_naming_it() {
    let dir = common::scratch("cli_inputs_duplicate");
    let out = dir.join("out.csv");

    let tether_in = dir.join("tether.csv");
    std::fs::write(
        &tether_in,
        "# two dr_m\ndr_m,dz_m,length_m,weight_n_per_m,ea_n,dr_m\n2.3,5,6,0.4,1e5,9\n",
    )
    .unwrap();
    let (code, stderr) = rig(&[
        "tether",
        "solve",
        "--input",
        s(&tether_in),
        "--output",
        s(&out),
    ]);
    assert_eq!(code, Some(2), "tether solve: {stderr}");
    assert!(
        stderr.contains("tether.csv:2: column `dr_m` appears twice (columns 1 and 6)"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing written");

    let trace = dir.join("trace.csv");
    let text = trace_text().replacen("acc2_mps2", "acc2_mps2,acc1_mps2", 1);
    let text: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                format!("{l}\n")
            } else {
                format!("{l},0\n")
            }
        })
        .collect();
    std::fs::write(&trace, text).unwrap();
    let (code, stderr) = rig(&["estimate", "--input", s(&trace), "--output", s(&out)]);
    assert_eq!(code, Some(2), "estimate: {stderr}");
    assert!(
        stderr.contains("trace.csv:1: column `acc1_mps2` appears twice (columns 3 and 5)"),
        "{stderr}"
    );

    let profile = dir.join("p.csv");
    let text = profile_text().replacen("roll_deg", "roll_deg,heave_m", 1);
    std::fs::write(&profile, text).unwrap();
    let (code, stderr) = rig(&["profile", "check", s(&profile)]);
    assert_eq!(code, Some(2), "profile check: {stderr}");
    assert!(
        stderr.contains("p.csv:2: column `heave_m` appears twice (columns 2 and 5)"),
        "{stderr}"
    );

    let run_dir = dir.join("run");
    std::fs::create_dir_all(&run_dir).unwrap();
    std::fs::write(
        run_dir.join("samples.csv"),
        "t_s,mode,tension_n,tension_n\n0,run,2,3\n",
    )
    .unwrap();
    let (code, stderr) = rig(&["summarize", s(&run_dir), "--no-plots"]);
    assert_eq!(code, Some(2), "summarize: {stderr}");
    assert!(
        stderr.contains("samples.csv:1: column `tension_n` appears twice (columns 3 and 4)"),
        "{stderr}"
    );
}

//! What a build says about itself: `rig --version` names the commit the binary was built from,
//! provenance.json records that commit (not the one of the repository the run was started in), and
//! logs written to a pipe carry no ANSI colour.

mod common;

use std::path::Path;
use std::process::Command;

/// `git ARGS` in `dir`; its trimmed standard output (panics when git fails).
fn git(dir: &Path, args: &[&str]) -> String {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args([
            "-c",
            "user.name=rig test",
            "-c",
            "user.email=test@example.invalid",
        ])
        .args(args)
        .output()
        .expect("git runs");
    assert!(
        out.status.success(),
        "git {args:?}: {}",
        common::stderr(&out)
    );
    String::from_utf8_lossy(&out.stdout).trim().to_owned()
}

/// The commit of the source tree these tests were built from, as `rig/build.rs` saw it.
fn build_commit() -> Option<&'static str> {
    Some(env!("RIG_GIT_COMMIT")).filter(|c| *c != "unknown")
}

#[test]
fn version_names_the_build_commit_and_dirty_flag() {
    let out = common::rig(&["--version"]);
    assert!(out.status.success());
    let text = common::stdout(&out);
    let expected = match (build_commit(), env!("RIG_GIT_DIRTY")) {
        (Some(c), "true") => format!("commit {}, dirty", &c[..12]),
        (Some(c), _) => format!("commit {}", &c[..12]),
        (None, _) => "commit unknown".to_owned(),
    };
    assert_eq!(
        text,
        format!("rig {} ({expected})\n", env!("CARGO_PKG_VERSION"))
    );
    // The build saw the checkout these tests run in (build.rs reruns on commits and checkouts).
    if let Some(commit) = build_commit() {
        assert_eq!(commit, git(&common::repo_root(), &["rev-parse", "HEAD"]));
    }
}

#[test]
fn provenance_records_the_binarys_commit_not_the_current_directorys() {
    // A run started inside some other git repository.
    let other = common::scratch("cli_build_info_other_repo");
    git(&other, &["init", "-q"]);
    std::fs::write(other.join("notes.txt"), "another project\n").unwrap();
    git(&other, &["add", "notes.txt"]);
    git(&other, &["commit", "-q", "-m", "another project"]);
    let other_commit = git(&other, &["rev-parse", "HEAD"]);
    let root = common::repo_root();
    let experiment = other.join("short.toml");
    let text = format!(
        "name = \"short\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"catenary\"\nfeedback = \"mocap\"\nseed = 1\nduration_s = 2.0\n",
        root.join("profiles/waves/still.csv").display(),
        root.join("profiles/rig.toml").display(),
    );
    std::fs::write(&experiment, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(["run", "short.toml", "--out", "results", "--quiet"])
        .current_dir(&other)
        .output()
        .expect("rig runs");
    assert!(out.status.success(), "{}", common::stderr(&out));
    let run = std::fs::read_dir(other.join("results"))
        .unwrap()
        .next()
        .expect("a run folder")
        .unwrap()
        .path();
    let provenance: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("provenance.json")).unwrap())
            .unwrap();
    assert_ne!(provenance["git_commit"], other_commit.as_str());
    assert_eq!(
        provenance["git_commit"],
        build_commit().map_or(serde_json::Value::Null, Into::into)
    );
    let dirty = match env!("RIG_GIT_DIRTY") {
        "true" => serde_json::Value::Bool(true),
        "false" => serde_json::Value::Bool(false),
        _ => serde_json::Value::Null,
    };
    assert_eq!(provenance["git_dirty"], dirty);
}

#[test]
fn logs_to_a_pipe_have_no_ansi_escapes() {
    let dir = common::scratch("cli_build_info_logs");
    let output = dir.join("solved.csv");
    let input = common::fixtures().join("catenary.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(["tether", "solve", "--input"])
        .arg(&input)
        .arg("--output")
        .arg(&output)
        .env_remove("NO_COLOR")
        .env_remove("RUST_LOG")
        .output()
        .expect("rig runs");
    assert!(out.status.success(), "{}", common::stderr(&out));
    let log = common::stderr(&out);
    assert!(
        log.contains("rows solved"),
        "an info line is logged: {log:?}"
    );
    assert!(!log.contains('\u{1b}'), "no ANSI escapes: {log:?}");
}

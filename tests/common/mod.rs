//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (where `profiles/` lives).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_owned()
}

/// The shared fixtures folder (`../shared/fixtures` beside the repository).
pub fn fixtures() -> PathBuf {
    repo_root().join("../shared/fixtures")
}

/// Runs the `rig` binary from the repository root and waits for it.
pub fn rig(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(args)
        .current_dir(repo_root())
        .output()
        .expect("rig runs")
}

/// A command's standard output as text (lossy UTF-8).
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A command's standard error as text (lossy UTF-8).
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A fresh scratch folder under the target directory, removed and recreated.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Whether `python3` can import `modules` (comma-separated, e.g. `"pyubx2, pynmeagps"`), for the
/// interop tests against Python peers. When it cannot, prints `SKIPPED: {what} not available` and
/// returns false (the test then passes), unless the environment variable RIG_REQUIRE_PEERS=1
/// (set by CI), in which case it panics.
pub fn require_peer(modules: &str, what: &str) -> bool {
    let ok = Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        if std::env::var("RIG_REQUIRE_PEERS").as_deref() == Ok("1") {
            panic!("RIG_REQUIRE_PEERS=1 but python3 with {modules} is missing");
        }
        println!("SKIPPED: {what} not available");
    }
    ok
}

//! Records which commit the `rig` binary is built from, for `rig --version` and `provenance.json`.
//!
//! The build script of both packages: the library (`rig/`, for provenance) and the binary
//! (`rig-cli/`, for `--version`; its manifest points here). Both see the same sources, so both
//! record the same values.
//!
//! Sets `RIG_GIT_COMMIT` (the full hash, or `unknown` outside a git checkout, e.g. a source
//! tarball), `RIG_GIT_DIRTY` (`true`, `false` or `unknown`: whether the sources the binary is built
//! from — the workspace manifest and lock file, `reel/`, `rig/` and `rig-cli/` — had uncommitted or
//! untracked changes) and `RIG_BUILD_COMMIT` (what `--version` shows in brackets). Git runs in the
//! package's folder, never in the current directory, and never writes the index
//! (`--no-optional-locks`).
//!
//! The script reruns on a commit or checkout (HEAD, its branch, the packed refs) and on any change
//! to those sources, which is also when the dirty flag can change. It does not watch the index:
//! any `git status` rewrites it, and rebuilding `rig` for that would cost minutes. Four cheap git
//! calls per run.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The sources the binary is built from, relative to the package's folder (both packages are one
/// level below the workspace root).
const SOURCES: [&str; 6] = [
    "../rig",
    "../rig-cli",
    "../reel",
    "../canopen",
    "../Cargo.toml",
    "../Cargo.lock",
];

fn main() {
    let package = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let commit = git(&package, &["rev-parse", "HEAD"]).filter(|h| is_hash(h));
    let mut status = vec!["status", "--porcelain", "--"];
    status.extend(SOURCES);
    let dirty = commit
        .as_ref()
        .and_then(|_| git(&package, &status))
        .map(|changes| !changes.is_empty());
    let description = match (&commit, dirty) {
        (Some(hash), Some(true)) => format!("commit {}, dirty", &hash[..12]),
        (Some(hash), _) => format!("commit {}", &hash[..12]),
        (None, _) => "commit unknown".to_owned(),
    };
    println!(
        "cargo:rustc-env=RIG_GIT_COMMIT={}",
        commit.as_deref().unwrap_or("unknown")
    );
    println!(
        "cargo:rustc-env=RIG_GIT_DIRTY={}",
        dirty.map_or("unknown", |d| if d { "true" } else { "false" })
    );
    println!("cargo:rustc-env=RIG_BUILD_COMMIT={description}");
    rerun_triggers(&package);
}

/// `git ARGS` in `dir`, its trimmed standard output when it succeeds.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("--no-optional-locks")
        .arg("-C")
        .arg(dir)
        .args(args)
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

fn is_hash(text: &str) -> bool {
    text.len() >= 12 && text.chars().all(|c| c.is_ascii_hexdigit())
}

/// Only existing paths are given: cargo reruns every time for a missing one.
fn rerun_triggers(package: &Path) {
    let mut paths: Vec<PathBuf> = SOURCES.iter().map(|s| package.join(s)).collect();
    let branch = git(package, &["symbolic-ref", "-q", "HEAD"]);
    let mut query = vec!["rev-parse", "--path-format=absolute"];
    for name in ["HEAD", "packed-refs"].into_iter().chain(branch.as_deref()) {
        query.extend(["--git-path", name]);
    }
    if let Some(found) = git(package, &query) {
        paths.extend(found.lines().map(PathBuf::from));
    }
    for path in paths.iter().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", path.display());
    }
}

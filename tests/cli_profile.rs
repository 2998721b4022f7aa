//! The command line end to end: `rig` itself, on the files in `profiles/`.

mod common;

#[test]
fn help_lists_every_subcommand() {
    let out = common::rig(&["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for sub in [
        "profile",
        "ik",
        "fk",
        "tether",
        "run",
        "summarize",
        "tune",
        "estimate",
        "link",
        "surrogate",
        "plant",
    ] {
        assert!(text.contains(sub), "--help lacks {sub}:\n{text}");
    }
}

#[test]
fn usage_errors_exit_2() {
    let out = common::rig(&["no-such-command"]);
    assert_eq!(out.status.code(), Some(2));
}

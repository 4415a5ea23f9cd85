//! The `quadsim` binary: help and version work, bad usage exits with code 2.

use std::process::Command;

fn quadsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_quadsim"))
}

#[test]
fn version_prints_the_crate_version() {
    let out = quadsim().arg("--version").output().unwrap();
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    assert_eq!(s.trim(), format!("quadsim {}", env!("CARGO_PKG_VERSION")));
}

#[test]
fn help_describes_the_tool() {
    let out = quadsim().arg("--help").output().unwrap();
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(s.contains("Usage: quadsim"), "{s}");
    assert!(s.contains("quadcopter"), "{s}");
}

#[test]
fn unknown_argument_is_bad_usage() {
    let out = quadsim().arg("--no-such-flag").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8(out.stderr).unwrap();
    assert!(e.contains("--no-such-flag"), "{e}");
}

//! Helpers shared by the integration tests: the lab's file names (from docs/spec/lab.md) and a
//! self-removing temporary folder.

#![allow(dead_code)] // each test binary uses a part

use std::fs;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::{SystemTime, UNIX_EPOCH};

/// The figure stems docs/spec/lab.md names (`.png` and `.svg` each).
pub const FIGURES: [&str; 8] = [
    "exercise1_position",
    "exercise1_velocity",
    "exercise2_position",
    "exercise2_velocity",
    "exercise3_position",
    "exercise3_velocity",
    "exercise3_closed_loop_position",
    "exercise3_closed_loop_velocity",
];

/// Every run docs/spec/lab.md names (file stems; `.mat` and `.csv` each).
pub const RUNS: [&str; 12] = [
    "exercise1_ascend_euler",
    "exercise1_ascend_ode45",
    "exercise1_hover_euler",
    "exercise1_hover_ode45",
    "exercise1_descend_euler",
    "exercise1_descend_ode45",
    "exercise2_hover_euler",
    "exercise2_hover_ode45",
    "exercise3_euler",
    "exercise3_ode45",
    "exercise3_closed_loop_euler",
    "exercise3_closed_loop_ode45",
];

/// A fresh folder under the system temp dir, removed when dropped (also when a test fails).
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let dir = std::env::temp_dir().join(format!(
            "quadsim-interop-{tag}-{}-{nanos}",
            std::process::id()
        ));
        fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("create {}: {e}", dir.display()));
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// Runs the quadsim binary with `args` and waits for it.
pub fn quadsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(args)
        .output()
        .expect("the quadsim binary runs")
}

/// What a run printed on stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

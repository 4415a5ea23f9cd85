//! Interrupted sweeps (issue 10, item 6): SIGINT and SIGTERM stop a sweep promptly, remove its
//! temporary files and leave a partial summary marked as such (exit 130); `--resume` finishes
//! it into the files an uninterrupted run writes, byte for byte; a rerun without `--resume`
//! says a partial summary is there; write errors clean up too and name the file.

mod common;

use std::fs;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{quadsim, stderr, TempDir};
use quadsim_cli::sweep::{merge_until, run_sweep, Interrupted, SweepOptions};

const BIN: &str = env!("CARGO_BIN_EXE_quadsim");

/// A 1D sweep of 12 batches of 1024 samples: a few seconds in a debug build.
const LONG: &str = r#"
[model]
kind = "1d"

[vehicle]
mass = 0.03

[solver]
method = "rk4"
dt = 0.01

[controller]
kind = "altitude"

[controller.altitude]
kp = 4.0

[mission]
waypoints = [{ position = [0.0, 0.0, 1.0], hold = 2.0 }]

[sweep]
samples = 12288
seed = 3

[[sweep.vary]]
key = "vehicle.mass"
uniform = [0.025, 0.035]

[[sweep.vary]]
key = "controller.altitude.kp"
normal = { mean = 4.0, sd = 1.0, low = 1.0, high = 8.0 }
"#;

const OUTPUTS: [&str; 4] = [
    "long_summary.csv",
    "long_summary.mat",
    "long_summary_metrics.png",
    "long_summary_metrics.svg",
];

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Starts `quadsim sweep scenario --out dir`, waits until its summary's temporary file holds
/// some rows, sends `signal` with kill(1) and waits (at most 60 s) for the process to end;
/// returns its output and how long it took to end after the signal.
fn interrupt(scenario: &Path, dir: &Path, signal: &str) -> (Output, Duration) {
    let mut child: Child = Command::new(BIN)
        .args(["sweep", scenario.to_str().unwrap(), "--jobs", "2"])
        .args(["--out", dir.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let writing = || {
        fs::read_dir(dir).ok().is_some_and(|d| {
            d.flatten().any(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                n.starts_with(".long_summary.csv.")
                    && n.ends_with(".tmp")
                    && e.metadata().is_ok_and(|m| m.len() >= 8192)
            })
        })
    };
    while !writing() {
        if child.try_wait().unwrap().is_some() {
            let o = child.wait_with_output().unwrap();
            panic!("the sweep ended before the signal: {}", stderr(&o));
        }
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "the sweep never started writing"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let kill = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let sent = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if sent.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("the sweep did not stop within 60 s of {signal}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let took = sent.elapsed();
    (child.wait_with_output().unwrap(), took)
}

/// The partial summary is marked (provenance `partial=R`, trailer `rows=R`) and holds the
/// first R rows of the complete summary; returns R.
fn check_partial(partial: &Path, complete: &str) -> usize {
    let text = fs::read_to_string(partial).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let full: Vec<&str> = complete.lines().collect();
    let r: usize = lines[0]
        .strip_prefix(&format!("{} partial=", full[0]))
        .unwrap_or_else(|| panic!("not marked partial: {}", lines[0]))
        .parse()
        .unwrap();
    assert!(r > 0 && r < 12288, "{r} rows");
    assert_eq!(lines.len(), r + 3, "provenance, header, {r} rows, trailer");
    assert_eq!(lines[1..r + 2], full[1..r + 2], "the first {r} rows");
    assert!(
        lines[r + 2].starts_with(&format!("# end: rows={r} checksum=fnv1a64:")),
        "{}",
        lines[r + 2]
    );
    r
}

#[test]
fn sigint_leaves_a_marked_partial_summary_that_resume_finishes_byte_for_byte() {
    let tmp = TempDir::new("interrupt-int");
    let scenario = tmp.0.join("long.toml");
    fs::write(&scenario, LONG).unwrap();
    let s = scenario.to_str().unwrap();
    // The uninterrupted run.
    let full = tmp.0.join("full");
    let o = quadsim(&["sweep", s, "--out", full.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let complete = fs::read_to_string(full.join("long_summary.csv")).unwrap();
    // Interrupted: exit 130, no temporary file, no summary, MAT-file or figure, a marked
    // partial summary of the rows done.
    let cut = tmp.0.join("cut");
    let (o, took) = interrupt(&scenario, &cut, "-INT");
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(took < Duration::from_secs(20), "stopped after {took:?}");
    assert_eq!(names(&cut), ["long_summary.partial.csv"], "{e}");
    let partial = cut.join("long_summary.partial.csv");
    assert!(
        e.contains("interrupted")
            && e.contains(partial.to_str().unwrap())
            && e.contains("--resume"),
        "{e}"
    );
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    let r = check_partial(&partial, &complete);
    assert!(
        e.contains(&format!("the first {r} of 12288 samples")),
        "{e}"
    );
    // merge refuses it.
    let o = quadsim(&[
        "sweep",
        "merge",
        tmp.0.join("m.csv").to_str().unwrap(),
        partial.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("partial"), "{}", stderr(&o));
    // Copies for the rerun without --resume and for a resume with other settings.
    let copy = |to: &str| {
        let d = tmp.0.join(to);
        fs::create_dir(&d).unwrap();
        fs::copy(&partial, d.join("long_summary.partial.csv")).unwrap();
        d
    };
    let (rerun, other, again) = (copy("rerun"), copy("other"), copy("again"));
    // --resume: the files of the uninterrupted run, byte for byte; the partial summary gone.
    let o = quadsim(&["sweep", s, "--resume", "--out", cut.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains(&format!("{r} from the partial summary")),
        "{out}"
    );
    for f in OUTPUTS {
        assert_eq!(
            fs::read(cut.join(f)).unwrap(),
            fs::read(full.join(f)).unwrap(),
            "{f} differs from the uninterrupted run's"
        );
    }
    assert_eq!(names(&cut), OUTPUTS.map(String::from).to_vec());
    // A rerun without --resume says the partial summary is there, starts over and removes it.
    let o = quadsim(&["sweep", s, "--out", rerun.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    let p = rerun.join("long_summary.partial.csv");
    assert!(
        e.contains(p.to_str().unwrap())
            && e.contains(&format!(
                "partial summary of this sweep ({r} of 12288 samples)"
            ))
            && e.contains("--resume"),
        "{e}"
    );
    assert_eq!(names(&rerun), OUTPUTS.map(String::from).to_vec());
    assert_eq!(
        fs::read(rerun.join("long_summary.csv")).unwrap(),
        complete.as_bytes()
    );
    // --resume with another seed: refused, naming the partial summary; nothing changes.
    let before = fs::read(other.join("long_summary.partial.csv")).unwrap();
    let o = quadsim(&[
        "sweep",
        s,
        "--resume",
        "--seed",
        "4",
        "--out",
        other.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains(other.join("long_summary.partial.csv").to_str().unwrap()) && e.contains("seed"),
        "{e}"
    );
    assert_eq!(names(&other), ["long_summary.partial.csv"]);
    assert_eq!(
        fs::read(other.join("long_summary.partial.csv")).unwrap(),
        before
    );
    // Resumed and stopped again before another sample is done: the partial summary stays as
    // it was (rewritten with the same rows).
    let e = run_sweep(&scenario, &options(&again, true, true)).unwrap_err();
    let p = again.join("long_summary.partial.csv");
    assert_eq!(
        e.downcast_ref::<Interrupted>(),
        Some(&Interrupted {
            partial: Some(p.clone()),
            rows: r,
            samples: 12288
        }),
        "{e:#}"
    );
    assert_eq!(names(&again), ["long_summary.partial.csv"]);
    assert_eq!(fs::read(&p).unwrap(), before);
}

/// Library options: one thread, no progress bar; `stopped` sets the stop flag from the start.
fn options(out: &Path, resume: bool, stopped: bool) -> SweepOptions {
    SweepOptions {
        samples: None,
        seed: None,
        jobs: Some(1),
        keep: 0,
        out_dir: out.to_path_buf(),
        progress: false,
        shard: None,
        resume,
        stop: Some(Arc::new(AtomicBool::new(stopped))),
    }
}

/// A stop before any sample is done writes nothing; a stopped merge neither.
#[test]
fn a_stop_before_any_sample_leaves_nothing() {
    let tmp = TempDir::new("interrupt-early");
    let scenario = tmp.0.join("s.toml");
    fs::write(&scenario, SHORT).unwrap();
    let out = tmp.0.join("out");
    let e = run_sweep(&scenario, &options(&out, false, true)).unwrap_err();
    assert_eq!(
        e.downcast_ref::<Interrupted>(),
        Some(&Interrupted {
            partial: None,
            rows: 0,
            samples: 300
        })
    );
    assert!(names(&out).is_empty(), "{:?}", names(&out));
    run_sweep(&scenario, &options(&out, false, false)).unwrap();
    let merged = tmp.0.join("merged.csv");
    let e = merge_until(&merged, &[out.join("s_summary.csv")], &|| true).unwrap_err();
    assert!(e.downcast_ref::<Interrupted>().is_some(), "{e:#}");
    assert!(!merged.exists());
    assert_eq!(names(&tmp.0), ["out", "s.toml"]);
}

#[test]
fn sigterm_stops_a_sweep_the_same_way() {
    let tmp = TempDir::new("interrupt-term");
    let scenario = tmp.0.join("long.toml");
    fs::write(&scenario, LONG).unwrap();
    let cut = tmp.0.join("cut");
    let (o, took) = interrupt(&scenario, &cut, "-TERM");
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(took < Duration::from_secs(20), "stopped after {took:?}");
    assert_eq!(names(&cut), ["long_summary.partial.csv"], "{e}");
    let head = fs::read_to_string(cut.join("long_summary.partial.csv")).unwrap();
    let first = head.lines().next().unwrap();
    assert!(
        first.starts_with("# quadsim sweep v1: ") && first.contains(" partial="),
        "{first}"
    );
}

/// A short sweep for the write errors.
const SHORT: &str = r#"
[model]
kind = "1d"

[vehicle]
mass = 0.03

[solver]
method = "rk4"
dt = 0.01

[controller]
kind = "altitude"

[mission]
waypoints = [{ position = [0.0, 0.0, 1.0], hold = 1.0 }]

[sweep]
samples = 300

[[sweep.vary]]
key = "vehicle.mass"
uniform = [0.025, 0.035]
"#;

#[test]
fn write_errors_clean_up_and_name_the_file() {
    let tmp = TempDir::new("interrupt-write");
    let scenario = tmp.0.join("s.toml");
    fs::write(&scenario, SHORT).unwrap();
    let s = scenario.to_str().unwrap();
    // --keep cannot write a trajectory (a folder is in its place).
    let out = tmp.0.join("keep");
    fs::create_dir_all(out.join("s_sample1.csv")).unwrap();
    let o = quadsim(&["sweep", s, "--keep", "3", "--out", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains(out.join("s_sample1.csv").to_str().unwrap()),
        "names the file: {e}"
    );
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    // Nothing but the trajectory written before and the folder in the way.
    assert_eq!(names(&out), ["s_sample0.csv", "s_sample1.csv"], "{e}");
    // A full disk, as a file-size limit (ulimit -f, SIGXFSZ ignored: writes fail with EFBIG).
    let out = tmp.0.join("full");
    fs::create_dir(&out).unwrap();
    let o = Command::new("sh")
        .args([
            "-c",
            "trap '' XFSZ; ulimit -f 16; exec \"$0\" sweep \"$1\" --out \"$2\"",
            BIN,
            s,
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains(out.join("s_summary.csv").to_str().unwrap()) && e.contains("too large"),
        "names the file and the cause: {e}"
    );
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(names(&out).is_empty(), "{:?}", names(&out));
}

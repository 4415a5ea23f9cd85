//! `quadsim lab` end to end: every file lab.md lists is written and is what it claims to be
//! (PNGs decode to the figure size, SVGs parse, data files are non-trivial); bad input gives a
//! one-line error, exit code 1 (2 for bad usage), and leaves no file behind.

mod common;

use common::{quadsim, TempDir, FIGURES, RUNS as DATA};
use std::fs;
use std::path::{Path, PathBuf};

/// A path `name` inside a fresh temporary folder (removed when the guard drops); the path
/// itself does not exist yet.
fn temp_dir(name: &str) -> (TempDir, PathBuf) {
    let guard = TempDir::new(name);
    let path = guard.0.join(name);
    (guard, path)
}

fn png_size(path: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().expect("a valid PNG header");
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).expect("the PNG decodes");
    // Not blank: a figure has both white background and dark ink.
    let px = &buf[..info.buffer_size()];
    assert!(
        px.iter().any(|&b| b < 64) && px.contains(&255),
        "{}",
        path.display()
    );
    (info.width, info.height)
}

#[test]
fn lab_writes_every_deliverable() {
    let (_guard, out) = temp_dir("lab");
    let o = quadsim(&["lab", "--out", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for f in FIGURES {
        let png = out.join(format!("{f}.png"));
        let (w, h) = png_size(&png);
        let expect_h = match f {
            "exercise3_closed_loop_position" => 1050,
            _ if f.starts_with("exercise3") => 800,
            _ => 1800,
        };
        assert_eq!((w, h), (1000, expect_h), "{f}");
        let svg = fs::read_to_string(out.join(format!("{f}.svg"))).unwrap();
        let doc = roxmltree::Document::parse(&svg).expect("the SVG parses as XML");
        let root = doc.root_element();
        assert_eq!(root.tag_name().name(), "svg");
        assert_eq!(root.attribute("width"), Some("1000"));
        // Titles, axis labels with units and legends are in the document as text.
        for needle in ["Exercise", "Time t [s]", "ode45", "Forward Euler (N = "] {
            assert!(svg.contains(needle), "{f}.svg lacks {needle}");
        }
        // Every figure has its difference subplots, labelled with units and their largest
        // difference.
        let diff = if f.contains("closed_loop") {
            "Forward Euler − ode45 (max |Δ"
        } else {
            "Error against the exact"
        };
        assert!(svg.contains(diff), "{f}.svg lacks {diff}");
        assert!(
            svg.contains(" error [m") || svg.contains(" difference [m"),
            "{f}.svg lacks a difference axis label"
        );
        assert!(stdout.contains(&format!("{f}.png")), "stdout lists {f}.png");
    }
    for d in DATA {
        let mat = fs::read(out.join(format!("{d}.mat"))).unwrap();
        assert!(
            mat.starts_with(b"MATLAB 5.0 MAT-file") && mat.len() > 1000,
            "{d}.mat"
        );
        let csv = fs::read_to_string(out.join(format!("{d}.csv"))).unwrap();
        let header = csv.lines().next().unwrap();
        assert!(header.starts_with("t [s],"), "{d}.csv header {header}");
        assert!(csv.lines().count() > 20, "{d}.csv rows");
        assert!(stdout.contains(&format!("{d}.mat")) && stdout.contains(&format!("{d}.csv")));
    }
    // Nothing else (no temporary files) in the folder.
    let n = fs::read_dir(&out).unwrap().count();
    assert_eq!(n, 2 * FIGURES.len() + 2 * DATA.len());
    // The table of final states and the hover motor speed.
    assert!(stdout.contains("1788.55 rad/s"), "{stdout}");
    assert!(
        stdout.contains("z = 24.525000 m"),
        "ode45 ascend: z = 0.2·g·25/2 = 24.525 m"
    );
    assert!(
        stdout.contains("z = 24.279750 m"),
        "Euler ascend: a·δ²·N(N−1)/2"
    );
}

#[test]
fn options_change_what_is_written() {
    let (_guard, out) = temp_dir("opts");
    let o = quadsim(&[
        "lab",
        "--out",
        out.to_str().unwrap(),
        "--format",
        "svg",
        "--euler-steps",
        "50",
        "--vehicle",
        "hummingbird",
        "--ascend",
        "1.5",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("exercise1_position.png").exists());
    assert!(out.join("exercise1_position.svg").exists());
    let csv = fs::read_to_string(out.join("exercise1_ascend_euler.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 51,
        "N = 50 steps: 51 rows and a header"
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("hummingbird"));
    // Ascend at 1.5·m·g: ode45 gives z(5) = 0.5·0.5·g·25 = 61.3125 m.
    assert!(stdout.contains("z = 61.312500 m"), "{stdout}");
}

/// The last row of a lab CSV, as numbers.
fn last_row(path: &Path) -> Vec<f64> {
    let text = fs::read_to_string(path).unwrap();
    text.lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect()
}

#[test]
fn an_initial_roll_moves_exercise_2_as_the_tilted_thrust_says() {
    // Hover thrust m·g tilted by φ0, equal on both sides (so φ stays): ÿ = −g·sin φ0,
    // z̈ = g·(cos φ0 − 1). ode45 integrates a quadratic exactly (to rounding); forward Euler
    // with N steps of dt gives a·dt²·N(N−1)/2.
    let (_guard, out) = temp_dir("roll");
    let o = quadsim(&[
        "lab",
        "--out",
        out.to_str().unwrap(),
        "--format",
        "png",
        "--roll",
        "-12.5",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let g = 9.81f64;
    let phi = (-12.5f64).to_radians();
    let (ay, az) = (-g * phi.sin(), g * (phi.cos() - 1.0));
    // Rows: t, y, z, φ, vy, vz, ωφ.
    let ode = last_row(&out.join("exercise2_hover_ode45.csv"));
    assert!((ode[1] - ay * 12.5).abs() < 1e-9, "{ode:?}");
    assert!((ode[2] - az * 12.5).abs() < 1e-9, "{ode:?}");
    assert_eq!(ode[3], phi);
    let eul = last_row(&out.join("exercise2_hover_euler.csv"));
    let n = 100.0;
    assert!(
        (eul[1] - ay * 0.0025 * n * (n - 1.0) / 2.0).abs() < 1e-9,
        "{eul:?}"
    );
    assert!((eul[4] - ay * 5.0).abs() < 1e-9);
    // Exercise 1 is unchanged by it.
    let e1 = last_row(&out.join("exercise1_ascend_ode45.csv"));
    assert!((e1[1] - 0.2 * g * 12.5).abs() < 1e-9);
}

fn assert_fails(args: &[&str], code: i32, needle: &str, out: &Path) {
    let o = quadsim(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err}");
    if code == 1 {
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    }
    assert!(
        !out.exists() || fs::read_dir(out).unwrap().next().is_none(),
        "{args:?} left files in {}",
        out.display()
    );
}

#[test]
fn bad_input_is_one_clear_line_and_leaves_nothing() {
    let (_guard, out) = temp_dir("bad");
    let o = out.to_str().unwrap();
    // Values out of range are usage errors (exit code 2, as clap's own), naming the flag.
    assert_fails(
        &["lab", "--out", o, "--vehicle", "nope"],
        2,
        "unknown vehicle 'nope'",
        &out,
    );
    assert_fails(
        &["lab", "--out", o, "--euler-dt", "-0.05"],
        2,
        "--euler-dt",
        &out,
    );
    assert_fails(
        &["lab", "--out", o, "--euler-dt", "0"],
        2,
        "--euler-dt",
        &out,
    );
    assert_fails(
        &["lab", "--out", o, "--euler-steps", "0"],
        2,
        "--euler-steps",
        &out,
    );
    assert_fails(
        &["lab", "--out", o, "--ascend", "0.9"],
        2,
        "ascend thrust ratio",
        &out,
    );
    assert_fails(&["lab", "--out", o, "--format", "gif"], 2, "gif", &out);
    for bad in ["90", "-90", "1e3", "NaN", "inf"] {
        assert_fails(&["lab", "--out", o, "--roll", bad], 2, "--roll", &out);
    }
    // Beyond what the lab's runs can store: refused up front, not an out-of-memory abort.
    assert_fails(
        &["lab", "--out", o, "--euler-steps", "100000000"],
        2,
        "memory budget",
        &out,
    );
    assert_fails(
        &["lab", "--out", o, "--euler-dt", "1e-300"],
        2,
        "memory budget",
        &out,
    );
    // Bad usage: clap's own message, exit code 2.
    assert_fails(&["lab", "--out", o, "--euler-dt", "abc"], 2, "abc", &out);
    assert_fails(&["lab", "--no-such-option"], 2, "--no-such-option", &out);

    // An output folder that cannot be created (its parent is a file), even for root.
    let (_blocker_guard, blocker) = temp_dir("blocker");
    fs::write(&blocker, b"not a folder").unwrap();
    let target = blocker.join("lab");
    assert_fails(
        &["lab", "--out", target.to_str().unwrap()],
        1,
        "cannot create output folder",
        &target,
    );
    assert_eq!(fs::read(&blocker).unwrap(), b"not a folder");
}

#[test]
fn vehicles_lists_presets_with_sources() {
    let o = quadsim(&["vehicles"]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("crazyflie") && s.contains("hummingbird") && s.contains("RotorPy"));
}

#[test]
fn lab_help_explains_the_options() {
    let o = quadsim(&["lab", "--help"]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    for opt in [
        "--out",
        "--euler-dt",
        "--euler-steps",
        "--vehicle",
        "--format",
        "--ascend",
        "--hover",
        "--descend",
    ] {
        assert!(s.contains(opt), "lab --help lacks {opt}");
    }
}

#[test]
fn lab_report_is_written_with_the_other_files() {
    let (_guard, out) = temp_dir("lab_report");
    let o = quadsim(&[
        "lab",
        "--out",
        out.to_str().unwrap(),
        "--format",
        "svg",
        "--report",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    // 8 SVG figures, 12 runs × (MAT + CSV), and the report's two files.
    assert!(stdout.contains("wrote 34 files:"), "{stdout}");
    let pdf = fs::read(out.join("report.pdf")).unwrap();
    assert!(pdf.starts_with(b"%PDF-") && pdf.len() > 100_000);
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    // The figures are in the page even though only SVG files were asked for, and the page
    // names the command that made it.
    assert_eq!(html.matches("data:image/png;base64,").count(), 8);
    assert!(
        html.contains("--format svg --report"),
        "the command line is in the report"
    );
    // A report can never stand alone: without --report, no report files.
    let (_g2, plain) = temp_dir("lab_plain");
    assert!(quadsim(&["lab", "--out", plain.to_str().unwrap()])
        .status
        .success());
    assert!(!plain.join("report.pdf").exists() && !plain.join("report.html").exists());
}

#[test]
fn run_report_is_named_after_the_scenario() {
    let (_guard, out) = temp_dir("run_report");
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/altitude_pid_1d.toml");
    let o = quadsim(&[
        "run",
        example.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--report",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let name = quadsim::scenario::load(&example).unwrap().name;
    let pdf = fs::read(out.join(format!("{name}_report.pdf"))).unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    let html = fs::read_to_string(out.join(format!("{name}_report.html"))).unwrap();
    assert!(html.contains(&format!("quadsim run: {name}")));
}

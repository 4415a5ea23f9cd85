//! `quadsim grade PATH... [--csv]` end to end: the binary's exit codes (0 all pass, 1 a check
//! fails, 2 an input is unreadable), its text verdicts and its CSV (one row per file, RFC 4180
//! quoting). The submissions are written here by quadsim's MAT writer from loops done in the
//! test itself (the handout's forward Euler, and the closed form a·t²/2 sampled on the same
//! grid, which is what RK4 gives for constant acceleration); the grader's library is tested
//! against Octave and SciPy files in crates/quadsim/tests/grade.rs.

mod common;

use common::{quadsim, stderr, TempDir};
use quadsim::report::mat::{MatFile, MatValue};
use std::path::{Path, PathBuf};

/// Exercise 3 with `n` steps per 5 s: forward Euler (`closed_form` false) or the closed form
/// on the same grid, saved as the handout's Euler loop lays it out (t 1×(3n+1), x 2×(3n+1)).
fn exercise3(dir: &Path, name: &str, n: usize, closed_form: bool) -> PathBuf {
    let dt = 5.0 / n as f64;
    let a = |k: usize| {
        let f = if k < n {
            1.2
        } else if k < 2 * n {
            1.0
        } else {
            0.8
        };
        f * 0.03 * 9.81 / 0.03 - 9.81
    };
    let mut t = vec![0.0];
    let mut x = vec![0.0, 0.0];
    for k in 0..3 * n {
        let (z, v) = (x[2 * k], x[2 * k + 1]);
        let z1 = if closed_form {
            z + dt * v + dt * dt / 2.0 * a(k)
        } else {
            z + dt * v
        };
        x.extend_from_slice(&[z1, v + dt * a(k)]);
        t.push(t[k] + dt);
    }
    let mut m = MatFile::new("a submission");
    m.push("t", MatValue::row(&t));
    m.push(
        "x",
        MatValue::Double {
            rows: 2,
            cols: t.len(),
            data: x,
        },
    );
    let path = dir.join(name);
    std::fs::write(&path, m.to_bytes().unwrap()).unwrap();
    path
}

fn run(args: &[&Path], csv: bool) -> (u8, String, String) {
    let mut a: Vec<&str> = vec!["grade"];
    if csv {
        a.push("--csv");
    }
    a.extend(args.iter().map(|p| p.to_str().unwrap()));
    let out = quadsim(&a);
    (
        out.status.code().unwrap() as u8,
        String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr(&out),
    )
}

#[test]
fn exit_codes_0_1_2_and_text_verdicts() {
    let tmp = TempDir::new("grade-cli");
    let dir = &tmp.0;
    let good = exercise3(dir, "good.mat", 100, false);
    let good50 = exercise3(dir, "good_n50.mat", 50, false);
    let rk4 = exercise3(dir, "rk4, or not.mat", 100, true);
    let text = dir.join("notes.mat");
    std::fs::write(&text, "t = 0:0.05:15\n").unwrap();
    let missing = dir.join("missing.mat");

    let (code, out, err) = run(&[&good, &good50], false);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains("good.mat: PASS — forward Euler, exercise 3"),
        "{out}"
    );
    assert!(out.contains("N = 50 per 5 s"), "{out}");
    assert!(
        out.contains("2 files: 2 passed, 0 failed, 0 unreadable"),
        "{out}"
    );

    let (code, out, _) = run(&[&good, &rk4], false);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("[FAIL] euler recursion: not forward Euler"),
        "{out}"
    );
    assert!(out.contains("1 passed, 1 failed"), "{out}");

    for bad in [&text, &missing] {
        let (code, out, _) = run(&[&good, &rk4, bad], false);
        assert_eq!(code, 2, "{out}");
        assert!(out.contains("UNREADABLE"), "{out}");
    }
    // No path is a usage error (clap's 2 and its message).
    let out = quadsim(&["grade"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("PATH"), "{}", stderr(&out));
}

#[test]
fn csv_has_one_row_per_submission() {
    let tmp = TempDir::new("grade-csv");
    let dir = &tmp.0;
    let good = exercise3(dir, "good.mat", 100, false);
    let rk4 = exercise3(dir, "rk4, or not.mat", 100, true);
    let text = dir.join("notes.mat");
    std::fs::write(&text, "t = 0:0.05:15\n").unwrap();
    // A class: the same three submissions many times over.
    let mut paths: Vec<&Path> = Vec::new();
    for _ in 0..20 {
        paths.extend([good.as_path(), rk4.as_path(), text.as_path()]);
    }
    let (code, out, err) = run(&paths, true);
    assert_eq!(code, 2, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 61, "{out}");
    assert_eq!(
        lines[0],
        "file,verdict,method,exercise,checks_failed,reason"
    );
    assert_eq!(
        lines[1],
        format!("{},pass,forward Euler,3,,", good.display())
    );
    // A name with a comma is quoted; the reason names RK4.
    let quoted = format!(
        "\"{}\",fail,RK4 or another method exact for constant acceleration,3,euler recursion,\"not forward Euler",
        rk4.display()
    );
    assert!(lines[2].starts_with(&quoted), "{}", lines[2]);
    assert!(lines[3].starts_with(&format!("{},unreadable,,,read,", text.display())));
    assert!(lines[3].contains("not a MAT-file"), "{}", lines[3]);
    // Every row has six fields (quotes respected).
    for l in &lines {
        let mut fields = 1;
        let mut quoted = false;
        for c in l.chars() {
            match c {
                '"' => quoted = !quoted,
                ',' if !quoted => fields += 1,
                _ => {}
            }
        }
        assert_eq!(fields, 6, "{l}");
    }
}

//! `quadsim::grade` against submissions written by real tools: GNU Octave scripts that do the
//! handout's loops themselves (`save -v7`, `-v6`, `-mat7-binary`), SciPy's `savemat` (with and
//! without compression), and quadsim's own lab. The right submissions must pass, and each
//! wrong one must fail on the check that names its mistake.
//!
//! Expectations come from how each file was made (which method, which mistake), never from the
//! grader. The correct ode45 rows are generated here with `quadsim_ode::ode45`, which is
//! validated against MATLAB's ode45 elsewhere (docs/spec/ode45.md), and saved by Octave or SciPy
//! from a text file; Octave's own `ode45` is a different algorithm, and its rows are a case
//! that must be reported as not MATLAB's.
//!
//! Octave and SciPy tests skip when the tool is missing, except when the environment variable
//! CI is set: then they fail (`.ci/run` installs both).

use std::path::{Path, PathBuf};
use std::process::Command;

use quadsim::grade::{grade_bytes, grade_path, Status, Verdict};
use quadsim_ode::{ode45, Ode45Options};

const M: f64 = 0.03;
const G: f64 = 9.81;

fn tmp(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quadsim-grade-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn octave() -> Option<PathBuf> {
    let found = ["octave-cli", "octave"].iter().find_map(|name| {
        let out = Command::new("which").arg(name).output().ok()?;
        out.status
            .success()
            .then(|| PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()))
    });
    if found.is_none() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but GNU Octave is missing (.ci/run installs it)"
        );
        eprintln!("octave not installed: skipped");
    }
    found
}

fn python() -> Option<&'static str> {
    let ok = Command::new("python3")
        .args(["-c", "import scipy.io, numpy"])
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but python3 with scipy is missing"
        );
        eprintln!("python3 with scipy not installed: skipped");
    }
    ok.then_some("python3")
}

/// Runs an Octave script in `dir` (as a file: it may define functions after its first line).
fn run_octave(oct: &Path, dir: &Path, script: &str) {
    let file = dir.join("submission.m");
    std::fs::write(&file, script).unwrap();
    let out = Command::new(oct)
        .args(["--no-gui", "--quiet", "--norc"])
        .arg(&file)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "octave failed: {}\n{script}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The handout's forward-Euler loop for exercise 3 (or 1), in Octave: `thrust` picks the mode,
/// `body` is the loop body (so that wrong ones can replace it).
fn euler_script(t_end: f64, n: usize, thrust: &str, body: &str, save: &str) -> String {
    format!(
        "1;
m = {M}; g = {G};
function F = thrust(t, k, m, g)
  {thrust}
end
t0 = 0; tf = {t_end}; N = {n}; delta = (tf - t0)/N;
t = zeros(1, N+1); x = zeros(2, N+1); t(1) = t0; x(:,1) = [0; 0];
for k = 1:N
  {body}
end
{save}
"
    )
}

const EX3_BY_TIME: &str =
    "if t < 5, F = 1.2*m*g; elseif t < 10, F = 1.0*m*g; else, F = 0.8*m*g; end";
const EX3_BY_STEP: &str =
    "if k <= 100, F = 1.2*m*g; elseif k <= 200, F = 1.0*m*g; else, F = 0.8*m*g; end";
const EULER_BODY: &str = "F = thrust(t(k), k, m, g);
  t(k+1) = t(k) + delta;
  x(:,k+1) = x(:,k) + delta*[x(2,k); F/m - g];";

fn check<'a>(v: &'a Verdict, name: &str) -> &'a quadsim::grade::Check {
    v.checks
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no check {name}:\n{}", v.to_text()))
}

fn assert_pass(v: &Verdict, method: &str, exercise: u8) {
    assert_eq!(v.status, Status::Pass, "{}", v.to_text());
    assert_eq!(v.method, method, "{}", v.to_text());
    assert_eq!(v.exercise, Some(exercise), "{}", v.to_text());
}

/// Fails, on check `name` (among others, perhaps), with `words` in its reason.
fn assert_fails_on(v: &Verdict, name: &str, words: &[&str]) {
    assert_eq!(v.status, Status::Fail, "{}", v.to_text());
    let c = check(v, name);
    assert!(!c.pass, "{name} passed:\n{}", v.to_text());
    for w in words {
        assert!(
            c.reason.contains(w),
            "{name}: no '{w}' in:\n{}",
            v.to_text()
        );
    }
}

#[test]
fn octave_handout_euler_loops_pass_in_every_save_format() {
    let Some(oct) = octave() else { return };
    let dir = tmp("octave-euler");
    let mut save = String::new();
    for flag in ["-v7", "-v6", "-mat7-binary"] {
        save.push_str(&format!("save('{flag}', 'ex3{flag}.mat', 't', 'x');\n"));
    }
    // The switch by step count lands on 5 s and 10 s; by `t < 5` it is one step late because
    // t(101) accumulates to 5 − 1e-14 (still accepted, with a note).
    run_octave(
        &oct,
        &dir,
        &euler_script(15.0, 300, EX3_BY_STEP, EULER_BODY, &save),
    );
    for flag in ["-v7", "-v6", "-mat7-binary"] {
        let v = grade_path(&dir.join(format!("ex3{flag}.mat")));
        assert_pass(&v, "forward Euler", 3);
        assert!(check(&v, "euler recursion")
            .reason
            .contains("N = 100 per 5 s"));
        assert!(check(&v, "layout").reason.contains("time across"));
        let d = &check(&v, "mode durations").reason;
        assert!(
            d.contains("switch 1 at 5 s") && d.contains("switch 2 at 10 s"),
            "{d}"
        );
    }
    run_octave(
        &oct,
        &dir,
        &euler_script(
            15.0,
            300,
            EX3_BY_TIME,
            EULER_BODY,
            "save('-v7', 'late.mat', 't', 'x');",
        ),
    );
    let v = grade_path(&dir.join("late.mat"));
    assert_pass(&v, "forward Euler", 3);
    assert!(check(&v, "mode durations")
        .reason
        .contains("switch 1 one step late, at 5.05 s"));
    // One loop per mode, concatenated with the rows at 5 s and 10 s kept twice.
    let per_mode = "1;
m = 0.03; g = 9.81; delta = 0.05; T = []; X = []; x0 = [0; 0];
r = [1.2 1.0 0.8];
for s = 1:3
  t = zeros(1, 101); x = zeros(2, 101); t(1) = 5*(s-1); x(:,1) = x0;
  for k = 1:100
    t(k+1) = t(k) + delta; x(:,k+1) = x(:,k) + delta*[x(2,k); r(s)*m*g/m - g];
  end
  T = [T t]; X = [X x]; x0 = x(:,end);
end
t = T; x = X; save('-v7', 'per_mode.mat', 't', 'x');
t = [0:0.05:5, 0.05:0.05:5]; x = zeros(2, numel(t)); save('-v7', 'restart_time.mat', 't', 'x');
";
    run_octave(&oct, &dir, per_mode);
    let v = grade_path(&dir.join("per_mode.mat"));
    assert_pass(&v, "forward Euler", 3);
    let c = check(&v, "continuity");
    assert!(
        c.reason.contains("rows repeated at 5 s, 10 s"),
        "{}",
        c.reason
    );
    // (Wrong: time restarted from 0 in each segment.)
    let v = grade_path(&dir.join("restart_time.mat"));
    assert_fails_on(&v, "time", &["t decreases at row 102", "starts again"]);

    // Exercise 1, each mode, in a file named after it; N = 50 is the student's choice.
    for (mode, ratio) in [("ascend", 1.2), ("hover", 1.0), ("descend", 0.8)] {
        let name = format!("exercise1_{mode}.mat");
        run_octave(
            &oct,
            &dir,
            &euler_script(
                5.0,
                50,
                &format!("F = {ratio}*m*g;"),
                EULER_BODY,
                &format!("save('-v7', '{name}', 't', 'x');"),
            ),
        );
        let v = grade_path(&dir.join(&name));
        assert_pass(&v, "forward Euler", 1);
        assert!(check(&v, "euler recursion")
            .reason
            .contains("N = 50 per 5 s"));
        assert!(check(&v, "mode").reason.starts_with(mode));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn wrong_octave_submissions_fail_with_their_reason() {
    let Some(oct) = octave() else { return };
    let dir = tmp("octave-wrong");
    let save = |name: &str| format!("save('-v7', '{name}', 't', 'x');");
    let grade = |name: &str| grade_path(&dir.join(name));

    // RK4 instead of forward Euler.
    let rk4 = "f = @(tt, xx) [xx(2); thrust(tt, k, m, g)/m - g]; h = delta;
  k1 = f(t(k), x(:,k)); k2 = f(t(k)+h/2, x(:,k)+h/2*k1);
  k3 = f(t(k)+h/2, x(:,k)+h/2*k2); k4 = f(t(k)+h, x(:,k)+h*k3);
  x(:,k+1) = x(:,k) + h/6*(k1 + 2*k2 + 2*k3 + k4); t(k+1) = t(k) + delta;";
    run_octave(
        &oct,
        &dir,
        &euler_script(15.0, 300, EX3_BY_STEP, rk4, &save("rk4.mat")),
    );
    let v = grade("rk4.mat");
    assert_fails_on(&v, "euler recursion", &["RK4", "not forward Euler"]);
    assert!(v.method.starts_with("RK4"), "{}", v.method);

    // Semi-implicit Euler: the new velocity moves the position.
    let semi = "F = thrust(t(k), k, m, g); t(k+1) = t(k) + delta;
  x(2,k+1) = x(2,k) + delta*(F/m - g); x(1,k+1) = x(1,k) + delta*x(2,k+1);";
    run_octave(
        &oct,
        &dir,
        &euler_script(15.0, 300, EX3_BY_STEP, semi, &save("semi.mat")),
    );
    let v = grade("semi.mat");
    assert_fails_on(
        &v,
        "euler recursion",
        &["semi-implicit", "not forward Euler"],
    );
    assert_eq!(v.method, "semi-implicit Euler");

    // Ascend and descend swapped.
    let swapped = "if k <= 100, F = 0.8*m*g; elseif k <= 200, F = 1.0*m*g; else, F = 1.2*m*g; end";
    run_octave(
        &oct,
        &dir,
        &euler_script(15.0, 300, swapped, EULER_BODY, &save("swapped.mat")),
    );
    assert_fails_on(&grade("swapped.mat"), "mode sequence", &["swapped"]);

    // Gravity's sign: dvz/dt = F/m + g.
    let plus_g = "F = thrust(t(k), k, m, g); t(k+1) = t(k) + delta;
  x(:,k+1) = x(:,k) + delta*[x(2,k); F/m + g];";
    run_octave(
        &oct,
        &dir,
        &euler_script(15.0, 300, EX3_BY_STEP, plus_g, &save("plus_g.mat")),
    );
    assert_fails_on(&grade("plus_g.mat"), "mode sequence", &["gravity added"]);
    run_octave(
        &oct,
        &dir,
        &euler_script(
            5.0,
            100,
            "F = 1.2*m*g;",
            plus_g,
            &save("ex1_ascend_plus_g.mat"),
        ),
    );
    assert_fails_on(&grade("ex1_ascend_plus_g.mat"), "acceleration", &["2.2·g"]);

    // A file named ascend whose thrust descends.
    run_octave(
        &oct,
        &dir,
        &euler_script(
            5.0,
            100,
            "F = 0.8*m*g;",
            EULER_BODY,
            &save("exercise1_ascend.mat"),
        ),
    );
    assert_fails_on(&grade("exercise1_ascend.mat"), "mode", &["sign error"]);

    // One step short: the loop runs N − 1 times.
    let short = euler_script(5.0, 100, "F = 1.2*m*g;", EULER_BODY, "")
        .replace("for k = 1:N", "t = t(1:N); x = x(:, 1:N);\nfor k = 1:N-1")
        + &save("short.mat");
    run_octave(&oct, &dir, &short);
    assert_fails_on(
        &grade("short.mat"),
        "time span",
        &["one step short", "4.95"],
    );

    // Exercise 3 stopped at 10 s.
    run_octave(
        &oct,
        &dir,
        &euler_script(10.0, 200, EX3_BY_STEP, EULER_BODY, &save("ten.mat")),
    );
    let v = grade("ten.mat");
    assert_fails_on(
        &v,
        "time span",
        &["0 to 10 s", "exercise 3", "runs from 0 to 15 s"],
    );
    assert_fails_on(&v, "modes", &["2 long segments"]);

    // N = 100 over the whole 15 s: dt = 0.15 s does not divide 5 s, the switches move.
    run_octave(
        &oct,
        &dir,
        &euler_script(15.0, 100, EX3_BY_TIME, EULER_BODY, &save("coarse.mat")),
    );
    assert_fails_on(&grade("coarse.mat"), "mode durations", &["not 5 s"]);

    // Each mode restarted from the initial state.
    let restart = "F = thrust(t(k), k, m, g); t(k+1) = t(k) + delta;
  if k == 101 || k == 201, x(:,k) = [0; 0]; end
  x(:,k+1) = x(:,k) + delta*[x(2,k); F/m - g];";
    run_octave(
        &oct,
        &dir,
        &euler_script(15.0, 300, EX3_BY_STEP, restart, &save("restart.mat")),
    );
    assert_fails_on(&grade("restart.mat"), "continuity", &["jumps", "restarted"]);

    // Only the velocity reset at the switch: z stays continuous, vz jumps.
    let vreset = restart.replace("x(:,k) = [0; 0]", "x(2,k) = 0");
    run_octave(
        &oct,
        &dir,
        &euler_script(15.0, 300, EX3_BY_STEP, &vreset, &save("vreset.mat")),
    );
    assert_fails_on(
        &grade("vreset.mat"),
        "continuity",
        &["state 2 (a velocity) jumps"],
    );

    // Transposed: Euler saved with time down the rows.
    run_octave(
        &oct,
        &dir,
        &euler_script(
            15.0,
            300,
            EX3_BY_STEP,
            EULER_BODY,
            "t = t'; x = x';\nsave('-v7', 'transposed.mat', 't', 'x');",
        ),
    );
    let v = grade("transposed.mat");
    assert_fails_on(&v, "layout", &["transposed", "time down the rows"]);
    assert_eq!(v.method, "forward Euler");
    assert_eq!(v.failed().count(), 1, "{}", v.to_text());

    // Variables under other names are found and named.
    run_octave(
        &oct,
        &dir,
        &euler_script(
            15.0,
            300,
            EX3_BY_STEP,
            EULER_BODY,
            "T = t; X = x; save('-v7', 'upper.mat', 'T', 'X');",
        ),
    );
    let v = grade("upper.mat");
    assert_pass(&v, "forward Euler", 3);
    assert!(check(&v, "variables").reason.contains("time T"));

    // No t and x: unreadable, with what the file holds.
    run_octave(
        &oct,
        &dir,
        "a = [1 2 3]; b = 'hover'; save('-v7', 'none.mat', 'a', 'b');",
    );
    let v = grade("none.mat");
    assert_eq!(v.status, Status::Unreadable);
    assert!(
        v.reason().contains("a (double 1×3)") && v.reason().contains("b (char 1×5)"),
        "{}",
        v.reason()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Output times and rows `[z, vz]`.
type Rows = (Vec<f64>, Vec<[f64; 2]>);

/// `(t, rows)` of MATLAB's ode45 (quadsim_ode::ode45, default options) for a 1D flight.
fn matlab_ode45(ratio: impl Fn(f64) -> f64, span: [f64; 2], x0: [f64; 2]) -> Rows {
    let f = |t: f64, x: &[f64], d: &mut [f64]| {
        let thrust = ratio(t) * M * G;
        d[0] = x[1];
        d[1] = thrust / M - G;
    };
    let s = ode45(&f, &span, &x0, &Ode45Options::default()).unwrap();
    let rows = (0..s.t().len()).map(|i| [s.y(i)[0], s.y(i)[1]]).collect();
    (s.t().to_vec(), rows)
}

/// The rows as text for Octave's `load -ascii` / NumPy's `loadtxt`: t, z, vz per line.
fn rows_text(t: &[f64], x: &[[f64; 2]]) -> String {
    t.iter()
        .zip(x)
        .map(|(t, r)| format!("{t:.17e} {:.17e} {:.17e}\n", r[0], r[1]))
        .collect()
}

fn ex3_ratio(le: bool) -> impl Fn(f64) -> f64 {
    move |t| {
        let before = |s: f64| if le { t <= s } else { t < s };
        if before(5.0) {
            1.2
        } else if before(10.0) {
            1.0
        } else {
            0.8
        }
    }
}

/// Exercise 3 by one ode45 call per mode, each from the previous one's last row.
fn per_mode(keep: bool) -> Rows {
    let (mut t, mut x) = (Vec::new(), Vec::new());
    let mut x0 = [0.0, 0.0];
    for (i, r) in [1.2, 1.0, 0.8].into_iter().enumerate() {
        let lo = 5.0 * i as f64;
        let (ti, xi) = matlab_ode45(|_| r, [lo, lo + 5.0], x0);
        let skip = usize::from(i > 0 && !keep);
        t.extend_from_slice(&ti[skip..]);
        x.extend_from_slice(&xi[skip..]);
        x0 = *xi.last().unwrap();
    }
    (t, x)
}

#[test]
fn matlabs_ode45_rows_pass_in_each_formulation_and_octaves_own_ode45_does_not() {
    let Some(oct) = octave() else { return };
    let dir = tmp("octave-ode45");
    let cases: Vec<(&str, Rows, &str)> = vec![
        (
            "switched_lt",
            matlab_ode45(ex3_ratio(false), [0.0, 15.0], [0.0, 0.0]),
            "switched by t < 5",
        ),
        ("permode_kept", per_mode(true), "kept twice"),
        ("permode_once", per_mode(false), "at 5 s and 10 s once"),
        (
            "ex1_ascend",
            matlab_ode45(|_| 1.2, [0.0, 5.0], [0.0, 0.0]),
            "over the span",
        ),
    ];
    for (name, (t, x), _) in &cases {
        std::fs::write(dir.join(format!("{name}.txt")), rows_text(t, x)).unwrap();
        run_octave(
            &oct,
            &dir,
            &format!("A = load('-ascii', '{name}.txt'); t = A(:,1); x = A(:,2:3); save('-v7', '{name}.mat', 't', 'x'); t = t'; x = x'; save('-v6', '{name}_transposed.mat', 't', 'x');"),
        );
    }
    for (name, (t, _), words) in &cases {
        let v = grade_path(&dir.join(format!("{name}.mat")));
        assert_pass(
            &v,
            "MATLAB's ode45",
            if name.starts_with("ex1") { 1 } else { 3 },
        );
        let c = check(&v, "ode45");
        assert!(c.reason.contains(words), "{name}: {}", c.reason);
        assert!(
            c.reason.contains(&format!("{} rows", t.len())),
            "{}",
            c.reason
        );
        let v = grade_path(&dir.join(format!("{name}_transposed.mat")));
        assert_fails_on(&v, "layout", &["transposed", "time across"]);
        assert_eq!(v.method, "MATLAB's ode45");
    }
    // A row changed by 1e-9 of its scale is not MATLAB's any more.
    let (t, mut x) = matlab_ode45(|_| 1.2, [0.0, 5.0], [0.0, 0.0]);
    x[30][0] *= 1.0 + 1e-9;
    std::fs::write(dir.join("nudged.txt"), rows_text(&t, &x)).unwrap();
    run_octave(&oct, &dir, "A = load('-ascii', 'nudged.txt'); t = A(:,1); x = A(:,2:3); save('-v7', 'exercise1_ascend_nudged.mat', 't', 'x');");
    assert_fails_on(
        &grade_path(&dir.join("exercise1_ascend_nudged.mat")),
        "ode45",
        &["65 rows as MATLAB's", "values by up to"],
    );
    // Octave's own ode45: another algorithm (other steps), so not MATLAB's rows.
    run_octave(
        &oct,
        &dir,
        &format!(
            "m = {M}; g = {G};
[t, x] = ode45(@(t, x) [x(2); 1.2*m*g/m - g], [0 5], [0; 0]); save('-v7', 'octave_ascend.mat', 't', 'x');
f = @(t, x) [x(2); ((t < 5)*1.2 + (t >= 5 && t < 10)*1.0 + (t >= 10)*0.8)*m*g/m - g];
[t, x] = ode45(f, [0 15], [0; 0]); save('-v7', 'octave_ex3.mat', 't', 'x');"
        ),
    );
    for (name, ex) in [("octave_ascend.mat", 1), ("octave_ex3.mat", 3)] {
        let v = grade_path(&dir.join(name));
        assert_fails_on(&v, "ode45", &["not what MATLAB's ode45 gives", "closest"]);
        assert_eq!(v.method, "an adaptive solver other than MATLAB's ode45");
        assert_eq!(v.exercise, Some(ex));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn scipy_savemat_euler_and_ode45_pass_compressed_or_not() {
    let Some(py) = python() else { return };
    let dir = tmp("scipy");
    let (t, x) = per_mode(false);
    std::fs::write(dir.join("ode45.txt"), rows_text(&t, &x)).unwrap();
    // The handout's Euler loop in NumPy (exercise 3, switch by step), and a transposed copy.
    let script = r#"
import sys, numpy as np, scipy.io as sio
d = sys.argv[1]
m, g, N = 0.03, 9.81, 300
delta = 15.0 / N
t = np.zeros(N + 1); x = np.zeros((2, N + 1))
for k in range(N):
    F = (1.2 if k < 100 else 1.0 if k < 200 else 0.8) * m * g
    t[k + 1] = t[k] + delta
    x[:, k + 1] = x[:, k] + delta * np.array([x[1, k], F / m - g])
A = np.loadtxt(d + "/ode45.txt")
for c in (False, True):
    sio.savemat(f"{d}/euler_{c}.mat", {"t": t.reshape(1, -1), "x": x}, do_compression=c)
    sio.savemat(f"{d}/ode45_{c}.mat", {"t": A[:, :1], "x": A[:, 1:]}, do_compression=c)
    sio.savemat(f"{d}/euler_rows_{c}.mat", {"t_euler": t.reshape(-1, 1), "x_euler": x.T}, do_compression=c)
"#;
    let st = Command::new(py)
        .args(["-c", script, dir.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(st.success());
    for c in ["False", "True"] {
        assert_pass(
            &grade_path(&dir.join(format!("euler_{c}.mat"))),
            "forward Euler",
            3,
        );
        assert_pass(
            &grade_path(&dir.join(format!("ode45_{c}.mat"))),
            "MATLAB's ode45",
            3,
        );
        let v = grade_path(&dir.join(format!("euler_rows_{c}.mat")));
        assert_fails_on(&v, "layout", &["transposed"]);
        assert!(check(&v, "variables").reason.contains("t_euler"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn quadsims_own_lab_files_grade_as_correct() {
    use quadsim::lab::{run_lab, LabConfig};
    use quadsim::report::figure::Format;
    for (name, cfg) in [
        ("default", LabConfig::default()),
        (
            "variant",
            LabConfig {
                vehicle: quadsim::model::Vehicle::hummingbird(),
                euler_dt: 0.1,
                initial_roll_deg: 10.0,
                ratios: quadsim::reference::ThrustRatios {
                    ascend: 1.5,
                    ..Default::default()
                },
                ..LabConfig::default()
            },
        ),
    ] {
        let dir = tmp(&format!("lab-{name}"));
        let cfg = LabConfig {
            out_dir: dir.clone(),
            formats: vec![Format::Svg],
            ..cfg
        };
        let report = run_lab(&cfg).unwrap();
        let mats: Vec<&PathBuf> = report
            .files
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "mat"))
            .collect();
        assert_eq!(mats.len(), 12);
        for p in mats {
            let v = grade_path(p);
            let stem = p.file_stem().unwrap().to_string_lossy().to_string();
            if stem.contains("closed_loop") {
                // Not a handout exercise: the controller's thrust varies.
                assert_fails_on(&v, "modes", &["varies"]);
                continue;
            }
            let ex: u8 = stem[8..9].parse().unwrap();
            let method = if stem.ends_with("euler") {
                "forward Euler"
            } else {
                "MATLAB's ode45"
            };
            assert_pass(&v, method, ex);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn unreadable_inputs_say_why() {
    let dir = tmp("unreadable");
    let v = grade_path(&dir.join("missing.mat"));
    assert_eq!(v.status, Status::Unreadable);
    assert!(v.reason().contains("cannot open"), "{}", v.reason());
    // Version 7.3: an HDF5 file behind MATLAB's 512-byte header.
    let mut h = vec![b' '; 512];
    h[..19].copy_from_slice(b"MATLAB 7.3 MAT-file");
    h.extend_from_slice(b"\x89HDF\r\n\x1a\n");
    h.resize(4096, 0);
    let v = grade_bytes("v73.mat", &h);
    assert_eq!(v.status, Status::Unreadable);
    assert!(
        v.reason().contains("7.3") && v.reason().contains("-v7"),
        "{}",
        v.reason()
    );
    let v = grade_bytes("notes.mat", b"t,z,vz\n0,0,0\n0.05,0,0.0981\n");
    assert_eq!(v.status, Status::Unreadable);
    assert!(v.reason().contains("not a MAT-file"), "{}", v.reason());
    assert!(
        v.csv_row().starts_with("notes.mat,unreadable,,,read,"),
        "{}",
        v.csv_row()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn hostile_bytes_give_a_verdict_never_a_panic() {
    use quadsim::report::mat::{MatFile, MatValue};
    let n = 101;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.05).collect();
    let mut x = Vec::new();
    let (mut z, mut v) = (0.0, 0.0);
    for _ in 0..n {
        x.extend_from_slice(&[z, v]);
        z += 0.05 * v;
        v += 0.05 * 1.962;
    }
    let mut m = MatFile::new("hostile");
    m.push("t", MatValue::row(&t));
    m.push(
        "x",
        MatValue::Double {
            rows: 2,
            cols: n,
            data: x,
        },
    );
    let bytes = m.to_bytes().unwrap();
    assert_eq!(grade_bytes("a.mat", &bytes).status, Status::Pass);
    for i in 128..bytes.len() {
        for bit in [0x01u8, 0x40, 0xff] {
            let mut b = bytes.clone();
            b[i] ^= bit;
            let _ = grade_bytes("a.mat", &b).to_text();
        }
    }
    for cut in 0..bytes.len() {
        let _ = grade_bytes("a.mat", &bytes[..cut]);
    }
    // Extreme times and values: a verdict, quickly.
    let start = std::time::Instant::now();
    for (tv, xv) in [
        (
            vec![0.0, 1e-200, 2e-200, 1e200],
            vec![0.0, 0.0, 1.0, 1e300, -1e300, 5.0, 0.0, 1e-300],
        ),
        (
            vec![0.0, 5.0, 10.0, 15.0],
            vec![0.0, 0.0, 1e308, -1e308, 0.0, 1e308, 1.0, 1.0],
        ),
        (vec![-1e6, 0.0, 1e6], vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
        (
            vec![7.0, 8.0, 9.0, 9.5, 12.0],
            vec![0.0, 1.0, 1.0, 1.0, 2.0, 0.0, 2.0, 0.0, 9.0, -3.0],
        ),
    ] {
        let n = tv.len();
        let mut m = MatFile::new("extreme");
        m.push("t", MatValue::row(&tv));
        m.push(
            "x",
            MatValue::Double {
                rows: 2,
                cols: n,
                data: xv,
            },
        );
        let v = grade_bytes("extreme.mat", &m.to_bytes().unwrap());
        assert_eq!(v.status, Status::Fail, "{}", v.to_text());
    }
    assert!(start.elapsed().as_secs() < 20, "{:?}", start.elapsed());
    // NaN, a 2×2 x, a scalar t.
    for (tv, xv) in [
        (
            MatValue::row(&[0.0, f64::NAN, 1.0]),
            MatValue::row(&[0.0; 6]),
        ),
        (MatValue::row(&[0.0, 1.0]), MatValue::row(&[0.0; 4])),
        (MatValue::scalar(1.0), MatValue::row(&[0.0; 2])),
        (MatValue::row(&[0.0, 1.0, 0.5]), MatValue::row(&[0.0; 6])),
    ] {
        let mut m = MatFile::new("odd");
        m.push("t", tv);
        m.push("x", xv);
        let v = grade_bytes("odd.mat", &m.to_bytes().unwrap());
        assert_eq!(v.status, Status::Fail, "{}", v.to_text());
    }
}

//! Grading submitted `.mat` files of the lab "ECE 8 Lab 3: Introduction to Quadcopters
//! (Part 1)" (`docs/grade.md`): one file in, a [`Verdict`] out — pass or fail, and a list of
//! [`Check`]s, each with a human reason.
//!
//! What is checked, from the data alone (a student's file holds `t` and `x`, nothing else can be
//! relied on):
//!
//! - the variables: `t` and `x`, or a common variant (`T`, `X`, `t_euler`, `y`, `time`, …);
//! - the layout: forward Euler as the handout's loop writes it (`t` 1×(N+1), `x` states×(N+1),
//!   time across the columns), ode45 as `[t, x] = ode45(...)` returns it (`t` a column, `x`
//!   rows×states, time down the rows). A transposed layout is read and graded, but the layout
//!   check fails and says so;
//! - the exercise, from the time span and the number of constant-acceleration segments
//!   (1: one mode over 0–5 s; 2: the 2D hover, six states; 3: ascend, hover, descend over
//!   0–5–10–15 s), and the mode accelerations, inferred from the velocity's slope;
//! - the method: the forward-Euler recursion z(k+1) = z(k) + dt·vz(k), vz(k+1) = vz(k) +
//!   dt·a(t(k)) row to row; RK4 (z(k+1) = z(k) + dt·vz(k) + dt²/2·a, which every method exact
//!   for constant acceleration gives) and semi-implicit Euler (+ dt²·a) are recognised and
//!   named; an ode45 result is compared with what MATLAB's ode45 gives for the inferred model
//!   ([`quadsim_ode::ode45`], which reproduces it step for step) in the usual formulations,
//!   rows, times and values to [`ODE45_TOL`] of their scale;
//! - exercise 3's mode sequence and durations, continuity, the initial state, and plausible
//!   accelerations ((ratio − 1)·g: ascend > 0, hover = 0, descend < 0).
//!
//! Input is untrusted: the file is read within [`MAX_FILE_BYTES`] and the reader's
//! [`Limits`], the reference solutions are bounded in steps, and no input panics.

use std::fmt::Write as _;
use std::io::Read;
use std::path::Path;

use quadsim_ode::{ode45, Ode45Options};

use crate::model::G;
use crate::report::matread::{read_within, Limits, MatData, MatVariable};

/// The largest file graded (bytes); a larger one is unreadable.
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// The largest number of rows graded.
pub const MAX_ROWS: usize = 10_000_000;

/// Relative tolerance of the ode45 comparison: times and values must agree with MATLAB's rows
/// to this fraction of their scale (the largest magnitude of that column, at least 1).
pub const ODE45_TOL: f64 = 1e-12;

/// Relative tolerance of the fixed-step recursions (forward Euler, RK4, semi-implicit), of the
/// scale max|position| + dt·max|velocity|.
pub const RECURSION_TOL: f64 = 1e-9;

/// Mode switch times of exercise 3 [s] (ascend 0–5 s, hover 5–10 s, descend 10–15 s).
pub const SWITCHES: [f64; 2] = [5.0, 10.0];

/// The outcome of grading one file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Every check passed.
    Pass,
    /// The file was read and at least one check failed.
    Fail,
    /// The file could not be graded: missing, not a MAT-file, version 7.3, no `t`/`x`.
    Unreadable,
}

impl Status {
    /// "pass", "fail" or "unreadable".
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Pass => "pass",
            Status::Fail => "fail",
            Status::Unreadable => "unreadable",
        }
    }
}

/// One check: its name, whether it passed, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// A short name ("variables", "layout", "euler recursion", "ode45", …).
    pub name: &'static str,
    /// Whether it passed.
    pub pass: bool,
    /// The reason, for a person.
    pub reason: String,
}

/// The verdict on one file.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The file as given.
    pub file: String,
    /// Pass, fail or unreadable.
    pub status: Status,
    /// The method detected ("forward Euler", "MATLAB's ode45", "RK4 or another method exact for
    /// constant acceleration", "semi-implicit Euler", "an adaptive solver other than MATLAB's
    /// ode45", "unknown"), empty when unreadable.
    pub method: String,
    /// The exercise recognised (1, 2 or 3).
    pub exercise: Option<u8>,
    /// The checks, in the order they were made (for an unreadable file, one check saying why).
    pub checks: Vec<Check>,
}

impl Verdict {
    fn unreadable(file: &str, reason: String) -> Verdict {
        Verdict {
            file: file.to_string(),
            status: Status::Unreadable,
            method: String::new(),
            exercise: None,
            checks: vec![Check {
                name: "read",
                pass: false,
                reason,
            }],
        }
    }

    /// The checks that failed.
    pub fn failed(&self) -> impl Iterator<Item = &Check> {
        self.checks.iter().filter(|c| !c.pass)
    }

    /// The first failed check's reason, or "all checks passed".
    pub fn reason(&self) -> String {
        self.failed()
            .next()
            .map(|c| c.reason.clone())
            .unwrap_or_else(|| "all checks passed".into())
    }

    /// The verdict as text: a header line, then one line per check.
    pub fn to_text(&self) -> String {
        let mut s = format!("{}: {}", self.file, self.status.as_str().to_uppercase());
        if !self.method.is_empty() {
            let _ = write!(s, " — {}", self.method);
        }
        if let Some(e) = self.exercise {
            let _ = write!(s, ", exercise {e}");
        }
        s.push('\n');
        for c in &self.checks {
            let _ = writeln!(
                s,
                "  [{}] {}: {}",
                if c.pass { "pass" } else { "FAIL" },
                c.name,
                c.reason
            );
        }
        s
    }

    /// The CSV header of [`Verdict::csv_row`].
    pub const CSV_HEADER: &'static str = "file,verdict,method,exercise,checks_failed,reason";

    /// One CSV row (RFC 4180 quoting): file, verdict, method, exercise, the failed checks'
    /// names separated by `;`, and the first failed check's reason.
    pub fn csv_row(&self) -> String {
        let failed: Vec<&str> = self.failed().map(|c| c.name).collect();
        let fields = [
            self.file.clone(),
            self.status.as_str().to_string(),
            self.method.clone(),
            self.exercise.map(|e| e.to_string()).unwrap_or_default(),
            failed.join(";"),
            if self.status == Status::Pass {
                String::new()
            } else {
                self.reason()
            },
        ];
        fields
            .iter()
            .map(|f| csv_field(f))
            .collect::<Vec<_>>()
            .join(",")
    }
}

fn csv_field(f: &str) -> String {
    if f.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", f.replace('"', "\"\""))
    } else {
        f.to_string()
    }
}

/// Grades the file at `path` (read within [`MAX_FILE_BYTES`]).
pub fn grade_path(path: &Path) -> Verdict {
    let name = path.display().to_string();
    let bytes = match std::fs::File::open(path) {
        Ok(f) => {
            let mut buf = Vec::new();
            match f.take(MAX_FILE_BYTES + 1).read_to_end(&mut buf) {
                Ok(_) if buf.len() as u64 > MAX_FILE_BYTES => {
                    return Verdict::unreadable(
                        &name,
                        format!("larger than {} MiB: not graded", MAX_FILE_BYTES >> 20),
                    )
                }
                Ok(_) => buf,
                Err(e) => return Verdict::unreadable(&name, format!("cannot read the file: {e}")),
            }
        }
        Err(e) => return Verdict::unreadable(&name, format!("cannot open the file: {e}")),
    };
    grade_bytes(&name, &bytes)
}

/// Grades the MAT-file `bytes`; `file` names it in the verdict (its name may say which mode an
/// exercise 1 file is meant to fly: "ascend", "hover" or "descend").
pub fn grade_bytes(file: &str, bytes: &[u8]) -> Verdict {
    let limits = Limits {
        inflated: MAX_FILE_BYTES,
        depth: 16,
    };
    let vars = match read_within(bytes, &limits) {
        Ok(v) => v,
        Err(e) => return Verdict::unreadable(file, format!("not readable as a MAT-file: {e}")),
    };
    let (tv, xv, note) = match find_tx(&vars) {
        Ok(found) => found,
        Err(reason) => return Verdict::unreadable(file, reason),
    };
    let mut g = Grader {
        checks: Vec::new(),
        file,
    };
    let method_and_exercise = g.grade(tv, xv, note);
    let (method, exercise) = method_and_exercise.unwrap_or_else(|| ("unknown".into(), None));
    let status = if g.checks.iter().all(|c| c.pass) {
        Status::Pass
    } else {
        Status::Fail
    };
    Verdict {
        file: file.to_string(),
        status,
        method,
        exercise,
        checks: g.checks,
    }
}

/// Finds the time and state variables: exact `t`/`x` first, then variants. Returns them and a
/// note on what was chosen.
fn find_tx(vars: &[MatVariable]) -> Result<(&MatVariable, &MatVariable, String), String> {
    let numeric = |v: &&MatVariable| matches!(v.value, MatData::Numeric { .. });
    // Time names in order of preference, state names likewise.
    let time_rank = |n: &str| -> Option<usize> {
        let l = n.to_ascii_lowercase();
        if n == "t" {
            Some(0)
        } else if l == "t" {
            Some(1)
        } else if l == "time" || l == "tout" || l == "tt" {
            Some(2)
        } else if l.starts_with("t_") || l.starts_with("time_") {
            Some(3)
        } else if l.starts_with('t') && l.len() <= 8 && !l.starts_with("th") {
            Some(4)
        } else {
            None
        }
    };
    let state_rank = |n: &str| -> Option<usize> {
        let l = n.to_ascii_lowercase();
        if n == "x" {
            Some(0)
        } else if l == "x" {
            Some(1)
        } else if l == "y" || l == "state" || l == "states" || l == "xout" || l == "yout" {
            Some(2)
        } else if l.starts_with("x_") || l.starts_with("y_") || l.starts_with("state_") {
            Some(3)
        } else if l.starts_with('x') && l.len() <= 8 {
            Some(4)
        } else {
            None
        }
    };
    let suffix = |n: &str| -> String {
        let l = n.to_ascii_lowercase();
        let l = l.trim_start_matches("time").trim_start_matches("state");
        l.get(1..).unwrap_or("").trim_start_matches('_').to_string()
    };
    let ts: Vec<&MatVariable> = vars
        .iter()
        .filter(numeric)
        .filter(|v| time_rank(&v.name).is_some())
        .collect();
    let xs: Vec<&MatVariable> = vars
        .iter()
        .filter(numeric)
        .filter(|v| state_rank(&v.name).is_some())
        .collect();
    // The best pair: lowest rank sum, preferring names with the same suffix (t_euler, x_euler).
    let mut best: Option<(usize, &MatVariable, &MatVariable)> = None;
    for t in &ts {
        for x in &xs {
            let same = suffix(&t.name) == suffix(&x.name);
            let score = time_rank(&t.name).unwrap_or(9)
                + state_rank(&x.name).unwrap_or(9)
                + if same { 0 } else { 10 };
            if best.is_none_or(|b| score < b.0) {
                best = Some((score, t, x));
            }
        }
    }
    match best {
        Some((_, t, x)) => {
            let mut note = format!(
                "time {} {}, states {} {}",
                t.name,
                t.value.describe(),
                x.name,
                x.value.describe()
            );
            if t.name != "t" || x.name != "x" {
                note.push_str(" (no variables named exactly t and x; these are the closest names)");
            }
            let others: Vec<String> = ts
                .iter()
                .chain(xs.iter())
                .filter(|v| v.name != t.name && v.name != x.name)
                .map(|v| v.name.clone())
                .collect();
            if !others.is_empty() {
                let _ = write!(note, "; also found {} (not graded)", others.join(", "));
            }
            Ok((t, x, note))
        }
        None => {
            let found: Vec<String> = vars
                .iter()
                .map(|v| format!("{} ({})", v.name, v.value.describe()))
                .collect();
            Err(if found.is_empty() {
                "no variables in the file: save t and x, e.g. save('file.mat', 't', 'x')".into()
            } else {
                format!(
                    "no time and state variables (t and x) found; the file holds {}",
                    found.join(", ")
                )
            })
        }
    }
}

/// The submission, normalised: time down, states in columns.
struct Data {
    t: Vec<f64>,
    /// `x[j][k]`: state j at row k.
    x: Vec<Vec<f64>>,
    /// Half the state count: positions are x[..m], velocities x[m..].
    m: usize,
}

impl Data {
    fn n(&self) -> usize {
        self.t.len()
    }
    fn row(&self, k: usize) -> Vec<f64> {
        self.x.iter().map(|c| c[k]).collect()
    }
}

/// How the file lays time out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Orientation {
    /// t 1×n, x states×n.
    Across,
    /// t n×1, x n×states.
    Down,
}

/// A run of output intervals with one constant acceleration.
#[derive(Debug, Clone)]
struct Segment {
    /// First and last row (the rows bounding the run of intervals).
    first: usize,
    last: usize,
    /// The acceleration of each velocity component.
    a: Vec<f64>,
}

struct Grader<'a> {
    checks: Vec<Check>,
    file: &'a str,
}

/// Formats a number compactly for reasons (6 significant digits).
fn f(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{v:.3e}")
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

impl Grader<'_> {
    fn check(&mut self, name: &'static str, pass: bool, reason: impl Into<String>) -> bool {
        self.checks.push(Check {
            name,
            pass,
            reason: reason.into(),
        });
        pass
    }

    /// Grades the pair; returns (method, exercise) when it got that far.
    fn grade(
        &mut self,
        tv: &MatVariable,
        xv: &MatVariable,
        note: String,
    ) -> Option<(String, Option<u8>)> {
        let (tdims, treal, timag, tclass) = numeric(tv)?;
        let (xdims, xreal, ximag, xclass) = numeric(xv)?;
        // Shapes.
        let is_vec = tdims.len() == 2 && (tdims[0] == 1 || tdims[1] == 1);
        let n = treal.len();
        if !is_vec || n < 3 {
            self.check(
                "variables",
                false,
                format!(
                    "{note}: {} must be a vector of at least 3 times, it is {}",
                    tv.name,
                    tv.value.describe()
                ),
            );
            return None;
        }
        if n > MAX_ROWS {
            self.check(
                "variables",
                false,
                format!("{note}: more than {MAX_ROWS} rows, not graded"),
            );
            return None;
        }
        let t_orient = if tdims[0] == 1 {
            Orientation::Across
        } else {
            Orientation::Down
        };
        let x_orient = if xdims.len() != 2 {
            None
        } else if xdims[0] == n && xdims[1] != n {
            Some(Orientation::Down)
        } else if xdims[1] == n && xdims[0] != n {
            Some(Orientation::Across)
        } else {
            None
        };
        let Some(x_orient) = x_orient else {
            self.check(
                "variables",
                false,
                format!(
                    "{note}: {} must be a matrix with one dimension equal to the {n} times of {}",
                    xv.name, tv.name
                ),
            );
            return None;
        };
        let states = xreal.len() / n;
        if states == 0 || states % 2 != 0 || states > 64 {
            self.check(
                "variables",
                false,
                format!(
                    "{note}: {states} states; the lab's models have positions then velocities (2 for the 1D model [z; vz], 6 for the 2D model)"
                ),
            );
            return None;
        }
        let mut problems = Vec::new();
        if timag.is_some() || ximag.is_some() {
            problems.push("complex values (the imaginary part is ignored)".to_string());
        }
        for (name, class) in [(&tv.name, tclass), (&xv.name, xclass)] {
            if class != "double" {
                problems.push(format!(
                    "{name} is {class}, not double: values lose precision"
                ));
            }
        }
        if treal.iter().chain(xreal.iter()).any(|v| !v.is_finite()) {
            self.check(
                "variables",
                false,
                format!("{note}: NaN or infinite values"),
            );
            return None;
        }
        if problems.is_empty() {
            self.check("variables", true, note);
        } else {
            self.check(
                "variables",
                false,
                format!("{note}: {}", problems.join("; ")),
            );
        }
        // Normalise: x[j][k], column-major input.
        let x: Vec<Vec<f64>> = (0..states)
            .map(|j| {
                (0..n)
                    .map(|k| match x_orient {
                        Orientation::Down => xreal[j * n + k],
                        Orientation::Across => xreal[k * states + j],
                    })
                    .collect()
            })
            .collect();
        let raw = Data {
            t: treal.clone(),
            x,
            m: states / 2,
        };
        // Time must not decrease.
        // Times equal to rounding (a segment's accumulated end, 10 + 2e-15, then the next
        // segment's exact start, 10) are one time, a repeated row.
        let t_tol = 1e-12 * max_abs(&raw.t).max(1.0);
        if let Some(k) = (0..n - 1).find(|&k| raw.t[k + 1] < raw.t[k] - t_tol) {
            self.check(
                "time",
                false,
                format!(
                    "t decreases at row {}: {} after {}{}",
                    k + 2,
                    f(raw.t[k + 1]),
                    f(raw.t[k]),
                    if raw.t[k + 1] <= raw.t[0] + 2.0 * (raw.t[1] - raw.t[0]).abs() + t_tol {
                        " — each segment's time starts again from 0? Exercise 3's segments run over [0 5], [5 10], [10 15]"
                    } else {
                        ""
                    }
                ),
            );
            return Some(("unknown".into(), None));
        }
        if raw.t[n - 1] <= raw.t[0] {
            self.check("time", false, "t does not advance");
            return Some(("unknown".into(), None));
        }
        // Repeated rows (segment joins): kept for the continuity check, dropped for the rest.
        let mut dup_times = Vec::new();
        let mut keep = vec![true; n];
        for k in 0..n - 1 {
            if (raw.t[k + 1] - raw.t[k]).abs() <= t_tol {
                keep[k + 1] = false;
                dup_times.push(raw.t[k]);
            }
        }
        let d = Data {
            t: (0..n).filter(|&k| keep[k]).map(|k| raw.t[k]).collect(),
            x: raw
                .x
                .iter()
                .map(|c| (0..n).filter(|&k| keep[k]).map(|k| c[k]).collect())
                .collect(),
            m: raw.m,
        };
        if d.n() < 3 {
            self.check("time", false, "fewer than 3 distinct times");
            return Some(("unknown".into(), None));
        }
        let segs = segments(&d);

        // Fixed-step analysis.
        let dts: Vec<f64> = d.t.windows(2).map(|w| w[1] - w[0]).collect();
        let mut sorted = dts.clone();
        sorted.sort_by(f64::total_cmp);
        let dt_med = sorted[sorted.len() / 2];
        let uniform = dts
            .iter()
            .all(|&h| (h - dt_med).abs() <= 1e-9 * dt_med.max(1e-300));
        let fixed = recursions(&d);

        // Exercise.
        let span = (d.t[0], d.t[d.n() - 1]);
        let mut majors: Vec<&Segment> = segs
            .iter()
            .filter(|s| d.t[s.last] - d.t[s.first] >= 0.1 * (span.1 - span.0))
            .collect();
        let exercise = if raw.m == 3 {
            2
        } else if (span.1 - 15.0).abs() <= 1e-6 || majors.len() >= 2 {
            3
        } else {
            1
        };
        if exercise == 3 && majors.len() != 3 {
            // A solver that steps across the switches smears them into short segments: take
            // the segment covering most of each mode's 5 s, when they are three different ones.
            let windows = [
                (0.0, SWITCHES[0]),
                (SWITCHES[0], SWITCHES[1]),
                (SWITCHES[1], 15.0),
            ];
            let picked: Vec<Option<&Segment>> = windows
                .iter()
                .map(|&(lo, hi)| {
                    segs.iter()
                        .map(|s| {
                            let cover = d.t[s.last].min(hi) - d.t[s.first].max(lo);
                            (cover, s)
                        })
                        .filter(|(c, _)| *c >= 0.4 * (hi - lo))
                        .max_by(|a, b| a.0.total_cmp(&b.0))
                        .map(|(_, s)| s)
                })
                .collect();
            if let [Some(a), Some(b), Some(c)] = picked[..] {
                if a.first < b.first && b.first < c.first {
                    majors = vec![a, b, c];
                }
            }
        }

        // Continuity: no jump beyond what the modes' accelerations allow (half as much again,
        // for an adaptive solver's step across a switch); with no long segment, the largest
        // slope anywhere.
        let amax = if majors.is_empty() || segs.len() > 12 {
            segs.iter().fold(0.0f64, |a, s| a.max(max_abs(&s.a)))
        } else {
            1.5 * majors.iter().fold(0.0f64, |a, s| a.max(max_abs(&s.a)))
        };
        self.continuity(&raw, amax, &dup_times);

        // ode45 against MATLAB's, for the inferred model.
        let ode = self.ode45_match(&d, &raw, exercise, &majors);

        // The method.
        let layout_down = x_orient == Orientation::Down;
        let ode_exact = ode.as_ref().is_some_and(|o| o.matched.is_some());
        let method = if ode_exact && (layout_down || !(uniform && fixed.euler_all)) {
            Method::Ode45
        } else if uniform && fixed.euler_all {
            Method::Euler
        } else if uniform && fixed.rk4 * 10 >= fixed.steps * 9 {
            Method::Rk4
        } else if uniform && fixed.semi * 10 >= fixed.steps * 9 {
            Method::SemiImplicit
        } else if uniform && fixed.euler * 10 >= fixed.steps * 9 {
            Method::Euler
        } else if !uniform {
            Method::OtherAdaptive
        } else {
            Method::Unknown
        };

        // Layout.
        let shape = format!(
            "{} {}, {} {}",
            tv.name,
            tv.value.describe().split(' ').nth(1).unwrap_or(""),
            xv.name,
            xv.value.describe().split(' ').nth(1).unwrap_or("")
        );
        let how = |o: Orientation| match o {
            Orientation::Across => "time across the columns",
            Orientation::Down => "time down the rows",
        };
        let mixed = t_orient != x_orient;
        // The layout each kind of method is written in: a loop fills x(:, k+1) (time across);
        // [t, x] = ode45(...) returns time down the rows.
        let layout = match method {
            Method::Euler | Method::Rk4 | Method::SemiImplicit => Some((
                Orientation::Across,
                "as the handout's loop fills x(:,k+1)",
                format!("the handout's Euler loop gives t 1×(N+1) and x {states}×(N+1)"),
            )),
            Method::Ode45 | Method::OtherAdaptive => Some((
                Orientation::Down,
                "as [t, x] = ode45(...) returns them",
                format!("[t, x] = ode45(...) gives t as a column and x rows×{states}"),
            )),
            Method::Unknown => None,
        };
        match layout {
            Some((want, made, expected)) => {
                let ok = x_orient == want && !mixed;
                let text = if ok {
                    format!("{shape}: {}, {made}", how(x_orient))
                } else {
                    let t_too = if mixed {
                        format!(", {} with {}", tv.name, how(t_orient))
                    } else {
                        String::new()
                    };
                    format!(
                        "{shape}: {}{t_too}; {expected} ({}): transposed",
                        how(x_orient),
                        how(want)
                    )
                };
                self.check("layout", ok, text);
            }
            None => {
                self.check("layout", !mixed, format!("{shape}: {}", how(x_orient)));
            }
        }

        // The method's own check.
        match method {
            Method::Euler => {
                let ok = fixed.euler_all;
                let per5 = 5.0 / dt_med;
                let n_text = if (per5 - per5.round()).abs() < 1e-6 {
                    format!(", N = {} per 5 s", per5.round())
                } else {
                    String::new()
                };
                self.check(
                    "euler recursion",
                    ok,
                    if ok {
                        format!(
                            "x(k+1) = x(k) + dt·f(t(k), x(k)) holds on all {} steps (dt = {} s{n_text}; the handout leaves N to the student, quadsim's lab uses 100)",
                            fixed.steps,
                            f(dt_med)
                        )
                    } else {
                        format!(
                            "the forward-Euler recursion holds on {} of {} steps only{}",
                            fixed.euler,
                            fixed.steps,
                            fixed
                                .first_euler_break
                                .map(|k| format!("; it first breaks at t = {} s", f(d.t[k])))
                                .unwrap_or_default()
                        )
                    },
                );
            }
            Method::Rk4 => {
                self.check(
                    "euler recursion",
                    false,
                    format!(
                        "not forward Euler: z(k+1) = z(k) + dt·vz(k) + dt²/2·a holds on {} of {} steps (dt = {} s), which is RK4 (or another method exact for constant acceleration: Heun, midpoint, the closed form); forward Euler gives z(k+1) = z(k) + dt·vz(k)",
                        fixed.rk4,
                        fixed.steps,
                        f(dt_med)
                    ),
                );
            }
            Method::SemiImplicit => {
                self.check(
                    "euler recursion",
                    false,
                    format!(
                        "not forward Euler: z(k+1) = z(k) + dt·vz(k+1) holds on {} of {} steps, which is semi-implicit (or backward) Euler; forward Euler uses vz(k)",
                        fixed.semi, fixed.steps
                    ),
                );
            }
            Method::Ode45 | Method::OtherAdaptive => {}
            Method::Unknown => {
                self.check(
                    "method",
                    false,
                    format!(
                        "equal steps of {} s, but neither forward Euler (holds on {} of {} steps), RK4 ({}) nor semi-implicit Euler ({})",
                        f(dt_med),
                        fixed.euler,
                        fixed.steps,
                        fixed.rk4,
                        fixed.semi
                    ),
                );
            }
        }
        if matches!(method, Method::Ode45 | Method::OtherAdaptive) {
            match &ode {
                Some(o) => {
                    let reason = o.reason.clone();
                    self.check("ode45", o.matched.is_some(), reason);
                }
                None => {
                    self.check(
                        "ode45",
                        false,
                        "unequal steps, but no model to compare with MATLAB's ode45 could be inferred (see the other checks)",
                    );
                }
            }
        }

        // Exercise, span, modes.
        self.exercise_checks(&d, exercise, &segs, &majors, span);
        Some((method.label().to_string(), Some(exercise)))
    }

    /// Rows must join continuously: no jump larger than the velocities and accelerations allow
    /// (a restart from zero at a switch, a repeated time with another state).
    fn continuity(&mut self, raw: &Data, amax: f64, dups: &[f64]) -> bool {
        let m = raw.m;
        let n = raw.n();
        let a = amax * 1.001 + 1e-9;
        for k in 0..n - 1 {
            let h = (raw.t[k + 1] - raw.t[k]).max(0.0);
            for j in 0..m {
                let (p0, p1) = (raw.x[j][k], raw.x[j][k + 1]);
                let (v0, v1) = (raw.x[m + j][k], raw.x[m + j][k + 1]);
                let vs = v0.abs().max(v1.abs());
                let pscale = 1e-9 * (1.0 + p0.abs().max(p1.abs()));
                let vscale = 1e-9 * (1.0 + vs);
                let dp = (p1 - p0).abs();
                let dv = (v1 - v0).abs();
                if dp > (vs * h + a * h * h) * 1.001 + pscale || dv > a * h * 1.001 + vscale {
                    let (what, from, to) = if dp > (vs * h + a * h * h) * 1.001 + pscale {
                        (format!("state {} (a position)", j + 1), p0, p1)
                    } else {
                        (format!("state {} (a velocity)", m + j + 1), v0, v1)
                    };
                    return self.check(
                        "continuity",
                        false,
                        format!(
                            "{what} jumps from {} to {} between t = {} s and t = {} s (rows {} and {}): more than the velocities and accelerations allow — a segment restarted from the initial state?",
                            f(from),
                            f(to),
                            f(raw.t[k]),
                            f(raw.t[k + 1]),
                            k + 1,
                            k + 2
                        ),
                    );
                }
            }
        }
        let mut reason = "no jumps: every row follows from the previous one".to_string();
        if !dups.is_empty() {
            let ts: Vec<String> = dups.iter().map(|t| format!("{} s", f(*t))).collect();
            let _ = write!(
                reason,
                " (rows repeated at {}, with equal states: segments joined)",
                ts.join(", ")
            );
        }
        self.check("continuity", true, reason)
    }

    /// The exercise's own checks: span, initial state, modes, durations, plausible values.
    fn exercise_checks(
        &mut self,
        d: &Data,
        exercise: u8,
        segs: &[Segment],
        majors: &[&Segment],
        span: (f64, f64),
    ) {
        let want_end = if exercise == 3 { 15.0 } else { 5.0 };
        let span_ok = span.0.abs() <= 1e-9 && (span.1 - want_end).abs() <= 1e-9 * want_end;
        let what = match exercise {
            1 => "exercise 1 (one mode, 1D)",
            2 => "exercise 2 (2D hover, six states)",
            _ => "exercise 3 (ascend, hover, descend)",
        };
        self.check(
            "time span",
            span_ok,
            if span_ok {
                format!("t runs from 0 to {} s: {what}", f(want_end))
            } else {
                let step = d.t[d.n() - 1] - d.t[d.n() - 2];
                let short = ((want_end - span.1) - step).abs() <= 1e-6 * step;
                format!(
                    "t runs from {} to {} s; {what} runs from 0 to {} s{}",
                    f(span.0),
                    f(span.1),
                    f(want_end),
                    if short {
                        " — one step short: the loop runs N−1 times (for k = 1:N fills x(:, N+1))"
                    } else {
                        ""
                    }
                )
            },
        );
        // Initial state: the handout's i_c = [0; 0] (2D: any roll).
        let x0 = d.row(0);
        let bad: Vec<String> = x0
            .iter()
            .enumerate()
            .filter(|&(j, v)| !(exercise == 2 && j == 2) && v.abs() > 1e-12)
            .map(|(j, v)| format!("x{}(0) = {}", j + 1, f(*v)))
            .collect();
        self.check(
            "initial state",
            bad.is_empty(),
            if bad.is_empty() {
                "starts from rest at zero, the handout's i_c = [0; 0]".to_string()
            } else {
                format!("{}: the handout starts from i_c = [0; 0]", bad.join(", "))
            },
        );
        let m = d.m;
        let desc = |s: &Segment| -> String {
            format!(
                "{}–{} s at {} m/s²",
                f(d.t[s.first]),
                f(d.t[s.last]),
                s.a.iter().map(|v| f(*v)).collect::<Vec<_>>().join(", ")
            )
        };
        match exercise {
            1 | 2 => {
                if majors.len() != 1 || segs.len() > 1 {
                    self.check(
                        "modes",
                        false,
                        format!(
                            "the acceleration changes during the run ({}); {what} flies one mode with constant thrust",
                            segs.iter().take(6).map(desc).collect::<Vec<_>>().join("; ")
                        ),
                    );
                    return;
                }
                let s = majors[0];
                if exercise == 1 {
                    let a = s.a[m - 1];
                    let hint = mode_hint(self.file);
                    let inferred = if a.abs() <= 1e-9 * G {
                        "hover"
                    } else if a > 0.0 {
                        "ascend"
                    } else {
                        "descend"
                    };
                    let ok_sign = hint.is_none_or(|h| h == inferred);
                    self.check(
                        "mode",
                        ok_sign,
                        match hint {
                            Some(h) if h != inferred => format!(
                                "the file's name says {h}, but the acceleration is {} m/s² ({inferred}): a sign error? ({})",
                                f(a),
                                expected_text(h)
                            ),
                            Some(h) => format!("{h}: a = {} m/s², as the name says", f(a)),
                            None => format!("a = {} m/s²: {inferred} (the file's name names no mode)", f(a)),
                        },
                    );
                    self.plausible(hint.unwrap_or(inferred), a);
                } else {
                    // 2D hover: thrust along the body axis, no roll acceleration.
                    let (ay, az, aphi) = (s.a[0], s.a[1], s.a[2]);
                    let thrust = (ay * ay + (az + G) * (az + G)).sqrt() / G;
                    let phi = d.x[2][0];
                    let tilt_ok = (ay + thrust * G * phi.sin()).abs() <= 1e-6 * G
                        && (az + G - thrust * G * phi.cos()).abs() <= 1e-6 * G;
                    let ok = aphi.abs() <= 1e-9 && (thrust - 1.0).abs() <= 1e-6 && tilt_ok;
                    self.check(
                        "mode",
                        ok,
                        format!(
                            "2D hover: accelerations ay = {}, az = {} m/s², roll {} rad/s²; total thrust {}·m·g {} the roll φ0 = {} rad ({})",
                            f(ay),
                            f(az),
                            f(aphi),
                            f(thrust),
                            if tilt_ok { "along" } else { "not along" },
                            f(phi),
                            if ok { "hover: thrust m·g, equal motors" } else { "hover needs total thrust m·g, equal motors (no roll acceleration), dvy/dt = −(F/m)·sin φ, dvz/dt = (F/m)·cos φ − g" }
                        ),
                    );
                }
            }
            _ => {
                // Three modes at 0–5–10–15 s.
                if majors.len() != 3 {
                    self.check(
                        "modes",
                        false,
                        format!(
                            "{} long segments of constant acceleration ({}){}; exercise 3 has three: ascend 0–5 s, hover 5–10 s, descend 10–15 s, each with constant thrust",
                            majors.len(),
                            majors.iter().take(6).map(|s| desc(s)).collect::<Vec<_>>().join("; "),
                            if segs.len() > 12 {
                                format!(" among {} where the acceleration varies (a controller in the loop, as in quadsim's closed-loop run, or another model?)", segs.len())
                            } else {
                                String::new()
                            }
                        ),
                    );
                    return;
                }
                // Switch times: between the end of one segment and the start of the next.
                let mut notes = Vec::new();
                let mut ok = true;
                for (i, w) in majors.windows(2).enumerate() {
                    let want = SWITCHES[i];
                    let (lo, hi) = (d.t[w[0].last], d.t[w[1].first]);
                    let tol = 1e-9 * 15.0;
                    if lo - tol <= want && want <= hi + tol {
                        if hi - lo > tol {
                            notes.push(format!(
                                "switch {} between {} and {} s",
                                i + 1,
                                f(lo),
                                f(hi)
                            ));
                        } else {
                            notes.push(format!("switch {} at {} s", i + 1, f(lo)));
                        }
                    } else {
                        // One fixed step late because t(k) accumulated to just below the switch?
                        let k = w[1].first;
                        let late = k >= 2 && (d.t[k - 1] - want).abs() <= tol && lo > want;
                        if late {
                            notes.push(format!(
                                "switch {} one step late, at {} s: t accumulated to {} (rounding), and the comparison took it as before {} s — compare with a tolerance or count steps",
                                i + 1,
                                f(d.t[k]),
                                d.t[k - 1],
                                f(want)
                            ));
                        } else {
                            ok = false;
                            notes.push(format!(
                                "switch {} at {} s, not {} s",
                                i + 1,
                                f(if hi - lo > tol { (lo + hi) / 2.0 } else { lo }),
                                f(want)
                            ));
                        }
                    }
                }
                let durations = [
                    d.t[majors[1].first] - d.t[majors[0].first],
                    d.t[majors[2].first] - d.t[majors[1].first],
                    d.t[majors[2].last] - d.t[majors[2].first],
                ];
                self.check(
                    "mode durations",
                    ok,
                    format!(
                        "{}; segments last about {} s (ascend 5 s, hover 5 s, descend 5 s)",
                        notes.join("; "),
                        durations
                            .iter()
                            .map(|v| f(*v))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                );
                let names = ["ascend", "hover", "descend"];
                let a: Vec<f64> = majors.iter().map(|s| s.a[m - 1]).collect();
                let sign_ok = a[0] > 0.0 && a[1].abs() <= 1e-9 * G && a[2] < 0.0;
                let mut reason = format!(
                    "accelerations {} m/s² for {}",
                    a.iter().map(|v| f(*v)).collect::<Vec<_>>().join(", "),
                    names.join(", ")
                );
                if !sign_ok {
                    if a[0] < 0.0 && a[2] > 0.0 {
                        reason.push_str(": ascend goes down and descend goes up — ascend and descend swapped, or the thrust's sign flipped");
                    } else if a[1].abs() > 1e-9 * G {
                        let r = a[1] / G;
                        reason.push_str(&format!(
                            ": hover accelerates at {}·g{}",
                            f(r),
                            if (r - 2.0).abs() < 1e-6 {
                                " — gravity added instead of subtracted (dvz/dt = F/m + g)?"
                            } else if (r + 2.0).abs() < 1e-6 {
                                " — thrust subtracted (dvz/dt = −F/m − g)?"
                            } else {
                                ""
                            }
                        ));
                    } else {
                        reason.push_str(
                            ": the sequence must be ascend (a > 0), hover (a = 0), descend (a < 0)",
                        );
                    }
                } else {
                    reason.push_str(": ascend (a > 0), hover (a = 0), descend (a < 0)");
                }
                self.check("mode sequence", sign_ok, reason);
                if sign_ok {
                    self.plausible("ascend", a[0]);
                    self.plausible("descend", a[2]);
                }
                // The shape the open-loop script produces: vz rises, stays, falls; z keeps
                // climbing through hover.
                let vz = &d.x[2 * m - 1];
                let z = &d.x[m - 1];
                let at = |s: &Segment, end: bool| if end { s.last } else { s.first };
                let v5 = vz[at(majors[0], true)];
                let shape_ok = sign_ok
                    && v5 > 0.0
                    && z[at(majors[1], true)] > z[at(majors[1], false)]
                    && vz[at(majors[1], false)] > 0.0
                    && (vz[at(majors[1], true)] - vz[at(majors[1], false)]).abs()
                        <= 1e-9 * (1.0 + v5.abs());
                self.check(
                    "shape",
                    shape_ok,
                    format!(
                        "vz(5 s) = {} m/s, vz(10 s) = {} m/s, vz(15 s) = {} m/s; z(5 s) = {} m, z(10 s) = {} m, z(15 s) = {} m{}",
                        f(v5),
                        f(vz[at(majors[1], true)]),
                        f(vz[majors[2].last]),
                        f(z[at(majors[0], true)]),
                        f(z[at(majors[1], true)]),
                        f(z[majors[2].last]),
                        if shape_ok {
                            ": the open loop's hover keeps the ascent's velocity, so z keeps climbing"
                        } else {
                            ": expected vz to rise, stay during hover, then fall, and z to keep climbing through hover"
                        }
                    ),
                );
            }
        }
    }

    /// The acceleration of `mode` is (ratio − 1)·g for a plausible ratio.
    fn plausible(&mut self, mode: &str, a: f64) {
        let r = 1.0 + a / G;
        let (ok, range) = match mode {
            "ascend" => (r > 1.0 && r <= 2.0, "1 < ratio ≤ 2"),
            "hover" => ((r - 1.0).abs() <= 1e-9, "ratio = 1"),
            _ => ((0.0..1.0).contains(&r), "0 ≤ ratio < 1"),
        };
        self.check(
            "acceleration",
            ok,
            format!(
                "{mode}: a = {} m/s² = (ratio − 1)·g with ratio = {} (total thrust ratio·m·g, g = 9.81 m/s²; plausible: {range}){}",
                f(a),
                f(r),
                if ok {
                    String::new()
                } else if mode == "ascend" && (r - 3.2).abs() < 1e-6 {
                    " — 2.2·g is 1.2·m·g thrust with gravity added (dvz/dt = F/m + g)".to_string()
                } else {
                    format!(" — {}", expected_text(mode))
                }
            ),
        );
    }

    /// Compares an adaptive result with MATLAB's ode45 on the inferred model.
    fn ode45_match(
        &mut self,
        d: &Data,
        raw: &Data,
        exercise: u8,
        majors: &[&Segment],
    ) -> Option<Ode45Outcome> {
        let m = d.m;
        let x0 = raw.row(0);
        let (t0, tf) = (raw.t[0], raw.t[raw.n() - 1]);
        let forms: Vec<(Formulation, Vec<Vec<f64>>)> = if exercise == 3 {
            if majors.len() != 3 {
                return None;
            }
            let a: Vec<Vec<f64>> = majors.iter().map(|s| s.a.clone()).collect();
            vec![
                (Formulation::Switched { le: false }, a.clone()),
                (Formulation::Switched { le: true }, a.clone()),
                (Formulation::PerMode { keep_repeats: true }, a.clone()),
                (
                    Formulation::PerMode {
                        keep_repeats: false,
                    },
                    a,
                ),
            ]
        } else {
            if majors.len() != 1 {
                return None;
            }
            vec![(Formulation::One, vec![majors[0].a.clone()])]
        };
        let mut results = Vec::new();
        for (form, a) in forms {
            let r = match reference(form, &a, m, &x0, t0, tf) {
                Ok(r) => r,
                Err(e) => {
                    results.push((form, Err(e)));
                    continue;
                }
            };
            results.push((form, Ok(compare(raw, &r))));
        }
        let matched = results
            .iter()
            .find(|(_, r)| r.as_ref().is_ok_and(|c| c.matches()))
            .map(|(f, _)| *f);
        let reason = if let Some(fm) = matched {
            let c = results
                .iter()
                .find(|(f, _)| *f == fm)
                .and_then(|(_, r)| r.as_ref().ok())?;
            let also: Vec<String> = results
                .iter()
                .filter(|(f, r)| *f != fm && r.as_ref().is_ok_and(|c| c.matches()))
                .map(|(f, _)| f.label())
                .collect();
            format!(
                "equals MATLAB's ode45 (default options: RelTol 1e-3, AbsTol 1e-6, Refine 4) for {}: {} rows, times within {} and values within {} of their scale{}",
                fm.label(),
                c.rows_ref,
                f(c.t_err),
                f(c.x_err),
                if also.is_empty() { String::new() } else { format!(" (so does {})", also.join(", ")) }
            )
        } else {
            let mut lines = Vec::new();
            let mut best: Option<(f64, usize, String)> = None;
            for (fm, r) in &results {
                match r {
                    Ok(c) => {
                        lines.push(format!("{}: {}", fm.label(), c.describe()));
                        let key = (c.x_err, c.rows_sub.abs_diff(c.rows_ref));
                        if best.as_ref().is_none_or(|b| (key.0, key.1) < (b.0, b.1)) {
                            best = Some((key.0, key.1, fm.label()));
                        }
                    }
                    Err(e) => lines.push(format!("{}: the reference failed ({e})", fm.label())),
                }
            }
            format!(
                "not what MATLAB's ode45 gives for this model (accelerations inferred from the data): {}{}. Octave's ode45, SciPy's solve_ivp and other adaptive solvers choose other steps",
                lines.join("; "),
                best.map(|b| format!("; closest: {}", b.2)).unwrap_or_default()
            )
        };
        Some(Ode45Outcome { matched, reason })
    }
}

struct Ode45Outcome {
    matched: Option<Formulation>,
    reason: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Method {
    Euler,
    Rk4,
    SemiImplicit,
    Ode45,
    OtherAdaptive,
    Unknown,
}

impl Method {
    fn label(self) -> &'static str {
        match self {
            Method::Euler => "forward Euler",
            Method::Rk4 => "RK4 or another method exact for constant acceleration",
            Method::SemiImplicit => "semi-implicit Euler",
            Method::Ode45 => "MATLAB's ode45",
            Method::OtherAdaptive => "an adaptive solver other than MATLAB's ode45",
            Method::Unknown => "unknown",
        }
    }
}

/// The ways the lab's ode45 runs are usually written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Formulation {
    /// Exercises 1 and 2: one call over the span, constant thrust.
    One,
    /// Exercise 3: one call over [0 15] with F switched by time (`if t < 5 … elseif t < 10`, or
    /// with `<=`).
    Switched {
        /// `<=` instead of `<`.
        le: bool,
    },
    /// Exercise 3: one call per mode ([0 5], [5 10], [10 15]), each from the last row of the
    /// previous one, concatenated.
    PerMode {
        /// The rows at 5 s and 10 s kept twice (`[t1; t2; t3]`) or dropped (`t2(2:end)`).
        keep_repeats: bool,
    },
}

impl Formulation {
    fn label(self) -> String {
        match self {
            Formulation::One => "one ode45 call over the span".into(),
            Formulation::Switched { le } => {
                let op = if le { "<=" } else { "<" };
                format!("one ode45 call over [0 15] with F switched by t {op} 5, t {op} 10")
            }
            Formulation::PerMode { keep_repeats } => format!(
                "one ode45 call per mode, concatenated with the rows at 5 s and 10 s {}",
                if keep_repeats { "kept twice" } else { "once" }
            ),
        }
    }
}

/// A reference solution: times and rows.
struct Reference {
    t: Vec<f64>,
    /// Row-major, `dim` values per row.
    y: Vec<f64>,
    dim: usize,
}

/// MATLAB's ode45 (default options) on p' = v, v' = a(t) for `form`.
fn reference(
    form: Formulation,
    a: &[Vec<f64>],
    m: usize,
    x0: &[f64],
    t0: f64,
    tf: f64,
) -> Result<Reference, String> {
    let dim = 2 * m;
    let opts = Ode45Options {
        dense: false,
        max_steps: Some(200_000),
        ..Ode45Options::default()
    };
    let run = |acc: &dyn Fn(f64) -> usize, span: [f64; 2], y0: &[f64]| {
        let rhs = |t: f64, y: &[f64], dy: &mut [f64]| {
            let s = acc(t);
            dy[..m].copy_from_slice(&y[m..2 * m]);
            dy[m..2 * m].copy_from_slice(&a[s][..m]);
        };
        ode45(&rhs, &span, y0, &opts).map_err(|e| e.to_string())
    };
    let mut out = Reference {
        t: Vec::new(),
        y: Vec::new(),
        dim,
    };
    match form {
        Formulation::One => {
            let s = run(&|_| 0, [t0, tf], x0)?;
            out.t.extend_from_slice(s.t());
            out.y.extend_from_slice(s.y_flat());
        }
        Formulation::Switched { le } => {
            let pick = move |t: f64| {
                let before = |sw: f64| if le { t <= sw } else { t < sw };
                if before(SWITCHES[0]) {
                    0
                } else if before(SWITCHES[1]) {
                    1
                } else {
                    2
                }
            };
            let s = run(&pick, [t0, tf], x0)?;
            out.t.extend_from_slice(s.t());
            out.y.extend_from_slice(s.y_flat());
        }
        Formulation::PerMode { keep_repeats } => {
            let bounds = [t0, SWITCHES[0], SWITCHES[1], tf];
            let mut y0 = x0.to_vec();
            for i in 0..3 {
                let s = run(&move |_| i, [bounds[i], bounds[i + 1]], &y0)?;
                let skip = usize::from(i > 0 && !keep_repeats);
                out.t.extend_from_slice(s.t().get(skip..).unwrap_or(&[]));
                out.y
                    .extend_from_slice(s.y_flat().get(skip * dim..).unwrap_or(&[]));
                let last = s.t().len().checked_sub(1).ok_or("no rows")?;
                y0 = s.y(last).to_vec();
            }
        }
    }
    Ok(out)
}

/// How far a submission is from a reference.
struct Distance {
    rows_sub: usize,
    rows_ref: usize,
    /// Max time difference over the time scale (rows equal), NaN otherwise.
    t_err: f64,
    /// Max value difference over each column's scale: row to row when the row counts are
    /// equal, else against the reference interpolated at the submission's times.
    x_err: f64,
}

impl Distance {
    fn matches(&self) -> bool {
        self.rows_sub == self.rows_ref && self.t_err <= ODE45_TOL && self.x_err <= ODE45_TOL
    }

    fn describe(&self) -> String {
        if self.rows_sub == self.rows_ref {
            format!(
                "{} rows as MATLAB's, but times differ by up to {} and values by up to {} of their scale",
                self.rows_ref,
                f(self.t_err),
                f(self.x_err)
            )
        } else {
            format!(
                "{} rows where MATLAB's ode45 gives {}; values within {} of their scale at the submission's times",
                self.rows_sub,
                self.rows_ref,
                f(self.x_err)
            )
        }
    }
}

fn compare(sub: &Data, r: &Reference) -> Distance {
    let dim = r.dim;
    let nr = r.t.len();
    let ns = sub.n();
    let tscale = max_abs(&r.t).max(1.0);
    let scales: Vec<f64> = (0..dim)
        .map(|j| {
            (0..nr)
                .map(|k| r.y[k * dim + j].abs())
                .fold(0.0, f64::max)
                .max(1.0)
        })
        .collect();
    if ns == nr {
        let mut t_err = 0.0f64;
        let mut x_err = 0.0f64;
        for k in 0..nr {
            t_err = t_err.max((sub.t[k] - r.t[k]).abs() / tscale);
            for (j, scale) in scales.iter().enumerate() {
                x_err = x_err.max((sub.x[j][k] - r.y[k * dim + j]).abs() / scale);
            }
        }
        return Distance {
            rows_sub: ns,
            rows_ref: nr,
            t_err,
            x_err,
        };
    }
    // Interpolate the reference at the submission's times: positions by cubic Hermite with
    // the velocities as derivatives, velocities linearly (exact for constant acceleration).
    let m = dim / 2;
    let mut x_err = 0.0f64;
    let mut i = 0;
    for k in 0..ns {
        let t = sub.t[k];
        if nr < 2 || t < r.t[0] || t > r.t[nr - 1] {
            x_err = f64::INFINITY;
            continue;
        }
        while i + 2 < nr && r.t[i + 1] < t {
            i += 1;
        }
        let (ta, tb) = (r.t[i], r.t[i + 1]);
        let h = tb - ta;
        let s = if h > 0.0 { (t - ta) / h } else { 0.0 };
        for j in 0..m {
            let (pa, pb) = (r.y[i * dim + j], r.y[(i + 1) * dim + j]);
            let (va, vb) = (r.y[i * dim + m + j], r.y[(i + 1) * dim + m + j]);
            let h00 = 2.0 * s * s * s - 3.0 * s * s + 1.0;
            let h10 = s * s * s - 2.0 * s * s + s;
            let h01 = -2.0 * s * s * s + 3.0 * s * s;
            let h11 = s * s * s - s * s;
            let p = h00 * pa + h10 * h * va + h01 * pb + h11 * h * vb;
            let v = va + s * (vb - va);
            x_err = x_err.max((sub.x[j][k] - p).abs() / scales[j]);
            x_err = x_err.max((sub.x[m + j][k] - v).abs() / scales[m + j]);
        }
    }
    Distance {
        rows_sub: ns,
        rows_ref: nr,
        t_err: f64::NAN,
        x_err,
    }
}

/// Runs of intervals with one constant acceleration (velocity slope), each acceleration from
/// the run's end points.
fn segments(d: &Data) -> Vec<Segment> {
    let m = d.m;
    let n = d.n();
    let slope = |k: usize, j: usize| (d.x[m + j][k + 1] - d.x[m + j][k]) / (d.t[k + 1] - d.t[k]);
    let mut amax = 0.0f64;
    for k in 0..n - 1 {
        for j in 0..m {
            amax = amax.max(slope(k, j).abs());
        }
    }
    let tol = 1e-7 * amax.max(1e-3 * G);
    let mut out: Vec<Segment> = Vec::new();
    let mut first = 0;
    for k in 0..n - 1 {
        let same = k > first && (0..m).all(|j| (slope(k, j) - slope(first, j)).abs() <= tol);
        if k > first && !same {
            out.push(seg(d, first, k));
            first = k;
        }
    }
    out.push(seg(d, first, n - 1));
    out
}

fn seg(d: &Data, first: usize, last: usize) -> Segment {
    let m = d.m;
    let dt = d.t[last] - d.t[first];
    Segment {
        first,
        last,
        a: (0..m)
            .map(|j| (d.x[m + j][last] - d.x[m + j][first]) / dt)
            .collect(),
    }
}

/// How many steps each fixed-step recursion explains.
struct Recursions {
    steps: usize,
    euler: usize,
    euler_all: bool,
    first_euler_break: Option<usize>,
    rk4: usize,
    semi: usize,
}

/// Per step k: the position residual r = p(k+1) − p(k) − dt·v(k) against 0 (forward Euler),
/// dt²/2·a (RK4 and every method exact for constant acceleration) and dt²·a (semi-implicit
/// Euler), a = (v(k+1) − v(k))/dt.
fn recursions(d: &Data) -> Recursions {
    let m = d.m;
    let n = d.n();
    let mut r = Recursions {
        steps: n - 1,
        euler: 0,
        euler_all: false,
        first_euler_break: None,
        rk4: 0,
        semi: 0,
    };
    let dt_max = d.t.windows(2).fold(0.0f64, |a, w| a.max(w[1] - w[0]));
    let scales: Vec<f64> = (0..m)
        .map(|j| max_abs(&d.x[j]) + dt_max * max_abs(&d.x[m + j]) + 1e-300)
        .collect();
    for k in 0..n - 1 {
        let h = d.t[k + 1] - d.t[k];
        let (mut e, mut rk, mut se) = (true, true, true);
        for (j, scale) in scales.iter().enumerate() {
            let res = d.x[j][k + 1] - d.x[j][k] - h * d.x[m + j][k];
            let dv = d.x[m + j][k + 1] - d.x[m + j][k];
            let tol = RECURSION_TOL * scale;
            e &= res.abs() <= tol;
            rk &= (res - h * dv / 2.0).abs() <= tol;
            se &= (res - h * dv).abs() <= tol;
        }
        if e {
            r.euler += 1;
        } else if r.first_euler_break.is_none() {
            r.first_euler_break = Some(k);
        }
        r.rk4 += usize::from(rk);
        r.semi += usize::from(se);
    }
    r.euler_all = r.euler == r.steps;
    r
}

/// The mode an exercise 1 file's name announces.
fn mode_hint(file: &str) -> Option<&'static str> {
    let name = Path::new(file)
        .file_name()
        .map(|s| s.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let found: Vec<&'static str> = ["ascend", "hover", "descend"]
        .into_iter()
        .filter(|m| name.contains(m))
        .collect();
    (found.len() == 1).then(|| found[0])
}

fn expected_text(mode: &str) -> &'static str {
    match mode {
        "ascend" => "ascend has thrust above m·g, so a = (ratio − 1)·g > 0",
        "hover" => "hover has thrust m·g, so a = 0",
        _ => "descend has thrust below m·g, so −g ≤ a < 0",
    }
}

/// A numeric variable's dimensions, real and imaginary parts and class; `None` for any other
/// kind of variable.
type NumericParts<'a> = (
    &'a Vec<usize>,
    &'a Vec<f64>,
    &'a Option<Vec<f64>>,
    &'static str,
);

fn numeric(v: &MatVariable) -> Option<NumericParts<'_>> {
    match &v.value {
        MatData::Numeric {
            dims,
            real,
            imag,
            class,
        } => Some((dims, real, imag, *class)),
        _ => None,
    }
}

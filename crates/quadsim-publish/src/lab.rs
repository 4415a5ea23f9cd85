//! The lab's report (`quadsim lab --report`): for each exercise of "ECE 8 Lab 3: Introduction to
//! Quadcopters (Part 1)" the model's equations, the parameters with units and sources, the
//! method settings, the lab's figures in order, the final-state table and a commentary that
//! sets the numbers against the closed-form solutions (docs/spec/lab.md).
//!
//! The closed forms are written out here, independently of the simulation: constant
//! acceleration a per segment gives z(t) = z0 + v0·t + a·t²/2 exactly, and forward Euler's
//! sum gives z_N = a·Δt²·N(N−1)/2 from rest, so its height error after N steps is −a·Δt·t_N/2.

use quadsim::lab::{figures, LabConfig, LabRun};
use quadsim::reference::FlightMode;
use quadsim::report::figure::Figure;
use quadsim::report::Artifact;
use quadsim_ode::AbsTol;

use crate::{Block, Document, Inline, PublishError, Table};

/// The lab's report document, for the runs of `quadsim::lab::simulate_lab(cfg)` (or
/// `run_lab`), with `command` as the line that reproduces it.
pub fn report(cfg: &LabConfig, runs: &[LabRun], command: &str) -> Result<Document, ReportError> {
    report_with(cfg, runs, command, &[])
}

/// [`report`], taking each figure's PNG from `rendered` (the lab's files, as
/// `quadsim::lab::prepare` renders them) where it is there, instead of drawing it again.
pub fn report_with(
    cfg: &LabConfig,
    runs: &[LabRun],
    command: &str,
    rendered: &[Artifact],
) -> Result<Document, ReportError> {
    let figs = figures(cfg, runs);
    let figure = |stem: &str| -> Result<Block, ReportError> {
        let (_, fig) = figs
            .iter()
            .find(|(s, _)| s == stem)
            .ok_or_else(|| ReportError::Missing(stem.to_string()))?;
        Ok(Block::Figure {
            name: format!("{stem}.png"),
            png: png(stem, fig, rendered)?,
            caption: fig.title.clone(),
            alt: format!("{} (figure {stem}.png of the lab)", fig.title),
        })
    };
    let of = |ex: u8, mode: &str| -> Vec<&LabRun> {
        runs.iter()
            .filter(|r| r.exercise == ex && r.mode == mode)
            .collect()
    };
    let v = &cfg.vehicle;
    let g = cfg.g;
    let mut d = Document {
        title: "ECE 8 Lab 3: Introduction to Quadcopters (Part 1)".into(),
        subtitle: vec![
            format!(
                "Published by quadsim {}: {command}",
                env!("CARGO_PKG_VERSION")
            ),
            format!("Vehicle: {}, g = {g} m/s²", v.name),
        ],
        blocks: Vec::new(),
    };

    // 1. Setup.
    d.heading(1, "Setup");
    d.text(format!(
        "All three exercises fly the lab's quadcopter models with forward Euler and with \
         MATLAB's ode45 (quadsim's ode45 takes MATLAB's steps). z points up and is the height \
         relative to the start: the open-loop runs have no ground, so z < 0 is below the start. \
         Vehicle: {}.",
        v.source
    ));
    d.blocks.push(Block::Table(Table {
        caption: format!("Vehicle parameters ({})", v.name),
        header: row(["quantity", "symbol", "value", "unit"]),
        rows: vec![
            row(["mass", "$m$", &num(v.mass), "kg"]),
            row(["roll moment of inertia", "$I_(x x)$", &sci(v.ixx), "kg·m²"]),
            row(["arm length", "$L$", &num(v.arm), "m"]),
            row(["thrust coefficient", "$k_F$", &sci(v.k_f), "N/(rad/s)²"]),
            row(["moment coefficient", "$k_M$", &sci(v.k_m), "N·m/(rad/s)²"]),
            row(["gravity", "$g$", &num(g), "m/s²"]),
        ],
        right: vec![2],
    }));
    let modes: Vec<Vec<String>> = FlightMode::LAB
        .iter()
        .map(|m| {
            let r = ratio_of(cfg, m.name());
            let u = m.thrusts(v, g, &cfg.ratios);
            let w = u.speeds(v)[0];
            row([
                m.name(),
                &num(r),
                &format!("{:.5}", u.total()),
                &format!("{w:.2}"),
                &format!("{:.0}", w * 60.0 / std::f64::consts::TAU),
                &format!("{:.4}", u.total() / v.mass - g),
            ])
        })
        .collect();
    d.para(vec![
        Inline::Text("Each mode sets the total thrust ".into()),
        Inline::Math("F = sum_(i=1)^4 F_i".into()),
        Inline::Text(" as a multiple of the weight, shared by four equal motors with ".into()),
        Inline::Math("F_i = k_F omega_i^2".into()),
        Inline::Text(" (handout eq. 1); the net vertical acceleration is ".into()),
        Inline::Math("a = F/m - g".into()),
        Inline::Text(".".into()),
    ]);
    d.blocks.push(Block::Table(Table {
        caption: "Flight modes".into(),
        header: row([
            "mode",
            "F / (m g)",
            "F [N]",
            "ω per motor [rad/s]",
            "[RPM]",
            "a [m/s²]",
        ]),
        rows: modes,
        right: vec![1, 2, 3, 4, 5],
    }));
    let o = &cfg.ode45;
    let abs = match &o.abs_tol {
        AbsTol::Scalar(a) => sci(*a),
        AbsTol::PerComponent(v) => v.iter().map(|a| sci(*a)).collect::<Vec<_>>().join(", "),
    };
    let n5 = (5.0 / cfg.euler_dt).round();
    // The methods as a table of settings, one column each, so that every cell is short.
    d.blocks.push(Block::Table(Table {
        caption: "Integration methods (ode45: MATLAB's defaults unless changed)".into(),
        header: [
            "method",
            "step",
            "RelTol",
            "AbsTol",
            "MaxStep",
            "InitialStep",
            "Refine",
        ]
        .map(String::from)
        .to_vec(),
        rows: vec![
            row([
                "forward Euler",
                &format!("Δt = {} s (N = {n5} per 5 s)", num(cfg.euler_dt)),
                "–",
                "–",
                "–",
                "–",
                "–",
            ]),
            row([
                "ode45",
                "adaptive",
                &sci(o.rel_tol),
                &abs,
                &o.max_step
                    .map_or("(t_f − t_0)/10".to_string(), |h| format!("{} s", num(h))),
                &o.initial_step
                    .map_or("automatic".to_string(), |h| format!("{} s", num(h))),
                &o.refine.to_string(),
            ]),
        ],
        right: vec![],
    }));
    d.para(vec![
        Inline::Text("Forward Euler, as the handout's loop writes it: ".into()),
        Inline::Math("x_(k+1) = x_k + Delta t dot f(t_k, x_k)".into()),
        Inline::Text(
            ". ode45 is the Dormand–Prince 5(4) pair with error control; its rows are the \
             accepted steps, each refined by Refine − 1 interpolated points."
                .into(),
        ),
    ]);

    // 2. Exercise 1.
    d.heading(1, "Exercise 1: 1D quadcopter, ascend, hover and descend");
    d.rich(
        "State $x = [z, v_z]$: height [m] and vertical velocity [m/s] (handout §2.1, eqs. 3–5), \
         from rest for 5 s in each mode:",
    );
    d.equation("dot(z) = v_z, quad dot(v)_z = 1/m sum_(i=1)^4 F_i - g = a");
    d.rich(
        "With constant thrust the acceleration $a$ is constant, and the exact solution and \
         forward Euler's result after $N$ steps of $Delta t$ are",
    );
    d.equation(
        "z(t) = 1/2 a t^2, quad v_z (t) = a t, quad z_N = a Delta t^2 (N(N-1))/2 = 1/2 a t_N^2 (1 - 1/N), quad v_N = a t_N",
    );
    d.blocks.push(figure("exercise1_position")?);
    d.blocks.push(figure("exercise1_velocity")?);
    let mut rows = Vec::new();
    let mut comments = Vec::new();
    for m in FlightMode::LAB {
        let a = ratio_of(cfg, m.name()) * g - g;
        for r in of(1, m.name()) {
            let (tf, x) = last(r)?;
            let (ze, ve) = (0.5 * a * tf * tf, a * tf);
            let worst = largest_error(r, |t| 0.5 * a * t * t);
            rows.push(row([
                m.name(),
                method(r),
                &r.traj.len().to_string(),
                &format!("{:.6}", x[0]),
                &format!("{:.6}", x[1]),
                &format!("{:.6}", ze),
                &err(x[0] - ze),
                &err(x[1] - ve),
                &err(worst).replace('+', ""),
            ]));
            if m == FlightMode::Ascend {
                comments.push(match r.traj.method_key {
                    "euler" => format!(
                        "Ascending, forward Euler ends at z = {:.6} m against the exact {:.6} m: an error of {:.6} m ({:.2} %), the −a·Δt·t/2 = {:.6} m that the Euler sum predicts. Its velocity is exact to rounding ({:.6} m/s): v is linear in t, which Euler integrates without error.",
                        x[0], ze, x[0] - ze, 100.0 * (x[0] - ze) / ze, -a * cfg.euler_dt * tf / 2.0, x[1]
                    ),
                    _ => format!(
                        "ode45 ends at z = {:.6} m ({} rows), within {} of the exact height: a quadratic is integrated exactly by its fifth-order formula, and what is left is rounding.",
                        x[0], r.traj.len(), err((x[0] - ze).abs()).trim_start_matches('+')
                    ),
                });
            }
        }
    }
    d.blocks.push(Block::Table(Table {
        caption: "Exercise 1: state at t = 5 s against the exact solution".into(),
        header: row([
            "mode",
            "method",
            "rows",
            "z [m]",
            "$v_z$ [m/s]",
            "exact z [m]",
            "z error [m]",
            "$v_z$ error [m/s]",
            "largest |z error| [m]",
        ]),
        rows,
        right: vec![2, 3, 4, 5, 6, 7, 8],
    }));
    comments.push(
        "Hover (F = m·g) keeps the vehicle at rest: a = 0, and both methods stay at z = 0. \
         Descending mirrors ascending, with the same size of error."
            .into(),
    );
    d.blocks.push(Block::List(
        comments
            .into_iter()
            .map(|c| vec![Inline::Text(c)])
            .collect(),
    ));

    // 3. Exercise 2.
    d.heading(1, "Exercise 2: 2D quadcopter in hover");
    d.rich(
        "State $x = [y, z, phi, v_y, v_z, omega_phi]$ (handout §2.2): positions [m], roll [rad], \
         velocities [m/s] and roll rate [rad/s]. Motors 1, 2 sit on the $+y$ side and 3, 4 on \
         the $-y$ side at the arm length $L$, so the roll moment is $L((F_1 + F_2) - (F_3 + F_4))$:",
    );
    d.equation(
        "dot(y) = v_y, quad dot(z) = v_z, quad dot(phi) = omega_phi \\ dot(v)_y = -F/m sin phi, quad dot(v)_z = F/m cos phi - g, quad dot(omega)_phi = L ((F_1 + F_2) - (F_3 + F_4)) / I_(x x)",
    );
    let roll = cfg.initial_roll_deg;
    let phi0 = roll.to_radians();
    let fm = cfg.ratios.hover * g;
    let (ay, az) = (-fm * phi0.sin(), fm * phi0.cos() - g);
    d.para(vec![
        Inline::Text(format!(
            "Hover thrust F = {}·m·g on all four motors, from rest with an initial roll φ0 = {} ° \
             (option --roll). Equal thrusts give no moment, so φ stays φ0 and the accelerations are \
             constant: ",
            num(cfg.ratios.hover),
            num(roll)
        )),
        Inline::Math(format!(
            "a_y = -F/m sin phi_0 = {}",
            mathnum(ay, "m/s^2")
        )),
        Inline::Text(", ".into()),
        Inline::Math(format!(
            "a_z = F/m cos phi_0 - g = {}",
            mathnum(az, "m/s^2")
        )),
        Inline::Text(
            if roll == 0.0 {
                ". Level, every state stays zero: the flat lines of the figures are the answer. Run with --roll 10 to see the tilted thrust push the vehicle sideways."
            } else {
                ". The vehicle slides toward −y and sinks, each along a parabola."
            }
            .into(),
        ),
    ]);
    d.blocks.push(figure("exercise2_position")?);
    d.blocks.push(figure("exercise2_velocity")?);
    let mut rows = Vec::new();
    for r in of(2, "hover") {
        let (tf, x) = last(r)?;
        let (ye, ze) = (0.5 * ay * tf * tf, 0.5 * az * tf * tf);
        rows.push(row([
            method(r),
            &r.traj.len().to_string(),
            &format!("{:.6}", x[0]),
            &format!("{:.6}", x[1]),
            &format!("{:.4}", x[2].to_degrees()),
            &format!("{:.6}", x[3]),
            &format!("{:.6}", x[4]),
            &err(x[0] - ye),
            &err(x[1] - ze),
        ]));
    }
    d.blocks.push(Block::Table(Table {
        caption: "Exercise 2: state at t = 5 s; errors against the closed form".into(),
        header: row([
            "method",
            "rows",
            "y [m]",
            "z [m]",
            "$phi$ [°]",
            "$v_y$ [m/s]",
            "$v_z$ [m/s]",
            "y error [m]",
            "z error [m]",
        ]),
        rows,
        right: vec![1, 2, 3, 4, 5, 6, 7, 8],
    }));

    // 4. Exercise 3.
    d.heading(1, "Exercise 3: ascend, hover, descend");
    let (a1, a2, a3) = (
        cfg.ratios.ascend * g - g,
        cfg.ratios.hover * g - g,
        cfg.ratios.descend * g - g,
    );
    d.text(format!(
        "The 1D model of exercise 1 flies ascend 0–5 s, hover 5–10 s and descend 10–15 s, open \
         loop (the thrust switches at 5 s and 10 s; each method integrates one segment at a time \
         from where the last ended). The accelerations are {:.4}, {:.4} and {:.4} m/s². Exactly, \
         piece by piece:",
        a1, a2, a3
    ));
    d.equation("z(t) = z(t_s) + v_z (t_s) (t - t_s) + 1/2 a_s (t - t_s)^2 quad \"for\" t_s <= t <= t_s + 5 \"s\"");
    d.blocks.push(figure("exercise3_position")?);
    d.blocks.push(figure("exercise3_velocity")?);
    let exact = |t: f64| -> (f64, f64) {
        // Piecewise constant acceleration from rest: segments of 5 s.
        let (mut z, mut vz, mut t0) = (0.0, 0.0, 0.0);
        for a in [a1, a2, a3] {
            let h = (t - t0).clamp(0.0, 5.0);
            z += vz * h + 0.5 * a * h * h;
            vz += a * h;
            t0 += 5.0;
        }
        (z, vz)
    };
    let mut rows = Vec::new();
    let mut comment = String::new();
    for r in of(3, "schedule") {
        let (tf, x) = last(r)?;
        let (ze, ve) = exact(tf);
        let worst = largest_error(r, |t| exact(t).0);
        if r.traj.method_key == "euler" {
            comment = format!(
                "Open loop, hover keeps the velocity reached in the ascent ({:.4} m/s), so the vehicle keeps climbing until the descent thrust brakes it. At 15 s the exact height is {:.4} m and forward Euler is {} m off; along the way its error reaches {} m. Its error grows by −a·Δt·h/2 over a segment of length h with acceleration a, so the ascent's error is undone by the descent when their accelerations are opposite, as with the default thrusts.",
                exact(5.0).1,
                ze,
                err(x[0] - ze),
                err(worst).replace('+', "")
            );
        }
        rows.push(row([
            method(r),
            &r.traj.len().to_string(),
            &format!("{:.6}", x[0]),
            &format!("{:.6}", x[1]),
            &format!("{:.6}", ze),
            &err(x[0] - ze),
            &err(x[1] - ve),
            &err(worst).replace('+', ""),
        ]));
    }
    d.blocks.push(Block::Table(Table {
        caption: "Exercise 3: state at t = 15 s against the exact solution".into(),
        header: row([
            "method",
            "rows",
            "z [m]",
            "$v_z$ [m/s]",
            "exact z [m]",
            "z error [m]",
            "$v_z$ error [m/s]",
            "largest |z error| [m]",
        ]),
        rows,
        right: vec![1, 2, 3, 4, 5, 6, 7],
    }));
    d.text(comment);
    let closed = of(3, "closed_loop");
    if !closed.is_empty() {
        let k = &cfg.altitude_gains;
        d.heading(2, "Closed loop: an altitude PID");
        d.para(vec![Inline::Text(format!(
            "To land where it started, the thrust must depend on the state. An altitude PID \
                 climbs to {} m, holds it until 10 s, and lands by 15 s on a ground at z = 0 \
                 (controller inside the ODE's right-hand side):",
            num(cfg.hold_height)
        ))]);
        d.equation(
            "F = m (g + a_\"ref\" + k_p e + k_i integral e dif t + k_d (v_\"ref\" - v_z)), quad e = z_\"ref\" - z",
        );
        d.text(format!(
            "with kp = {} 1/s², ki = {} 1/s³, kd = {} 1/s, the thrust limited to [0, 4·kF·ω_max²] \
             and the integral held while saturated.",
            num(k.kp),
            num(k.ki),
            num(k.kd)
        ));
        d.blocks.push(figure("exercise3_closed_loop_position")?);
        d.blocks.push(figure("exercise3_closed_loop_velocity")?);
        let mut rows = Vec::new();
        for r in &closed {
            let (tf, x) = last(r)?;
            rows.push(row([
                method(r),
                &r.traj.len().to_string(),
                &format!("{tf:.2}"),
                &format!("{:.6}", x[0]),
                &format!("{:.6}", x[1]),
            ]));
        }
        d.blocks.push(Block::Table(Table {
            caption: "Exercise 3, closed loop: final state".into(),
            header: row(["method", "rows", "t [s]", "z [m]", "$v_z$ [m/s]"]),
            rows,
            right: vec![1, 2, 3, 4],
        }));
    }

    // 5. Reproduction.
    d.heading(1, "Reproducing this report");
    d.text(
        "The same command writes this report (report.pdf, report.html) beside the figures (PNG, \
         SVG) and, for every run, a MAT-file and a CSV file with units in its header:",
    );
    d.blocks.push(Block::Code(command.to_string()));
    let files: Vec<Vec<Inline>> = runs
        .iter()
        .map(|r| {
            vec![
                Inline::Code(format!("{}.mat", r.stem())),
                Inline::Text(format!(
                    ": exercise {}, {}, {} model, {}, {} rows",
                    r.exercise,
                    r.mode.replace('_', " "),
                    r.model,
                    r.traj.method,
                    r.traj.len()
                )),
            ]
        })
        .collect();
    d.blocks.push(Block::List(files));
    Ok(d)
}

/// Why the lab's report could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A figure the report shows was not among the lab's figures.
    #[error("the lab has no figure '{0}'")]
    Missing(String),
    /// A run the report tabulates has no rows.
    #[error("run '{0}' has no rows")]
    Empty(String),
    /// A figure could not be rendered.
    #[error("{0}")]
    Figure(String),
    /// Typesetting failed.
    #[error(transparent)]
    Publish(#[from] PublishError),
}

/// The largest |z − exact(t)| over a run's rows.
fn largest_error(r: &LabRun, exact: impl Fn(f64) -> f64) -> f64 {
    r.traj
        .t
        .iter()
        .enumerate()
        .map(|(i, &t)| (r.traj.row(i)[0] - exact(t)).abs())
        .fold(0.0, f64::max)
}

/// The PNG of figure `stem`: the file `STEM.png` of `rendered` if it is there, else `fig` drawn.
pub(crate) fn png(stem: &str, fig: &Figure, rendered: &[Artifact]) -> Result<Vec<u8>, ReportError> {
    let name = format!("{stem}.png");
    match rendered.iter().find(|a| a.name == name) {
        Some(a) => Ok(a.bytes.clone()),
        None => fig.to_png().map_err(|e| ReportError::Figure(e.to_string())),
    }
}

fn last(r: &LabRun) -> Result<(f64, &[f64]), ReportError> {
    r.traj.last().ok_or_else(|| ReportError::Empty(r.stem()))
}

/// A run's method, short for tables ("Euler" for forward Euler, "ode45"; the rows column gives
/// N + 1).
fn method(r: &LabRun) -> &'static str {
    match r.traj.method_key {
        "euler" => "Euler",
        "rk4" => "RK4",
        _ => "ode45",
    }
}

fn ratio_of(cfg: &LabConfig, mode: &str) -> f64 {
    match mode {
        "ascend" => cfg.ratios.ascend,
        "hover" => cfg.ratios.hover,
        _ => cfg.ratios.descend,
    }
}

fn row<const N: usize>(cells: [&str; N]) -> Vec<String> {
    cells.iter().map(|c| c.to_string()).collect()
}

/// A number as Rust prints it shortest (0.03, 9.81).
fn num(v: f64) -> String {
    format!("{v}")
}

/// A small or large number in scientific notation with a Unicode exponent (3.16·10⁻⁸ is
/// written 3.16e-8 by Rust: here "3.16 × 10^-8" would need math; plain "3.16e-8" is kept).
fn sci(v: f64) -> String {
    format!("{v:e}")
}

/// An error: signed, three significant digits, scientific below 1e-3.
fn err(e: f64) -> String {
    if e == 0.0 {
        "0".into()
    } else if e.abs() < 1e-3 {
        format!("{e:+.2e}")
    } else {
        format!("{e:+.6}")
    }
}

/// A value with its unit for Typst math: `-1.7037 "m/s"^2`.
fn mathnum(v: f64, unit: &str) -> String {
    let (base, pow) = unit.split_once('^').unwrap_or((unit, ""));
    let pow = if pow.is_empty() {
        String::new()
    } else {
        format!("^{pow}")
    };
    format!("{v:.4} thin \"{base}\"{pow}")
}

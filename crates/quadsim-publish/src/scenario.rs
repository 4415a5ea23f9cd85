//! The report of one scenario run (`quadsim run FILE --report`): what was flown (model and its
//! equations, vehicle, controller, method), the run's figures in order, and its final state.

use quadsim::model::ModelKind;
use quadsim::scenario::run::figures;
use quadsim::scenario::Scenario;
use quadsim::sim::Method;
use quadsim::trajectory::Trajectory;
use quadsim_ode::AbsTol;

use quadsim::report::Artifact;

use crate::lab::{png, ReportError};
use crate::{Block, Document, Inline, Table};

/// The report document of scenario `s` flown as `traj`, with `command` as the line that
/// reproduces it.
pub fn report(s: &Scenario, traj: &Trajectory, command: &str) -> Result<Document, ReportError> {
    report_with(s, traj, command, &[])
}

/// [`report`], taking each figure's PNG from `rendered` (the run's files, as
/// `quadsim::scenario::run::artifacts` renders them) where it is there.
pub fn report_with(
    s: &Scenario,
    traj: &Trajectory,
    command: &str,
    rendered: &[Artifact],
) -> Result<Document, ReportError> {
    let v = &s.vehicle;
    let mut d = Document {
        title: format!("quadsim run: {}", s.name),
        subtitle: vec![
            format!(
                "Published by quadsim {}: {command}",
                env!("CARGO_PKG_VERSION")
            ),
            format!("Vehicle: {}, g = {} m/s²", v.name, s.g),
        ],
        blocks: Vec::new(),
    };
    d.heading(1, "What was flown");
    let (model, equations) = match s.kind() {
        ModelKind::Quad1d => (
            "the 1D model, state [z, v_z]",
            "dot(z) = v_z, quad dot(v)_z = F/m - g",
        ),
        ModelKind::Quad2d => (
            "the planar (2D) model, state [y, z, φ, v_y, v_z, ω_φ]",
            "dot(v)_y = -F/m sin phi, quad dot(v)_z = F/m cos phi - g, quad dot(omega)_phi = M_phi / I_(x x)",
        ),
        ModelKind::Quad3d => (
            "the 3D rigid body, state [position, velocity, attitude quaternion, body rates] (and motor speeds with motor dynamics)",
            "dot(bold(p)) = bold(v), quad m dot(bold(v)) = R bold(e)_3 F - m g bold(e)_3, quad dot(q) = 1/2 q ⊗ (0, bold(omega)), quad J dot(bold(omega)) = bold(tau) - bold(omega) times J bold(omega)",
        ),
    };
    d.para(vec![Inline::Text(format!(
        "{} flies {model} for {} s under {}, integrated with {}.",
        s.name,
        s.plan.duration(),
        s.plan.controller_label(),
        method_text(&s.method)
    ))]);
    d.equation(equations);
    d.blocks.push(Block::Table(Table {
        caption: format!("Vehicle parameters ({}; {})", v.name, v.source),
        header: cells(["quantity", "value", "unit"]),
        rows: vec![
            cells(["mass m", &format!("{}", v.mass), "kg"]),
            cells([
                "inertia Ixx, Iyy, Izz",
                &format!("{:e}, {:e}, {:e}", v.ixx, v.iyy, v.izz),
                "kg·m²",
            ]),
            cells(["arm length L", &format!("{}", v.arm), "m"]),
            cells([
                "thrust coefficient kF",
                &format!("{:e}", v.k_f),
                "N/(rad/s)²",
            ]),
            cells([
                "moment coefficient kM",
                &format!("{:e}", v.k_m),
                "N·m/(rad/s)²",
            ]),
            cells([
                "motor time constant",
                &format!("{}", v.motor_time_constant),
                "s",
            ]),
            cells([
                "motor speed range",
                &format!("{} to {}", v.omega_min, v.omega_max),
                "rad/s",
            ]),
            cells(["gravity g", &format!("{}", s.g), "m/s²"]),
        ],
        right: vec![1],
    }));
    d.heading(1, "Figures");
    for (stem, fig) in figures(s, traj) {
        d.blocks.push(Block::Figure {
            name: format!("{stem}.png"),
            png: png(&stem, &fig, rendered)?,
            caption: fig.title.clone(),
            alt: fig.title.clone(),
        });
    }
    d.heading(1, "Final state");
    let (tf, x) = traj
        .last()
        .ok_or_else(|| ReportError::Empty(s.name.clone()))?;
    let rows = traj
        .columns
        .iter()
        .zip(x)
        .map(|(c, v)| cells([c.label, &format!("{v:.6}"), c.unit]))
        .collect();
    d.blocks.push(Block::Table(Table {
        caption: format!("State at t = {tf} s ({} rows)", traj.len()),
        header: cells(["state", "value", "unit"]),
        rows,
        right: vec![1],
    }));
    d.heading(1, "Reproducing this report");
    d.text("The same command writes this report (NAME_report.pdf, NAME_report.html) beside the run's figures, MAT-file and CSV:");
    d.blocks.push(Block::Code(command.to_string()));
    Ok(d)
}

fn cells<const N: usize>(c: [&str; N]) -> Vec<String> {
    c.iter().map(|c| c.to_string()).collect()
}

fn method_text(m: &Method) -> String {
    match m {
        Method::Euler { dt } => format!("forward Euler at Δt = {dt} s"),
        Method::Rk4 { dt } => format!("classical RK4 at Δt = {dt} s"),
        Method::Ode45(o) => format!(
            "ode45 (RelTol {:e}, AbsTol {})",
            o.rel_tol,
            match &o.abs_tol {
                AbsTol::Scalar(a) => format!("{a:e}"),
                AbsTol::PerComponent(v) => format!("{v:?}"),
            }
        ),
    }
}

//! The `quadsim` command line: parses arguments, calls the library, prints. No physics here.
//! The binary (`src/main.rs`) and the Python package's `quadsim` command both call
//! [`main_with`]. Sweeps ([`crate::sweep`]: their specification, metrics, summaries and merge,
//! with the thread pool and the progress bar) are a module of their own, so that tests and fuzz
//! targets can call them.
//!
//! Exit codes: 0 success, 1 failure (one line on stderr naming what failed), 2 bad usage, 130
//! a sweep stopped by a signal (SIGINT, SIGTERM, SIGHUP). `grade`: 0 every file passes, 1 a
//! check fails, 2 a file is unreadable (docs/grade.md).

use crate::sweep;

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use quadsim::display::num;
use quadsim::lab::{final_states_table, motor_speeds, run_lab, LabConfig, LabReport};
use quadsim::model::Vehicle;
use quadsim::reference::ThrustRatios;
use quadsim::report::figure::Format;
use quadsim::report::write_all;
use quadsim::scenario::{ModelKind, Scenario};

/// quadsim: quadcopter simulation, from the lab's 1D and 2D models to the full 3D vehicle.
///
/// Run `quadsim lab` to reproduce the ECE 8 quadcopter lab (three exercises, forward Euler and
/// ode45, figures, .mat and CSV files) in one command.
#[derive(Parser, Debug)]
#[command(name = "quadsim", version)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the lab's three exercises and write every figure and data file.
    ///
    /// Exercise 1: 1D model, ascend / hover / descend for 5 s. Exercise 2: 2D model, hover for
    /// 5 s. Exercise 3: 1D model, ascend 5 s, hover 5 s, descend 5 s. Each by forward Euler and
    /// by ode45 (MATLAB's algorithm and defaults). Writes exercise*_position / _velocity figures
    /// and one .mat and .csv per run into the output folder, then prints the files and a table
    /// of final states.
    Lab(LabArgs),
    /// Run a scenario file (TOML): simulate it and write its figures, .mat and CSV.
    ///
    /// See docs/scenarios.md for every key, its unit and its default, and examples/ for a
    /// scenario per model and controller.
    Run {
        /// The scenario file.
        file: PathBuf,
        /// Output folder (default quadsim-out/NAME, NAME from the scenario).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Also write a published report, NAME_report.pdf and NAME_report.html (what was flown,
        /// its equations and parameters, the figures, the final state).
        #[arg(long)]
        report: bool,
        /// Also animate the flight (2D and 3D models): NAME.gif, and NAME.html, an interactive
        /// replay page with everything inline (3D view with orbit and zoom, time slider, play,
        /// speed, linked plots) that works offline.
        #[arg(long)]
        animate: bool,
        /// Playback speed of the GIF: flight seconds per second (default 1, real time).
        #[arg(long, value_name = "X", requires = "animate")]
        speed: Option<f64>,
    },
    /// Run many flights of a scenario with the values its [sweep] table varies, in parallel.
    ///
    /// Writes NAME_summary.csv and .mat (one row per sample: its values and metrics) and a figure
    /// of the metric distributions, and prints aggregate statistics. Results for a seed do not
    /// depend on --jobs. `quadsim sweep merge OUT SHARDS...` joins --shard outputs.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Sweep(SweepArgs),
    /// Validate a scenario file without running it.
    Check {
        /// The scenario file.
        file: PathBuf,
    },
    /// List the vehicle presets and their sources.
    Vehicles,
    /// Grade submitted .mat files of the lab (t and x): method, exercise, modes, MATLAB's ode45.
    ///
    /// Prints a verdict per file with the reason of every check (docs/grade.md); --csv prints
    /// one row per file instead. Exit code 0 when every file passes, 1 when a check fails, 2
    /// when a file cannot be read (missing, not a MAT-file, v7.3, no t and x).
    Grade {
        /// The submitted .mat files.
        #[arg(required = true, value_name = "PATH")]
        paths: Vec<PathBuf>,
        /// One CSV row per file: file, verdict, method, exercise, checks_failed, reason.
        #[arg(long)]
        csv: bool,
    },
}

#[derive(Args, Debug)]
struct SweepArgs {
    #[command(subcommand)]
    action: Option<SweepAction>,
    /// The scenario file with a [sweep] table.
    #[arg(required = true)]
    file: Option<PathBuf>,
    /// Number of samples, 1 to 10^9 (default: sweep.samples in the file).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=sweep::MAX_SAMPLES as u64))]
    samples: Option<u64>,
    /// Random seed (default: sweep.seed in the file).
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads, 1 to 1024 (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=sweep::MAX_JOBS as u64))]
    jobs: Option<u64>,
    /// Also write the whole trajectories of the first K samples.
    #[arg(long, default_value_t = 0)]
    keep: usize,
    /// Run only the K-th of N deterministic slices of the samples (for a job array;
    /// 1 ≤ K ≤ N ≤ 10^9).
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    shard: Option<(usize, usize)>,
    /// Output folder (default quadsim-out/NAME-sweep).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Continue an interrupted sweep from its partial summary (NAME_summary.partial.csv in
    /// the output folder; same file, seed, samples and shard), to the result an uninterrupted
    /// run gives, byte for byte.
    #[arg(long)]
    resume: bool,
}

#[derive(Subcommand, Debug)]
enum SweepAction {
    /// Merge shard summaries (from --shard K/N runs) into one summary CSV.
    Merge {
        /// The merged summary to write.
        out: PathBuf,
        /// The shard summaries.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
    },
}

#[derive(Args, Debug)]
struct LabArgs {
    /// Output folder (created if missing).
    #[arg(long, value_name = "DIR", default_value = "quadsim-out/lab")]
    out: PathBuf,
    /// Forward-Euler time step [s] (default 0.05 s, i.e. N = 100 steps over 5 s).
    #[arg(
        long,
        value_name = "SECONDS",
        conflicts_with = "euler_steps",
        allow_negative_numbers = true,
        value_parser = euler_dt
    )]
    euler_dt: Option<f64>,
    /// Forward-Euler steps per 5-second flight (sets the step to 5 s / N).
    #[arg(long, value_name = "N", value_parser = euler_steps)]
    euler_steps: Option<usize>,
    /// Vehicle preset (see `quadsim vehicles`).
    #[arg(long, value_name = "NAME", default_value = "crazyflie", value_parser = vehicle)]
    vehicle: Vehicle,
    /// Figure formats, comma separated: png, svg.
    #[arg(
        long,
        value_name = "LIST",
        default_value = "png,svg",
        value_delimiter = ',',
        value_parser = format
    )]
    format: Vec<Format>,
    /// Ascend thrust as a multiple of the weight m·g (> 1).
    #[arg(long, value_name = "RATIO", default_value_t = ThrustRatios::default().ascend, allow_negative_numbers = true, value_parser = |s: &str| ratio(s, |r, v| r.ascend = v))]
    ascend: f64,
    /// Hover thrust as a multiple of the weight m·g.
    #[arg(long, value_name = "RATIO", default_value_t = ThrustRatios::default().hover, allow_negative_numbers = true, value_parser = |s: &str| ratio(s, |r, v| r.hover = v))]
    hover: f64,
    /// Descend thrust as a multiple of the weight m·g (0 to < 1).
    #[arg(long, value_name = "RATIO", default_value_t = ThrustRatios::default().descend, allow_negative_numbers = true, value_parser = |s: &str| ratio(s, |r, v| r.descend = v))]
    descend: f64,
    /// Exercise 2's initial roll φ0 [deg], between -90 and 90 (default 0: level). The thrust
    /// stays equal on both sides, so the roll stays and the tilted thrust moves the 2D
    /// quadcopter sideways while it sinks.
    #[arg(long, value_name = "DEG", default_value_t = 0.0, allow_negative_numbers = true, value_parser = roll)]
    roll: f64,
    /// Also write the lab's published report, report.pdf and report.html: per exercise the
    /// equations, parameters and methods, the figures, the final states against the exact
    /// solutions, and a commentary.
    #[arg(long)]
    report: bool,
}

/// The most forward-Euler steps per 5 s the lab takes: its twelve runs hold 40 values per step
/// of one 5-second run (3 runs × 3 values in exercise 1, 7 in exercise 2, 3 × 3 and 3 × 5 in
/// the two exercise 3 runs), which must fit the flight memory budget together.
fn lab_max_steps() -> usize {
    quadsim::sim::Limits::default().memory as usize / (40 * quadsim::sim::BYTES_PER_VALUE as usize)
}

fn number(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| format!("'{s}' is not a number"))
}

/// `--roll`: a finite angle strictly between -90° and 90° (a usage error otherwise).
fn roll(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v.is_finite() && v.abs() < 90.0 {
        Ok(v)
    } else {
        Err(format!(
            "the initial roll must lie strictly between -90 and 90 degrees, got {s}"
        ))
    }
}

fn euler_dt(s: &str) -> Result<f64, String> {
    let dt = number(s)?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(format!(
            "must be a positive number of seconds, got {}",
            num(&dt)
        ));
    }
    let most = lab_max_steps();
    if 5.0 / dt > most as f64 {
        return Err(format!(
            "{} s gives {:.3e} steps per 5 s; the lab's runs fit its memory budget with at most {most} ({} s)",
            num(&dt),
            5.0 / dt,
            num(&(5.0 / most as f64))
        ));
    }
    Ok(dt)
}

fn euler_steps(s: &str) -> Result<usize, String> {
    let n: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a whole number"))?;
    let most = lab_max_steps();
    if n == 0 || n > most {
        return Err(format!(
            "must be 1 to {most} (the lab's runs must fit its memory budget), got {n}"
        ));
    }
    Ok(n)
}

fn vehicle(s: &str) -> Result<Vehicle, String> {
    Vehicle::preset(s).map_err(|e| e.to_string())
}

fn format(s: &str) -> Result<Format, String> {
    Format::parse(s).ok_or_else(|| format!("unknown figure format '{s}' (use png, svg)"))
}

/// A thrust ratio, checked as the lab checks it (`set` puts it into the default ratios).
fn ratio(s: &str, set: fn(&mut ThrustRatios, f64)) -> Result<f64, String> {
    let v = number(s)?;
    let mut r = ThrustRatios::default();
    set(&mut r, v);
    r.validate().map(|_| v).map_err(|e| e.to_string())
}

fn lab(args: LabArgs, command: &str) -> Result<()> {
    let euler_dt = match (args.euler_dt, args.euler_steps) {
        (Some(dt), _) => dt,
        (None, Some(n)) => 5.0 / n as f64,
        (None, None) => 0.05,
    };
    let mut formats = Vec::new();
    for f in args.format {
        if !formats.contains(&f) {
            formats.push(f);
        }
    }
    let vehicle = args.vehicle;
    let cfg = LabConfig {
        out_dir: args.out,
        vehicle,
        euler_dt,
        ratios: ThrustRatios {
            ascend: args.ascend,
            hover: args.hover,
            descend: args.descend,
        },
        formats,
        initial_roll_deg: args.roll,
        ..LabConfig::default()
    };
    let report = if args.report {
        // Everything in memory first, the report included, then written all or nothing.
        let (runs, mut files) = quadsim::lab::prepare(&cfg)?;
        let report = reports::lab(&cfg, &runs, command, &files)?;
        files.extend(report);
        LabReport {
            files: write_all(&cfg.out_dir, &files)?,
            runs,
            motor_speeds: motor_speeds(&cfg),
        }
    } else {
        run_lab(&cfg)?
    };
    println!("quadsim lab: {} (g = {} m/s²)", cfg.vehicle, cfg.g);
    println!("wrote {} files:", report.files.len());
    for f in &report.files {
        println!("  {}", f.display());
    }
    println!();
    println!("per-motor speed for each mode (F = kF·ω², four equal motors):");
    for (mode, w) in &report.motor_speeds {
        println!(
            "  {mode:<8} ω = {w:.2} rad/s ({:.0} RPM)",
            w * 60.0 / std::f64::consts::TAU
        );
    }
    println!();
    print!("{}", final_states_table(&report));
    Ok(())
}

fn describe(s: &Scenario) -> String {
    let model = match s.kind() {
        ModelKind::Quad1d => "1D model",
        ModelKind::Quad2d => "2D model",
        ModelKind::Quad3d if s.plan.model3d().is_some_and(|m| m.motor_dynamics) => {
            "3D model with motor dynamics"
        }
        ModelKind::Quad3d => "3D model",
    };
    // The 3D model's aerodynamic options and the flight's extras, where there are any.
    let mut model = model.to_string();
    if let Some(m) = s.plan.model3d() {
        for (on, what) in [(m.aero, "aerodynamics"), (m.ground_effect, "ground effect")] {
            if on {
                model.push_str(&format!(" and {what}"));
            }
        }
    }
    if let Some(extras) = s.fidelity.describe() {
        model.push_str(&format!(" ({extras})"));
    }
    let ctrl = s.plan.controller_label();
    let duration = s.plan.duration();
    format!(
        "{}: {model}, {}, {ctrl}, {duration} s, {}",
        s.name,
        s.vehicle.name,
        match &s.method {
            quadsim::sim::Method::Euler { dt } => format!("forward Euler at {dt} s"),
            quadsim::sim::Method::Rk4 { dt } => format!("RK4 at {dt} s"),
            quadsim::sim::Method::Ode45(o) => format!(
                "ode45 (RelTol {:e}, AbsTol {})",
                o.rel_tol,
                match &o.abs_tol {
                    quadsim::ode::AbsTol::Scalar(a) => format!("{a:e}"),
                    quadsim::ode::AbsTol::PerComponent(v) => format!("{v:?}"),
                }
            ),
        }
    )
}

/// The published reports of `--report` (cargo feature `report`, on by default).
#[cfg(feature = "report")]
mod reports {
    use anyhow::{Context, Result};
    use quadsim::lab::{LabConfig, LabRun};
    use quadsim::report::Artifact;
    use quadsim::scenario::Scenario;
    use quadsim::trajectory::Trajectory;
    use quadsim_publish::Published;

    /// The lab's `report.pdf` and `report.html`, with the figures' PNGs of `rendered` where the
    /// lab drew them.
    pub fn lab(
        cfg: &LabConfig,
        runs: &[LabRun],
        command: &str,
        rendered: &[Artifact],
    ) -> Result<[Artifact; 2]> {
        let p = quadsim_publish::lab::report_with(cfg, runs, command, rendered)
            .and_then(|d| Ok(d.publish()?))
            .context("the lab's report")?;
        Ok(files("report", p))
    }

    /// A run's `NAME_report.pdf` and `NAME_report.html`, with the figures' PNGs of `rendered`
    /// where the run drew them.
    pub fn run(
        s: &Scenario,
        traj: &Trajectory,
        command: &str,
        rendered: &[Artifact],
    ) -> Result<[Artifact; 2]> {
        let p = quadsim_publish::scenario::report_with(s, traj, command, rendered)
            .and_then(|d| Ok(d.publish()?))
            .context("the run's report")?;
        Ok(files(&format!("{}_report", s.name), p))
    }

    /// `STEM.pdf` and `STEM.html`; typesetter warnings (the built-in reports have none) on
    /// stderr.
    fn files(stem: &str, p: Published) -> [Artifact; 2] {
        for w in &p.warnings {
            eprintln!("quadsim: warning: report: {w}");
        }
        [
            Artifact {
                name: format!("{stem}.pdf"),
                bytes: p.pdf,
            },
            Artifact {
                name: format!("{stem}.html"),
                bytes: p.html.into_bytes(),
            },
        ]
    }
}

/// Without the `report` feature, `--report` says so.
#[cfg(not(feature = "report"))]
mod reports {
    use anyhow::{bail, Result};
    use quadsim::lab::{LabConfig, LabRun};
    use quadsim::report::Artifact;
    use quadsim::scenario::Scenario;
    use quadsim::trajectory::Trajectory;

    const OFF: &str = "this quadsim was built without reports (cargo feature `report` off)";

    pub fn lab(_: &LabConfig, _: &[LabRun], _: &str, _: &[Artifact]) -> Result<[Artifact; 2]> {
        bail!(OFF)
    }

    pub fn run(_: &Scenario, _: &Trajectory, _: &str, _: &[Artifact]) -> Result<[Artifact; 2]> {
        bail!(OFF)
    }
}

/// What `quadsim run` writes besides the figures and data.
struct RunExtras {
    /// The published report.
    report: bool,
    /// The animation, at this playback speed.
    animate: Option<f64>,
}

fn run(file: PathBuf, out: Option<PathBuf>, extras: RunExtras, command: &str) -> Result<()> {
    let s = quadsim::scenario::load(&file)?;
    let context = || file.display().to_string();
    if let Some(speed) = extras.animate {
        if !(speed > 0.0 && speed.is_finite()) {
            bail!("--speed must be a positive number of flight seconds per second, not {speed}");
        }
        if s.kind() == quadsim::model::ModelKind::Quad1d {
            bail!(
                "{}: --animate draws the vehicle's attitude, which the 1D model does not have; \
                 animate a 2D or 3D scenario",
                file.display()
            );
        }
    }
    let out = out.unwrap_or_else(|| PathBuf::from("quadsim-out").join(&s.name));
    let traj = s.simulate().with_context(context)?;
    let mut files = quadsim::scenario::run::artifacts(&s, &traj).with_context(context)?;
    if extras.report {
        let report = reports::run(&s, &traj, command, &files)?;
        files.extend(report);
    }
    if let Some(speed) = extras.animate {
        let a = quadsim::report::animate::Animation {
            speed,
            ..Default::default()
        };
        let bar = frame_bar();
        let anim = quadsim::scenario::run::animation(&s, &traj, &a, &mut |i, n| {
            bar.set_length(n as u64);
            bar.set_position(i as u64);
        })
        .with_context(context)?;
        bar.finish_and_clear();
        files.extend(anim);
    }
    let report = quadsim::scenario::run::RunReport {
        files: write_all(&out, &files).with_context(context)?,
        traj,
    };
    println!("quadsim run: {}", describe(&s));
    println!("wrote {} files:", report.files.len());
    for f in &report.files {
        println!("  {}", f.display());
    }
    let tr = &report.traj;
    if let Some((tf, x)) = tr.last() {
        let state = tr
            .columns
            .iter()
            .zip(x)
            .map(|(c, v)| format!("{} = {v:.6} {}", c.name, c.unit))
            .collect::<Vec<_>>()
            .join(", ");
        println!("final state at t = {tf} s: {state}");
    }
    println!(
        "{} rows, {} right-hand-side evaluations",
        tr.len(),
        tr.function_evaluations
    );
    Ok(())
}

/// A progress bar for the animation's frames on a terminal (hidden otherwise).
fn frame_bar() -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(0);
    b.set_style(
        indicatif::ProgressStyle::with_template("animating {bar:30} frame {pos}/{len}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

fn sweep(args: SweepArgs) -> Result<()> {
    use std::io::IsTerminal;
    // SIGINT, SIGTERM and SIGHUP stop a sweep between groups of samples (a merge between
    // rows): it removes its temporary files, writes what it has done as a partial summary and
    // exits with 130. A second signal ends the process at once.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || {
        if flag.swap(true, std::sync::atomic::Ordering::Relaxed) {
            std::process::exit(EXIT_INTERRUPTED.into());
        }
    })
    .context("cannot install the signal handler")?;
    if let Some(SweepAction::Merge { out, shards }) = args.action {
        let stopped = || stop.load(std::sync::atomic::Ordering::Relaxed);
        let n = sweep::merge_until(&out, &shards, &stopped)?;
        println!(
            "quadsim sweep merge: {n} samples from {} shards into {}",
            shards.len(),
            out.display()
        );
        return Ok(());
    }
    let SweepArgs {
        file,
        samples,
        seed,
        jobs,
        keep,
        shard,
        out,
        resume,
        ..
    } = args;
    let file = file.context("give the scenario file to sweep")?;
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let out_dir = out.unwrap_or_else(|| PathBuf::from("quadsim-out").join(format!("{stem}-sweep")));
    let started = std::time::Instant::now();
    let report = sweep::run_sweep(
        &file,
        &sweep::SweepOptions {
            samples: samples.map(|n| n as usize),
            seed,
            jobs: jobs.map(|n| n as usize),
            keep,
            out_dir,
            progress: std::io::stderr().is_terminal(),
            shard,
            resume,
            stop: Some(stop),
        },
    )?;
    let secs = started.elapsed().as_secs_f64();
    if report.failed > 0 {
        let reasons: Vec<String> = report
            .failures
            .iter()
            .map(|(i, why)| format!("sample {i}: {why}"))
            .collect();
        let why = match reasons.len() {
            0 => "the partial summary resumed does not keep their reasons".to_string(),
            1 => reasons[0].clone(),
            _ => format!("first reasons: {}", reasons.join("; ")),
        };
        eprintln!(
            "quadsim sweep: {} of {} samples failed (their metrics are NaN, crashed 1); {why}",
            report.failed, report.samples
        );
    }
    let run = report.samples - report.resumed;
    println!(
        "quadsim sweep: {} samples in {secs:.2} s ({:.0} samples/s), {} crashed{}",
        report.samples,
        run as f64 / secs,
        report.crashed,
        if report.resumed > 0 {
            format!(
                " ({} from the partial summary, {run} run now)",
                report.resumed
            )
        } else {
            String::new()
        }
    );
    println!(
        "{:<22} {:>8} {:>12} {:>12} {:>12} {:>12} {:>12}",
        "metric", "n", "mean", "p5", "p50", "p95", "max"
    );
    for a in &report.aggregates {
        println!(
            "{:<22} {:>8} {:>12.5} {:>12.5} {:>12.5} {:>12.5} {:>12.5}",
            a.name, a.count, a.mean, a.p5, a.p50, a.p95, a.max
        );
    }
    println!("wrote:");
    for f in &report.files {
        println!("  {}", f.display());
    }
    Ok(())
}

/// `--shard K/N`: 1 ≤ K ≤ N ≤ 10^9 (a usage error otherwise).
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("takes K/N (e.g. 3/10), got '{s}'"))?;
    let num = |v: &str, what: &str| {
        v.trim()
            .parse::<usize>()
            .map_err(|_| format!("{what} is not a whole number in '{s}'"))
    };
    let (k, n) = (num(k, "K")?, num(n, "N")?);
    if !(1..=sweep::MAX_SAMPLES).contains(&n) || !(1..=n).contains(&k) {
        return Err(format!(
            "needs 1 ≤ K ≤ N ≤ {}, got {k}/{n}",
            sweep::MAX_SAMPLES
        ));
    }
    Ok((k, n))
}

/// The exit code of a sweep stopped by a signal (SIGINT, SIGTERM or SIGHUP alike): 128 + 2,
/// the shell's code for SIGINT.
const EXIT_INTERRUPTED: u8 = 130;

/// `quadsim grade`: a verdict per file, as text or one CSV row each; the exit code is 2 when a
/// file is unreadable, else 1 when one fails, else 0.
fn grade(paths: &[PathBuf], csv: bool) -> u8 {
    use quadsim::grade::{grade_path, Status, Verdict};
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let mut worst = 0u8;
    let (mut passed, mut failed, mut unreadable) = (0usize, 0usize, 0usize);
    if csv {
        let _ = writeln!(out, "{}", Verdict::CSV_HEADER);
    }
    for p in paths {
        let v = grade_path(p);
        match v.status {
            Status::Pass => passed += 1,
            Status::Fail => {
                failed += 1;
                worst = worst.max(1);
            }
            Status::Unreadable => {
                unreadable += 1;
                worst = 2;
            }
        }
        let _ = if csv {
            writeln!(out, "{}", v.csv_row())
        } else {
            writeln!(out, "{}", v.to_text())
        };
    }
    if !csv {
        let _ = writeln!(
            out,
            "{} file{}: {passed} passed, {failed} failed, {unreadable} unreadable",
            paths.len(),
            if paths.len() == 1 { "" } else { "s" }
        );
    }
    worst
}

/// `quadsim check`: what `run` would refuse, and, for a file with a `[sweep]` table, what
/// `sweep` would refuse of the table.
fn check(file: &std::path::Path) -> Result<()> {
    let s = quadsim::scenario::load(file)?;
    let has_sweep = std::fs::read_to_string(file)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("sweep"));
    let sweep = if has_sweep {
        let w = crate::sweep::spec::Sweep::load(file)?;
        format!(
            "; sweep: {} varied values, {} samples, seed {}",
            w.vary.len(),
            w.samples,
            w.seed
        )
    } else {
        String::new()
    };
    println!("{}: ok ({}{sweep})", file.display(), describe(&s));
    Ok(())
}

fn vehicles() {
    for (name, desc) in Vehicle::presets() {
        let v = Vehicle::preset(name).expect("listed presets exist");
        println!(
            "{name:<12} {desc}\n{:<12} {v}\n{:<12} source: {}",
            "", "", v.source
        );
    }
}

/// Restores SIGPIPE's default action (end the process), as command-line tools have it: Rust
/// programs ignore SIGPIPE, so a write to a closed pipe (`quadsim vehicles | head -1`) is an
/// error, which `println!` turns into a panic. Call it first thing in a process that is the
/// command line (the binary, the Python package's console script).
pub fn default_sigpipe() {
    #[cfg(unix)]
    #[allow(unsafe_code)]
    // SAFETY: `signal` with SIG_DFL only changes the disposition of SIGPIPE for this process;
    // no Rust state depends on it, and no handler is installed.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// The command line as a shell would take it back: `quadsim` and the arguments, each quoted
/// when it holds anything but letters, digits and `-_./:=,+@%`.
fn command_line(words: &[std::ffi::OsString]) -> String {
    let quote = |w: &str| {
        let plain = !w.is_empty()
            && w.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_./:=,+@%".contains(c));
        if plain {
            w.to_string()
        } else {
            format!("'{}'", w.replace('\'', "'\\''"))
        }
    };
    std::iter::once("quadsim".to_string())
        .chain(words.iter().skip(1).map(|w| quote(&w.to_string_lossy())))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Runs the command line `args` (the first is the program's name, as in `std::env::args_os`)
/// and returns the process's exit code. clap prints help and version itself and ends the
/// process with 0, or with 2 on bad usage.
pub fn main_with<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let words: Vec<std::ffi::OsString> = args.into_iter().map(Into::into).collect();
    let command = command_line(&words);
    let cli = Cli::parse_from(words);
    let result = match cli.command {
        Some(Command::Lab(args)) => lab(args, &command),
        Some(Command::Run {
            file,
            out,
            report,
            animate,
            speed,
        }) => {
            let extras = RunExtras {
                report,
                animate: animate.then_some(speed.unwrap_or(1.0)),
            };
            run(file, out, extras, &command)
        }
        Some(Command::Sweep(args)) => sweep(args),
        Some(Command::Check { file }) => check(&file),
        Some(Command::Vehicles) => {
            vehicles();
            Ok(())
        }
        Some(Command::Grade { paths, csv }) => return grade(&paths, csv),
        None => {
            use clap::CommandFactory;
            let _ = Cli::command().print_help();
            return 2;
        }
    };
    match result {
        Ok(()) => 0,
        Err(e) if e.downcast_ref::<sweep::Interrupted>().is_some() => {
            eprintln!("quadsim: {e}");
            EXIT_INTERRUPTED
        }
        Err(e) => {
            eprintln!("quadsim: error: {}", format!("{e:#}").replace('\n', " "));
            1
        }
    }
}

//! A catalogue of hostile and careless inputs: syntax, unknown keys, wrong types, NaN and
//! infinities, zero and negative physical values, extreme durations, steps and distances,
//! memory-hungry runs, hostile names and paths, bad flags.
//!
//! Every case runs the binary under an address-space limit (so a run that tried to allocate
//! beyond its budget would abort, not pass) and asserts: the exit code (1 for a refused input, 2
//! for bad usage); a one-line message that names the key or the file at fault; that `check`
//! refuses what `run` refuses up front (a scenario `check` accepts fails in `run` only where the
//! solver alone can tell, and then cleanly); and that no file, partial or temporary, is left.

mod common;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::TempDir;

/// The address-space limit every case runs under [KiB]: the 4 GiB flight budget and room for
/// the program itself.
const AS_LIMIT_KIB: u64 = 6 << 20;

fn quadsim_limited(args: &[&str]) -> Output {
    // QUADSIM_TEST_BIN runs the catalogue against another build (an older one, to see which
    // cases it fails).
    let bin = std::env::var("QUADSIM_TEST_BIN")
        .unwrap_or_else(|_| env!("CARGO_BIN_EXE_quadsim").to_string());
    Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {AS_LIMIT_KIB} && exec \"$0\" \"$@\""))
        .arg(bin)
        .args(args)
        .output()
        .expect("run quadsim")
}

/// Files left under `dir` (recursively), the folder itself not counted.
fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(files_in(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}

/// When `check` sees the fault.
#[derive(Clone, Copy, PartialEq)]
enum Seen {
    /// `check` and `run` refuse it alike, with the same message.
    Up,
    /// Only flying shows it (the solver's own limits): `check` passes, `run` fails cleanly.
    InFlight,
}

struct Case {
    label: &'static str,
    toml: String,
    /// What the one-line message must contain (a key, a file, a reason).
    needle: &'static str,
    seen: Seen,
}

fn case(label: &'static str, toml: impl Into<String>, needle: &'static str) -> Case {
    Case {
        label,
        toml: toml.into(),
        needle,
        seen: Seen::Up,
    }
}

const HOVER_1D: &str =
    "[model]\nkind = \"1d\"\n[mission]\nsegments = [{ mode = \"hover\", duration = 1.0 }]\n";

fn one_d(extra: &str) -> String {
    format!("{extra}\n{HOVER_1D}")
}

/// A 1D scenario with `[table]` holding `body` before the mission.
fn one_d_table(table: &str, body: &str) -> String {
    format!("[model]\nkind = \"1d\"\n[{table}]\n{body}\n[mission]\nsegments = [{{ mode = \"hover\", duration = 1.0 }}]\n")
}

fn three_d(body: &str, mission: &str) -> String {
    format!("[model]\nkind = \"3d\"\n{body}\n[controller]\nkind = \"geometric\"\n[mission]\n{mission}\n")
}

fn vehicle(body: &str) -> String {
    one_d_table("vehicle", body)
}

fn cases() -> Vec<Case> {
    let wp = "waypoints = [{ position = [0.0, 0.0, 1.0], hold = 1.0 }]";
    let mut v = vec![
        // Syntax and shape.
        case("unclosed table header", "[model\nkind = \"1d\"\n", "hostile.toml:1"),
        case("not TOML at all", "\u{0}\u{1}garbage = = =", "hostile.toml"),
        case("empty file", "", "missing field `model`"),
        case("unknown top-level key", one_d("colour = \"red\""), "unknown field `colour`"),
        case("unknown model key", "[model]\nkind = \"1d\"\nmass = 3.0\n[mission]\nsegments = []\n", "unknown field `mass`"),
        case("unknown vehicle key", vehicle("weight = 1.0"), "unknown field `weight`"),
        case("wrong type: mass as text", vehicle("mass = \"heavy\""), "hostile.toml:4"),
        case("wrong type: position not an array", one_d_table("initial", "position = 1.0"), "hostile.toml:4"),
        case("array too short", one_d_table("initial", "position = [1.0]"), "hostile.toml:4"),
        case("unknown model", "[model]\nkind = \"4d\"\n[mission]\nsegments = []\n", "model.kind"),
        case("unknown layout", "[model]\nkind = \"3d\"\nlayout = \"hex\"\n[mission]\nsegments = []\n", "model.layout"),
        // NaN, infinities, zero and negative physical values.
        case("NaN mass", vehicle("mass = nan"), "vehicle.mass"),
        case("infinite mass", vehicle("mass = inf"), "vehicle.mass"),
        case("zero mass", vehicle("mass = 0.0"), "vehicle.mass"),
        case("negative mass", vehicle("mass = -0.03"), "vehicle.mass"),
        case("zero inertia", vehicle("ixx = 0.0"), "vehicle.ixx"),
        case("negative arm", vehicle("arm = -0.04"), "vehicle.arm"),
        case("zero thrust coefficient", vehicle("k_f = 0.0"), "vehicle.k_f"),
        case("negative motor time constant", vehicle("motor_time_constant = -1.0"), "vehicle.motor_time_constant"),
        case("omega_min above omega_max", vehicle("omega_min = 3000.0"), "vehicle.omega_min"),
        case("motors too weak to hover", vehicle("omega_max = 100.0"), "cannot carry"),
        case("unknown preset", vehicle("preset = \"blimp\""), "vehicle.preset"),
        case("gravity zero", "[model]\nkind = \"1d\"\ng = 0.0\n[mission]\nsegments = [{ mode = \"hover\", duration = 1.0 }]\n", "model.g"),
        case("gravity NaN", "[model]\nkind = \"1d\"\ng = nan\n[mission]\nsegments = [{ mode = \"hover\", duration = 1.0 }]\n", "model.g"),
        case("negative drag", "[model]\nkind = \"3d\"\ndrag = [-1.0, 0.0, 0.0]\n[mission]\nsegments = [{ mode = \"hover\", duration = 1.0 }]\n", "model.drag"),
        case("motor dynamics in 1D", "[model]\nkind = \"1d\"\nmotor_dynamics = true\n[mission]\nsegments = [{ mode = \"hover\", duration = 1.0 }]\n", "model.motor_dynamics"),
        case("NaN initial position", one_d_table("initial", "position = [0.0, 0.0, nan]"), "initial.position"),
        case("infinite initial velocity", one_d_table("initial", "velocity = [0.0, 0.0, inf]"), "initial.velocity"),
        case("motor speed without motor dynamics", three_d("[initial]\nmotor_speed = 100.0", wp), "initial.motor_speed"),
        case("start below the ground", "[model]\nkind = \"1d\"\nground = true\n[initial]\nposition = [0.0, 0.0, -1.0]\n[mission]\nsegments = [{ mode = \"hover\", duration = 1.0 }]\n", "initial.position"),
        // Controllers.
        case("unknown controller", one_d_table("controller", "kind = \"fuzzy\""), "controller.kind"),
        case("controller for another model", one_d_table("controller", "kind = \"geometric\""), "controller.kind"),
        case("gains for another controller", three_d("[controller.altitude]\nkp = 1.0", wp), "controller.altitude"),
        case("negative gain", three_d("", wp).replace("kind = \"geometric\"", "kind = \"geometric\"\n[controller.geometric]\nkp_att = -1.0"), "controller.geometric.kp_att"),
        case("NaN gain", three_d("", wp).replace("kind = \"geometric\"", "kind = \"geometric\"\n[controller.geometric]\nkd_att = nan"), "controller.geometric.kd_att"),
        case("zero controller rate", three_d("", wp).replace("kind = \"geometric\"", "kind = \"geometric\"\nrate_hz = 0.0"), "controller.rate_hz"),
        case("rate for an open loop", one_d_table("controller", "rate_hz = 100.0"), "controller.rate_hz"),
        // Solver.
        case("unknown method", one_d_table("solver", "method = \"leapfrog\""), "solver.method"),
        case("zero step", one_d_table("solver", "method = \"euler\"\ndt = 0.0"), "solver.dt"),
        case("negative step", one_d_table("solver", "method = \"rk4\"\ndt = -0.01"), "solver.dt"),
        case("NaN step", one_d_table("solver", "method = \"euler\"\ndt = nan"), "solver.dt"),
        case("zero rel_tol", one_d_table("solver", "rel_tol = 0.0"), "solver.rel_tol"),
        case("negative abs_tol", one_d_table("solver", "abs_tol = -1.0"), "solver.abs_tol"),
        case("zero refine", one_d_table("solver", "refine = 0"), "solver.refine"),
        case("negative refine", one_d_table("solver", "refine = -4"), "hostile.toml:4"),
        case("zero max_step", one_d_table("solver", "max_step = 0.0"), "solver.max_step"),
        // Extreme work and memory.
        case("a step far too small", one_d_table("solver", "method = \"euler\"\ndt = 1e-12"), "solver.dt"),
        case("a rate far too high", three_d("", wp).replace("kind = \"geometric\"", "kind = \"geometric\"\nrate_hz = 1e12"), "controller.rate_hz"),
        case("Euler at the step limit: memory", "[model]\nkind = \"1d\"\n[solver]\nmethod = \"euler\"\ndt = 1e-7\n[mission]\nsegments = [{ mode = \"hover\", duration = 5.0 }]\n", "memory budget"),
        case("a long PID hold at 200 Hz: memory", "[model]\nkind = \"1d\"\n[controller]\nkind = \"altitude\"\nrate_hz = 200\n[mission]\nwaypoints = [{ position = [0.0, 0.0, 2.0], hold = 1e5 }]\n", "controller.rate_hz"),
        case("refine = 1e9", one_d_table("solver", "refine = 1000000000"), "solver.refine"),
        case("a circle of 1.797e308 s", three_d("", "circle = { center = [0.0, 0.0, 1.0], radius = 1.0, period = 4.0, duration = 1.797e308 }"), "mission.circle"),
        case("durations 1e300 then 1", one_d("").replace("segments = [{ mode = \"hover\", duration = 1.0 }]", "segments = [{ mode = \"hover\", duration = 1e300 }, { mode = \"hover\", duration = 1.0 }]"), "mission.segments"),
        case("a segment lost in rounding", one_d("").replace("segments = [{ mode = \"hover\", duration = 1.0 }]", "segments = [{ mode = \"hover\", duration = 1e6 }, { mode = \"hover\", duration = 1e-12 }]"), "segment 2"),
        case("a waypoint 1e300 m away", three_d("", "waypoints = [{ position = [1e300, 0.0, 1.0], hold = 1.0 }]"), "mission.waypoints"),
        case("a circle of radius 1e300 m", three_d("", "circle = { center = [0.0, 0.0, 1.0], radius = 1e300, period = 4.0, duration = 1.0 }"), "mission.circle"),
        // Missions.
        case("open loop without segments", "[model]\nkind = \"1d\"\n[mission]\n", "mission"),
        case("no segment at all", "[model]\nkind = \"1d\"\n[mission]\nsegments = []\n", "mission.segments"),
        case("unknown mode", one_d("").replace("mode = \"hover\"", "mode = \"hop\""), "mission.segments"),
        case("negative thrust", one_d("").replace("mode = \"hover\"", "mode = \"thrust\", thrust = -1.0"), "mission.segments"),
        case("negative duration", one_d("").replace("duration = 1.0", "duration = -1.0"), "mission.segments"),
        case("ascend below the weight", "[model]\nkind = \"1d\"\n[mission]\nratios = { ascend = 0.9 }\nsegments = [{ mode = \"ascend\", duration = 1.0 }]\n", "mission.ratios"),
        case("two references", three_d("", "waypoints = [{ position = [0.0, 0.0, 1.0], hold = 1.0 }]\ncircle = { center = [0.0, 0.0, 1.0], radius = 1.0, period = 4.0, duration = 1.0 }"), "mission"),
        case("a circle for the 1D model", "[model]\nkind = \"1d\"\n[controller]\nkind = \"altitude\"\n[mission]\ncircle = { center = [0.0, 0.0, 1.0], radius = 1.0, period = 4.0, duration = 1.0 }\n", "mission"),
        case("segments with a controller", three_d("", "segments = [{ mode = \"hover\", duration = 1.0 }]"), "mission.segments"),
        case("a waypoint without a hold", three_d("", "waypoints = [{ position = [0.0, 0.0, 1.0], hold = 0.0 }]"), "mission"),
        case("a NaN waypoint", three_d("", "waypoints = [{ position = [nan, 0.0, 1.0], hold = 1.0 }]"), "mission"),
        case("unknown figure format", one_d_table("output", "formats = [\"gif\"]"), "output.formats"),
        // Hostile names.
        case("name '..'", one_d("name = \"..\""), "name"),
        case("a hidden name", one_d("name = \".hidden\""), "name"),
        case("a path as name", one_d("name = \"../escape\""), "name"),
        case("a 240-byte name", one_d(&format!("name = \"{}\"", "n".repeat(240))), "name"),
        case("a name with a newline", one_d("name = \"a\\nb\""), "name"),
    ];
    // Only flying shows these: the solver's limits stop them cleanly.
    for (label, toml) in [
        (
            "abs_tol = 0 on a circle: ode45 runs out of budget or step",
            three_d(
                "[solver]\nabs_tol = 0.0\nrel_tol = 1e-12",
                "circle = { center = [0.0, 0.0, 1.0], radius = 1.0, period = 4.0, duration = 1.0 }",
            ),
        ),
        (
            "a 1 ns motor lag under ode45: too stiff",
            three_d(
                "motor_dynamics = true\n[vehicle]\nmotor_time_constant = 1e-9",
                "waypoints = [{ position = [0.0, 0.0, 1.0], hold = 2.0 }]",
            ),
        ),
    ] {
        v.push(Case {
            label,
            toml,
            needle: "hostile.toml",
            seen: Seen::InFlight,
        });
    }
    v
}

fn assert_refused(o: &Output, code: i32, needle: &str, what: &str) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(
        o.status.code(),
        Some(code),
        "{what}: exit code; stderr: {err}"
    );
    if code == 1 {
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
        assert!(err.starts_with("quadsim: error: "), "{what}: {err}");
    }
    assert!(err.contains(needle), "{what}: '{needle}' not in: {err}");
    // No cause printed twice: no clause of the message (between ": ") stands in it again.
    let clauses: Vec<&str> = err
        .trim_end()
        .split(": ")
        .filter(|c| c.len() > 12)
        .collect();
    for (i, c) in clauses.iter().enumerate() {
        assert!(
            !clauses[i + 1..].contains(c),
            "{what}: '{c}' twice in: {err}"
        );
    }
    err
}

/// Runs `f`, turning a failed assertion into its message.
fn failure(f: impl FnOnce()) -> Option<String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .err()
        .map(|e| {
            e.downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default()
        })
}

#[test]
fn hostile_scenarios_are_refused_clearly_and_leave_nothing() {
    let dir = TempDir::new("hostile");
    let file = dir.0.join("hostile.toml");
    let cases = cases();
    assert!(cases.len() >= 60, "{} cases", cases.len());
    let mut failed = Vec::new();
    for c in &cases {
        fs::write(&file, &c.toml).unwrap();
        let out = dir.0.join("out");
        let f = file.to_str().unwrap();
        let check = quadsim_limited(&["check", f]);
        let run = quadsim_limited(&["run", f, "--out", out.to_str().unwrap()]);
        failed.extend(failure(|| {
            let what = format!("{} (run)", c.label);
            let run_err = assert_refused(&run, 1, c.needle, &what);
            match c.seen {
                Seen::Up => {
                    let check_err =
                        assert_refused(&check, 1, c.needle, &format!("{} (check)", c.label));
                    assert_eq!(
                        check_err, run_err,
                        "{}: check and run say the same",
                        c.label
                    );
                }
                Seen::InFlight => {
                    assert!(
                        check.status.success(),
                        "{}: check passes: {check:?}",
                        c.label
                    );
                }
            }
            let left = files_in(&out);
            assert!(left.is_empty(), "{}: left {left:?}", c.label);
        }));
        let _ = fs::remove_dir_all(&out);
        let stray: Vec<_> = fs::read_dir(&dir.0)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .filter(|n| n != "hostile.toml")
            .collect();
        if !stray.is_empty() {
            failed.push(format!("{}: stray files {stray:?}", c.label));
            for n in stray {
                let _ = fs::remove_file(dir.0.join(n));
            }
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {} cases failed:\n{}",
        failed.len(),
        cases.len(),
        failed.join("\n")
    );
}

#[test]
fn hostile_files_paths_and_flags_are_refused_clearly() {
    let dir = TempDir::new("hostile-paths");
    let d = &dir.0;
    let good = d.join("good.toml");
    fs::write(&good, HOVER_1D).unwrap();
    let g = good.to_str().unwrap();
    let missing = d.join("missing.toml");
    let a_file = d.join("a_file");
    fs::write(&a_file, b"not a folder").unwrap();
    let under_file = a_file.join("out");
    let bin = d.join("binary.toml");
    fs::write(&bin, [0xff, 0xfe, 0x00, 0x80]).unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let table: Vec<(Vec<String>, i32, String)> = vec![
        (vec!["run".into(), s(&missing)], 1, "missing.toml".into()),
        (vec!["check".into(), s(&missing)], 1, "missing.toml".into()),
        (vec!["check".into(), s(d)], 1, "cannot read".into()),
        (vec!["check".into(), s(&bin)], 1, "binary.toml".into()),
        (
            vec!["run".into(), g.into(), "--out".into(), s(&a_file)],
            1,
            "a_file".into(),
        ),
        (
            vec!["run".into(), g.into(), "--out".into(), s(&under_file)],
            1,
            "cannot create output folder".into(),
        ),
        (
            vec!["run".into(), g.into(), "--out".into(), "/dev/null".into()],
            1,
            "/dev/null".into(),
        ),
        (
            vec![
                "lab".into(),
                "--euler-dt".into(),
                "-1".into(),
                "--out".into(),
                s(&d.join("lab")),
            ],
            2,
            "--euler-dt".into(),
        ),
        (
            vec![
                "lab".into(),
                "--euler-steps".into(),
                "0".into(),
                "--out".into(),
                s(&d.join("lab")),
            ],
            2,
            "--euler-steps".into(),
        ),
        (
            vec![
                "lab".into(),
                "--vehicle".into(),
                "blimp".into(),
                "--out".into(),
                s(&d.join("lab")),
            ],
            2,
            "blimp".into(),
        ),
        (
            vec![
                "lab".into(),
                "--ascend".into(),
                "nan".into(),
                "--out".into(),
                s(&d.join("lab")),
            ],
            2,
            "ascend".into(),
        ),
        (vec!["run".into()], 2, "FILE".into()),
        (vec!["frobnicate".into()], 2, "frobnicate".into()),
    ];
    for (args, code, needle) in &table {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = quadsim_limited(&a);
        assert_refused(&o, *code, needle, &format!("{a:?}"));
    }
    // Nothing was written anywhere: the blocker file is intact, no lab folder, no temp files.
    assert_eq!(fs::read(&a_file).unwrap(), b"not a folder");
    assert!(!d.join("lab").exists());
    let mut names: Vec<_> = fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["a_file", "binary.toml", "good.toml"]);
}

#[test]
fn check_refuses_what_sweep_refuses_of_the_sweep_table() {
    let dir = TempDir::new("hostile-sweep");
    let file = dir.0.join("hostile.toml");
    let out = dir.0.join("out");
    let base = |sweep: &str| format!("{HOVER_1D}[sweep]\n{sweep}\n");
    let table = [
        ("no variation", base(""), "sweep"),
        (
            "an unknown key",
            base("[[sweep.vary]]\nkey = \"vehicle.nope\"\nuniform = [1.0, 2.0]"),
            "vehicle.nope",
        ),
        (
            "two distributions",
            base("[[sweep.vary]]\nkey = \"model.g\"\nuniform = [9.0, 10.0]\ngrid = [9.0]"),
            "model.g",
        ),
        (
            "an inverted range",
            base("[[sweep.vary]]\nkey = \"model.g\"\nuniform = [10.0, 9.0]"),
            "model.g",
        ),
        (
            "a draw on an integer key",
            base("[[sweep.vary]]\nkey = \"solver.refine\"\nuniform = [1.0, 8.0]"),
            "solver.refine",
        ),
        (
            "an unknown field",
            base("colour = 1\n[[sweep.vary]]\nkey = \"model.g\"\ngrid = [9.0]"),
            "colour",
        ),
    ];
    for (label, toml, needle) in table {
        fs::write(&file, toml).unwrap();
        let f = file.to_str().unwrap();
        let check = assert_refused(&quadsim_limited(&["check", f]), 1, needle, label);
        let sweep =
            quadsim_limited(&["sweep", f, "--samples", "4", "--out", out.to_str().unwrap()]);
        let sweep = assert_refused(&sweep, 1, needle, label);
        assert_eq!(check, sweep, "{label}: check and sweep say the same");
        assert!(files_in(&out).is_empty(), "{label}: left files");
    }
}

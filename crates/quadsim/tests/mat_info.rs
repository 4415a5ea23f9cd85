//! The `info` struct of the lab's and `quadsim run`'s MAT-files (docs/mat-files.md), read back
//! with the repository's own reader (`report::matread`): one set of fields for both, the
//! column names and units as cell arrays of strings, the method's settings, and the thrust of
//! each open-loop mode, which the open-loop runs also record as `u`. The expected thrusts are
//! computed here from the vehicle's mass and the ratios, not taken from the file.

use std::path::Path;

use quadsim::lab::{self, LabConfig};
use quadsim::report::mat::TrajectoryMat;
use quadsim::report::matread::{read, MatData};
use quadsim::report::{DataFormat, RunInfo};

/// The MAT-file of a lab run, as `quadsim lab` writes it, read back.
fn lab_file(cfg: &LabConfig, run: &lab::LabRun) -> Vec<(String, MatData)> {
    let info = lab::info(cfg, run);
    let stem = run.stem();
    let bytes = TrajectoryMat {
        layout: lab::layout(run),
    }
    .encode(
        &RunInfo {
            stem: &stem,
            description: &lab::description(run),
            info: &info,
        },
        &run.traj,
    )
    .unwrap();
    read(&bytes)
        .unwrap()
        .into_iter()
        .map(|v| (v.name, v.value))
        .collect()
}

fn get<'a>(vars: &'a [(String, MatData)], name: &str) -> &'a MatData {
    &vars.iter().find(|v| v.0 == name).expect(name).1
}

fn fields(d: &MatData) -> Vec<String> {
    match d {
        MatData::Struct { fields, .. } => fields.clone(),
        d => panic!("not a struct: {}", d.describe()),
    }
}

fn text(d: &MatData) -> String {
    match d {
        MatData::Char { dims, text } if dims[0] == 1 => text.clone(),
        d => panic!("not a char row: {}", d.describe()),
    }
}

fn num(d: &MatData) -> Vec<f64> {
    match d {
        MatData::Numeric {
            class: "double",
            real,
            ..
        } => real.clone(),
        d => panic!("not double: {}", d.describe()),
    }
}

/// A 1×n cell array of char rows (MATLAB's cellstr).
fn cellstr(d: &MatData) -> Vec<String> {
    match d {
        MatData::Cell { dims, cells } if dims[0] == 1 => cells.iter().map(text).collect(),
        d => panic!("not a 1×n cell: {}", d.describe()),
    }
}

/// Element `k` of a 1×n struct array, as (field, value) pairs.
fn element(d: &MatData, k: usize) -> Vec<(String, MatData)> {
    match d {
        MatData::Struct {
            dims,
            fields,
            elements,
        } if dims[0] == 1 => fields.iter().cloned().zip(elements[k].clone()).collect(),
        d => panic!("not a struct array: {}", d.describe()),
    }
}

#[test]
fn open_loop_lab_runs_record_their_thrust_and_list_their_modes() {
    let cfg = LabConfig::default();
    let runs = lab::simulate_lab(&cfg).unwrap();
    let weight = 0.03 * 9.81;
    let ratio = |m: &str| match m {
        "ascend" => 1.2,
        "hover" => 1.0,
        _ => 0.8,
    };
    for run in runs.iter().filter(|r| r.mode != "closed_loop") {
        let vars = lab_file(&cfg, run);
        let info = get(&vars, "info");
        let f = |name: &str| info.field(name).unwrap_or_else(|| panic!("info.{name}"));
        assert_eq!(cellstr(f("inputs")), ["F"], "{}", run.stem());
        assert_eq!(cellstr(f("input_units")), ["N"]);
        let names: Vec<&str> = run.traj.columns.iter().map(|c| c.name).collect();
        let units: Vec<&str> = run.traj.columns.iter().map(|c| c.unit).collect();
        assert_eq!(cellstr(f("states")), names);
        assert_eq!(cellstr(f("state_units")), units);
        assert_eq!(text(f("name")), run.stem());
        let t = num(get(&vars, "t"));
        let u = num(get(&vars, "u"));
        assert_eq!(
            get(&vars, "u").dims(),
            get(&vars, "t").dims(),
            "u shaped as t"
        );
        // Each mode's thrust, and the rows it drove (a switch row belongs to the mode that
        // ends there).
        let modes = f("modes");
        let n = modes.dims()[1];
        assert_eq!(n, if run.exercise == 3 { 3 } else { 1 });
        for k in 0..n {
            let m: std::collections::HashMap<_, _> = element(modes, k).into_iter().collect();
            let name = text(&m["name"]);
            let (start, end) = (num(&m["start_s"])[0], num(&m["end_s"])[0]);
            let want = ratio(&name) * weight;
            assert_eq!(num(&m["ratio"]), [ratio(&name)]);
            assert!((num(&m["F_N"])[0] - want).abs() <= 4.0 * f64::EPSILON * want);
            let rows: Vec<usize> = (0..t.len())
                .filter(|&i| (t[i] > start || (k == 0 && t[i] == start)) && t[i] <= end)
                .collect();
            assert!(!rows.is_empty());
            for i in rows {
                assert!(
                    (u[i] - want).abs() <= 4.0 * f64::EPSILON * want,
                    "{}: F({}) = {} in {name}, want {want}",
                    run.stem(),
                    t[i],
                    u[i]
                );
            }
        }
        let controller = f("controller");
        assert_eq!(text(controller.field("name").unwrap()), "open loop");
        assert!(fields(controller.field("gains").unwrap()).is_empty());
    }
}

#[test]
fn the_method_struct_has_its_settings() {
    let cfg = LabConfig::default();
    let runs = lab::simulate_lab(&cfg).unwrap();
    for run in &runs[..2] {
        let vars = lab_file(&cfg, run);
        let method = get(&vars, "info").field("method").unwrap();
        let layout = text(get(&vars, "info").field("layout").unwrap());
        if run.traj.method_key == "euler" {
            assert_eq!(fields(method), ["name", "key", "dt_s"]);
            assert_eq!(num(method.field("dt_s").unwrap()), [0.05]);
            assert_eq!(
                text(method.field("name").unwrap()),
                "Forward Euler (N = 100)"
            );
            assert_eq!(layout, "time across the columns");
            assert_eq!(get(&vars, "x").dims(), [2, 101]);
        } else {
            assert_eq!(
                fields(method),
                [
                    "name",
                    "key",
                    "RelTol",
                    "AbsTol",
                    "MaxStep",
                    "InitialStep",
                    "Refine"
                ]
            );
            assert_eq!(num(method.field("RelTol").unwrap()), [1e-3]);
            assert_eq!(num(method.field("AbsTol").unwrap()), [1e-6]);
            assert_eq!(
                method.field("MaxStep").unwrap().dims(),
                [0, 0],
                "[]: default"
            );
            assert_eq!(num(method.field("Refine").unwrap()), [4.0]);
            assert_eq!(layout, "time down the rows");
        }
    }
}

#[test]
fn the_closed_loop_lists_its_setpoints_and_gains() {
    let cfg = LabConfig::default();
    let runs = lab::simulate_lab(&cfg).unwrap();
    let run = runs.iter().find(|r| r.mode == "closed_loop").unwrap();
    let vars = lab_file(&cfg, run);
    let info = get(&vars, "info");
    let c = info.field("controller").unwrap();
    assert_eq!(text(c.field("key").unwrap()), "altitude");
    let gains = c.field("gains").unwrap();
    assert_eq!(fields(gains), ["kp_1_per_s2", "ki_1_per_s3", "kd_1_per_s"]);
    assert_eq!(num(gains.field("kp_1_per_s2").unwrap()), [4.0]);
    let modes = info.field("modes").unwrap();
    assert_eq!(modes.dims(), [1, 2]);
    let m: std::collections::HashMap<_, _> = element(modes, 1).into_iter().collect();
    assert_eq!(text(&m["name"]), "hold (0, 0, 0) m");
    assert_eq!(m["F_N"].dims(), [0, 0], "the controller sets the thrust");
    assert_eq!(cellstr(info.field("inputs").unwrap()), ["thrust", "omega"]);
}

#[test]
fn run_and_lab_info_have_the_same_fields() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/lab_1d_schedule.toml");
    let s = quadsim::scenario::load(&path).unwrap();
    let traj = s.simulate().unwrap();
    let d = quadsim::scenario::run::description(&s);
    let info = quadsim::scenario::run::info(&s, &traj, &d, quadsim::scenario::run::controller(&s));
    let bytes = TrajectoryMat {
        layout: quadsim::report::mat::Layout::TimeDown,
    }
    .encode(
        &RunInfo {
            stem: &s.name,
            description: &d,
            info: &info,
        },
        &traj,
    )
    .unwrap();
    let vars = read(&bytes).unwrap();
    let run_info = &vars.iter().find(|v| v.name == "info").unwrap().value;
    let cfg = LabConfig::default();
    let runs = lab::simulate_lab(&cfg).unwrap();
    let ex3 = runs.iter().find(|r| r.stem() == "exercise3_euler").unwrap();
    let lab_vars = lab_file(&cfg, ex3);
    let lab_info = get(&lab_vars, "info");
    let mut want = fields(run_info);
    want.extend(["exercise".to_string(), "mode".to_string()]);
    assert_eq!(fields(lab_info), want);
    for f in ["vehicle", "method", "controller"] {
        assert_eq!(
            fields(lab_info.field(f).unwrap()),
            fields(run_info.field(f).unwrap()),
            "{f}"
        );
    }
    // The same flight (the lab's exercise 3 as a scenario): the same modes and thrusts.
    for k in 0..3 {
        let a = element(lab_info.field("modes").unwrap(), k);
        let b = element(run_info.field("modes").unwrap(), k);
        assert_eq!(a, b, "mode {}", k + 1);
    }
    assert_eq!(
        text(run_info.field("layout").unwrap()),
        "time down the rows"
    );
}

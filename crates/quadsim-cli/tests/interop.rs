//! Interop: the MAT-files `quadsim lab` writes, read by the tools docs/spec/lab.md names.
//!
//! - SciPy: `tests/interop_check.py` loads every run's `.mat` with `scipy.io.loadmat` defaults
//!   and compares it with the run's CSV (shapes, float64, bitwise values, the `info` struct).
//!   Without scipy the test skips, except when `CI` is set: CI must run it.
//! - GNU Octave: where `octave-cli` or `octave` is on PATH, `load` of every `.mat`, classes,
//!   shapes, values against the CSV, and the `info` struct's fields (`info.method` a char
//!   array). CI does not install Octave, so this one skips wherever Octave is absent, CI
//!   included.

mod common;

use common::{TempDir, RUNS};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn in_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty())
}

fn show(out: &Output) -> String {
    format!(
        "status: {}\n--- stdout ---\n{}\n--- stderr ---\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Runs `quadsim lab --out <root>/lab` and returns that folder.
fn run_lab(root: &Path) -> PathBuf {
    let out_dir = root.join("lab");
    let out = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .arg("lab")
        .arg("--out")
        .arg(&out_dir)
        .stdin(Stdio::null())
        .output()
        .expect("run quadsim");
    assert!(out.status.success(), "quadsim lab failed\n{}", show(&out));
    for stem in RUNS {
        for ext in ["mat", "csv"] {
            let p = out_dir.join(format!("{stem}.{ext}"));
            assert!(p.is_file(), "quadsim lab did not write {}", p.display());
        }
    }
    out_dir
}

/// Whether `python3 -c "import scipy"` works; the reason when it does not.
fn scipy_available() -> Result<(), String> {
    match Command::new("python3")
        .args(["-c", "import scipy, scipy.io, numpy"])
        .stdin(Stdio::null())
        .output()
    {
        Ok(out) if out.status.success() => Ok(()),
        Ok(out) => {
            let stderr = String::from_utf8_lossy(&out.stderr);
            let why = match stderr.trim().lines().last() {
                Some(line) => line.to_string(),
                None => out.status.to_string(),
            };
            Err(format!("python3 -c \"import scipy\" failed: {why}"))
        }
        Err(e) => Err(format!("cannot run python3: {e}")),
    }
}

#[test]
fn scipy_loadmat_reads_every_lab_mat_file_as_its_csv() {
    if let Err(why) = scipy_available() {
        if in_ci() {
            panic!(
                "scipy is required in CI (CI is set) for the MAT-file interop test: {why}. \
                 Install it with `python3 -m pip install scipy numpy`."
            );
        }
        println!("skipping: scipy not installed ({why})");
        return;
    }
    let root = TempDir::new("scipy");
    let lab = run_lab(&root.0);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop_check.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&lab)
        .stdin(Stdio::null())
        .output()
        .expect("run python3 interop_check.py");
    assert!(
        out.status.success(),
        "{} found problems in the lab's MAT-files\n{}",
        script.display(),
        show(&out)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert!(
        stdout.contains(&format!("interop_check: all {} MAT-files", RUNS.len())),
        "interop_check.py did not report all {} files\n{}",
        RUNS.len(),
        show(&out)
    );
}

/// The first of `octave-cli`, `octave` found on PATH.
fn find_octave() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    ["octave-cli", "octave"].iter().find_map(|name| {
        std::env::split_paths(&path)
            .map(|dir| dir.join(format!("{name}{}", std::env::consts::EXE_SUFFIX)))
            .find(|p| p.is_file())
    })
}

/// (data rows, columns) of a CSV with one header row.
fn csv_shape(path: &Path) -> (usize, usize) {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().expect("CSV has a header row");
    let cols = header.split(',').count();
    let rows = lines.filter(|l| !l.is_empty()).count();
    assert!(rows > 0 && cols > 1, "{}: no data", path.display());
    (rows, cols)
}

/// An Octave single-quoted string literal.
fn octave_str(s: &str) -> String {
    format!("'{}'", s.replace('\'', "''"))
}

/// The Octave script checking every run's `.mat` in `lab` (shapes from the CSVs). It prints
/// `ok`/`FAIL` lines, then `octave_check: all N MAT-files ...` and exits 0, or exits 1.
fn octave_script(lab: &Path) -> String {
    let mut table = String::new();
    for stem in RUNS {
        let (rows, _cols) = csv_shape(&lab.join(format!("{stem}.csv")));
        // lab.md: the 1D model has 2 states, the 2D model 6; further CSV columns are inputs.
        let states = if stem.starts_with("exercise2") { 6 } else { 2 };
        let euler = stem.ends_with("_euler");
        let (t, x) = if euler {
            ([1, rows], [states, rows])
        } else {
            ([rows, 1], [rows, states])
        };
        table.push_str(&format!(
            "  {}, [{} {}], [{} {}], {};\n",
            octave_str(stem),
            t[0],
            t[1],
            x[0],
            x[1],
            if euler { "true" } else { "false" }
        ));
    }
    let dir = octave_str(&lab.to_string_lossy());
    format!(
        r#"% Generated by crates/quadsim/tests/interop.rs.
qs_dir = {dir};
qs_runs = {{
{table}}};
qs_fail = 0;
for qs_k = 1:rows(qs_runs)
  qs_name = qs_runs{{qs_k, 1}};
  qs_t_size = qs_runs{{qs_k, 2}};
  qs_x_size = qs_runs{{qs_k, 3}};
  qs_euler = qs_runs{{qs_k, 4}};
  clear t x u info;
  qs_msg = '';
  lastwarn('');
  try
    load(fullfile(qs_dir, [qs_name '.mat']));
  catch qs_err
    qs_msg = ['load failed: ' qs_err.message];
  end
  if isempty(qs_msg) && ~isempty(lastwarn())
    qs_msg = ['load warned: ' lastwarn()];
  end
  try
    if isempty(qs_msg) && ~(exist('t', 'var') && exist('x', 'var') && exist('info', 'var'))
      qs_msg = 'variables t, x, info not all loaded';
    end
    if isempty(qs_msg) && ~strcmp(class(t), 'double')
      qs_msg = ['class(t) is ' class(t)];
    end
    if isempty(qs_msg) && ~strcmp(class(x), 'double')
      qs_msg = ['class(x) is ' class(x)];
    end
    if isempty(qs_msg) && ~(isreal(t) && isreal(x))
      qs_msg = 't or x is complex';
    end
    if isempty(qs_msg) && ~isequal(size(t), qs_t_size)
      qs_msg = sprintf('size(t) is %s, expected %s', mat2str(size(t)), mat2str(qs_t_size));
    end
    if isempty(qs_msg) && ~isequal(size(x), qs_x_size)
      qs_msg = sprintf('size(x) is %s, expected %s', mat2str(size(x)), mat2str(qs_x_size));
    end
    if isempty(qs_msg)
      qs_csv = dlmread(fullfile(qs_dir, [qs_name '.csv']), ',', 1, 0);
      if qs_euler
        qs_x_rows = x.';
      else
        qs_x_rows = x;
      end
      qs_nx = columns(qs_x_rows);
      if rows(qs_csv) ~= numel(t) || columns(qs_csv) < 1 + qs_nx
        qs_msg = sprintf('the CSV reads as %s', mat2str(size(qs_csv)));
      elseif ~isequal(t(:), qs_csv(:, 1))
        qs_msg = 't differs from the CSV';
      elseif ~isequal(qs_x_rows, qs_csv(:, 2:1 + qs_nx))
        qs_msg = 'x differs from the CSV';
      elseif columns(qs_csv) > 1 + qs_nx
        % Inputs follow the states in the CSV; the .mat holds them as u, shaped like x.
        if ~exist('u', 'var')
          qs_msg = 'the CSV has input columns but u is missing';
        else
          if qs_euler
            qs_u_rows = u.';
          else
            qs_u_rows = u;
          end
          if ~strcmp(class(u), 'double') || ~isequal(qs_u_rows, qs_csv(:, 2 + qs_nx:end))
            qs_msg = 'u differs from the CSV';
          end
        end
      end
    end
    if isempty(qs_msg) && ~(isstruct(info) && isscalar(info) && isfield(info, 'vehicle') ...
                            && isstruct(info.vehicle) && isscalar(info.vehicle))
      qs_msg = 'info is not a 1x1 struct with a 1x1 struct info.vehicle';
    end
    % docs/mat-files.md: the fields in order, the same as quadsim run's, then the lab's two.
    qs_want = {{'name', 'description', 'model', 'vehicle', 'g_m_per_s2', 'method', 'controller', ...
               'modes', 'states', 'state_units', 'inputs', 'input_units', 'layout', 'exercise', 'mode'}};
    if isempty(qs_msg) && ~isequal(fieldnames(info)', qs_want)
      qs_msg = ['info has the fields ' strjoin(fieldnames(info)', ', ')];
    end
    % {{struct, its name, char fields, double scalar fields}}
    qs_fields = {{}};
    if isempty(qs_msg)
      qs_fields = {{info, 'info', {{'name', 'description', 'mode', 'model', 'layout'}}, {{'exercise', 'g_m_per_s2'}};
                   info.method, 'info.method', {{'name', 'key'}}, {{}};
                   info.controller, 'info.controller', {{'name', 'key'}}, {{}};
                   info.vehicle, 'info.vehicle', {{'name', 'source'}}, ...
                   {{'mass_kg', 'Ixx_kg_m2', 'Iyy_kg_m2', 'Izz_kg_m2', 'arm_m', 'kF_N_per_rad2_s2', ...
                     'kM_Nm_per_rad2_s2', 'motor_time_constant_s', 'omega_min_rad_s', 'omega_max_rad_s'}}}};
    end
    % The column names and units: cell arrays of strings, as many as the CSV's columns.
    for qs_f = {{'states', 'state_units', 'inputs', 'input_units'}}
      if isempty(qs_msg) && ~(iscellstr(info.(qs_f{{1}})) && rows(info.(qs_f{{1}})) == 1)
        qs_msg = ['info.' qs_f{{1}} ' is not a 1xn cell array of strings'];
      end
    end
    if isempty(qs_msg) && ~(numel(info.states) == qs_nx && numel(info.state_units) == qs_nx ...
                            && numel(info.inputs) == columns(qs_csv) - 1 - qs_nx ...
                            && numel(info.input_units) == numel(info.inputs))
      qs_msg = 'info.states/inputs do not name the CSV columns';
    end
    if isempty(qs_msg) && ~(isstruct(info.modes) && rows(info.modes) == 1)
      qs_msg = 'info.modes is not a 1xn struct array';
    end
    % The open-loop runs record the thrust F as u: ratio*m*g in each mode, m from info.vehicle
    % and the ratio from the lab's defaults (not from the file); a switch time's row belongs to
    % the mode that ends there.
    if isempty(qs_msg) && ~strcmp(info.mode, 'closed_loop')
      qs_ratio = struct('ascend', 1.2, 'hover', 1.0, 'descend', 0.8);
      if ~(isequal(info.inputs, {{'F'}}) && isequal(info.input_units, {{'N'}}) && exist('u', 'var'))
        qs_msg = 'an open-loop run does not record F [N] as u';
      end
      for qs_k = 1:numel(info.modes)
        if ~isempty(qs_msg)
          break;
        end
        qs_m = info.modes(qs_k);
        qs_F = qs_ratio.(qs_m.name) * (info.vehicle.mass_kg * 9.81);
        qs_sel = (t > qs_m.start_s | (t == qs_m.start_s & qs_k == 1)) & t <= qs_m.end_s;
        if ~(any(qs_sel(:)) && all(abs(u(qs_sel) - qs_F) <= 4 * eps(qs_F)) && qs_m.F_N == qs_F ...
             && qs_m.ratio == qs_ratio.(qs_m.name))
          qs_msg = sprintf('F in mode %s is not %.17g N', qs_m.name, qs_F);
        end
      end
    end
    for qs_i = 1:rows(qs_fields)
      for qs_f = qs_fields{{qs_i, 3}}
        if isempty(qs_msg) && ~(isfield(qs_fields{{qs_i, 1}}, qs_f{{1}}) ...
                                && ischar(qs_fields{{qs_i, 1}}.(qs_f{{1}})) ...
                                && rows(qs_fields{{qs_i, 1}}.(qs_f{{1}})) <= 1)
          qs_msg = [qs_fields{{qs_i, 2}} '.' qs_f{{1}} ' is not a char array'];
        end
      end
      for qs_f = qs_fields{{qs_i, 4}}
        if isempty(qs_msg) && ~(isfield(qs_fields{{qs_i, 1}}, qs_f{{1}}) ...
                                && strcmp(class(qs_fields{{qs_i, 1}}.(qs_f{{1}})), 'double') ...
                                && isscalar(qs_fields{{qs_i, 1}}.(qs_f{{1}})))
          qs_msg = [qs_fields{{qs_i, 2}} '.' qs_f{{1}} ' is not a double scalar'];
        end
      end
    end
    if isempty(qs_msg)
      if qs_euler
        qs_ok = ~isempty(strfind(info.method.name, 'Forward Euler')) && info.method.dt_s == 0.05 ...
                && strcmp(info.layout, 'time across the columns');
      else
        qs_ok = strcmp(info.method.name, 'ode45') && info.method.RelTol == 1e-3 ...
                && info.method.AbsTol == 1e-6 && isempty(info.method.MaxStep) ...
                && info.method.Refine == 4 && strcmp(info.layout, 'time down the rows');
      end
      if ~qs_ok
        qs_msg = ['unexpected info.method ''' info.method.name ''' or info.layout ''' info.layout ''''];
      end
    end
    if isempty(qs_msg) && ~isequal(info.vehicle.mass_kg, 0.03)
      qs_msg = sprintf('info.vehicle.mass_kg is %.17g, expected 0.03', info.vehicle.mass_kg);
    end
  catch qs_err
    % A partly read file can make the checks themselves fail.
    qs_msg = ['checking failed: ' qs_err.message];
  end
  if isempty(qs_msg)
    printf('ok    %s.mat: t %dx%d, x %dx%d double, equal to the CSV; info.method ''%s''\n', ...
           qs_name, size(t, 1), size(t, 2), size(x, 1), size(x, 2), info.method.name);
  else
    qs_fail = qs_fail + 1;
    printf('FAIL  %s.mat: %s\n', qs_name, qs_msg);
  end
end
if qs_fail > 0
  printf('octave_check: FAILED: %d of %d MAT-files (Octave %s)\n', qs_fail, rows(qs_runs), version());
  exit(1);
end
printf('octave_check: all %d MAT-files loaded (Octave %s)\n', rows(qs_runs), version());
exit(0);
"#
    )
}

#[test]
fn octave_loads_every_lab_mat_file_in_the_lab_shapes() {
    let Some(octave) = find_octave() else {
        // Even in CI: CI does not install Octave.
        println!("skipping: neither octave-cli nor octave is on PATH");
        return;
    };
    let root = TempDir::new("octave");
    let lab = run_lab(&root.0);
    let script = root.0.join("octave_check.m");
    fs::write(&script, octave_script(&lab)).expect("write octave_check.m");
    let mut cmd = Command::new(&octave);
    if octave.file_stem().is_some_and(|s| s == "octave") {
        cmd.arg("--no-gui");
    }
    let out = cmd
        .args(["--norc", "--quiet", "--no-window-system"])
        .arg(&script)
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("run {}: {e}", octave.display()));
    assert!(
        out.status.success(),
        "Octave ({}) could not load the lab's MAT-files as lab.md requires\n{}",
        octave.display(),
        show(&out)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert!(
        stdout.contains(&format!(
            "octave_check: all {} MAT-files loaded",
            RUNS.len()
        )),
        "the Octave check did not finish\n{}",
        show(&out)
    );
}

/// A `quadsim run` MAT-file (3D, closed loop) as scipy reads it: t rows×1, x rows×17,
/// u rows×4 (commanded motor speeds), and the `info` struct with its vehicle, controller (gains
/// per axis) and the column names as cell arrays of strings.
#[test]
fn scipy_reads_a_scenario_run() {
    if Command::new("python3")
        .args(["-c", "import scipy"])
        .output()
        .map(|o| !o.status.success())
        .unwrap_or(true)
    {
        assert!(!in_ci(), "CI must run this test: scipy is required in CI");
        println!("skipping: scipy not installed");
        return;
    }
    let root = TempDir::new("scenario");
    let example = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/geometric_waypoints_3d.toml");
    let out = root.0.join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args([
            "run",
            example.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    let script = r#"
import sys, numpy as np, scipy.io
m = scipy.io.loadmat(sys.argv[1])
t, x, u, p = m["t"], m["x"], m["u"], m["info"]
rows = t.shape[0]
assert t.shape == (rows, 1) and t.dtype == np.float64, t.shape
assert x.shape == (rows, 17) and x.dtype == np.float64, x.shape
assert u.shape == (rows, 4) and u.dtype == np.float64, u.shape
csv = np.loadtxt(sys.argv[2], delimiter=",", skiprows=1)
assert csv.shape == (rows, 1 + 17 + 4), csv.shape
assert np.array_equal(csv[:, 0], t[:, 0]) and np.array_equal(csv[:, 1:18], x) and np.array_equal(csv[:, 18:], u)
p = p[0, 0]
c = p["controller"][0, 0]
assert str(p["model"][0]) == "3D" and str(c["key"][0]) == "geometric", p
assert c["gains"][0, 0]["kp_pos_1_per_s2"].tolist() == [[6.5, 6.5, 15.0]], c["gains"]
v = p["vehicle"][0, 0]
assert float(v["mass_kg"][0, 0]) == 0.03 and float(v["omega_max_rad_s"][0, 0]) == 2500.0
names = [str(s[0]) for s in p["states"][0]]
assert p["states"].dtype == object and len(names) == 17 and names[:3] == ["x", "y", "z"], names
assert [str(s[0]) for s in p["inputs"][0]] == ["w1_cmd", "w2_cmd", "w3_cmd", "w4_cmd"], p["inputs"]
header = open(sys.argv[2]).readline().strip().split(",")
units = [str(s[0]) for s in p["state_units"][0]] + [str(s[0]) for s in p["input_units"][0]]
inputs = [str(s[0]) for s in p["inputs"][0]]
assert [f"{n} [{u}]" for n, u in zip(names + inputs, units)] == header[1:], header
assert str(p["layout"][0]) == "time down the rows" 
print("ok", rows, "rows")
"#;
    let o = Command::new("python3")
        .args([
            "-c",
            script,
            out.join("geometric_waypoints_3d.mat").to_str().unwrap(),
            out.join("geometric_waypoints_3d.csv").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("ok"));
}

/// A sweep's summary MAT-file (its matrix streamed column by column) as scipy reads it: the
/// CSV's numbers bit for bit (its comment lines, the provenance line and the trailer, skipped),
/// its header as `columns`, and the seed.
#[test]
fn scipy_reads_a_sweep_summary() {
    if let Err(why) = scipy_available() {
        assert!(!in_ci(), "CI must run this test: {why}");
        println!("skipping: {why}");
        return;
    }
    let root = TempDir::new("sweep-mat");
    let example =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/sweep_mass_tilt_3d.toml");
    let out = root.0.join("sweep");
    let o = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(["sweep", example.to_str().unwrap(), "--samples", "53"])
        .args(["--seed", "5", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    let script = r#"
import sys, numpy as np, scipy.io
m = scipy.io.loadmat(sys.argv[1])
s = m["summary"]
lines = open(sys.argv[2]).read().splitlines()
# The provenance line and the trailer are comments: skipped.
assert lines[0].startswith('# quadsim sweep v1: ') and lines[-1].startswith('# end: rows=53 '), (lines[0], lines[-1])
data = [l for l in lines if not l.startswith('#')]
header = data[0]
csv = np.loadtxt(data[1:], delimiter=",")
assert s.dtype == np.float64 and s.shape == csv.shape == (53, len(header.split(","))), (s.shape, csv.shape)
assert np.array_equal(s.view(np.uint64), csv.view(np.uint64)), "bits differ"
assert str(m["columns"][0]) == header, m["columns"]
assert m["seed"].shape == (1, 1) and m["seed"][0, 0] == 5.0
assert np.array_equal(s[:, 0], np.arange(53))
print("ok")
"#;
    let o = Command::new("python3")
        .args([
            "-c",
            script,
            out.join("sweep_mass_tilt_3d_summary.mat").to_str().unwrap(),
            out.join("sweep_mass_tilt_3d_summary.csv").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("ok"));
}

/// A scenario name outside Unicode's Basic Multilingual Plane (issue 10, item 9): the run's
/// MAT-file loads in scipy with its default arguments, and `info.name` is the name exactly
/// (an emoji, a BMP letter and ASCII, so each of the writer's text encodings is in the file).
#[test]
fn scipy_reads_a_name_outside_the_bmp_back_exactly() {
    if let Err(why) = scipy_available() {
        assert!(!in_ci(), "CI must run this test: {why}");
        println!("skipping: {why}");
        return;
    }
    let root = TempDir::new("emoji");
    let name = "🚁 hover ö 𝄞";
    let example =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/altitude_pid_1d.toml");
    let text = fs::read_to_string(&example).unwrap();
    let text = text.replace("name = \"altitude_pid_1d\"", &format!("name = \"{name}\""));
    assert!(text.contains(name), "the example's name line moved");
    // The figures (SVG only, to keep the test short) carry the name in their titles too.
    let text = format!("{text}\n[output]\nformats = [\"svg\"]\n");
    let scenario = root.0.join("emoji.toml");
    fs::write(&scenario, text).unwrap();
    let out = root.0.join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(["run", scenario.to_str().unwrap(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    let script = r#"
import sys, scipy.io
want = sys.argv[2]
m = scipy.io.loadmat(sys.argv[1])
got = str(m["info"][0, 0]["name"][0])
assert got == want, (got, want)
assert str(m["info"][0, 0]["model"][0]) == "1D", m["info"]
print("ok", ascii(got))
"#;
    let mat = out.join(format!("{name}.mat"));
    assert!(mat.is_file(), "no {}", mat.display());
    let o = Command::new("python3")
        .args(["-c", script])
        .arg(&mat)
        .arg(name)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("ok"));
    // Octave, where it is installed (CI does not install it): `load` gives the name's UTF-8
    // bytes exactly, with no warning.
    let Some(octave) = find_octave() else {
        println!("Octave part skipped: neither octave-cli nor octave is on PATH");
        return;
    };
    let bytes: Vec<String> = name.bytes().map(|b| b.to_string()).collect();
    let script = root.0.join("emoji_check.m");
    fs::write(
        &script,
        format!(
            "lastwarn('');\nload({});\nwant = [{}];\n\
             if ~isequal(double(info.name), want) || ~isempty(lastwarn())\n\
             printf('FAIL name bytes %s, warning \"%s\"\\n', mat2str(double(info.name)), lastwarn()); exit(1);\n\
             end\nprintf('ok\\n');\n",
            octave_str(&mat.to_string_lossy()),
            bytes.join(" ")
        ),
    )
    .unwrap();
    let o = Command::new(&octave)
        .args(["--norc", "--quiet", "--no-window-system"])
        .arg(&script)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&o.stdout).starts_with("ok"),
        "Octave: {}",
        show(&o)
    );
}

/// `quadsim lab` and `quadsim run` write one `info` struct (docs/mat-files.md): the same field
/// names in the same order (the lab adds `exercise` and `mode` at the end), the same vehicle,
/// method, controller and mode fields; read by scipy and, where installed, by Octave.
#[test]
fn lab_and_run_write_the_same_info_struct() {
    if let Err(why) = scipy_available() {
        assert!(!in_ci(), "CI must run this test: {why}");
        println!("skipping: {why}");
        return;
    }
    let root = TempDir::new("same-info");
    let lab = run_lab(&root.0);
    let out = root.0.join("run");
    // An open-loop 1D scenario with forward Euler, as the lab's exercise 3.
    let example =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/lab_1d_schedule.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(["run", example.to_str().unwrap(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    let run_mat = fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "mat"))
        .expect("quadsim run wrote a .mat");
    let script = r#"
import sys, scipy.io
lab = scipy.io.loadmat(sys.argv[1])["info"]
run = scipy.io.loadmat(sys.argv[2])["info"]
names = lambda s: list(s.dtype.names)
assert names(lab) == names(run) + ["exercise", "mode"], (names(lab), names(run))
for f in ("vehicle", "method", "controller"):
    assert names(lab[0, 0][f]) == names(run[0, 0][f]), (f, names(lab[0, 0][f]), names(run[0, 0][f]))
assert names(lab[0, 0]["modes"]) == names(run[0, 0]["modes"]) == ["name", "start_s", "end_s", "ratio", "F_N"]
print("ok", names(run))
"#;
    let o = Command::new("python3")
        .args(["-c", script])
        .arg(lab.join("exercise3_euler.mat"))
        .arg(&run_mat)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", show(&o));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("ok"));
    let Some(octave) = find_octave() else {
        println!("Octave part skipped: neither octave-cli nor octave is on PATH");
        return;
    };
    let script = root.0.join("same_info.m");
    fs::write(
        &script,
        format!(
            "a = load({}); b = load({});\n\
             fa = fieldnames(a.info)'; fb = fieldnames(b.info)';\n\
             ok = isequal(fa, [fb, {{'exercise', 'mode'}}]);\n\
             for f = {{'vehicle', 'method', 'controller', 'modes'}}\n\
               ok = ok && isequal(fieldnames(a.info.(f{{1}})), fieldnames(b.info.(f{{1}})));\n\
             end\n\
             ok = ok && iscellstr(a.info.states) && iscellstr(b.info.states) && isequal(a.info.states, b.info.states);\n\
             if ok, printf('ok\\n'); else printf('FAIL %s | %s\\n', strjoin(fa, ','), strjoin(fb, ',')); end\n",
            octave_str(&lab.join("exercise3_euler.mat").to_string_lossy()),
            octave_str(&run_mat.to_string_lossy())
        ),
    )
    .unwrap();
    let o = Command::new(&octave)
        .args(["--norc", "--quiet", "--no-window-system"])
        .arg(&script)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&o.stdout).starts_with("ok"),
        "Octave: {}",
        show(&o)
    );
}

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
    % {{struct, its name, char fields, double scalar fields}}
    qs_fields = {{}};
    if isempty(qs_msg)
      qs_fields = {{info, 'info', {{'mode', 'model', 'method', 'states'}}, {{'exercise', 'g_m_per_s2'}};
                   info.vehicle, 'info.vehicle', {{'name', 'source'}}, ...
                   {{'mass_kg', 'Ixx_kg_m2', 'arm_m', 'kF_N_per_rad2_s2', 'kM_Nm_per_rad2_s2'}}}};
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
        qs_ok = ~isempty(strfind(info.method, 'Forward Euler'));
      else
        qs_ok = strcmp(info.method, 'ode45');
      end
      if ~qs_ok
        qs_msg = ['unexpected info.method ''' info.method ''''];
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
           qs_name, size(t, 1), size(t, 2), size(x, 1), size(x, 2), info.method);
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
/// u rows×4 (commanded motor speeds), and the `params` struct with its vehicle.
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
t, x, u, p = m["t"], m["x"], m["u"], m["params"]
rows = t.shape[0]
assert t.shape == (rows, 1) and t.dtype == np.float64, t.shape
assert x.shape == (rows, 17) and x.dtype == np.float64, x.shape
assert u.shape == (rows, 4) and u.dtype == np.float64, u.shape
csv = np.loadtxt(sys.argv[2], delimiter=",", skiprows=1)
assert csv.shape == (rows, 1 + 17 + 4), csv.shape
assert np.array_equal(csv[:, 0], t[:, 0]) and np.array_equal(csv[:, 1:18], x) and np.array_equal(csv[:, 18:], u)
p = p[0, 0]
assert str(p["model"][0]) == "3D" and str(p["controller"][0]) == "geometric", p
v = p["vehicle"][0, 0]
assert float(v["mass_kg"][0, 0]) == 0.03 and float(v["omega_max_rad_s"][0, 0]) == 2500.0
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
/// MAT-file loads in scipy with its default arguments, and `params.name` is the name exactly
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
got = str(m["params"][0, 0]["name"][0])
assert got == want, (got, want)
assert str(m["params"][0, 0]["model"][0]) == "1D", m["params"]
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
             if ~isequal(double(params.name), want) || ~isempty(lastwarn())\n\
             printf('FAIL name bytes %s, warning \"%s\"\\n', mat2str(double(params.name)), lastwarn()); exit(1);\n\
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

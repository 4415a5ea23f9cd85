//! `quadsim sweep` at its limits: grid products that overflow, integer keys, samples that
//! fail (and say why), flag values out of range (usage errors, exit 2), and `[sweep]` errors
//! that carry the line of the key at fault (issue 10, items 5, 8, 10 and 11).

mod common;

use std::fs;
use std::path::Path;

use common::{quadsim, stderr, TempDir};

/// A 1D scenario with sixteen numeric keys given in the file (so that each can be varied).
const BASE: &str = r#"
[model]
kind = "1d"

[vehicle]
mass = 0.03

[initial]
position = [0.0, 0.0, 0.0]
velocity = [0.0, 0.0, 0.0]
attitude_deg = [0.0, 0.0, 0.0]
body_rates = [0.0, 0.0, 0.0]

[solver]
method = "rk4"
dt = 0.01

[controller]
kind = "altitude"

[controller.altitude]
kp = 4.0
ki = 0.1
kd = 3.0

[mission]
waypoints = [{ position = [0.0, 0.0, 1.0], hold = 2.0 }]
"#;

const KEYS: [&str; 16] = [
    "vehicle.mass",
    "initial.position[0]",
    "initial.position[1]",
    "initial.position[2]",
    "initial.velocity[0]",
    "initial.velocity[1]",
    "initial.velocity[2]",
    "initial.attitude_deg[0]",
    "initial.attitude_deg[1]",
    "initial.attitude_deg[2]",
    "initial.body_rates[0]",
    "initial.body_rates[1]",
    "initial.body_rates[2]",
    "controller.altitude.kp",
    "controller.altitude.ki",
    "controller.altitude.kd",
];

/// Writes `BASE` (with `base_edit` applied) and `sweep` as `name`; returns its path.
fn write_with(dir: &TempDir, name: &str, base: &str, sweep: &str) -> String {
    let p = dir.0.join(name);
    fs::write(&p, format!("{base}\n{sweep}")).unwrap();
    p.to_str().unwrap().to_string()
}

fn write(dir: &TempDir, name: &str, sweep: &str) -> String {
    write_with(dir, name, BASE, sweep)
}

/// The 1-based line of the first line of `file` that contains `needle` at or after line `from`.
fn line_of(file: &str, needle: &str, from: usize) -> usize {
    let text = fs::read_to_string(file).unwrap();
    text.lines()
        .enumerate()
        .skip(from.saturating_sub(1))
        .find(|(_, l)| l.contains(needle))
        .map(|(i, _)| i + 1)
        .unwrap_or_else(|| panic!("{needle} not in {file}"))
}

/// Every file under `dir` (names).
fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// The data rows of a summary CSV (comment lines skipped, header dropped).
fn rows(path: &Path) -> Vec<Vec<f64>> {
    let text = fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

fn grid(values: usize) -> String {
    let v: Vec<String> = (0..values).map(|k| format!("{}.0", k)).collect();
    format!("[{}]", v.join(", "))
}

/// Item 5: 16 keys × 16-value grids (2^64 points: the product wrapped to 0 and sample i took
/// grid point i mod 0, a panic) and a product that wraps to a non-zero number (silently wrong
/// combinations) are refused at load, naming the keys; a product above 10^9 (the most samples a
/// sweep runs) too.
#[test]
fn grid_products_that_overflow_or_exceed_the_sample_bound_are_refused() {
    let tmp = TempDir::new("limits-grid");
    let sweep_of = |sizes: &[usize]| -> String {
        let mut s = String::from("[sweep]\nsamples = 4\n");
        for (k, n) in sizes.iter().enumerate() {
            s += &format!(
                "[[sweep.vary]]\nkey = \"{}\"\ngrid = {}\n",
                KEYS[k],
                grid(*n)
            );
        }
        s
    };
    let cases: [(&str, Vec<usize>); 3] = [
        ("wraps-to-zero", vec![16; 16]),
        // 2^56 · 257 = 2^64 + 2^56: wraps to 2^56.
        (
            "wraps-to-non-zero",
            vec![256, 256, 256, 256, 256, 256, 256, 257],
        ),
        ("above-the-bound", vec![1000, 1000, 1001]),
    ];
    for (name, sizes) in cases {
        let f = write(&tmp, &format!("{name}.toml"), &sweep_of(&sizes));
        let out = tmp.0.join(name);
        let o = quadsim(&["sweep", &f, "--out", out.to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{name}: one line: {e}");
        assert!(e.contains("grid"), "{name}: {e}");
        for k in &KEYS[..sizes.len()] {
            assert!(e.contains(k), "{name}: names {k}: {e}");
        }
        assert!(!e.contains("panicked"), "{name}: {e}");
        assert!(
            files(&out).is_empty(),
            "{name}: nothing written: {:?}",
            files(&out)
        );
    }
    // A product within the bound still runs (and enumerates its points in order).
    let f = write(&tmp, "fine.toml", &sweep_of(&[2, 2, 2]));
    let out = tmp.0.join("fine");
    let o = quadsim(&[
        "sweep",
        &f,
        "--samples",
        "8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = rows(&out.join("fine_summary.csv"));
    let points: Vec<[f64; 3]> = r.iter().map(|r| [r[1], r[2], r[3]]).collect();
    assert_eq!(points[5], [1.0, 0.0, 1.0]);
    assert_eq!(points.len(), 8);
}

/// Item 8: an integer key (`solver.refine`) varied by a grid of whole numbers gets integers
/// (it used to get floats the scenario refused: every sample "crashed" with NaN metrics);
/// uniform or normal draws, or a fraction in a grid, on an integer key are refused at load with
/// the key and its line. A float key written as an integer (`rate_hz = 100`) still takes draws.
#[test]
fn integer_keys_stay_integers() {
    let tmp = TempDir::new("limits-int");
    let base = BASE.replace(
        "method = \"rk4\"\ndt = 0.01",
        "method = \"ode45\"\nrefine = 4",
    );
    let f = write_with(
        &tmp,
        "refine.toml",
        &base,
        "[sweep]\nsamples = 3\n[[sweep.vary]]\nkey = \"solver.refine\"\ngrid = [1, 2, 4]\n",
    );
    let out = tmp.0.join("refine");
    let o = quadsim(&["sweep", &f, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = rows(&out.join("refine_summary.csv"));
    assert_eq!(r.iter().map(|r| r[1]).collect::<Vec<_>>(), [1.0, 2.0, 4.0]);
    for row in &r {
        assert_eq!(row[7], 0.0, "not crashed: {row:?}");
        assert!(row[2..7].iter().all(|v| v.is_finite()), "{row:?}");
    }
    assert!(!stderr(&o).contains("failed"), "{}", stderr(&o));
    for (name, dist, needle) in [
        ("uniform", "uniform = [1.0, 8.0]", "uniform = "),
        (
            "normal",
            "normal = { mean = 4.0, sd = 1.0, low = 1.0, high = 8.0 }",
            "normal = ",
        ),
        ("fraction", "grid = [1.0, 2.5]", "grid = "),
    ] {
        let f = write_with(
            &tmp,
            &format!("{name}.toml"),
            &base,
            &format!("[sweep]\n[[sweep.vary]]\nkey = \"solver.refine\"\n{dist}\n"),
        );
        let line = line_of(&f, needle, line_of(&f, "[[sweep.vary]]", 1));
        let o = quadsim(&["sweep", &f, "--out", tmp.0.join("o").to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {e}");
        assert!(
            e.contains(&format!("{f}:{line}: solver.refine:")) && e.contains("whole"),
            "{name}: line {line}: {e}"
        );
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    }
    // A float key written as an integer takes fractional draws.
    let base = BASE.replace(
        "kind = \"altitude\"\n",
        "kind = \"altitude\"\nrate_hz = 100\n",
    );
    let f = write_with(
        &tmp,
        "rate.toml",
        &base,
        "[sweep]\nsamples = 4\n[[sweep.vary]]\nkey = \"controller.rate_hz\"\nuniform = [80.0, 120.0]\n",
    );
    let out = tmp.0.join("rate");
    let o = quadsim(&["sweep", &f, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = rows(&out.join("rate_summary.csv"));
    assert!(
        r.iter().all(|r| r[1].fract() != 0.0 && r[7] == 0.0),
        "{r:?}"
    );
}

/// Item 8: samples that fail (a mass range reaching below zero) are no longer silent: stderr
/// says how many failed and why (the first distinct reasons, each with its sample number); the
/// summary keeps its columns, a failed sample's metrics NaN and crashed = 1.
#[test]
fn failed_samples_say_why() {
    let tmp = TempDir::new("limits-fail");
    let f = write(
        &tmp,
        "neg.toml",
        "[sweep]\nsamples = 40\nseed = 2\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniform = [-0.03, 0.03]\n",
    );
    let out = tmp.0.join("out");
    let o = quadsim(&["sweep", &f, "--out", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    let r = rows(&out.join("neg_summary.csv"));
    assert_eq!(r.len(), 40);
    assert!(r.iter().all(|r| r.len() == 8));
    let failed: Vec<usize> = r
        .iter()
        .filter(|r| r[1] <= 0.0)
        .map(|r| r[0] as usize)
        .collect();
    assert!(failed.len() >= 5 && failed.len() < 40, "{failed:?}");
    for row in r.iter().filter(|r| r[1] <= 0.0) {
        assert!(
            row[2..7].iter().all(|v| v.is_nan()) && row[7] == 1.0,
            "{row:?}"
        );
    }
    let first = failed[0];
    assert!(
        e.contains(&format!("{} of 40 samples failed", failed.len())),
        "count: {e}"
    );
    assert!(
        e.contains(&format!("sample {first}: ")) && e.contains("vehicle.mass"),
        "first reason with its sample number: {e}"
    );
    // A few distinct reasons, not one line per failed sample.
    assert!(e.matches("sample ").count() <= 4, "{e}");
}

/// Items 10 and 11: --samples above 10^9 or 0, --jobs 0 or above 1024, and a bad --shard are
/// usage errors (exit 2, like clap's own), and --samples 2^63 with --shard 2/2 does not
/// overflow into "13835058055282163712 samples".
#[test]
fn out_of_range_flags_are_usage_errors() {
    let tmp = TempDir::new("limits-flags");
    let f = write(
        &tmp,
        "s.toml",
        "[sweep]\nsamples = 4\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniform = [0.025, 0.035]\n",
    );
    let out = tmp.0.join("out");
    let o = out.to_str().unwrap();
    for (args, needle) in [
        (vec!["--samples", "1000000000000"], "--samples"),
        (vec!["--samples", "1000000001"], "--samples"),
        (vec!["--samples", "0"], "--samples"),
        (
            vec!["--samples", "9223372036854775808", "--shard", "2/2"],
            "--samples",
        ),
        (vec!["--jobs", "0"], "--jobs"),
        (vec!["--jobs", "100000"], "--jobs"),
        (vec!["--shard", "5/4"], "--shard"),
        (vec!["--shard", "0/4"], "--shard"),
        (vec!["--shard", "1/0"], "--shard"),
        (vec!["--shard", "x"], "--shard"),
        (vec!["--shard", "1/2000000000"], "--shard"),
    ] {
        let mut a = vec!["sweep", f.as_str(), "--out", o];
        a.extend(&args);
        let r = quadsim(&a);
        let e = stderr(&r);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(needle), "{args:?}: {e}");
        assert!(!e.contains("13835058055282163712"), "{e}");
        assert!(files(&out).is_empty(), "{args:?}: {:?}", files(&out));
    }
    // A summary too large for its MAT-file is refused before any sample flies (it failed at
    // the end, after all of them), with the way out.
    let r = quadsim(&["sweep", &f, "--samples", "100000000", "--out", o]);
    let e = stderr(&r);
    assert_eq!(r.status.code(), Some(1), "{e}");
    assert!(e.contains("MAT-file") && e.contains("--shard"), "{e}");
    assert!(files(&out).is_empty(), "{:?}", files(&out));
    // The bounds themselves are accepted (1 sample; 1024 jobs).
    let r = quadsim(&["sweep", &f, "--samples", "1", "--jobs", "1024", "--out", o]);
    assert!(r.status.success(), "{}", stderr(&r));
}

/// Item 11: errors about the [sweep] table carry the line of the key at fault.
#[test]
fn sweep_table_errors_carry_the_line() {
    let tmp = TempDir::new("limits-lines");
    let cases = [
        // (sweep table, the text on the line at fault, after the line of this text, needle)
        (
            "[sweep]\n[[sweep.vary]]\nkey = \"vehicle.masss\"\nuniform = [0.02, 0.03]\n",
            "key = \"vehicle.masss\"",
            "vehicle.masss",
        ),
        (
            "[sweep]\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniform = [0.02, 0.03]\n[[sweep.vary]]\nkey = \"model.kind\"\nuniform = [0.0, 1.0]\n",
            "key = \"model.kind\"",
            "not a number",
        ),
        (
            "[sweep]\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniform = [0.03, 0.02]\n",
            "uniform = [0.03",
            "uniform",
        ),
        (
            "[sweep]\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nnormal = { mean = 0.03, sd = -1.0 }\n",
            "normal = {",
            "normal",
        ),
        (
            "[sweep]\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniform = [0.02, 0.03]\ngrid = [0.03]\n",
            "key = \"vehicle.mass\"",
            "exactly one",
        ),
        ("[sweep]\nsamples = 0\n[[sweep.vary]]\nkey = \"vehicle.mass\"\ngrid = [0.03]\n", "samples = 0", "samples"),
        (
            "[sweep]\nsamples = 2000000000\n[[sweep.vary]]\nkey = \"vehicle.mass\"\ngrid = [0.03]\n",
            "samples = 2000000000",
            "samples",
        ),
        (
            "[sweep]\nsamples = -3\n[[sweep.vary]]\nkey = \"vehicle.mass\"\ngrid = [0.03]\n",
            "samples = -3",
            "samples",
        ),
        (
            "[sweep]\nseeds = 3\n[[sweep.vary]]\nkey = \"vehicle.mass\"\ngrid = [0.03]\n",
            "seeds = 3",
            "seeds",
        ),
        (
            "[sweep]\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniformm = [0.02, 0.03]\n",
            "uniformm",
            "uniformm",
        ),
        ("[sweep]\n", "[sweep]", "nothing to vary"),
        (
            "[sweep]\n[[sweep.vary]]\nkey = \"vehicle.mass\"\ngrid = [0.03]\n[[sweep.vary]]\nkey = \"controller.altitude.kp\"\ngrid = [4.0]\n[[sweep.vary]]\nkey = 'vehicle.mass'\nuniform = [0.02, 0.03]\n",
            "key = 'vehicle.mass'",
            "varied twice (first at line",
        ),
    ];
    for (k, (sweep, at, needle)) in cases.iter().enumerate() {
        let f = write(&tmp, &format!("l{k}.toml"), sweep);
        let line = line_of(&f, at, line_of(&f, "[sweep]", 1));
        let o = quadsim(&["sweep", &f, "--out", tmp.0.join("o").to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{sweep}: {e}");
        assert!(
            e.contains(&format!("{f}:{line}:")) && e.contains(needle),
            "{sweep}: line {line}, {needle}: {e}"
        );
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    }
}

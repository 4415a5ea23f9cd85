//! `quadsim sweep` of flights with wind, sensors and an estimator: each sample gets its own
//! seed (`quadsim::noise::sample_seed(scenario seed ^ sweep seed, i)`), the estimation error's
//! and the wind's columns hold what their definitions give (recomputed here from the library's
//! flight of the same sample), results do not depend on --jobs or shards, and ideal sweeps keep
//! their columns.

mod common;

use std::fs;
use std::path::{Path, PathBuf};

use common::{quadsim, TempDir};

/// A short hover in Dryden turbulence (a mean wind convects it) on the EKF's estimate, IMU at
/// 500 Hz and mocap at 100 Hz; `HOLD` and `SWEEP` are filled in.
const BASE: &str = r#"
seed = 5

[model]
kind = "3d"
motor_dynamics = true
drag = [0.01, 0.01, 0.02]

[vehicle]
preset = "crazyflie"
mass = 0.03

[initial]
position = [0.0, 0.0, 1.0]

[solver]
method = "rk4"
dt = 0.002

[controller]
kind = "geometric"
rate_hz = 500

[mission]
waypoints = [{ position = [0.0, 0.0, 1.0], hold = HOLD }]

[wind]
constant = [1.0, 0.0, 0.0]

[wind.dryden]
altitude = 1.0
w20 = 15.43

[sensors.imu]
rate_hz = 500

[sensors.mocap]
rate_hz = 100

[estimator]
kind = "ekf"
feedback = "estimate"
"#;

/// The metric columns of a summary without wind or estimator (docs/sweeps.md).
const PLAIN: &str =
    "final_error [m],rms_error [m],max_tilt [deg],saturation_time [s],settling_time [s],crashed";

/// With both (docs/sweeps.md).
const FULL: &str = "final_error [m],rms_error [m],max_tilt [deg],saturation_time [s],settling_time [s],est_rms_error [m],est_max_error [m],wind_rms [m/s],wind_max [m/s],crashed";

fn scenario(hold: f64, sweep: &str) -> String {
    format!("{}\n{sweep}", BASE.replace("HOLD", &format!("{hold:?}")))
}

fn write(dir: &TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.0.join(name);
    fs::write(&p, text).unwrap();
    p
}

/// Runs `quadsim sweep FILE --out OUT ARGS…`, which must succeed.
fn sweep(file: &Path, out: &Path, args: &[&str]) {
    let mut a = vec![
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend(args);
    let o = quadsim(&a);
    assert!(
        o.status.success(),
        "{a:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The header and the rows (as text fields) of a summary.
fn read(path: &Path) -> (String, Vec<Vec<String>>) {
    let text = fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn column(header: &str, name: &str) -> usize {
    header
        .split(',')
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {header}"))
}

/// The summary's values: each must read back to a number (the CLI prints shortest round-trip
/// text, so this is the f64 it computed, bit for bit).
fn num(s: &str) -> f64 {
    s.parse().unwrap_or_else(|_| panic!("not a number: {s}"))
}

#[test]
fn new_metrics_equal_their_definitions_on_the_same_samples_flight() {
    let tmp = TempDir::new("sweepfid-metrics");
    let text = scenario(
        1.0,
        "[sweep]\nsamples = 3\nseed = 3\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniform = [0.027, 0.033]\n",
    );
    let file = write(&tmp, "mc.toml", &text);
    let out = tmp.0.join("out");
    sweep(&file, &out, &["--jobs", "1"]);
    let (header, rows) = read(&out.join("mc_summary.csv"));
    assert_eq!(header, format!("sample,vehicle.mass,{FULL}"));
    let col = |n| column(&header, n);
    for (i, row) in rows.iter().enumerate() {
        // The same sample, independently: its mass as the summary prints it (round-trip
        // exact), its seed derived as docs/sweeps.md says: sample_seed(5 ^ 3, i).
        let mass = num(&row[1]);
        let t = text.replace("mass = 0.03\n", &format!("mass = {mass:?}\n"));
        assert_ne!(t, text);
        let mut s = quadsim::scenario::parse(&t, Path::new("mc.toml")).unwrap();
        s.fidelity.seed = quadsim::noise::sample_seed(5 ^ 3, i as u64);
        let tr = s.simulate().unwrap();
        // The estimate: positions in columns 0..3; the truth: the trajectory's row at the same
        // time (the estimate is taken at controller ticks, which are row times: found exactly).
        let est = tr.stream("estimate").unwrap();
        assert!(est.t.len() >= 400, "{} estimates", est.t.len());
        let mut errors = Vec::new();
        for (j, &te) in est.t.iter().enumerate() {
            let k =
                tr.t.iter()
                    .position(|&t| t == te)
                    .expect("a row at the estimate's time");
            let (p, e) = (tr.row(k), est.row(j));
            errors.push(
                ((e[0] - p[0]).powi(2) + (e[1] - p[1]).powi(2) + (e[2] - p[2]).powi(2)).sqrt(),
            );
        }
        let rms = (errors.iter().map(|d| d * d).sum::<f64>() / errors.len() as f64).sqrt();
        let max = errors.iter().cloned().fold(0.0, f64::max);
        let wind = tr.stream("wind").unwrap();
        let speeds: Vec<f64> = (0..wind.t.len())
            .map(|j| {
                let w = wind.row(j);
                (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt()
            })
            .collect();
        let w_rms = (speeds.iter().map(|v| v * v).sum::<f64>() / speeds.len() as f64).sqrt();
        let w_max = speeds.iter().cloned().fold(0.0, f64::max);
        // Tolerance: the flight is the same bits (same scenario, same seed); the two
        // computations differ only in rounding: a sum of N ≤ 501 non-negative terms carries a
        // relative error below N·2⁻⁵³ ≈ 6e-14, a square root of a square one ulp: 1e-12
        // relative bounds both with room, and catches any other definition (a mean of |e|
        // instead of an RMS differs by percents).
        for (name, want) in [
            ("est_rms_error [m]", rms),
            ("est_max_error [m]", max),
            ("wind_rms [m/s]", w_rms),
            ("wind_max [m/s]", w_max),
        ] {
            let got = num(&row[col(name)]);
            assert!(
                (got - want).abs() <= 1e-12 * want.abs() && want > 0.0,
                "sample {i}: {name} {got}, recomputed {want}"
            );
        }
        // The standard metrics are the same flight's: its final error from the last row.
        let last = tr.row(tr.len() - 1);
        let fe = (last[0].powi(2) + last[1].powi(2) + (last[2] - 1.0).powi(2)).sqrt();
        let got = num(&row[col("final_error [m]")]);
        assert!(
            (got - fe).abs() <= 1e-12 * fe,
            "sample {i}: final error {got}, {fe}"
        );
    }
}

/// 130 samples: more than the 64 of a group, so that --jobs 2 runs two threads and a shard
/// boundary (65) falls inside a group.
const MANY: &str =
    "[sweep]\nsamples = 130\nseed = 9\n[[sweep.vary]]\nkey = \"vehicle.mass\"\ngrid = [0.03]\n";

#[test]
fn draws_differ_per_sample_and_not_with_jobs_or_shards() {
    let tmp = TempDir::new("sweepfid-jobs");
    let file = write(&tmp, "mc.toml", &scenario(0.1, MANY));
    let a = tmp.0.join("a");
    let b = tmp.0.join("b");
    let s = tmp.0.join("s");
    sweep(&file, &a, &["--jobs", "1"]);
    sweep(&file, &b, &["--jobs", "2"]);
    let sa = fs::read(a.join("mc_summary.csv")).unwrap();
    assert_eq!(sa, fs::read(b.join("mc_summary.csv")).unwrap());
    assert_eq!(
        fs::read(a.join("mc_summary.mat")).unwrap(),
        fs::read(b.join("mc_summary.mat")).unwrap()
    );
    // Shards, merged: the unsharded summary, byte for byte, with the new columns.
    sweep(&file, &s, &["--shard", "1/2"]);
    sweep(&file, &s, &["--shard", "2/2"]);
    let merged = s.join("merged.csv");
    let o = quadsim(&[
        "sweep",
        "merge",
        merged.to_str().unwrap(),
        s.join("mc_summary.shard1of2.csv").to_str().unwrap(),
        s.join("mc_summary.shard2of2.csv").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(fs::read(&merged).unwrap(), sa);
    // A partial summary of its first 64 rows (as an interrupted run leaves it: `partial=64`,
    // its own trailer), resumed: the tally of the resumed rows reads the new columns too, so the
    // summary, its MAT-file and its figure are the uninterrupted run's, byte for byte.
    let r = tmp.0.join("r");
    fs::create_dir_all(&r).unwrap();
    let text = String::from_utf8(sa.clone()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut partial = format!("{} partial=64\n", lines[0]);
    for l in &lines[1..66] {
        partial += l;
        partial.push('\n');
    }
    let sum = quadsim_cli::sweep::summary::fnv1a64(partial.as_bytes());
    partial += &format!("# end: rows=64 checksum=fnv1a64:{sum:016x}\n");
    fs::write(r.join("mc_summary.partial.csv"), partial).unwrap();
    sweep(&file, &r, &["--resume"]);
    assert!(!r.join("mc_summary.partial.csv").exists());
    for f in ["mc_summary.csv", "mc_summary.mat", "mc_summary_metrics.png"] {
        assert!(
            fs::read(r.join(f)).unwrap() == fs::read(a.join(f)).unwrap(),
            "{f} of the resumed run differs"
        );
    }
    // Every sample is the same scenario (a one-point grid): only its seed tells them apart, so
    // equal seeds would give equal rows. Distinct draws of continuous noise coincide with
    // probability 0: every sample's wind and estimation error differ from every other's.
    let (header, rows) = read(&a.join("mc_summary.csv"));
    assert_eq!(header, format!("sample,vehicle.mass,{FULL}"));
    for name in ["wind_rms [m/s]", "est_rms_error [m]"] {
        let c = column(&header, name);
        let mut v: Vec<f64> = rows.iter().map(|r| num(&r[c])).collect();
        assert!(v.iter().all(|x| x.is_finite() && *x > 0.0), "{name}: {v:?}");
        v.sort_by(f64::total_cmp);
        assert!(
            v.windows(2).all(|w| w[0] < w[1]),
            "{name}: two samples drew alike"
        );
    }
}

#[test]
fn columns_follow_the_scenarios_features_and_ideal_sweeps_keep_theirs() {
    let tmp = TempDir::new("sweepfid-columns");
    let sweep_table =
        "[sweep]\nsamples = 2\nseed = 1\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniform = [0.027, 0.033]\n";
    let full = scenario(0.1, sweep_table);
    // Cut the estimator and sensors, the wind, or both, out of the scenario.
    let (head, tail) = full.split_once("[wind]").unwrap();
    let (_, after_wind) = tail.split_once("[sensors.imu]").unwrap();
    let no_wind = format!("{head}[sensors.imu]{after_wind}");
    let (before_est, _) = full.split_once("[sensors.imu]").unwrap();
    let no_est = format!("{before_est}{sweep_table}");
    let (ideal, _) = no_wind.split_once("[sensors.imu]").unwrap();
    let ideal = format!("{ideal}{sweep_table}");
    let est = "est_rms_error [m],est_max_error [m],";
    let wind = "wind_rms [m/s],wind_max [m/s],";
    let cut = |with: &str| PLAIN.replace("crashed", &format!("{with}crashed"));
    for (name, text, metrics) in [
        ("ideal", ideal, PLAIN.to_string()),
        ("wind", no_est, cut(wind)),
        ("est", no_wind, cut(est)),
        ("full", full, FULL.to_string()),
    ] {
        let file = write(&tmp, &format!("{name}.toml"), &text);
        let out = tmp.0.join(name);
        sweep(&file, &out, &[]);
        let (header, rows) = read(&out.join(format!("{name}_summary.csv")));
        assert_eq!(header, format!("sample,vehicle.mass,{metrics}"), "{name}");
        assert_eq!(rows.len(), 2);
        assert!(rows.iter().all(|r| r.len() == header.split(',').count()));
    }
}

#[test]
fn the_worked_example_is_a_sweep_with_the_new_columns() {
    let tmp = TempDir::new("sweepfid-example");
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/monte_carlo_dryden_ekf.toml");
    let out = tmp.0.join("out");
    sweep(&file, &out, &["--samples", "2", "--jobs", "1"]);
    let (header, rows) = read(&out.join("monte_carlo_dryden_ekf_summary.csv"));
    assert_eq!(
        header,
        format!("sample,wind.dryden.w20,vehicle.mass,{FULL}")
    );
    assert_eq!(rows.len(), 2);
    // Its figure has a histogram per numeric metric, the new ones included (titled with the
    // sample count, or that all samples are equal, as a saturation time of 0 s may be).
    let svg = fs::read_to_string(out.join("monte_carlo_dryden_ekf_summary_metrics.svg")).unwrap();
    for name in FULL.split(',').filter(|n| *n != "crashed") {
        assert!(
            svg.contains(&format!("{name}: 2 samples"))
                || svg.contains(&format!("{name}: all 2 samples equal")),
            "{name} in the figure"
        );
    }
}

//! `quadsim sweep`: results are the same whatever the thread count, values follow their
//! distributions and grids, trajectories are kept on request, and bad sweeps are clear errors.

mod common;

use std::fs;

use common::{quadsim, TempDir};

const BASE: &str = r#"
[model]
kind = "1d"

[vehicle]
mass = 0.03

[initial]
position = [0.0, 0.0, 0.0]

[solver]
method = "rk4"
dt = 0.01

[controller]
kind = "altitude"

[controller.altitude]
kp = 4.0

[mission]
waypoints = [{ position = [0.0, 0.0, 1.0], hold = 2.0 }]
"#;

fn write(dir: &TempDir, name: &str, sweep: &str) -> String {
    let p = dir.0.join(name);
    fs::write(&p, format!("{BASE}\n{sweep}")).unwrap();
    p.to_str().unwrap().to_string()
}

fn summary(dir: &std::path::Path, stem: &str) -> Vec<Vec<f64>> {
    let text = fs::read_to_string(dir.join(format!("{stem}_summary.csv"))).unwrap();
    // Comment lines (the provenance line, the trailer) are not rows.
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let tmp = TempDir::new("sweep-jobs");
    let f = write(
        &tmp,
        "s.toml",
        "[sweep]\nsamples = 300\nseed = 3\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniform = [0.025, 0.035]\n[[sweep.vary]]\nkey = \"controller.altitude.kp\"\nnormal = { mean = 4.0, sd = 1.0, low = 1.0, high = 8.0 }\n",
    );
    let mut outputs = Vec::new();
    for jobs in ["1", "2"] {
        let out = tmp.0.join(format!("out{jobs}"));
        let o = quadsim(&["sweep", &f, "--jobs", jobs, "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        outputs.push(fs::read(out.join("s_summary.csv")).unwrap());
    }
    assert_eq!(
        outputs[0], outputs[1],
        "byte-identical summaries for --jobs 1 and 2"
    );
    let rows = summary(&tmp.0.join("out1"), "s");
    assert_eq!(rows.len(), 300);
    // Sample numbers in order; masses in bounds with the uniform mean; gains in bounds.
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r[0], i as f64);
        assert!((0.025..=0.035).contains(&r[1]));
        assert!((1.0..=8.0).contains(&r[2]));
        assert_eq!(r[8], 0.0, "no crash");
    }
    let mean = rows.iter().map(|r| r[1]).sum::<f64>() / 300.0;
    let sd_of_mean = 0.01 / 12f64.sqrt() / 300f64.sqrt();
    assert!((mean - 0.03).abs() < 4.0 * sd_of_mean, "mean mass {mean}");
    // A different seed draws different values; the same seed the same.
    let out3 = tmp.0.join("out3");
    let o = quadsim(&["sweep", &f, "--seed", "4", "--out", out3.to_str().unwrap()]);
    assert!(o.status.success());
    assert_ne!(fs::read(out3.join("s_summary.csv")).unwrap(), outputs[0]);
    // The summary statistics are printed.
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("300 samples") && stdout.contains("rms_error [m]"),
        "{stdout}"
    );
}

#[test]
fn grids_enumerate_their_product_and_keep_writes_trajectories() {
    let tmp = TempDir::new("sweep-grid");
    let f = write(
        &tmp,
        "g.toml",
        "[sweep]\nsamples = 6\n[[sweep.vary]]\nkey = \"vehicle.mass\"\ngrid = [0.028, 0.032]\n[[sweep.vary]]\nkey = \"mission.waypoints[0].position[2]\"\ngrid = [0.5, 1.0, 1.5]\n",
    );
    let out = tmp.0.join("out");
    let o = quadsim(&["sweep", &f, "--keep", "2", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = summary(&out, "g");
    let pairs: Vec<(f64, f64)> = rows.iter().map(|r| (r[1], r[2])).collect();
    assert_eq!(
        pairs,
        vec![
            (0.028, 0.5),
            (0.028, 1.0),
            (0.028, 1.5),
            (0.032, 0.5),
            (0.032, 1.0),
            (0.032, 1.5)
        ]
    );
    // The target height was really varied: the final height follows it.
    assert!(out.join("g_sample0.csv").exists() && out.join("g_sample1.csv").exists());
    assert!(!out.join("g_sample2.csv").exists());
    let last = |name: &str| -> f64 {
        let t = fs::read_to_string(out.join(name)).unwrap();
        t.lines()
            .last()
            .unwrap()
            .split(',')
            .nth(1)
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!((last("g_sample0.csv") - 0.5).abs() < 0.05);
    assert!((last("g_sample1.csv") - 1.0).abs() < 0.05);
}

#[test]
fn bad_sweeps_are_clear_errors() {
    let tmp = TempDir::new("sweep-bad");
    let cases = [
        (
            "[sweep]\n[[sweep.vary]]\nkey = \"vehicle.masss\"\nuniform = [0.02, 0.03]\n",
            "vehicle.masss",
        ),
        (
            "[sweep]\n[[sweep.vary]]\nkey = \"model.kind\"\nuniform = [0.0, 1.0]\n",
            "not a number",
        ),
        (
            "[sweep]\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniform = [0.03, 0.02]\n",
            "uniform",
        ),
        ("[sweep]\n", "nothing to vary"),
    ];
    for (k, (sweep, needle)) in cases.iter().enumerate() {
        let f = write(&tmp, &format!("b{k}.toml"), sweep);
        let o = quadsim(&["sweep", &f, "--out", tmp.0.join("o").to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{sweep}: {err}");
        assert!(
            err.contains(needle) && err.trim_end().lines().count() == 1,
            "{needle} in: {err}"
        );
    }
    // A plain scenario (no [sweep]) cannot be swept.
    let p = tmp.0.join("plain.toml");
    fs::write(&p, BASE).unwrap();
    let o = quadsim(&["sweep", p.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("[sweep]"));
}

#[test]
fn shards_merge_into_the_unsharded_summary() {
    let tmp = TempDir::new("sweep-shards");
    let f = write(
        &tmp,
        "m.toml",
        "[sweep]\nsamples = 50\nseed = 11\n[[sweep.vary]]\nkey = \"vehicle.mass\"\nuniform = [0.025, 0.035]\n",
    );
    let full = tmp.0.join("full");
    let o = quadsim(&["sweep", &f, "--out", full.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The summary also comes as a MAT-file and the metric distributions as a figure.
    for name in [
        "m_summary.mat",
        "m_summary_metrics.png",
        "m_summary_metrics.svg",
    ] {
        assert!(full.join(name).exists(), "{name}");
    }
    let parts = tmp.0.join("parts");
    let mut shards = Vec::new();
    for k in 1..=4 {
        let o = quadsim(&[
            "sweep",
            &f,
            "--shard",
            &format!("{k}/4"),
            "--jobs",
            "1",
            "--out",
            parts.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        shards.push(parts.join(format!("m_summary.shard{k}of4.csv")));
    }
    shards.reverse(); // order does not matter
    let merged = tmp.0.join("merged.csv");
    let mut args = vec![
        "sweep".to_string(),
        "merge".into(),
        merged.to_str().unwrap().into(),
    ];
    args.extend(shards.iter().map(|p| p.to_str().unwrap().to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = quadsim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        fs::read(&merged).unwrap(),
        fs::read(full.join("m_summary.csv")).unwrap(),
        "byte-identical"
    );
    // A missing shard is detected.
    let o = quadsim(&[
        "sweep",
        "merge",
        merged.to_str().unwrap(),
        shards[0].to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing"));
    // A bad shard spec is an error: a usage error, exit 2 like clap's own (issue 10, item 11;
    // it was 1).
    let o = quadsim(&["sweep", &f, "--shard", "5/4"]);
    assert_eq!(o.status.code(), Some(2));
}

/// 3D flights fly in SIMD lanes unless their trajectories are kept; the summary must not
/// depend on that, on how the samples fall into groups of lanes (shards of odd sizes), or on
/// the thread count.
#[test]
fn batched_3d_flights_give_the_one_by_one_summary() {
    let tmp = TempDir::new("sweep-3d");
    let f = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/sweep_mass_tilt_3d.toml"
    );
    let n = "37";
    let run = |dir: &str, extra: &[&str]| -> Vec<u8> {
        let out = tmp.0.join(dir);
        let mut args = vec!["sweep", f, "--samples", n, "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = quadsim(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        fs::read(out.join("sweep_mass_tilt_3d_summary.csv")).unwrap()
    };
    let batched = run("batched", &["--jobs", "2"]);
    let alone = run("alone", &["--keep", n, "--jobs", "1"]);
    assert_eq!(batched, alone, "batched and one-by-one summaries differ");
    let rows = summary(&tmp.0.join("batched"), "sweep_mass_tilt_3d");
    assert_eq!(rows.len(), 37);
    // The flights do differ (mass and tilt vary), and the controller recovers every one.
    let finals: Vec<f64> = rows.iter().map(|r| r[3]).collect();
    assert!(finals.iter().any(|&v| v != finals[0]));
    assert!(rows.iter().all(|r| r[8] == 0.0 && r[3] < 0.05), "{rows:?}");
    let parts = tmp.0.join("parts");
    let mut shards = Vec::new();
    for k in 1..=3 {
        let spec = format!("{k}/3");
        let o = quadsim(&[
            "sweep",
            f,
            "--samples",
            n,
            "--shard",
            &spec,
            "--out",
            parts.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        shards.push(parts.join(format!("sweep_mass_tilt_3d_summary.shard{k}of3.csv")));
    }
    let merged = tmp.0.join("merged.csv");
    let mut args = vec!["sweep", "merge", merged.to_str().unwrap()];
    args.extend(shards.iter().map(|p| p.to_str().unwrap()));
    let o = quadsim(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(fs::read(&merged).unwrap(), batched, "merged shards differ");
}

#[test]
fn a_second_sweep_into_the_same_folder_is_refused_while_the_first_runs() {
    let dir = TempDir::new("concurrent");
    let out = dir.0.join("out");
    let file = std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/sweep_mass_tilt_3d.toml"
    ));
    let bin = env!("CARGO_BIN_EXE_quadsim");
    let first = std::process::Command::new(bin)
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--samples",
            "500",
            "--seed",
            "1",
            "--jobs",
            "1",
        ])
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let lock = out.join(".sweep_mass_tilt_3d_summary.lock");
    let started = std::time::Instant::now();
    while !lock.exists() && started.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(lock.exists(), "the first sweep holds its lock");
    let second = std::process::Command::new(bin)
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--samples",
            "10",
            "--seed",
            "2",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let mut first = first;
    let status = first.wait().unwrap();
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(1), "{err}");
    assert!(err.contains("another quadsim sweep"), "{err}");
    assert!(status.success());
    // The folder holds the first sweep's outputs alone, its lock gone.
    let csv = fs::read_to_string(out.join("sweep_mass_tilt_3d_summary.csv")).unwrap();
    assert!(
        csv.lines().next().unwrap().contains("seed=1"),
        "{}",
        csv.lines().next().unwrap()
    );
    assert_eq!(csv.lines().filter(|l| !l.starts_with('#')).count(), 501);
    assert!(!lock.exists());
}

//! Scenario files: every example under `examples/` checks and runs with the CLI and writes its
//! figures and data; bad files give one line naming the key and its line, exit code 1.

mod common;

use std::fs;
use std::path::PathBuf;

use common::{quadsim, TempDir};

fn examples() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut v: Vec<PathBuf> = fs::read_dir(&dir)
        .expect("examples/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_example_checks_and_runs() {
    let ex = examples();
    assert!(ex.len() >= 6, "a scenario per model and controller: {ex:?}");
    let tmp = TempDir::new("scenarios");
    let mut models = std::collections::BTreeSet::new();
    let mut controllers = std::collections::BTreeSet::new();
    for file in &ex {
        let f = file.to_str().unwrap();
        let c = quadsim(&["check", f]);
        assert!(
            c.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&c.stderr)
        );
        let summary = String::from_utf8_lossy(&c.stdout).to_string();
        for m in ["1D model", "2D model", "3D model"] {
            if summary.contains(m) {
                models.insert(m);
            }
        }
        for k in [
            "open loop",
            "altitude PID",
            "planar cascade",
            "geometric",
            "Crazyflie firmware PID",
        ] {
            if summary.contains(k) {
                controllers.insert(k);
            }
        }
        let name = file.file_stem().unwrap().to_str().unwrap();
        let out = tmp.0.join(name);
        let r = quadsim(&["run", f, "--out", out.to_str().unwrap()]);
        assert!(
            r.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let stdout = String::from_utf8_lossy(&r.stdout);
        assert!(stdout.contains("final state at t ="), "{stdout}");
        for ext in ["mat", "csv"] {
            let p = out.join(format!("{name}.{ext}"));
            assert!(
                fs::metadata(&p).map(|m| m.len() > 500).unwrap_or(false),
                "{}",
                p.display()
            );
        }
        let figs: Vec<_> = fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "png"))
            .collect();
        // position, velocity, attitude, rates, motors, path (3D); position, velocity, path
        // (2D); position, velocity (1D); plus inputs for closed-loop 1D and 2D runs.
        let mut expected = if summary.contains("3D model") {
            6
        } else if summary.contains("2D model") {
            3
        } else {
            2
        };
        if !summary.contains("3D model") && !summary.contains("open loop") {
            expected += 1;
        }
        assert_eq!(figs.len(), expected, "{name}: {figs:?}");
        for png in figs {
            let d = png::Decoder::new(std::io::BufReader::new(fs::File::open(&png).unwrap()));
            let r = d.read_info().expect("valid PNG");
            assert_eq!(r.info().width, 1000, "{}", png.display());
        }
    }
    assert_eq!(models.len(), 3, "examples cover every model: {models:?}");
    assert_eq!(
        controllers.len(),
        5,
        "examples cover every controller: {controllers:?}"
    );
}

/// Writes `text` as a scenario and checks it: returns (exit code, stderr).
fn check(text: &str) -> (Option<i32>, String) {
    let tmp = TempDir::new("bad-scenario");
    let p = tmp.0.join("bad.toml");
    fs::write(&p, text).unwrap();
    let o = quadsim(&["check", p.to_str().unwrap()]);
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

const GOOD: &str = "[model]\nkind = \"1d\"\n\n[vehicle]\npreset = \"crazyflie\"\n\n[mission]\nsegments = [{ mode = \"hover\", duration = 1.0 }]\n";

#[test]
fn bad_scenarios_name_the_key_and_its_line() {
    assert_eq!(check(GOOD).0, Some(0));
    let cases = [
        // (file text, the line the error must name, what the message must mention)
        (GOOD.replace("preset", "presett"), 5, "presett"),
        (GOOD.replace("kind = \"1d\"", "kind = 1"), 2, "string"),
        (
            GOOD.replace(
                "preset = \"crazyflie\"",
                "preset = \"crazyflie\"\nmass = -1.0",
            ),
            6,
            "vehicle.mass",
        ),
        (
            GOOD.replace(
                "preset = \"crazyflie\"",
                "preset = \"crazyflie\"\nomega_max = 1000.0",
            ),
            6,
            "vehicle.omega_max",
        ),
        (
            GOOD.replace("preset = \"crazyflie\"", "preset = \"nope\""),
            5,
            "unknown vehicle 'nope'",
        ),
        (
            GOOD.replace("kind = \"1d\"", "kind = \"4d\""),
            2,
            "model.kind",
        ),
        (
            GOOD.replace("duration = 1.0", "duration = -1.0"),
            8,
            "duration",
        ),
        (
            format!("{GOOD}\n[controller]\nkind = \"geometric\"\n"),
            11,
            "controller.kind",
        ),
        (
            format!("{GOOD}\n[solver]\nmethod = \"rk5\"\n"),
            11,
            "solver.method",
        ),
    ];
    for (text, line, needle) in cases {
        let (code, err) = check(&text);
        assert_eq!(code, Some(1), "{text}\n{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
        assert!(
            err.contains(&format!("bad.toml:{line}:")),
            "line {line} in: {err}"
        );
        assert!(err.contains(needle), "{needle} in: {err}");
    }
    // A missing file.
    let o = quadsim(&["check", "/nonexistent/x.toml"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot read"));
}

#[test]
fn an_unwritable_output_folder_is_one_line_and_writes_nothing() {
    let tmp = TempDir::new("run-blocked");
    let blocker = tmp.0.join("file");
    fs::write(&blocker, b"x").unwrap();
    let ex = examples();
    let out = blocker.join("out");
    let o = quadsim(&[
        "run",
        ex[0].to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot create output folder") && err.trim_end().lines().count() == 1,
        "{err}"
    );
    // The cause is said once (it was printed twice: in the message and as its source).
    assert_eq!(err.matches("Not a directory").count(), 1, "{err}");
    assert_eq!(
        fs::read_dir(&tmp.0).unwrap().count(),
        1,
        "only the blocking file"
    );
}

#[test]
fn animate_writes_a_looping_gif_and_a_replay_page_and_refuses_bad_uses() {
    let tmp = TempDir::new("animate");
    let ex = |name: &str| {
        examples()
            .into_iter()
            .find(|p| p.file_stem().is_some_and(|s| s == name))
            .unwrap()
    };
    let planar = ex("planar_2d");
    let out = tmp.0.join("planar");
    let o = quadsim(&[
        "run",
        planar.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--animate",
        "--speed",
        "2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("planar_2d.gif") && stdout.contains("planar_2d.html"),
        "{stdout}"
    );
    // The GIF: GIF89a, looping forever, its frames' delays (all but the last, which holds)
    // adding up to the 13 s flight at twice real time: 6.5 s.
    let bytes = fs::read(out.join("planar_2d.gif")).unwrap();
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut d = opts.read_info(bytes.as_slice()).unwrap();
    assert_eq!(d.repeat(), gif::Repeat::Infinite);
    assert_eq!((d.width(), d.height()), (640, 480));
    let mut delays = Vec::new();
    while let Some(f) = d.read_next_frame().unwrap() {
        delays.push(f.delay as u32);
    }
    assert_eq!(delays.len(), 131, "6.5 s at 20 frames/s, and the last");
    assert_eq!(delays[..delays.len() - 1].iter().sum::<u32>(), 650);
    // The page: one file with its data inline.
    let html = fs::read_to_string(out.join("planar_2d.html")).unwrap();
    assert!(html.contains("const QS = {") && html.contains("\"kind\":\"2d\""));
    assert!(!html.contains("<script src"));

    // The 1D model has no attitude to draw: refused before anything is written.
    let one = ex("altitude_pid_1d");
    let out1 = tmp.0.join("one");
    let o = quadsim(&[
        "run",
        one.to_str().unwrap(),
        "--out",
        out1.to_str().unwrap(),
        "--animate",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("1D model") && err.contains("2D or 3D"),
        "{err}"
    );
    assert!(!out1.exists());
    // A speed of zero or below, or not a number, is refused; --speed needs --animate.
    for speed in ["0", "-1", "inf", "NaN"] {
        let o = quadsim(&[
            "run",
            planar.to_str().unwrap(),
            "--out",
            out1.to_str().unwrap(),
            "--animate",
            &format!("--speed={speed}"),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{speed}: {err}");
        assert!(err.contains("--speed must be a positive number"), "{err}");
    }
    let o = quadsim(&["run", planar.to_str().unwrap(), "--speed", "2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--animate"));
    assert!(!out1.exists());
}

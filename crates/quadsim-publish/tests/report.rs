//! The lab's and a scenario's published reports, read back by real tools: poppler's `pdfinfo`,
//! `pdftotext` and `pdffonts` for the PDF, and headless Chromium for the HTML page. The
//! expected numbers are the closed forms of docs/spec/lab.md, computed here.
//!
//! The tools are Debian's `poppler-utils` and `chromium` (.ci/run installs them). Without them
//! a test says so and passes, except when the environment variable CI is set: then it fails.

use std::collections::HashSet;
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

use quadsim::lab::{simulate_lab, LabConfig};
use quadsim_publish::Published;

/// Whether `tool` runs; with CI set a missing tool is a failure.
fn have(tool: &str) -> bool {
    let ok = Command::new(tool)
        .arg("--version")
        .output()
        .map(|o| o.status.success() || !o.stderr.is_empty() || !o.stdout.is_empty())
        .unwrap_or(false);
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "{tool} is missing, and CI is set: install poppler-utils and chromium"
        );
        eprintln!("skipped: {tool} is not installed");
    }
    ok
}

fn tool(cmd: &str, args: &[&str]) -> String {
    let out = Command::new(cmd)
        .args(args)
        .output()
        .expect("the tool runs");
    assert!(
        out.status.success(),
        "{cmd} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 output")
}

/// The default lab's report, typeset once for all tests.
fn lab_report() -> &'static (LabConfig, Published) {
    static R: OnceLock<(LabConfig, Published)> = OnceLock::new();
    R.get_or_init(|| {
        let cfg = LabConfig {
            initial_roll_deg: 10.0,
            ..LabConfig::default()
        };
        let runs = simulate_lab(&cfg).expect("the lab flies");
        let doc = quadsim_publish::lab::report(&cfg, &runs, "quadsim lab --report --roll 10")
            .expect("the report builds");
        let p = doc.publish().expect("the report typesets");
        (cfg, p)
    })
}

fn saved(name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("quadsim-publish-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn the_report_has_no_typesetter_warnings_and_is_reproducible() {
    let (cfg, p) = lab_report();
    assert!(p.warnings.is_empty(), "{:?}", p.warnings);
    // The same runs typeset again give the same bytes (no date, no random identifier).
    let runs = simulate_lab(cfg).unwrap();
    let again = quadsim_publish::lab::report(cfg, &runs, "quadsim lab --report --roll 10")
        .unwrap()
        .publish()
        .unwrap();
    assert!(again.pdf == p.pdf, "the PDF differs between two runs");
    assert!(again.html == p.html, "the HTML differs between two runs");
}

#[test]
fn pdf_parses_with_its_pages_fonts_and_text() {
    if !(have("pdfinfo") && have("pdftotext") && have("pdffonts")) {
        return;
    }
    let (_, p) = lab_report();
    let path = saved("lab.pdf", &p.pdf);
    let path = path.to_str().unwrap();
    let info = tool("pdfinfo", &[path]);
    let pages: usize = info
        .lines()
        .find_map(|l| l.strip_prefix("Pages:"))
        .expect("pdfinfo gives the page count")
        .trim()
        .parse()
        .unwrap();
    assert_eq!(pages, p.pages);
    // Title page with setup, two figures per exercise (one per page at most two), tables.
    assert!((8..=16).contains(&pages), "{pages} pages");
    assert!(info.contains("ECE 8 Lab 3: Introduction to Quadcopters (Part 1)"));
    // Every font is embedded.
    let fonts = tool("pdffonts", &[path]);
    let rows: Vec<&str> = fonts.lines().skip(2).collect();
    assert!(rows.len() >= 3, "{fonts}");
    for r in &rows {
        let cols: Vec<&str> = r.split_whitespace().collect();
        let emb = cols[cols.len() - 5];
        assert_eq!(emb, "yes", "font not embedded: {r}");
    }
    let text = tool("pdftotext", &["-layout", path, "-"]);
    // The sections and the figures in the lab's order.
    let order = [
        "1 Setup",
        "2 Exercise 1: 1D quadcopter, ascend, hover and descend",
        "Figure 1: Exercise 1: 1D quadcopter (crazyflie), height z(t)",
        "Figure 2: Exercise 1: 1D quadcopter (crazyflie), vertical velocity vz(t)",
        "3 Exercise 2: 2D quadcopter in hover",
        "Figure 3: Exercise 2",
        "Figure 4: Exercise 2",
        "4 Exercise 3: ascend, hover, descend",
        "Figure 5: Exercise 3",
        "Figure 6: Exercise 3",
        "Figure 7: Exercise 3, closed loop",
        "Figure 8: Exercise 3, closed loop",
        "5 Reproducing this report",
    ];
    let mut at = 0;
    for s in order {
        let i = text[at..]
            .find(s)
            .unwrap_or_else(|| panic!("'{s}' missing or out of order"));
        at += i + s.len();
    }
    // Exercise 1, ascend (a = 0.2·g): exact z(5) = a·25/2, Euler's z_N = a·Δt²·N(N−1)/2.
    let a = 0.2 * 9.81;
    let exact = 0.5 * a * 25.0;
    let euler = a * 0.05 * 0.05 * 100.0 * 99.0 / 2.0;
    for v in [exact, euler] {
        assert!(
            text.contains(&format!("{v:.6}")),
            "{v:.6} not in the report"
        );
    }
    // Exercise 2 from a 10° roll: y(5) = −(g·sin φ0)·25/2 exactly (hover thrust F = m·g).
    let y = -(9.81 * 10f64.to_radians().sin()) * 12.5;
    assert!(
        text.contains(&format!("{:.4}", y)),
        "exact y {y:.4} missing"
    );
    assert!(text.contains("quadsim lab --report --roll 10"));
}

#[test]
fn html_is_self_contained() {
    let (_, p) = lab_report();
    let html = &p.html;
    assert!(html.starts_with("<!DOCTYPE html>"));
    // Every reference is inline: data: URLs or fragments of this page that exist.
    let ids: HashSet<&str> = html
        .split(" id=\"")
        .skip(1)
        .filter_map(|s| s.split('"').next())
        .collect();
    let mut images = 0;
    for attr in ["src=\"", "href=\"", "xlink:href=\""] {
        for v in html.split(attr).skip(1).filter_map(|s| s.split('"').next()) {
            if let Some(frag) = v.strip_prefix('#') {
                assert!(ids.contains(frag), "reference to a missing #{frag}");
            } else {
                assert!(
                    v.starts_with("data:image/png;base64,"),
                    "external reference {v:.60}"
                );
                images += 1;
            }
        }
    }
    assert_eq!(images, 8, "the lab's eight figures");
    for tag in ["<link", "<script", "@import", "url("] {
        assert!(!html.contains(tag), "{tag} in the page");
    }
    // Inline math is MathML, displayed equations are SVG drawn by the typesetter.
    assert!(html.contains("<math"));
    // Five displayed equations: two in exercise 1, one each in exercise 2, 3 and the PID.
    assert!(html.matches("<svg").count() >= 5);
}

#[test]
fn chromium_loads_the_page_with_no_error() {
    let chromium = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|c| Command::new(c).arg("--version").output().is_ok());
    let Some(chromium) = chromium else {
        assert!(
            std::env::var_os("CI").is_none(),
            "chromium is missing, and CI is set"
        );
        eprintln!("skipped: chromium is not installed");
        return;
    };
    let (_, p) = lab_report();
    let path = saved("lab.html", p.html.as_bytes());
    let shot = path.with_file_name("lab-html.png");
    let url = format!("file://{}", path.display());
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1000,1400",
        ])
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .output()
        .expect("chromium runs");
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{log}");
    for bad in [
        "Failed to load resource",
        "Not allowed to load",
        "net::ERR_",
    ] {
        assert!(!log.contains(bad), "chromium: {bad}\n{log}");
    }
    // The screenshot is a page with content: a PNG much larger than a blank one.
    let png = std::fs::read(&shot).expect("a screenshot");
    assert_eq!(&png[1..4], b"PNG");
    assert!(png.len() > 50_000, "screenshot of {} bytes", png.len());
    let dom = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--dump-dom",
        ])
        .arg(&url)
        .output()
        .expect("chromium runs");
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(dom.contains("Exercise 1: 1D quadcopter, ascend, hover and descend"));
    assert_eq!(dom.matches("<img").count(), 8);
}

#[test]
fn scenario_reports_name_the_run_and_its_final_state() {
    // Every example scenario of every model (1D, 2D, 3D), except the sweep.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut n = 0;
    for e in std::fs::read_dir(&root).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if name.ends_with(".toml") && !name.starts_with("sweep") {
            scenario_report(&path);
            n += 1;
        }
    }
    assert!(n >= 5, "{n} examples");
}

fn scenario_report(path: &Path) {
    let s = quadsim::scenario::load(path).expect("example loads");
    let traj = s.simulate().expect("flies");
    let d = quadsim_publish::scenario::report(&s, &traj, "quadsim run FILE").expect("builds");
    let p = d
        .publish()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(p.warnings.is_empty(), "{:?}", p.warnings);
    assert!(p.html.contains(&format!("quadsim run: {}", s.name)));
    let (tf, x) = traj.last().unwrap();
    assert!(p.html.contains(&format!("State at t = {tf} s")));
    assert!(p.html.contains(&format!("{:.6}", x[0])));
    let figures = quadsim::scenario::run::figures(&s, &traj).len();
    assert_eq!(p.html.matches("data:image/png;base64,").count(), figures);
    assert!(p.pdf.starts_with(b"%PDF-"));
}

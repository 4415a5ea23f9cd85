//! The replay page of a flight (`quadsim run FILE --animate` writes NAME.html beside the GIF) in
//! a real browser: headless Chromium, driven over the DevTools protocol (CDP) on a WebSocket.
//!
//! For a 3D and a 2D scenario the test writes the page with the CLI, loads it from `file://`
//! and checks that it runs cleanly (no exception, no console or browser-log error or warning,
//! no network request, an empty `window.qsErrors`), that the layout holds at 1280×900, that the
//! 3D view draws, and that the page answers real input events (`Input.dispatch*`, as a user's):
//! End, Home and Shift+→ move the time; the time slider clicked at 25 % and 75 % of its width
//! moves the clock, the state readout and the picture; a click in a plot sets the time; play
//! advances the clock at wall-clock speed and Space pauses; a drag orbits, the wheel zooms and
//! "reset view" restores the picture exactly. Then, at 900 px wide, nothing overflows. It
//! saves screenshots at both sizes under CARGO_TARGET_TMPDIR and prints their paths.
//!
//! Chromium is Debian's `chromium` (.ci/run installs it). Without it the test says so and
//! passes, except when the environment variable CI is set: then it fails. Every wait is bounded
//! (one deadline per page), and the browser is killed when the test ends, also on failure.

mod common;

use std::io::{BufRead, BufReader, ErrorKind};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{mpsc, Mutex};
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tungstenite::{Message, WebSocket};

use common::{quadsim, stderr, TempDir};

/// The most one page's checks may take, browser start included.
const TIMEOUT: Duration = Duration::from_secs(60);

/// The viewport of the main screenshot (the layout's design size) and the narrow one.
const WIDE: (u32, u32) = (1280, 900);
const NARROW: (u32, u32) = (900, 900);

/// One browser at a time: the playback check measures wall time, which two Chromiums on a
/// two-core machine would disturb.
static ONE_BROWSER: Mutex<()> = Mutex::new(());

#[test]
fn the_replay_page_of_a_3d_flight_runs_in_chromium() {
    replay_in_chromium("geometric_circle_3d", Kind::ThreeD);
}

#[test]
fn the_replay_page_of_a_2d_flight_runs_in_chromium() {
    replay_in_chromium("planar_2d", Kind::TwoD);
}

/// The model of the flight: what the state readout shows.
#[derive(Clone, Copy)]
enum Kind {
    /// x, y, z and roll, pitch, yaw.
    ThreeD,
    /// The planar model: y, z and roll (x ≡ 0).
    TwoD,
}

/// Runs `examples/NAME.toml` with `--animate`, then checks its page in Chromium.
fn replay_in_chromium(name: &str, kind: Kind) {
    let Some(exe) = chromium() else { return };
    let _one = ONE_BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = TempDir::new(&format!("replay-{name}"));
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(format!("{name}.toml"));
    let out = tmp.0.join("out");
    let run = quadsim(&[
        "run",
        scenario.to_str().unwrap(),
        "--animate",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "quadsim run {name} --animate: {}",
        stderr(&run)
    );
    let page = out.join(format!("{name}.html"));
    assert!(page.is_file(), "{} was not written", page.display());
    check_page(exe, &page, kind, name, &tmp.0);
}

/// Debian's name, or Ubuntu's; `None` (test skipped) when neither runs and CI is unset.
fn chromium() -> Option<&'static str> {
    let found = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|c| Command::new(c).arg("--version").output().is_ok());
    if found.is_none() {
        assert!(
            std::env::var_os("CI").is_none(),
            "chromium is missing, and CI is set"
        );
        eprintln!("skipped: chromium is not installed");
    }
    found
}

/// Loads `page` in Chromium and checks it; the screenshots are saved as `replay-NAME.png` and
/// `replay-NAME-900.png` under CARGO_TARGET_TMPDIR. `scratch` holds the browser profile.
fn check_page(exe: &str, page: &Path, kind: Kind, name: &str, scratch: &Path) {
    let deadline = Instant::now() + TIMEOUT;
    let url = file_url(&page.canonicalize().expect("the page exists"));
    let browser = Browser::launch(exe, &scratch.join("chromium-profile"), deadline);
    let mut cdp = Cdp::connect(&browser.ws_url, deadline);

    // A page target of our own, attached in flat mode: one socket, commands by session id.
    let target = cdp.call("Target.createTarget", json!({ "url": "about:blank" }));
    let attached = cdp.call(
        "Target.attachToTarget",
        json!({ "targetId": target["targetId"], "flatten": true }),
    );
    cdp.session = Some(attached["sessionId"].as_str().unwrap().to_owned());
    for domain in ["Runtime", "Log", "Page", "Network"] {
        cdp.call(&format!("{domain}.enable"), json!({}));
    }
    set_viewport(&mut cdp, WIDE);
    cdp.events.clear();
    cdp.call("Page.navigate", json!({ "url": url }));
    cdp.wait_event("Page.loadEventFired");
    next_frames(&mut cdp);

    assert_clean(&mut cdp, &url);
    check_layout(&mut cdp, kind, name);
    let first = canvas_pixels(&mut cdp, "first", None);
    assert!(
        first.differing > 0.02 * first.total && first.distinct >= 5,
        "the 3D view draws: {first:?}"
    );
    check_keys(&mut cdp);
    check_slider(&mut cdp, kind);
    check_plot_click(&mut cdp);
    check_playback(&mut cdp);
    check_camera(&mut cdp);
    // Everything above ran cleanly too.
    assert_clean(&mut cdp, &url);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let shot = dir.join(format!("replay-{name}.png"));
    screenshot(&mut cdp, &shot, WIDE);
    println!("screenshot at {WIDE:?}: {}", shot.display());

    // Narrow: one column, nothing wider than the window, the view drawn at its new size.
    set_viewport(&mut cdp, NARROW);
    next_frames(&mut cdp);
    next_frames(&mut cdp);
    let narrow = cdp.eval(
        "(() => ({ scrollWidth: document.documentElement.scrollWidth,
                   clientWidth: document.documentElement.clientWidth,
                   view: document.getElementById('view').getBoundingClientRect().toJSON() }))()",
    );
    assert!(
        f(&narrow["scrollWidth"]) <= f(&narrow["clientWidth"])
            && f(&narrow["view"]["width"]) > 0.85 * NARROW.0 as f64,
        "at {NARROW:?} the page fits the width: {narrow:#}"
    );
    let drawn = canvas_pixels(&mut cdp, "narrow", None);
    assert!(
        drawn.differing > 0.02 * drawn.total,
        "the view draws after the resize: {drawn:?}"
    );
    let shot = dir.join(format!("replay-{name}-900.png"));
    screenshot(&mut cdp, &shot, NARROW);
    println!("screenshot at {NARROW:?}: {}", shot.display());
    assert_clean(&mut cdp, &url);
    browser.close(&mut cdp);
}

/// At 1280×900 the view and its controls fit without scrolling; three plots, the position
/// plot's legend names the model's axes; the title is the scenario's.
fn check_layout(cdp: &mut Cdp, kind: Kind, name: &str) {
    let layout = cdp.eval(
        "(() => {
            const r = (id) => document.getElementById(id).getBoundingClientRect().toJSON();
            const legends = [...document.querySelectorAll('.u-legend')].map(
                (l) => [...l.querySelectorAll('.u-series th')].map((th) => th.textContent));
            return { innerHeight, view: r('view'), controls: r('controls'), state: r('state'),
                     plots: document.querySelectorAll('.uplot').length, legends,
                     h1: document.querySelector('h1').textContent };
        })()",
    );
    let fits = |k: &str| f(&layout[k]["bottom"]) <= f(&layout["innerHeight"]) + 0.5;
    assert!(
        fits("view") && fits("controls") && fits("state") && f(&layout["view"]["height"]) > 400.0,
        "at {WIDE:?} the view and its controls fit without scrolling: {layout:#}"
    );
    assert_eq!(layout["plots"], 3, "three plots: {layout:#}");
    let axes = match kind {
        Kind::ThreeD => json!(["t [s]", "x", "y", "z"]),
        Kind::TwoD => json!(["t [s]", "y", "z"]),
    };
    assert_eq!(layout["legends"][0], axes, "the position plot's legend");
    assert!(layout["h1"].as_str().unwrap().contains(name), "{layout:#}");
}

/// End, Home and Shift+→ move the time (the page has the focus, no element).
fn check_keys(cdp: &mut Cdp) {
    let (_, total) = clock(cdp);
    key(cdp, "End", "End", 35, 0);
    assert_eq!(clock(cdp).0, total, "End goes to the end");
    key(cdp, "Home", "Home", 36, 0);
    let (t0, _) = clock(cdp);
    key(cdp, "ArrowRight", "ArrowRight", 39, SHIFT);
    let (t1, _) = clock(cdp);
    assert!(
        (t1 - t0 - 1.0).abs() < 0.02,
        "Shift+→ steps 1 s: {t0} → {t1}"
    );
}

/// Real mouse clicks at 25 % and 75 % of the slider's width: the clock shows those fractions
/// of the flight, and the readout and the picture change between the two.
fn check_slider(cdp: &mut Cdp, kind: Kind) {
    let slider = rect(cdp, "time");
    let mut seen = Vec::new();
    for frac in [0.25, 0.75] {
        click(cdp, slider.x + frac * slider.w, slider.y + slider.h / 2.0);
        next_frames(cdp);
        let (t, total) = clock(cdp);
        assert!(
            (t / total - frac).abs() < 0.04,
            "a click at {frac} of the slider shows t = {t} of {total}"
        );
        let snapshot = format!("slider {frac}");
        let pixels = canvas_pixels(cdp, &snapshot, Some("slider 0.25"));
        seen.push((state(cdp, kind), pixels));
    }
    let (a, b) = (&seen[0], &seen[1]);
    let moved =
        a.0.iter().zip(&b.0).any(|((k, va), (_, vb))| {
            ["x", "y", "z"].contains(&k.as_str()) && (va - vb).abs() > 1e-3
        });
    assert!(
        moved,
        "the vehicle's position changes: {:?} → {:?}",
        a.0, b.0
    );
    let changed = b.1.changed.unwrap();
    assert!(
        changed > 0.002 * b.1.total,
        "the picture changes with the time: {changed} of {} pixels",
        b.1.total
    );
}

/// A click in the middle of the position plot sets the time to the middle of the flight; the
/// legends follow.
fn check_plot_click(cdp: &mut Cdp) {
    let over =
        cdp.eval("document.querySelector('#plot-pos .u-over').getBoundingClientRect().toJSON()");
    click(
        cdp,
        f(&over["x"]) + 0.5 * f(&over["width"]),
        f(&over["y"]) + 0.5 * f(&over["height"]),
    );
    let (t, total) = clock(cdp);
    assert!(
        (t / total - 0.5).abs() < 0.02,
        "a click in the middle of a plot shows t = {t} of {total}"
    );
    // With the mouse gone from the plots, their legends show the values at the current time.
    mouse(cdp, "mouseMoved", 2.0, 2.0, 0);
    let legends = cdp.eval(
        "[...document.querySelectorAll('.u-legend .u-series:first-child .u-value')]
            .map((v) => v.textContent)",
    );
    let at = format!("{t:.2}");
    assert_eq!(legends, json!([at, at, at]), "the plots' legends show t");
}

/// The play button plays at the selected speed (1× by default): about half a second of flight
/// in half a second of wall time (loose bounds: CI machines are noisy). Space pauses.
fn check_playback(cdp: &mut Cdp) {
    let speed = number(
        cdp.eval("document.getElementById('speed').value")
            .as_str()
            .unwrap(),
    );
    let play = rect(cdp, "play");
    let (t0, _) = clock(cdp);
    click(cdp, play.x + play.w / 2.0, play.y + play.h / 2.0);
    let wall = Instant::now();
    std::thread::sleep(Duration::from_millis(500));
    let (t1, _) = clock(cdp);
    let (played, waited) = (t1 - t0, wall.elapsed().as_secs_f64());
    assert!(
        (0.2..=1.5).contains(&(played / speed)),
        "after {waited:.2} s of playback at {speed}× the clock moved {played:.2} s"
    );
    // The focus is on the play button now: Space must toggle once, not click it as well.
    key(cdp, " ", "Space", 32, 0);
    let (p0, _) = clock(cdp);
    std::thread::sleep(Duration::from_millis(250));
    let (p1, _) = clock(cdp);
    assert_eq!(p0, p1, "Space pauses the playback");
    let label = cdp.eval("document.getElementById('play').textContent");
    assert_eq!(label, "play", "the button offers to play again");
}

/// Dragging the view orbits, the wheel zooms (each changes the picture), and "reset view"
/// restores the first picture of this time exactly.
fn check_camera(cdp: &mut Cdp) {
    next_frames(cdp);
    canvas_pixels(cdp, "before orbit", None);
    let view = rect(cdp, "view");
    let (x, y) = (view.x + 0.5 * view.w, view.y + 0.6 * view.h);
    mouse(cdp, "mousePressed", x, y, 1);
    for k in 1..=4 {
        let k = k as f64;
        mouse(cdp, "mouseMoved", x + 30.0 * k, y + 10.0 * k, 1);
    }
    mouse(cdp, "mouseReleased", x + 120.0, y + 40.0, 0);
    next_frames(cdp);
    let orbited = canvas_pixels(cdp, "orbited", Some("before orbit"));
    assert!(
        orbited.changed.unwrap() > 0.01 * orbited.total,
        "a drag orbits: {orbited:?}"
    );
    cdp.call(
        "Input.dispatchMouseEvent",
        json!({ "type": "mouseWheel", "x": x, "y": y, "deltaX": 0, "deltaY": -300 }),
    );
    next_frames(cdp);
    let zoomed = canvas_pixels(cdp, "zoomed", Some("orbited"));
    assert!(
        zoomed.changed.unwrap() > 0.01 * zoomed.total,
        "the wheel zooms: {zoomed:?}"
    );
    let reset = rect(cdp, "reset");
    click(cdp, reset.x + reset.w / 2.0, reset.y + reset.h / 2.0);
    next_frames(cdp);
    let back = canvas_pixels(cdp, "reset", Some("before orbit"));
    assert_eq!(back.changed, Some(0.0), "reset view restores the view");
}

/// The `file://` URL of an absolute path, percent-encoded as the browser would write it (the
/// page's own request must match it).
fn file_url(path: &Path) -> String {
    let mut url = String::from("file://");
    for b in path.to_str().expect("a UTF-8 path").bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            url.push(b as char);
        } else {
            url.push_str(&format!("%{b:02X}"));
        }
    }
    url
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("a number, not {v}"))
}

/// The page size the layout sees, at one device pixel per CSS pixel.
fn set_viewport(cdp: &mut Cdp, (width, height): (u32, u32)) {
    cdp.call(
        "Emulation.setDeviceMetricsOverride",
        json!({ "width": width, "height": height, "deviceScaleFactor": 1, "mobile": false }),
    );
}

/// Waits for two animation frames: whatever an event scheduled is on the canvas.
fn next_frames(cdp: &mut Cdp) {
    cdp.eval(
        "new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(() => done(true))))",
    );
}

/// Fails with every error and warning the page, the console or the browser reported, any
/// request that is not the page itself, and `window.qsErrors`.
fn assert_clean(cdp: &mut Cdp, url: &str) {
    let errors = cdp.eval("window.qsErrors");
    let mut bad: Vec<String> = Vec::new();
    for e in &cdp.events {
        let p = &e["params"];
        match e["method"].as_str().unwrap_or("") {
            "Runtime.exceptionThrown" => bad.push(format!("exception: {}", p["exceptionDetails"])),
            "Runtime.consoleAPICalled"
                if matches!(p["type"].as_str(), Some("error" | "warning" | "assert")) =>
            {
                bad.push(format!(
                    "console.{}: {}",
                    p["type"].as_str().unwrap(),
                    p["args"]
                ))
            }
            "Log.entryAdded"
                if matches!(p["entry"]["level"].as_str(), Some("error" | "warning")) =>
            {
                bad.push(format!("log: {}", p["entry"]))
            }
            "Network.requestWillBeSent" => {
                let u = p["request"]["url"].as_str().unwrap_or("");
                if u != url && !u.starts_with("data:") {
                    bad.push(format!("network request: {u}"));
                }
            }
            _ => {}
        }
    }
    assert!(
        errors.as_array().is_some_and(|a| a.is_empty()),
        "window.qsErrors: {errors}"
    );
    assert!(bad.is_empty(), "the page reported:\n{}", bad.join("\n"));
}

/// What the 3D view's canvas holds.
#[derive(Debug)]
struct Pixels {
    total: f64,
    /// Pixels that differ from the most common colour (the background).
    differing: f64,
    /// Colours (4 bits a channel) covering at least 0.02 % of the canvas.
    distinct: u64,
    /// Pixels that differ from the snapshot compared with, if any.
    changed: Option<f64>,
}

/// Reads the canvas, keeps it in the page as snapshot `save_as`, and compares it with the
/// snapshot `compare_with`.
fn canvas_pixels(cdp: &mut Cdp, save_as: &str, compare_with: Option<&str>) -> Pixels {
    // A copy in a fresh canvas, read once: reading the page's own canvas again and again would
    // make Chromium warn about willReadFrequently (and fail this test).
    let v = cdp.eval(&format!(
        "((saveAs, compareWith) => {{
            const c = document.getElementById('view');
            const o = document.createElement('canvas');
            o.width = c.width; o.height = c.height;
            const g = o.getContext('2d', {{ willReadFrequently: true }});
            g.drawImage(c, 0, 0);
            const px = new Uint32Array(g.getImageData(0, 0, o.width, o.height).data.buffer);
            const counts = new Map();
            for (const v of px) counts.set(v, (counts.get(v) || 0) + 1);
            let bg = 0;
            for (const k of counts.values()) bg = Math.max(bg, k);
            const coarse = new Map();
            for (const [v, k] of counts) {{
                const q = ((v >>> 4) & 0xf) | ((v >>> 8) & 0xf0) | ((v >>> 12) & 0xf00);
                coarse.set(q, (coarse.get(q) || 0) + k);
            }}
            let distinct = 0;
            for (const k of coarse.values()) if (k >= 0.0002 * px.length) distinct++;
            const shots = (window.qsTestSnapshots = window.qsTestSnapshots || {{}});
            const prev = compareWith === null ? null : shots[compareWith];
            let changed = null;
            if (prev && prev.length === px.length) {{
                changed = 0;
                for (let i = 0; i < px.length; i++) if (px[i] !== prev[i]) changed++;
            }}
            shots[saveAs] = px;
            return {{ total: px.length, differing: px.length - bg, distinct, changed }};
        }})({}, {})",
        json!(save_as),
        json!(compare_with)
    ));
    Pixels {
        total: f(&v["total"]),
        differing: f(&v["differing"]),
        distinct: v["distinct"].as_u64().unwrap(),
        changed: v["changed"].as_f64(),
    }
}

/// An element's box in CSS pixels of the viewport.
struct Rect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

fn rect(cdp: &mut Cdp, id: &str) -> Rect {
    let r = cdp.eval(&format!(
        "document.getElementById('{id}').getBoundingClientRect().toJSON()"
    ));
    Rect {
        x: f(&r["x"]),
        y: f(&r["y"]),
        w: f(&r["width"]),
        h: f(&r["height"]),
    }
}

/// A mouse event with the left button (`buttons`: 1 while it is down).
fn mouse(cdp: &mut Cdp, kind: &str, x: f64, y: f64, buttons: u32) {
    let button = if kind == "mouseMoved" && buttons == 0 {
        "none"
    } else {
        "left"
    };
    cdp.call(
        "Input.dispatchMouseEvent",
        json!({ "type": kind, "x": x, "y": y, "button": button, "buttons": buttons,
                "clickCount": if kind == "mouseMoved" { 0 } else { 1 } }),
    );
}

/// A left click as the user makes it: move there, press, release.
fn click(cdp: &mut Cdp, x: f64, y: f64) {
    mouse(cdp, "mouseMoved", x, y, 0);
    mouse(cdp, "mousePressed", x, y, 1);
    mouse(cdp, "mouseReleased", x, y, 0);
}

/// The Shift modifier of `Input.dispatchKeyEvent`.
const SHIFT: u32 = 8;

/// A key press and release; a printable key (one character) types its text.
fn key(cdp: &mut Cdp, key: &str, code: &str, vk: u32, modifiers: u32) {
    let printable = key.chars().count() == 1;
    let mut down = json!({ "type": if printable { "keyDown" } else { "rawKeyDown" },
                           "key": key, "code": code, "modifiers": modifiers,
                           "windowsVirtualKeyCode": vk, "nativeVirtualKeyCode": vk });
    if printable {
        down["text"] = json!(key);
    }
    let mut up = down.clone();
    up["type"] = json!("keyUp");
    cdp.call("Input.dispatchKeyEvent", down);
    cdp.call("Input.dispatchKeyEvent", up);
}

/// A number as the page writes it (a real minus sign).
fn number(s: &str) -> f64 {
    s.trim()
        .replace('\u{2212}', "-")
        .parse()
        .unwrap_or_else(|_| panic!("not a number: {s:?}"))
}

/// The clock, `t = 3.50 s / 12.00 s`: the time and the duration.
fn clock(cdp: &mut Cdp) -> (f64, f64) {
    let text = cdp.eval("document.getElementById('clock').textContent");
    let text = text.as_str().unwrap();
    let parsed = text
        .strip_prefix("t = ")
        .and_then(|s| s.strip_suffix(" s"))
        .and_then(|s| s.split_once(" s / "));
    let Some((t, total)) = parsed else {
        panic!("the clock reads {text:?}, not like \"t = 3.50 s / 12.00 s\"")
    };
    (number(t), number(total))
}

/// The state readout, `x = 0.512 m  y = 0.861 m  z = 1.001 m  roll = 1.2°  …`, as its names
/// and numbers; the names must be the model's.
fn state(cdp: &mut Cdp, kind: Kind) -> Vec<(String, f64)> {
    let text = cdp.eval("document.getElementById('state').textContent");
    let text = text.as_str().unwrap();
    let items: Vec<(String, f64)> = text
        .split("  ")
        .map(|item| {
            let (k, v) = item
                .split_once(" = ")
                .unwrap_or_else(|| panic!("{item:?} in the state {text:?}"));
            let v = v.trim_end_matches(" m").trim_end_matches('°');
            (k.to_owned(), number(v))
        })
        .collect();
    let names: Vec<&str> = items.iter().map(|(k, _)| k.as_str()).collect();
    let want: &[&str] = match kind {
        Kind::ThreeD => &["x", "y", "z", "roll", "pitch", "yaw"],
        Kind::TwoD => &["y", "z", "roll"],
    };
    assert_eq!(names, want, "the state readout {text:?}");
    items
}

/// A PNG of the viewport, checked for its size.
fn screenshot(cdp: &mut Cdp, path: &Path, (width, height): (u32, u32)) {
    let shot = cdp.call("Page.captureScreenshot", json!({ "format": "png" }));
    let png = base64(shot["data"].as_str().unwrap());
    let info = png::Decoder::new(std::io::Cursor::new(&png[..]))
        .read_info()
        .expect("a PNG")
        .info()
        .clone();
    assert_eq!(
        (info.width, info.height),
        (width, height),
        "the screenshot's size"
    );
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, &png).unwrap();
}

/// Standard base64 (the screenshot's encoding), without a dependency for it.
fn base64(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c}"),
    };
    let digits: Vec<u8> = text.bytes().filter(|&c| c != b'=').map(value).collect();
    let mut out = Vec::with_capacity(digits.len() * 3 / 4);
    for chunk in digits.chunks(4) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &d)| n | (d as u32) << (18 - 6 * i));
        out.extend_from_slice(&n.to_be_bytes()[1..chunk.len()]);
    }
    out
}

/// A headless Chromium with a DevTools endpoint; killed when dropped (unless it was closed).
struct Browser {
    child: Child,
    ws_url: String,
}

impl Browser {
    fn launch(exe: &str, profile: &Path, deadline: Instant) -> Browser {
        let mut child = Command::new(exe)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--no-first-run",
                "--no-default-browser-check",
                "--remote-debugging-port=0",
                "--window-size=1280,900",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("chromium starts");
        // Chromium prints its endpoint on stderr; a thread reads every line (the pipe must not
        // fill up) and hands them over, so that the wait for the endpoint is bounded.
        let err = child.stderr.take().unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                // Once nobody listens (the endpoint is known), keep draining all the same.
                let _ = tx.send(line);
            }
        });
        let mut browser = Browser {
            child,
            ws_url: String::new(),
        };
        let mut log = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left) {
                Ok(line) => {
                    if let Some(at) = line.find("ws://") {
                        browser.ws_url = line[at..].trim().to_owned();
                        return browser;
                    }
                    log.push(line);
                }
                Err(e) => panic!(
                    "no DevTools endpoint from chromium ({e}); it said:\n{}",
                    log.join("\n")
                ),
            }
        }
    }
}

impl Browser {
    /// Asks the browser to quit (it ends its own processes and lets go of its profile, which
    /// the temporary folder then removes), waiting a few seconds at most; else it is killed.
    fn close(mut self, cdp: &mut Cdp) {
        cdp.session = None;
        cdp.send("Browser.close", json!({}));
        let until = Instant::now() + Duration::from_secs(5);
        while Instant::now() < until {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A DevTools protocol client: numbered commands, their replies, and the events meanwhile.
struct Cdp {
    ws: WebSocket<TcpStream>,
    next_id: u64,
    /// The attached page's session (flat mode); `None` talks to the browser.
    session: Option<String>,
    /// Every event received, in order.
    events: Vec<Value>,
    deadline: Instant,
}

impl Cdp {
    fn connect(ws_url: &str, deadline: Instant) -> Cdp {
        let host = ws_url
            .strip_prefix("ws://")
            .and_then(|s| s.split('/').next())
            .unwrap_or_else(|| panic!("a ws:// URL: {ws_url}"));
        let stream = TcpStream::connect(host).expect("connect to chromium");
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap();
        stream
            .set_write_timeout(Some(Duration::from_secs(10)))
            .unwrap();
        let (ws, _) = tungstenite::client(ws_url, stream)
            .unwrap_or_else(|e| panic!("WebSocket handshake with {ws_url}: {e}"));
        // Short reads from now on, so that every wait checks the deadline.
        ws.get_ref()
            .set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        Cdp {
            ws,
            next_id: 1,
            session: None,
            events: Vec::new(),
            deadline,
        }
    }

    /// The next message, or `None` after a short while without one.
    fn recv(&mut self, waiting_for: &str) -> Option<Value> {
        assert!(
            Instant::now() < self.deadline,
            "timed out ({TIMEOUT:?}) waiting for {waiting_for}"
        );
        match self.ws.read() {
            Ok(Message::Text(text)) => Some(serde_json::from_str(text.as_str()).expect("JSON")),
            Ok(_) => None,
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) =>
            {
                None
            }
            Err(e) => panic!("the DevTools connection broke waiting for {waiting_for}: {e}"),
        }
    }

    /// Sends a command (to the attached page, but the Target domain to the browser), not
    /// waiting: its id.
    fn send(&mut self, method: &str, params: Value) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        let mut msg = json!({ "id": id, "method": method, "params": params });
        if let Some(s) = &self.session {
            if !method.starts_with("Target.") {
                msg["sessionId"] = json!(s);
            }
        }
        self.ws
            .send(Message::Text(msg.to_string().into()))
            .unwrap_or_else(|e| panic!("send {method}: {e}"));
        id
    }

    /// Sends a command and waits for its result (a command's error is a test failure).
    fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.send(method, params);
        loop {
            let Some(m) = self.recv(method) else { continue };
            if m["id"].as_u64() == Some(id) {
                if let Some(e) = m.get("error") {
                    panic!("{method} failed: {e}");
                }
                return m["result"].clone();
            }
            if m.get("method").is_some() {
                self.events.push(m);
            }
        }
    }

    /// Waits for an event (one already received counts: clear `events` before the cause).
    fn wait_event(&mut self, method: &str) -> Value {
        loop {
            if let Some(i) = self.events.iter().position(|e| e["method"] == method) {
                return self.events[i].clone();
            }
            if let Some(m) = self.recv(method) {
                if m.get("method").is_some() {
                    self.events.push(m);
                }
            }
        }
    }

    /// The value of a JavaScript expression in the page (promises awaited); an exception is a
    /// test failure.
    fn eval(&mut self, expression: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({ "expression": expression, "returnByValue": true, "awaitPromise": true }),
        );
        if let Some(ex) = r.get("exceptionDetails") {
            panic!("{expression}\nthrew: {ex:#}");
        }
        r["result"]["value"].clone()
    }
}

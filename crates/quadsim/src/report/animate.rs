//! Animated GIFs of a flight, drawn from its [`Scene`].
//!
//! Each frame is an SVG (the same kind of drawing as a figure), rasterised by resvg with the
//! embedded fonts and quantised by the `gif` crate's NeuQuant. The view is fixed for the whole
//! animation, so that nothing jumps: the 2D model in its y–z plane at one scale, the 3D model in
//! a perspective view from the front right, fitted to the whole flight and what it was asked to
//! fly. The vehicle is drawn larger than life when it would be too small to see, and the legend
//! says by how much.
//!
//! Frame count and size are bounded: at most [`Animation::max_frames`] frames of
//! [`Animation::width`] × [`Animation::height`], whatever the flight's length (a 60 s flight at
//! the defaults is 400 frames of 640 × 480, about 10 MB at most).

use std::fmt::Write;

use super::figure::{at_least, FigureError};
use super::replay::{escape_html, Pose, Scene};
use crate::model::ModelKind;

/// How to animate a flight.
#[derive(Debug, Clone, PartialEq)]
pub struct Animation {
    /// Flight seconds per playback second (1: real time).
    pub speed: f64,
    /// Frames per playback second, at most (fewer when [`Animation::max_frames`] binds).
    pub fps: f64,
    /// The most frames an animation has.
    pub max_frames: usize,
    /// Frame width [px].
    pub width: u32,
    /// Frame height [px].
    pub height: u32,
}

impl Default for Animation {
    fn default() -> Self {
        Animation {
            speed: 1.0,
            fps: 20.0,
            max_frames: 400,
            width: 640,
            height: 480,
        }
    }
}

/// How long the last frame stays before the animation starts again [centiseconds].
pub const HOLD_CS: u16 = 100;

impl Animation {
    /// The flight times [s] of the frames of a flight `duration` [s] long: evenly spaced from
    /// its start (0) to its end, [`Animation::fps`] per playback second at
    /// [`Animation::speed`], at least 2 and at most [`Animation::max_frames`].
    pub fn frame_times(&self, duration: f64) -> Vec<f64> {
        let playback = duration / self.speed;
        let n =
            ((playback * self.fps).round().max(0.0) as usize + 1).clamp(2, self.max_frames.max(2));
        (0..n)
            .map(|i| duration * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// Each frame's delay [centiseconds] for `n` frames of a flight `duration` [s] long: the
    /// delays of all frames but the last add up to the playback time (duration / speed, to the
    /// centisecond), the last holds [`HOLD_CS`]. No delay is below 2 cs (browsers slow faster
    /// frames down to 10 cs).
    pub fn delays(&self, duration: f64, n: usize) -> Vec<u16> {
        let total = duration / self.speed * 100.0;
        let at = |i: usize| (total * i as f64 / (n - 1).max(1) as f64).round();
        let mut d: Vec<u16> = (0..n.saturating_sub(1))
            .map(|i| (at(i + 1) - at(i)).clamp(2.0, u16::MAX as f64) as u16)
            .collect();
        d.push(HOLD_CS);
        d
    }
}

/// Width of the legend column on the right [px].
const LEGEND_W: f64 = 170.0;
/// Colours: Okabe and Ito's, as the figures use.
const BLUE: &str = "#0072B2";
const VERMILION: &str = "#D55E00";
const GREEN: &str = "#009E73";
const PURPLE: &str = "#CC79A7";
const GRID: &str = "#d9d9d9";
/// The smallest arm a drawn vehicle has on screen [px].
const MIN_ARM_PX: f64 = 9.0;

/// The fixed view of an animation: a projection of world points to the frame's pixels.
struct View {
    kind: ModelKind,
    /// 3D: camera position, forward, right, up (unit vectors).
    cam: [[f64; 3]; 4],
    /// Pixels per projected unit, and the pixel of projected (0, 0).
    scale: f64,
    origin: (f64, f64),
    /// The vehicle is drawn this many times its size.
    vehicle_scale: f64,
    /// Floor height [m] (3D) and the grid: x and y ticks [m].
    floor: f64,
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// 2D: z ticks [m]; 3D: the z ruler's ticks.
    zs: Vec<f64>,
}

impl View {
    fn new(scene: &Scene, a: &Animation) -> View {
        let kind = scene.kind;
        let mut pts: Vec<[f64; 3]> = scene.poses.iter().map(|p| p.pos).collect();
        pts.extend(&scene.desired.path);
        pts.extend(&scene.desired.waypoints);
        let lo = |k: usize| pts.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
        let hi = |k: usize| pts.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
        let (mut min, mut max) = ([lo(0), lo(1), lo(2)], [hi(0), hi(1), hi(2)]);
        // The ground is in view when the flight comes near it; every span at least 0.5 m.
        min[2] = min[2].min(0.0);
        for k in 0..3 {
            let (a, b) = at_least(min[k], max[k], 0.5);
            (min[k], max[k]) = (a, b);
        }
        let step = nice_step((max[0] - min[0]).max(max[1] - min[1]).max(
            if kind == ModelKind::Quad2d {
                max[2] - min[2]
            } else {
                0.0
            },
        ));
        let ticks = |a: f64, b: f64| -> Vec<f64> {
            let (i0, i1) = ((a / step).floor() as i64, (b / step).ceil() as i64);
            (i0..=i1).map(|i| i as f64 * step).collect()
        };
        let (xs, ys, zs) = (
            ticks(min[0], max[0]),
            ticks(min[1], max[1]),
            ticks(min[2], max[2]),
        );
        let floor = min[2];
        let centre = [
            0.5 * (min[0] + max[0]),
            0.5 * (min[1] + max[1]),
            0.5 * (min[2] + max[2]),
        ];
        let radius = 0.5
            * ((max[0] - min[0]).powi(2) + (max[1] - min[1]).powi(2) + (max[2] - min[2]).powi(2))
                .sqrt();
        let (az, el) = (-55f64.to_radians(), 28f64.to_radians());
        let back = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
        let dist = 3.0 * radius;
        let pos = [
            centre[0] + dist * back[0],
            centre[1] + dist * back[1],
            centre[2] + dist * back[2],
        ];
        let fwd = back.map(|v| -v);
        let right = unit(cross(fwd, [0.0, 0.0, 1.0]));
        let up = cross(right, fwd);
        let mut view = View {
            kind,
            cam: [pos, fwd, right, up],
            scale: 1.0,
            origin: (0.0, 0.0),
            vehicle_scale: 1.0,
            floor,
            xs,
            ys,
            zs,
        };
        // Fit everything drawn (the flight, the grid and its ruler) in the plot area, one scale
        // for both screen axes.
        let mut fit: Vec<[f64; 3]> = pts.clone();
        let (gx, gy, gz) = (&view.xs, &view.ys, &view.zs);
        for &x in [gx[0], gx[gx.len() - 1]].iter() {
            for &y in [gy[0], gy[gy.len() - 1]].iter() {
                for &z in [floor, gz[gz.len() - 1]].iter() {
                    fit.push([x, y, z]);
                }
            }
        }
        if kind == ModelKind::Quad2d {
            fit.push([0.0, gy[0], gz[0]]);
            fit.push([0.0, gy[gy.len() - 1], gz[gz.len() - 1]]);
        }
        let uv: Vec<(f64, f64)> = fit.iter().map(|&p| view.project_unit(p)).collect();
        let (u0, u1) = minmax(uv.iter().map(|p| p.0));
        let (v0, v1) = minmax(uv.iter().map(|p| p.1));
        let (left, right_px, top, bottom) = match kind {
            ModelKind::Quad2d => (
                64.0,
                a.width as f64 - LEGEND_W - 10.0,
                62.0,
                a.height as f64 - 48.0,
            ),
            _ => (
                24.0,
                a.width as f64 - LEGEND_W - 10.0,
                66.0,
                a.height as f64 - 30.0,
            ),
        };
        let scale =
            ((right_px - left) / (u1 - u0).max(1e-9)).min((bottom - top) / (v1 - v0).max(1e-9));
        view.scale = scale;
        view.origin = (
            0.5 * (left + right_px) - scale * 0.5 * (u0 + u1),
            0.5 * (top + bottom) + scale * 0.5 * (v0 + v1),
        );
        // The vehicle's arm, on screen at the view's centre.
        let a0 = view.px(centre);
        let a1 = view.px([centre[0], centre[1] + scene.arm, centre[2]]);
        let arm_px = ((a1.0 - a0.0).powi(2) + (a1.1 - a0.1).powi(2))
            .sqrt()
            .max(1e-9);
        view.vehicle_scale = nice_up((MIN_ARM_PX / arm_px).max(1.0));
        view
    }

    /// World point → projected units (before the fit to pixels); v is up.
    fn project_unit(&self, p: [f64; 3]) -> (f64, f64) {
        match self.kind {
            ModelKind::Quad2d => (p[1], p[2]),
            _ => {
                let [c, f, r, u] = self.cam;
                let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
                let depth = dot(d, f).max(1e-6);
                (dot(d, r) / depth, dot(d, u) / depth)
            }
        }
    }

    /// World point → pixel.
    fn px(&self, p: [f64; 3]) -> (f64, f64) {
        let (u, v) = self.project_unit(p);
        (
            self.origin.0 + self.scale * u,
            self.origin.1 - self.scale * v,
        )
    }
}

/// The SVG of the frame at flight time `t` [s].
pub fn frame_svg(scene: &Scene, t: f64, a: &Animation) -> String {
    frame(scene, &View::new(scene, a), t, a)
}

fn frame(scene: &Scene, view: &View, t: f64, a: &Animation) -> String {
    let (w, h) = (a.width as f64, a.height as f64);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans"><rect width="{w}" height="{h}" fill="white"/>"#
    );
    match view.kind {
        ModelKind::Quad2d => plane_grid(&mut s, view, a),
        _ => floor_grid(&mut s, view),
    }
    // What was asked: the desired path dashed, the waypoints as triangles.
    if scene.desired.path.len() > 1 {
        polyline(
            &mut s,
            view,
            &scene.desired.path,
            "#000000",
            1.3,
            Some("7 5"),
        );
    }
    for &p in &scene.desired.waypoints {
        let (x, y) = view.px(p);
        triangle(&mut s, x, y);
    }
    // What was flown so far, from the start marker.
    let trail = scene.trail(t);
    polyline(&mut s, view, &trail, BLUE, 2.0, None);
    let (x0, y0) = view.px(scene.poses[0].pos);
    let _ = write!(
        s,
        r#"<circle cx="{x0:.1}" cy="{y0:.1}" r="5" fill="{GREEN}" stroke="white"/>"#
    );
    let pose = scene.pose_at(t);
    if view.kind == ModelKind::Quad3d {
        // The vehicle's shadow on the floor, and a plumb line to it, for depth.
        let foot = [pose.pos[0], pose.pos[1], view.floor];
        line(
            &mut s,
            view.px(pose.pos),
            view.px(foot),
            "#888888",
            1.0,
            Some("3 3"),
        );
        let (fx, fy) = view.px(foot);
        let _ = write!(
            s,
            r##"<ellipse cx="{fx:.1}" cy="{fy:.1}" rx="7" ry="3" fill="#888888" opacity="0.5"/>"##
        );
    }
    vehicle(&mut s, scene, view, &pose);
    header(&mut s, scene, t, a);
    legend(&mut s, scene, view, a);
    s.push_str("</svg>");
    s
}

/// The vehicle at `pose`: arms, rotor discs, thrust arrows along body z (length ∝ thrust /
/// hover thrust), and the body x axis.
fn vehicle(s: &mut String, scene: &Scene, view: &View, pose: &Pose) {
    let k = view.vehicle_scale;
    let at = |b: [f64; 3]| {
        let v = pose.to_world(b.map(|c| c * k));
        [pose.pos[0] + v[0], pose.pos[1] + v[1], pose.pos[2] + v[2]]
    };
    let centre = view.px(pose.pos);
    let body_z = pose.to_world([0.0, 0.0, 1.0]);
    let arrow_per_hover = 1.5 * scene.arm * k;
    for (i, r) in scene.rotors.iter().enumerate() {
        let hub = [r[0], r[1], 0.0];
        line(s, centre, view.px(at(hub)), "#333333", 3.0, None);
        // The disc, a polygon in the rotor plane.
        let rr = scene.rotor_radius;
        let mut d = String::new();
        for j in 0..24 {
            let a = j as f64 / 24.0 * std::f64::consts::TAU;
            let (x, y) = view.px(at([r[0] + rr * a.cos(), r[1] + rr * a.sin(), 0.0]));
            let _ = write!(d, "{x:.1},{y:.1} ");
        }
        let _ = write!(
            s,
            r##"<polygon points="{d}" fill="#56B4E9" fill-opacity="0.45" stroke="#333333" stroke-width="1"/>"##
        );
        if let Some(&f) = pose.thrust.get(i) {
            let len = arrow_per_hover * f / scene.hover_thrust;
            let base = at(hub);
            let tip = [
                base[0] + len * body_z[0],
                base[1] + len * body_z[1],
                base[2] + len * body_z[2],
            ];
            arrow(s, view.px(base), view.px(tip), VERMILION, 2.2);
        }
    }
    let nose = at([1.6 * scene.arm, 0.0, 0.0]);
    arrow(s, centre, view.px(nose), GREEN, 2.2);
    let _ = write!(
        s,
        r##"<circle cx="{:.1}" cy="{:.1}" r="3.5" fill="#333333"/>"##,
        centre.0, centre.1
    );
}

/// The 2D model's y–z plane: grid lines at the ticks, labelled, the ground, the axis names.
fn plane_grid(s: &mut String, view: &View, a: &Animation) {
    let (ys, zs) = (&view.ys, &view.zs);
    let (ylo, yhi, zlo, zhi) = (ys[0], ys[ys.len() - 1], zs[0], zs[zs.len() - 1]);
    for &y in ys {
        line(
            s,
            view.px([0.0, y, zlo]),
            view.px([0.0, y, zhi]),
            GRID,
            1.0,
            None,
        );
        let (x, py) = view.px([0.0, y, zlo]);
        text(s, x, py + 16.0, "middle", 12.0, &tick(y, ys));
    }
    for &z in zs {
        line(
            s,
            view.px([0.0, ylo, z]),
            view.px([0.0, yhi, z]),
            GRID,
            1.0,
            None,
        );
        let (x, py) = view.px([0.0, ylo, z]);
        text(s, x - 6.0, py + 4.0, "end", 12.0, &tick(z, zs));
    }
    if zlo <= 0.0 && zhi >= 0.0 {
        line(
            s,
            view.px([0.0, ylo, 0.0]),
            view.px([0.0, yhi, 0.0]),
            "#6b4f2a",
            2.5,
            None,
        );
    }
    let (x, y) = view.px([0.0, 0.5 * (ylo + yhi), zlo]);
    text(
        s,
        x,
        (y + 36.0).min(a.height as f64 - 6.0),
        "middle",
        13.0,
        "y [m]",
    );
    let (x, y) = view.px([0.0, ylo, 0.5 * (zlo + zhi)]);
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="{y:.1}" font-size="13" text-anchor="middle" transform="rotate(-90 {:.1} {y:.1})">z [m]</text>"#,
        x - 44.0,
        x - 44.0
    );
}

/// The 3D floor: a grid at the ticks with x and y labelled along the near edges and named,
/// and a z ruler at the left corner.
fn floor_grid(s: &mut String, view: &View) {
    let (xs, ys, zs, f) = (&view.xs, &view.ys, &view.zs, view.floor);
    let (xlo, xhi, ylo, yhi) = (xs[0], xs[xs.len() - 1], ys[0], ys[ys.len() - 1]);
    for (i, &x) in xs.iter().enumerate() {
        line(
            s,
            view.px([x, ylo, f]),
            view.px([x, yhi, f]),
            GRID,
            1.0,
            None,
        );
        // The corner's label would sit on the z ruler's foot.
        if i > 0 {
            let (px, py) = view.px([x, ylo, f]);
            text(s, px - 4.0, py + 15.0, "middle", 11.0, &tick(x, xs));
        }
    }
    for &y in ys {
        line(
            s,
            view.px([xlo, y, f]),
            view.px([xhi, y, f]),
            GRID,
            1.0,
            None,
        );
        let (px, py) = view.px([xhi, y, f]);
        text(s, px + 6.0, py + 12.0, "start", 11.0, &tick(y, ys));
    }
    let (px, py) = view.px([0.5 * (xlo + xhi), ylo, f]);
    text(s, px - 10.0, py + 32.0, "middle", 13.0, "x [m]");
    let (px, py) = view.px([xhi, 0.5 * (ylo + yhi), f]);
    text(s, px + 30.0, py + 30.0, "start", 13.0, "y [m]");
    // The z ruler at the left corner, beside the flight rather than behind it.
    let (zlo, zhi) = (f, zs[zs.len() - 1]);
    line(
        s,
        view.px([xlo, ylo, zlo]),
        view.px([xlo, ylo, zhi]),
        "#777777",
        1.2,
        None,
    );
    for &z in zs.iter().filter(|&&z| z >= zlo) {
        let (px, py) = view.px([xlo, ylo, z]);
        line(s, (px - 4.0, py), (px + 4.0, py), "#777777", 1.2, None);
        text(s, px - 7.0, py + 4.0, "end", 11.0, &tick(z, zs));
    }
    let (px, py) = view.px([xlo, ylo, zhi]);
    text(s, px, py - 10.0, "middle", 13.0, "z [m]");
}

/// The title, what flew, and the clock.
fn header(s: &mut String, scene: &Scene, t: f64, a: &Animation) {
    let w = a.width as f64;
    let _ = write!(
        s,
        r#"<text x="12" y="22" font-size="16" font-weight="bold">{}</text>"#,
        escape_html(&scene.title)
    );
    text(s, 12.0, 41.0, "start", 11.5, &scene.subtitle);
    let speed = if a.speed == 1.0 {
        "real time".to_string()
    } else {
        format!("{}× real time", short(a.speed))
    };
    let _ = write!(
        s,
        r#"<text x="{:.1}" y="22" font-size="16" text-anchor="end" font-weight="bold">t = {:.2} s</text>"#,
        w - 12.0,
        t
    );
    text(
        s,
        w - 12.0,
        41.0,
        "end",
        11.5,
        &format!("of {:.2} s, {speed}", scene.duration()),
    );
}

/// The legend column on the right.
fn legend(s: &mut String, scene: &Scene, view: &View, a: &Animation) {
    let x = a.width as f64 - LEGEND_W + 4.0;
    let mut y = 80.0;
    let mut entry = |s: &mut String, draw: &dyn Fn(&mut String, f64, f64), label: &str| {
        draw(s, x, y);
        text(s, x + 30.0, y + 4.0, "start", 12.0, label);
        y += 22.0;
    };
    entry(
        s,
        &|s, x, y| line(s, (x, y), (x + 24.0, y), BLUE, 2.0, None),
        "flown path",
    );
    if scene.desired.path.len() > 1 {
        entry(
            s,
            &|s, x, y| line(s, (x, y), (x + 24.0, y), "#000000", 1.3, Some("7 5")),
            "desired path",
        );
    }
    if !scene.desired.waypoints.is_empty() {
        entry(s, &|s, x, y| triangle(s, x + 12.0, y), "waypoint");
    }
    entry(
        s,
        &|s, x, y| {
            let _ = write!(
                s,
                r#"<circle cx="{:.1}" cy="{y:.1}" r="5" fill="{GREEN}"/>"#,
                x + 12.0
            );
        },
        "start",
    );
    if scene.poses.iter().any(|p| !p.thrust.is_empty()) {
        entry(
            s,
            &|s, x, y| arrow(s, (x + 12.0, y + 8.0), (x + 12.0, y - 9.0), VERMILION, 2.2),
            "rotor thrust",
        );
    }
    entry(
        s,
        &|s, x, y| arrow(s, (x, y), (x + 24.0, y), GREEN, 2.2),
        "body x (nose)",
    );
    y += 6.0;
    let k = view.vehicle_scale;
    let lines = [
        "hover thrust = 1.5 arms".to_string(),
        if k > 1.0 {
            format!("vehicle drawn ×{}", short(k))
        } else {
            "vehicle to scale".into()
        },
    ];
    for l in lines {
        text(s, x, y, "start", 11.0, &l);
        y += 17.0;
    }
}

/// A waypoint: an open triangle centred on (`x`, `y`), as the path figures mark them.
fn triangle(s: &mut String, x: f64, y: f64) {
    let _ = write!(
        s,
        r#"<polygon points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="none" stroke="{PURPLE}" stroke-width="2" stroke-linejoin="round"/>"#,
        x,
        y - 6.0,
        x + 5.5,
        y + 4.0,
        x - 5.5,
        y + 4.0
    );
}

fn polyline(
    s: &mut String,
    view: &View,
    pts: &[[f64; 3]],
    colour: &str,
    width: f64,
    dash: Option<&str>,
) {
    let mut p = String::with_capacity(pts.len() * 14);
    for &q in pts {
        let (x, y) = view.px(q);
        let _ = write!(p, "{x:.1},{y:.1} ");
    }
    let dash = dash.map_or(String::new(), |d| format!(r#" stroke-dasharray="{d}""#));
    let _ = write!(
        s,
        r#"<polyline points="{p}" fill="none" stroke="{colour}" stroke-width="{width}" stroke-linejoin="round"{dash}/>"#
    );
}

fn line(
    s: &mut String,
    a: (f64, f64),
    b: (f64, f64),
    colour: &str,
    width: f64,
    dash: Option<&str>,
) {
    let dash = dash.map_or(String::new(), |d| format!(r#" stroke-dasharray="{d}""#));
    let _ = write!(
        s,
        r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="{width}" stroke-linecap="round"{dash}/>"#,
        a.0, a.1, b.0, b.1
    );
}

/// A line from `a` to `b` with a head at `b` (none when shorter than 2 px).
fn arrow(s: &mut String, a: (f64, f64), b: (f64, f64), colour: &str, width: f64) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = (dx * dx + dy * dy).sqrt();
    if len < 2.0 {
        return;
    }
    line(s, a, b, colour, width, None);
    let (ux, uy) = (dx / len, dy / len);
    let head = 7.0f64.min(0.5 * len);
    let (p1, p2) = (
        (
            b.0 - head * ux + 0.5 * head * uy,
            b.1 - head * uy - 0.5 * head * ux,
        ),
        (
            b.0 - head * ux - 0.5 * head * uy,
            b.1 - head * uy + 0.5 * head * ux,
        ),
    );
    let _ = write!(
        s,
        r#"<polygon points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="{colour}"/>"#,
        b.0, b.1, p1.0, p1.1, p2.0, p2.1
    );
}

fn text(s: &mut String, x: f64, y: f64, anchor: &str, size: f64, t: &str) {
    let _ = write!(
        s,
        r#"<text x="{x:.1}" y="{y:.1}" font-size="{size}" text-anchor="{anchor}">{}</text>"#,
        escape_html(t)
    );
}

/// A tick label: as many decimals as the tick step needs, a proper minus sign.
fn tick(v: f64, ticks: &[f64]) -> String {
    let step = if ticks.len() > 1 {
        (ticks[1] - ticks[0]).abs()
    } else {
        1.0
    };
    let decimals = (-(step.log10()).floor()).clamp(0.0, 6.0) as usize;
    let v = if v.abs() < 1e-9 * step { 0.0 } else { v };
    format!("{v:.decimals$}").replace('-', "−")
}

/// `v` in as few digits as it needs ("2", "0.5").
fn short(v: f64) -> String {
    let s = format!("{v:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A tick step of 1, 2 or 5 × 10ⁿ giving about five intervals over `span`.
fn nice_step(span: f64) -> f64 {
    let raw = span.max(1e-9) / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

/// The least of 1, 2, 5 × 10ⁿ at or above `v` (≥ 1).
fn nice_up(v: f64) -> f64 {
    let p = 10f64.powf(v.log10().floor());
    for m in [1.0, 2.0, 5.0, 10.0] {
        if m * p >= v * (1.0 - 1e-12) {
            return m * p;
        }
    }
    10.0 * p
}

fn minmax(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    })
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    a.map(|v| v / n)
}

/// The frame at flight time `t` [s] as RGBA pixels (`width` × `height`, row by row).
pub fn frame_rgba(scene: &Scene, t: f64, a: &Animation) -> Result<Vec<u8>, FigureError> {
    rgba(scene, &View::new(scene, a), t, a)
}

fn rgba(scene: &Scene, view: &View, t: f64, a: &Animation) -> Result<Vec<u8>, FigureError> {
    let svg = frame(scene, view, t, a);
    #[cfg(feature = "figures")]
    return super::render::rasterise(&svg, a.width, a.height).map_err(|message| {
        FigureError::Draw {
            title: format!("{} animation", scene.title),
            message,
        }
    });
    #[cfg(not(feature = "figures"))]
    {
        let _ = svg;
        Err(FigureError::Disabled(format!("{} animation", scene.title)))
    }
}

/// The animated GIF of `scene`: frames at [`Animation::frame_times`] with
/// [`Animation::delays`], looping forever. `progress` is called with each frame's number
/// (from 1) and the frame count.
pub fn gif(
    scene: &Scene,
    a: &Animation,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<u8>, FigureError> {
    #[cfg(not(feature = "figures"))]
    {
        let _ = (a, progress);
        Err(FigureError::Disabled(format!("{} animation", scene.title)))
    }
    #[cfg(feature = "figures")]
    {
        let err = |e: String| FigureError::Draw {
            title: format!("{} animation", scene.title),
            message: e,
        };
        if !(a.speed > 0.0 && a.speed.is_finite()) {
            return Err(err(format!(
                "the playback speed must be positive, not {}",
                a.speed
            )));
        }
        let (w, h) = (
            u16::try_from(a.width).map_err(|_| err("frame too wide".into()))?,
            u16::try_from(a.height).map_err(|_| err("frame too tall".into()))?,
        );
        let view = View::new(scene, a);
        let times = a.frame_times(scene.duration());
        let delays = a.delays(scene.duration(), times.len());
        let mut enc = gif::Encoder::new(Vec::new(), w, h, &[]).map_err(|e| err(e.to_string()))?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(|e| err(e.to_string()))?;
        for (i, (&t, &delay)) in times.iter().zip(&delays).enumerate() {
            let mut px = rgba(scene, &view, scene.t[0] + t, a)?;
            // NeuQuant at speed 10 (of 1–30): smooth anti-aliased edges, a few ms a frame.
            let mut frame = gif::Frame::from_rgba_speed(w, h, &mut px, 10);
            frame.delay = delay;
            enc.write_frame(&frame).map_err(|e| err(e.to_string()))?;
            progress(i + 1, times.len());
        }
        enc.into_inner().map_err(|e| err(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{quad2d, quad3d, Vehicle};
    use crate::report::layouts::Desired;
    use crate::trajectory::Trajectory;

    /// A 3D flight round a circle of radius 1 m at 1 m height, `duration` s long, one lap
    /// every 6 s, level, motors at hover.
    fn circle(duration: f64) -> Scene {
        let v = Vehicle::crazyflie();
        let w = (v.mass * 9.81 / 4.0 / v.k_f).sqrt();
        let mut tr = Trajectory::new("rk4", quad3d::COLUMNS.to_vec(), Vec::new());
        let n = (duration * 10.0) as usize;
        for i in 0..=n {
            let t = duration * i as f64 / n as f64;
            let a = std::f64::consts::TAU * t / 6.0;
            tr.t.push(t);
            tr.x.extend([a.cos(), a.sin(), 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
            tr.x.extend([0.0, 0.0, 0.0, w, w, w, w]);
        }
        let rotors = quad3d::Layout::X.rotor_positions(v.arm);
        let desired = Desired {
            path: (0..=60)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / 60.0;
                    [a.cos(), a.sin(), 1.0]
                })
                .collect(),
            waypoints: Vec::new(),
        };
        Scene::new(
            ("circle", "test"),
            ModelKind::Quad3d,
            &tr,
            &desired,
            &v,
            (rotors, 9.81),
        )
        .unwrap()
    }

    #[test]
    fn frames_are_evenly_spaced_bounded_and_last_the_playback_time() {
        let a = Animation::default();
        // 12 s in real time at 20 frames/s: 241 frames 50 ms apart, 12 s in all.
        let t = a.frame_times(12.0);
        assert_eq!(t.len(), 241);
        assert_eq!((t[0], t[240]), (0.0, 12.0));
        let d = a.delays(12.0, t.len());
        assert!(d[..240].iter().all(|&d| d == 5));
        assert_eq!(d[240], HOLD_CS);
        // At twice the speed, half the frames and half the time.
        let fast = Animation {
            speed: 2.0,
            ..Animation::default()
        };
        let t = fast.frame_times(12.0);
        assert_eq!(t.len(), 121);
        let d = fast.delays(12.0, t.len());
        assert_eq!(d[..120].iter().map(|&d| d as u32).sum::<u32>(), 600);
        // A long flight: at most 400 frames, still lasting its playback time.
        for (duration, speed) in [(60.0, 1.0), (3600.0, 1.0), (7.3, 0.37), (0.01, 5.0)] {
            let a = Animation {
                speed,
                ..Animation::default()
            };
            let t = a.frame_times(duration);
            assert!((2..=400).contains(&t.len()), "{} frames", t.len());
            let d = a.delays(duration, t.len());
            let total: u32 = d[..d.len() - 1].iter().map(|&d| d as u32).sum();
            let want = (duration / speed * 100.0).round() as u32;
            // Each delay is at least 2 cs (a very short flight is slowed to that).
            assert!(
                total == want || total == 2 * (t.len() as u32 - 1),
                "{total} vs {want}"
            );
            assert!(d.iter().all(|&d| d >= 2));
        }
    }

    #[test]
    fn a_frame_draws_the_vehicle_where_it_is_and_the_trail_grows() {
        let s = circle(6.0);
        let a = Animation::default();
        let view = View::new(&s, &a);
        for t in [0.0, 1.5, 4.0] {
            let px = rgba(&s, &view, t, &a).unwrap();
            let (x, y) = view.px(s.pose_at(t).pos);
            // The body's centre is a dark dot (#333333) at the vehicle's pixel.
            let i = 4 * (y.round() as usize * a.width as usize + x.round() as usize);
            assert!(
                px[i] < 90 && px[i + 1] < 90 && px[i + 2] < 90,
                "t = {t}: {:?}",
                &px[i..i + 3]
            );
            // And the frame is inside the picture, clear of the legend column.
            assert!(x > 0.0 && x < a.width as f64 - LEGEND_W && y > 50.0 && y < a.height as f64);
        }
        let points = |t: f64| {
            let svg = frame_svg(&s, t, &a);
            let i = svg.find(&format!(r#"stroke="{BLUE}""#)).unwrap();
            let start = svg[..i].rfind("points=\"").unwrap();
            svg[start..i].split(' ').filter(|p| p.contains(',')).count()
        };
        assert!(points(1.0) < points(3.0) && points(3.0) < points(6.0));
        // The legend gives the vehicle's scale, and the drawn arm is at least MIN_ARM_PX.
        let svg = frame_svg(&s, 0.0, &a);
        let k = view.vehicle_scale;
        assert!(
            k > 1.0 && svg.contains(&format!("vehicle drawn ×{}", short(k))),
            "{k}"
        );
        let c = view.px([0.0, 0.0, 1.0]);
        let e = view.px([0.0, k * s.arm, 1.0]);
        assert!(((e.0 - c.0).powi(2) + (e.1 - c.1).powi(2)).sqrt() >= 0.8 * MIN_ARM_PX);
    }

    #[test]
    fn the_planar_view_is_the_y_z_plane_at_one_scale() {
        let v = Vehicle::crazyflie();
        let mut tr = Trajectory::new("ode45", quad2d::STATE.to_vec(), Vec::new());
        for (t, y, z) in [(0.0, 0.0, 0.0), (5.0, 3.0, 1.0)] {
            tr.t.push(t);
            tr.x.extend([y, z, 0.0, 0.0, 0.0, 0.0]);
        }
        let s = Scene::new(
            ("p", "2D"),
            ModelKind::Quad2d,
            &tr,
            &Desired::default(),
            &v,
            ([[0.0; 2]; 4], 9.81),
        )
        .unwrap();
        let view = View::new(&s, &Animation::default());
        let o = view.px([0.0, 0.0, 0.0]);
        let y = view.px([0.0, 1.0, 0.0]);
        let z = view.px([0.0, 0.0, 1.0]);
        assert!((y.0 - o.0 - (o.1 - z.1)).abs() < 1e-9 && y.0 > o.0 && z.1 < o.1);
        assert!((y.1 - o.1).abs() < 1e-9 && (z.0 - o.0).abs() < 1e-9);
        // x does not move a point.
        assert_eq!(view.px([5.0, 1.0, 1.0]), view.px([0.0, 1.0, 1.0]));
    }

    #[test]
    fn the_gif_loops_and_its_frames_last_the_flight() {
        // A 60 s flight with at most 40 small frames.
        let s = circle(60.0);
        let a = Animation {
            max_frames: 40,
            width: 200,
            height: 150,
            ..Animation::default()
        };
        let mut seen = 0;
        let bytes = gif(&s, &a, &mut |i, n| {
            assert_eq!((i, n), (seen + 1, 40));
            seen = i;
        })
        .unwrap();
        assert_eq!(seen, 40);
        assert_eq!(&bytes[..6], b"GIF89a");
        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::RGBA);
        let mut d = opts.read_info(bytes.as_slice()).unwrap();
        assert_eq!(d.repeat(), gif::Repeat::Infinite);
        let (mut delays, mut frames) = (Vec::new(), Vec::new());
        while let Some(f) = d.read_next_frame().unwrap() {
            assert_eq!((f.width, f.height), (200, 150));
            delays.push(f.delay as u32);
            frames.push(f.buffer.to_vec());
        }
        assert_eq!(frames.len(), 40);
        assert_eq!(delays[..39].iter().sum::<u32>(), 6000);
        assert_ne!(frames[0], frames[39]);
        // Bounded: no more than raw 8-bit frames would take.
        assert!(bytes.len() < 40 * 200 * 150, "{} bytes", bytes.len());
        // A speed of zero is refused, not divided by.
        let zero = Animation { speed: 0.0, ..a };
        assert!(gif(&s, &zero, &mut |_, _| {}).is_err());
    }
}

//! Drawing figures with plotters (cargo feature `figures`).
//!
//! plotters draws a figure as SVG ([`svg`]); a PNG ([`png`]) is that SVG rasterised by resvg,
//! which anti-aliases lines, markers and text (plotters' own bitmap backend does not), with the
//! embedded DejaVu fonts loaded into its font database: no system font is looked up, and the
//! PNG shows what the SVG shows.

use std::sync::{Arc, Once, OnceLock};

use plotters::coord::Shift;
use plotters::prelude::*;
use resvg::{tiny_skia, usvg};

use super::figure::{at_least, Figure, FigureError, Marker, Panel, Path3d, Style};

/// Font family name under which the embedded DejaVu Sans is registered.
const FONT: &str = "sans-serif";

/// plotters draws on a canvas this many times the figure's size, with every length scaled
/// alike, and the SVG's `viewBox` maps it back: plotters places everything on whole pixels,
/// which on the figure's own grid makes anti-aliased lines visibly kinked.
const S: u32 = 4;
/// [`S`] as a float.
const SF: f64 = S as f64;

/// Colours of successive series (Okabe and Ito's colour-blind-safe palette: blue, vermilion,
/// green, reddish purple, then black).
const PALETTE: [RGBColor; 5] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(0, 0, 0),
];

fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The DejaVu bytes are valid fonts; registration cannot fail for them.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// resvg's font database: the embedded DejaVu Sans, regular and bold, as the generic
/// `sans-serif` family (the one plotters' SVG names) and as the default font.
fn fontdb() -> Arc<usvg::fontdb::Database> {
    static DB: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = usvg::fontdb::Database::new();
        for bytes in [dejavu::sans::regular(), dejavu::sans::bold()] {
            db.load_font_source(usvg::fontdb::Source::Binary(Arc::new(bytes)));
        }
        db.set_sans_serif_family("DejaVu Sans");
        Arc::new(db)
    })
    .clone()
}

/// The figure as PNG bytes (checked by the caller): its SVG, rasterised.
pub(super) fn png(fig: &Figure) -> Result<Vec<u8>, FigureError> {
    let svg = svg(fig)?;
    let (w, h) = (fig.width, fig.height);
    let rgba = rasterise(&svg, w, h).map_err(|e| fig.draw_err(e))?;
    // Opaque everywhere (a white background under everything), so the alpha can go.
    let rgb: Vec<u8> = rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(|e| fig.draw_err(e))?;
        writer.write_image_data(&rgb).map_err(|e| fig.draw_err(e))?;
    }
    Ok(out)
}

/// The SVG document `svg` drawn on a white `w`×`h` canvas by resvg, its text in the embedded
/// DejaVu fonts: RGBA bytes, row by row, opaque everywhere (so the premultiplied RGBA that
/// tiny-skia keeps is plain RGBA).
pub(super) fn rasterise(svg: &str, w: u32, h: u32) -> Result<Vec<u8>, String> {
    let opt = usvg::Options {
        font_family: "DejaVu Sans".into(),
        fontdb: fontdb(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| e.to_string())?;
    let mut pixmap =
        tiny_skia::Pixmap::new(w, h).ok_or_else(|| format!("cannot make a {w}×{h} image"))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::identity(),
        &mut pixmap.as_mut(),
    );
    Ok(pixmap.take())
}

/// The figure as an SVG document (checked by the caller).
pub(super) fn svg(fig: &Figure) -> Result<String, FigureError> {
    register_fonts();
    let mut s = String::new();
    {
        let (w, h) = (fig.width.saturating_mul(S), fig.height.saturating_mul(S));
        let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| fig.draw_err(e))?;
    }
    // The document's size is the figure's; its viewBox keeps the canvas's.
    let (w, h) = (fig.width.saturating_mul(S), fig.height.saturating_mul(S));
    let canvas = format!("<svg width=\"{w}\" height=\"{h}\"");
    if !s.starts_with(&canvas) {
        return Err(fig.draw_err("unexpected SVG header from plotters"));
    }
    s.replace_range(
        ..canvas.len(),
        &format!("<svg width=\"{}\" height=\"{}\"", fig.width, fig.height),
    );
    Ok(s)
}

impl Figure {
    fn draw_err<E: std::fmt::Display>(&self, e: E) -> FigureError {
        FigureError::Draw {
            title: self.title.clone(),
            message: e.to_string(),
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), FigureError> {
        let e = |err| self.draw_err(err);
        root.fill(&WHITE).map_err(e)?;
        let body = titled(
            root,
            &self.title,
            (FONT, 26.0 * SF).into_font().style(FontStyle::Bold),
        )
        .map_err(e)?;
        let body = match &self.note {
            Some(note) => {
                let lines: Vec<&str> = note.lines().collect();
                let (_, height) = body.dim_in_pixel();
                let foot_h = (10 + 20 * lines.len() as u32) * S;
                let (main, foot) = body.split_vertically(height.saturating_sub(foot_h));
                let style = (FONT, 15.0 * SF)
                    .into_font()
                    .color(&BLACK.mix(0.75))
                    .into_text_style(&foot);
                for (i, line) in lines.iter().enumerate() {
                    let at = (16 * S as i32, (6 + 20 * i as i32) * S as i32);
                    foot.draw_text(line, &style, at).map_err(e)?;
                }
                main
            }
            None => body,
        };
        // Heights by weight; the 3D view, if any, by its own.
        let mut weights: Vec<f64> = self.panels.iter().map(|p| p.weight).collect();
        if let Some(p) = &self.path3d {
            weights.push(p.weight);
        } else if weights.is_empty() {
            weights.push(1.0);
        }
        let (_, height) = body.dim_in_pixel();
        let areas = body.split_by_breakpoints([] as [i32; 0], breakpoints(&weights, height));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            self.draw_panel(panel, area)?;
        }
        if let (Some(p), Some(area)) = (&self.path3d, areas.last()) {
            self.draw_path3d(p, area)?;
        }
        Ok(())
    }

    fn draw_path3d<DB: DrawingBackend>(
        &self,
        p: &Path3d,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), FigureError> {
        let e = |err| self.draw_err(err);
        // The view on the left, its legend in a column beside it.
        let (w, h) = area.dim_in_pixel();
        let legend_w = (240 * S).min(w / 3);
        let (view, side) = area.split_horizontally(w - legend_w);
        let all = || p.points.iter().chain(&p.desired).chain(&p.waypoints);
        let axis = |k: usize| range(all().map(|q| q[k]), 0.05);
        // x and y at one scale: both span the larger of their spans.
        let (x, y) = (axis(0), axis(1));
        let span = (x.1 - x.0).max(y.1 - y.0);
        let (x, y) = (at_least(x.0, x.1, span), at_least(y.0, y.1, span));
        let z = axis(2);
        let z = at_least(z.0, z.1, p.min_z_span);
        // plotters' 3D charts have y up; ours has z up, so y and z swap places.
        let mut chart = ChartBuilder::on(&view)
            .caption(&p.title, (FONT, 19.0 * SF))
            .margin(20 * S)
            .build_cartesian_3d(x.0..x.1, z.0..z.1, y.0..y.1)
            .map_err(e)?;
        chart.with_projection(|mut m| {
            m.pitch = 0.45;
            m.yaw = 0.65;
            m.scale = 0.85;
            m.into_matrix()
        });
        let xf = |v: &f64| tick_label(*v, x.1 - x.0);
        let yf = |v: &f64| tick_label(*v, z.1 - z.0);
        let zf = |v: &f64| tick_label(*v, y.1 - y.0);
        chart
            .configure_axes()
            .label_style((FONT, 13.0 * SF))
            .x_formatter(&xf)
            .y_formatter(&yf)
            .z_formatter(&zf)
            .bold_grid_style(BLACK.mix(0.2).stroke_width(S))
            .light_grid_style(BLACK.mix(0.08).stroke_width(S))
            .axis_panel_style(BLACK.mix(0.03))
            .max_light_lines(4)
            .draw()
            .map_err(e)?;
        // The axes' names beyond their tick labels (x along the front edge, y along the right
        // one, z above the vertical edge), in the axes' own coordinates.
        let name_font = (FONT, 15.0 * SF).into_font().color(&BLACK.mix(0.8));
        let (xs, ys, zs) = (x.1 - x.0, y.1 - y.0, z.1 - z.0);
        let names = [
            ("x [m]", (x.0 + 0.5 * xs, z.0, y.1 + 0.32 * ys)),
            ("y [m]", (x.1 + 0.3 * xs, z.0, y.0 + 0.5 * ys)),
            ("z [m]", (x.0, z.1 + 0.08 * zs, y.1)),
        ];
        for (name, at) in names {
            chart
                .draw_series(std::iter::once(Text::new(name, at, name_font.clone())))
                .map_err(e)?;
        }
        let swap = |q: &[f64; 3]| (q[0], q[2], q[1]);
        // The entries in order, each coloured by its place as a panel's series are: flown
        // path, desired path and waypoints where there are any, start, end.
        #[derive(Clone, Copy, PartialEq)]
        enum Entry {
            Flown,
            Desired,
            Waypoints,
            Start,
            End,
        }
        let mut entries = vec![(p.label.as_str(), Entry::Flown)];
        if !p.desired.is_empty() {
            entries.push(("desired path", Entry::Desired));
        }
        if !p.waypoints.is_empty() {
            entries.push(("waypoints", Entry::Waypoints));
        }
        entries.extend([("start", Entry::Start), ("end", Entry::End)]);
        let color_of = |kind: Entry| {
            let k = entries.iter().position(|e| e.1 == kind).unwrap_or(0);
            PALETTE[k % PALETTE.len()]
        };
        let flown = color_of(Entry::Flown);
        chart
            .draw_series(LineSeries::new(
                p.points.iter().map(swap),
                flown.stroke_width(2 * S),
            ))
            .map_err(e)?;
        let desired = color_of(Entry::Desired);
        if !p.desired.is_empty() {
            draw_dashed(
                chart.plotting_area(),
                p.desired.iter().map(swap),
                desired.stroke_width(2 * S),
            )
            .map_err(e)?;
        }
        let waypoint = color_of(Entry::Waypoints);
        chart
            .draw_series(
                p.waypoints
                    .iter()
                    .map(|q| TriangleMarker::new(swap(q), MARKER_R + S as i32, waypoint.filled())),
            )
            .map_err(e)?;
        let (start, end) = (color_of(Entry::Start), color_of(Entry::End));
        let r = MARKER_R;
        if let (Some(a), Some(b)) = (p.points.first(), p.points.last()) {
            chart
                .draw_series(std::iter::once(Circle::new(swap(a), r, start.filled())))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at(swap(b)) + Rectangle::new([(-r, -r), (r, r)], end.filled()),
                ))
                .map_err(e)?;
        }
        // The legend, by hand, in its column: an icon and a label per entry, centred.
        let row = (LEGEND_FONT * 1.6) as i32;
        let top = (h as i32 - row * entries.len() as i32) / 2;
        let text = (FONT, LEGEND_FONT).into_font().color(&BLACK).pos(
            plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Center,
            ),
        );
        let x0 = 4 * S as i32;
        let icon = 30 * S as i32;
        for (k, (label, kind)) in entries.iter().enumerate() {
            let yk = top + row * k as i32 + row / 2;
            let c = x0 + icon / 2;
            match kind {
                Entry::Flown => side.draw(&PathElement::new(
                    vec![(x0, yk), (x0 + icon, yk)],
                    flown.stroke_width(2 * S),
                )),
                Entry::Desired => {
                    let d = 12 * S as i32;
                    side.draw(&PathElement::new(
                        vec![(x0, yk), (x0 + d, yk)],
                        desired.stroke_width(2 * S),
                    ))
                    .and_then(|_| {
                        side.draw(&PathElement::new(
                            vec![(x0 + icon - d, yk), (x0 + icon, yk)],
                            desired.stroke_width(2 * S),
                        ))
                    })
                }
                Entry::Waypoints => side.draw(&TriangleMarker::new(
                    (c, yk),
                    r + S as i32,
                    waypoint.filled(),
                )),
                Entry::Start => side.draw(&Circle::new((c, yk), r, start.filled())),
                Entry::End => side.draw(&Rectangle::new(
                    [(c - r, yk - r), (c + r, yk + r)],
                    end.filled(),
                )),
            }
            .map_err(e)?;
            side.draw(&Text::new(
                label.to_string(),
                (x0 + icon + 8 * S as i32, yk),
                text.clone(),
            ))
            .map_err(e)?;
        }
        Ok(())
    }

    fn draw_panel<DB: DrawingBackend>(
        &self,
        panel: &Panel,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), FigureError> {
        let e = |err| self.draw_err(err);
        let x_pad = if panel.equal_aspect { 0.05 } else { 0.0 };
        let (x0, x1) = range(panel.series.iter().flat_map(|s| s.x.iter().copied()), x_pad);
        let (y0, y1) = match panel.y_range {
            Some((lo, hi)) if lo.is_finite() && hi.is_finite() && lo < hi => (lo, hi),
            _ => range(panel.series.iter().flat_map(|s| s.y.iter().copied()), 0.08),
        };
        let (y0, y1) = at_least(y0, y1, panel.min_y_span);
        // The caption and margins first, so that the plotting area's size is known before the
        // chart is built: the legend's place, and the y range's room for it, depend on it.
        let inner = titled(
            &area.margin(10 * S, 10 * S, 10 * S, 28 * S),
            &panel.title,
            (FONT, 19.0 * SF).into_font(),
        )
        .map_err(e)?;
        let (iw, ih) = inner.dim_in_pixel();
        let plot_px = (
            iw.saturating_sub(Y_LABEL_AREA).max(1),
            ih.saturating_sub(X_LABEL_AREA).max(1),
        );
        let ((x0, x1), (y0, y1)) = if panel.equal_aspect {
            equal_scale((x0, x1), (y0, y1), plot_px)
        } else {
            ((x0, x1), (y0, y1))
        };
        let has_legend = panel.series.iter().any(|s| !s.label.is_empty());
        let (corner, y1) = if has_legend {
            legend_place(panel, plot_px, (x0, x1), (y0, y1))
        } else {
            ((0, 0), y1)
        };
        // Room made for the legend keeps the scale equal (x widens with y).
        let ((x0, x1), (y0, y1)) = if panel.equal_aspect {
            equal_scale((x0, x1), (y0, y1), plot_px)
        } else {
            ((x0, x1), (y0, y1))
        };
        let mut chart = ChartBuilder::on(&inner)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        let xfmt = |v: &f64| tick_label(*v, x1 - x0);
        let integer_y = panel.integer_y;
        let yfmt = |v: &f64| {
            if integer_y {
                format!("{v:.0}")
            } else {
                tick_label(*v, y1 - y0)
            }
        };
        let mut y_labels = if plot_px.1 < 150 * S { 4 } else { 6 };
        if integer_y {
            // No more ticks than whole numbers in the range, so the step is at least 1 (the
            // tick values are plotters' 1-2-5 steps, whole numbers from 1 up).
            y_labels = y_labels.min((y1 - y0).floor().max(1.0) as usize + 1);
        }
        chart
            .configure_mesh()
            .x_desc(&panel.x_label)
            .y_desc(&panel.y_label)
            .x_labels(8)
            .y_labels(y_labels)
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt)
            .label_style((FONT, 14.0 * SF))
            .axis_desc_style((FONT, 16.0 * SF))
            .axis_style(BLACK.stroke_width(S))
            .set_all_tick_mark_size(5 * S)
            .bold_line_style(BLACK.mix(0.12).stroke_width(S))
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(e)?;

        for v in &panel.vlines {
            let grey = BLACK.mix(0.45);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(v.x, y0), (v.x, y1)],
                    6 * S,
                    4 * S,
                    grey.stroke_width(S),
                ))
                .map_err(e)?;
            // Beside the line's top, a few pixels to its right.
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((v.x, y1))
                        + Text::new(
                            v.label.trim_start().to_string(),
                            (4 * S as i32, 0),
                            (FONT, 13.0 * SF).into_font().color(&grey),
                        ),
                ))
                .map_err(e)?;
        }

        let lines = panel
            .series
            .iter()
            .filter(|s| s.style == Style::Line)
            .count() as u32;
        let mut line_no = 0u32;
        for (i, s) in panel.series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let pts: Vec<(f64, f64)> = s.x.iter().copied().zip(s.y.iter().copied()).collect();
            match s.style {
                Style::Line => {
                    // Earlier lines are drawn wider, so a curve that coincides with a later one
                    // still shows as a coloured edge around it.
                    let width = (2 + (lines - 1 - line_no)) * S;
                    line_no += 1;
                    chart
                        .draw_series(LineSeries::new(pts, color.stroke_width(width)))
                        .map_err(e)?
                        .label(&s.label)
                        .legend(move |(x, y)| {
                            PathElement::new(
                                vec![(x, y), (x + 24 * S as i32, y)],
                                color.stroke_width(width),
                            )
                        });
                }
                Style::Dashed => {
                    let style = color.stroke_width(2 * S);
                    let (d, gap) = (8 * S as i32, 5 * S as i32);
                    draw_dashed(chart.plotting_area(), pts.into_iter(), style).map_err(e)?;
                    chart
                        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                        .map_err(e)?
                        .label(&s.label)
                        .legend(move |(x, y)| {
                            EmptyElement::at((x, y))
                                + PathElement::new(vec![(0, 0), (d, 0)], style)
                                + PathElement::new(vec![(d + gap, 0), (2 * d + gap, 0)], style)
                        });
                }
                Style::Points(m) => {
                    let r = MARKER_R;
                    let fill = color.filled();
                    let cross = color.stroke_width(S * 3 / 2);
                    let c = 12 * S as i32;
                    match m {
                        Marker::Circle => chart
                            .draw_series(pts.iter().map(|&p| Circle::new(p, r, fill)))
                            .map_err(e)?
                            .label(&s.label)
                            .legend(move |(x, y)| Circle::new((x + c, y), r, fill)),
                        Marker::Square => chart
                            .draw_series(pts.iter().map(|&p| {
                                EmptyElement::at(p) + Rectangle::new([(-r, -r), (r, r)], fill)
                            }))
                            .map_err(e)?
                            .label(&s.label)
                            .legend(move |(x, y)| {
                                Rectangle::new([(x + c - r, y - r), (x + c + r, y + r)], fill)
                            }),
                        Marker::Triangle => chart
                            .draw_series(
                                pts.iter()
                                    .map(|&p| TriangleMarker::new(p, r + S as i32, fill)),
                            )
                            .map_err(e)?
                            .label(&s.label)
                            .legend(move |(x, y)| {
                                TriangleMarker::new((x + c, y), r + S as i32, fill)
                            }),
                        Marker::Cross => chart
                            .draw_series(pts.iter().map(|&p| Cross::new(p, r, cross)))
                            .map_err(e)?
                            .label(&s.label)
                            .legend(move |(x, y)| Cross::new((x + c, y), r, cross)),
                    };
                }
                Style::Markers => {
                    chart
                        .draw_series(LineSeries::new(pts.clone(), color.mix(0.6).stroke_width(S)))
                        .map_err(e)?;
                    chart
                        .draw_series(
                            pts.iter()
                                .map(|&p| Circle::new(p, 4 * S, color.stroke_width(S))),
                        )
                        .map_err(e)?
                        .label(&s.label)
                        .legend(move |(x, y)| {
                            let r = 12 * S as i32;
                            EmptyElement::at((x + r, y))
                                + Circle::new((0, 0), 4 * S, color.stroke_width(S))
                                + PathElement::new(
                                    vec![(-r, 0), (r, 0)],
                                    color.mix(0.6).stroke_width(S),
                                )
                        });
                }
            }
        }
        if has_legend {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::Coordinate(corner.0, corner.1))
                .margin(LEGEND_MARGIN as u32)
                .legend_area_size(LEGEND_ICON as u32)
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK.mix(0.4).stroke_width(S))
                .label_font((FONT, LEGEND_FONT))
                .draw()
                .map_err(e)?;
        }
        Ok(())
    }
}

/// Radius of a [`Style::Points`] marker [canvas px].
const MARKER_R: i32 = 5 * S as i32;

/// Lengths of a dashed line's dashes and gaps [canvas px].
const DASH: f64 = 8.0 * SF;
const GAP: f64 = 5.0 * SF;

/// The curve through `pts` drawn dashed on `area`, the dashes laid along its length on the
/// canvas (plotters' `DashedLineSeries` restarts its pattern at every point, so a densely
/// sampled curve comes out solid).
fn draw_dashed<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    pts: impl Iterator<Item = CT::From>,
    style: ShapeStyle,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let base = area.get_base_pixel();
    let px: Vec<(f64, f64)> = pts
        .map(|p| {
            let (x, y) = area.map_coordinate(&p);
            (f64::from(x - base.0), f64::from(y - base.1))
        })
        .collect();
    let flat = area.strip_coord_spec();
    for dash in dashes(&px, DASH, GAP) {
        flat.draw(&PathElement::new(dash, style))?;
    }
    Ok(())
}

/// The pieces of the polyline `px` [px] that are dashes of a pattern of `on` px drawn, `off`
/// px left out, laid along its length from its start.
fn dashes(px: &[(f64, f64)], on: f64, off: f64) -> Vec<Vec<(i32, i32)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(i32, i32)> = Vec::new();
    let round = |p: (f64, f64)| (p.0.round() as i32, p.1.round() as i32);
    // Where in the pattern the walk is (0 ≤ phase < on + off) and whether it is drawing.
    let mut phase = 0.0;
    if let Some(&p0) = px.first() {
        cur.push(round(p0));
    }
    for w in px.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        if len.is_nan() || len <= 0.0 {
            continue;
        }
        let mut done = 0.0;
        while done < len {
            let drawing = phase < on;
            let to_switch = if drawing {
                on - phase
            } else {
                on + off - phase
            };
            let step = to_switch.min(len - done);
            done += step;
            phase += step;
            let f = done / len;
            let p = round((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
            if drawing {
                cur.push(p);
            }
            if phase >= on + off {
                phase = 0.0;
                cur = vec![p];
            } else if drawing && phase >= on {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if phase < on && cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// The ranges `xr`, `yr` with the narrower (for a plot of `px` pixels) widened about its
/// middle, so that a unit is as many pixels along x as along y.
fn equal_scale(xr: (f64, f64), yr: (f64, f64), px: (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let (w, h) = (f64::from(px.0.max(1)), f64::from(px.1.max(1)));
    let (sx, sy) = ((xr.1 - xr.0) / w, (yr.1 - yr.0) / h);
    let widen = |r: (f64, f64), span: f64| {
        let mid = 0.5 * (r.0 + r.1);
        (mid - 0.5 * span, mid + 0.5 * span)
    };
    if sx < sy {
        (widen(xr, sy * w), yr)
    } else {
        (xr, widen(yr, sx * h))
    }
}

/// Where areas of these weights, stacked, split `height` [px] (one break fewer than weights);
/// a weight that is not a positive number counts as 1.
fn breakpoints(weights: &[f64], height: u32) -> Vec<i32> {
    let w: Vec<f64> = weights
        .iter()
        .map(|&w| if w.is_finite() && w > 0.0 { w } else { 1.0 })
        .collect();
    let total: f64 = w.iter().sum();
    let mut acc = 0.0;
    w[..w.len().saturating_sub(1)]
        .iter()
        .map(|w| {
            acc += w;
            (acc / total * f64::from(height)).round() as i32
        })
        .collect()
}

/// plotters' `DrawingArea::titled` with its padding scaled to the canvas: `text` centred at the
/// top, `pad` above and below it (half the text's height, at most 5 figure px); the area under
/// it.
fn titled<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    font: FontDesc<'a>,
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    let style = font
        .into_text_style(area)
        .pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Top,
        ));
    let (w, _) = area.dim_in_pixel();
    let (_, text_h) = area.estimate_text_size(text, &style)?;
    let pad = (text_h / 2).min(5 * S);
    area.draw_text(text, &style, ((w / 2) as i32, pad as i32))?;
    Ok(area.split_vertically(text_h + 2 * pad).1)
}

/// Height of the x-axis label area (tick labels and axis title) and width of the y-axis one
/// [px].
const X_LABEL_AREA: u32 = 48 * S;
const Y_LABEL_AREA: u32 = 84 * S;

/// Data range, padded by `pad` of its span on both sides; a flat range gets a unit-free
/// half-width so a constant curve sits in the middle of a readable axis.
fn range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    // Flat, or flat but for rounding (a coordinate that stays at 0 ± 1e-17).
    if span <= 1e-12 * lo.abs().max(hi.abs()).max(1.0) {
        let big = lo.abs().max(hi.abs());
        let w = if big < 1e-9 { 1.0 } else { 0.1 * big };
        return (lo - w, hi + w);
    }
    (lo - pad * span, hi + pad * span)
}

/// A tick label with as many decimals as the axis span needs (two significant digits of the
/// span), no "-0", and the minus sign (U+2212) for negatives, as the animations and the replay
/// page write it.
fn tick_label(v: f64, span: f64) -> String {
    ascii_tick_label(v, span).replace('-', "\u{2212}")
}

fn ascii_tick_label(v: f64, span: f64) -> String {
    // A span too small for decimals to read (a difference subplot's): scientific notation.
    if span > 0.0 && span < 1e-4 {
        if v.abs() < 1e-3 * span {
            return "0".into();
        }
        return format!("{v:.1e}");
    }
    let decimals = if span > 0.0 {
        (1.0 - span.log10().floor()).clamp(0.0, 8.0) as usize
    } else {
        2
    };
    let s = format!("{v:.decimals$}");
    let is_zero = s
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.');
    if is_zero {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Legend text size [canvas px].
const LEGEND_FONT: f64 = 14.0 * SF;
/// Legend inner margin [canvas px] (plotters' `margin`), and the icon column width (its
/// `legend_area_size`).
const LEGEND_MARGIN: f64 = 8.0 * SF;
const LEGEND_ICON: f64 = 30.0 * SF;

/// Where the legend goes, and the top of the y axis (`yr.1`, or higher to make room).
///
/// The place covering the fewest curve points ([`legend_position`]); when every place covers
/// some, the y axis is extended upwards until the data stays clear of an upper legend (so
/// flat curves through the middle of a short subplot are not hidden). Not when that would
/// take more than half the plot: then the least covered place is used as it is.
fn legend_place(
    panel: &Panel,
    plot_px: (u32, u32),
    xr: (f64, f64),
    yr: (f64, f64),
) -> ((i32, i32), f64) {
    let (_, covered, at) = legend_position(panel, plot_px, xr, yr);
    if covered == 0 {
        return (at, yr.1);
    }
    let (_, h) = legend_size(panel);
    let ph = f64::from(plot_px.1);
    // The legend's box, its distance from the edge and clearance, and a marker's radius, as a
    // share of the plot height.
    let frac = (h + (6.0 + 6.0 + 5.0) * SF) / ph;
    let top = panel
        .series
        .iter()
        .flat_map(|s| s.y.iter().copied())
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if !(top.is_finite() && frac < 0.5) {
        return (at, yr.1);
    }
    // Data at or below `top` then sits below the top `frac` of the plot.
    let top = top.max(yr.0);
    let y1 = (top + (top - yr.0) * frac / (1.0 - frac)).max(yr.1);
    let (_, covered2, at2) = legend_position(panel, plot_px, xr, (yr.0, y1));
    if covered2 < covered {
        (at2, y1)
    } else {
        (at, yr.1)
    }
}

/// The legend box's estimated size in pixels, the way plotters lays it out: text width from
/// the embedded font, plus the icon column and margins.
fn legend_size(panel: &Panel) -> (f64, f64) {
    let labels: Vec<&str> = panel
        .series
        .iter()
        .map(|s| s.label.as_str())
        .filter(|l| !l.is_empty())
        .collect();
    let text_w = labels
        .iter()
        .map(|l| f64::from(super::glyphs::layout(l, FontStyle::Normal, LEGEND_FONT).0))
        .fold(0.0, f64::max);
    (
        text_w + LEGEND_ICON + 2.0 * LEGEND_MARGIN,
        labels.len() as f64 * LEGEND_FONT * 1.25 + 2.0 * LEGEND_MARGIN,
    )
}

/// Where the legend covers the fewest curve points: the place, how many it covers there, and
/// the box's top-left corner in the plotting area [canvas px].
///
/// The legend's box ([`legend_size`]; 6 px from the plot's edges) is tried at eight positions
/// (corners first, then edge middles); every curve is sampled every pixel or so along its
/// length; the position whose box (with a few pixels of clearance) holds the fewest samples
/// wins (ties go to the earlier position).
fn legend_position(
    panel: &Panel,
    plot_px: (u32, u32),
    xr: (f64, f64),
    yr: (f64, f64),
) -> (SeriesLabelPosition, usize, (i32, i32)) {
    use SeriesLabelPosition::*;
    let (pw, ph) = (f64::from(plot_px.0), f64::from(plot_px.1));
    let (w, h) = legend_size(panel);
    let to_px = |x: f64, y: f64| {
        (
            (x - xr.0) / (xr.1 - xr.0) * pw,
            (1.0 - (y - yr.0) / (yr.1 - yr.0)) * ph,
        )
    };
    let candidates = [
        UpperLeft,
        UpperRight,
        LowerRight,
        LowerLeft,
        UpperMiddle,
        LowerMiddle,
        MiddleLeft,
        MiddleRight,
    ];
    // Distance of the legend from the plot's edges [canvas px].
    const EDGE: f64 = 6.0 * SF;
    let mut best = (usize::MAX, UpperLeft, (0, 0));
    for pos in candidates {
        let x0 = match pos {
            UpperLeft | MiddleLeft | LowerLeft => EDGE,
            UpperMiddle | LowerMiddle => (pw - w) / 2.0,
            _ => pw - w - EDGE,
        };
        let y0 = match pos {
            UpperLeft | UpperMiddle | UpperRight => EDGE,
            MiddleLeft | MiddleRight => (ph - h) / 2.0,
            _ => ph - h - EDGE,
        };
        // A few pixels of clearance around the box (a marker's radius and a little).
        let c = 6.0 * SF;
        let (bx0, by0, bx1, by1) = (x0 - c, y0 - c, x0 + w + c, y0 + h + c);
        let mut count = 0;
        for s in &panel.series {
            let single = s.x.len() == 1;
            for (xs, ys) in s.x.windows(2).zip(s.y.windows(2)) {
                let (ax, ay) = to_px(xs[0], ys[0]);
                let (bx, by) = to_px(xs[1], ys[1]);
                let len = ((bx - ax).powi(2) + (by - ay).powi(2)).sqrt();
                let samples = (len.ceil() as usize).clamp(1, 10_000);
                for k in 0..=samples {
                    let f = k as f64 / samples as f64;
                    let (px, py) = (ax + f * (bx - ax), ay + f * (by - ay));
                    if px >= bx0 && px <= bx1 && py >= by0 && py <= by1 {
                        count += 1;
                    }
                }
            }
            if single {
                let (px, py) = to_px(s.x[0], s.y[0]);
                if px >= bx0 && px <= bx1 && py >= by0 && py <= by1 {
                    count += 1;
                }
            }
        }
        // Vertical marker lines (and their labels, at the top) count as curves too.
        for v in &panel.vlines {
            let (px, _) = to_px(v.x, yr.0);
            if px >= bx0 && px <= bx1 {
                count += (by1.min(ph) - by0.max(0.0)).max(0.0) as usize;
            }
        }
        if count < best.0 {
            best = (count, pos, (x0.round() as i32, y0.round() as i32));
        }
    }
    (best.1, best.0, best.2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::figure::{Series, VLine};

    fn sample() -> Figure {
        let t: Vec<f64> = (0..=50).map(|i| i as f64 * 0.1).collect();
        Figure {
            title: "Test figure".into(),
            panels: vec![Panel {
                title: "z(t)".into(),
                x_label: "Time t [s]".into(),
                y_label: "Height z [m]".into(),
                series: vec![
                    Series {
                        label: "a".into(),
                        y: t.iter().map(|t| t * t).collect(),
                        x: t.clone(),
                        style: Style::Line,
                    },
                    Series {
                        label: "b".into(),
                        y: t.iter().map(|t| t * t + 0.1).collect(),
                        x: t,
                        style: Style::Markers,
                    },
                ],
                vlines: vec![VLine {
                    x: 2.5,
                    label: "change".into(),
                }],
                ..Panel::default()
            }],
            note: Some("a note".into()),
            width: 640,
            path3d: None,
            height: 400,
        }
    }

    #[test]
    fn renders_png_and_svg() {
        let f = sample();
        let png = f.to_png().unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = f.to_svg().unwrap();
        assert!(
            svg.contains("<svg") && svg.contains("Height z [m]") && svg.contains("Test figure")
        );
    }

    /// The PNG decoded: (width, height, RGB bytes).
    fn decode(png_bytes: &[u8]) -> (u32, u32, Vec<u8>) {
        let mut reader = png::Decoder::new(std::io::Cursor::new(png_bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    /// The bounding box (x0, y0, x1, y1) [px] of the pixels of exactly `c`.
    fn extent_of(w: u32, px: &[u8], c: RGBColor) -> (u32, u32, u32, u32) {
        let mut b = (u32::MAX, u32::MAX, 0, 0);
        for (k, p) in px.chunks_exact(3).enumerate() {
            if p == [c.0, c.1, c.2] {
                let (x, y) = (k as u32 % w, k as u32 / w);
                b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
            }
        }
        b
    }

    #[test]
    fn a_circle_is_drawn_round_and_a_wobble_small() {
        // A unit circle in a wide panel at one scale: as wide as tall on the image (within
        // a line's width), though the panel is twice as wide as tall.
        let circle = |n: usize| -> (Vec<f64>, Vec<f64>) {
            (0..=n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    (a.cos(), a.sin())
                })
                .unzip()
        };
        let (x, y) = circle(400);
        let panel = |x: Vec<f64>, y: Vec<f64>, equal: bool, min_span: f64| Panel {
            title: "p".into(),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: vec![Series {
                label: String::new(),
                x,
                y,
                style: Style::Line,
            }],
            equal_aspect: equal,
            min_y_span: min_span,
            ..Panel::default()
        };
        let fig = |p: Panel| Figure {
            title: "f".into(),
            panels: vec![p],
            note: None,
            path3d: None,
            width: 900,
            height: 450,
        };
        let (w, _, px) = decode(
            &fig(panel(x.clone(), y.clone(), true, 0.0))
                .to_png()
                .unwrap(),
        );
        let (x0, y0, x1, y1) = extent_of(w, &px, PALETTE[0]);
        let (dx, dy) = (f64::from(x1 - x0), f64::from(y1 - y0));
        assert!((dx - dy).abs() <= 3.0, "{dx} x {dy} px");
        // Without equal scale the same circle fills the wide plot: an ellipse (the check
        // above can fail).
        let (w, _, px) = decode(&fig(panel(x, y, false, 0.0)).to_png().unwrap());
        let (x0, y0, x1, y1) = extent_of(w, &px, PALETTE[0]);
        assert!(f64::from(x1 - x0) > 1.5 * f64::from(y1 - y0));
        // A 2 mm wobble on a 0.5 m least span: under 1/100 of the plot's ≈ 300 px height
        // (a line's width); without it, stretched over the whole plot.
        let t: Vec<f64> = (0..=200).map(|k| f64::from(k) * 0.01).collect();
        let z: Vec<f64> = t.iter().map(|t| 1.0 + 1e-3 * (6.0 * t).sin()).collect();
        let (w, _, px) = decode(
            &fig(panel(t.clone(), z.clone(), false, 0.5))
                .to_png()
                .unwrap(),
        );
        let (_, y0, _, y1) = extent_of(w, &px, PALETTE[0]);
        assert!(y1 - y0 <= 4, "{}", y1 - y0);
        let (w, _, px) = decode(&fig(panel(t, z, false, 0.0)).to_png().unwrap());
        let (_, y0, _, y1) = extent_of(w, &px, PALETTE[0]);
        assert!(y1 - y0 > 200, "{}", y1 - y0);
    }

    #[test]
    fn count_axes_tick_whole_numbers() {
        // Counts of 0 to 2 over 0 to 10: plotters alone ticks y at 0.5 steps ("0.5", "1.5"
        // labels); a count axis only at 0, 1, 2.
        let panel = |integer_y: bool| Panel {
            title: "h".into(),
            x_label: "m [1]".into(),
            y_label: "Samples per bin".into(),
            series: vec![Series {
                label: String::new(),
                x: vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0],
                y: vec![0.0, 2.0, 1.0, 2.0, 1.0, 0.0],
                style: Style::Line,
            }],
            integer_y,
            ..Panel::default()
        };
        let labels = |integer_y: bool| -> Vec<String> {
            let f = Figure {
                title: "f".into(),
                panels: vec![panel(integer_y)],
                note: None,
                path3d: None,
                width: 800,
                height: 500,
            };
            let svg = f.to_svg().unwrap();
            let doc = roxmltree::Document::parse(&svg).unwrap();
            doc.descendants()
                .filter(|n| n.has_tag_name("text"))
                .filter_map(|n| n.text().map(|t| t.trim().to_string()))
                .collect()
        };
        let halves = |l: &[String]| l.iter().filter(|t| t.ends_with(".5")).count();
        assert!(halves(&labels(false)) > 0, "{:?}", labels(false));
        let ints = labels(true);
        assert_eq!(halves(&ints), 0, "{ints:?}");
        for k in ["0", "1", "2"] {
            assert!(ints.iter().any(|t| t == k), "{k} in {ints:?}");
        }
    }

    #[test]
    fn png_lines_are_anti_aliased() {
        // One steep line, so that every row it crosses has edge pixels.
        let mut f = sample();
        f.note = None;
        f.panels[0].series.truncate(1);
        f.panels[0].vlines.clear();
        let (w, h, px) = decode(&f.to_png().unwrap());
        assert_eq!((w, h), (640, 400));
        let blue = PALETTE[0];
        let (b, white) = ([blue.0, blue.1, blue.2], [255u8; 3]);
        assert!(b.iter().all(|&c| c < 255));
        let mut solid = 0;
        let mut blended = 0;
        for p in px.chunks_exact(3) {
            if p == b {
                solid += 1;
            } else if p != white {
                // A partly covered line pixel: the same share 0 < t < 1 of the line's blue
                // over the white background in every channel.
                let t: Vec<f64> = (0..3)
                    .map(|c| f64::from(255 - p[c]) / f64::from(255 - b[c]))
                    .collect();
                if t.iter()
                    .all(|&x| x > 0.05 && x < 0.95 && (x - t[0]).abs() < 0.05)
                {
                    blended += 1;
                }
            }
        }
        assert!(solid > 100, "{solid} fully covered pixels");
        assert!(blended > 300, "{blended} partly covered line pixels");
        // Many grey levels (text and grid edges), not the few of an aliased drawing.
        let colours: std::collections::HashSet<&[u8]> = px.chunks_exact(3).collect();
        assert!(colours.len() > 64, "{} colours", colours.len());
    }

    #[test]
    fn svg_parses_at_the_figure_size() {
        let f = sample();
        let svg = f.to_svg().unwrap();
        assert!(svg.starts_with("<svg width=\"640\" height=\"400\" viewBox=\"0 0 2560 1600\""));
        let tree = usvg::Tree::from_str(&svg, &usvg::Options::default()).unwrap();
        assert_eq!(tree.size().width(), 640.0);
        assert_eq!(tree.size().height(), 400.0);
    }

    #[test]
    fn subplots_share_the_height_by_weight() {
        assert_eq!(breakpoints(&[1.0, 1.0], 100), vec![50]);
        assert_eq!(breakpoints(&[1.0, 0.5, 1.0, 0.5], 300), vec![100, 150, 250]);
        assert_eq!(breakpoints(&[1.0, f64::NAN, 0.0], 300), vec![100, 200]);
        assert!(breakpoints(&[1.0], 300).is_empty());
        // The figure draws a subplot of weight 0.5 half as tall: its caption sits where the
        // breakpoint puts it.
        let mut f = sample();
        f.note = None;
        let mut diff = f.panels[0].clone();
        diff.title = "The difference".into();
        diff.weight = 0.5;
        f.panels.push(diff);
        let svg = f.to_svg().unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let caption_y = |text: &str| {
            doc.descendants()
                .find(|n| n.has_tag_name("text") && n.text().is_some_and(|t| t.trim() == text))
                .and_then(|n| n.attribute("y"))
                .and_then(|y| y.parse::<f64>().ok())
                .unwrap()
                / SF
        };
        let (top, second) = (caption_y("z(t)"), caption_y("The difference"));
        // Under the figure title (≈ 35 px), 2/3 of the remaining ≈ 365 px go to the first.
        let body = 400.0 - top + 10.0;
        assert!(
            ((second - top) - body * 2.0 / 3.0).abs() < 12.0,
            "{top} {second}"
        );
    }

    #[test]
    fn a_legend_with_no_free_place_gets_headroom() {
        // Flat curves at the top, middle and bottom of a short plot: every place covers one.
        let x: Vec<f64> = (0..=50).map(|i| i as f64 * 0.1).collect();
        let p = Panel {
            series: [("a", 0.0), ("b", -0.5), ("c", -1.0)]
                .iter()
                .map(|&(l, y)| Series {
                    label: l.to_string(),
                    x: x.clone(),
                    y: vec![y; x.len()],
                    style: Style::Line,
                })
                .collect(),
            ..Panel::default()
        };
        let plot = (880 * S, 200 * S);
        let yr = (-1.08, 0.08);
        let (_, covered, _) = legend_position(&p, plot, (0.0, 5.0), yr);
        assert!(covered > 0);
        let (at, y1) = legend_place(&p, plot, (0.0, 5.0), yr);
        assert!(y1 > 0.5, "{y1}");
        let (_, covered, at2) = legend_position(&p, plot, (0.0, 5.0), (yr.0, y1));
        assert_eq!((covered, at2), (0, at));
        // With a free place the range is left alone.
        let mut q = p.clone();
        q.series.truncate(2);
        let (_, y1) = legend_place(&q, plot, (0.0, 5.0), yr);
        assert_eq!(y1, yr.1);
    }

    #[test]
    fn mismatched_series_is_an_error() {
        let mut f = sample();
        f.panels[0].series[0].y.pop();
        assert!(matches!(f.to_png(), Err(FigureError::Data { .. })));
    }

    #[test]
    fn dashes_follow_the_length_not_the_points() {
        // A 100 px line, 8 on 5 off: dashes start every 13 px, 8 px long but the last (91 to
        // 99 then cut at 100: 8 px), 8 of them, 64 px drawn; the same line as 1000 points
        // gives the same dashes (plotters' own restarts its pattern at each point).
        let coarse = dashes(&[(0.0, 0.0), (100.0, 0.0)], 8.0, 5.0);
        let fine: Vec<(f64, f64)> = (0..=1000).map(|k| (0.1 * k as f64, 0.0)).collect();
        let fine = dashes(&fine, 8.0, 5.0);
        let ends = |d: &[Vec<(i32, i32)>]| -> Vec<(i32, i32)> {
            d.iter().map(|p| (p[0].0, p[p.len() - 1].0)).collect()
        };
        let expect: Vec<(i32, i32)> = (0..8).map(|k| (13 * k, 13 * k + 8)).collect();
        assert_eq!(ends(&coarse), expect);
        assert_eq!(ends(&fine), expect);
    }

    #[test]
    fn equal_scale_and_least_spans() {
        // 2 m by 1 m into 400 px by 400 px: y widens to 2 m about its middle.
        let ((x0, x1), (y0, y1)) = equal_scale((0.0, 2.0), (0.0, 1.0), (400, 400));
        assert_eq!((x0, x1), (0.0, 2.0));
        assert!(
            (y0 + 0.5).abs() < 1e-12 && (y1 - 1.5).abs() < 1e-12,
            "{y0} {y1}"
        );
        // 1 m by 1 m into 800 px by 400 px: x widens to 2 m.
        let ((x0, x1), _) = equal_scale((0.0, 1.0), (0.0, 1.0), (800, 400));
        assert!(
            (x0 + 0.5).abs() < 1e-12 && (x1 - 1.5).abs() < 1e-12,
            "{x0} {x1}"
        );
        // A 14 mm wobble about 1 m on a 0.5 m axis; a wide range is kept.
        assert_eq!(at_least(0.993, 1.007, 0.5), (0.75, 1.25));
        assert_eq!(at_least(0.0, 2.0, 0.5), (0.0, 2.0));
    }

    #[test]
    fn tick_labels_and_ranges() {
        assert_eq!(tick_label(-0.0001, 1.0), "0.0");
        assert_eq!(tick_label(2.5, 10.0), "2");
        assert_eq!(tick_label(2.5, 5.0), "2.5");
        assert_eq!(tick_label(0.25, 0.9), "0.25");
        assert_eq!(tick_label(150.0, 200.0), "150");
        // Spans too small for decimals: scientific, and a clean zero.
        assert_eq!(tick_label(2e-5, 4e-5), "2.0e\u{2212}5");
        assert_eq!(tick_label(-1e-21, 4e-5), "0");
        // Negatives with the minus sign, not a hyphen.
        assert_eq!(tick_label(-0.5, 2.0), "\u{2212}0.5");
        assert_eq!(tick_label(-3e-5, 4e-5), "\u{2212}3.0e\u{2212}5");
        assert_eq!(range([0.0, 0.0].into_iter(), 0.1), (-1.0, 1.0));
        assert_eq!(
            range([0.0, 1e-17, -2e-17].into_iter(), 0.1),
            (-1.0 - 2e-17, 1.0 + 1e-17)
        );
        let (a, b) = range([0.0, 10.0].into_iter(), 0.1);
        assert!((a + 1.0).abs() < 1e-12 && (b - 11.0).abs() < 1e-12);
    }

    #[test]
    fn legend_avoids_the_curves() {
        // t² rises through the lower-left and upper-right corners: the legend goes upper left.
        let f = sample();
        let (pos, _, _) =
            legend_position(&f.panels[0], (800 * S, 300 * S), (0.0, 5.0), (0.0, 25.1));
        assert!(matches!(pos, SeriesLabelPosition::UpperLeft), "{pos:?}");
        // A falling diagonal leaves the upper-right and lower-left corners free; a rising one
        // the other two.
        let x: Vec<f64> = (0..=150).map(|i| i as f64 * 0.1).collect();
        let mut p = f.panels[0].clone();
        let down: Vec<f64> = x.iter().map(|&t| 10.0 - t * 10.0 / 15.0).collect();
        p.series = vec![Series {
            label: "Forward Euler (N = 300)".into(),
            x: x.clone(),
            y: down,
            style: Style::Line,
        }];
        let (pos, _, _) = legend_position(&p, (880 * S, 400 * S), (0.0, 15.0), (-0.8, 10.8));
        assert!(
            matches!(
                pos,
                SeriesLabelPosition::UpperRight | SeriesLabelPosition::LowerLeft
            ),
            "{pos:?}"
        );
        p.series[0].y = x.iter().map(|&t| t * 10.0 / 15.0).collect();
        let (pos, _, _) = legend_position(&p, (880 * S, 400 * S), (0.0, 15.0), (-0.8, 10.8));
        assert!(
            matches!(
                pos,
                SeriesLabelPosition::UpperLeft | SeriesLabelPosition::LowerRight
            ),
            "{pos:?}"
        );
    }
}

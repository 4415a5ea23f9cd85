//! Drawing figures with plotters (cargo feature `figures`).

use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::{Figure, FigureError, Panel, Path3d, Style};
use super::glyphs::GlyphBackend;

/// Font family name under which the embedded DejaVu Sans is registered.
const FONT: &str = "sans-serif";

/// Colours of successive series (colour-blind-safe palette: blue, vermilion, green, purple).
const PALETTE: [RGBColor; 4] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
];

fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The DejaVu bytes are valid fonts; registration cannot fail for them.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// The figure as PNG bytes (checked by the caller).
pub(super) fn png(fig: &Figure) -> Result<Vec<u8>, FigureError> {
    register_fonts();
    let (w, h) = (fig.width, fig.height);
    let mut rgb = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = GlyphBackend(BitMapBackend::with_buffer(&mut rgb, (w, h))).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| fig.draw_err(e))?;
    }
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

/// The figure as an SVG document (checked by the caller).
pub(super) fn svg(fig: &Figure) -> Result<String, FigureError> {
    register_fonts();
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (fig.width, fig.height)).into_drawing_area();
        fig.draw(&root)?;
        root.present().map_err(|e| fig.draw_err(e))?;
    }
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
        let body = root
            .titled(&self.title, (FONT, 26).into_font().style(FontStyle::Bold))
            .map_err(e)?;
        let body = match &self.note {
            Some(note) => {
                let (_, height) = body.dim_in_pixel();
                let (main, foot) = body.split_vertically(height.saturating_sub(30));
                foot.draw_text(
                    note,
                    &(FONT, 15)
                        .into_font()
                        .color(&BLACK.mix(0.75))
                        .into_text_style(&foot),
                    (16, 6),
                )
                .map_err(e)?;
                main
            }
            None => body,
        };
        let n = self.panels.len() + usize::from(self.path3d.is_some());
        let areas = body.split_evenly((n.max(1), 1));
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
        let axis = |k: usize| range(p.points.iter().map(|q| q[k]), 0.05);
        let (x, y, z) = (axis(0), axis(1), axis(2));
        // plotters' 3D charts have y up; ours has z up, so y and z swap places.
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, (FONT, 19))
            .margin(20)
            .build_cartesian_3d(x.0..x.1, z.0..z.1, y.0..y.1)
            .map_err(e)?;
        chart.with_projection(|mut m| {
            m.pitch = 0.45;
            m.yaw = 0.65;
            m.scale = 0.85;
            m.into_matrix()
        });
        let xf = |v: &f64| format!("x {}", tick_label(*v, x.1 - x.0));
        let yf = |v: &f64| format!("z {}", tick_label(*v, z.1 - z.0));
        let zf = |v: &f64| format!("y {}", tick_label(*v, y.1 - y.0));
        chart
            .configure_axes()
            .label_style((FONT, 13))
            .x_formatter(&xf)
            .y_formatter(&yf)
            .z_formatter(&zf)
            .light_grid_style(BLACK.mix(0.08))
            .max_light_lines(4)
            .draw()
            .map_err(e)?;
        let color = PALETTE[0];
        chart
            .draw_series(LineSeries::new(
                p.points.iter().map(|q| (q[0], q[2], q[1])),
                color.stroke_width(2),
            ))
            .map_err(e)?
            .label(&p.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
            });
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin(LEGEND_MARGIN as u32)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK.mix(0.4))
            .label_font((FONT, LEGEND_FONT))
            .draw()
            .map_err(e)?;
        Ok(())
    }

    fn draw_panel<DB: DrawingBackend>(
        &self,
        panel: &Panel,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), FigureError> {
        let e = |err| self.draw_err(err);
        let (x0, x1) = range(panel.series.iter().flat_map(|s| s.x.iter().copied()), 0.0);
        let (y0, y1) = range(panel.series.iter().flat_map(|s| s.y.iter().copied()), 0.08);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, (FONT, 19))
            .margin(10)
            .margin_right(28)
            .x_label_area_size(48)
            .y_label_area_size(84)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        let xfmt = |v: &f64| tick_label(*v, x1 - x0);
        let yfmt = |v: &f64| tick_label(*v, y1 - y0);
        chart
            .configure_mesh()
            .x_desc(&panel.x_label)
            .y_desc(&panel.y_label)
            .x_labels(8)
            .y_labels(6)
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .bold_line_style(BLACK.mix(0.12))
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(e)?;

        for v in &panel.vlines {
            let grey = BLACK.mix(0.45);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(v.x, y0), (v.x, y1)],
                    6,
                    4,
                    grey.stroke_width(1),
                ))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    v.label.clone(),
                    (v.x, y1),
                    (FONT, 13).into_font().color(&grey),
                )))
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
                    let width = 2 + (lines - 1 - line_no);
                    line_no += 1;
                    chart
                        .draw_series(LineSeries::new(pts, color.stroke_width(width)))
                        .map_err(e)?
                        .label(&s.label)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(width))
                        });
                }
                Style::Markers => {
                    chart
                        .draw_series(LineSeries::new(pts.clone(), color.mix(0.6).stroke_width(1)))
                        .map_err(e)?;
                    chart
                        .draw_series(
                            pts.iter()
                                .map(|&p| Circle::new(p, 4, color.stroke_width(1))),
                        )
                        .map_err(e)?
                        .label(&s.label)
                        .legend(move |(x, y)| {
                            EmptyElement::at((x + 12, y))
                                + Circle::new((0, 0), 4, color.stroke_width(1))
                                + PathElement::new(vec![(-12, 0), (12, 0)], color.mix(0.6))
                        });
                }
            }
        }
        if panel.series.iter().any(|s| !s.label.is_empty()) {
            let plot_px = chart.plotting_area().dim_in_pixel();
            let corner = legend_position(panel, plot_px, (x0, x1), (y0, y1));
            chart
                .configure_series_labels()
                .position(corner)
                .margin(LEGEND_MARGIN as u32)
                .legend_area_size(LEGEND_ICON as u32)
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK.mix(0.4))
                .label_font((FONT, LEGEND_FONT))
                .draw()
                .map_err(e)?;
        }
        Ok(())
    }
}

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
/// span), and no "-0".
fn tick_label(v: f64, span: f64) -> String {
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

/// Legend text size [px].
const LEGEND_FONT: f64 = 14.0;
/// Legend inner margin [px] (plotters' `margin`), and the icon column width (its
/// `legend_area_size` default).
const LEGEND_MARGIN: f64 = 10.0;
const LEGEND_ICON: f64 = 30.0;

/// Where the legend covers the fewest curve points.
///
/// The legend's box is estimated in pixels the way plotters lays it out (text width from the
/// embedded font, plus the icon column and margins; 5 px from the plot's edges), for each of
/// eight positions (corners first, then edge middles); every curve is sampled every pixel or so
/// along its length; the position whose box holds the fewest samples wins (ties go to the
/// earlier position).
fn legend_position(
    panel: &Panel,
    plot_px: (u32, u32),
    xr: (f64, f64),
    yr: (f64, f64),
) -> SeriesLabelPosition {
    use SeriesLabelPosition::*;
    let (pw, ph) = (f64::from(plot_px.0), f64::from(plot_px.1));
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
    let w = text_w + LEGEND_ICON + 2.0 * LEGEND_MARGIN;
    let h = labels.len() as f64 * LEGEND_FONT * 1.25 + 2.0 * LEGEND_MARGIN;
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
    let mut best = (usize::MAX, UpperLeft);
    for pos in candidates {
        let x0 = match pos {
            UpperLeft | MiddleLeft | LowerLeft => 5.0,
            UpperMiddle | LowerMiddle => (pw - w) / 2.0,
            _ => pw - w - 5.0,
        };
        let y0 = match pos {
            UpperLeft | UpperMiddle | UpperRight => 5.0,
            MiddleLeft | MiddleRight => (ph - h) / 2.0,
            _ => ph - h - 5.0,
        };
        // A few pixels of clearance around the box.
        let (bx0, by0, bx1, by1) = (x0 - 6.0, y0 - 6.0, x0 + w + 6.0, y0 + h + 6.0);
        let mut count = 0;
        for s in &panel.series {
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
        }
        if count < best.0 {
            best = (count, pos);
        }
    }
    best.1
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

    #[test]
    fn mismatched_series_is_an_error() {
        let mut f = sample();
        f.panels[0].series[0].y.pop();
        assert!(matches!(f.to_png(), Err(FigureError::Data { .. })));
    }

    #[test]
    fn tick_labels_and_ranges() {
        assert_eq!(tick_label(-0.0001, 1.0), "0.0");
        assert_eq!(tick_label(2.5, 10.0), "2");
        assert_eq!(tick_label(2.5, 5.0), "2.5");
        assert_eq!(tick_label(0.25, 0.9), "0.25");
        assert_eq!(tick_label(150.0, 200.0), "150");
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
        let pos = legend_position(&f.panels[0], (800, 300), (0.0, 5.0), (0.0, 25.1));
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
        let pos = legend_position(&p, (880, 400), (0.0, 15.0), (-0.8, 10.8));
        assert!(
            matches!(
                pos,
                SeriesLabelPosition::UpperRight | SeriesLabelPosition::LowerLeft
            ),
            "{pos:?}"
        );
        p.series[0].y = x.iter().map(|&t| t * 10.0 / 15.0).collect();
        let pos = legend_position(&p, (880, 400), (0.0, 15.0), (-0.8, 10.8));
        assert!(
            matches!(
                pos,
                SeriesLabelPosition::UpperLeft | SeriesLabelPosition::LowerRight
            ),
            "{pos:?}"
        );
    }
}

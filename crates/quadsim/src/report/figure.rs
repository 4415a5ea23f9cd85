//! Figures: a title, one or more stacked subplots, each with its own title, axis labels (with
//! units), curves and a legend, rendered with plotters to PNG and SVG (cargo feature
//! `figures`).
//!
//! plotters draws every figure as SVG; a PNG is that SVG rasterised, anti-aliased, by resvg
//! (tiny-skia). Fonts are embedded (DejaVu Sans, for plotters' layout through its `ab_glyph`
//! feature and for resvg's text), so rendering needs no system font. Subplots share the height
//! by their weights. The legend goes into the place in each subplot that its curves leave
//! emptiest, and the y axis grows to make room for it when no place is empty.

use std::path::{Path, PathBuf};

use super::{write_atomic, Artifact, WriteError};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Line,
    /// Hollow circle markers at the data points, joined by a thin line.
    Markers,
    /// A dashed line (a desired path beside the flown one).
    Dashed,
    /// Filled markers at the data points, not joined (waypoints, a start and an end).
    Points(Marker),
}

/// The shape of [`Style::Points`]' markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// A disc.
    Circle,
    /// A square.
    Square,
    /// An upward triangle.
    Triangle,
    /// A diagonal cross.
    Cross,
}

/// One curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// How to draw it.
    pub style: Style,
}

/// A vertical marker line with a label (a mode change, say).
#[derive(Debug, Clone, PartialEq)]
pub struct VLine {
    /// Where.
    pub x: f64,
    /// Text drawn beside the line's top.
    pub label: String,
}

/// One subplot.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Subplot title.
    pub title: String,
    /// x-axis label, with unit.
    pub x_label: String,
    /// y-axis label, with unit.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// Vertical marker lines.
    pub vlines: Vec<VLine>,
    /// Share of the figure's height, relative to the other subplots' (default 1; a shorter
    /// difference subplot under its main one has less). A weight that is not a positive
    /// number counts as 1.
    pub weight: f64,
    /// A fixed y-axis range (low, high); `None` (default): from the data, padded. A difference
    /// subplot whose curves are at rounding level sets one, so that 1e-15 is drawn flat on a
    /// readable axis rather than stretched over the whole height.
    pub y_range: Option<(f64, f64)>,
    /// Equal scale on both axes (a metre is as long across as up): the axis whose data span
    /// is the narrower for the plot's shape is widened about its centre, so a circle is drawn
    /// as a circle. Default off.
    pub equal_aspect: bool,
    /// The least span of the y axis, in its unit (0, the default: none). A curve that varies
    /// by less is drawn on an axis this wide about its middle, so that a millimetre's wobble
    /// is not stretched over the whole height (state the true range in the title).
    pub min_y_span: f64,
    /// The y axis counts (samples per bin): ticks at whole numbers only, without decimals.
    /// Default off.
    pub integer_y: bool,
}

impl Default for Panel {
    fn default() -> Self {
        Panel {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            series: Vec::new(),
            vlines: Vec::new(),
            weight: 1.0,
            y_range: None,
            equal_aspect: false,
            min_y_span: 0.0,
            integer_y: false,
        }
    }
}

/// A flown path in space, drawn in a perspective 3D view with z up, x and y at one scale, the
/// start and end marked, beside the desired path and the waypoints when there are any, with
/// its legend beside the view.
#[derive(Debug, Clone, PartialEq)]
pub struct Path3d {
    /// View title.
    pub title: String,
    /// x, y, z of the points [m].
    pub points: Vec<[f64; 3]>,
    /// Legend text.
    pub label: String,
    /// The desired path [m] (empty: none), drawn dashed.
    pub desired: Vec<[f64; 3]>,
    /// Waypoints [m] (empty: none), drawn as markers.
    pub waypoints: Vec<[f64; 3]>,
    /// The least span of the vertical axis [m] (as [`Panel::min_y_span`]).
    pub min_z_span: f64,
    /// Share of the figure's height, relative to the subplots' weights (as
    /// [`Panel::weight`]).
    pub weight: f64,
}

/// A figure: a title over subplots stacked vertically, and an optional note at the bottom.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Figure title.
    pub title: String,
    /// Subplots, top to bottom.
    pub panels: Vec<Panel>,
    /// Text under the subplots (an assumption the reader must know); one line per `\n`.
    pub note: Option<String>,
    /// A 3D path drawn below the subplots (or alone when there are none).
    pub path3d: Option<Path3d>,
    /// Width [px] (PNG) or user units (SVG).
    pub width: u32,
    /// Height.
    pub height: u32,
}

/// Output formats for figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// Portable Network Graphics.
    Png,
    /// Scalable Vector Graphics.
    Svg,
}

impl Format {
    /// File extension.
    pub fn extension(&self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }

    /// Parses "png" or "svg" (case-insensitive).
    pub fn parse(s: &str) -> Option<Format> {
        match s.trim().to_ascii_lowercase().as_str() {
            "png" => Some(Format::Png),
            "svg" => Some(Format::Svg),
            _ => None,
        }
    }
}

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// Drawing failed.
    #[error("cannot draw figure '{title}': {message}")]
    Draw {
        /// Figure title.
        title: String,
        /// What went wrong.
        message: String,
    },
    /// A series has different numbers of x and y values, or none.
    #[error("figure '{title}': series '{series}' has {x} x values and {y} y values")]
    Data {
        /// Figure title.
        title: String,
        /// Series label.
        series: String,
        /// Number of x values.
        x: usize,
        /// Number of y values.
        y: usize,
    },
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// This build of quadsim has no figure rendering (cargo feature `figures` off).
    #[error("figure '{0}': quadsim was built without the `figures` feature")]
    Disabled(String),
}

impl Figure {
    fn check(&self) -> Result<(), FigureError> {
        for p in &self.panels {
            for s in &p.series {
                if s.x.len() != s.y.len() || s.x.is_empty() {
                    return Err(FigureError::Data {
                        title: self.title.clone(),
                        series: s.label.clone(),
                        x: s.x.len(),
                        y: s.y.len(),
                    });
                }
            }
        }
        Ok(())
    }

    /// The figure as PNG bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, FigureError> {
        self.check()?;
        #[cfg(feature = "figures")]
        return super::render::png(self);
        #[cfg(not(feature = "figures"))]
        Err(FigureError::Disabled(self.title.clone()))
    }

    /// The figure as an SVG document.
    pub fn to_svg(&self) -> Result<String, FigureError> {
        self.check()?;
        #[cfg(feature = "figures")]
        return super::render::svg(self);
        #[cfg(not(feature = "figures"))]
        Err(FigureError::Disabled(self.title.clone()))
    }

    /// The figure's bytes in `format`.
    pub fn render(&self, format: Format) -> Result<Vec<u8>, FigureError> {
        match format {
            Format::Png => self.to_png(),
            Format::Svg => self.to_svg().map(String::into_bytes),
        }
    }

    /// Writes `base.<ext>` for every format, each file atomically; returns the paths written.
    /// The extension is appended to `base` (whose name may contain dots: `a.shard1of2_metrics`
    /// becomes `a.shard1of2_metrics.png`).
    pub fn write(&self, base: &Path, formats: &[Format]) -> Result<Vec<PathBuf>, FigureError> {
        let mut written = Vec::new();
        for f in formats {
            let mut name = base.as_os_str().to_owned();
            name.push(".");
            name.push(f.extension());
            let path = PathBuf::from(name);
            write_atomic(&path, &self.render(*f)?)?;
            written.push(path);
        }
        Ok(written)
    }
}

/// Every figure `(stem, figure)` in every format, as `STEM.EXT` files, in that order.
pub fn render_all(
    figures: &[(String, Figure)],
    formats: &[Format],
) -> Result<Vec<Artifact>, FigureError> {
    let mut out = Vec::new();
    for (stem, fig) in figures {
        for f in formats {
            out.push(Artifact {
                name: format!("{stem}.{}", f.extension()),
                bytes: fig.render(*f)?,
            });
        }
    }
    Ok(out)
}

/// `lo`..`hi` widened about its middle to span at least `min` (unchanged when it does, or when
/// `min` is not a positive number).
pub(super) fn at_least(lo: f64, hi: f64, min: f64) -> (f64, f64) {
    if min > 0.0 && min.is_finite() && hi - lo < min {
        let mid = 0.5 * (lo + hi);
        (mid - 0.5 * min, mid + 0.5 * min)
    } else {
        (lo, hi)
    }
}

//! Text extents in the embedded DejaVu fonts, for laying figures out (legend placement).
//!
//! plotters lays text out with `ab_glyph` at a "pixels per line" size; [`layout`] measures the
//! same way with the same fonts, so a legend's box can be estimated before plotters draws it.

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use plotters::style::FontStyle;

fn font(style: FontStyle) -> &'static FontRef<'static> {
    static REGULAR: OnceLock<FontRef<'static>> = OnceLock::new();
    static BOLD: OnceLock<FontRef<'static>> = OnceLock::new();
    let (cell, bytes) = match style {
        FontStyle::Bold => (&BOLD, dejavu::sans::bold()),
        _ => (&REGULAR, dejavu::sans::regular()),
    };
    cell.get_or_init(|| FontRef::try_from_slice(bytes).expect("the embedded DejaVu font parses"))
}

/// Width (advance, with kerning) and height (ascent − descent) of `text` in pixels at
/// plotters' text size `size` (ab_glyph scales by the font's height, ascent − descent).
pub(crate) fn layout(text: &str, style: FontStyle, size: f64) -> (f32, f32) {
    let f = font(style).as_scaled(PxScale::from(size as f32));
    let mut w = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            w += f.kern(p, id);
        }
        w += f.h_advance(id);
        prev = Some(id);
    }
    (w, f.ascent() - f.descent())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_grows_with_text_and_size() {
        let (w1, h1) = layout("Time", FontStyle::Normal, 16.0);
        let (w2, _) = layout("Time t [s]", FontStyle::Normal, 16.0);
        let (w3, h3) = layout("Time", FontStyle::Normal, 32.0);
        assert!(w2 > w1 && w1 > 0.0);
        assert!((w3 / w1 - 2.0).abs() < 0.05);
        assert!((h3 / h1 - 2.0).abs() < 0.05);
        assert!((h1 - 16.0).abs() < 1.0, "height ≈ the nominal size, {h1}");
    }
}

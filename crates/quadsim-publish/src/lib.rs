//! Published reports, in the spirit of MATLAB's `publish`: a [`Document`] (headings, text with
//! inline math, displayed equations, tables, figures, command lines) typeset once by Typst, and
//! exported twice from the same source:
//!
//! - a PDF (A4, fonts embedded: Libertinus Serif for text, New Computer Modern Math for math,
//!   DejaVu Sans Mono for code, all shipped inside the binary by `typst-assets`);
//! - a self-contained HTML page: one file, figures as `data:` URLs, displayed equations as
//!   inline SVG drawn by the same typesetter, inline math as MathML, the style sheet inline — it
//!   loads nothing from the network or the disk.
//!
//! [`lab::report`] and [`scenario::report`] build the documents of `quadsim lab --report` and
//! `quadsim run FILE --report`. Typst's HTML export is marked experimental by its authors; the
//! two warnings it always gives (HTML export in development, page rule ignored) are expected and
//! dropped, any other warning is kept in [`Published::warnings`].

use std::collections::HashMap;
use std::fmt::Write as _;

use typst::diag::{FileError, FileResult, SourceDiagnostic};
use typst::foundations::{Bytes, Datetime, Duration};
use typst::syntax::{FileId, RootedPath, Source, VirtualPath, VirtualRoot};
use typst::text::{Font, FontBook};
use typst::utils::LazyHash;
use typst::{Feature, Library, LibraryExt, World};

pub mod lab;
pub mod scenario;

/// A report: a title, lines under it, then blocks in reading order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Document {
    /// The title.
    pub title: String,
    /// Lines under the title (what was run, with which tool).
    pub subtitle: Vec<String>,
    /// The content.
    pub blocks: Vec<Block>,
}

/// A piece of running text.
#[derive(Debug, Clone, PartialEq)]
pub enum Inline {
    /// Plain text (any characters; escaped for the typesetter).
    Text(String),
    /// Bold text.
    Strong(String),
    /// Inline math, in Typst's math syntax (`v_z`, `dot(z)`, `1/m sum_i F_i`).
    Math(String),
    /// Inline code (a command, an option, a file name).
    Code(String),
}

/// A table: a header row, then rows of cells (text, or math when a cell is written `$…$`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Caption under the table.
    pub caption: String,
    /// Column headings.
    pub header: Vec<String>,
    /// Rows; each as long as the header.
    pub rows: Vec<Vec<String>>,
    /// Columns aligned right (numbers); the others are aligned left.
    pub right: Vec<usize>,
}

/// A block of a [`Document`].
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// A heading: level 1 (an exercise) or 2 (a part of it).
    Heading {
        /// 1 or 2.
        level: u8,
        /// The heading's text.
        text: String,
    },
    /// A paragraph.
    Paragraph(Vec<Inline>),
    /// A displayed equation, in Typst's math syntax; `\` ends a line, `&` aligns.
    Equation(String),
    /// A table.
    Table(Table),
    /// A figure: PNG bytes and a caption.
    Figure {
        /// File name the image is known by inside the document (`exercise1_position.png`).
        name: String,
        /// PNG bytes.
        png: Vec<u8>,
        /// Caption.
        caption: String,
        /// Alternative text for the HTML page.
        alt: String,
    },
    /// A command line or other verbatim text, shown in a monospaced block.
    Code(String),
    /// A bulleted list, one paragraph per item.
    List(Vec<Vec<Inline>>),
}

/// A typeset report.
#[derive(Debug, Clone, PartialEq)]
pub struct Published {
    /// The PDF's bytes.
    pub pdf: Vec<u8>,
    /// The HTML page.
    pub html: String,
    /// Number of PDF pages.
    pub pages: usize,
    /// Typesetter warnings other than the expected ones (none for the built-in reports).
    pub warnings: Vec<String>,
}

/// Why a report could not be typeset.
#[derive(Debug, thiserror::Error)]
pub enum PublishError {
    /// The typesetter rejected the generated source (a bug in the report's builder).
    #[error("cannot typeset the report ({target}): {message}")]
    Typeset {
        /// "PDF" or "HTML".
        target: &'static str,
        /// The typesetter's messages.
        message: String,
    },
    /// A table row has a different number of cells than the header.
    #[error("report table '{caption}': row {row} has {cells} cells, the header {header}")]
    Table {
        /// The table's caption.
        caption: String,
        /// Row index (0-based).
        row: usize,
        /// Cells in that row.
        cells: usize,
        /// Cells in the header.
        header: usize,
    },
}

impl Document {
    /// A heading block.
    pub fn heading(&mut self, level: u8, text: impl Into<String>) {
        self.blocks.push(Block::Heading {
            level,
            text: text.into(),
        });
    }

    /// A paragraph of plain text.
    pub fn text(&mut self, text: impl Into<String>) {
        self.blocks
            .push(Block::Paragraph(vec![Inline::Text(text.into())]));
    }

    /// A paragraph of text with inline math between `$` signs ("state $x = [z, v_z]$").
    pub fn rich(&mut self, text: &str) {
        self.blocks.push(Block::Paragraph(rich(text)));
    }

    /// A paragraph of mixed pieces.
    pub fn para(&mut self, parts: Vec<Inline>) {
        self.blocks.push(Block::Paragraph(parts));
    }

    /// A displayed equation.
    pub fn equation(&mut self, math: impl Into<String>) {
        self.blocks.push(Block::Equation(math.into()));
    }

    /// Typesets the document: the PDF and the HTML page from one Typst source.
    pub fn publish(&self) -> Result<Published, PublishError> {
        for b in &self.blocks {
            if let Block::Table(t) = b {
                if let Some((row, r)) = t
                    .rows
                    .iter()
                    .enumerate()
                    .find(|(_, r)| r.len() != t.header.len())
                {
                    return Err(PublishError::Table {
                        caption: t.caption.clone(),
                        row,
                        cells: r.len(),
                        header: t.header.len(),
                    });
                }
            }
        }
        let world = ReportWorld::new(self);
        let paged = typst::compile::<typst_layout::PagedDocument>(&world);
        let mut warnings = kept(&paged.warnings);
        let paged = paged.output.map_err(|e| typeset_error("PDF", &e))?;
        let pdf = typst_pdf::pdf(&paged, &pdf_options()).map_err(|e| typeset_error("PDF", &e))?;
        let html_world = world.with_html();
        let html = typst::compile::<typst_html::HtmlDocument>(&html_world);
        warnings.extend(kept(&html.warnings));
        let html = html.output.map_err(|e| typeset_error("HTML", &e))?;
        let html = typst_html::html(&html, &typst_html::HtmlOptions::default())
            .map_err(|e| typeset_error("HTML", &e))?;
        Ok(Published {
            pdf,
            html,
            pages: paged.pages().len(),
            warnings,
        })
    }

    /// The Typst source the report is typeset from (figures referred to as `/fig/NAME`).
    pub fn typst_source(&self) -> String {
        let mut s = String::new();
        s.push_str(PREAMBLE);
        let _ = writeln!(s, "#set document(title: {})", string(&self.title));
        let _ = writeln!(s, "#report-title({}, ({}))", string(&self.title), {
            let mut lines: Vec<String> = self.subtitle.iter().map(|l| string(l)).collect();
            lines.push(String::new());
            lines.join(", ")
        });
        for b in &self.blocks {
            match b {
                Block::Heading { level, text } => {
                    let _ = writeln!(s, "\n#heading(level: {level}, {})", string(text));
                }
                Block::Paragraph(parts) => {
                    let _ = writeln!(s, "\n{}", inlines(parts));
                }
                Block::Equation(m) => {
                    let _ = writeln!(s, "\n$ {m} $");
                }
                Block::Table(t) => {
                    let align = (0..t.header.len())
                        .map(|j| {
                            if t.right.contains(&j) {
                                "right"
                            } else {
                                "left"
                            }
                        })
                        .collect::<Vec<_>>()
                        .join(", ");
                    let _ = writeln!(
                        s,
                        "\n#figure(kind: table, caption: {}, table(columns: {}, align: ({align},), table.header({}),",
                        string(&t.caption),
                        t.header.len(),
                        t.header.iter().map(|c| cell(c, true)).collect::<Vec<_>>().join(", ")
                    );
                    for r in &t.rows {
                        let _ = writeln!(
                            s,
                            "  {},",
                            r.iter()
                                .map(|c| cell(c, false))
                                .collect::<Vec<_>>()
                                .join(", ")
                        );
                    }
                    s.push_str("))\n");
                }
                Block::Figure {
                    name,
                    png,
                    caption,
                    alt,
                } => {
                    let _ = writeln!(
                        s,
                        "\n#figure(image({}, {}, alt: {}), caption: {})",
                        string(&format!("/fig/{name}")),
                        figure_size(png),
                        string(alt),
                        string(caption)
                    );
                }
                Block::Code(text) => {
                    let _ = writeln!(s, "\n#raw({}, block: true)", string(text));
                }
                Block::List(items) => {
                    s.push('\n');
                    for it in items {
                        let _ = writeln!(s, "- {}", inlines(it));
                    }
                }
            }
        }
        s
    }
}

/// The width of the text block [cm] (A4, 2 cm margins) and the tallest a figure may be on a
/// page with its caption [cm].
const TEXT_WIDTH_CM: f64 = 17.0;
const FIGURE_HEIGHT_CM: f64 = 22.0;

/// A figure's size on the page: 92 % of the text width, or less when that would make it taller
/// than [`FIGURE_HEIGHT_CM`] (the lab's stacked figures are taller than wide). The PNG's own
/// size comes from its IHDR chunk (bytes 16–23: width, height, big-endian).
fn figure_size(png: &[u8]) -> String {
    let dim = |at: usize| {
        png.get(at..at + 4)
            .map(|b| f64::from(u32::from_be_bytes([b[0], b[1], b[2], b[3]])))
    };
    match (dim(16), dim(20)) {
        (Some(w), Some(h)) if w > 0.0 && h / w * 0.92 * TEXT_WIDTH_CM > FIGURE_HEIGHT_CM => {
            format!("height: {FIGURE_HEIGHT_CM}cm")
        }
        _ => "width: 92%".to_string(),
    }
}

/// A Typst string literal holding `text` exactly.
fn string(text: &str) -> String {
    let mut s = String::with_capacity(text.len() + 2);
    s.push('"');
    for c in text.chars() {
        match c {
            '"' => s.push_str("\\\""),
            '\\' => s.push_str("\\\\"),
            '\n' => s.push_str("\\n"),
            '\t' => s.push_str("\\t"),
            '\r' => s.push_str("\\r"),
            c => s.push(c),
        }
    }
    s.push('"');
    s
}

/// A paragraph's pieces as Typst markup (text through string literals, so nothing in it is
/// markup).
fn inlines(parts: &[Inline]) -> String {
    parts
        .iter()
        .map(|p| match p {
            Inline::Text(t) => format!("#{}", string(t)),
            Inline::Strong(t) => format!("#strong({})", string(t)),
            Inline::Math(m) => format!("${m}$"),
            Inline::Code(c) => format!("#raw({})", string(c)),
        })
        .collect::<Vec<_>>()
        .join("")
}

/// Text with inline math between `$` signs, as pieces: "a $x$ b" is text, math, text. An
/// unpaired `$` is text.
pub fn rich(text: &str) -> Vec<Inline> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find('$') {
        let Some(len) = rest[start + 1..].find('$') else {
            break;
        };
        if start > 0 {
            out.push(Inline::Text(rest[..start].to_string()));
        }
        out.push(Inline::Math(rest[start + 1..start + 1 + len].to_string()));
        rest = &rest[start + len + 2..];
    }
    if !rest.is_empty() {
        out.push(Inline::Text(rest.to_string()));
    }
    out
}

/// A table cell: text with inline math between `$` signs.
fn cell(c: &str, header: bool) -> String {
    let body = format!("[{}]", inlines(&rich(c)));
    if header {
        format!("strong({body})")
    } else {
        body
    }
}

/// The report's page, text and HTML style, and its title block.
const PREAMBLE: &str = r##"#set page(paper: "a4", margin: (x: 2cm, y: 2cm), numbering: "1 / 1")
// The figure sizes in lib.rs (TEXT_WIDTH_CM, FIGURE_HEIGHT_CM) assume these margins.
#set text(font: "Libertinus Serif", size: 10.5pt, lang: "en")
#set par(justify: true)
#set heading(numbering: "1.1")
#show heading.where(level: 1): it => context {
  if target() != "html" and counter(heading).get().first() > 1 { pagebreak(weak: true) }
  it
}
#show raw: set text(font: "DejaVu Sans Mono", size: 8.5pt)
#show raw.where(block: true): it => context {
  if target() == "html" { it } else { block(fill: luma(245), inset: 6pt, radius: 2pt, width: 100%, it) }
}
#show figure: set block(breakable: false)
#show figure.where(kind: table): set figure.caption(position: top)
#show table: set text(size: 9pt)
#set table(stroke: (x, y) => if y == 0 { (bottom: 0.6pt) } else { none }, inset: (x: 5pt, y: 3pt))
#show math.equation.where(block: true): it => context {
  if target() == "html" { html.elem("div", attrs: (class: "equation"), html.frame(it)) } else { it }
}
#let report-title(title, lines) = context {
  if target() == "html" {
    html.elem("style", "body { max-width: 50em; margin: 2em auto; padding: 0 1em; font-family: 'Libertinus Serif', Georgia, 'Times New Roman', serif; font-size: 17px; line-height: 1.45; color: #111; }
h1 { font-size: 1.8em; margin-bottom: 0.2em; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; } h3 { margin-top: 1.5em; }
p.subtitle { margin: 0.1em 0; color: #444; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; height: auto; } figcaption { text-align: center; font-size: 0.95em; color: #333; }
table { border-collapse: collapse; margin: 0.5em auto; font-variant-numeric: tabular-nums; } th, td { padding: 2px 8px; } td { white-space: nowrap; } thead th, tr:first-child th { border-bottom: 1px solid #444; }
div.equation { display: flex; justify-content: center; margin: 0.8em 0; }
pre { background: #f5f5f5; padding: 6px 8px; overflow-x: auto; font-size: 0.85em; } code { font-size: 0.9em; }")
    html.elem("h1", title)
    for l in lines { if l != "" { html.elem("p", attrs: (class: "subtitle"), l) } }
  } else {
    align(center, block(below: 1.5em, {
      text(17pt, weight: "bold", title)
      for l in lines { if l != "" { linebreak(); text(10pt, fill: luma(60), l) } }
    }))
  }
}
"##;

/// Typst's two warnings that every HTML export gives: not kept.
fn kept(warnings: &[SourceDiagnostic]) -> Vec<String> {
    warnings
        .iter()
        .map(|w| w.message.to_string())
        .filter(|m| {
            !m.starts_with("html export is under active development")
                && !m.starts_with("page set rule was ignored")
        })
        .collect()
}

fn typeset_error(target: &'static str, errors: &[SourceDiagnostic]) -> PublishError {
    PublishError::Typeset {
        target,
        message: errors
            .iter()
            .map(|e| e.message.to_string())
            .collect::<Vec<_>>()
            .join("; "),
    }
}

/// A reproducible PDF: no creation date, an identifier made from the title.
fn pdf_options() -> typst_pdf::PdfOptions {
    typst_pdf::PdfOptions {
        timestamp: None,
        ..typst_pdf::PdfOptions::default()
    }
}

/// The fonts Typst ships, parsed once.
fn fonts() -> &'static (Vec<Font>, LazyHash<FontBook>) {
    static FONTS: std::sync::OnceLock<(Vec<Font>, LazyHash<FontBook>)> = std::sync::OnceLock::new();
    FONTS.get_or_init(|| {
        let fonts: Vec<Font> = typst_assets::fonts()
            .flat_map(|data| Font::iter(Bytes::new(data)))
            .collect();
        let book = LazyHash::new(FontBook::from_fonts(&fonts));
        (fonts, book)
    })
}

fn file_id(path: &str) -> FileId {
    // The paths are this module's own ("/main.typ", "/fig/NAME"), which are valid.
    let vpath = VirtualPath::new(path)
        .unwrap_or_else(|_| VirtualPath::new("/invalid").expect("a literal virtual path is valid"));
    RootedPath::new(VirtualRoot::Project, vpath).intern()
}

/// Typst's view of the report: one source file and the figures, all in memory; no file system,
/// no packages, no system fonts.
struct ReportWorld {
    library: LazyHash<Library>,
    main: Source,
    files: HashMap<FileId, Bytes>,
}

impl ReportWorld {
    fn new(doc: &Document) -> ReportWorld {
        let mut files = HashMap::new();
        for b in &doc.blocks {
            if let Block::Figure { name, png, .. } = b {
                files.insert(file_id(&format!("/fig/{name}")), Bytes::new(png.clone()));
            }
        }
        ReportWorld {
            library: LazyHash::new(Library::default()),
            main: Source::new(file_id("/main.typ"), doc.typst_source()),
            files,
        }
    }

    /// The same world with Typst's HTML export enabled.
    fn with_html(self) -> ReportWorld {
        let features = [Feature::Html].into_iter().collect();
        ReportWorld {
            library: LazyHash::new(Library::builder().with_features(features).build()),
            ..self
        }
    }
}

impl World for ReportWorld {
    fn library(&self) -> &LazyHash<Library> {
        &self.library
    }

    fn book(&self) -> &LazyHash<FontBook> {
        &fonts().1
    }

    fn main(&self) -> FileId {
        self.main.id()
    }

    fn source(&self, id: FileId) -> FileResult<Source> {
        if id == self.main.id() {
            Ok(self.main.clone())
        } else {
            Err(FileError::AccessDenied)
        }
    }

    fn file(&self, id: FileId) -> FileResult<Bytes> {
        self.files.get(&id).cloned().ok_or(FileError::AccessDenied)
    }

    fn font(&self, index: usize) -> Option<Font> {
        fonts().0.get(index).cloned()
    }

    fn today(&self, _offset: Option<Duration>) -> Option<Datetime> {
        // Reports carry no date, so the same run gives the same bytes.
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_escape_everything_typst_would_read() {
        assert_eq!(string(r#"a "b" \c"#), r#""a \"b\" \\c""#);
        assert_eq!(string("x\ny"), r#""x\ny""#);
    }

    #[test]
    fn markup_characters_in_text_are_text() {
        // Characters that are markup in Typst (#, *, _, $, @, <, [, =) come out as written.
        let mut d = Document {
            title: "T".into(),
            ..Document::default()
        };
        d.text("a*b*_c_ $x$ @ref <lbl> [x] = #set");
        let p = d.publish().expect("typesets");
        assert!(
            p.html
                .contains("<p>a*b*_c_ $x$ @ref &lt;lbl> [x] = #set</p>"),
            "{}",
            p.html
        );
    }

    #[test]
    fn tall_figures_are_limited_by_height_wide_ones_by_width() {
        let png = |w: u32, h: u32| {
            let mut b = vec![0u8; 16];
            b.extend(w.to_be_bytes());
            b.extend(h.to_be_bytes());
            b
        };
        // 1000 × 1800 at 92 % of 17 cm would be 28.2 cm tall.
        assert_eq!(figure_size(&png(1000, 1800)), "height: 22cm");
        // 1000 × 800: 12.5 cm.
        assert_eq!(figure_size(&png(1000, 800)), "width: 92%");
        assert_eq!(figure_size(b"not a png"), "width: 92%");
    }

    #[test]
    fn ragged_table_is_an_error() {
        let d = Document {
            title: "T".into(),
            blocks: vec![Block::Table(Table {
                caption: "c".into(),
                header: vec!["a".into(), "b".into()],
                rows: vec![vec!["1".into()]],
                right: vec![],
            })],
            ..Document::default()
        };
        assert!(matches!(
            d.publish(),
            Err(PublishError::Table {
                row: 0,
                cells: 1,
                header: 2,
                ..
            })
        ));
    }
}

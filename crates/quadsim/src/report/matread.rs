//! Reading MATLAB Level 5 MAT-files, as MATLAB (`save`, `-v6` and the default `-v7`), GNU Octave
//! (`save -v7`, `-v6`, `-mat7-binary`) and `scipy.io.savemat` (with and without compression)
//! write them: numeric and logical arrays of every class (as f64), character arrays, cell
//! arrays and structs, compressed (`miCOMPRESSED`, zlib) or not, either byte order. Version 7.3
//! files (HDF5) are recognised and refused with a clear error.
//!
//! Hand-written from the public format description ("MAT-File Format", MathWorks, Level 5), like
//! the writer in [`super::mat`]; zlib comes from `flate2`. Input is untrusted (submitted
//! files): every length is checked against the bytes that are there, decompression is capped
//! ([`Limits`]), nesting is bounded, and no input panics or allocates more than it holds.

use std::io::Read;

/// What a variable holds.
#[derive(Debug, Clone, PartialEq)]
pub enum MatData {
    /// A numeric or logical array, every class converted to f64, column-major (MATLAB's order).
    Numeric {
        /// The MATLAB class ("double", "single", "int32", "logical", ...).
        class: &'static str,
        /// The dimensions (at least two).
        dims: Vec<usize>,
        /// The real part.
        real: Vec<f64>,
        /// The imaginary part, for complex arrays.
        imag: Option<Vec<f64>>,
    },
    /// A character array; a 1×n or n×1 array is its text, a larger one its characters in
    /// column-major order.
    Char {
        /// The dimensions.
        dims: Vec<usize>,
        /// The characters.
        text: String,
    },
    /// A cell array, column-major.
    Cell {
        /// The dimensions.
        dims: Vec<usize>,
        /// The cells.
        cells: Vec<MatData>,
    },
    /// A struct array: field names, and per element (column-major) one value per field.
    Struct {
        /// The dimensions.
        dims: Vec<usize>,
        /// The field names.
        fields: Vec<String>,
        /// `elements[e][f]`: field `f` of element `e`.
        elements: Vec<Vec<MatData>>,
    },
    /// A class this reader does not decode (sparse, object, function handle, opaque).
    Unsupported {
        /// The MATLAB class number (Table 1-3 of the format description).
        class: u8,
    },
}

impl MatData {
    /// The dimensions (empty for an unsupported class).
    pub fn dims(&self) -> &[usize] {
        match self {
            MatData::Numeric { dims, .. }
            | MatData::Char { dims, .. }
            | MatData::Cell { dims, .. }
            | MatData::Struct { dims, .. } => dims,
            MatData::Unsupported { .. } => &[],
        }
    }

    /// A short description for messages ("double 101×2", "char 1×12", "struct 1×1").
    pub fn describe(&self) -> String {
        let dims = |d: &[usize]| {
            d.iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join("×")
        };
        match self {
            MatData::Numeric {
                class,
                dims: d,
                imag,
                ..
            } => format!(
                "{}{class} {}",
                if imag.is_some() { "complex " } else { "" },
                dims(d)
            ),
            MatData::Char { dims: d, .. } => format!("char {}", dims(d)),
            MatData::Cell { dims: d, .. } => format!("cell {}", dims(d)),
            MatData::Struct { dims: d, .. } => format!("struct {}", dims(d)),
            MatData::Unsupported { class } => format!("unsupported class {class}"),
        }
    }

    /// Field `name` of a 1×1 struct.
    pub fn field(&self, name: &str) -> Option<&MatData> {
        match self {
            MatData::Struct {
                fields, elements, ..
            } if elements.len() == 1 => fields
                .iter()
                .position(|f| f == name)
                .map(|i| &elements[0][i]),
            _ => None,
        }
    }
}

/// One variable of a MAT-file.
#[derive(Debug, Clone, PartialEq)]
pub struct MatVariable {
    /// Its name.
    pub name: String,
    /// Its value.
    pub value: MatData,
    /// Whether it was stored compressed (`miCOMPRESSED`, MATLAB's `-v7`).
    pub compressed: bool,
}

/// Bounds on what reading a file may take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// The most bytes all compressed variables may inflate to, together (default 1 GiB).
    pub inflated: u64,
    /// The deepest nesting of cells and structs (default 32).
    pub depth: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            inflated: 1 << 30,
            depth: 32,
        }
    }
}

/// Why a file cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MatReadError {
    /// Shorter than a MAT-file header.
    #[error("not a MAT-file: {0} bytes, shorter than the 128-byte header")]
    TooShort(usize),
    /// A MATLAB 7.3 file (HDF5).
    #[error("a MATLAB 7.3 MAT-file (HDF5), which this reader does not read: save it with save(..., '-v7') in MATLAB, or scipy.io.savemat / Octave's save -v7")]
    V73,
    /// Not a Level 5 file (a Level 4 file, text, anything else).
    #[error("not a Level 5 MAT-file (no 'MI'/'IM' endian indicator at byte 126): {0}")]
    NotLevel5(String),
    /// The data stops inside an element.
    #[error("truncated: {what} at byte {offset} needs {needed} bytes, {left} are left")]
    Truncated {
        /// What was being read.
        what: &'static str,
        /// Where (in the file, or inside a decompressed element).
        offset: usize,
        /// Bytes needed.
        needed: u64,
        /// Bytes left.
        left: usize,
    },
    /// An element that does not make sense.
    #[error("malformed at byte {offset}: {why}")]
    Malformed {
        /// Where.
        offset: usize,
        /// Why.
        why: String,
    },
    /// A compressed element that does not inflate.
    #[error("a compressed variable at byte {offset} does not decompress: {why}")]
    Inflate {
        /// Where.
        offset: usize,
        /// zlib's message.
        why: String,
    },
    /// Compressed variables inflating past [`Limits::inflated`].
    #[error("the compressed variables inflate to more than {limit} bytes")]
    TooLarge {
        /// The limit.
        limit: u64,
    },
    /// Cells and structs nested deeper than [`Limits::depth`].
    #[error("cells or structs nested deeper than {0} levels")]
    TooDeep(usize),
}

// Data types (Table 1-1).
const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MI_UTF8: u32 = 16;
const MI_UTF16: u32 = 17;
const MI_UTF32: u32 = 18;

/// The class names of the numeric classes 6..=15 (Table 1-3).
fn numeric_class(c: u8) -> Option<&'static str> {
    Some(match c {
        6 => "double",
        7 => "single",
        8 => "int8",
        9 => "uint8",
        10 => "int16",
        11 => "uint16",
        12 => "int32",
        13 => "uint32",
        14 => "int64",
        15 => "uint64",
        _ => return None,
    })
}

/// Reads every variable of the MAT-file `bytes` within the default [`Limits`].
pub fn read(bytes: &[u8]) -> Result<Vec<MatVariable>, MatReadError> {
    read_within(bytes, &Limits::default())
}

/// Reads every variable of the MAT-file `bytes` within `limits`.
pub fn read_within(bytes: &[u8], limits: &Limits) -> Result<Vec<MatVariable>, MatReadError> {
    if bytes.len() >= 8 && &bytes[..8] == b"\x89HDF\r\n\x1a\n" {
        return Err(MatReadError::V73);
    }
    if bytes.len() < 128 {
        return Err(MatReadError::TooShort(bytes.len()));
    }
    let text = String::from_utf8_lossy(&bytes[..116]);
    if text.starts_with("MATLAB 7.3 MAT-file")
        || (bytes.len() >= 520 && &bytes[512..520] == b"\x89HDF\r\n\x1a\n")
    {
        return Err(MatReadError::V73);
    }
    let big = match &bytes[126..128] {
        b"IM" => false,
        b"MI" => true,
        _ => {
            let shown: String = text.chars().take(40).filter(|c| !c.is_control()).collect();
            return Err(MatReadError::NotLevel5(format!("it begins with {shown:?}")));
        }
    };
    let mut r = Reader {
        bytes,
        pos: 128,
        big,
        depth_limit: limits.depth,
        base: 0,
    };
    let mut inflated = 0u64;
    let mut vars = Vec::new();
    while r.pos + 8 <= bytes.len() {
        let at = r.pos;
        let (ty, size, small) = r.tag()?;
        if small {
            // A small element at the top level holds no variable: skip its 8 bytes.
            r.pos = at + 8;
            continue;
        }
        let body = r.take(size, "a variable")?;
        // Uncompressed elements are padded to 8 bytes; compressed ones are not.
        if ty != MI_COMPRESSED {
            r.pad8(at)?;
        }
        match ty {
            MI_MATRIX => {
                let mut m = Reader {
                    bytes: body,
                    pos: 0,
                    big,
                    depth_limit: limits.depth,
                    base: at + 8,
                };
                let (name, value) = m.matrix(limits.depth)?;
                vars.push(MatVariable {
                    name,
                    value,
                    compressed: false,
                });
            }
            MI_COMPRESSED => {
                let budget = limits.inflated.saturating_sub(inflated);
                let data = inflate(body, budget, at, limits.inflated)?;
                inflated += data.len() as u64;
                let mut c = Reader {
                    bytes: &data,
                    pos: 0,
                    big,
                    depth_limit: limits.depth,
                    base: 0,
                };
                let (ty, size, small) = c.tag()?;
                if ty != MI_MATRIX || small {
                    return Err(MatReadError::Malformed {
                        offset: at,
                        why: format!("a compressed element holds type {ty}, not a matrix"),
                    });
                }
                let inner = c.take(size, "a compressed variable")?;
                let mut m = Reader {
                    bytes: inner,
                    pos: 0,
                    big,
                    depth_limit: limits.depth,
                    base: 8,
                };
                let (name, value) = m.matrix(limits.depth)?;
                vars.push(MatVariable {
                    name,
                    value,
                    compressed: true,
                });
            }
            _ => {} // other top-level elements carry no variable
        }
    }
    Ok(vars)
}

/// Inflates a zlib stream into at most `budget` bytes.
fn inflate(body: &[u8], budget: u64, at: usize, limit: u64) -> Result<Vec<u8>, MatReadError> {
    let mut out = Vec::new();
    let mut z = flate2::read::ZlibDecoder::new(body).take(budget.saturating_add(1));
    z.read_to_end(&mut out).map_err(|e| MatReadError::Inflate {
        offset: at,
        why: e.to_string(),
    })?;
    if out.len() as u64 > budget {
        return Err(MatReadError::TooLarge { limit });
    }
    Ok(out)
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    big: bool,
    /// [`Limits::depth`], for the message.
    depth_limit: usize,
    /// Offset of `bytes` in the file (for messages; 0 inside decompressed data).
    base: usize,
}

impl<'a> Reader<'a> {
    fn at(&self) -> usize {
        self.base + self.pos
    }

    fn u32_at(&self, p: usize) -> u32 {
        let b = [
            self.bytes[p],
            self.bytes[p + 1],
            self.bytes[p + 2],
            self.bytes[p + 3],
        ];
        if self.big {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        }
    }

    fn need(&self, what: &'static str, n: u64) -> Result<(), MatReadError> {
        let left = self.bytes.len() - self.pos;
        if n > left as u64 {
            return Err(MatReadError::Truncated {
                what,
                offset: self.at(),
                needed: n,
                left,
            });
        }
        Ok(())
    }

    /// An element's tag: (type, size, small). A small element's data (≤ 4 bytes) stays in the
    /// tag's second word, where `take` then finds it.
    fn tag(&mut self) -> Result<(u32, u64, bool), MatReadError> {
        self.need("an element tag", 8)?;
        let first = self.u32_at(self.pos);
        let small = first >> 16;
        if small != 0 {
            // Small data element: the low (or, big-endian, high) half is the type.
            let (ty, size) = (first & 0xffff, u64::from(small));
            if size > 4 {
                return Err(MatReadError::Malformed {
                    offset: self.at(),
                    why: format!("a small element of {size} bytes (at most 4)"),
                });
            }
            self.pos += 4;
            return Ok((ty, size, true));
        }
        let size = u64::from(self.u32_at(self.pos + 4));
        self.pos += 8;
        Ok((first, size, false))
    }

    fn take(&mut self, n: u64, what: &'static str) -> Result<&'a [u8], MatReadError> {
        self.need(what, n)?;
        let n = n as usize;
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    /// Skips the padding after an element that started at `start` (a small element occupies 8
    /// bytes; others pad their data to a multiple of 8). Missing padding at the very end is
    /// accepted.
    fn pad8(&mut self, start: usize) -> Result<(), MatReadError> {
        let used = self.pos - (start - self.base);
        let padded = used.div_ceil(8) * 8;
        self.pos = (start - self.base + padded).min(self.bytes.len());
        Ok(())
    }

    /// One data element: its type and bytes.
    fn element(&mut self, what: &'static str) -> Result<(u32, &'a [u8]), MatReadError> {
        let start = self.at();
        let (ty, size, small) = self.tag()?;
        let data = self.take(size, what)?;
        if small {
            // The small element's 8 bytes: 4 of tag, 4 of data (whatever its size).
            self.pos = (start - self.base + 8).min(self.bytes.len());
        } else {
            self.pad8(start)?;
        }
        Ok((ty, data))
    }

    /// A matrix element's body: (name, value); `depth` more levels of cells and structs may
    /// nest inside it.
    fn matrix(&mut self, depth: usize) -> Result<(String, MatData), MatReadError> {
        if self.bytes.is_empty() {
            // An empty matrix element (MATLAB writes these for empty cells).
            return Ok((
                String::new(),
                MatData::Numeric {
                    class: "double",
                    dims: vec![0, 0],
                    real: vec![],
                    imag: None,
                },
            ));
        }
        let at = self.at();
        let (ty, flags) = self.element("array flags")?;
        if ty != MI_UINT32 || flags.len() < 8 {
            return Err(MatReadError::Malformed {
                offset: at,
                why: "array flags missing".into(),
            });
        }
        let word = {
            let b = [flags[0], flags[1], flags[2], flags[3]];
            if self.big {
                u32::from_be_bytes(b)
            } else {
                u32::from_le_bytes(b)
            }
        };
        let class = (word & 0xff) as u8;
        let complex = word & 0x0800 != 0;
        let logical = word & 0x0200 != 0;
        let at = self.at();
        let (ty, d) = self.element("dimensions")?;
        let dims = self.ints(ty, d, at)?;
        if dims.len() < 2 {
            return Err(MatReadError::Malformed {
                offset: at,
                why: format!("{} dimensions (at least 2)", dims.len()),
            });
        }
        let dims: Vec<usize> = dims
            .iter()
            .map(|&v| {
                usize::try_from(v).map_err(|_| MatReadError::Malformed {
                    offset: at,
                    why: format!("dimension {v}"),
                })
            })
            .collect::<Result<_, _>>()?;
        let count = dims
            .iter()
            .try_fold(1usize, |a, &b| a.checked_mul(b))
            .ok_or(MatReadError::Malformed {
                offset: at,
                why: "dimensions overflow".into(),
            })?;
        let (_, name) = self.element("the array name")?;
        let name = String::from_utf8_lossy(name).into_owned();
        let value = match class {
            1 => {
                // Cell: one matrix element per cell.
                if depth == 0 {
                    return Err(MatReadError::TooDeep(self.depth_limit));
                }
                let mut cells = Vec::new();
                for _ in 0..count {
                    cells.push(self.sub_matrix(depth - 1)?);
                }
                MatData::Cell { dims, cells }
            }
            2 => {
                if depth == 0 {
                    return Err(MatReadError::TooDeep(self.depth_limit));
                }
                let fat = self.at();
                let (_, len) = self.element("the field name length")?;
                let len = self.ints(MI_INT32, len, fat)?;
                let len = match len.first() {
                    Some(&l) if l > 0 && l <= 4096 => l as usize,
                    _ => {
                        return Err(MatReadError::Malformed {
                            offset: fat,
                            why: "field name length".into(),
                        })
                    }
                };
                let (_, names) = self.element("the field names")?;
                let fields: Vec<String> = names
                    .chunks(len)
                    .map(|c| {
                        let end = c.iter().position(|&b| b == 0).unwrap_or(c.len());
                        String::from_utf8_lossy(&c[..end]).into_owned()
                    })
                    .collect();
                if fields.is_empty() && count > 1 << 20 {
                    // Elements without fields take no bytes: bound them by something else.
                    return Err(MatReadError::Malformed {
                        offset: fat,
                        why: format!("a struct array of {count} elements without fields"),
                    });
                }
                let mut elements = Vec::new();
                for _ in 0..count {
                    let mut e = Vec::with_capacity(fields.len());
                    for _ in 0..fields.len() {
                        e.push(self.sub_matrix(depth - 1)?);
                    }
                    elements.push(e);
                }
                MatData::Struct {
                    dims,
                    fields,
                    elements,
                }
            }
            4 => {
                let at = self.at();
                let (ty, data) = self.element("the characters")?;
                let text = self.chars(ty, data, at)?;
                MatData::Char { dims, text }
            }
            c => match numeric_class(c) {
                Some(name) => {
                    let at = self.at();
                    let (ty, data) = self.element("the real part")?;
                    let real = self.numbers(ty, data, at)?;
                    let imag = if complex {
                        let at = self.at();
                        let (ty, data) = self.element("the imaginary part")?;
                        Some(self.numbers(ty, data, at)?)
                    } else {
                        None
                    };
                    if real.len() != count || imag.as_ref().is_some_and(|v| v.len() != count) {
                        return Err(MatReadError::Malformed {
                            offset: at,
                            why: format!(
                                "{} values for dimensions {dims:?} ({count} expected)",
                                real.len()
                            ),
                        });
                    }
                    MatData::Numeric {
                        class: if logical { "logical" } else { name },
                        dims,
                        real,
                        imag,
                    }
                }
                None => MatData::Unsupported { class: c },
            },
        };
        Ok((name, value))
    }

    /// A nested matrix element (a cell or a struct field).
    fn sub_matrix(&mut self, depth: usize) -> Result<MatData, MatReadError> {
        let at = self.at();
        let (ty, body) = self.element("a cell or field")?;
        if ty != MI_MATRIX {
            return Err(MatReadError::Malformed {
                offset: at,
                why: format!("a cell or field of type {ty}, not a matrix"),
            });
        }
        let mut m = Reader {
            bytes: body,
            pos: 0,
            big: self.big,
            depth_limit: self.depth_limit,
            base: at + 8,
        };
        Ok(m.matrix(depth)?.1)
    }

    fn ints(&self, ty: u32, data: &[u8], at: usize) -> Result<Vec<i64>, MatReadError> {
        Ok(self
            .numbers(ty, data, at)?
            .into_iter()
            .map(|v| v as i64)
            .collect())
    }

    /// Numbers of data type `ty`, as f64.
    fn numbers(&self, ty: u32, data: &[u8], at: usize) -> Result<Vec<f64>, MatReadError> {
        let width = match ty {
            MI_INT8 | MI_UINT8 => 1,
            MI_INT16 | MI_UINT16 => 2,
            MI_INT32 | MI_UINT32 | MI_SINGLE => 4,
            MI_DOUBLE | MI_INT64 | MI_UINT64 => 8,
            _ => {
                return Err(MatReadError::Malformed {
                    offset: at,
                    why: format!("numbers of data type {ty}"),
                })
            }
        };
        if !data.len().is_multiple_of(width) {
            return Err(MatReadError::Malformed {
                offset: at,
                why: format!("{} bytes of {width}-byte numbers", data.len()),
            });
        }
        let big = self.big;
        let word = |c: &[u8]| -> u64 {
            let mut b = [0u8; 8];
            if big {
                b[8 - c.len()..].copy_from_slice(c);
                u64::from_be_bytes(b)
            } else {
                b[..c.len()].copy_from_slice(c);
                u64::from_le_bytes(b)
            }
        };
        Ok(data
            .chunks_exact(width)
            .map(|c| {
                let w = word(c);
                match ty {
                    MI_INT8 => f64::from(w as u8 as i8),
                    MI_UINT8 => f64::from(w as u8),
                    MI_INT16 => f64::from(w as u16 as i16),
                    MI_UINT16 => f64::from(w as u16),
                    MI_INT32 => f64::from(w as u32 as i32),
                    MI_UINT32 => f64::from(w as u32),
                    MI_SINGLE => f64::from(f32::from_bits(w as u32)),
                    MI_INT64 => w as i64 as f64,
                    MI_UINT64 => w as f64,
                    _ => f64::from_bits(w),
                }
            })
            .collect())
    }

    /// Characters of data type `ty`.
    fn chars(&self, ty: u32, data: &[u8], at: usize) -> Result<String, MatReadError> {
        match ty {
            MI_UTF8 | MI_UINT8 | MI_INT8 => Ok(String::from_utf8_lossy(data).into_owned()),
            MI_UTF16 | MI_UINT16 => {
                let units: Vec<u16> = self
                    .numbers(MI_UINT16, data, at)?
                    .into_iter()
                    .map(|v| v as u16)
                    .collect();
                Ok(String::from_utf16_lossy(&units))
            }
            MI_UTF32 | MI_UINT32 | MI_INT32 => Ok(self
                .numbers(MI_UINT32, data, at)?
                .into_iter()
                .map(|v| char::from_u32(v as u32).unwrap_or('\u{fffd}'))
                .collect()),
            _ => Err(MatReadError::Malformed {
                offset: at,
                why: format!("characters of data type {ty}"),
            }),
        }
    }
}

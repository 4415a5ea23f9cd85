//! Shared by the fuzz targets: a strict reader of the MAT-files `quadsim::report::mat` writes,
//! so that a target can check a file's structure and read its variables back.
//!
//! The reader follows the Level 5 layout `crates/quadsim/src/report/mat.rs` describes: a
//! 128-byte header (ASCII text, no subsystem data, version 0x0100, "IM"), then one `miMATRIX`
//! element per variable. Every tag's byte count must match what follows it exactly (the
//! element's subelements fill it, padding to 8 bytes included, padding bytes zero), and nothing
//! may follow the last element.

use quadsim::report::mat::MatValue;

const MI_INT8: u32 = 1;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;
const MI_UTF16: u32 = 17;
const MI_UTF32: u32 = 18;
const MX_CELL_CLASS: u32 = 1;
const MX_STRUCT_CLASS: u32 = 2;
const MX_CHAR_CLASS: u32 = 4;
const MX_DOUBLE_CLASS: u32 = 6;

/// A structural error, with the byte offset where it was found.
pub type Error = String;

fn u32_at(b: &[u8], i: usize) -> Result<u32, Error> {
    b.get(i..i + 4)
        .map(|s| u32::from_le_bytes(s.try_into().unwrap()))
        .ok_or_else(|| format!("offset {i}: truncated (file of {} bytes)", b.len()))
}

/// Reads one data element (not `miMATRIX`) at `*p`, inside `b[..end]`: its type and payload;
/// moves `*p` past it and its padding.
fn element<'a>(b: &'a [u8], p: &mut usize, end: usize) -> Result<(u32, &'a [u8]), Error> {
    let at = *p;
    let tag = u32_at(b, at)?;
    if tag >> 16 != 0 {
        // Small data element: 1-4 bytes in the tag's second word.
        let (n, ty) = ((tag >> 16) as usize, tag & 0xffff);
        if n > 4 {
            return Err(format!("offset {at}: small element of {n} bytes"));
        }
        if at + 8 > end {
            return Err(format!("offset {at}: small element runs past its parent"));
        }
        if b[at + 4 + n..at + 8].iter().any(|&x| x != 0) {
            return Err(format!("offset {at}: non-zero padding"));
        }
        *p = at + 8;
        return Ok((ty, &b[at + 4..at + 4 + n]));
    }
    let n = u32_at(b, at + 4)? as usize;
    if n > 0 && n <= 4 {
        return Err(format!(
            "offset {at}: {n} bytes not in the small element format"
        ));
    }
    let padded = n.div_ceil(8) * 8;
    if at + 8 + padded > end {
        return Err(format!(
            "offset {at}: element of {n} bytes runs past its parent (ends at {end})"
        ));
    }
    if b[at + 8 + n..at + 8 + padded].iter().any(|&x| x != 0) {
        return Err(format!("offset {at}: non-zero padding"));
    }
    *p = at + 8 + padded;
    Ok((tag, &b[at + 8..at + 8 + n]))
}

/// Reads the `miMATRIX` element at `*p` (inside `b[..end]`): its name and value.
fn matrix(b: &[u8], p: &mut usize, end: usize) -> Result<(String, MatValue), Error> {
    let at = *p;
    if u32_at(b, at)? != MI_MATRIX {
        return Err(format!("offset {at}: expected miMATRIX"));
    }
    let n = u32_at(b, at + 4)? as usize;
    let stop = at + 8 + n;
    if n % 8 != 0 || stop > end {
        return Err(format!(
            "offset {at}: miMATRIX of {n} bytes (ends at {stop}, its parent at {end})"
        ));
    }
    let mut q = at + 8;
    let (ty, flags) = element(b, &mut q, stop)?;
    if ty != MI_UINT32 || flags.len() != 8 {
        return Err(format!("offset {at}: array flags"));
    }
    let class = u32::from_le_bytes(flags[..4].try_into().unwrap());
    let (ty, dims) = element(b, &mut q, stop)?;
    if ty != MI_INT32 || dims.len() != 8 {
        return Err(format!("offset {at}: dimensions"));
    }
    let rows = i32::from_le_bytes(dims[..4].try_into().unwrap());
    let cols = i32::from_le_bytes(dims[4..].try_into().unwrap());
    if rows < 0 || cols < 0 {
        return Err(format!("offset {at}: negative dimensions {rows}×{cols}"));
    }
    let (rows, cols) = (rows as usize, cols as usize);
    let (ty, name) = element(b, &mut q, stop)?;
    if ty != MI_INT8 {
        return Err(format!("offset {at}: name type {ty}"));
    }
    let name = String::from_utf8(name.to_vec()).map_err(|_| format!("offset {at}: name"))?;
    let value = match class & 0xff {
        MX_DOUBLE_CLASS => {
            let (ty, data) = element(b, &mut q, stop)?;
            if ty != MI_DOUBLE || data.len() != 8 * rows * cols {
                return Err(format!(
                    "offset {at}: {rows}×{cols} double with {} data bytes of type {ty}",
                    data.len()
                ));
            }
            MatValue::Double {
                rows,
                cols,
                data: data
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                    .collect(),
            }
        }
        MX_CHAR_CLASS => {
            let (ty, data) = element(b, &mut q, stop)?;
            if rows != 1 {
                return Err(format!("offset {at}: char array of {rows} rows"));
            }
            let text = match ty {
                MI_UINT16 | MI_UTF16 if data.len() == 2 * cols => {
                    let units: Vec<u16> = data
                        .chunks_exact(2)
                        .map(|c| u16::from_le_bytes(c.try_into().unwrap()))
                        .collect();
                    let s = String::from_utf16(&units)
                        .map_err(|_| format!("offset {at}: invalid UTF-16"))?;
                    if ty == MI_UINT16 && !s.is_ascii() {
                        return Err(format!("offset {at}: non-ASCII text as miUINT16"));
                    }
                    if s.chars().count() != cols {
                        // The readers count one element per character (code point).
                        return Err(format!(
                            "offset {at}: {cols} elements but {} characters",
                            s.chars().count()
                        ));
                    }
                    s
                }
                MI_UTF32 if data.len() == 4 * cols => data
                    .chunks_exact(4)
                    .map(|c| char::from_u32(u32::from_le_bytes(c.try_into().unwrap())))
                    .collect::<Option<String>>()
                    .ok_or_else(|| format!("offset {at}: invalid UTF-32"))?,
                _ => {
                    return Err(format!(
                        "offset {at}: 1×{cols} char array with {} data bytes of type {ty}",
                        data.len()
                    ))
                }
            };
            MatValue::Char(text)
        }
        MX_CELL_CLASS => {
            let mut cells = Vec::new();
            for _ in 0..rows * cols {
                let (sub, value) = matrix(b, &mut q, stop)?;
                if !sub.is_empty() {
                    return Err(format!("offset {at}: a cell has a name '{sub}'"));
                }
                cells.push(value);
            }
            MatValue::Cell { rows, cols, cells }
        }
        MX_STRUCT_CLASS => {
            // quadsim writes 1×1 structs and 1×n struct arrays (a 1×1 one reads as a struct).
            if rows != 1 {
                return Err(format!("offset {at}: {rows}×{cols} struct"));
            }
            let (ty, len) = element(b, &mut q, stop)?;
            if ty != MI_INT32 || len.len() != 4 {
                return Err(format!("offset {at}: field name length"));
            }
            let len = i32::from_le_bytes(len.try_into().unwrap());
            if !(1..=64).contains(&len) {
                return Err(format!("offset {at}: field name length {len}"));
            }
            let len = len as usize;
            let (ty, names) = element(b, &mut q, stop)?;
            if ty != MI_INT8 || names.len() % len != 0 {
                return Err(format!("offset {at}: field names"));
            }
            let mut fields = Vec::new();
            for chunk in names.chunks_exact(len) {
                let end_of_name = chunk.iter().position(|&c| c == 0).ok_or_else(|| {
                    format!("offset {at}: a field name without its terminating NUL")
                })?;
                fields.push(
                    String::from_utf8(chunk[..end_of_name].to_vec())
                        .map_err(|_| format!("offset {at}: field name"))?,
                );
            }
            // Element by element, each element's fields in order.
            let mut elements = Vec::new();
            for _ in 0..cols {
                let mut values = Vec::new();
                for field in &fields {
                    let (sub, value) = matrix(b, &mut q, stop)?;
                    if !sub.is_empty() {
                        return Err(format!("offset {at}: field '{field}' has a name '{sub}'"));
                    }
                    values.push(value);
                }
                elements.push(values);
            }
            if cols == 1 {
                MatValue::Struct(fields.into_iter().zip(elements.remove(0)).collect())
            } else {
                MatValue::StructArray { fields, elements }
            }
        }
        c => return Err(format!("offset {at}: class {c}")),
    };
    if q != stop {
        return Err(format!(
            "offset {at}: miMATRIX says {n} bytes, its subelements take {}",
            q - at - 8
        ));
    }
    *p = stop;
    Ok((name, value))
}

/// Checks the whole file and reads its variables back: the header text, and (name, value)
/// per variable, in order.
pub fn read_mat(b: &[u8]) -> Result<(String, Vec<(String, MatValue)>), Error> {
    if b.len() < 128 {
        return Err(format!("{} bytes: no 128-byte header", b.len()));
    }
    let text = &b[..116];
    if !text.starts_with(b"MATLAB 5.0 MAT-file") {
        return Err("the header text does not start with \"MATLAB 5.0 MAT-file\"".into());
    }
    if text.iter().any(|&c| !(0x20..0x7f).contains(&c)) {
        return Err("the header text is not printable ASCII".into());
    }
    if b[116..124].iter().any(|&c| c != 0) {
        return Err("the subsystem data offset is not zero".into());
    }
    if b[124..128] != [0x00, 0x01, b'I', b'M'] {
        return Err(format!("version and endian bytes {:?}", &b[124..128]));
    }
    let mut p = 128;
    let mut vars = Vec::new();
    while p < b.len() {
        vars.push(matrix(b, &mut p, b.len())?);
    }
    Ok((String::from_utf8_lossy(text).into_owned(), vars))
}

/// Whether two values are the same, doubles compared bit for bit (NaN payloads and −0.0
/// included).
pub fn same(a: &MatValue, b: &MatValue) -> bool {
    match (a, b) {
        (
            MatValue::Double {
                rows: r1,
                cols: c1,
                data: d1,
            },
            MatValue::Double {
                rows: r2,
                cols: c2,
                data: d2,
            },
        ) => {
            r1 == r2
                && c1 == c2
                && d1.len() == d2.len()
                && d1.iter().zip(d2).all(|(x, y)| x.to_bits() == y.to_bits())
        }
        (MatValue::Char(x), MatValue::Char(y)) => x == y,
        (MatValue::Struct(f1), MatValue::Struct(f2)) => {
            f1.len() == f2.len()
                && f1
                    .iter()
                    .zip(f2)
                    .all(|((n1, v1), (n2, v2))| n1 == n2 && same(v1, v2))
        }
        (
            MatValue::Cell {
                rows: r1,
                cols: c1,
                cells: x,
            },
            MatValue::Cell {
                rows: r2,
                cols: c2,
                cells: y,
            },
        ) => r1 == r2 && c1 == c2 && x.len() == y.len() && x.iter().zip(y).all(|(a, b)| same(a, b)),
        (
            MatValue::StructArray {
                fields: f1,
                elements: e1,
            },
            MatValue::StructArray {
                fields: f2,
                elements: e2,
            },
        ) => {
            f1 == f2
                && e1.len() == e2.len()
                && e1
                    .iter()
                    .zip(e2)
                    .all(|(a, b)| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same(x, y)))
        }
        // A 1×1 struct array is a struct in the file.
        (MatValue::StructArray { fields, elements }, s @ MatValue::Struct(_))
        | (s @ MatValue::Struct(_), MatValue::StructArray { fields, elements })
            if elements.len() == 1 =>
        {
            same(
                &MatValue::Struct(fields.iter().cloned().zip(elements[0].clone()).collect()),
                s,
            )
        }
        _ => false,
    }
}

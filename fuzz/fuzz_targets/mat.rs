//! The MAT writer (`quadsim::report::mat::MatFile`) on arbitrary names (any Unicode, any
//! length), shapes, values (doubles, text, structs, cell arrays, struct arrays) and descriptions: `push` + `to_bytes`, and `write_streamed` into a
//! temporary folder. Never panics; an `Ok` file has a consistent structure (the 128-byte header,
//! every element's tag length matching what follows) and reads back as what was pushed; the
//! streamed file is the held file byte for byte; an `Err` leaves no file (partial or temporary)
//! behind.

#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::arbitrary::{self, Arbitrary};
use libfuzzer_sys::fuzz_target;
use quadsim::report::mat::{valid_name, MatFile, MatValue};
use quadsim_fuzz::{read_mat, same};

/// A value as the fuzzer builds it.
#[derive(Arbitrary, Debug)]
enum Value {
    /// `rows × cols`; with `exact`, `data` is cycled or cut to `rows·cols` values (when that is
    /// at most 4096), so that valid matrices are common.
    Double {
        rows: u64,
        cols: u64,
        data: Vec<f64>,
        exact: bool,
    },
    Char(String),
    Struct(Vec<(String, Value)>),
    /// `rows × cols` cells; with `exact`, `cells` is cycled or cut to `rows·cols` (at most 64).
    Cell {
        rows: u8,
        cols: u8,
        cells: Vec<Value>,
        exact: bool,
    },
    /// A 1×n struct array; with `exact`, every element is cut or padded to the fields' count.
    StructArray {
        fields: Vec<String>,
        elements: Vec<Vec<Value>>,
        exact: bool,
    },
}

/// The `MatValue`, nesting cut at depth 4 (the writer recurses into structs; the files quadsim
/// writes nest two deep).
fn build(v: &Value, depth: usize) -> MatValue {
    match v {
        Value::Double {
            rows,
            cols,
            data,
            exact,
        } => {
            let (rows, cols) = (*rows as usize, *cols as usize);
            let mut data = data.clone();
            if *exact {
                if let Some(n) = rows.checked_mul(cols).filter(|&n| n <= 4096) {
                    data = (0..n)
                        .map(|i| data.get(i % data.len().max(1)).copied().unwrap_or(0.5))
                        .collect();
                }
            }
            MatValue::Double { rows, cols, data }
        }
        Value::Char(s) => MatValue::Char(s.clone()),
        Value::Struct(fields) if depth < 4 => MatValue::Struct(
            fields
                .iter()
                .map(|(n, v)| (n.clone(), build(v, depth + 1)))
                .collect(),
        ),
        Value::Struct(_) => MatValue::Struct(Vec::new()),
        Value::Cell {
            rows,
            cols,
            cells,
            exact,
        } if depth < 4 => {
            let (rows, cols) = (*rows as usize, *cols as usize);
            let mut cells: Vec<MatValue> = cells.iter().map(|c| build(c, depth + 1)).collect();
            if *exact && rows * cols <= 64 {
                cells = (0..rows * cols)
                    .map(|i| {
                        cells
                            .get(i % cells.len().max(1))
                            .cloned()
                            .unwrap_or(MatValue::empty())
                    })
                    .collect();
            }
            MatValue::Cell { rows, cols, cells }
        }
        Value::StructArray {
            fields,
            elements,
            exact,
        } if depth < 4 => {
            let elements = elements
                .iter()
                .map(|e| {
                    let mut e: Vec<MatValue> = e.iter().map(|v| build(v, depth + 1)).collect();
                    if *exact {
                        e.resize(fields.len(), MatValue::text("pad"));
                    }
                    e
                })
                .collect();
            MatValue::StructArray {
                fields: fields.clone(),
                elements,
            }
        }
        Value::Cell { .. } | Value::StructArray { .. } => MatValue::empty(),
    }
}

/// Whether `to_bytes` must accept the value: valid unique names, consistent shapes.
fn valid(v: &MatValue) -> bool {
    match v {
        MatValue::Double { rows, cols, data } => {
            rows.checked_mul(*cols) == Some(data.len())
                && *rows <= i32::MAX as usize
                && *cols <= i32::MAX as usize
        }
        MatValue::Char(s) => s.chars().count() <= i32::MAX as usize,
        MatValue::Struct(fields) => {
            names_ok(fields.iter().map(|f| f.0.as_str())) && fields.iter().all(|f| valid(&f.1))
        }
        MatValue::Cell { rows, cols, cells } => {
            rows.checked_mul(*cols) == Some(cells.len()) && cells.iter().all(valid)
        }
        MatValue::StructArray { fields, elements } => {
            names_ok(fields.iter().map(String::as_str))
                && elements
                    .iter()
                    .all(|e| e.len() == fields.len() && e.iter().all(valid))
        }
    }
}

fn names_ok<'a>(names: impl Iterator<Item = &'a str> + Clone) -> bool {
    let v: Vec<&str> = names.collect();
    v.iter().all(|n| valid_name(n)) && (0..v.len()).all(|i| !v[..i].contains(&v[i]))
}

#[derive(Arbitrary, Debug)]
struct Input {
    description: String,
    vars: Vec<(String, Value)>,
    /// The streamed matrix: its name, shape, values (cycled), and a column cut short.
    streamed_name: String,
    rows: u64,
    cols: u64,
    values: Vec<f64>,
    short_column: Option<u64>,
}

fn temp_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("quadsim-fuzz-mat-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("create the fuzz temp folder");
        d
    })
}

fuzz_target!(|input: Input| {
    let mut file = MatFile::new(&input.description);
    let vars: Vec<(String, MatValue)> = input
        .vars
        .iter()
        .map(|(n, v)| (n.clone(), build(v, 0)))
        .collect();
    for (n, v) in &vars {
        file.push(n, v.clone());
    }
    let expect_ok = names_ok(vars.iter().map(|v| v.0.as_str())) && vars.iter().all(|v| valid(&v.1));
    let held = match file.to_bytes() {
        Ok(bytes) => {
            assert!(expect_ok, "accepted invalid content: {vars:?}");
            let (_, back) = read_mat(&bytes).unwrap_or_else(|e| panic!("{e}: {vars:?}"));
            assert_eq!(back.len(), vars.len());
            for ((n1, v1), (n2, v2)) in vars.iter().zip(&back) {
                assert!(
                    n1 == n2 && same(v1, v2),
                    "read back {n2} = {v2:?}, wrote {n1} = {v1:?}"
                );
            }
            Some(bytes)
        }
        Err(e) => {
            // Small valid files are never refused (only the 4 GiB element limit may refuse
            // valid content, and a fuzz input is far smaller).
            assert!(!expect_ok, "refused valid content ({e}): {vars:?}");
            None
        }
    };

    // The streamed matrix.
    let dir = temp_dir();
    let path = dir.join("streamed.mat");
    let (rows, cols) = (input.rows as usize, input.cols as usize);
    let cell = |i: usize| {
        input
            .values
            .get(i % input.values.len().max(1))
            .copied()
            .unwrap_or(-1.25)
    };
    // Large shapes are refused by the closure at their first column, so that a run does not
    // write hundreds of megabytes; the writer must still leave nothing behind.
    let large = rows.checked_mul(cols).is_none_or(|n| n > 1 << 16);
    let result = file.write_streamed(&path, &input.streamed_name, rows, cols, |j, out| {
        if large {
            return Err(std::io::Error::other("too large for the fuzzer"));
        }
        let n = if input.short_column == Some(j as u64) {
            rows.saturating_sub(1)
        } else {
            rows
        };
        out.extend((0..n).map(|i| cell(j * rows + i)));
        Ok(())
    });
    match result {
        Ok(()) => {
            let bytes = std::fs::read(&path).expect("read the streamed file");
            assert!(!large);
            let mut whole = file.clone();
            whole.push(
                &input.streamed_name,
                MatValue::Double {
                    rows,
                    cols,
                    data: (0..rows * cols).map(cell).collect(),
                },
            );
            let want = whole
                .to_bytes()
                .expect("the streamed file's content is valid");
            assert!(bytes == want, "the streamed file differs from the held one");
            assert!(held.is_some());
            read_mat(&bytes).unwrap_or_else(|e| panic!("streamed file: {e}"));
            std::fs::remove_file(&path).expect("remove the streamed file");
        }
        Err(_) => assert!(!path.exists(), "a failed streamed write left its file"),
    }
    // Nothing else is left in the folder (no temporary file).
    let left: Vec<_> = std::fs::read_dir(dir)
        .expect("list the fuzz temp folder")
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
});

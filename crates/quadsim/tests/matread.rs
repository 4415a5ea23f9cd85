//! The MAT-file reader against the files real writers make — quadsim's own writer, SciPy's
//! `savemat` (compressed and not) and GNU Octave's `save -v7` / `-v6` (where Octave is
//! installed) — and against hostile input: every truncation, byte flips, a zip bomb, deep
//! nesting, version 7.3 and non-MAT files. The expected values are the ones each writer was
//! given.

use std::path::PathBuf;
use std::process::Command;

use quadsim::report::mat::{MatFile, MatValue};
use quadsim::report::matread::{read, read_within, Limits, MatData, MatReadError};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quadsim-matread-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn numeric(d: &MatData) -> (&'static str, Vec<usize>, Vec<f64>) {
    match d {
        MatData::Numeric {
            class, dims, real, ..
        } => (class, dims.clone(), real.clone()),
        other => panic!("not numeric: {other:?}"),
    }
}

fn var<'a>(vars: &'a [quadsim::report::matread::MatVariable], name: &str) -> &'a MatData {
    &vars
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .value
}

fn quadsim_file() -> Vec<u8> {
    let mut m = MatFile::new("quadsim reader test");
    let x: Vec<f64> = (0..12).map(|i| (i as f64).sin() * 1e-3 - 0.0).collect();
    m.push(
        "x",
        MatValue::Double {
            rows: 3,
            cols: 4,
            data: x,
        },
    );
    m.push("t", MatValue::row(&[0.0, -0.0, f64::MIN_POSITIVE, 5.0]));
    m.push("name", MatValue::text("héllo ω"));
    m.push(
        "info",
        MatValue::Struct(vec![
            ("g".into(), MatValue::scalar(9.81)),
            ("states".into(), MatValue::text("z, vz")),
        ]),
    );
    m.to_bytes().unwrap()
}

#[test]
fn reads_quadsims_own_files_bit_for_bit() {
    let vars = read(&quadsim_file()).unwrap();
    assert_eq!(vars.len(), 4);
    let (class, dims, x) = numeric(var(&vars, "x"));
    assert_eq!((class, dims), ("double", vec![3, 4]));
    let expect: Vec<f64> = (0..12).map(|i| (i as f64).sin() * 1e-3 - 0.0).collect();
    assert_eq!(
        x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        expect.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    let (_, _, t) = numeric(var(&vars, "t"));
    assert_eq!(t[1].to_bits(), (-0.0f64).to_bits());
    assert_eq!(t[2], f64::MIN_POSITIVE);
    assert_eq!(
        var(&vars, "name"),
        &MatData::Char {
            dims: vec![1, 7],
            text: "héllo ω".into()
        }
    );
    let info = var(&vars, "info");
    assert_eq!(numeric(info.field("g").unwrap()).2, vec![9.81]);
    assert!(matches!(info.field("states"), Some(MatData::Char { text, .. }) if text == "z, vz"));
    assert!(!vars[0].compressed);
}

fn python() -> Option<&'static str> {
    let ok = Command::new("python3")
        .args(["-c", "import scipy.io, numpy"])
        .status()
        .is_ok_and(|s| s.success());
    if !ok && std::env::var_os("CI").is_some() {
        panic!("CI is set but python3 with scipy is missing");
    }
    ok.then_some("python3")
}

/// What the SciPy script saves (the same in every file).
const SCIPY: &str = r#"
import sys, numpy as np, scipy.io as sio
d = {
    "x": np.arange(12, dtype=float).reshape(3, 4) / 7.0,
    "i32": np.array([[-3, 4, 2147483647]], dtype=np.int32),
    "u8": np.array([[0, 255]], dtype=np.uint8),
    "f32": np.array([[0.1]], dtype=np.float32),
    "flag": np.array([[True, False]]),
    "z": np.array([[1 + 2j, -3.5j]]),
    "s": "hover ω",
    "c": np.array([np.array([[1.0, 2.0]]), "two"], dtype=object),
    "st": {"g": 9.81, "mode": "ascend", "v": np.array([[1.0], [2.0]])},
    "empty": np.zeros((0, 3)),
}
sio.savemat(sys.argv[1], d, do_compression=sys.argv[2] == "1", oned_as="column")
"#;

#[test]
fn reads_scipy_savemat_compressed_and_not() {
    let Some(py) = python() else { return };
    for compress in ["0", "1"] {
        let path = tmp(&format!("scipy{compress}.mat"));
        let st = Command::new(py)
            .args(["-c", SCIPY, path.to_str().unwrap(), compress])
            .status()
            .unwrap();
        assert!(st.success());
        let vars = read(&std::fs::read(&path).unwrap()).unwrap();
        assert_eq!(vars.len(), 10);
        assert!(vars.iter().all(|v| v.compressed == (compress == "1")));
        let (class, dims, x) = numeric(var(&vars, "x"));
        assert_eq!((class, dims.as_slice()), ("double", &[3usize, 4][..]));
        // Column-major: x(2, 1) = 4/7 is the second value.
        let want: Vec<f64> = [0, 4, 8, 1, 5, 9, 2, 6, 10, 3, 7, 11]
            .iter()
            .map(|&v| v as f64 / 7.0)
            .collect();
        assert_eq!(x, want);
        assert_eq!(
            numeric(var(&vars, "i32")),
            ("int32", vec![1, 3], vec![-3.0, 4.0, 2147483647.0])
        );
        assert_eq!(
            numeric(var(&vars, "u8")),
            ("uint8", vec![1, 2], vec![0.0, 255.0])
        );
        assert_eq!(numeric(var(&vars, "f32")).2, vec![f64::from(0.1f32)]);
        assert_eq!(numeric(var(&vars, "flag")).0, "logical");
        assert_eq!(numeric(var(&vars, "flag")).2, vec![1.0, 0.0]);
        match var(&vars, "z") {
            MatData::Numeric { real, imag, .. } => {
                assert_eq!(real, &vec![1.0, 0.0]);
                assert_eq!(imag.as_deref(), Some(&[2.0, -3.5][..]));
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(var(&vars, "s"), MatData::Char { text, .. } if text == "hover ω"));
        match var(&vars, "c") {
            MatData::Cell { dims, cells } => {
                assert_eq!(dims.iter().product::<usize>(), 2);
                assert_eq!(numeric(&cells[0]).2, vec![1.0, 2.0]);
                assert!(matches!(&cells[1], MatData::Char { text, .. } if text == "two"));
            }
            other => panic!("{other:?}"),
        }
        let st = var(&vars, "st");
        assert_eq!(numeric(st.field("g").unwrap()).2, vec![9.81]);
        assert_eq!(numeric(st.field("v").unwrap()).1, vec![2, 1]);
        assert!(matches!(st.field("mode"), Some(MatData::Char { text, .. }) if text == "ascend"));
        assert_eq!(numeric(var(&vars, "empty")).1, vec![0, 3]);
    }
}

fn octave() -> Option<PathBuf> {
    ["octave-cli", "octave"].iter().find_map(|name| {
        let out = Command::new("which").arg(name).output().ok()?;
        out.status
            .success()
            .then(|| PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()))
    })
}

#[test]
fn reads_octave_save_v7_v6_and_mat7_binary() {
    let Some(oct) = octave() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but Octave is missing (.ci/run installs it)"
        );
        eprintln!("octave not installed: skipped");
        return;
    };
    for flag in ["-v7", "-v6", "-mat7-binary"] {
        let path = tmp(&format!("octave{flag}.mat"));
        let script = format!(
            "t = (0:0.05:5)'; x = [t.^2/2, t]; info.name = 'exercise 3'; info.g = 9.81; \
             states = {{'z', 'vz'}}; n = int32(100); save('{}', '{flag}', 't', 'x', 'info', 'states', 'n');",
            path.display()
        );
        let st = Command::new(&oct)
            .args(["--no-gui", "--quiet", "--eval", &script])
            .status()
            .unwrap();
        assert!(st.success(), "octave save {flag}");
        let vars = read(&std::fs::read(&path).unwrap()).unwrap_or_else(|e| panic!("{flag}: {e}"));
        let (_, dims, t) = numeric(var(&vars, "t"));
        assert_eq!(dims, vec![101, 1], "{flag}");
        assert_eq!(t[100], 5.0);
        let (_, dims, x) = numeric(var(&vars, "x"));
        assert_eq!(dims, vec![101, 2]);
        assert_eq!(x[100], 12.5); // z(5) = 5²/2, first column's last row
        assert_eq!(x[201], 5.0);
        let info = var(&vars, "info");
        assert!(
            matches!(info.field("name"), Some(MatData::Char { text, .. }) if text == "exercise 3")
        );
        match var(&vars, "states") {
            MatData::Cell { cells, .. } => {
                assert!(matches!(&cells[1], MatData::Char { text, .. } if text == "vz"))
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(numeric(var(&vars, "n")), ("int32", vec![1, 1], vec![100.0]));
        // -mat7-binary is -v7 under another name: both compress.
        assert_eq!(vars[0].compressed, flag != "-v6", "{flag}");
    }
}

#[test]
fn version_73_and_other_files_are_refused_clearly() {
    let mut h = vec![b' '; 512];
    h[..19].copy_from_slice(b"MATLAB 7.3 MAT-file");
    h.extend_from_slice(b"\x89HDF\r\n\x1a\n");
    h.resize(2048, 0);
    let e = read(&h).unwrap_err();
    assert_eq!(e, MatReadError::V73);
    assert!(e.to_string().contains("-v7"), "{e}");
    assert_eq!(
        read(b"\x89HDF\r\n\x1a\nrest").unwrap_err(),
        MatReadError::V73
    );
    assert_eq!(read(b"t,x\n0,1\n").unwrap_err(), MatReadError::TooShort(8));
    let text = vec![b'a'; 300];
    assert!(matches!(read(&text), Err(MatReadError::NotLevel5(_))));
}

#[test]
fn every_truncation_and_byte_flip_is_an_error_or_a_value_never_a_panic() {
    let mut files = vec![quadsim_file()];
    if let Some(py) = python() {
        let path = tmp("flip.mat");
        let st = Command::new(py)
            .args(["-c", SCIPY, path.to_str().unwrap(), "1"])
            .status()
            .unwrap();
        assert!(st.success());
        files.push(std::fs::read(&path).unwrap());
    }
    for f in &files {
        for n in 0..f.len() {
            let _ = read(&f[..n]);
        }
        // A cut inside the first variable is reported as such, with where and how much.
        let e = read(&f[..200]).unwrap_err();
        assert!(
            matches!(
                e,
                MatReadError::Truncated { .. } | MatReadError::Inflate { .. }
            ),
            "{e}"
        );
        for i in 128..f.len() {
            for bit in [0x01u8, 0x80, 0xff] {
                let mut g = f.clone();
                g[i] ^= bit;
                let _ = read(&g);
            }
        }
    }
}

/// A Level 5 file with the given elements after the header (little-endian).
fn file_with(elements: &[u8]) -> Vec<u8> {
    let mut h = vec![b' '; 116];
    h[..10].copy_from_slice(b"MATLAB 5.0");
    h.extend_from_slice(&[0; 8]);
    h.extend_from_slice(&0x0100u16.to_le_bytes());
    h.extend_from_slice(b"IM");
    h.extend_from_slice(elements);
    h
}

fn tagged(ty: u32, data: &[u8]) -> Vec<u8> {
    let mut v = ty.to_le_bytes().to_vec();
    v.extend_from_slice(&(data.len() as u32).to_le_bytes());
    v.extend_from_slice(data);
    while !v.len().is_multiple_of(8) {
        v.push(0);
    }
    v
}

/// A 1×1 cell holding `inner` (a matrix body), as a matrix body.
fn cell_of(inner: &[u8]) -> Vec<u8> {
    let mut b = tagged(6, &[1, 0, 0, 0, 0, 0, 0, 0]); // array flags: mxCELL_CLASS
    b.extend(tagged(5, &[1, 0, 0, 0, 1, 0, 0, 0])); // dims 1×1
    b.extend(tagged(1, b"")); // name
    b.extend(tagged(14, inner));
    b
}

fn empty_double() -> Vec<u8> {
    let mut b = tagged(6, &[6, 0, 0, 0, 0, 0, 0, 0]);
    b.extend(tagged(5, &[0, 0, 0, 0, 0, 0, 0, 0]));
    b.extend(tagged(1, b""));
    b.extend(tagged(9, b""));
    b
}

#[test]
fn nesting_is_bounded() {
    let mut body = empty_double();
    for _ in 0..40 {
        body = cell_of(&body);
    }
    let f = file_with(&tagged(14, &body));
    assert_eq!(read(&f).unwrap_err(), MatReadError::TooDeep(32));
    let shallow = Limits {
        depth: 64,
        ..Limits::default()
    };
    let vars = read_within(&f, &shallow).unwrap();
    assert!(matches!(vars[0].value, MatData::Cell { .. }));
}

#[test]
fn a_zip_bomb_stops_at_the_inflation_limit() {
    use std::io::Write;
    // A 64 MiB double array of zeros compresses to about 64 KiB.
    let n = 8 << 20;
    let mut body = tagged(6, &[6, 0, 0, 0, 0, 0, 0, 0]);
    let dims: Vec<u8> = [1u8, 0, 0, 0]
        .into_iter()
        .chain((n as u32).to_le_bytes())
        .collect();
    body.extend(tagged(5, &dims));
    body.extend(tagged(1, b"z"));
    body.extend(tagged(9, &vec![0u8; 8 * n]));
    let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    enc.write_all(&tagged(14, &body)).unwrap();
    let z = enc.finish().unwrap();
    assert!(z.len() < 1 << 20);
    let f = file_with(&tagged(15, &z));
    let small = Limits {
        inflated: 16 << 20,
        ..Limits::default()
    };
    assert_eq!(
        read_within(&f, &small).unwrap_err(),
        MatReadError::TooLarge { limit: 16 << 20 }
    );
    let vars = read(&f).unwrap();
    assert_eq!(numeric(&vars[0].value).1, vec![1, n]);
}

//! The MAT reader (`quadsim::report::matread::read_within`) on arbitrary bytes, seeded with the
//! lab's own MAT-files (.ci/run): never panics, never takes more memory than the bytes it is
//! given and its inflation limit (16 MiB here) allow, never hangs; an `Ok` result's arrays hold
//! as many values as their dimensions say.

#![no_main]

use libfuzzer_sys::fuzz_target;
use quadsim::report::matread::{read_within, Limits, MatData};

fn check(d: &MatData) {
    match d {
        MatData::Numeric {
            dims, real, imag, ..
        } => {
            let n: usize = dims.iter().product();
            assert_eq!(real.len(), n);
            assert!(imag.as_ref().is_none_or(|v| v.len() == n));
        }
        MatData::Cell { dims, cells } => {
            assert_eq!(cells.len(), dims.iter().product::<usize>());
            cells.iter().for_each(check);
        }
        MatData::Struct {
            dims,
            fields,
            elements,
        } => {
            assert_eq!(elements.len(), dims.iter().product::<usize>());
            for e in elements {
                assert_eq!(e.len(), fields.len());
                e.iter().for_each(check);
            }
        }
        MatData::Char { .. } | MatData::Unsupported { .. } => {}
    }
}

fuzz_target!(|data: &[u8]| {
    let limits = Limits {
        inflated: 16 << 20,
        ..Limits::default()
    };
    if let Ok(vars) = read_within(data, &limits) {
        for v in &vars {
            check(&v.value);
        }
    }
});

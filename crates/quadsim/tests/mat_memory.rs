//! The MAT writer's memory is what it writes: `MatFile::write_streamed` of a matrix with many
//! rows and no columns (0 bytes of data, a valid empty matrix) allocates no column buffer of
//! `rows` values. Found by the `mat` fuzzer (fuzz/README.md): a 1403802607×0 matrix made it
//! allocate 11 GB up front. Shown with a global allocator that records the largest request.
//!
//! This file holds a single test so no other test's allocations run concurrently.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use quadsim::report::mat::{MatFile, MatValue};

struct Largest;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, only recording the largest size asked for.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Largest = Largest;

#[test]
fn streaming_an_empty_matrix_of_many_rows_allocates_no_column_of_them() {
    let dir = std::env::temp_dir().join(format!("quadsim-mat-memory-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("empty.mat");
    let mut file = MatFile::new("memory");
    file.push("seed", MatValue::scalar(1.0));
    let rows = i32::MAX as usize; // the most a MAT-file dimension holds
    LARGEST.store(0, Ordering::Relaxed);
    let result = file.write_streamed(&path, "summary", rows, 0, |_, _| {
        panic!("a matrix without columns has no column to fill")
    });
    let largest = LARGEST.load(Ordering::Relaxed);
    let written = std::fs::read(&path);
    let _ = std::fs::remove_dir_all(&dir);
    result.unwrap();
    assert!(
        largest < 1 << 20,
        "writing a {rows}×0 matrix allocated {largest} bytes at once"
    );
    // The file is the held one: an empty matrix of those dimensions.
    let mut held = file.clone();
    held.push(
        "summary",
        MatValue::Double {
            rows,
            cols: 0,
            data: Vec::new(),
        },
    );
    assert_eq!(written.unwrap(), held.to_bytes().unwrap());
}

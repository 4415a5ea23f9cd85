//! The library half of the `quadsim` command line: what the binary (`src/main.rs`) needs
//! beyond argument parsing and printing, public so that tests and fuzz targets can call it.
//!
//! [`sweep`]: a scenario flown many times with varied values, in parallel, into a summary CSV
//! and MAT-file; shards of a sweep and their checked [`sweep::merge`].

pub mod sweep;

//! The `quadsim` command line as a library: [`cli::main_with`] is the whole command (the binary
//! `src/main.rs` and the Python package's `quadsim` command call it), public so that tests,
//! fuzz targets and the bindings can call it.
//!
//! [`cli`]: argument parsing and printing of every subcommand.
//!
//! [`sweep`]: a scenario flown many times with varied values, in parallel, into a summary CSV
//! and MAT-file; shards of a sweep and their checked [`sweep::merge`].

pub mod cli;
pub mod sweep;

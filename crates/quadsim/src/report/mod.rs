//! Reports: trajectories become figures (PNG, SVG), MATLAB `.mat` files and CSV.
//!
//! One seam for every output: a run's files are rendered in memory as [`Artifact`]s — data
//! files by a [`DataFormat`] ([`csv::Csv`], [`mat::TrajectoryMat`]), figures by
//! [`figure::render_all`] from layouts built from the trajectory ([`layouts`]) — and then
//! written by [`write_all`], each file whole or not at all: the bytes go to a temporary file in
//! the target's folder, which is then renamed over the target. A failure leaves no partial file
//! behind. Adding a data format is one type implementing [`DataFormat`].
//!
//! Rendering figures needs the default cargo feature `figures` (plotters); without it the
//! figure types exist and rendering one is an error.

pub mod animate;
pub mod csv;
pub mod figure;
#[cfg(feature = "figures")]
mod glyphs;
pub mod info;
pub mod layouts;
pub mod mat;
pub mod matread;
#[cfg(feature = "figures")]
mod render;
pub mod replay;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::trajectory::Trajectory;

/// A file rendered in memory: its name in the output folder and its bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Artifact {
    /// File name (no folder).
    pub name: String,
    /// Contents.
    pub bytes: Vec<u8>,
}

/// What a data format is told about a run besides its trajectory.
#[derive(Debug, Clone, Copy)]
pub struct RunInfo<'a> {
    /// File stem ("exercise1_ascend_euler", a scenario's name).
    pub stem: &'a str,
    /// A line describing the run (a MAT-file's header text).
    pub description: &'a str,
    /// The run's metadata (a MAT-file's `info` struct, [`info::info`]).
    pub info: &'a mat::MatValue,
}

/// A data file format for trajectories: one file per run, `STEM.EXT`.
pub trait DataFormat {
    /// File extension ("csv", "mat").
    fn extension(&self) -> &'static str;
    /// The file's bytes.
    fn encode(&self, run: &RunInfo<'_>, traj: &Trajectory) -> Result<Vec<u8>, OutputError>;
}

/// Appends one file per format for a run to `out`.
pub fn render_data(
    run: &RunInfo<'_>,
    traj: &Trajectory,
    formats: &[&dyn DataFormat],
    out: &mut Vec<Artifact>,
) -> Result<(), OutputError> {
    for f in formats {
        out.push(Artifact {
            name: format!("{}.{}", run.stem, f.extension()),
            bytes: f.encode(run, traj)?,
        });
    }
    Ok(())
}

/// The files of one run: its figures in `formats`, then `STEM.mat` (time down the rows, the
/// run's metadata as the struct `info`, each stream of a flight with extras as `NAME_t` and
/// `NAME`) and `STEM.csv`, then `STEM_NAME.csv` for each stream.
pub fn run_files(
    run: &RunInfo<'_>,
    traj: &Trajectory,
    figures: &[(String, figure::Figure)],
    formats: &[figure::Format],
) -> Result<Vec<Artifact>, OutputError> {
    let mut files = figure::render_all(figures, formats)?;
    let mat = mat::TrajectoryMat {
        layout: mat::Layout::TimeDown,
    };
    render_data(run, traj, &[&mat, &csv::Csv], &mut files)?;
    for st in &traj.streams {
        files.push(Artifact {
            name: format!("{}_{}.csv", run.stem, st.name),
            bytes: csv::stream_csv(st).into_bytes(),
        });
    }
    Ok(files)
}

/// Creates `dir` and writes every artifact into it, each atomically, in order; returns the
/// paths written.
pub fn write_all(dir: &Path, files: &[Artifact]) -> Result<Vec<PathBuf>, OutputError> {
    create_out_dir(dir)?;
    let mut written = Vec::with_capacity(files.len());
    for f in files {
        let path = dir.join(&f.name);
        write_atomic(&path, &f.bytes)?;
        written.push(path);
    }
    Ok(written)
}

/// A file that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}: {cause}", path.display())]
pub struct WriteError {
    /// The file.
    pub path: PathBuf,
    /// The cause (in the message, not a `source()`, so that a chain prints it once).
    pub cause: std::io::Error,
}

/// Why a report's files were not written (shared by `quadsim lab` and `quadsim run`).
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The output folder cannot be created (the cause is the error's source, which `{:#}`
    /// and anyhow's chain print after the message).
    #[error("cannot create output folder {}", path.display())]
    OutDir {
        /// The folder.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A figure failed.
    #[error(transparent)]
    Figure(#[from] figure::FigureError),
    /// A MAT-file failed.
    #[error(transparent)]
    Mat(#[from] mat::MatError),
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// `From` figure, MAT-file and write errors for an error type with an `Output(OutputError)`
/// variant, so that `?` converts them there directly.
macro_rules! output_error_from {
    ($t:ident) => {
        impl From<$crate::report::figure::FigureError> for $t {
            fn from(e: $crate::report::figure::FigureError) -> Self {
                $t::Output(e.into())
            }
        }
        impl From<$crate::report::mat::MatError> for $t {
            fn from(e: $crate::report::mat::MatError) -> Self {
                $t::Output(e.into())
            }
        }
        impl From<$crate::report::WriteError> for $t {
            fn from(e: $crate::report::WriteError) -> Self {
                $t::Output(e.into())
            }
        }
    };
}
pub(crate) use output_error_from;

/// Creates the output folder `dir` and its parents.
pub fn create_out_dir(dir: &Path) -> Result<(), OutputError> {
    fs::create_dir_all(dir).map_err(|source| OutputError::OutDir {
        path: dir.to_path_buf(),
        source,
    })
}

/// A file written whole or not at all.
///
/// The bytes go to a temporary file created exclusively in the target's folder under a fresh
/// random name (`.NAME.XXXXXX.tmp`: never an existing file, never through a planted link), which
/// [`AtomicFile::commit`] renames over the target; dropped uncommitted (an error, an interrupt
/// that unwinds), the temporary file is removed. Temporary files are created by the `tempfile`
/// crate (`O_EXCL`, random names).
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    out: std::io::BufWriter<tempfile::NamedTempFile>,
}

impl AtomicFile {
    /// A new temporary file for `path`. Refuses a target that exists and is not a regular file
    /// (a folder, a device node) or whose folder does not exist; a symbolic link at `path` is
    /// replaced itself on commit, its target left alone.
    pub fn create(path: &Path) -> Result<AtomicFile, WriteError> {
        let err = |source| WriteError {
            path: path.to_path_buf(),
            cause: source,
        };
        if let Ok(m) = fs::symlink_metadata(path) {
            let t = m.file_type();
            if !(t.is_file() || t.is_symlink()) {
                return Err(err(std::io::Error::other(
                    "it exists and is not a regular file (a folder or a device); not replacing it",
                )));
            }
        }
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = path
            .file_name()
            .ok_or_else(|| err(std::io::Error::other("no file name")))?
            .to_string_lossy()
            .into_owned();
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        // The mode of a file made by File::create (0666 less the umask), not the temporary
        // file's private 0600: outputs in a shared folder stay readable.
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let tmp = builder.tempfile_in(&dir).map_err(err)?;
        Ok(AtomicFile {
            path: path.to_path_buf(),
            out: std::io::BufWriter::new(tmp),
        })
    }

    /// The target's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The path of the temporary file (until commit).
    pub fn temp_path(&self) -> &Path {
        self.out.get_ref().path()
    }

    /// Flushes, syncs and renames the temporary file over the target.
    pub fn commit(self) -> Result<(), WriteError> {
        let path = self.path;
        let err = |source| WriteError {
            path: path.clone(),
            cause: source,
        };
        let tmp = self.out.into_inner().map_err(|e| err(e.into_error()))?;
        tmp.as_file().sync_all().map_err(err)?;
        tmp.persist(&path).map_err(|e| err(e.error))?;
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out.write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.out.write_all(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Writes `bytes` to `path` atomically ([`AtomicFile`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes to `path` atomically what `fill` writes into an [`AtomicFile`] (committed once `fill`
/// succeeded; removed when anything fails).
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut AtomicFile) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let mut f = AtomicFile::create(path)?;
    fill(&mut f).map_err(|source| WriteError {
        path: path.to_path_buf(),
        cause: source,
    })?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_whole_and_leaves_nothing_on_failure() {
        let dir = std::env::temp_dir().join(format!("quadsim-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.txt");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second");
        // Into a folder that does not exist: an error naming the file, and no file.
        let bad = dir.join("missing").join("b.txt");
        let e = write_atomic(&bad, b"x").unwrap_err();
        assert!(e.to_string().contains("b.txt"));
        assert!(!bad.exists());
        let left: Vec<_> = fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "only a.txt remains");
        // A failing fill leaves the old file and no temporary file.
        let e = write_atomic_with(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk full"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("a.txt") && e.to_string().contains("disk full"));
        assert_eq!(fs::read(&p).unwrap(), b"second");
        assert_eq!(
            fs::read_dir(&dir).unwrap().count(),
            1,
            "no temporary file left"
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn planted_links_and_device_nodes_are_never_written_through() {
        let dir = std::env::temp_dir().join(format!("quadsim-links-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let victim = dir.join("victim.txt");
        fs::write(&victim, b"precious").unwrap();
        // Links planted at every name the old scheme (.NAME.PID.tmp) would have used, and at
        // the target itself.
        let target = dir.join("out.csv");
        std::os::unix::fs::symlink(
            &victim,
            dir.join(format!(".out.csv.{}.tmp", std::process::id())),
        )
        .unwrap();
        std::os::unix::fs::symlink(&victim, &target).unwrap();
        write_atomic(&target, b"data").unwrap();
        assert_eq!(
            fs::read(&victim).unwrap(),
            b"precious",
            "the link's target is untouched"
        );
        assert!(!fs::symlink_metadata(&target)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(fs::read(&target).unwrap(), b"data");
        // The same mode as a file made the ordinary way.
        use std::os::unix::fs::PermissionsExt;
        let plain = dir.join("plain.txt");
        fs::write(&plain, b"p").unwrap();
        let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&target), mode(&plain));
        // A device node (or a folder) is refused, not replaced.
        let e = write_atomic(Path::new("/dev/null"), b"x").unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
        use std::os::unix::fs::FileTypeExt;
        assert!(fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device());
        let sub = dir.join("sub");
        fs::create_dir(&sub).unwrap();
        assert!(write_atomic(&sub, b"x").is_err());
        assert!(sub.is_dir());
        fs::remove_dir_all(&dir).unwrap();
    }
}

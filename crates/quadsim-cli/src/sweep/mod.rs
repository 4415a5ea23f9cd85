//! `quadsim sweep`: many flights of one scenario, each with some values varied, in parallel.
//!
//! A scenario's `[sweep]` table lists the variations:
//!
//! ```toml
//! [sweep]
//! samples = 1000            # default for --samples
//! seed = 1                  # default for --seed
//!
//! [[sweep.vary]]
//! key = "vehicle.mass"      # any numeric value of the scenario, indices in brackets:
//! uniform = [0.027, 0.033]  #   "initial.position[2]", "mission.waypoints[1].position[0]"
//!
//! [[sweep.vary]]
//! key = "initial.attitude_deg[0]"
//! normal = { mean = 0.0, sd = 5.0, low = -15.0, high = 15.0 }
//!
//! [[sweep.vary]]
//! key = "controller.geometric.kp_att"
//! grid = [200.0, 310.0, 400.0]
//! ```
//!
//! Sample i takes grid point i mod G (grids combine as a Cartesian product, the first varying
//! slowest) and draws its random values from its own generator, seeded by (seed, i); its flight's
//! random sources (wind, sensors) are seeded by `quadsim::noise::sample_seed(scenario seed ^
//! seed, i)`: results do not depend on the thread count or on the order samples run in. Each sample yields a summary
//! row (its values and metrics) streamed to CSV in sample order; memory holds one batch of rows,
//! not the trajectories. The summary starts with a provenance line and ends with a checksummed
//! trailer ([`summary`]). `--shard K/N` runs a contiguous slice and [`merge`] joins slices into
//! the unsharded summary, byte for byte, after checking that they belong together and are
//! whole. A stop (a signal) leaves a marked partial summary that `--resume` continues. See
//! `docs/sweeps.md`.

mod metrics;
pub mod spec;
pub mod summary;

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context as _;
use quadsim::scenario::{Scenario, ScenarioError};
use rayon::prelude::*;

use metrics::{metrics, Columns, LaneMetrics, Metrics, MetricsAcc};
use quadsim::sim::batch::{simulate_3d_batch, simulate_3d_batch_rows, Width};
use spec::Sweep;
pub use summary::{merge, merge_until};
use summary::{Provenance, SummaryWriter};

/// What one sample gave: its metrics, the CSV of its trajectory (kept samples), and why it
/// failed (its metrics are then [`Metrics::failed`]).
type Outcome = (Metrics, Option<String>, Option<String>);

/// A sample's varied values and what it gave.
type Row = (Vec<f64>, Outcome);

/// The metrics of samples `first..first + scenarios.len()` (the CSV of the whole trajectory for
/// samples below `keep`). Closed-loop 3D flights that can share SIMD lanes fly together
/// (`sim::batch`, bitwise the same rows as one by one); the others, and kept samples, one by
/// one, `None` as soon as `stop()` says so between two of them.
fn run_samples(
    scenarios: &[Result<Scenario, ScenarioError>],
    first: usize,
    keep: usize,
    stop: &(dyn Fn() -> bool + Sync),
) -> Option<Vec<Outcome>> {
    let one = |s: &Result<Scenario, ScenarioError>, i: usize| -> Outcome {
        match s {
            Ok(s) => match s.simulate() {
                Ok(tr) => match metrics(s, &tr) {
                    Ok(m) => (
                        m,
                        (i < keep).then(|| quadsim::report::csv::to_csv(&tr)),
                        None,
                    ),
                    Err(why) => (Metrics::failed(), None, Some(why.to_string())),
                },
                Err(e) => (Metrics::failed(), None, Some(e.to_string())),
            },
            Err(e) => (Metrics::failed(), None, Some(e.to_string())),
        }
    };
    let batch: Option<(Vec<&Scenario>, Vec<quadsim::sim::batch::Flight3d>)> = (first >= keep)
        .then(|| {
            scenarios
                .iter()
                .map(|s| {
                    let s = s.as_ref().ok()?;
                    Some((s, s.flight_3d()?))
                })
                .collect::<Option<Vec<_>>>()
        })
        .flatten()
        .map(|v| v.into_iter().unzip());
    if let Some((ss, flights)) = batch {
        let method = &ss[0].method;
        if ss.iter().all(|s| s.method == *method) {
            // The metrics in lanes where they can be (closed-loop flights with the same motor
            // limits, as a sweep's are), else row by row.
            let flown = match LaneMetrics::new(&ss) {
                Some(mut lanes) => {
                    simulate_3d_batch_rows(Width::Auto, &flights, method, &mut lanes)
                        .map(|ok| (lanes.finish(), ok))
                }
                None => {
                    let mut accs: Vec<MetricsAcc> = ss.iter().map(|s| MetricsAcc::new(s)).collect();
                    simulate_3d_batch(&flights, method, |i, t, x, u| accs[i].push(t, x, u))
                        .map(|ok| (accs, ok))
                }
            };
            if let Ok((accs, ok)) = flown {
                // Batched ideal flights have no extras: no estimate, a calm wind (a sweep of a
                // windy scenario may vary its wind down to none).
                return Some(batch_outcomes(&accs, &ok, |_, m| {
                    (m.wind_rms, m.wind_max) = (0.0, 0.0)
                }));
            }
        }
    }
    // Flights with extras (wind, sensors, an estimator) that share their structure fly side
    // by side too (`simulate_3d_batch_with`), their metrics accumulated from rows and streams.
    if let Some(out) = (first >= keep)
        .then(|| batch_with_extras(scenarios))
        .flatten()
    {
        return Some(out);
    }
    scenarios
        .iter()
        .enumerate()
        .map(|(k, s)| (!stop()).then(|| one(s, first + k)))
        .collect()
}

/// The outcomes of `scenarios` flown side by side with their extras, where every one is a
/// batchable flight with extras of one structure and one method; `None` otherwise.
fn batch_with_extras(scenarios: &[Result<Scenario, ScenarioError>]) -> Option<Vec<Outcome>> {
    use quadsim::sim::batch::simulate_3d_batch_with;
    let mut ss = Vec::with_capacity(scenarios.len());
    let mut flights = Vec::with_capacity(scenarios.len());
    let mut extras = Vec::with_capacity(scenarios.len());
    for s in scenarios {
        let s = s.as_ref().ok()?;
        let (f, e) = s.flight_3d_with_extras()?;
        ss.push(s);
        flights.push(f);
        extras.push(e);
    }
    let method = &ss.first()?.method;
    if !ss.iter().all(|s| s.method == *method) {
        return None;
    }
    let mut accs: Vec<MetricsAcc> = ss.iter().map(|s| MetricsAcc::new(s)).collect();
    let mut streams = vec![metrics::StreamAcc::default(); ss.len()];
    let cell = std::cell::RefCell::new(&mut streams);
    let ok = simulate_3d_batch_with(
        Width::Auto,
        &flights,
        &mut extras,
        method,
        |i, t, x, u| {
            cell.borrow_mut()[i].row(t, x);
            accs[i].push(t, x, u)
        },
        |i, name, t, v| cell.borrow_mut()[i].stream(name, t, v),
    )
    .ok()?;
    Some(batch_outcomes(&accs, &ok, |i, m| streams[i].fill(ss[i], m)))
}

/// The outcomes of batched flights: each one's metrics (completed by `fill(i, m)`) where it
/// flew to the end, or why it has none.
fn batch_outcomes(
    accs: &[MetricsAcc],
    ok: &[bool],
    mut fill: impl FnMut(usize, &mut Metrics),
) -> Vec<Outcome> {
    accs.iter()
        .zip(ok)
        .enumerate()
        .map(|(i, (a, ok))| match (ok, a.result()) {
            (true, Ok(mut m)) => {
                fill(i, &mut m);
                (m, None, None)
            }
            (true, Err(why)) => (Metrics::failed(), None, Some(why.to_string())),
            (false, _) => (
                Metrics::failed(),
                None,
                Some("a state turned non-finite: the flight stopped".to_string()),
            ),
        })
        .collect()
}

/// The most samples a sweep runs (`--samples`, `sweep.samples`, the grids' product).
pub const MAX_SAMPLES: usize = 1_000_000_000;

/// The most worker threads a sweep starts (`--jobs`).
pub const MAX_JOBS: usize = 1024;

/// The largest matrix a MAT-file (v5) variable holds, in bytes (its size field is 32 bits;
/// `quadsim::report::mat::MatFile::write_streamed` refuses more).
const MAT_BYTES: u64 = u32::MAX as u64 - 256;

/// How many distinct failure reasons a [`SweepReport`] keeps.
const REASONS: usize = 3;

/// Samples `first..last` of shard `k` of `n` (1-based) of `samples`: the contiguous slice
/// `(k − 1)·samples/n .. k·samples/n`, computed without overflow for any `u64` values
/// (`None` unless 1 ≤ k ≤ n).
pub fn shard_slice(samples: u64, k: u64, n: u64) -> Option<(u64, u64)> {
    if !(1..=n).contains(&k) {
        return None;
    }
    let at = |j: u64| (u128::from(j) * u128::from(samples) / u128::from(n)) as u64;
    Some((at(k - 1), at(k)))
}

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Samples (default: the file's).
    pub samples: Option<usize>,
    /// Seed (default: the file's).
    pub seed: Option<u64>,
    /// Threads (default: all cores).
    pub jobs: Option<usize>,
    /// Keep the whole trajectories (CSV) of the first K samples.
    pub keep: usize,
    /// Output folder.
    pub out_dir: PathBuf,
    /// Show a progress bar.
    pub progress: bool,
    /// Run only slice K (1-based) of N contiguous, deterministic slices of the samples.
    pub shard: Option<(usize, usize)>,
    /// Continue from the partial summary an interrupted run of the same sweep left
    /// (`STEM.partial.csv`), when there is one.
    pub resume: bool,
    /// Set (by a signal handler) to stop the sweep: the workers stop between groups of samples
    /// and [`run_sweep`] returns an [`Interrupted`] error after writing the partial summary.
    pub stop: Option<Arc<AtomicBool>>,
}

/// A sweep stopped by [`SweepOptions::stop`] (a signal): its temporary files are removed, the
/// samples done so far (a prefix of its slice) are in `partial`, if any were done. A stopped
/// [`merge_until`] writes nothing (`partial` is `None`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Interrupted {
    /// The partial summary written (`STEM.partial.csv`), `None` when no sample was done.
    pub partial: Option<PathBuf>,
    /// Samples in it.
    pub rows: usize,
    /// Samples of the run (its shard's).
    pub samples: usize,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.partial {
            Some(p) => write!(
                f,
                "interrupted: the first {} of {} samples are in {} (continue with --resume)",
                self.rows,
                self.samples,
                p.display()
            ),
            None => write!(f, "interrupted before any sample was done: nothing written"),
        }
    }
}

impl std::error::Error for Interrupted {}

/// Aggregate statistics of one metric.
#[derive(Debug, Clone, PartialEq)]
pub struct Aggregate {
    /// Metric name.
    pub name: &'static str,
    /// Samples with a finite value.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// 5th, 50th and 95th percentiles.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

/// What a sweep produced.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepReport {
    /// Samples run (in its shard; a resumed run's include the partial summary's).
    pub samples: usize,
    /// Samples taken from a partial summary (`--resume`).
    pub resumed: usize,
    /// Samples that crashed (the failed ones included).
    pub crashed: usize,
    /// Samples that failed (their scenario was refused, their flight stopped): metrics NaN,
    /// crashed 1.
    pub failed: usize,
    /// The first few distinct reasons of failures, in sample order, each with the first
    /// sample that gave it (samples of this run: a partial summary keeps no reasons).
    pub failures: Vec<(usize, String)>,
    /// Per-metric statistics (the numeric metrics).
    pub aggregates: Vec<Aggregate>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// What the rows so far add up to: the metric columns kept for the statistics and the figure,
/// crash and failure counts.
#[derive(Debug, Default)]
struct Tally {
    columns: Vec<Vec<f64>>,
    crashed: usize,
    failed: usize,
    failures: Vec<(usize, String)>,
}

impl Tally {
    /// No rows yet, of a summary with `numeric` numeric metric columns.
    fn new(numeric: usize) -> Tally {
        Tally {
            columns: vec![Vec::new(); numeric],
            ..Tally::default()
        }
    }

    fn add(&mut self, nums: &[f64], crashed: bool, failed: bool) {
        for (c, &v) in self.columns.iter_mut().zip(nums) {
            if v.is_finite() {
                c.push(v);
            }
        }
        self.crashed += usize::from(crashed);
        self.failed += usize::from(failed);
    }

    /// A row of a partial summary (checked by `summary::read`: numbers, crashed 0 or 1). A
    /// failed sample is one with every metric NaN (a flown one has a finite saturation time).
    fn add_fields(&mut self, fields: &[&str]) {
        let (n, k) = (fields.len(), self.columns.len());
        let nums: Vec<f64> = fields[n - 1 - k..n - 1]
            .iter()
            .map(|f| f.parse().unwrap_or(f64::NAN))
            .collect();
        let crashed = fields[n - 1] == "1";
        self.add(&nums, crashed, crashed && nums.iter().all(|v| v.is_nan()));
    }
}

/// Runs the sweep in `path`.
///
/// Writes `STEM.csv` (the summary: its provenance line, header, rows, trailer), `STEM.mat` and
/// `STEM_metrics.png/.svg`, STEM being `NAME_summary` or `NAME_summary.shardKofN`; the summary
/// goes to a temporary file that is committed last. Stopped by `opts.stop`, it writes the rows
/// done to `STEM.partial.csv` (marked `partial=R` in its provenance line) and returns
/// [`Interrupted`]; with `opts.resume` it continues from such a file (its provenance must be
/// this run's) and the result is byte for byte the uninterrupted one's. Notes (a partial
/// summary this run does not resume, `--resume` with nothing to resume) go to stderr. Any
/// error removes the temporary files and leaves the folder as it was (kept trajectories
/// already written stay).
/// The lock of one summary in its folder, `.STEM.lock`, created exclusively (never through a
/// planted link), so that two sweeps never write the same summary, MAT-file and figures at once;
/// removed when dropped. A sweep killed outright (SIGKILL, a second Ctrl-C) leaves it: the
/// message says to remove it.
struct OutputLock(PathBuf);

impl OutputLock {
    fn acquire(dir: &Path, stem: &str) -> Result<OutputLock, anyhow::Error> {
        let p = dir.join(format!(".{stem}.lock"));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&p)
        {
            Ok(mut f) => {
                let _ = writeln!(f, "{}", std::process::id());
                Ok(OutputLock(p))
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Err(anyhow::anyhow!(
                "{}: another quadsim sweep is writing {stem} there ({} exists; remove it if no sweep runs)",
                dir.display(),
                p.display()
            )),
            Err(e) => Err(anyhow::anyhow!("cannot create {}: {e}", p.display())),
        }
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// Runs the sweep in `path`.
pub fn run_sweep(path: &Path, opts: &SweepOptions) -> Result<SweepReport, anyhow::Error> {
    let sweep = Sweep::load(path)?;
    let samples = opts.samples.unwrap_or(sweep.samples);
    let seed = opts.seed.unwrap_or(sweep.seed);
    anyhow::ensure!(
        (1..=MAX_SAMPLES).contains(&samples),
        "--samples must be 1 to {MAX_SAMPLES}, got {samples}"
    );
    let (first, last) = match opts.shard {
        None => (0, samples),
        Some((k, n)) => {
            let slice = shard_slice(samples as u64, k as u64, n as u64);
            let (a, b) =
                slice.with_context(|| format!("--shard K/N needs 1 ≤ K ≤ N, got {k}/{n}"))?;
            (a as usize, b as usize)
        }
    };
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(j) = opts.jobs {
            anyhow::ensure!(
                (1..=MAX_JOBS).contains(&j),
                "--jobs must be 1 to {MAX_JOBS}, got {j}"
            );
            // No more threads than groups of samples to give them.
            b = b.num_threads(j.min((last - first).div_ceil(64)).max(1));
        }
        b.build()?
    };
    // The summary MAT-file holds one double matrix, whose size a MAT-file (v5) variable
    // records in 32 bits: refuse now what would fail once every sample was flown.
    // The metric columns: the estimation error's and the wind's too where the scenario has
    // an estimator and wind.
    let columns = Columns::of(&sweep.base()?);
    let names = columns.names();
    let cols = sweep.vary.len() + 1 + names.len();
    let bytes = (last - first) as u64 * cols as u64 * 8;
    anyhow::ensure!(
        bytes <= MAT_BYTES,
        "{} samples × {cols} columns need {:.2} GB in the summary MAT-file, more than a MAT-file variable holds ({:.2} GB): split the sweep with --shard K/N (at most {} samples a shard)",
        last - first,
        bytes as f64 / 1e9,
        MAT_BYTES as f64 / 1e9,
        MAT_BYTES / (cols as u64 * 8)
    );
    let stop = || {
        opts.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    };
    quadsim::report::create_out_dir(&opts.out_dir)?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    let stem = match opts.shard {
        None => format!("{name}_summary"),
        Some((k, n)) => format!("{name}_summary.shard{k}of{n}"),
    };
    // One sweep at a time writes this summary, its MAT-file and figures into this folder.
    let _lock = OutputLock::acquire(&opts.out_dir, &stem)?;
    let summary_path = opts.out_dir.join(format!("{stem}.csv"));
    let partial_path = opts.out_dir.join(format!("{stem}.partial.csv"));
    // The summary is written to a temporary file and committed last, after its MAT-file and
    // figure were made from it: a summary under its final name means the sweep finished.
    let file = quadsim::report::AtomicFile::create(&summary_path)?;
    let cannot = || format!("cannot write {}", summary_path.display());
    let (k, n) = opts.shard.unwrap_or((1, 1));
    let provenance = Provenance {
        scenario: sweep.hash,
        seed,
        samples: samples as u64,
        shard: (k as u64, n as u64),
        partial: None,
    };
    let header = summary::header(sweep.vary.iter().map(|v| &v.key), columns);
    let mut out = SummaryWriter::new(file, &provenance, &header).with_context(cannot)?;
    let mut tally = Tally::new(columns.numeric());

    // A partial summary of an interrupted run: resumed, or noted (and replaced by this run's
    // results once they are complete, if it was this sweep's).
    let mut start = first;
    let mut superseded = false;
    let partial_exists = std::fs::symlink_metadata(&partial_path).is_ok();
    let old = partial_exists.then(|| summary::peek(&partial_path));
    let shown = partial_path.display();
    match (opts.resume, old) {
        (true, Some(old)) => {
            let old = old?;
            if let Some(d) = old.difference(&provenance) {
                anyhow::bail!(
                    "{shown}: {d} as this run: the partial summary of another run (give its settings, or drop --resume to start over)"
                );
            }
            let s = summary::read(&partial_path, summary::Expect::Partial, |line, fields| {
                out.row(line).with_context(cannot)?;
                tally.add_fields(fields);
                Ok(())
            })?;
            anyhow::ensure!(
                s.provenance.same_run(&provenance) && s.header == header,
                "{shown}: the partial summary of another run (its columns differ)"
            );
            start = first + s.rows as usize;
            superseded = true;
        }
        (true, None) => eprintln!(
            "quadsim sweep: note: no partial summary {shown} to resume: starting from the first sample"
        ),
        (false, Some(old)) => {
            let what = match &old {
                Ok(p) => {
                    superseded = p.same_run(&provenance);
                    match (p.partial, p.difference(&provenance)) {
                        (Some(r), None) => format!(
                            "a partial summary of this sweep ({r} of {} samples)",
                            last - first
                        ),
                        (_, Some(d)) => {
                            format!("a partial summary of another run ({d} as this run)")
                        }
                        (None, None) => "a summary marked complete".to_string(),
                    }
                }
                Err(e) => format!("a file that is not a partial summary ({e:#})"),
            };
            eprintln!(
                "quadsim sweep: note: {shown} holds {what}; this run starts over{}",
                if superseded {
                    " and removes it once done (continue it instead with --resume)"
                } else {
                    " and leaves it (continue it with --resume and its settings)"
                }
            );
        }
        (false, None) => {}
    }
    let resumed = start - first;

    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new((last - first) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} samples  {rate}  eta {eta}",
            )
            .map(|st| {
                // The mean rate since the start, as the closing line gives it (indicatif's
                // own `per_sec` is a short-window estimate printed with four decimals).
                st.with_key(
                    "rate",
                    move |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let done = s.pos().saturating_sub(resumed as u64);
                        let _ = w.write_str(&rate_text(done, s.elapsed().as_secs_f64()));
                    },
                )
            })
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_position(resumed as u64);
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut files = Vec::new();
    let batch = 1024;
    let mut interrupted = false;
    while start < last && !interrupted {
        let end = (start + batch).min(last);
        // Groups of 64 samples: enough for whole groups of SIMD lanes, small enough to
        // spread over the threads and to move the progress bar. A group started after a stop
        // is not flown (`None`); the rows of the groups before the first such are kept.
        let groups: Vec<Option<Vec<Row>>> = pool.install(|| {
            (start..end)
                .step_by(64)
                .collect::<Vec<_>>()
                .into_par_iter()
                .map(|g| {
                    if stop() {
                        return None;
                    }
                    let ids = g..(g + 64).min(end);
                    let values: Vec<Vec<f64>> =
                        ids.clone().map(|i| sweep.values(seed, i as u64)).collect();
                    // Each sample's random sources (wind, sensors) get their own seed, from
                    // the scenario's, the sweep's and the sample's number: the same on any
                    // number of threads or shards (unused by ideal flights).
                    let scenarios: Vec<_> = ids
                        .clone()
                        .zip(&values)
                        .map(|(i, v)| {
                            sweep.scenario(v).map(|mut s| {
                                s.fidelity.seed =
                                    quadsim::noise::sample_seed(s.fidelity.seed ^ seed, i as u64);
                                s
                            })
                        })
                        .collect();
                    let out = run_samples(&scenarios, g, opts.keep, &stop)?;
                    bar.inc(ids.len() as u64);
                    Some(values.into_iter().zip(out).collect())
                })
                .collect()
        });
        let mut i = start;
        for group in groups {
            let Some(rows) = group else {
                interrupted = true;
                break;
            };
            for (values, (m, keep, failure)) in rows {
                let mut line = format!("{i}");
                for v in &values {
                    let _ = write!(line, ",{v}");
                }
                let nums = columns.numbers(&m);
                for v in &nums {
                    let _ = write!(line, ",{v}");
                }
                let _ = write!(line, ",{}", u8::from(m.crashed));
                out.row(&line).with_context(cannot)?;
                tally.add(&nums, m.crashed, failure.is_some());
                if let Some(why) = failure {
                    if tally.failures.len() < REASONS
                        && tally.failures.iter().all(|(_, w)| *w != why)
                    {
                        tally.failures.push((i, why));
                    }
                }
                if let Some(csv) = keep {
                    let p = opts.out_dir.join(format!("{name}_sample{i}.csv"));
                    quadsim::report::write_atomic(&p, csv.as_bytes())?;
                    files.push(p);
                }
                i += 1;
            }
        }
        start = i;
    }
    bar.finish_and_clear();
    let interrupt = |temp: &Path, rows: usize| -> anyhow::Error {
        if rows == 0 {
            return Interrupted {
                partial: None,
                rows,
                samples: last - first,
            }
            .into();
        }
        let p = Provenance {
            partial: Some(rows as u64),
            ..provenance
        };
        match write_partial(temp, &partial_path, &p) {
            Ok(()) => Interrupted {
                partial: Some(partial_path.clone()),
                rows,
                samples: last - first,
            }
            .into(),
            Err(e) => e.context("interrupted, and the partial summary could not be written"),
        }
    };
    if interrupted {
        out.flush().with_context(cannot)?;
        return Err(interrupt(out.get_ref().temp_path(), start - first));
    }
    let mut out = out.finish().with_context(cannot)?;
    out.flush().with_context(cannot)?;
    // The figure is rendered first, the MAT-file (which a stop interrupts between columns)
    // written next; from then on only renames remain, and a stop lets the sweep finish.
    let sorted = {
        let mut c = tally.columns;
        for c in &mut c {
            c.sort_by(f64::total_cmp);
        }
        c
    };
    let fig = metrics_figure(&name, &sorted, &names);
    let fig_base = opts.out_dir.join(format!("{stem}_metrics"));
    let mut figs = Vec::new();
    for f in [
        quadsim::report::figure::Format::Png,
        quadsim::report::figure::Format::Svg,
    ] {
        let mut p = fig_base.as_os_str().to_owned();
        p.push(".");
        p.push(f.extension());
        let p = PathBuf::from(p);
        let bytes = fig.render(f)?;
        let mut file = quadsim::report::AtomicFile::create(&p)?;
        file.write_all(&bytes)
            .with_context(|| format!("cannot write {}", p.display()))?;
        figs.push((p, file));
    }
    if stop() {
        return Err(interrupt(out.temp_path(), last - first));
    }
    let mat_path = opts.out_dir.join(format!("{stem}.mat"));
    if let Err(e) = write_summary_mat(out.temp_path(), &mat_path, seed, &stop) {
        return Err(if stop() {
            interrupt(out.temp_path(), last - first)
        } else {
            e
        });
    }
    let mut fig_paths = Vec::new();
    for (p, file) in figs {
        file.commit()?;
        fig_paths.push(p);
    }
    out.commit()?;
    if superseded {
        // The complete summary replaces the partial one (this sweep's): a leftover is harmless
        // (a later --resume finishes to the same files), so a failure here is only noted.
        if let Err(e) = std::fs::remove_file(&partial_path) {
            eprintln!(
                "quadsim sweep: note: cannot remove {}, which the complete summary replaces: {e}",
                partial_path.display()
            );
        }
    }
    files.insert(0, summary_path);
    files.insert(1, mat_path);
    files.append(&mut fig_paths);
    let aggregates = sorted
        .iter()
        .zip(&names)
        .map(|(c, &name)| {
            let q = |p: f64| {
                if c.is_empty() {
                    f64::NAN
                } else {
                    c[((c.len() - 1) as f64 * p).round() as usize]
                }
            };
            Aggregate {
                name,
                count: c.len(),
                mean: if c.is_empty() {
                    f64::NAN
                } else {
                    c.iter().sum::<f64>() / c.len() as f64
                },
                p5: q(0.05),
                p50: q(0.5),
                p95: q(0.95),
                max: c.last().copied().unwrap_or(f64::NAN),
            }
        })
        .collect();
    Ok(SweepReport {
        samples: last - first,
        resumed,
        crashed: tally.crashed,
        failed: tally.failed,
        failures: tally.failures,
        aggregates,
        files,
    })
}

/// Writes the rows of the summary being written at `temp` (its header and data lines) as a
/// partial summary at `path` with provenance `p` (`partial=R`), atomically.
fn write_partial(temp: &Path, path: &Path, p: &Provenance) -> Result<(), anyhow::Error> {
    use std::io::BufRead;
    let shown = path.display();
    let mut lines = std::io::BufReader::new(
        std::fs::File::open(temp).with_context(|| format!("cannot read {}", temp.display()))?,
    )
    .lines()
    .skip(1); // the provenance line of the complete summary
    let cannot = || format!("cannot write {shown}");
    let header = lines.next().transpose()?.unwrap_or_default();
    let file = quadsim::report::AtomicFile::create(path)?;
    let mut w = SummaryWriter::new(file, p, &header).with_context(cannot)?;
    for l in lines {
        let l = l.with_context(|| format!("cannot read {}", temp.display()))?;
        if l.starts_with('#') {
            break; // the trailer
        }
        w.row(&l).with_context(cannot)?;
    }
    anyhow::ensure!(
        Some(w.rows()) == p.partial,
        "{shown}: {} rows written, {:?} expected",
        w.rows(),
        p.partial
    );
    let mut file = w.finish().with_context(cannot)?;
    file.flush().with_context(cannot)?;
    file.commit()?;
    Ok(())
}

/// The summary CSV as a MAT-file: `columns` (the CSV header), `seed` and `summary` (samples ×
/// columns, doubles). Comment lines (`#`: the provenance line, the trailer) are skipped. The
/// matrix is streamed a column at a time, one pass over the CSV per column: memory is one
/// column, not the whole summary.
fn write_summary_mat(
    csv: &Path,
    mat: &Path,
    seed: u64,
    stop: &dyn Fn() -> bool,
) -> Result<(), anyhow::Error> {
    use std::io::BufRead;
    let lines = || -> std::io::Result<_> {
        Ok(std::io::BufReader::new(std::fs::File::open(csv)?)
            .lines()
            .filter(|l| !l.as_ref().is_ok_and(|l| l.starts_with('#'))))
    };
    let mut first = lines()?;
    let header = first.next().transpose()?.unwrap_or_default();
    let cols = header.split(',').count();
    let mut rows = 0;
    for line in first {
        line?;
        rows += 1;
    }
    let mut m = quadsim::report::mat::MatFile::new("quadsim sweep summary");
    m.push("columns", quadsim::report::mat::MatValue::text(&header));
    m.push("seed", quadsim::report::mat::MatValue::scalar(seed as f64));
    m.write_streamed(mat, "summary", rows, cols, |j, out| {
        if stop() {
            return Err(std::io::Error::other("interrupted"));
        }
        for line in lines()?.skip(1) {
            let line = line?;
            let v = line.split(',').nth(j).unwrap_or("");
            out.push(v.parse::<f64>().unwrap_or(f64::NAN));
        }
        Ok(())
    })?;
    Ok(())
}

/// A progress bar's rate: `done` samples in `secs` seconds as whole samples per second
/// ("1037 samples/s"); nothing before there is a rate to give.
fn rate_text(done: u64, secs: f64) -> String {
    if secs > 0.0 && done > 0 {
        format!("{:.0} samples/s", done as f64 / secs)
    } else {
        String::new()
    }
}

/// Histograms of the metric `columns` (sorted), called `names`.
fn metrics_figure(
    name: &str,
    columns: &[Vec<f64>],
    names: &[&str],
) -> quadsim::report::figure::Figure {
    use quadsim::report::figure::{Figure, Panel, Series, Style};
    let mut panels = Vec::new();
    for (c, metric) in columns.iter().zip(names) {
        if c.is_empty() {
            continue;
        }
        let finite: Vec<f64> = c.iter().copied().filter(|v| v.is_finite()).collect();
        let (Some(&lo), Some(&hi)) = (finite.first(), finite.last()) else {
            continue;
        };
        let bins = 30;
        let (lo, w, title) = if hi > lo {
            let w = (hi - lo) / bins as f64;
            (lo, w, format!("{metric}: {} samples", c.len()))
        } else {
            // All samples equal: one bar at the value on an axis that starts at it (the
            // metrics are not negative) and says so, not a made-up spread about it.
            let axis = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
            let w = axis / bins as f64;
            let v = quadsim::display::num(&lo);
            (
                lo,
                w,
                format!("{metric}: all {} samples equal {v}", c.len()),
            )
        };
        let mut counts = vec![0.0; bins];
        for v in &finite {
            let k = (((v - lo) / w) as usize).min(bins - 1);
            counts[k] += 1.0;
        }
        let (mut x, mut y) = (vec![lo], vec![0.0]);
        for (k, n) in counts.iter().enumerate() {
            let a = lo + k as f64 * w;
            x.extend([a, a + w]);
            y.extend([*n, *n]);
        }
        x.push(lo + bins as f64 * w);
        y.push(0.0);
        panels.push(Panel {
            title,
            x_label: metric.to_string(),
            y_label: "Samples per bin".into(),
            series: vec![Series {
                label: "histogram".into(),
                x,
                y,
                style: Style::Line,
            }],
            vlines: Vec::new(),
            integer_y: true,
            ..Panel::default()
        });
    }
    let n = panels.len().max(1) as u32;
    Figure {
        title: format!("{name}: distribution of the metrics"),
        panels,
        note: None,
        width: 1000,
        path3d: None,
        height: 140 + 300 * n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_progress_rate_is_the_mean_in_whole_samples() {
        assert_eq!(rate_text(2075, 2.0), "1038 samples/s");
        assert_eq!(rate_text(0, 0.0), "");
        assert_eq!(rate_text(5, 0.0), "");
    }

    #[test]
    fn histograms_of_constant_metrics_and_their_counts() {
        // 50 samples of 0 s: one bar of 50 at 0 on an axis from 0, the title says so.
        let zeros = vec![0.0; 50];
        let f = metrics_figure("s", &[zeros], &["saturation_time [s]"]);
        let p = &f.panels[0];
        assert_eq!(p.title, "saturation_time [s]: all 50 samples equal 0");
        let s = &p.series[0];
        assert!(s.x.iter().all(|&x| x >= 0.0), "{:?}", &s.x[..4]);
        assert_eq!(s.y.iter().copied().fold(0.0, f64::max), 50.0);
        assert!(p.integer_y);
        // The bar heights sum to the sample count (each bin drawn as two points).
        let v: Vec<f64> = (0..40).map(|k| f64::from(k) * 0.25).collect();
        let f = metrics_figure("s", &[v], &["m [1]"]);
        let y = &f.panels[0].series[0].y;
        let total: f64 = y[1..y.len() - 1].iter().step_by(2).sum();
        assert_eq!(total, 40.0);
    }

    #[test]
    fn shard_slices_tile_the_samples_without_overflow() {
        // Contiguous, in order, covering every sample once (uneven sizes included).
        for (samples, n) in [(50, 4), (37, 3), (3, 5), (1, 1)] {
            let mut next = 0;
            for k in 1..=n {
                let (a, b) = shard_slice(samples, k, n).unwrap();
                assert_eq!(a, next);
                assert!(b >= a);
                next = b;
            }
            assert_eq!(next, samples);
        }
        assert_eq!(shard_slice(50, 3, 4), Some((25, 37)));
        // 2^63 samples, shard 2/2: (k − 1)·samples overflowed u64 in the old computation.
        let big = 1u64 << 63;
        assert_eq!(shard_slice(big, 2, 2), Some((big / 2, big)));
        assert_eq!(
            shard_slice(u64::MAX, u64::MAX, u64::MAX).unwrap().1,
            u64::MAX
        );
        assert_eq!(shard_slice(10, 0, 4), None);
        assert_eq!(shard_slice(10, 5, 4), None);
        assert_eq!(shard_slice(10, 1, 0), None);
    }
}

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
//! slowest) and draws its random values from its own generator, seeded by (seed, i): results do
//! not depend on the thread count or on the order samples run in. Each sample yields a summary
//! row (its values and metrics) streamed to CSV in sample order; memory holds one batch of rows,
//! not the trajectories. `--shard K/N` runs a contiguous slice and [`merge`] joins slices into
//! the unsharded summary, byte for byte. See `docs/sweeps.md`.

mod metrics;
mod spec;
pub mod summary;

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use quadsim::scenario::{Scenario, ScenarioError};
use rayon::prelude::*;

use metrics::{metrics, Metrics, MetricsAcc, METRICS};
use spec::Sweep;
pub use summary::merge;
use summary::{Provenance, SummaryWriter};

/// What one sample gave: its metrics, the CSV of its trajectory (kept samples), and why it
/// failed (its metrics are then [`Metrics::failed`]).
type Outcome = (Metrics, Option<String>, Option<String>);

/// The metrics of samples `first..first + scenarios.len()` (the CSV of the whole trajectory for
/// samples below `keep`). Closed-loop 3D flights that can share SIMD lanes fly together
/// (`sim::batch`, bitwise the same rows as one by one); the others, and kept samples, one by
/// one.
fn run_samples(
    scenarios: &[Result<Scenario, ScenarioError>],
    first: usize,
    keep: usize,
) -> Vec<Outcome> {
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
            let mut accs: Vec<MetricsAcc> = ss.iter().map(|s| MetricsAcc::new(s)).collect();
            if let Ok(ok) =
                quadsim::sim::batch::simulate_3d_batch(&flights, method, |i, t, x, u| {
                    accs[i].push(t, x, u)
                })
            {
                return accs
                    .iter()
                    .zip(ok)
                    .map(|(a, ok)| match (ok, a.result()) {
                        (true, Ok(m)) => (m, None, None),
                        (true, Err(why)) => (Metrics::failed(), None, Some(why.to_string())),
                        (false, _) => (
                            Metrics::failed(),
                            None,
                            Some("a state turned non-finite: the flight stopped".to_string()),
                        ),
                    })
                    .collect();
            }
        }
    }
    scenarios
        .iter()
        .enumerate()
        .map(|(k, s)| one(s, first + k))
        .collect()
}

/// The most samples a sweep runs (`--samples`, `sweep.samples`, the grids' product).
pub const MAX_SAMPLES: usize = 1_000_000_000;

/// The most worker threads a sweep starts (`--jobs`).
pub const MAX_JOBS: usize = 1024;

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
#[derive(Debug, Clone, PartialEq)]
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
}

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
    /// Samples run.
    pub samples: usize,
    /// Samples that crashed (the failed ones included).
    pub crashed: usize,
    /// Samples that failed (their scenario was refused, their flight stopped): metrics NaN,
    /// crashed 1.
    pub failed: usize,
    /// The first few distinct reasons of failures, in sample order, each with the first
    /// sample that gave it.
    pub failures: Vec<(usize, String)>,
    /// Per-metric statistics (the numeric metrics).
    pub aggregates: Vec<Aggregate>,
    /// Files written.
    pub files: Vec<PathBuf>,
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
    quadsim::report::create_out_dir(&opts.out_dir)?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    let stem = match opts.shard {
        None => format!("{name}_summary"),
        Some((k, n)) => format!("{name}_summary.shard{k}of{n}"),
    };
    let summary_path = opts.out_dir.join(format!("{stem}.csv"));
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
    let header = summary::header(sweep.vary.iter().map(|v| &v.key));
    let mut out = SummaryWriter::new(file, &provenance, &header).with_context(cannot)?;

    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new((last - first) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} samples  {per_sec}  eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); 5];
    let mut crashed = 0;
    let mut failed = 0;
    let mut failures: Vec<(usize, String)> = Vec::new();
    let mut files = Vec::new();
    let batch = 1024;
    let mut start = first;
    while start < last {
        let end = (start + batch).min(last);
        // Groups of 64 samples: enough for whole groups of SIMD lanes, small enough to
        // spread over the threads and to move the progress bar.
        let rows: Vec<(Vec<f64>, Outcome)> = pool.install(|| {
            (start..end)
                .step_by(64)
                .collect::<Vec<_>>()
                .into_par_iter()
                .flat_map_iter(|g| {
                    let ids = g..(g + 64).min(end);
                    let values: Vec<Vec<f64>> =
                        ids.clone().map(|i| sweep.values(seed, i as u64)).collect();
                    let scenarios: Vec<_> = values.iter().map(|v| sweep.scenario(v)).collect();
                    let out = run_samples(&scenarios, g, opts.keep);
                    bar.inc(ids.len() as u64);
                    values.into_iter().zip(out)
                })
                .collect()
        });
        for (k, (values, (m, keep, failure))) in rows.into_iter().enumerate() {
            let i = start + k;
            let mut line = format!("{i}");
            for v in &values {
                let _ = write!(line, ",{v}");
            }
            let nums = [
                m.final_error,
                m.rms_error,
                m.max_tilt_deg,
                m.saturation_time,
                m.settling_time,
            ];
            for v in nums {
                let _ = write!(line, ",{v}");
            }
            let _ = write!(line, ",{}", u8::from(m.crashed));
            out.row(&line).with_context(cannot)?;
            for (c, v) in columns.iter_mut().zip(nums) {
                if v.is_finite() {
                    c.push(v);
                }
            }
            crashed += usize::from(m.crashed);
            if let Some(why) = failure {
                failed += 1;
                if failures.len() < REASONS && failures.iter().all(|(_, w)| *w != why) {
                    failures.push((i, why));
                }
            }
            if let Some(csv) = keep {
                let p = opts.out_dir.join(format!("{name}_sample{i}.csv"));
                quadsim::report::write_atomic(&p, csv.as_bytes())?;
                files.push(p);
            }
        }
        start = end;
    }
    bar.finish_and_clear();
    let mut out = out.finish().with_context(cannot)?;
    out.flush().with_context(cannot)?;
    let mat_path = opts.out_dir.join(format!("{stem}.mat"));
    write_summary_mat(out.temp_path(), &mat_path, seed)?;
    for c in &mut columns {
        c.sort_by(f64::total_cmp);
    }
    let fig = metrics_figure(&name, &columns);
    let mut figs = fig.write(
        &opts.out_dir.join(format!("{stem}_metrics")),
        &[
            quadsim::report::figure::Format::Png,
            quadsim::report::figure::Format::Svg,
        ],
    )?;
    out.commit()?;
    files.insert(0, summary_path);
    files.insert(1, mat_path);
    files.append(&mut figs);
    let aggregates = columns
        .iter()
        .zip(METRICS)
        .map(|(c, name)| {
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
        crashed,
        failed,
        failures,
        aggregates,
        files,
    })
}

/// The summary CSV as a MAT-file: `columns` (the CSV header), `seed` and `summary` (samples ×
/// columns, doubles). Comment lines (`#`: the provenance line, the trailer) are skipped. The
/// matrix is streamed a column at a time, one pass over the CSV per column: memory is one
/// column, not the whole summary.
fn write_summary_mat(csv: &Path, mat: &Path, seed: u64) -> Result<(), anyhow::Error> {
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
        for line in lines()?.skip(1) {
            let line = line?;
            let v = line.split(',').nth(j).unwrap_or("");
            out.push(v.parse::<f64>().unwrap_or(f64::NAN));
        }
        Ok(())
    })?;
    Ok(())
}

fn metrics_figure(name: &str, columns: &[Vec<f64>]) -> quadsim::report::figure::Figure {
    use quadsim::report::figure::{Figure, Panel, Series, Style};
    let mut panels = Vec::new();
    for (c, metric) in columns.iter().zip(METRICS) {
        if c.is_empty() {
            continue;
        }
        let (mut lo, hi) = (c[0], c[c.len() - 1]); // sorted
        let bins = 30;
        let w = if hi > lo {
            (hi - lo) / bins as f64
        } else {
            // All samples equal: one bar in the middle of a small range around the value.
            let span = if lo == 0.0 { 1.0 } else { 0.2 * lo.abs() };
            lo -= 0.5 * span;
            span / bins as f64
        };
        let mut counts = vec![0.0; bins];
        for v in c {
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
            title: format!("{metric}: {} samples", c.len()),
            x_label: metric.to_string(),
            y_label: "Samples per bin".into(),
            series: vec![Series {
                label: "histogram".into(),
                x,
                y,
                style: Style::Line,
            }],
            vlines: Vec::new(),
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

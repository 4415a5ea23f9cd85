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

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Deserialize;

use crate::model::quad3d::rotation;
use crate::run::simulate_scenario;
use crate::scenario::{
    from_table, ControllerChoice, MissionChoice, ModelKind, Scenario, ScenarioError,
};
use crate::trajectory::Trajectory;

/// One varied value.
#[derive(Debug, Clone, PartialEq)]
pub struct Variation {
    /// Dotted key path into the scenario ("vehicle.mass", "initial.position[2]").
    pub key: String,
    /// How its values are drawn.
    pub dist: Dist,
}

/// A distribution of one value.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Uniform on [low, high].
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// Normal, truncated to [low, high] by redrawing.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// The listed values, one grid axis.
    Grid(Vec<f64>),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepT {
    samples: Option<usize>,
    seed: Option<u64>,
    #[serde(default)]
    vary: Vec<VaryT>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VaryT {
    key: String,
    uniform: Option<[f64; 2]>,
    normal: Option<NormalT>,
    grid: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NormalT {
    mean: f64,
    sd: f64,
    low: Option<f64>,
    high: Option<f64>,
}

/// A loaded sweep: the base scenario file and its variations.
#[derive(Debug, Clone)]
pub struct Sweep {
    path: PathBuf,
    text: String,
    base: toml::Table,
    /// Default sample count.
    pub samples: usize,
    /// Default seed.
    pub seed: u64,
    /// The variations.
    pub vary: Vec<Variation>,
}

fn err(path: &Path, key: Option<&str>, message: impl Into<String>) -> ScenarioError {
    ScenarioError {
        file: path.to_path_buf(),
        line: None,
        key: key.map(str::to_string),
        message: message.into(),
    }
}

impl Sweep {
    /// Reads a scenario with a `[sweep]` table; checks every variation against the base
    /// scenario (the key exists and holds a number) and the base scenario itself.
    pub fn load(path: &Path) -> Result<Sweep, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(path, None, format!("cannot read: {e}")))?;
        // Validate the base scenario first: its errors carry line numbers.
        crate::scenario::parse(&text, path)?;
        let mut base: toml::Table =
            toml::from_str(&text).map_err(|e| err(path, None, e.message().to_string()))?;
        let Some(sweep) = base.remove("sweep") else {
            return Err(err(
                path,
                Some("sweep"),
                "a sweep needs a [sweep] table with [[sweep.vary]] entries",
            ));
        };
        let s: SweepT = sweep.try_into().map_err(|e: toml::de::Error| {
            err(path, Some("sweep"), e.message().trim().to_string())
        })?;
        let mut vary = Vec::new();
        for v in s.vary {
            let key = v.key.clone();
            let dist = match (v.uniform, v.normal, v.grid) {
                (Some([low, high]), None, None) if low.is_finite() && high.is_finite() && low <= high => Dist::Uniform { low, high },
                (None, Some(n), None) => {
                    let (low, high) = (n.low.unwrap_or(f64::NEG_INFINITY), n.high.unwrap_or(f64::INFINITY));
                    if !(n.mean.is_finite() && n.sd.is_finite() && n.sd >= 0.0 && low <= high && n.mean.max(low).min(high).is_finite()) {
                        return Err(err(path, Some(&key), "normal needs a finite mean, sd ≥ 0 and low ≤ high"));
                    }
                    Dist::Normal { mean: n.mean, sd: n.sd, low, high }
                }
                (None, None, Some(g)) if !g.is_empty() && g.iter().all(|x| x.is_finite()) => Dist::Grid(g),
                _ => {
                    return Err(err(
                        path,
                        Some(&key),
                        "give exactly one of uniform = [low, high], normal = { mean, sd, low, high } or grid = [values]",
                    ))
                }
            };
            let mut probe = base.clone();
            set_number(&mut probe, &key, 0.0).map_err(|m| err(path, Some(&key), m))?;
            vary.push(Variation { key, dist });
        }
        if vary.is_empty() {
            return Err(err(
                path,
                Some("sweep.vary"),
                "nothing to vary: add [[sweep.vary]] entries",
            ));
        }
        Ok(Sweep {
            path: path.to_path_buf(),
            text,
            base,
            samples: s.samples.unwrap_or(100),
            seed: s.seed.unwrap_or(1),
            vary,
        })
    }

    /// Number of grid points (1 without grids).
    pub fn grid_points(&self) -> usize {
        self.vary
            .iter()
            .map(|v| match &v.dist {
                Dist::Grid(g) => g.len(),
                _ => 1,
            })
            .product()
    }

    /// The varied values of sample `i` under `seed`, in the order of `vary`.
    pub fn values(&self, seed: u64, i: u64) -> Vec<f64> {
        let mut rng =
            SplitMix64::new(seed ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03);
        // Grid index: the last grid varies fastest.
        let mut rest = i as usize % self.grid_points();
        let sizes: Vec<usize> = self
            .vary
            .iter()
            .map(|v| {
                if let Dist::Grid(g) = &v.dist {
                    g.len()
                } else {
                    1
                }
            })
            .collect();
        let mut idx = vec![0; sizes.len()];
        for k in (0..sizes.len()).rev() {
            idx[k] = rest % sizes[k];
            rest /= sizes[k];
        }
        self.vary
            .iter()
            .enumerate()
            .map(|(k, v)| match &v.dist {
                Dist::Uniform { low, high } => low + (high - low) * rng.next_f64(),
                Dist::Normal {
                    mean,
                    sd,
                    low,
                    high,
                } => {
                    for _ in 0..10_000 {
                        let x = mean + sd * rng.normal();
                        if x >= *low && x <= *high {
                            return x;
                        }
                    }
                    mean.clamp(*low, *high)
                }
                Dist::Grid(g) => g[idx[k]],
            })
            .collect()
    }

    /// The validated scenario of sample `i`.
    pub fn scenario(&self, values: &[f64]) -> Result<Scenario, ScenarioError> {
        let mut t = self.base.clone();
        for (v, x) in self.vary.iter().zip(values) {
            set_number(&mut t, &v.key, *x).map_err(|m| err(&self.path, Some(&v.key), m))?;
        }
        from_table(t, &self.text, &self.path)
    }
}

/// Sets the number at dotted `key` (with `[i]` indices) in `t`.
fn set_number(t: &mut toml::Table, key: &str, x: f64) -> Result<(), String> {
    let mut parts: Vec<(String, Vec<usize>)> = Vec::new();
    for seg in key.split('.') {
        let mut it = seg.split('[');
        let name = it.next().unwrap_or("").to_string();
        let mut idx = Vec::new();
        for i in it {
            let n = i
                .trim_end_matches(']')
                .parse::<usize>()
                .map_err(|_| format!("bad index in '{seg}'"))?;
            idx.push(n);
        }
        parts.push((name, idx));
    }
    let mut cur: &mut toml::Value = t
        .get_mut(&parts[0].0)
        .ok_or_else(|| format!("the scenario has no '{}'", parts[0].0))?;
    for (depth, (name, idx)) in parts.iter().enumerate() {
        if depth > 0 {
            cur = cur
                .as_table_mut()
                .and_then(|t| t.get_mut(name))
                .ok_or_else(|| {
                    format!("the scenario has no '{name}' here (give the key in the file first)")
                })?;
        }
        for &i in idx {
            cur = cur
                .as_array_mut()
                .and_then(|a| a.get_mut(i))
                .ok_or_else(|| format!("'{name}' has no element {i}"))?;
        }
    }
    match cur {
        toml::Value::Float(_) | toml::Value::Integer(_) => {
            *cur = toml::Value::Float(x);
            Ok(())
        }
        _ => Err("the value there is not a number".into()),
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): a small, fast, well-mixed generator, enough for
/// sampling parameters, and hand-written so that a seed gives the same values on every platform
/// and version (a rand-crate upgrade could change its streams).
struct SplitMix64(u64);

impl SplitMix64 {
    fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform on [0, 1).
    fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.next_f64(); // (0, 1]
        let u2 = self.next_f64();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// What a flight achieved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Distance to the final reference point at the end [m] (NaN open loop).
    pub final_error: f64,
    /// RMS distance to the reference over the flight [m] (NaN open loop).
    pub rms_error: f64,
    /// Largest tilt of the body z axis from vertical [deg] (0 for 1D).
    pub max_tilt_deg: f64,
    /// Time with a motor command at its limit [s].
    pub saturation_time: f64,
    /// Last time the distance to the reference exceeded 5 cm [s] (NaN open loop).
    pub settling_time: f64,
    /// The flight failed: the solver stopped, a state went non-finite, or the body turned over.
    pub crashed: bool,
}

const METRICS: [&str; 6] = [
    "final_error [m]",
    "rms_error [m]",
    "max_tilt [deg]",
    "saturation_time [s]",
    "settling_time [s]",
    "crashed",
];

fn reference_pos(s: &Scenario, t: f64) -> Option<[f64; 3]> {
    match &s.mission {
        MissionChoice::Reference(r) => Some(r.at(t).pos),
        MissionChoice::Segments { .. } => None,
    }
}

fn position(kind: ModelKind, x: &[f64]) -> [f64; 3] {
    match kind {
        ModelKind::Quad1d => [0.0, 0.0, x[0]],
        ModelKind::Quad2d => [0.0, x[0], x[1]],
        ModelKind::Quad3d => [x[0], x[1], x[2]],
    }
}

/// The metrics of a flight.
pub fn metrics(s: &Scenario, tr: &Trajectory) -> Metrics {
    let mut acc = MetricsAcc::new(s);
    let k = tr.input_columns.len();
    for i in 0..tr.len() {
        acc.push(tr.t[i], tr.row(i), &tr.u[i * k..(i + 1) * k]);
    }
    acc.finish()
}

/// The metrics of a flight, accumulated row by row (the rows of its trajectory, in time
/// order), so that batched flights need no trajectory.
#[derive(Debug, Clone)]
pub struct MetricsAcc<'a> {
    s: &'a Scenario,
    rows: usize,
    first_t: f64,
    /// The last row: time, squared distance to the reference, a command at its limit.
    last: (f64, Option<f64>, bool),
    sum: f64,
    settle: f64,
    tilt: f64,
    /// Lowest vertical component of the body z axis so far (3D).
    lowest_cos: f64,
    sat: f64,
    finite: bool,
}

impl<'a> MetricsAcc<'a> {
    /// No rows yet, for a flight of scenario `s`.
    pub fn new(s: &'a Scenario) -> Self {
        MetricsAcc {
            s,
            rows: 0,
            first_t: 0.0,
            last: (0.0, None, false),
            sum: 0.0,
            settle: 0.0,
            tilt: 0.0,
            lowest_cos: 1.0,
            sat: 0.0,
            finite: true,
        }
    }

    /// Adds the row at time `t`: state `x`, recorded inputs `u` (empty open loop).
    pub fn push(&mut self, t: f64, x: &[f64], u: &[f64]) {
        let s = self.s;
        // v·0 is ±0 for a finite v and NaN otherwise: sums (four independent ones, not a chain
        // of dependent additions) instead of a branch per value.
        let mut zero = [0.0f64; 4];
        let chunks = x.chunks_exact(4);
        let rest = chunks.remainder();
        for c in chunks {
            for (z, v) in zero.iter_mut().zip(c) {
                *z += v * 0.0;
            }
        }
        let tail: f64 = rest.iter().map(|v| v * 0.0).sum();
        self.finite &= !(zero.iter().sum::<f64>() + tail).is_nan();
        if self.rows == 0 {
            self.first_t = t;
        } else {
            // The previous row holds until this one.
            let (t0, d0, limit0) = self.last;
            if let Some(d2) = d0 {
                self.sum += d2 * (t - t0);
            }
            if limit0 {
                self.sat += t - t0;
            }
        }
        let p = position(s.kind, x);
        // The squared distance (its root is taken once, for the final error).
        let d2 = reference_pos(s, t).map(|r| {
            // 1D and 2D compare only the coordinates they have.
            match s.kind {
                ModelKind::Quad1d => (p[2] - r[2]).powi(2),
                ModelKind::Quad2d => (p[1] - r[1]).powi(2) + (p[2] - r[2]).powi(2),
                ModelKind::Quad3d => (0..3).map(|k| (p[k] - r[k]).powi(2)).sum(),
            }
        });
        if d2.is_some_and(|d2| d2 > 0.05 * 0.05) {
            self.settle = t;
        }
        match s.kind {
            ModelKind::Quad1d => {}
            ModelKind::Quad2d => self.tilt = self.tilt.max(x[2].abs().to_degrees()),
            // The tilt is acos of the body z axis' vertical component, which falls as the
            // tilt grows: keep the lowest (one acos per flight, not per row).
            ModelKind::Quad3d => {
                let c = rotation(&[x[6], x[7], x[8], x[9]])[2][2].clamp(-1.0, 1.0);
                self.lowest_cos = self.lowest_cos.min(c);
            }
        }
        let (lo, hi) = (s.vehicle.omega_min, s.vehicle.omega_max);
        let limit = !u.is_empty()
            && match s.kind {
                ModelKind::Quad3d => u.iter().any(|w| *w >= hi * (1.0 - 1e-12) || *w <= lo),
                ModelKind::Quad1d => {
                    u[0] >= 4.0 * s.vehicle.motor_thrust(hi) * (1.0 - 1e-12) || u[0] <= 0.0
                }
                ModelKind::Quad2d => u
                    .iter()
                    .any(|f| *f >= s.vehicle.motor_thrust(hi) * (1.0 - 1e-12) || *f <= 0.0),
            };
        self.last = (t, d2, limit);
        self.rows += 1;
    }

    /// The metrics of the rows pushed.
    pub fn finish(&self) -> Metrics {
        let s = self.s;
        let nan = f64::NAN;
        if self.rows == 0 || !self.finite {
            return Metrics::failed();
        }
        let closed = !matches!(s.controller, ControllerChoice::None);
        let duration = self.last.0 - self.first_t;
        let tilt = match s.kind {
            ModelKind::Quad3d => self.lowest_cos.acos().to_degrees(),
            _ => self.tilt,
        };
        Metrics {
            final_error: if closed {
                self.last.1.map_or(nan, f64::sqrt)
            } else {
                nan
            },
            rms_error: if closed && duration > 0.0 {
                (self.sum / duration).sqrt()
            } else {
                nan
            },
            max_tilt_deg: tilt,
            saturation_time: self.sat,
            settling_time: if closed { self.settle } else { nan },
            crashed: tilt > 90.0,
        }
    }
}

impl Metrics {
    /// The metrics of a flight that failed: all NaN, crashed.
    pub fn failed() -> Metrics {
        Metrics {
            final_error: f64::NAN,
            rms_error: f64::NAN,
            max_tilt_deg: f64::NAN,
            saturation_time: f64::NAN,
            settling_time: f64::NAN,
            crashed: true,
        }
    }
}

/// The metrics of samples `first..first + scenarios.len()` (the CSV of the whole trajectory for
/// samples below `keep`). Closed-loop 3D flights that can share SIMD lanes fly together
/// (`sim::batch`, bitwise the same rows as one by one); the others, and kept samples, one by
/// one.
fn run_samples(
    scenarios: &[Result<Scenario, ScenarioError>],
    first: usize,
    keep: usize,
) -> Vec<(Metrics, Option<String>)> {
    let one = |s: &Result<Scenario, ScenarioError>, i: usize| match s {
        Ok(s) => match simulate_scenario(s) {
            Ok(tr) => (
                metrics(s, &tr),
                (i < keep).then(|| crate::report::csv::to_csv(&tr)),
            ),
            Err(_) => (Metrics::failed(), None),
        },
        Err(_) => (Metrics::failed(), None),
    };
    let batch: Option<(Vec<&Scenario>, Vec<crate::sim::flight3d::Flight3d>)> = (first >= keep)
        .then(|| {
            scenarios
                .iter()
                .map(|s| {
                    let s = s.as_ref().ok()?;
                    Some((s, crate::run::flight_3d(s)?))
                })
                .collect::<Option<Vec<_>>>()
        })
        .flatten()
        .map(|v| v.into_iter().unzip());
    if let Some((ss, flights)) = batch {
        let method = &ss[0].method;
        if ss.iter().all(|s| s.method == *method) {
            let mut accs: Vec<MetricsAcc> = ss.iter().map(|s| MetricsAcc::new(s)).collect();
            if let Ok(ok) = crate::sim::batch::simulate_3d_batch(&flights, method, |i, t, x, u| {
                accs[i].push(t, x, u)
            }) {
                return accs
                    .iter()
                    .zip(ok)
                    .map(|(a, ok)| (if ok { a.finish() } else { Metrics::failed() }, None))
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
    /// Samples that crashed.
    pub crashed: usize,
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
    anyhow::ensure!(samples >= 1, "--samples must be at least 1");
    let (first, last) = match opts.shard {
        None => (0, samples),
        Some((k, n)) => {
            anyhow::ensure!(
                n >= 1 && (1..=n).contains(&k),
                "--shard K/N needs 1 ≤ K ≤ N, got {k}/{n}"
            );
            ((k - 1) * samples / n, k * samples / n)
        }
    };
    let pool = {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(j) = opts.jobs {
            anyhow::ensure!(j >= 1, "--jobs must be at least 1");
            b = b.num_threads(j);
        }
        b.build()?
    };
    crate::report::create_out_dir(&opts.out_dir)?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".into());
    let stem = match opts.shard {
        None => format!("{name}_summary"),
        Some((k, n)) => format!("{name}_summary.shard{k}of{n}"),
    };
    let summary_path = opts.out_dir.join(format!("{stem}.csv"));
    let tmp_path = opts
        .out_dir
        .join(format!(".{stem}.csv.{}.tmp", std::process::id()));
    let mut out = std::io::BufWriter::new(std::fs::File::create(&tmp_path)?);
    let mut header = String::from("sample");
    for v in &sweep.vary {
        let _ = write!(header, ",{}", v.key);
    }
    for m in METRICS {
        let _ = write!(header, ",{m}");
    }
    writeln!(out, "{header}")?;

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
    let mut files = Vec::new();
    let batch = 1024;
    let mut start = first;
    while start < last {
        let end = (start + batch).min(last);
        // Groups of 64 samples: enough for whole groups of SIMD lanes, small enough to
        // spread over the threads and to move the progress bar.
        let rows: Vec<(Vec<f64>, Metrics, Option<String>)> = pool.install(|| {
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
                    values
                        .into_iter()
                        .zip(out)
                        .map(|(v, (m, keep))| (v, m, keep))
                })
                .collect()
        });
        for (k, (values, m, keep)) in rows.into_iter().enumerate() {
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
            writeln!(out, "{line}")?;
            for (c, v) in columns.iter_mut().zip(nums) {
                if v.is_finite() {
                    c.push(v);
                }
            }
            crashed += usize::from(m.crashed);
            if let Some(csv) = keep {
                let p = opts.out_dir.join(format!("{name}_sample{i}.csv"));
                crate::report::write_atomic(&p, csv.as_bytes())?;
                files.push(p);
            }
        }
        start = end;
    }
    bar.finish_and_clear();
    out.flush()?;
    drop(out);
    std::fs::rename(&tmp_path, &summary_path)?;
    let mat_path = opts.out_dir.join(format!("{stem}.mat"));
    write_summary_mat(&summary_path, &mat_path, seed)?;
    for c in &mut columns {
        c.sort_by(f64::total_cmp);
    }
    let fig = metrics_figure(&name, &columns);
    let mut figs = fig.write(
        &opts.out_dir.join(format!("{stem}_metrics")),
        &[
            crate::report::figure::Format::Png,
            crate::report::figure::Format::Svg,
        ],
    )?;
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
        aggregates,
        files,
    })
}

/// The summary CSV as a MAT-file: `columns` (the CSV header), `seed` and `summary` (samples ×
/// columns, doubles). The matrix is streamed a column at a time, one pass over the CSV per
/// column: memory is one column, not the whole summary.
fn write_summary_mat(csv: &Path, mat: &Path, seed: u64) -> Result<(), anyhow::Error> {
    use std::io::BufRead;
    let lines =
        || -> std::io::Result<_> { Ok(std::io::BufReader::new(std::fs::File::open(csv)?).lines()) };
    let mut first = lines()?;
    let header = first.next().transpose()?.unwrap_or_default();
    let cols = header.split(',').count();
    let mut rows = 0;
    for line in first {
        line?;
        rows += 1;
    }
    let mut m = crate::report::mat::MatFile::new("quadsim sweep summary");
    m.push("columns", crate::report::mat::MatValue::text(&header));
    m.push("seed", crate::report::mat::MatValue::scalar(seed as f64));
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

fn metrics_figure(name: &str, columns: &[Vec<f64>]) -> crate::report::figure::Figure {
    use crate::report::figure::{Figure, Panel, Series, Style};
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

/// Merges shard summaries into one, as the unsharded run would have written it: same header,
/// rows in sample order, every sample exactly once.
pub fn merge(out: &Path, inputs: &[PathBuf]) -> Result<usize, anyhow::Error> {
    anyhow::ensure!(!inputs.is_empty(), "give the shard summaries to merge");
    let mut header: Option<String> = None;
    let mut rows: Vec<(usize, String)> = Vec::new();
    for p in inputs {
        let text = std::fs::read_to_string(p)
            .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", p.display()))?;
        let mut lines = text.lines();
        let h = lines.next().unwrap_or_default().to_string();
        match &header {
            None => header = Some(h),
            Some(h0) => anyhow::ensure!(
                *h0 == h,
                "{}: its columns differ from the first shard's",
                p.display()
            ),
        }
        for l in lines {
            let i: usize = l
                .split(',')
                .next()
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| anyhow::anyhow!("{}: a row without a sample number", p.display()))?;
            rows.push((i, l.to_string()));
        }
    }
    rows.sort_by_key(|r| r.0);
    for (k, r) in rows.iter().enumerate() {
        anyhow::ensure!(
            r.0 == k,
            "sample {k} is missing or repeated in the shards (found sample {})",
            r.0
        );
    }
    let mut text = header.unwrap_or_default();
    text.push('\n');
    for (_, l) in &rows {
        text.push_str(l);
        text.push('\n');
    }
    crate::report::write_atomic(out, text.as_bytes())?;
    Ok(rows.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_follow_their_definitions_and_a_non_finite_row_is_a_crash() {
        let text = "[model]\nkind = \"3d\"\n[solver]\nmethod = \"rk4\"\ndt = 0.01\n\
                    [controller]\nkind = \"geometric\"\n[mission]\n\
                    waypoints = [{ position = [0.0, 0.0, 1.0], hold = 2.0 }]\n";
        let s = crate::scenario::parse(text, Path::new("m.toml")).unwrap();
        let hover = s.vehicle.hover_speed(s.g);
        let row = |z: f64, roll: f64| {
            let mut x = vec![0.0; 17];
            x[2] = z;
            x[6] = (roll / 2.0).cos();
            x[7] = (roll / 2.0).sin();
            x
        };
        let mut acc = MetricsAcc::new(&s);
        // 0.1 m low for 1 s, on the setpoint for 1 s; tilted 30° once; motors at the top limit
        // during the first second.
        acc.push(0.0, &row(0.9, 0.0), &[s.vehicle.omega_max; 4]);
        acc.push(1.0, &row(1.0, 30f64.to_radians()), &[hover; 4]);
        acc.push(2.0, &row(1.0, 0.0), &[hover; 4]);
        let m = acc.finish();
        assert_eq!(m.final_error, 0.0);
        assert!(
            (m.rms_error - (0.01f64 * 1.0 / 2.0).sqrt()).abs() < 1e-15,
            "{m:?}"
        );
        assert!((m.max_tilt_deg - 30.0).abs() < 1e-9, "{m:?}");
        assert_eq!(
            (m.saturation_time, m.settling_time, m.crashed),
            (1.0, 0.0, false)
        );
        let mut bad = MetricsAcc::new(&s);
        bad.push(0.0, &row(1.0, 0.0), &[hover; 4]);
        let mut x = row(1.0, 0.0);
        x[16] = f64::INFINITY;
        bad.push(1.0, &x, &[hover; 4]);
        let m = bad.finish();
        assert!(m.crashed && m.final_error.is_nan() && m.rms_error.is_nan());
    }

    #[test]
    fn splitmix64_matches_the_reference_implementation() {
        // splitmix64.c (Vigna) from state 0: e220a8397b1dcdaf 6e789e6aa1b965f4 06c45d188009454f.
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(r.next_u64(), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(r.next_u64(), 0x06c4_5d18_8009_454f);
    }

    #[test]
    fn uniform_and_normal_draws_have_the_right_moments() {
        let mut r = SplitMix64::new(42);
        let n = 200_000;
        let u: Vec<f64> = (0..n).map(|_| r.next_f64()).collect();
        let mean = u.iter().sum::<f64>() / n as f64;
        let var = u.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(u.iter().all(|x| (0.0..1.0).contains(x)));
        assert!(
            (mean - 0.5).abs() < 4.0 * (1.0f64 / 12.0 / n as f64).sqrt(),
            "{mean}"
        );
        assert!((var - 1.0 / 12.0).abs() < 2e-3, "{var}");
        let g: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let m = g.iter().sum::<f64>() / n as f64;
        let v = g.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64;
        assert!(
            m.abs() < 4.0 / (n as f64).sqrt() && (v - 1.0).abs() < 0.02,
            "{m} {v}"
        );
    }

    #[test]
    fn set_number_follows_keys_and_indices() {
        let mut t: toml::Table =
            toml::from_str("[a]\nb = 1.0\nc = [1, 2.0]\n[[w]]\np = [0.0, 1.0]\n").unwrap();
        set_number(&mut t, "a.b", 5.0).unwrap();
        set_number(&mut t, "a.c[0]", 7.0).unwrap();
        set_number(&mut t, "w[0].p[1]", 9.0).unwrap();
        assert_eq!(t["a"]["b"].as_float(), Some(5.0));
        assert_eq!(t["a"]["c"][0].as_float(), Some(7.0));
        assert_eq!(t["w"][0]["p"][1].as_float(), Some(9.0));
        assert!(set_number(&mut t, "a.zz", 1.0).is_err());
        assert!(set_number(&mut t, "a.c[5]", 1.0).is_err());
        assert!(
            set_number(&mut t, "a", 1.0).is_err(),
            "a table is not a number"
        );
    }
}

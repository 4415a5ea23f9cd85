//! What a flight achieved: the metrics a sweep's summary reports per sample, accumulated row by
//! row so that batched flights need no trajectory.

use quadsim::lanes::{LaneMask, Lanes, Real};
use quadsim::model::quad3d::{quaternion, rotation};
use quadsim::reference::Reference;
use quadsim::scenario::{ModelKind, Scenario};
use quadsim::sim::batch::LaneRows;
use quadsim::trajectory::Trajectory;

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
    /// RMS over the estimate stream's samples of the distance from the estimated to the true
    /// position [m] (NaN without an estimator).
    pub est_rms_error: f64,
    /// Largest such distance [m] (NaN without an estimator).
    pub est_max_error: f64,
    /// RMS over the wind stream's samples of the wind speed |w| [m/s] (NaN without wind).
    pub wind_rms: f64,
    /// Largest wind speed of the wind stream [m/s] (NaN without wind).
    pub wind_max: f64,
    /// The flight failed: the solver stopped, a state went non-finite, or the body turned over.
    pub crashed: bool,
}

/// The metric columns of every summary, `crashed` last.
pub(crate) const METRICS: [&str; 6] = [
    "final_error [m]",
    "rms_error [m]",
    "max_tilt [deg]",
    "saturation_time [s]",
    "settling_time [s]",
    "crashed",
];

/// The columns of the estimation error, in summaries of scenarios with an estimator.
const ESTIMATE: [&str; 2] = ["est_rms_error [m]", "est_max_error [m]"];

/// The columns of the wind, in summaries of scenarios with wind.
const WIND: [&str; 2] = ["wind_rms [m/s]", "wind_max [m/s]"];

/// Which metric columns a sweep's summary has: the [`METRICS`] always, the estimation error's
/// with an estimator, the wind's with wind (before `crashed`, which stays last). Without either
/// a summary is what it always was, byte for byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Columns {
    /// The scenario has an estimator: `est_rms_error [m]`, `est_max_error [m]`.
    pub estimate: bool,
    /// The scenario has wind: `wind_rms [m/s]`, `wind_max [m/s]`.
    pub wind: bool,
}

impl Columns {
    /// The columns of a sweep of scenario `s` (its base scenario: the varied values are
    /// numbers, which neither add nor remove an estimator).
    pub fn of(s: &Scenario) -> Columns {
        Columns {
            estimate: s.fidelity.estimator.is_some(),
            wind: !s.fidelity.wind.is_calm(),
        }
    }

    /// Every layout a summary may have.
    pub fn all() -> [Columns; 4] {
        let c = |estimate, wind| Columns { estimate, wind };
        [
            c(false, false),
            c(true, false),
            c(false, true),
            c(true, true),
        ]
    }

    /// The metric columns' names, `crashed` last.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v: Vec<&'static str> = METRICS[..METRICS.len() - 1].to_vec();
        if self.estimate {
            v.extend(ESTIMATE);
        }
        if self.wind {
            v.extend(WIND);
        }
        v.push(METRICS[METRICS.len() - 1]);
        v
    }

    /// How many numeric metrics (all but `crashed`).
    pub fn numeric(&self) -> usize {
        self.names().len() - 1
    }

    /// The numeric metrics of `m`, in the order of [`Columns::names`].
    pub fn numbers(&self, m: &Metrics) -> Vec<f64> {
        let mut v = vec![
            m.final_error,
            m.rms_error,
            m.max_tilt_deg,
            m.saturation_time,
            m.settling_time,
        ];
        if self.estimate {
            v.extend([m.est_rms_error, m.est_max_error]);
        }
        if self.wind {
            v.extend([m.wind_rms, m.wind_max]);
        }
        v
    }
}

fn position(kind: ModelKind, x: &[f64]) -> [f64; 3] {
    match kind {
        ModelKind::Quad1d => [0.0, 0.0, x[0]],
        ModelKind::Quad2d => [0.0, x[0], x[1]],
        ModelKind::Quad3d => [x[0], x[1], x[2]],
    }
}

/// The metrics of a flight, or why it has none ([`MetricsAcc::result`]); the estimation
/// error's and the wind's from the trajectory's streams ([`stream_metrics`]).
pub fn metrics(s: &Scenario, tr: &Trajectory) -> Result<Metrics, &'static str> {
    let mut acc = MetricsAcc::new(s);
    let k = tr.input_columns.len();
    for i in 0..tr.len() {
        acc.push(tr.t[i], tr.row(i), &tr.u[i * k..(i + 1) * k]);
    }
    let mut m = acc.result()?;
    stream_metrics(s, tr, &mut m);
    Ok(m)
}

/// RMS and largest of `n` non-negative values given by their squares (`(NaN, NaN)` for none).
fn rms_max(squares: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for d2 in squares {
        sum += d2;
        // A NaN distance makes the largest NaN too (f64::max would skip it).
        max = if d2.is_nan() { f64::NAN } else { max.max(d2) };
        n += 1;
    }
    if n == 0 {
        (f64::NAN, f64::NAN)
    } else {
        ((sum / n as f64).sqrt(), max.sqrt())
    }
}

/// Fills the estimation error's and the wind's metrics of `m` from the streams of `tr`.
///
/// `est_rms_error` = sqrt(Σ|p̂ᵢ − pᵢ|² / N) and `est_max_error` = maxᵢ |p̂ᵢ − pᵢ| over the N
/// samples of the estimate stream, p̂ᵢ its columns 0..3 at time tᵢ and pᵢ the true position of
/// the trajectory's row at tᵢ (the estimate's times are row times; one that is not, between
/// two rows, takes the position interpolated linearly between them). `wind_rms` =
/// sqrt(Σ|wᵢ|² / N) and `wind_max` = maxᵢ |wᵢ| over the wind stream's rows (the wind velocity
/// at each controller tick); a scenario whose wind is calm has no wind stream: 0 and 0. NaN
/// where the scenario has no estimator, or its flight no stream to measure.
pub fn stream_metrics(s: &Scenario, tr: &Trajectory, m: &mut Metrics) {
    if s.fidelity.estimator.is_some() {
        if let Some(e) = tr.stream("estimate").filter(|e| e.columns.len() >= 3) {
            let kind = s.kind();
            let mut i = 0;
            let n = tr.len();
            let d2 = (0..e.t.len()).map(|j| {
                let t = e.t[j];
                while i + 1 < n && tr.t[i + 1] <= t {
                    i += 1;
                }
                let p0 = position(kind, tr.row(i));
                let p = if tr.t[i] == t || i + 1 >= n {
                    p0
                } else {
                    let p1 = position(kind, tr.row(i + 1));
                    let a = (t - tr.t[i]) / (tr.t[i + 1] - tr.t[i]);
                    [0, 1, 2].map(|k| p0[k] + a * (p1[k] - p0[k]))
                };
                let est = e.row(j);
                (0..3).map(|k| (est[k] - p[k]).powi(2)).sum::<f64>()
            });
            (m.est_rms_error, m.est_max_error) = if n == 0 {
                (f64::NAN, f64::NAN)
            } else {
                rms_max(d2)
            };
        }
    }
    match tr.stream("wind") {
        Some(w) if w.columns.len() >= 3 => {
            (m.wind_rms, m.wind_max) =
                rms_max((0..w.t.len()).map(|j| w.row(j)[..3].iter().map(|v| v * v).sum::<f64>()));
        }
        _ if s.fidelity.wind.is_calm() => (m.wind_rms, m.wind_max) = (0.0, 0.0),
        _ => {}
    }
}

/// The estimation error's and the wind's metrics of a batched flight, accumulated from its
/// streams and rows as the batch emits them (a tick's estimate comes before its row): the
/// same sums in the same order as [`stream_metrics`] over the trajectory, so the same bits.
#[derive(Debug, Clone, Default)]
pub struct StreamAcc {
    /// The estimated position of the tick whose row is next.
    pending: Option<(f64, [f64; 3])>,
    est: (f64, f64, usize),
    wind: (f64, f64, usize),
}

fn add(acc: &mut (f64, f64, usize), d2: f64) {
    acc.0 += d2;
    acc.1 = if d2.is_nan() { f64::NAN } else { acc.1.max(d2) };
    acc.2 += 1;
}

fn finish((sum, max, n): (f64, f64, usize)) -> (f64, f64) {
    if n == 0 {
        (f64::NAN, f64::NAN)
    } else {
        ((sum / n as f64).sqrt(), max.sqrt())
    }
}

impl StreamAcc {
    /// A sample of the stream `name` at `t`.
    pub fn stream(&mut self, name: &str, t: f64, v: &[f64]) {
        match name {
            "estimate" => self.pending = Some((t, [v[0], v[1], v[2]])),
            "wind" => add(&mut self.wind, v[..3].iter().map(|v| v * v).sum::<f64>()),
            _ => {}
        }
    }

    /// The row at `t` with the true state `x` (3D).
    pub fn row(&mut self, t: f64, x: &[f64]) {
        if let Some((te, est)) = self.pending.take() {
            if te == t {
                let d2 = (0..3).map(|k| (est[k] - x[k]).powi(2)).sum::<f64>();
                add(&mut self.est, d2);
            }
        }
    }

    /// Fills the metrics of `m` for scenario `s`.
    pub fn fill(&self, s: &Scenario, m: &mut Metrics) {
        if s.fidelity.estimator.is_some() {
            (m.est_rms_error, m.est_max_error) = finish(self.est);
        }
        if s.fidelity.wind.is_calm() {
            (m.wind_rms, m.wind_max) = (0.0, 0.0);
        } else {
            (m.wind_rms, m.wind_max) = finish(self.wind);
        }
    }
}

/// The metrics of a flight, accumulated row by row (the rows of its trajectory, in time
/// order), so that batched flights need no trajectory.
#[derive(Debug, Clone)]
pub struct MetricsAcc<'a> {
    s: &'a Scenario,
    /// The reference closed-loop flights track (`None` open loop).
    reference: Option<Reference>,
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
    /// The scenario's model (asked once: `Scenario::kind` goes through the controller).
    kind: ModelKind,
    /// A command at or above this is at its upper limit (the motor speed for 3D, the thrust
    /// for 1D and 2D), at or below `sat_lo` at its lower one.
    sat_hi: f64,
    sat_lo: f64,
}

impl<'a> MetricsAcc<'a> {
    /// No rows yet, for a flight of scenario `s`.
    pub fn new(s: &'a Scenario) -> Self {
        MetricsAcc {
            s,
            reference: s.plan.closed_loop().then(|| s.plan.reference()),
            rows: 0,
            first_t: 0.0,
            last: (0.0, None, false),
            sum: 0.0,
            settle: 0.0,
            tilt: 0.0,
            lowest_cos: 1.0,
            sat: 0.0,
            finite: true,
            kind: s.kind(),
            sat_hi: match s.kind() {
                ModelKind::Quad3d => s.vehicle.omega_max * (1.0 - 1e-12),
                ModelKind::Quad1d => {
                    4.0 * s.vehicle.motor_thrust(s.vehicle.omega_max) * (1.0 - 1e-12)
                }
                ModelKind::Quad2d => s.vehicle.motor_thrust(s.vehicle.omega_max) * (1.0 - 1e-12),
            },
            sat_lo: match s.kind() {
                ModelKind::Quad3d => s.vehicle.omega_min,
                _ => 0.0,
            },
        }
    }

    /// Adds the row at time `t`: state `x`, recorded inputs `u` (empty open loop).
    pub fn push(&mut self, t: f64, x: &[f64], u: &[f64]) {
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
        let kind = self.kind;
        let p = position(kind, x);
        // The squared distance (its root is taken once, for the final error).
        let d2 = self.reference.as_ref().map(|r| {
            let r = r.at(t).pos;
            // 1D and 2D compare only the coordinates they have.
            match kind {
                ModelKind::Quad1d => (p[2] - r[2]).powi(2),
                ModelKind::Quad2d => (p[1] - r[1]).powi(2) + (p[2] - r[2]).powi(2),
                ModelKind::Quad3d => (0..3).map(|k| (p[k] - r[k]).powi(2)).sum(),
            }
        });
        if d2.is_some_and(|d2| d2 > 0.05 * 0.05) {
            self.settle = t;
        }
        match kind {
            ModelKind::Quad1d => {}
            ModelKind::Quad2d => self.tilt = self.tilt.max(x[2].abs().to_degrees()),
            // The tilt is acos of the body z axis' vertical component, which falls as the
            // tilt grows: keep the lowest (one acos per flight, not per row).
            ModelKind::Quad3d => {
                let c = rotation(&quaternion(x))[2][2].clamp(-1.0, 1.0);
                self.lowest_cos = self.lowest_cos.min(c);
            }
        }
        let (lo, hi) = (self.sat_lo, self.sat_hi);
        let limit = !u.is_empty()
            && match kind {
                // The commanded motor speeds, recorded first (the Crazyflie PID records more).
                ModelKind::Quad3d => u.iter().take(4).any(|w| *w >= hi || *w <= lo),
                // The collective thrust.
                ModelKind::Quad1d => u[0] >= hi || u[0] <= lo,
                // The per-motor thrusts.
                ModelKind::Quad2d => u.iter().any(|f| *f >= hi || *f <= lo),
            };
        self.last = (t, d2, limit);
        self.rows += 1;
    }

    /// The metrics of the rows pushed ([`Metrics::failed`] where [`MetricsAcc::result`] says
    /// why there are none).
    #[cfg(test)]
    pub fn finish(&self) -> Metrics {
        self.result().unwrap_or_else(|_| Metrics::failed())
    }

    /// The metrics of the rows pushed, or why there are none: no rows, or a non-finite state.
    pub fn result(&self) -> Result<Metrics, &'static str> {
        let s = self.s;
        let nan = f64::NAN;
        if self.rows == 0 {
            return Err("the flight recorded no rows");
        }
        if !self.finite {
            return Err("a state turned non-finite during the flight");
        }
        let closed = s.plan.closed_loop();
        let duration = self.last.0 - self.first_t;
        let tilt = match s.kind() {
            ModelKind::Quad3d => self.lowest_cos.acos().to_degrees(),
            _ => self.tilt,
        };
        Ok(Metrics {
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
            est_rms_error: nan,
            est_max_error: nan,
            wind_rms: nan,
            wind_max: nan,
            crashed: tilt > 90.0,
        })
    }
}

/// The metrics of closed-loop 3D flights flown side by side ([`simulate_3d_batch_rows`]),
/// accumulated in SIMD lanes as the batch hands over a group's rows: lane by lane the very
/// operations of [`MetricsAcc::push`] in its order (so the same bits), without copying each
/// lane's row out of the lanes. The per-flight sums live in arrays with one entry per flight
/// (padded to whole groups), loaded and stored a group at a time.
///
/// [`simulate_3d_batch_rows`]: quadsim::sim::batch::simulate_3d_batch_rows
pub struct LaneMetrics<'a> {
    /// One accumulator per flight, which [`LaneMetrics::finish`] fills from the lanes.
    accs: Vec<MetricsAcc<'a>>,
    /// The flights share their reference (each accumulator's): evaluated once per row.
    shared: bool,
    // Per flight (padded), as in `MetricsAcc`: Σ d²·Δt, the settling time, the lowest
    // body-z vertical component, the saturated time, the last row's d² and whether its
    // command was at a limit (1 or 0), and Σ v·0 over every state value (NaN once one is not
    // finite).
    sum: Vec<f64>,
    settle: Vec<f64>,
    lowest_cos: Vec<f64>,
    sat: Vec<f64>,
    d2: Vec<f64>,
    limit: Vec<f64>,
    zero: Vec<f64>,
    /// Per flight: rows pushed, the first and the last row's time (shared by a group).
    times: Vec<(usize, f64, f64)>,
    /// The group being flown: its first flight, rows so far, first and last row times.
    group: (usize, usize, f64, f64),
    sat_hi: f64,
    sat_lo: f64,
}

/// The lanes `first..first + N` of `v`.
#[inline(always)]
fn load<const N: usize>(v: &[f64], first: usize) -> Lanes<N> {
    let mut r = [0.0; N];
    r.copy_from_slice(&v[first..first + N]);
    Lanes(r)
}

/// Stores `x` into the lanes `first..first + N` of `v`.
#[inline(always)]
fn store<const N: usize>(v: &mut [f64], first: usize, x: Lanes<N>) {
    v[first..first + N].copy_from_slice(&x.0);
}

impl<'a> LaneMetrics<'a> {
    /// Accumulators for the flights of `scenarios` (closed-loop 3D ones, one per flight, in
    /// the batch's order); `None` when one is not (the rows then go to [`MetricsAcc::push`]).
    pub fn new(scenarios: &[&'a Scenario]) -> Option<Self> {
        let accs: Vec<MetricsAcc> = scenarios.iter().map(|s| MetricsAcc::new(s)).collect();
        let first = accs.first()?;
        if accs
            .iter()
            .any(|a| a.kind != ModelKind::Quad3d || a.reference.is_none())
        {
            return None;
        }
        let shared = accs.iter().all(|a| a.reference == first.reference);
        let (sat_hi, sat_lo) = (first.sat_hi, first.sat_lo);
        if accs
            .iter()
            .any(|a| a.sat_hi != sat_hi || a.sat_lo != sat_lo)
        {
            return None;
        }
        // Whole groups of up to 8 lanes (the most the batch uses); `rows` grows them if a
        // wider group ever comes.
        let n = accs.len().next_multiple_of(8);
        Some(LaneMetrics {
            shared,
            sum: vec![0.0; n],
            settle: vec![0.0; n],
            lowest_cos: vec![1.0; n],
            sat: vec![0.0; n],
            d2: vec![0.0; n],
            limit: vec![0.0; n],
            zero: vec![0.0; n],
            times: vec![(0, 0.0, 0.0); n],
            group: (0, 0, 0.0, 0.0),
            sat_hi,
            sat_lo,
            accs,
        })
    }

    /// Records the finished group's row count and times with its flights.
    fn close_group(&mut self, lanes: usize) {
        let (first, rows, t0, t1) = self.group;
        let end = (first + lanes).min(self.times.len());
        for v in &mut self.times[first..end] {
            *v = (rows, t0, t1);
        }
    }

    /// Each flight's accumulator, its sums taken from the lanes.
    pub fn finish(mut self) -> Vec<MetricsAcc<'a>> {
        self.close_group(self.times.len());
        for (i, a) in self.accs.iter_mut().enumerate() {
            let (rows, first_t, last_t) = self.times[i];
            a.rows = rows;
            a.first_t = first_t;
            a.last = (last_t, Some(self.d2[i]), self.limit[i] != 0.0);
            a.sum = self.sum[i];
            a.settle = self.settle[i];
            a.lowest_cos = self.lowest_cos[i];
            a.sat = self.sat[i];
            a.finite = !self.zero[i].is_nan();
        }
        self.accs
    }
}

impl LaneRows for LaneMetrics<'_> {
    #[inline(always)]
    fn rows<const N: usize, const D: usize>(
        &mut self,
        first: usize,
        _live: &[bool; N],
        t: f64,
        x: &[Lanes<N>; D],
        u: &[Lanes<N>; 4],
    ) {
        // Lanes that are not live hold numbers nobody reads: past the last flight (padding),
        // or a flight that failed (reported as failed whatever its sums).
        if first + N > self.sum.len() {
            let n = first + N;
            for v in [
                &mut self.sum,
                &mut self.settle,
                &mut self.sat,
                &mut self.d2,
                &mut self.limit,
                &mut self.zero,
            ] {
                v.resize(n, 0.0);
            }
            self.lowest_cos.resize(n, 1.0);
            self.times.resize(n, (0, 0.0, 0.0));
        }
        if first != self.group.0 || self.group.1 == 0 {
            if self.group.1 > 0 {
                self.close_group(N);
            }
            self.group = (first, 0, t, t);
        }
        // v·0 is ±0 for a finite v and NaN otherwise.
        let mut zero = load::<N>(&self.zero, first);
        for v in x {
            zero = zero + *v * 0.0;
        }
        store(&mut self.zero, first, zero);
        if self.group.1 > 0 {
            // The previous row holds until this one.
            let dt = t - self.group.3;
            let d0 = load::<N>(&self.d2, first);
            let sum = load::<N>(&self.sum, first) + d0 * dt;
            store(&mut self.sum, first, sum);
            let sat = load::<N>(&self.sat, first);
            let limit0 = load::<N>(&self.limit, first).gt(Lanes::splat(0.0));
            store(&mut self.sat, first, Real::select(limit0, sat + dt, sat));
        }
        // The squared distance to the reference (the same sum as `push`'s: a square is never
        // −0, so its leading zero changes no bit).
        // (No lane arithmetic in closures here: a closure would be compiled without the batch
        // kernel's target features; `at` below only evaluates a reference, in scalars.)
        let mut r = [Lanes::<N>::splat(0.0); 3];
        // (`new` admits closed-loop flights only: every accumulator has a reference.)
        let at = |i: usize| {
            self.accs[i]
                .reference
                .as_ref()
                .map_or([0.0; 3], |r| r.at(t).pos)
        };
        if self.shared {
            let pos = at(0);
            for k in 0..3 {
                r[k] = Lanes::splat(pos[k]);
            }
        } else {
            let last = self.accs.len() - 1;
            for l in 0..N {
                let pos = at((first + l).min(last));
                for k in 0..3 {
                    r[k].0[l] = pos[k];
                }
            }
        }
        let (e0, e1, e2) = (x[0] - r[0], x[1] - r[1], x[2] - r[2]);
        let d2 = e0 * e0 + e1 * e1 + e2 * e2;
        store(&mut self.d2, first, d2);
        let settle = load::<N>(&self.settle, first);
        store(
            &mut self.settle,
            first,
            Real::select(d2.gt(Lanes::splat(0.05 * 0.05)), Lanes::splat(t), settle),
        );
        // The body z axis' vertical component, clamped to [−1, 1] as f64::clamp does (a NaN
        // stays NaN, and f64::min below keeps the lowest so far over it).
        let c = rotation(&quaternion(&x[..]))[2][2];
        let (one, minus_one) = (Lanes::<N>::splat(1.0), Lanes::<N>::splat(-1.0));
        let c = Real::select(minus_one.gt(c), minus_one, c);
        let c = Real::select(c.gt(one), one, c);
        let lowest = load::<N>(&self.lowest_cos, first);
        store(
            &mut self.lowest_cos,
            first,
            Real::select(lowest.gt(c), c, lowest),
        );
        // A command at a limit: any of the four motor speeds at or beyond one.
        let (hi, lo) = (
            Lanes::<N>::splat(self.sat_hi),
            Lanes::<N>::splat(self.sat_lo),
        );
        let mut at = [0u64; N];
        for w in u {
            let (a, b) = (hi.le(*w), w.le(lo));
            for (l, m) in at.iter_mut().enumerate() {
                *m |= a.0[l] | b.0[l];
            }
        }
        let limit = Real::select(LaneMask(at), one, Lanes::splat(0.0));
        store(&mut self.limit, first, limit);
        self.group.1 += 1;
        self.group.3 = t;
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
            est_rms_error: f64::NAN,
            est_max_error: f64::NAN,
            wind_rms: f64::NAN,
            wind_max: f64::NAN,
            crashed: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_is_the_time_a_command_spends_at_a_motor_limit_in_1d_and_2d() {
        // The 1D input is the collective thrust (four motors), the 2D one the thrust per
        // motor: at the top limit at k_f·ω_max² (four times that in 1D), at the bottom at 0.
        for (kind, n, controller) in [("1d", 1, "altitude"), ("2d", 2, "planar")] {
            let text = format!(
                "[model]\nkind = \"{kind}\"\n[solver]\nmethod = \"rk4\"\ndt = 0.01\n\
                 [controller]\nkind = \"{controller}\"\n[mission]\n\
                 waypoints = [{{ position = [0.0, 0.0, 1.0], hold = 3.0 }}]\n"
            );
            let s = quadsim::scenario::parse(&text, std::path::Path::new("m.toml")).unwrap();
            let v = &s.vehicle;
            let top = v.k_f * v.omega_max * v.omega_max * if n == 1 { 4.0 } else { 1.0 };
            let x = vec![0.0; 6];
            let mut acc = MetricsAcc::new(&s);
            // At the top for 0.5 s, between the limits for 1 s, at zero (the bottom) for 0.25 s,
            // then between them for 0.75 s: 0.75 s at a limit. Just below the top is not at it.
            acc.push(0.0, &x, &vec![top; n]);
            acc.push(0.5, &x, &vec![0.999 * top; n]);
            acc.push(1.5, &x, &vec![0.0; n]);
            acc.push(1.75, &x, &vec![0.5 * top; n]);
            acc.push(2.5, &x, &vec![0.5 * top; n]);
            let m = acc.finish();
            assert_eq!(m.saturation_time, 0.75, "{kind}: {m:?}");
        }
    }

    #[test]
    fn metrics_in_lanes_are_bitwise_those_row_by_row() {
        // Five closed-loop 3D flights (one group of four lanes and one of a single flight and
        // three padding lanes) with different references, so that each lane evaluates its own;
        // rows that cross the settling radius, the motor limits and tilt, one flight whose state
        // turns infinite. Every metric, bit for bit, as `MetricsAcc::push` gives it.
        let scenario = |z: f64| {
            let text = format!(
                "[model]\nkind = \"3d\"\n[solver]\nmethod = \"rk4\"\ndt = 0.01\n\
                 [controller]\nkind = \"geometric\"\n[mission]\n\
                 waypoints = [{{ position = [0.0, 0.0, {z}], hold = 0.4 }}, \
                 {{ position = [0.5, -0.25, 1.5], hold = 1.0 }}]\n"
            );
            quadsim::scenario::parse(&text, std::path::Path::new("m.toml")).unwrap()
        };
        let ss: Vec<Scenario> = (0..5).map(|i| scenario(1.0 + 0.1 * i as f64)).collect();
        let refs: Vec<&Scenario> = ss.iter().collect();
        let v = &ss[0].vehicle;
        let (lo, hi) = (v.omega_min, v.omega_max);
        let state = |i: usize, k: usize| -> [f64; 17] {
            let (a, b) = (i as f64, k as f64);
            let mut x = [0.0; 17];
            x[0] = 0.03 * (a + 1.0) * (0.7 * b).sin();
            x[1] = -0.02 * (0.3 * b + a).cos();
            x[2] = 1.0 + 0.1 * a - 0.2 * (0.5 * b).sin();
            x[3] = 0.1 * b;
            let roll = 0.2 * (a - 2.0) * (0.9 * b).cos();
            x[6] = (roll / 2.0).cos();
            x[7] = (roll / 2.0).sin();
            x[9] = 0.01 * a;
            x[16] = 2000.0 + a;
            if i == 3 && k == 6 {
                x[12] = f64::INFINITY;
            }
            x
        };
        let cmd = |i: usize, k: usize| -> [f64; 4] {
            match (i + k) % 4 {
                0 => [hi, 1500.0, 1500.0, 1500.0],
                1 => [1500.0, 1500.0, lo, 1500.0],
                _ => [1500.0 + i as f64, 1600.0, 1700.0, 1800.0 - k as f64],
            }
        };
        let times: Vec<f64> = (0..12).map(|k| 0.13 * k as f64).collect();
        let mut lanes = LaneMetrics::new(&refs).expect("closed-loop 3D flights");
        for first in [0, 4] {
            for (k, &t) in times.iter().enumerate() {
                let x: [Lanes<4>; 17] =
                    std::array::from_fn(|j| Lanes::from_fn(|l| state((first + l).min(4), k)[j]));
                let u: [Lanes<4>; 4] =
                    std::array::from_fn(|j| Lanes::from_fn(|l| cmd((first + l).min(4), k)[j]));
                let live = std::array::from_fn(|l| first + l < 5);
                lanes.rows(first, &live, t, &x, &u);
            }
        }
        let got = lanes.finish();
        let bits = |m: &Result<Metrics, &str>| match m {
            Ok(m) => Ok([
                m.final_error,
                m.rms_error,
                m.max_tilt_deg,
                m.saturation_time,
                m.settling_time,
            ]
            .map(f64::to_bits)),
            Err(e) => Err(e.to_string()),
        };
        for (i, s) in ss.iter().enumerate() {
            let mut one = MetricsAcc::new(s);
            for (k, &t) in times.iter().enumerate() {
                one.push(t, &state(i, k), &cmd(i, k));
            }
            assert_eq!(bits(&got[i].result()), bits(&one.result()), "flight {i}");
        }
        // The flights differ, and the infinite state is a failure.
        assert_ne!(bits(&got[0].result()), bits(&got[1].result()));
        assert!(got[3].result().is_err());
        let m = got[1].result().unwrap();
        assert!(m.saturation_time > 0.0 && m.settling_time > 0.0 && m.max_tilt_deg > 1.0);
    }

    #[test]
    fn metrics_follow_their_definitions_and_a_non_finite_row_is_a_crash() {
        let text = "[model]\nkind = \"3d\"\n[solver]\nmethod = \"rk4\"\ndt = 0.01\n\
                    [controller]\nkind = \"geometric\"\n[mission]\n\
                    waypoints = [{ position = [0.0, 0.0, 1.0], hold = 2.0 }]\n";
        let s = quadsim::scenario::parse(text, std::path::Path::new("m.toml")).unwrap();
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
        assert_eq!(
            bad.result(),
            Err("a state turned non-finite during the flight")
        );
        assert_eq!(
            MetricsAcc::new(&s).result(),
            Err("the flight recorded no rows")
        );
    }
}

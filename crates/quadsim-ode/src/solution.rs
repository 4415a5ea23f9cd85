//! The result of a solver run: output times and states (row by row), statistics, located events,
//! warnings, and (for `ode45`) the dense output that evaluates the solution anywhere.

use crate::dense::DenseOutput;
use crate::events::Event;
use crate::OdeError;

/// Work counters of a solver run, as MATLAB's `odeset('Stats','on')` reports them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub successful_steps: usize,
    /// Rejected step attempts.
    pub failed_attempts: usize,
    /// Calls of the right-hand side.
    pub function_evaluations: usize,
}

/// Something the solver changed or noticed without failing, as MATLAB prints warnings.
#[derive(Debug, Clone, PartialEq)]
pub enum Warning {
    /// `RelTol` was below `100·eps` and was raised to it.
    RelTolRaised {
        /// The value asked for.
        requested: f64,
        /// The value used.
        used: f64,
    },
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Warning::RelTolRaised { requested, used } => write!(
                f,
                "RelTol {requested:e} is too small; using {used:e} (100·eps)"
            ),
        }
    }
}

/// Output of a solver: rows of `(t, y)`, plus statistics, events and optional dense output.
///
/// States are stored row-major in one buffer: row `i` is `y(i)`, of length `dim()`.
#[derive(Debug, Clone)]
pub struct Solution {
    pub(crate) t: Vec<f64>,
    pub(crate) y: Vec<f64>,
    pub(crate) dim: usize,
    pub(crate) stats: Stats,
    pub(crate) events: Vec<Event>,
    pub(crate) warnings: Vec<Warning>,
    pub(crate) dense: Option<DenseOutput>,
}

impl Solution {
    pub(crate) fn with_capacity(dim: usize, rows: usize) -> Self {
        Solution {
            t: Vec::with_capacity(rows),
            y: Vec::with_capacity(rows * dim),
            dim,
            stats: Stats::default(),
            events: Vec::new(),
            warnings: Vec::new(),
            dense: None,
        }
    }

    /// Like `with_capacity`, but reports an output too large to allocate instead of aborting.
    pub(crate) fn try_with_capacity(dim: usize, rows: usize) -> Result<Self, OdeError> {
        let mut s = Solution::with_capacity(dim, 0);
        let values = rows
            .checked_mul(dim)
            .ok_or(OdeError::OutputTooLarge { rows })?;
        s.t.try_reserve_exact(rows)
            .and_then(|_| s.y.try_reserve_exact(values))
            .map_err(|_| OdeError::OutputTooLarge { rows })?;
        Ok(s)
    }

    #[inline]
    pub(crate) fn push(&mut self, t: f64, y: &[f64]) {
        self.t.push(t);
        self.y.extend_from_slice(y);
    }

    /// Output times, one per row.
    pub fn t(&self) -> &[f64] {
        &self.t
    }

    /// The state at output row `i`. Panics if `i >= len()`, like slice indexing.
    pub fn y(&self, i: usize) -> &[f64] {
        &self.y[i * self.dim..(i + 1) * self.dim]
    }

    /// All states, row-major (`len() × dim()`).
    pub fn y_flat(&self) -> &[f64] {
        &self.y
    }

    /// Takes the output rows out of the solution, `(t, y)` with `y` row-major as in
    /// [`Solution::y_flat`], without copying them; afterwards the solution has no rows, but keeps
    /// its statistics, events, warnings and dense output.
    pub fn take_rows(&mut self) -> (Vec<f64>, Vec<f64>) {
        (std::mem::take(&mut self.t), std::mem::take(&mut self.y))
    }

    /// Iterates over the state rows.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.y.chunks_exact(self.dim)
    }

    /// Component `j` of every row, as a column.
    pub fn component(&self, j: usize) -> Vec<f64> {
        self.rows().map(|r| r[j]).collect()
    }

    /// The state dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of output rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no output rows (never the case for a successful run).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Last output time and state.
    pub fn last(&self) -> Option<(f64, &[f64])> {
        let n = self.len();
        (n > 0).then(|| (self.t[n - 1], self.y(n - 1)))
    }

    /// Work counters.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Located events, in the order they happened.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Warnings raised during the run (for example a raised `RelTol`).
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// The dense output, if this solution keeps one (`ode45` with `dense: true`).
    pub fn dense(&self) -> Option<&DenseOutput> {
        self.dense.as_ref()
    }

    /// Evaluates the solution at any `t` in the integrated interval (MATLAB's `deval`).
    pub fn eval(&self, t: f64) -> Result<Vec<f64>, OdeError> {
        let mut out = vec![0.0; self.dim];
        self.eval_into(t, &mut out)?;
        Ok(out)
    }

    /// Like [`Solution::eval`], writing into `out` (length `dim()`) without allocating.
    pub fn eval_into(&self, t: f64, out: &mut [f64]) -> Result<(), OdeError> {
        match &self.dense {
            Some(d) => d.eval_into(t, out),
            None => Err(OdeError::NoDenseOutput),
        }
    }
}

//! The solvers' error type. Every bad input and every numerical breakdown the solvers can meet
//! is one of these variants, with the values a user needs to find the cause; no solver panics.
//!
//! `Display` and `std::error::Error` are written by hand because this crate depends on `std`
//! only (docs/ARCHITECTURE.md); the messages are single lines meant to be shown to users as they are.

use std::fmt;

/// Why a solver refused its input or stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum OdeError {
    /// The time span has fewer than two values.
    TspanTooShort {
        /// Number of values given.
        len: usize,
    },
    /// A time-span value is NaN or infinite.
    TspanNotFinite {
        /// Position of the offending value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The time span is not strictly increasing or strictly decreasing.
    TspanNotMonotone {
        /// Position of the first value that breaks the order.
        index: usize,
    },
    /// The initial state is empty.
    EmptyState,
    /// A component of the initial state is NaN or infinite.
    NonFiniteInitialState {
        /// Component index.
        component: usize,
        /// The value.
        value: f64,
    },
    /// The right-hand side returned NaN or infinity.
    NonFiniteDerivative {
        /// Time of the evaluation.
        t: f64,
        /// Component index.
        component: usize,
        /// The value returned.
        value: f64,
    },
    /// An event function returned NaN or infinity.
    NonFiniteEvent {
        /// Time of the evaluation.
        t: f64,
        /// Event index.
        index: usize,
    },
    /// An option has an invalid value.
    InvalidOption {
        /// Option name (MATLAB's spelling, e.g. `RelTol`).
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// A per-component option has the wrong length.
    DimensionMismatch {
        /// What has the wrong length.
        what: &'static str,
        /// Expected length (the state dimension).
        expected: usize,
        /// Actual length.
        found: usize,
    },
    /// A fixed-step solver was asked for zero steps.
    ZeroSteps,
    /// The step size fell below the minimum `16·eps(t)`; the problem is probably singular or
    /// extremely stiff near `t`.
    StepSizeTooSmall {
        /// Time at which the integrator gave up.
        t: f64,
        /// The step size it needed.
        h: f64,
    },
    /// The integration took more steps than `Ode45Options::max_steps` allows.
    TooManySteps {
        /// The limit.
        limit: usize,
        /// Time reached.
        t: f64,
    },
    /// The requested output (rows × state dimension) cannot be allocated.
    OutputTooLarge {
        /// Rows asked for.
        rows: usize,
    },
    /// Dense output was asked of a solution that does not keep it.
    NoDenseOutput,
    /// Dense output was asked outside the integrated interval.
    OutOfRange {
        /// Requested time.
        t: f64,
        /// Start of the interval.
        t0: f64,
        /// End of the interval.
        tf: f64,
    },
}

impl fmt::Display for OdeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OdeError::TspanTooShort { len } => write!(
                f,
                "time span needs at least two values (start and end), got {len}"
            ),
            OdeError::TspanNotFinite { index, value } => {
                write!(f, "time span value {index} is not finite ({value})")
            }
            OdeError::TspanNotMonotone { index } => write!(
                f,
                "time span must be strictly increasing or strictly decreasing; value {index} breaks the order"
            ),
            OdeError::EmptyState => write!(f, "initial state is empty"),
            OdeError::NonFiniteInitialState { component, value } => write!(
                f,
                "initial state component {component} is not finite ({value})"
            ),
            OdeError::NonFiniteDerivative { t, component, value } => write!(
                f,
                "derivative component {component} is not finite ({value}) at t = {t}"
            ),
            OdeError::NonFiniteEvent { t, index } => {
                write!(f, "event function {index} is not finite at t = {t}")
            }
            OdeError::InvalidOption { name, reason } => write!(f, "invalid {name}: {reason}"),
            OdeError::DimensionMismatch {
                what,
                expected,
                found,
            } => write!(
                f,
                "{what} has {found} components, but the state has {expected}"
            ),
            OdeError::ZeroSteps => write!(f, "the number of steps must be at least 1"),
            OdeError::StepSizeTooSmall { t, h } => write!(
                f,
                "unable to meet integration tolerances without reducing the step size below the smallest value allowed ({h:e}) at t = {t}"
            ),
            OdeError::TooManySteps { limit, t } => {
                write!(f, "more than {limit} steps needed; stopped at t = {t}")
            }
            OdeError::OutputTooLarge { rows } => write!(
                f,
                "the output of {rows} rows is too large to hold in memory (use fewer steps)"
            ),
            OdeError::NoDenseOutput => {
                write!(f, "this solution keeps no dense output (enable it in the options)")
            }
            OdeError::OutOfRange { t, t0, tf } => write!(
                f,
                "t = {t} lies outside the integrated interval [{t0}, {tf}]"
            ),
        }
    }
}

impl std::error::Error for OdeError {}

//! What a flight has beyond its model and controller: a wind ([`Disturbance`]), sensors
//! ([`Sensor`]) and an estimator ([`Estimator`]), and whether the controller flies on the true
//! state or on the estimate ([`Feedback`]). They plug into [`fly_with`](super::fly_with) the way
//! a controller does; [`Extras::none`] is the ideal flight (still air, the controller reads the
//! true state) that [`fly`](super::fly) flies.
//!
//! At each tick of the controller's fixed rate, in this order:
//!
//! 1. the wind is sampled at the tick's time and the vehicle's position and held through the
//!    tick (the model feels it through [`crate::model::Dynamics::deriv_wind`]);
//! 2. each sensor due at this tick (a sensor at rate r samples every (controller rate / r)-th
//!    tick, counted from the flight's first) measures the true state, with the acceleration the
//!    model's derivative gives at the tick under the command held until it (the previous
//!    tick's; at the first tick, the first command computed from the initial state) and the
//!    wind; the IMU's samples go first;
//! 3. the estimator is propagated by each IMU sample and corrected by every other
//!    measurement;
//! 4. the controller computes its command from the true state or, with
//!    [`Feedback::Estimate`], from the estimate (position, velocity, attitude and body rates
//!    replaced; motor speeds, where they are states, stay the true ones);
//! 5. the plant is integrated over the tick under the command and the wind.
//!
//! Rows record the true state; the wind, each sensor's delivered measurements and the estimate
//! are recorded as their own streams ([`crate::trajectory::Stream`]) with their own times.

use crate::estimate::Estimator;
use crate::model::Column;
use crate::sensors::Sensor;
use crate::wind::Disturbance;

/// What the controller reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Feedback {
    /// The true state (the simulator's).
    #[default]
    Truth,
    /// The estimator's estimate.
    Estimate,
}

impl Feedback {
    /// Its name in scenario files: "truth" or "estimate".
    pub fn key(self) -> &'static str {
        match self {
            Feedback::Truth => "truth",
            Feedback::Estimate => "estimate",
        }
    }
}

/// The stateful parts of one flight beyond its model and controller. Each flight needs its own
/// (a wind and a sensor carry their random state): build them afresh for every flight.
#[derive(Default)]
pub struct Extras {
    /// The wind; `None`: still air.
    pub wind: Option<Box<dyn Disturbance + Send>>,
    /// The sensors.
    pub sensors: Vec<Box<dyn Sensor + Send>>,
    /// The estimator (it needs an IMU).
    pub estimator: Option<Box<dyn Estimator + Send>>,
    /// What the controller reads.
    pub feedback: Feedback,
    /// Gravity [m/s²], for the accelerometer's specific force (the model's g).
    pub g: f64,
}

impl std::fmt::Debug for Extras {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Extras")
            .field("wind", &self.wind.is_some())
            .field(
                "sensors",
                &self.sensors.iter().map(|s| s.name()).collect::<Vec<_>>(),
            )
            .field("estimator", &self.estimator.as_ref().map(|e| e.name()))
            .field("feedback", &self.feedback)
            .field("g", &self.g)
            .finish()
    }
}

impl Extras {
    /// Nothing beyond the ideal flight.
    pub fn none() -> Extras {
        Extras::default()
    }

    /// Whether there is nothing beyond the ideal flight.
    pub fn is_none(&self) -> bool {
        self.wind.is_none()
            && self.sensors.is_empty()
            && self.estimator.is_none()
            && self.feedback == Feedback::Truth
    }
}

/// The wind's stream: its velocity at each tick.
pub const WIND_COLUMNS: [Column; 3] = [
    Column::new("wind_x", "Wind x", "m/s"),
    Column::new("wind_y", "Wind y", "m/s"),
    Column::new("wind_z", "Wind z", "m/s"),
];

/// The estimate's stream: position, velocity, attitude and body rates at each tick.
pub const ESTIMATE_COLUMNS: [Column; 13] = [
    Column::new("x_est", "Estimated position x", "m"),
    Column::new("y_est", "Estimated position y", "m"),
    Column::new("z_est", "Estimated height z", "m"),
    Column::new("vx_est", "Estimated velocity vx", "m/s"),
    Column::new("vy_est", "Estimated velocity vy", "m/s"),
    Column::new("vz_est", "Estimated velocity vz", "m/s"),
    Column::new("qw_est", "Estimated quaternion qw", "1"),
    Column::new("qx_est", "Estimated quaternion qx", "1"),
    Column::new("qy_est", "Estimated quaternion qy", "1"),
    Column::new("qz_est", "Estimated quaternion qz", "1"),
    Column::new("p_est", "Estimated roll rate p", "rad/s"),
    Column::new("q_est", "Estimated pitch rate q", "rad/s"),
    Column::new("r_est", "Estimated yaw rate r", "rad/s"),
];

/// The normalised estimation error squared, for an estimator with a covariance.
pub const NEES_COLUMN: Column = Column::new("nees", "NEES", "1");

/// Step 2 and 3 of a tick, shared by [`fly_with`](super::fly_with) and the SIMD batch: the
/// sensors of `extras` due at tick `tick` (the i-th every `every[i]` ticks) measure `truth`,
/// the IMU's samples first, then the others in the order given; each delivered measurement
/// goes to `record(i, name, &measurement)` and to the estimator (an IMU sample propagates it over
/// the time since the previous one, `last_imu`; any other corrects it).
pub(crate) fn measure_due(
    extras: &mut Extras,
    every: &[u64],
    tick: u64,
    truth: &crate::sensors::Truth<'_>,
    last_imu: &mut Option<f64>,
    mut record: impl FnMut(usize, &'static str, &crate::sensors::Measurement),
) {
    use crate::sensors::Measurement;
    let t = truth.t;
    for pass in [true, false] {
        for (i, sensor) in extras.sensors.iter_mut().enumerate() {
            if !tick.is_multiple_of(every[i]) || (sensor.name() == "imu") != pass {
                continue;
            }
            let Some(m) = sensor.measure(truth) else {
                continue;
            };
            record(i, sensor.name(), &m);
            if let Some(e) = extras.estimator.as_mut() {
                match m {
                    Measurement::Imu { accel, gyro } => {
                        let dt = last_imu.map_or(0.0, |t0| t - t0);
                        *last_imu = Some(t);
                        e.predict(t, dt, accel, gyro);
                    }
                    m => e.correct(t, &m),
                }
            }
        }
    }
}

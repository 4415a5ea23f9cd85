//! Flight modes and schedules: what the motors are asked to do, and when.
//!
//! The lab's modes are open loop and defined by the net vertical force ("ECE 8 Lab 3:
//! Introduction to Quadcopters (Part 1)"; `docs/spec/lab.md`): ascend (thrust above the weight),
//! hover (thrust equal to the weight), descend (thrust below it), each as a multiple of the
//! weight m·g. A custom mode sets a total thrust, per-motor thrusts or per-motor speeds
//! directly. A [`Schedule`] is a list of timed segments flown one after the other; its
//! [`Schedule::reference`] gives the flight loop its segment times.

use std::fmt;

use super::Reference;
use crate::model::{Thrusts, Vehicle};

/// Total thrust of each lab mode as a multiple of the weight m·g.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustRatios {
    /// Ascend: more than 1 (default 1.2).
    pub ascend: f64,
    /// Hover: 1 by definition (default 1.0; overridable to study a trim error).
    pub hover: f64,
    /// Descend: from 0 up to, not including, 1 (default 0.8).
    pub descend: f64,
}

impl Default for ThrustRatios {
    fn default() -> Self {
        ThrustRatios {
            ascend: 1.2,
            hover: 1.0,
            descend: 0.8,
        }
    }
}

/// A problem with a mission definition.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    /// A thrust ratio outside its mode's range.
    #[error(
        "{mode} thrust ratio must be {range}, got {}",
        crate::display::num(value)
    )]
    Ratio {
        /// The mode.
        mode: &'static str,
        /// The allowed range, in words.
        range: &'static str,
        /// The value given.
        value: f64,
    },
    /// A segment duration that is not a positive finite number.
    #[error(
        "segment {index}: duration must be a positive finite number of seconds, got {}",
        crate::display::num(value)
    )]
    Duration {
        /// Segment index (from 1).
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A custom thrust or speed that is negative or not finite.
    #[error(
        "segment {index}: {what} must be non-negative and finite, got {}",
        crate::display::num(value)
    )]
    Input {
        /// Segment index (from 1).
        index: usize,
        /// What is wrong.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A waypoint's position or yaw that is not a finite number.
    #[error(
        "setpoint {index}: position and yaw must be finite numbers, got {}",
        crate::display::num(value)
    )]
    Setpoint {
        /// Waypoint index (from 1).
        index: usize,
        /// The value given.
        value: f64,
    },
    /// No segment at all.
    #[error("a schedule needs at least one segment")]
    Empty,
}

impl ThrustRatios {
    /// Checks each ratio against its mode's definition.
    pub fn validate(&self) -> Result<(), MissionError> {
        let check = |mode, range, value: f64, ok: bool| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(MissionError::Ratio { mode, range, value })
            }
        };
        check("ascend", "greater than 1", self.ascend, self.ascend > 1.0)?;
        check("hover", "positive", self.hover, self.hover > 0.0)?;
        check(
            "descend",
            "at least 0 and less than 1",
            self.descend,
            (0.0..1.0).contains(&self.descend),
        )
    }
}

/// What the motors do during a segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FlightMode {
    /// Total thrust `ratios.ascend`·m·g, equal on all motors.
    Ascend,
    /// Total thrust `ratios.hover`·m·g, equal on all motors.
    Hover,
    /// Total thrust `ratios.descend`·m·g, equal on all motors.
    Descend,
    /// A constant total thrust [N], equal on all motors.
    Thrust(f64),
    /// Constant per-motor thrusts [N].
    Motors(Thrusts),
    /// Constant per-motor speeds [rad/s] (thrust kF·ω²).
    Speeds([f64; 4]),
}

impl FlightMode {
    /// The lab modes, in the order the lab lists them.
    pub const LAB: [FlightMode; 3] = [FlightMode::Ascend, FlightMode::Hover, FlightMode::Descend];

    /// Short lower-case name ("ascend", "hover", "descend", "custom").
    pub fn name(&self) -> &'static str {
        match self {
            FlightMode::Ascend => "ascend",
            FlightMode::Hover => "hover",
            FlightMode::Descend => "descend",
            _ => "custom",
        }
    }

    /// The motor thrusts this mode commands for `vehicle` under gravity `g`.
    pub fn thrusts(&self, vehicle: &Vehicle, g: f64, ratios: &ThrustRatios) -> Thrusts {
        let weight = vehicle.mass * g;
        match *self {
            FlightMode::Ascend => Thrusts::equal(ratios.ascend * weight),
            FlightMode::Hover => Thrusts::equal(ratios.hover * weight),
            FlightMode::Descend => Thrusts::equal(ratios.descend * weight),
            FlightMode::Thrust(total) => Thrusts::equal(total),
            FlightMode::Motors(t) => t,
            FlightMode::Speeds(w) => Thrusts::from_speeds(vehicle, w),
        }
    }
}

impl fmt::Display for FlightMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FlightMode::Thrust(t) => write!(f, "thrust {t} N"),
            FlightMode::Motors(t) => write!(f, "motor thrusts {:?} N", t.0),
            FlightMode::Speeds(w) => write!(f, "motor speeds {w:?} rad/s"),
            m => f.write_str(m.name()),
        }
    }
}

/// One timed piece of a schedule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// What the motors do.
    pub mode: FlightMode,
    /// How long [s].
    pub duration: f64,
}

/// Segments flown one after the other from t = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    /// The segments, in order.
    pub segments: Vec<Segment>,
}

impl Schedule {
    /// A single segment.
    pub fn single(mode: FlightMode, duration: f64) -> Schedule {
        Schedule {
            segments: vec![Segment { mode, duration }],
        }
    }

    /// Segments from `(mode, duration)` pairs, flown in order.
    pub fn sequence(segments: &[(FlightMode, f64)]) -> Schedule {
        Schedule {
            segments: segments
                .iter()
                .map(|&(mode, duration)| Segment { mode, duration })
                .collect(),
        }
    }

    /// The lab's exercise 3: ascend, hover and descend, `duration` seconds each.
    pub fn ascend_hover_descend(duration: f64) -> Schedule {
        Schedule::sequence(&FlightMode::LAB.map(|m| (m, duration)))
    }

    /// Checks durations and custom inputs.
    pub fn validate(&self) -> Result<(), MissionError> {
        if self.segments.is_empty() {
            return Err(MissionError::Empty);
        }
        for (i, s) in self.segments.iter().enumerate() {
            let index = i + 1;
            if !(s.duration.is_finite() && s.duration > 0.0) {
                return Err(MissionError::Duration {
                    index,
                    value: s.duration,
                });
            }
            let bad = |what, v: f64| {
                if v.is_finite() && v >= 0.0 {
                    Ok(())
                } else {
                    Err(MissionError::Input {
                        index,
                        what,
                        value: v,
                    })
                }
            };
            match s.mode {
                FlightMode::Thrust(t) => bad("thrust", t)?,
                FlightMode::Motors(t) => t.0.iter().try_for_each(|&v| bad("motor thrust", v))?,
                FlightMode::Speeds(w) => w.iter().try_for_each(|&v| bad("motor speed", v))?,
                _ => {}
            }
        }
        Ok(())
    }

    /// Total duration [s].
    pub fn duration(&self) -> f64 {
        self.segments.iter().map(|s| s.duration).sum()
    }

    /// The segments' times as a [`Reference`] with nothing to track, for an open-loop flight.
    pub fn reference(&self) -> Reference {
        Reference::Open {
            durations: self.segments.iter().map(|s| s.duration).collect(),
        }
    }

    /// Start and end time of every segment; consecutive segments share their boundary exactly.
    pub fn boundaries(&self) -> Vec<(f64, f64)> {
        let mut t = 0.0;
        self.segments
            .iter()
            .map(|s| {
                let start = t;
                t = start + s.duration;
                (start, t)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lab_modes_give_the_stated_multiples_of_the_weight() {
        let v = Vehicle::crazyflie();
        let r = ThrustRatios::default();
        let w = v.mass * 9.81;
        assert!((FlightMode::Ascend.thrusts(&v, 9.81, &r).total() - 1.2 * w).abs() < 1e-15);
        assert!((FlightMode::Hover.thrusts(&v, 9.81, &r).total() - w).abs() < 1e-15);
        assert!((FlightMode::Descend.thrusts(&v, 9.81, &r).total() - 0.8 * w).abs() < 1e-15);
        let s = FlightMode::Speeds([1000.0; 4]).thrusts(&v, 9.81, &r);
        assert!((s.total() - 4.0 * 2.3e-8 * 1e6).abs() < 1e-15);
    }

    #[test]
    fn validation() {
        assert!(ThrustRatios::default().validate().is_ok());
        let bad = ThrustRatios {
            ascend: 0.9,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("ascend"));
        let bad = ThrustRatios {
            descend: 1.0,
            ..Default::default()
        };
        assert!(bad.validate().is_err());
        assert_eq!(
            Schedule { segments: vec![] }.validate(),
            Err(MissionError::Empty)
        );
        let s = Schedule::single(FlightMode::Hover, -1.0);
        assert!(matches!(
            s.validate(),
            Err(MissionError::Duration { index: 1, .. })
        ));
        let s = Schedule::single(FlightMode::Thrust(f64::NAN), 1.0);
        assert!(s.validate().is_err());
    }

    #[test]
    fn boundaries_are_exact_sums() {
        let s = Schedule::ascend_hover_descend(5.0);
        assert_eq!(s.segments[1].mode, FlightMode::Hover);
        assert_eq!(s.boundaries(), vec![(0.0, 5.0), (5.0, 10.0), (10.0, 15.0)]);
        assert_eq!(s.duration(), 15.0);
    }
}

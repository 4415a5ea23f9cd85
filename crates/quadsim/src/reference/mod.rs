//! What a flight follows: references a controller tracks (waypoints, a circle, a
//! figure-eight) and, for open-loop flights, timed segments ([`schedule`]).
//!
//! A reference is a sequence of segments: its [`Reference::boundaries`] are the times where it
//! jumps, which every integration method hits exactly, and [`Reference::target`] the
//! [`FlatOutput`] a controller is given inside a segment.

pub mod schedule;

pub use schedule::{FlightMode, MissionError, Schedule, Segment, ThrustRatios};

/// The reference at one instant: a point of a flat-output trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlatOutput {
    /// Position [m].
    pub pos: [f64; 3],
    /// Velocity [m/s].
    pub vel: [f64; 3],
    /// Acceleration [m/s²].
    pub acc: [f64; 3],
    /// Yaw [rad].
    pub yaw: f64,
    /// Yaw rate [rad/s].
    pub yaw_rate: f64,
}

/// A waypoint: where to be, facing where, for how long.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// Position [m].
    pub pos: [f64; 3],
    /// Yaw [rad].
    pub yaw: f64,
    /// How long this is the setpoint [s].
    pub hold: f64,
}

/// What a 3D closed-loop flight tracks.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// Setpoints held in turn (steps between them): take-off, hover at a height, waypoints,
    /// land (a last waypoint at z = 0).
    Waypoints(Vec<Waypoint>),
    /// A horizontal circle at constant speed, starting at `center + (radius, 0, 0)`, yaw 0.
    Circle {
        /// Centre [m].
        center: [f64; 3],
        /// Radius [m].
        radius: f64,
        /// Time for one lap [s].
        period: f64,
        /// Total time [s].
        duration: f64,
    },
    /// A horizontal figure-eight (Lissajous 1:2): x = c + a·sin(Ωt), y = c + (b/2)·sin(2Ωt).
    FigureEight {
        /// Centre [m].
        center: [f64; 3],
        /// Half-width along x [m].
        a: f64,
        /// Width along y [m].
        b: f64,
        /// Time for one figure [s].
        period: f64,
        /// Total time [s].
        duration: f64,
    },
    /// Nothing to track (the target is the origin at rest): segments of these durations [s],
    /// for an open-loop flight whose controller commands each ([`Schedule::reference`]).
    Open {
        /// Segment durations [s].
        durations: Vec<f64>,
    },
}

impl Reference {
    /// Total duration [s].
    pub fn duration(&self) -> f64 {
        match self {
            Reference::Waypoints(w) => w.iter().map(|w| w.hold).sum(),
            Reference::Open { durations } => durations.iter().sum(),
            Reference::Circle { duration, .. } | Reference::FigureEight { duration, .. } => {
                *duration
            }
        }
    }

    /// The duration of segment `i` (from 0) [s].
    pub fn duration_of(&self, i: usize) -> f64 {
        match self {
            Reference::Waypoints(w) => w.get(i).map_or(0.0, |w| w.hold),
            Reference::Open { durations } => durations.get(i).copied().unwrap_or(0.0),
            _ => self.duration(),
        }
    }

    /// Times where the reference jumps (segment boundaries), from 0 to the end.
    pub fn boundaries(&self) -> Vec<f64> {
        let mut b = vec![0.0];
        let mut t = 0.0;
        match self {
            Reference::Waypoints(w) => {
                for wp in w {
                    t += wp.hold;
                    b.push(t);
                }
            }
            Reference::Open { durations } => {
                for d in durations {
                    t += d;
                    b.push(t);
                }
            }
            _ => b.push(self.duration()),
        }
        b
    }

    /// What a controller is given at time `t` [s] inside segment `segment` (from 0): a
    /// waypoint's setpoint during its hold (the segment decides, so that a boundary time belongs
    /// to the segment being flown), the trajectory's point for a circle or figure-eight, the
    /// origin at rest open loop.
    #[inline]
    pub fn target(&self, segment: usize, t: f64) -> FlatOutput {
        match self {
            Reference::Waypoints(w) => {
                let wp = w[segment.min(w.len() - 1)];
                FlatOutput {
                    pos: wp.pos,
                    yaw: wp.yaw,
                    ..Default::default()
                }
            }
            Reference::Open { .. } => FlatOutput::default(),
            _ => self.at(t),
        }
    }

    /// Checks durations, periods and positions.
    pub fn validate(&self) -> Result<(), MissionError> {
        let positive = |index, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(MissionError::Duration { index, value: v })
            }
        };
        match self {
            Reference::Open { durations } => {
                if durations.is_empty() {
                    return Err(MissionError::Empty);
                }
                for (i, d) in durations.iter().enumerate() {
                    positive(i + 1, *d)?;
                }
                Ok(())
            }
            Reference::Waypoints(w) => {
                if w.is_empty() {
                    return Err(MissionError::Empty);
                }
                for (i, wp) in w.iter().enumerate() {
                    positive(i + 1, wp.hold)?;
                    for v in wp.pos.iter().chain(std::iter::once(&wp.yaw)) {
                        if !v.is_finite() {
                            return Err(MissionError::Setpoint {
                                index: i + 1,
                                value: *v,
                            });
                        }
                    }
                }
                Ok(())
            }
            Reference::Circle {
                period, duration, ..
            }
            | Reference::FigureEight {
                period, duration, ..
            } => {
                positive(1, *period)?;
                positive(1, *duration)
            }
        }
    }

    /// The flat output (position, velocity, acceleration, yaw) at time `t` [s].
    #[inline]
    pub fn at(&self, t: f64) -> FlatOutput {
        match self {
            Reference::Open { .. } => FlatOutput::default(),
            Reference::Waypoints(w) => {
                let mut end = 0.0;
                let mut cur = w[w.len() - 1];
                for wp in w {
                    end += wp.hold;
                    if t < end {
                        cur = *wp;
                        break;
                    }
                }
                FlatOutput {
                    pos: cur.pos,
                    yaw: cur.yaw,
                    ..Default::default()
                }
            }
            Reference::Circle {
                center,
                radius,
                period,
                ..
            } => {
                let w = std::f64::consts::TAU / period;
                let (s, c) = (w * t).sin_cos();
                FlatOutput {
                    pos: [center[0] + radius * c, center[1] + radius * s, center[2]],
                    vel: [-radius * w * s, radius * w * c, 0.0],
                    acc: [-radius * w * w * c, -radius * w * w * s, 0.0],
                    yaw: 0.0,
                    yaw_rate: 0.0,
                }
            }
            Reference::FigureEight {
                center,
                a,
                b,
                period,
                ..
            } => {
                let w = std::f64::consts::TAU / period;
                let (s1, c1) = (w * t).sin_cos();
                let (s2, c2) = (2.0 * w * t).sin_cos();
                FlatOutput {
                    pos: [center[0] + a * s1, center[1] + 0.5 * b * s2, center[2]],
                    vel: [a * w * c1, b * w * c2, 0.0],
                    acc: [-a * w * w * s1, -2.0 * b * w * w * s2, 0.0],
                    yaw: 0.0,
                    yaw_rate: 0.0,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_are_consistent_with_their_derivatives() {
        // Central differences of the position and velocity equal the stated velocity and
        // acceleration.
        let refs = [
            Reference::Circle {
                center: [0.0, 0.0, 1.0],
                radius: 1.5,
                period: 4.0,
                duration: 8.0,
            },
            Reference::FigureEight {
                center: [1.0, 0.0, 1.0],
                a: 1.0,
                b: 0.8,
                period: 6.0,
                duration: 12.0,
            },
        ];
        for r in refs {
            for &t in &[0.3, 1.7, 4.2] {
                let h = 1e-5;
                let (p, m, c) = (r.at(t + h), r.at(t - h), r.at(t));
                for i in 0..3 {
                    assert!(((p.pos[i] - m.pos[i]) / (2.0 * h) - c.vel[i]).abs() < 1e-7);
                    assert!(((p.vel[i] - m.vel[i]) / (2.0 * h) - c.acc[i]).abs() < 1e-6);
                }
            }
        }
        let w = Reference::Waypoints(vec![
            Waypoint {
                pos: [0.0, 0.0, 1.0],
                yaw: 0.0,
                hold: 2.0,
            },
            Waypoint {
                pos: [1.0, 0.0, 1.0],
                yaw: 0.5,
                hold: 3.0,
            },
        ]);
        assert_eq!(w.boundaries(), vec![0.0, 2.0, 5.0]);
        assert_eq!(w.at(1.0).pos, [0.0, 0.0, 1.0]);
        assert_eq!(w.at(2.0).pos, [1.0, 0.0, 1.0]);
        assert_eq!(w.at(9.0).yaw, 0.5);
        assert!(Reference::Waypoints(vec![]).validate().is_err());
    }
}

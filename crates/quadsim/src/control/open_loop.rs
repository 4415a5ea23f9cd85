//! Open loop: a constant command per segment, whatever the state (the lab's ascend, hover and
//! descend, custom thrusts or motor speeds).

use super::{Controller, FlatOutput, Observation};
use crate::model::{quad3d, Column, Thrusts, Vehicle};
use crate::reference::{MissionError, Schedule, ThrustRatios};

/// What an open-loop flight of the 1D or 2D model records per row when asked to
/// ([`OpenLoop::recording_total_thrust`]): the total thrust F = ΣF_i the model is given [N].
pub const TOTAL_THRUST: [Column; 1] = [Column::new("F", "Total thrust F", "N")];

/// Constant commands, one per segment of the flight's reference ([`Schedule::reference`]).
#[derive(Debug, Clone)]
pub struct OpenLoop<I> {
    commands: Vec<I>,
    labels: Vec<String>,
    recorded: &'static [Column],
    record: fn(&I, &mut Vec<f64>),
}

impl<I: PartialEq> PartialEq for OpenLoop<I> {
    /// Equal commands, labels and recorded columns (the recording function is what the
    /// recorded columns describe).
    fn eq(&self, o: &Self) -> bool {
        self.commands == o.commands && self.labels == o.labels && self.recorded == o.recorded
    }
}

impl<I: Copy> OpenLoop<I> {
    /// Flies `commands[k]` in segment k, described as `labels[k]` in errors; each row records
    /// the values `record` appends, described by `recorded`.
    pub fn new(
        commands: Vec<I>,
        labels: Vec<String>,
        recorded: &'static [Column],
        record: fn(&I, &mut Vec<f64>),
    ) -> OpenLoop<I> {
        OpenLoop {
            commands,
            labels,
            recorded,
            record,
        }
    }

    /// The commands, one per segment.
    pub fn commands(&self) -> &[I] {
        &self.commands
    }
}

impl OpenLoop<Thrusts> {
    /// The motor thrusts of each segment's mode for `vehicle` under gravity `g` [m/s²], as the
    /// 1D and 2D models take them (nothing recorded beside the state). Checks the ratios and
    /// the schedule.
    pub fn thrusts(
        schedule: &Schedule,
        vehicle: &Vehicle,
        g: f64,
        ratios: &ThrustRatios,
    ) -> Result<OpenLoop<Thrusts>, MissionError> {
        ratios.validate()?;
        schedule.validate()?;
        let seg = &schedule.segments;
        Ok(OpenLoop::new(
            seg.iter()
                .map(|s| s.mode.thrusts(vehicle, g, ratios))
                .collect(),
            seg.iter().map(|s| s.mode.to_string()).collect(),
            &[],
            |_, _| {},
        ))
    }
}

impl OpenLoop<Thrusts> {
    /// The same commands, each row recording the total thrust F = ΣF_i [N] the model is given
    /// ([`TOTAL_THRUST`]), as the closed-loop controllers record theirs (the lab's open-loop
    /// runs; the states are the same).
    pub fn recording_total_thrust(self) -> OpenLoop<Thrusts> {
        OpenLoop {
            recorded: &TOTAL_THRUST,
            record: |u, out| out.push(u.total()),
            ..self
        }
    }
}

impl OpenLoop<[f64; 4]> {
    /// The motor speeds [rad/s] of each segment's mode for `vehicle` under gravity `g`, as the
    /// 3D model takes them (recorded as the commanded speeds). Checks the schedule and the
    /// ratios.
    pub fn motor_speeds(
        schedule: &Schedule,
        vehicle: &Vehicle,
        g: f64,
        ratios: &ThrustRatios,
    ) -> Result<OpenLoop<[f64; 4]>, MissionError> {
        schedule.validate()?;
        ratios.validate()?;
        let seg = &schedule.segments;
        Ok(OpenLoop::new(
            seg.iter()
                .map(|s| s.mode.thrusts(vehicle, g, ratios).speeds(vehicle))
                .collect(),
            vec!["open loop (3D)".to_string(); seg.len()],
            &quad3d::INPUTS,
            |w, out| out.extend_from_slice(w),
        ))
    }
}

impl<I: Copy> Controller for OpenLoop<I> {
    type Input = I;

    fn recorded(&self) -> &[Column] {
        self.recorded
    }

    #[inline]
    fn command(&self, obs: &Observation<'_>, _rate: &mut [f64]) -> I {
        self.commands[obs.segment.min(self.commands.len() - 1)]
    }

    fn record(&self, _obs: &Observation<'_>, input: &I, out: &mut Vec<f64>) {
        (self.record)(input, out)
    }

    fn describe(&self, segment: usize, _target: &FlatOutput) -> String {
        self.labels.get(segment).cloned().unwrap_or_default()
    }
}

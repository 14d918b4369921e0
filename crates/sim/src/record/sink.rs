//! A run's samples without the wheel count in their type, for writers outside the simulator
//! (the ROS 2 bag of `omnitrack run --ros2-bag`): each period as a robot would report it.

use std::io;

use nalgebra::{Matrix3, Vector3};
use omnitrack_core::{Estimate, Reference};

use crate::run::closed_loop::{Observer, Sample};

/// One period, as a robot would report it.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Time, s.
    pub t_s: f64,
    /// The true pose (world) and body twist.
    pub pose_world: Vector3<f64>,
    /// The true body twist (V_x, V_y m/s; ω rad/s).
    pub twist_body: Vector3<f64>,
    /// The reference.
    pub reference: &'a Reference<f64>,
    /// The voltages applied, V.
    pub u_v: &'a [f64],
    /// Whether the voltage limit changed them.
    pub saturated: bool,
    /// What the controller was shown.
    pub estimate: &'a Estimate<f64>,
    /// The fused estimator's pose covariance (m², rad²), if it has one.
    pub covariance: Option<Matrix3<f64>>,
    /// The odometry's slip signal, m/s, and whether it flagged slip.
    pub slip_signal_m_s: f64,
    /// Whether slip was flagged.
    pub slip: bool,
    /// The wheel spins, rad/s: as the encoders measured them (sensors), else the plant's own
    /// (empty when the plant does not report them).
    pub wheel_speeds_rad_s: &'a [f64],
    /// Whether the spins are the encoders' (true) or the plant's.
    pub wheels_measured: bool,
    /// The gyro's yaw rate, rad/s, when the robot has one.
    pub gyro_rad_s: Option<f64>,
    /// The last sample (at the end time).
    pub last: bool,
}

/// Something that takes a run's frames.
pub trait FrameSink {
    /// One frame, in time order; an error stops the run.
    fn frame(&mut self, frame: &Frame<'_>) -> io::Result<()>;
}

/// A [`FrameSink`] as an [`Observer`].
pub(crate) struct SinkObserver<'a> {
    sink: &'a mut dyn FrameSink,
    error: Option<io::Error>,
    wheels: Vec<f64>,
}

impl<'a> SinkObserver<'a> {
    pub(crate) fn new(sink: &'a mut dyn FrameSink) -> Self {
        Self { sink, error: None, wheels: Vec::new() }
    }

    /// The first error, if any.
    pub(crate) fn finish(self) -> io::Result<()> {
        self.error.map_or(Ok(()), Err)
    }
}

impl<const N: usize> Observer<N> for SinkObserver<'_> {
    fn observe(&mut self, s: &Sample<'_, N>) {
        if self.error.is_some() {
            return;
        }
        self.wheels.clear();
        let measured = match (s.measurements, s.wheels) {
            (Some(m), _) => {
                self.wheels.extend(m.wheel_speeds_rad_s.iter());
                true
            }
            (None, Some(w)) => {
                self.wheels.extend_from_slice(&w.speed_rad_s);
                false
            }
            (None, None) => false,
        };
        let frame = Frame {
            t_s: s.t_s,
            pose_world: s.pose_world,
            twist_body: s.twist_body,
            reference: s.reference,
            u_v: s.command.u.as_slice(),
            saturated: s.command.saturated,
            estimate: s.estimate,
            covariance: s.feedback.covariance,
            slip_signal_m_s: s.feedback.slip_signal_m_s,
            slip: s.feedback.slip,
            wheel_speeds_rad_s: &self.wheels,
            wheels_measured: measured,
            gyro_rad_s: s.measurements.and_then(|m| m.gyro_rad_s),
            last: s.last,
        };
        if let Err(e) = self.sink.frame(&frame) {
            self.error = Some(e);
        }
    }

    fn wants_wheels(&self) -> bool {
        true
    }

    fn stop(&self) -> bool {
        self.error.is_some()
    }
}

//! What the controller is shown: the true state, odometry alone, or the fused estimate.

use nalgebra::{Matrix3, SVector, Vector3};
use omnitrack_core::onboard::EstimatorStatus;
use omnitrack_core::{Estimate, Estimator, ParamError, SlipCompensation, WheelLayout};

use crate::plant::Plant;
use crate::sensing::sensors::{Measurements, SensorSuite};
use crate::sensing::spec::FeedbackSpec;

/// How many 1 ms steps of history the fused estimator keeps for latency compensation.
pub const HISTORY: usize = 512;

/// What a feedback adds to a sample beyond the estimate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FeedbackInfo {
    /// Odometry residual, m/s (0 under truth feedback).
    pub slip_signal_m_s: f64,
    /// Whether slip was flagged.
    pub slip: bool,
    /// Pose measurements applied and refused so far.
    pub poses_applied: usize,
    /// Pose measurements refused as outliers so far.
    pub poses_rejected: usize,
    /// The fused estimator's pose covariance (m², rad²), when there is one.
    pub covariance: Option<Matrix3<f64>>,
}

/// Turns the plant's state into what the controller sees, once per control sample: the
/// sensors' readings for the onboard loop's estimator, or the true state.
pub trait Feedback<const N: usize> {
    /// The estimate at `t_s` (called once per sample, in time order), for a caller that runs
    /// no onboard loop (the stepper): the sensors read and the estimator stepped here.
    fn estimate<P: Plant<N>>(&mut self, t_s: f64, plant: &P, state: &P::State) -> (Estimate<f64>, FeedbackInfo);

    /// What the sensors read at `t_s` (called once per sample, in time order); `None` for
    /// the truth, which has no sensors.
    fn sense<P: Plant<N>>(&mut self, _t_s: f64, _plant: &P, _state: &P::State) -> Option<&Measurements<N>> {
        None
    }

    /// The estimator the onboard loop runs on these sensors (`None`: the loop is shown the
    /// true state).
    fn onboard_estimator(&self) -> Option<Estimator<f64, N, HISTORY>> {
        None
    }

    /// Whether this is the true state (the continuous controller accepts only that).
    fn is_truth(&self) -> bool {
        false
    }

    /// The wheel spins the sensors measured at the last sample, rad/s (`None`: the loop
    /// shows the controller the plant's own).
    fn measured_wheel_speeds(&self) -> Option<SVector<f64, N>> {
        None
    }

    /// What the sensors produced at the last sample (`None` for the truth).
    fn last_measurements(&self) -> Option<&Measurements<N>> {
        None
    }

    /// The voltages the controller answered with, applied until the next sample.
    fn applied(&mut self, _u_v: &SVector<f64, N>) {}
}

impl From<&EstimatorStatus<f64>> for FeedbackInfo {
    fn from(s: &EstimatorStatus<f64>) -> Self {
        Self {
            slip_signal_m_s: s.slip_signal_m_s,
            slip: s.slip,
            poses_applied: s.poses_applied as usize,
            poses_rejected: s.poses_rejected as usize,
            covariance: s.covariance,
        }
    }
}

/// The true state.
#[derive(Debug, Clone, Copy, Default)]
pub struct Truth;

impl<const N: usize> Feedback<N> for Truth {
    #[inline]
    fn estimate<P: Plant<N>>(&mut self, _t: f64, plant: &P, s: &P::State) -> (Estimate<f64>, FeedbackInfo) {
        (Estimate { pose_world: plant.pose_world(s), twist_body: plant.twist_body(s) }, FeedbackInfo::default())
    }

    fn is_truth(&self) -> bool {
        true
    }
}

/// Odometry or fused feedback from simulated sensors: the sensors, and the onboard
/// estimator ([`omnitrack_core::Estimator`]) they feed.
#[derive(Debug, Clone)]
pub struct Sensed<const N: usize> {
    sensors: SensorSuite<N>,
    estimator: Estimator<f64, N, HISTORY>,
    wheels: Option<SVector<f64, N>>,
    last: Option<Measurements<N>>,
}

impl<const N: usize> Sensed<N> {
    /// Feedback per `spec` (not [`FeedbackSpec::Truth`]) for a robot with `layout`, wheels
    /// of `wheel_radius_m`, motors geared `gear_ratio`, starting at `pose_world`.
    pub fn new(
        spec: &FeedbackSpec,
        layout: WheelLayout<f64, N>,
        wheel_radius_m: f64,
        gear_ratio: f64,
        pose_world: Vector3<f64>,
    ) -> Result<Self, ParamError> {
        let (sensors, thr, ekf, scale) = match spec {
            FeedbackSpec::Truth => unreachable!("truth feedback needs no sensors"),
            FeedbackSpec::Odometry { sensors, slip_threshold_m_s, .. } => (sensors, *slip_threshold_m_s, None, false),
            FeedbackSpec::Fused { sensors, slip_threshold_m_s, ekf, estimate_odometry_scale, .. } => {
                (sensors, *slip_threshold_m_s, Some(*ekf), *estimate_odometry_scale)
            }
        };
        Ok(Self {
            sensors: SensorSuite::new(*sensors, gear_ratio)?,
            estimator: Estimator::new(layout, wheel_radius_m, thr, pose_world, ekf)?.with_scale_estimate(scale),
            wheels: None,
            last: None,
        })
    }

    /// The same feedback with the wheel speeds corrected for the traction slip `c` predicts.
    pub fn with_slip_compensation(mut self, c: SlipCompensation<f64, N>) -> Self {
        self.estimator = self.estimator.with_slip_compensation(c);
        self
    }

    /// The estimator these sensors feed.
    pub fn estimator(&self) -> &Estimator<f64, N, HISTORY> {
        &self.estimator
    }

    /// One sample from measurements already taken.
    pub fn step(&mut self, m: &Measurements<N>) -> (Estimate<f64>, FeedbackInfo) {
        self.wheels = Some(m.wheel_speeds_rad_s);
        let est = self.estimator.step(m.t_s, &m.wheel_speeds_rad_s, m.gyro_rad_s, &m.poses);
        (est, self.estimator.status().into())
    }

    /// The filter's pose covariance, if fused.
    pub fn covariance(&self) -> Option<Matrix3<f64>> {
        self.estimator.covariance()
    }
}

impl<const N: usize> Feedback<N> for Sensed<N> {
    fn estimate<P: Plant<N>>(&mut self, t_s: f64, plant: &P, s: &P::State) -> (Estimate<f64>, FeedbackInfo) {
        let w: SVector<f64, N> = plant.wheel_speeds(s);
        let m = self.sensors.sample(t_s, &plant.pose_world(s), &plant.twist_body(s), &w);
        let out = self.step(&m);
        self.last = Some(m);
        out
    }

    fn sense<P: Plant<N>>(&mut self, t_s: f64, plant: &P, s: &P::State) -> Option<&Measurements<N>> {
        let w: SVector<f64, N> = plant.wheel_speeds(s);
        let m = self.sensors.sample(t_s, &plant.pose_world(s), &plant.twist_body(s), &w);
        self.wheels = Some(m.wheel_speeds_rad_s);
        self.last = Some(m);
        self.last.as_ref()
    }

    fn onboard_estimator(&self) -> Option<Estimator<f64, N, HISTORY>> {
        Some(self.estimator.clone())
    }

    fn measured_wheel_speeds(&self) -> Option<SVector<f64, N>> {
        self.wheels
    }

    fn last_measurements(&self) -> Option<&Measurements<N>> {
        self.last.as_ref()
    }

    fn applied(&mut self, u_v: &SVector<f64, N>) {
        self.estimator.applied(u_v);
    }
}

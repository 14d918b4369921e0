//! What the controller is shown: the true state, odometry alone, or the fused estimate.

use nalgebra::{Matrix3, SVector, Vector3};
use omnitrack_core::{EkfConfig, Estimate, Odometry, ParamError, PoseEkf, WheelLayout};

use crate::plant::Plant;
use crate::sensors::{Measurements, SensorConfig, SensorSuite};

/// How many 1 ms steps of history the fused estimator keeps for latency compensation.
pub const HISTORY: usize = 512;

/// Which feedback a scenario uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FeedbackSpec {
    /// The plant's true state.
    Truth,
    /// Encoders → odometry twist, integrated to a pose.
    Odometry {
        /// Sensors.
        sensors: SensorConfig,
        /// Slip flag threshold on the odometry residual, m/s.
        slip_threshold_m_s: f64,
    },
    /// Odometry, gyro and delayed pose measurements fused by [`PoseEkf`].
    Fused {
        /// Sensors.
        sensors: SensorConfig,
        /// Slip flag threshold on the odometry residual, m/s.
        slip_threshold_m_s: f64,
        /// The filter's tuning.
        ekf: EkfConfig<f64>,
    },
}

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

/// Turns the plant's state into what the controller sees, once per control sample.
pub trait Feedback<const N: usize> {
    /// The estimate at `t_s` (called once per sample, in time order).
    fn estimate<P: Plant<N>>(&mut self, t_s: f64, plant: &P, state: &P::State) -> (Estimate<f64>, FeedbackInfo);

    /// Whether this is the true state (the continuous controller accepts only that).
    fn is_truth(&self) -> bool {
        false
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

/// Odometry or fused feedback from simulated sensors.
#[derive(Debug, Clone)]
pub struct Sensed<const N: usize> {
    sensors: SensorSuite<N>,
    odometry: Odometry<f64, N>,
    ekf: Option<Box<PoseEkf<f64, HISTORY>>>,
    t_last: Option<f64>,
    info: FeedbackInfo,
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
        let (sensors, thr, ekf) = match spec {
            FeedbackSpec::Truth => unreachable!("truth feedback needs no sensors"),
            FeedbackSpec::Odometry { sensors, slip_threshold_m_s } => (sensors, *slip_threshold_m_s, None),
            FeedbackSpec::Fused { sensors, slip_threshold_m_s, ekf } => {
                let p0 = Matrix3::from_diagonal(&Vector3::new(1e-6, 1e-6, 1e-6));
                (sensors, *slip_threshold_m_s, Some(Box::new(PoseEkf::new(*ekf, pose_world, p0, 0.0)?)))
            }
        };
        Ok(Self {
            sensors: SensorSuite::new(*sensors, gear_ratio)?,
            odometry: Odometry::new(layout, wheel_radius_m, thr, pose_world)?,
            ekf,
            t_last: None,
            info: FeedbackInfo::default(),
        })
    }

    /// One sample from measurements already taken (the bridge's path, too).
    pub fn step(&mut self, m: &Measurements<N>) -> (Estimate<f64>, FeedbackInfo) {
        let dt = self.t_last.map_or(0.0, |t0| m.t_s - t0);
        self.t_last = Some(m.t_s);
        let reading = if dt > 0.0 { self.odometry.update(dt, &m.wheel_speeds_rad_s) } else { self.odometry.measure(&m.wheel_speeds_rad_s) };
        self.info.slip_signal_m_s = reading.slip_signal_m_s;
        self.info.slip = reading.slip;
        let mut twist = reading.twist_body;
        if let Some(g) = m.gyro_rad_s {
            twist.z = g;
        }
        let est = match self.ekf.as_mut() {
            None => Estimate { pose_world: *self.odometry.pose_world(), twist_body: twist },
            Some(f) => {
                if dt > 0.0 {
                    f.predict(dt, &twist, reading.slip);
                }
                for (taken, z) in &m.poses {
                    match f.update_pose(*taken, z) {
                        omnitrack_core::UpdateOutcome::Applied(_) => self.info.poses_applied += 1,
                        omnitrack_core::UpdateOutcome::Rejected(_) => self.info.poses_rejected += 1,
                        omnitrack_core::UpdateOutcome::OutOfWindow => {}
                    }
                }
                self.info.covariance = Some(*f.covariance());
                let mut e = f.estimate();
                e.twist_body = twist;
                e
            }
        };
        (est, self.info)
    }

    /// The filter's pose covariance, if fused.
    pub fn covariance(&self) -> Option<Matrix3<f64>> {
        self.ekf.as_ref().map(|f| *f.covariance())
    }
}

impl<const N: usize> Feedback<N> for Sensed<N> {
    fn estimate<P: Plant<N>>(&mut self, t_s: f64, plant: &P, s: &P::State) -> (Estimate<f64>, FeedbackInfo) {
        let w: SVector<f64, N> = plant.wheel_speeds(s);
        let m = self.sensors.sample(t_s, &plant.pose_world(s), &plant.twist_body(s), &w);
        self.step(&m)
    }
}

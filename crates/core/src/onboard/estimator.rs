//! The robot's state estimate from its own sensors: wheel odometry with its slip signal, the
//! gyro's yaw rate, and (fused) delayed pose measurements through [`PoseEkf`].

use nalgebra::{Matrix3, SVector, Vector3};

use crate::contact::SlipCompensation;
use crate::error::ParamError;
use crate::estimator::{EkfConfig, PoseEkf, UpdateOutcome};
use crate::geometry::WheelLayout;
use crate::odometry::Odometry;
use crate::real::Real;
use crate::state::Estimate;

/// What the estimator adds to an estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorStatus<T: Real> {
    /// Odometry residual, m/s.
    pub slip_signal_m_s: T,
    /// Whether slip was flagged (the residual over its threshold).
    pub slip: bool,
    /// Pose measurements applied so far.
    pub poses_applied: u32,
    /// Pose measurements refused as outliers so far.
    pub poses_rejected: u32,
    /// The fused estimator's pose covariance (m², rad²); `None` for odometry alone.
    pub covariance: Option<Matrix3<T>>,
}

impl<T: Real> Default for EstimatorStatus<T> {
    fn default() -> Self {
        Self { slip_signal_m_s: T::zero(), slip: false, poses_applied: 0, poses_rejected: 0, covariance: None }
    }
}

/// Odometry alone, or odometry fused with delayed pose measurements; `H` prediction steps of
/// history for the delayed poses (a latency of L at period T needs `H ≥ L / T`).
#[derive(Debug, Clone, PartialEq)]
pub struct Estimator<T: Real, const N: usize, const H: usize> {
    odometry: Odometry<T, N>,
    ekf: Option<PoseEkf<T, H>>,
    start_pose: Vector3<T>,
    compensation: Option<SlipCompensation<T, N>>,
    applied: SVector<T, N>,
    /// Odometry scale estimate (1: the wheels read the floor's speed) and whether to estimate it.
    scale: T,
    estimate_scale: bool,
    t_last: Option<T>,
    t_last_pose: Option<T>,
    status: EstimatorStatus<T>,
}

impl<T: Real, const N: usize, const H: usize> Estimator<T, N, H> {
    /// Odometry on `layout` (wheels of `wheel_radius_m`, slip flagged past
    /// `slip_threshold_m_s`) from `pose_world`; fused with pose measurements if `ekf` is given
    /// (initial pose covariance 10⁻⁶ per axis).
    #[inline(always)]
    pub fn new(
        layout: WheelLayout<T, N>,
        wheel_radius_m: T,
        slip_threshold_m_s: T,
        pose_world: Vector3<T>,
        ekf: Option<EkfConfig<T>>,
    ) -> Result<Self, ParamError> {
        let odometry = Odometry::new(layout, wheel_radius_m, slip_threshold_m_s, pose_world)?;
        let ekf = match ekf {
            Some(cfg) => Some(PoseEkf::new(cfg, pose_world, Self::p0(), T::zero())?),
            None => None,
        };
        Ok(Self {
            start_pose: pose_world,
            odometry,
            ekf,
            compensation: None,
            applied: SVector::zeros(),
            scale: T::one(),
            estimate_scale: false,
            t_last: None,
            t_last_pose: None,
            status: EstimatorStatus::default(),
        })
    }

    /// The initial pose covariance: 10⁻⁶ per axis (m², m², rad²).
    fn p0() -> Matrix3<T> {
        Matrix3::from_diagonal(&Vector3::from_element(T::lit(1e-6)))
    }

    /// The same estimator with the wheel speeds corrected for the traction slip `c` predicts
    /// from the applied voltages.
    pub fn with_slip_compensation(mut self, c: SlipCompensation<T, N>) -> Self {
        self.compensation = Some(c);
        self
    }

    /// The same estimator estimating the odometry's translational scale from the pose
    /// corrections (wheels that run ahead of the floor by the traction creep read too fast).
    #[inline(always)]
    pub fn with_scale_estimate(mut self, on: bool) -> Self {
        self.estimate_scale = on;
        self
    }

    /// Back to where it started (a restart).
    pub fn restart(&mut self) {
        self.odometry.reset(self.start_pose);
        if let Some(f) = self.ekf.as_mut() {
            f.restart(self.start_pose, Self::p0(), T::zero());
        }
        self.applied = SVector::zeros();
        self.scale = T::one();
        self.t_last = None;
        self.t_last_pose = None;
        self.status = EstimatorStatus::default();
    }

    /// The voltages applied from now on (slip compensation predicts the traction from them).
    pub fn applied(&mut self, u_v: &SVector<T, N>) {
        self.applied = *u_v;
    }

    /// Advances to `t_s` with no measurements for the time between (a gap in a measurement
    /// stream): the robot is taken to have stood still, and the estimate's uncertainty grows
    /// over the gap as the filter's model says.
    pub fn coast_to(&mut self, t_s: T) {
        let dt = self.t_last.map_or(T::zero(), |t0| t_s - t0);
        if dt > T::zero() {
            self.odometry.update(dt, &SVector::zeros());
            if let Some(f) = self.ekf.as_mut() {
                f.predict_to(t_s, dt, &Vector3::zeros(), false);
            }
        }
        self.t_last = Some(t_s);
    }

    /// One period's estimate from the wheel spins (rad/s, at the wheel), the gyro's yaw rate
    /// if any, and the pose measurements `(taken at, pose)` that arrived this period.
    pub fn step(&mut self, t_s: T, wheel_speeds_rad_s: &SVector<T, N>, gyro_rad_s: Option<T>, poses: &[(T, Vector3<T>)]) -> Estimate<T> {
        let dt = self.t_last.map_or(T::zero(), |t0| t_s - t0);
        self.step_by(t_s, dt, wheel_speeds_rad_s, gyro_rad_s, poses)
    }

    /// [`Estimator::step`] `dt_s` after the previous step, as the caller's clock has it (the
    /// onboard loop's: the board's period rather than a difference of `f32` stamps).
    pub fn step_by(
        &mut self,
        t_s: T,
        dt: T,
        wheel_speeds_rad_s: &SVector<T, N>,
        gyro_rad_s: Option<T>,
        poses: &[(T, Vector3<T>)],
    ) -> Estimate<T> {
        self.t_last = Some(t_s);
        let speeds = match &self.compensation {
            Some(c) => c.floor_speeds(wheel_speeds_rad_s, &self.applied),
            None => *wheel_speeds_rad_s,
        };
        let reading = if dt > T::zero() { self.odometry.update(dt, &speeds) } else { self.odometry.measure(&speeds) };
        self.status.slip_signal_m_s = reading.slip_signal_m_s;
        self.status.slip = reading.slip;
        let mut twist = reading.twist_body;
        twist.x *= self.scale;
        twist.y *= self.scale;
        if let Some(g) = gyro_rad_s {
            twist.z = g;
        }
        let Some(f) = self.ekf.as_mut() else {
            return Estimate { pose_world: *self.odometry.pose_world(), twist_body: twist };
        };
        if dt > T::zero() {
            f.predict_to(t_s, dt, &twist, reading.slip);
        }
        for (taken, z) in poses {
            let before = f.estimate().pose_world;
            match f.update_pose(*taken, z) {
                UpdateOutcome::Applied(_) => {
                    self.status.poses_applied += 1;
                    if self.estimate_scale {
                        // the correction along the motion, per second since the last one,
                        // against the speed: ≈ K (true / odometry speed − 1)
                        let d = f.estimate().pose_world - before;
                        let v = crate::frames::body_to_world(before.z, &twist);
                        let v2 = v.x * v.x + v.y * v.y;
                        if let Some(t0) = self.t_last_pose
                            && v2 > T::lit(0.01)
                            && t_s > t0
                        {
                            let ratio = (d.x * v.x + d.y * v.y) / (v2 * (t_s - t0));
                            let step = T::one() + T::lit(0.035) * ratio.clamp(-T::one(), T::one());
                            self.scale = (self.scale * step).clamp(T::lit(0.5), T::lit(1.5));
                        }
                        self.t_last_pose = Some(t_s);
                    }
                }
                UpdateOutcome::Rejected(_) => self.status.poses_rejected += 1,
                UpdateOutcome::OutOfWindow => {}
            }
        }
        self.status.covariance = Some(*f.covariance());
        let mut e = f.estimate();
        e.twist_body = twist;
        e
    }

    /// The last step's slip signal, pose counts and covariance.
    pub fn status(&self) -> &EstimatorStatus<T> {
        &self.status
    }

    /// The filter's pose covariance, if fused.
    pub fn covariance(&self) -> Option<Matrix3<T>> {
        self.ekf.as_ref().map(|f| *f.covariance())
    }

    /// The position uncertainty, m (one standard deviation along the worse axis), if fused.
    pub fn position_sigma_m(&self) -> Option<T> {
        self.covariance().map(|p| p[(0, 0)].max(p[(1, 1)]).max(T::zero()).root())
    }
}

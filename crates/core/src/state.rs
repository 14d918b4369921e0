//! The robot's state as a controller and a trajectory see it: true (in a simulation fed the
//! truth) or estimated (by [`crate::estimator`], [`crate::odometry`] or the onboard loop's
//! estimator). Its own module so that the trajectories, which may follow the estimate
//! ([`crate::twist`]), and the controllers, which track a trajectory's reference, both depend
//! on it and not on each other.

use nalgebra::Vector3;

use crate::real::Real;

/// The controller's view of the robot's state (true or estimated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate<T: Real> {
    /// Pose `(x m, y m, θ rad)`, world frame.
    pub pose_world: Vector3<T>,
    /// Body twist `V_R = (V_x m/s, V_y m/s, ω rad/s)`, body frame.
    pub twist_body: Vector3<T>,
}

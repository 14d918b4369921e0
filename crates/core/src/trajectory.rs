//! Desired motions: pose, velocity and acceleration in the world frame at any time.

use nalgebra::Vector3;

use crate::error::{Domain, ParamError, check};
use crate::real::{Real, c};

/// A desired motion sampled at one instant, world frame {O}.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference<T: Real> {
    /// Desired pose `X_d = (x m, y m, θ rad)`.
    pub pose_world: Vector3<T>,
    /// `Ẋ_d`: m/s, m/s, rad/s.
    pub velocity_world: Vector3<T>,
    /// `Ẍ_d`: m/s², m/s², rad/s².
    pub accel_world: Vector3<T>,
}

impl<T: Real> Reference<T> {
    /// Standing still at `pose_world`.
    pub fn at_rest(pose_world: Vector3<T>) -> Self {
        Self { pose_world, velocity_world: Vector3::zeros(), accel_world: Vector3::zeros() }
    }
}

/// A desired motion as a function of time.
pub trait Trajectory<T: Real> {
    /// The reference at time `t_s`, seconds from the start.
    fn sample(&self, t_s: T) -> Reference<T>;

    /// Moves a reference that has state of its own on to `t_s`, given the period's estimate
    /// (a [`crate::twist::TwistFollow`] integrates its commanded twist); the loop calls it once
    /// a period, before [`Trajectory::sample`]. A function of time alone does nothing.
    #[inline]
    fn advance(&mut self, _t_s: T, _estimate: &crate::state::Estimate<T>) {}
}

impl<T: Real, Tr: Trajectory<T> + ?Sized> Trajectory<T> for &Tr {
    #[inline]
    fn sample(&self, t_s: T) -> Reference<T> {
        (**self).sample(t_s)
    }
}

/// How the desired heading evolves on a circle (MODEL.md E7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HeadingMode<T: Real> {
    /// A constant heading, rad: pure translation, what an OMR is for. The default, at 0.
    Fixed(T),
    /// Facing along the path: `θ_d = ω t` (the tangent of eq. (21) at t = 0 is +x).
    AlongPath,
}

/// The circle of eq. (21): `x_d = c_x + r sin(ω t)`, `y_d = c_y − r cos(ω t)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle<T: Real> {
    center_m: [T; 2],
    radius_m: T,
    angular_rate_rad_s: T,
    heading: HeadingMode<T>,
}

impl<T: Real> Circle<T> {
    /// A circle of radius `radius_m` (0, 1e4] about `center_m` (each in ±1e5 m), run at
    /// `angular_rate_rad_s` ([−1e3, 1e3]; negative runs clockwise). The bounds are far past
    /// any robot's and keep every sample finite.
    pub fn new(center_m: [T; 2], radius_m: T, angular_rate_rad_s: T, heading: HeadingMode<T>) -> Result<Self, ParamError> {
        check("center_m[0]", center_m[0].as_f64(), "m", Domain::Closed { min: -1e5, max: 1e5 })?;
        check("center_m[1]", center_m[1].as_f64(), "m", Domain::Closed { min: -1e5, max: 1e5 })?;
        check("radius_m", radius_m.as_f64(), "m", Domain::Positive)?;
        check("radius_m", radius_m.as_f64(), "m", Domain::Closed { min: 0.0, max: 1e4 })?;
        check("angular_rate_rad_s", angular_rate_rad_s.as_f64(), "rad/s", Domain::Closed { min: -1e3, max: 1e3 })?;
        if let HeadingMode::Fixed(h) = heading {
            check("heading_rad", h.as_f64(), "rad", Domain::Closed { min: -1e4, max: 1e4 })?;
        }
        Ok(Self { center_m, radius_m, angular_rate_rad_s, heading })
    }

    /// Centre, m; radius, m; angular rate, rad/s; heading.
    pub fn parts(&self) -> ([T; 2], T, T, HeadingMode<T>) {
        (self.center_m, self.radius_m, self.angular_rate_rad_s, self.heading)
    }

    /// The paper's Fig. 5 circle: r = 0.5 m, ω = 0.8 rad/s about the origin.
    pub fn paper(heading: HeadingMode<T>) -> Self {
        Self { center_m: [T::zero(); 2], radius_m: c(0.5), angular_rate_rad_s: c(0.8), heading }
    }
}

impl<T: Real> Trajectory<T> for Circle<T> {
    fn sample(&self, t: T) -> Reference<T> {
        let (r, w) = (self.radius_m, self.angular_rate_rad_s);
        let (s, co) = (w * t).sincos();
        let (th, thd) = match self.heading {
            HeadingMode::Fixed(h) => (h, T::zero()),
            HeadingMode::AlongPath => (w * t, w),
        };
        Reference {
            pose_world: Vector3::new(self.center_m[0] + r * s, self.center_m[1] - r * co, th),
            velocity_world: Vector3::new(r * w * co, r * w * s, thd),
            accel_world: Vector3::new(-r * w * w * s, r * w * w * co, T::zero()),
        }
    }
}

/// A straight line from a start pose along a direction, speeding up smoothly from rest to a
/// cruise speed and holding it; the heading stays constant.
///
/// During the ramp (`0 ≤ t < T_r`) the speed is `V (t/T_r − sin(2π t/T_r)/(2π))`: the
/// acceleration `(V/T_r)(1 − cos(2π t/T_r))` starts and ends at zero and peaks at `2V/T_r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StraightLine<T: Real> {
    start_pose: Vector3<T>,
    direction_rad: T,
    direction: [T; 2],
    speed_m_s: T,
    ramp_s: T,
}

impl<T: Real> StraightLine<T> {
    /// The cruise speed, m/s.
    pub fn speed_m_s(&self) -> T {
        self.speed_m_s
    }

    /// What it was made of: start pose, direction (rad), cruise speed (m/s), ramp (s).
    pub fn parts(&self) -> (Vector3<T>, T, T, T) {
        (self.start_pose, self.direction_rad, self.speed_m_s, self.ramp_s)
    }

    /// A line from `start_pose` (x, y in ±1e5 m, θ in ±1e4 rad; θ is kept throughout) along
    /// `direction_rad` (world frame), reaching `speed_m_s` [0, 100] after `ramp_s` [0, 1e4]
    /// seconds (0: a step in speed).
    pub fn new(start_pose: Vector3<T>, direction_rad: T, speed_m_s: T, ramp_s: T) -> Result<Self, ParamError> {
        for (i, f) in ["start_pose[0]", "start_pose[1]", "start_pose[2]"].into_iter().enumerate() {
            let max = if i < 2 { 1e5 } else { 1e4 };
            check(f, start_pose[i].as_f64(), if i < 2 { "m" } else { "rad" }, Domain::Closed { min: -max, max })?;
        }
        check("direction_rad", direction_rad.as_f64(), "rad", Domain::Closed { min: -1e4, max: 1e4 })?;
        check("speed_m_s", speed_m_s.as_f64(), "m/s", Domain::Closed { min: 0.0, max: 100.0 })?;
        check("ramp_s", ramp_s.as_f64(), "s", Domain::Closed { min: 0.0, max: 1e4 })?;
        let (s, co) = direction_rad.sincos();
        Ok(Self { start_pose, direction_rad, direction: [co, s], speed_m_s, ramp_s })
    }

    /// Distance along the line, speed and acceleration at `t`.
    fn progress(&self, t: T) -> (T, T, T) {
        let v = self.speed_m_s;
        let tr = self.ramp_s;
        if t <= T::zero() {
            return (T::zero(), T::zero(), T::zero());
        }
        if t >= tr {
            return (v * (tr / c(2.0) + (t - tr)), v, T::zero());
        }
        let k = T::two_pi() / tr;
        let (s, co) = (k * t).sincos();
        let dist = v * (t * t / (c::<T>(2.0) * tr) + (co - T::one()) / (k * k * tr));
        let speed = v * (t / tr - s / (k * tr));
        let accel = v / tr * (T::one() - co);
        (dist, speed, accel)
    }
}

impl<T: Real> Trajectory<T> for StraightLine<T> {
    fn sample(&self, t: T) -> Reference<T> {
        let (d, v, a) = self.progress(t);
        let [dx, dy] = self.direction;
        Reference {
            pose_world: self.start_pose + Vector3::new(dx * d, dy * d, T::zero()),
            velocity_world: Vector3::new(dx * v, dy * v, T::zero()),
            accel_world: Vector3::new(dx * a, dy * a, T::zero()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Velocity and acceleration must be the time derivatives of pose and velocity.
    fn check_derivatives<Tr: Trajectory<f64>>(tr: &Tr, t_end: f64) {
        let h = 1e-5;
        let mut t = 0.013;
        while t < t_end {
            let a = tr.sample(t - h);
            let b = tr.sample(t + h);
            let m = tr.sample(t);
            let vel = (b.pose_world - a.pose_world) / (2.0 * h);
            let acc = (b.velocity_world - a.velocity_world) / (2.0 * h);
            assert!((vel - m.velocity_world).norm() < 1e-7, "t={t}: velocity {vel} vs {}", m.velocity_world);
            assert!((acc - m.accel_world).norm() < 1e-6, "t={t}: accel {acc} vs {}", m.accel_world);
            t += 0.0917;
        }
    }

    #[test]
    fn circle_follows_eq_21() {
        let c = Circle::<f64>::paper(HeadingMode::Fixed(0.0));
        let r0 = c.sample(0.0);
        assert_eq!(r0.pose_world, Vector3::new(0.0, -0.5, 0.0));
        assert!((r0.velocity_world - Vector3::new(0.4, 0.0, 0.0)).norm() < 1e-15);
        let t = 1.3;
        let r = c.sample(t);
        assert!((r.pose_world.x - 0.5 * (0.8 * t).sin()).abs() < 1e-15);
        assert!((r.pose_world.y + 0.5 * (0.8 * t).cos()).abs() < 1e-15);
        check_derivatives(&c, 10.0);
        check_derivatives(&Circle::<f64>::paper(HeadingMode::AlongPath), 10.0);
        assert!((Circle::<f64>::paper(HeadingMode::AlongPath).sample(2.0).pose_world.z - 1.6).abs() < 1e-15);
    }

    #[test]
    fn straight_line_ramps_smoothly_then_cruises() {
        let l = StraightLine::new(Vector3::new(0.0, 0.0, 0.0), 0.0, 1.5, 2.0).unwrap();
        check_derivatives(&l, 4.0);
        let end = l.sample(2.0);
        assert!((end.velocity_world.x - 1.5).abs() < 1e-12);
        assert!(end.accel_world.x.abs() < 1e-12);
        assert!((end.pose_world.x - 1.5).abs() < 1e-12, "V T_r / 2");
        let mid = l.sample(1.0);
        assert!((mid.accel_world.x - 1.5).abs() < 1e-12, "peak 2V/T_r");
        assert!((l.sample(3.0).pose_world.x - 3.0).abs() < 1e-12);
        // along another direction
        let l = StraightLine::new(Vector3::new(1.0, 2.0, 0.3), core::f64::consts::FRAC_PI_2, 1.0, 0.0).unwrap();
        let r = l.sample(2.0);
        assert!((r.pose_world - Vector3::new(1.0, 4.0, 0.3)).norm() < 1e-12);
    }

    #[test]
    fn bad_trajectories_are_rejected() {
        assert_eq!(Circle::<f64>::new([0.0, 0.0], -1.0, 0.8, HeadingMode::AlongPath).unwrap_err().field, "radius_m");
        assert_eq!(Circle::<f64>::new([0.0, 0.0], 1.0, f64::NAN, HeadingMode::AlongPath).unwrap_err().field, "angular_rate_rad_s");
        assert_eq!(StraightLine::<f64>::new(Vector3::zeros(), 0.0, 1.0, -1.0).unwrap_err().field, "ramp_s");
        assert_eq!(StraightLine::<f64>::new(Vector3::zeros(), 0.0, -1.0, 1.0).unwrap_err().field, "speed_m_s");
    }
}

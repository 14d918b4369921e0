//! Following commanded twists: the reference of a robot driven by a teleoperator or a
//! navigation stack (ROS 2's `/cmd_vel`), for the same controllers that follow a path.
//!
//! A command is a body twist `(V_x m/s, V_y m/s, ω rad/s)`. The reference moves at the latest
//! command, reached within the acceleration limits (so the controller's feedforward sees a
//! motion it can follow), and comes to rest when no command has arrived for `timeout_s` (0.5 s,
//! as ros2_controllers' drive controllers). Each period [`TwistFollow::advance`] integrates
//! the reference along the exact arc of its twist and keeps it on a leash to the estimate: a
//! robot that is pushed, blocked or saturated is not chased by a reference running away
//! (the controller would answer the whole gap at once when it came free).
//!
//! No allocation, no panics; a command that is not finite is refused and the previous one
//! kept, and one beyond the speed limits is scaled into them (its direction kept) and said so.

use nalgebra::Vector3;

use crate::error::{Domain, ParamError, check};
use crate::odometry::integrate_twist;
use crate::real::Real;
use crate::state::Estimate;
use crate::trajectory::{Reference, Trajectory};

/// How a commanded twist may be followed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwistLimits<T: Real> {
    /// Largest translation speed, m/s (0, 100].
    pub max_speed_m_s: T,
    /// Largest yaw rate, rad/s (0, 1e3].
    pub max_rate_rad_s: T,
    /// Largest translational acceleration of the reference, m/s² (0, 1e3].
    pub max_accel_m_s2: T,
    /// Largest angular acceleration, rad/s² (0, 1e4].
    pub max_alpha_rad_s2: T,
    /// Without a command for this long the reference comes to rest, s (0, 1e3].
    pub timeout_s: T,
    /// The reference is kept within this distance of the estimate, m (0, 1e3].
    pub leash_m: T,
    /// And within this heading of it, rad (0, 1e3].
    pub leash_rad: T,
}

impl<T: Real> Default for TwistLimits<T> {
    /// What the paper's robot follows at 24 V with room for feedback: 1 m/s, 4 rad/s,
    /// 1.5 m/s², 15 rad/s²; ros2_controllers' 0.5 s timeout; a leash of 0.1 m and 0.3 rad.
    fn default() -> Self {
        Self {
            max_speed_m_s: T::lit(1.0),
            max_rate_rad_s: T::lit(4.0),
            max_accel_m_s2: T::lit(1.5),
            max_alpha_rad_s2: T::lit(15.0),
            timeout_s: T::lit(0.5),
            leash_m: T::lit(0.1),
            leash_rad: T::lit(0.3),
        }
    }
}

impl<T: Real> TwistLimits<T> {
    /// Every limit checked against its range.
    pub fn validate(&self) -> Result<(), ParamError> {
        let closed = |max: f64| Domain::Closed { min: 0.0, max };
        for (field, v, unit, max) in [
            ("max_speed_m_s", self.max_speed_m_s, "m/s", 100.0),
            ("max_rate_rad_s", self.max_rate_rad_s, "rad/s", 1e3),
            ("max_accel_m_s2", self.max_accel_m_s2, "m/s^2", 1e3),
            ("max_alpha_rad_s2", self.max_alpha_rad_s2, "rad/s^2", 1e4),
            ("timeout_s", self.timeout_s, "s", 1e3),
            ("leash_m", self.leash_m, "m", 1e3),
            ("leash_rad", self.leash_rad, "rad", 1e3),
        ] {
            check(field, v.as_f64(), unit, Domain::Positive)?;
            check(field, v.as_f64(), unit, closed(max))?;
        }
        Ok(())
    }
}

/// What became of a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommandOutcome<T: Real> {
    /// Taken as given.
    Accepted,
    /// Beyond the speed or rate limit: scaled by this factor (< 1) into it.
    Clipped {
        /// The factor.
        factor: T,
    },
    /// Not finite (component 0..3): refused, the previous command kept.
    Refused {
        /// Which component.
        which: usize,
    },
}

/// A reference driven by commanded body twists; see the [module](self).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwistFollow<T: Real> {
    limits: TwistLimits<T>,
    /// Time of the last [`TwistFollow::advance`], s.
    t_s: T,
    pose_world: Vector3<T>,
    twist_body: Vector3<T>,
    accel_world: Vector3<T>,
    target_body: Vector3<T>,
    last_command_s: Option<T>,
}

impl<T: Real> TwistFollow<T> {
    /// At rest at `pose_world` at time `t_s`.
    pub fn new(pose_world: Vector3<T>, t_s: T, limits: TwistLimits<T>) -> Result<Self, ParamError> {
        limits.validate()?;
        for (field, v) in [("pose[0]", pose_world.x), ("pose[1]", pose_world.y), ("pose[2]", pose_world.z), ("t_s", t_s)] {
            check(field, v.as_f64(), "", Domain::Closed { min: -1e9, max: 1e9 })?;
        }
        let z = Vector3::zeros();
        Ok(Self { limits, t_s, pose_world, twist_body: z, accel_world: z, target_body: z, last_command_s: None })
    }

    /// The limits.
    pub fn limits(&self) -> &TwistLimits<T> {
        &self.limits
    }

    /// Back at rest at `pose_world`, time `t_s`, no command.
    pub fn restart(&mut self, pose_world: Vector3<T>, t_s: T) {
        let z = Vector3::zeros();
        (self.pose_world, self.t_s, self.twist_body, self.accel_world, self.target_body, self.last_command_s) =
            (pose_world, t_s, z, z, z, None);
    }

    /// A new command at `t_s`: the body twist to move at (V_x, V_y m/s; ω rad/s).
    pub fn command(&mut self, t_s: T, twist_body: Vector3<T>) -> CommandOutcome<T> {
        if let Some(which) = twist_body.iter().position(|v| !v.is_finite()) {
            return CommandOutcome::Refused { which };
        }
        if !t_s.is_finite() {
            return CommandOutcome::Refused { which: 3 };
        }
        // the norm without overflow (a command of 1e300 m/s is clipped, not turned into 0)
        let big = twist_body.x.abs().max(twist_body.y.abs());
        let speed = if big > T::zero() { big * (twist_body.xy() / big).norm() } else { T::zero() };
        let rate = twist_body.z.abs();
        let mut factor = T::one();
        if speed > self.limits.max_speed_m_s {
            factor = factor.min(self.limits.max_speed_m_s / speed);
        }
        if rate > self.limits.max_rate_rad_s {
            factor = factor.min(self.limits.max_rate_rad_s / rate);
        }
        self.target_body = twist_body * factor;
        self.last_command_s = Some(t_s);
        if factor < T::one() { CommandOutcome::Clipped { factor } } else { CommandOutcome::Accepted }
    }

    /// The twist the reference heads for now: the last command, or rest once it is older than
    /// the timeout.
    pub fn target_at(&self, t_s: T) -> Vector3<T> {
        match self.last_command_s {
            Some(at) if t_s - at <= self.limits.timeout_s && t_s >= at => self.target_body,
            _ => Vector3::zeros(),
        }
    }

    /// Whether the commands have stopped (none yet, or the last older than the timeout).
    pub fn timed_out(&self, t_s: T) -> bool {
        self.last_command_s.is_none_or(|at| t_s - at > self.limits.timeout_s || t_s < at)
    }

    /// The reference's body twist now (V_x, V_y m/s; ω rad/s).
    pub fn twist_body(&self) -> Vector3<T> {
        self.twist_body
    }

    /// Moves the reference on to `t_s` (a time that goes back restarts it at the estimate)
    /// and keeps it within the leash of `estimate`.
    pub fn advance_to(&mut self, t_s: T, estimate: Option<&Estimate<T>>) {
        if !t_s.is_finite() {
            return;
        }
        if t_s < self.t_s {
            // a clock that jumped back: start again where the robot is
            let pose = estimate.map_or(self.pose_world, |e| e.pose_world);
            self.restart(pose, t_s);
            return;
        }
        let dt = t_s - self.t_s;
        if dt > T::zero() {
            let target = self.target_at(t_s);
            let d = target - self.twist_body;
            let (lin, ang) = (d.xy().norm(), d.z.abs());
            let (a_max, al_max) = (self.limits.max_accel_m_s2 * dt, self.limits.max_alpha_rad_s2 * dt);
            let sl = if lin > a_max { a_max / lin } else { T::one() };
            let sa = if ang > al_max { al_max / ang } else { T::one() };
            let step = Vector3::new(d.x * sl, d.y * sl, d.z * sa);
            // along the arc at the mean of the old and new twists (exact for a constant one)
            let half = T::lit(0.5);
            let mean = self.twist_body + step * half;
            self.pose_world = integrate_twist(&self.pose_world, &mean, dt);
            self.twist_body += step;
            // world acceleration: R (v̇_body + ω × v_body)
            let (v, a) = (self.twist_body, step / dt);
            let (s, c) = self.pose_world.z.sincos();
            let (ax, ay) = (a.x - v.z * v.y, a.y + v.z * v.x);
            self.accel_world = Vector3::new(c * ax - s * ay, s * ax + c * ay, a.z);
            self.t_s = t_s;
        }
        if let Some(e) = estimate.filter(|e| e.pose_world.iter().all(|v| v.is_finite())) {
            let off = self.pose_world.xy() - e.pose_world.xy();
            let dist = off.norm();
            if dist > self.limits.leash_m {
                let pulled = e.pose_world.xy() + off * (self.limits.leash_m / dist);
                self.pose_world.x = pulled.x;
                self.pose_world.y = pulled.y;
            }
            let dth = self.pose_world.z - e.pose_world.z;
            if dth.abs() > self.limits.leash_rad {
                self.pose_world.z = e.pose_world.z + self.limits.leash_rad * dth.signum();
            }
        }
    }

    /// The reference's world velocity now.
    fn velocity_world(&self) -> Vector3<T> {
        let (s, c) = self.pose_world.z.sincos();
        let v = self.twist_body;
        Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
    }
}

impl<T: Real> Trajectory<T> for TwistFollow<T> {
    /// The reference as of the last [`TwistFollow::advance_to`], its pose carried on at its
    /// velocity to `t_s` (the loop advances it to each period's time first, so this is exact).
    fn sample(&self, t_s: T) -> Reference<T> {
        let v = self.velocity_world();
        let dt = t_s - self.t_s;
        Reference { pose_world: self.pose_world + v * dt, velocity_world: v, accel_world: self.accel_world }
    }

    fn advance(&mut self, t_s: T, estimate: &Estimate<T>) {
        self.advance_to(t_s, Some(estimate));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> TwistLimits<f64> {
        TwistLimits { max_speed_m_s: 1.5, max_rate_rad_s: 6.0, max_accel_m_s2: 2.0, max_alpha_rad_s2: 20.0, ..Default::default() }
    }

    fn at(pose: Vector3<f64>) -> Estimate<f64> {
        Estimate { pose_world: pose, twist_body: Vector3::zeros() }
    }

    #[test]
    fn a_constant_command_is_reached_at_the_acceleration_limit_and_followed_along_its_arc() {
        let mut f = TwistFollow::new(Vector3::zeros(), 0.0, limits()).unwrap();
        assert_eq!(f.command(0.0, Vector3::new(1.0, 0.0, 0.0)), CommandOutcome::Accepted);
        let dt = 1e-3;
        let mut t = 0.0;
        // 1 m/s at 2 m/s²: 0.5 s of ramp, 0.25 m covered
        for _ in 0..500 {
            t += dt;
            f.command(t, Vector3::new(1.0, 0.0, 0.0));
            f.advance_to(t, None);
        }
        let r = f.sample(t);
        assert!((r.velocity_world.x - 1.0).abs() < 1e-9, "{r:?}");
        assert!((r.pose_world.x - 0.25).abs() < 1e-9, "{r:?}");
        // mid-ramp the acceleration is the limit
        let mut g = TwistFollow::new(Vector3::zeros(), 0.0, limits()).unwrap();
        g.command(0.0, Vector3::new(0.0, 1.0, 0.0));
        g.advance_to(0.1, None);
        let r = g.sample(0.1);
        assert!((r.accel_world.y - 2.0).abs() < 1e-9 && (r.velocity_world.y - 0.2).abs() < 1e-12, "{r:?}");
        // turning at 1 rad/s while moving at 0.5 m/s forward: a circle of 0.5 m radius, and
        // the reference's acceleration is the centripetal ω v
        let mut h =
            TwistFollow::new(Vector3::zeros(), 0.0, TwistLimits { max_accel_m_s2: 1e3, max_alpha_rad_s2: 1e4, ..limits() }).unwrap();
        let mut t = 0.0;
        for _ in 0..3142 {
            t += dt;
            h.command(t, Vector3::new(0.5, 0.0, 1.0));
            h.advance_to(t, None);
        }
        let r = h.sample(t);
        // half a turn: at (0, 1) m, heading π, within the first step's ramp
        assert!(r.pose_world.x.abs() < 2e-3 && (r.pose_world.y - 1.0).abs() < 2e-3, "{r:?}");
        assert!((r.accel_world.xy().norm() - 0.5).abs() < 1e-9, "{r:?}");
    }

    #[test]
    fn commands_that_stop_bring_the_reference_to_rest_after_the_timeout() {
        let mut f = TwistFollow::new(Vector3::zeros(), 0.0, limits()).unwrap();
        f.command(0.0, Vector3::new(0.0, 0.0, 2.0));
        let mut t = 0.0;
        while t < 0.45 {
            t += 1e-3;
            f.advance_to(t, None);
        }
        assert!(!f.timed_out(t) && (f.twist_body().z - 2.0).abs() < 1e-9, "{:?}", f.twist_body());
        // past 0.5 s without a command: rest, at the angular acceleration limit (0.1 s)
        while t < 0.7 {
            t += 1e-3;
            f.advance_to(t, None);
        }
        assert!(f.timed_out(t) && f.twist_body().norm() < 1e-12, "{:?}", f.twist_body());
        let r = f.sample(t);
        assert_eq!(r.velocity_world, Vector3::zeros());
    }

    #[test]
    fn nonsense_commands_are_refused_or_clipped_and_a_held_robot_keeps_the_reference_on_its_leash() {
        let mut f = TwistFollow::new(Vector3::zeros(), 0.0, limits()).unwrap();
        f.command(0.0, Vector3::new(0.3, 0.0, 0.0));
        assert_eq!(f.command(0.0, Vector3::new(f64::NAN, 0.0, 0.0)), CommandOutcome::Refused { which: 0 });
        assert_eq!(f.command(0.0, Vector3::new(0.0, 0.0, f64::INFINITY)), CommandOutcome::Refused { which: 2 });
        assert_eq!(f.target_at(0.0), Vector3::new(0.3, 0.0, 0.0), "the previous command stays");
        match f.command(0.0, Vector3::new(1e300, 1e300, 0.0)) {
            CommandOutcome::Clipped { factor } => assert!(factor > 0.0 && factor < 1e-299),
            other => panic!("{other:?}"),
        }
        let t = f.target_at(0.0);
        assert!((t.xy().norm() - 1.5).abs() < 1e-9 && (t.x - t.y).abs() < 1e-12, "direction kept: {t}");
        // a robot held at the origin while the reference would run on at 1.5 m/s
        let held = at(Vector3::zeros());
        let mut time = 0.0;
        for _ in 0..3000 {
            time += 1e-3;
            f.command(time, Vector3::new(1.5, 0.0, 0.0));
            f.advance_to(time, Some(&held));
        }
        let r = f.sample(time);
        assert!((r.pose_world.xy().norm() - 0.1).abs() < 1e-9, "on the leash: {r:?}");
        // a clock that jumps back starts again at the robot
        f.advance_to(1.0, Some(&at(Vector3::new(2.0, 1.0, 0.5))));
        let r = f.sample(1.0);
        assert_eq!((r.pose_world, r.velocity_world), (Vector3::new(2.0, 1.0, 0.5), Vector3::zeros()));
        assert!(f.timed_out(1.0));
        // bad limits are refused with the field
        let e = TwistFollow::new(Vector3::zeros(), 0.0, TwistLimits { timeout_s: 0.0, ..limits() }).unwrap_err();
        assert_eq!(e.field, "timeout_s");
    }
}

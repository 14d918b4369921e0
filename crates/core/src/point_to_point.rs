//! A straight move from rest to rest, as fast as the robot can follow it: the heading kept,
//! the speed along the line the fastest that keeps every instant in the [`FeasibleSet`]
//! (voltage with back-EMF, each wheel's grip under load transfer, the margin for feedback).
//!
//! The profile is the time-optimal one on a grid of [`GRID`] steps along the line (TOPP's
//! forward and backward passes): from the start, the largest acceleration the set allows at
//! each speed (the grip at low speed, the voltage with its back-EMF near the top), up to the
//! top speed the voltage allows at no acceleration; back from the goal, the hardest braking;
//! the speed at each step the lesser of the two. Each step is taken at constant acceleration,
//! checked against the set at its slower end's acceleration and both ends' speeds.

use nalgebra::{Vector2, Vector3};

use crate::feasible::FeasibleSet;
use crate::real::Real;
use crate::trajectory::{Reference, Trajectory};

/// Steps of the speed profile along the line.
pub const GRID: usize = 256;

/// Why a move cannot be planned.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The goal is the start (or not finite).
    #[error("the goal must be a finite point away from the start")]
    NoDistance,
    /// The robot cannot even start moving in that direction within its limits.
    #[error("no motion along this direction stays within the voltage and grip limits")]
    Infeasible,
}

/// A straight move at fixed heading, rest to rest, time-optimal (on its grid) within the
/// feasible set. No heap: the profile is [`GRID`] + 1 speeds and times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointToPoint<T: Real> {
    start: Vector3<T>,
    dir: Vector2<T>,
    distance: T,
    /// Speed at each grid point, m/s.
    v: [T; GRID + 1],
    /// Time at each grid point, s.
    t: [T; GRID + 1],
}

impl<T: Real> PointToPoint<T> {
    /// Plans the move from `start_pose` (x m, y m, θ rad; θ is kept) to `goal_m` (x, y) for
    /// the robot of `set`.
    pub fn plan<const N: usize>(set: &FeasibleSet<T, N>, start_pose: Vector3<T>, goal_m: [T; 2]) -> Result<Self, PlanError> {
        let (zero, two) = (T::zero(), T::lit(2.0));
        let d = Vector2::new(goal_m[0] - start_pose.x, goal_m[1] - start_pose.y);
        let distance = d.norm();
        if !(distance.is_finite() && distance > T::lit(1e-9)) {
            return Err(PlanError::NoDistance);
        }
        let dir = d / distance;
        // the direction in the body frame (heading fixed: no rotation)
        let (sn, cs) = start_pose.z.sin_cos();
        let b = Vector3::new(cs * dir.x + sn * dir.y, -sn * dir.x + cs * dir.y, zero);
        let ok = |v: T, a: T| set.check(&(b * v), &(b * a)).is_feasible();
        // the largest x in [0, hi] with ok_at(x), ok_at(0) assumed; bisection to the float
        let largest = |hi: T, ok_at: &dyn Fn(T) -> bool| {
            let (mut lo, mut hi) = (zero, hi);
            if ok_at(hi) {
                return hi;
            }
            for _ in 0..60 {
                let mid = (lo + hi) / two;
                if ok_at(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        };
        if !ok(zero, zero) {
            return Err(PlanError::Infeasible);
        }
        let top = largest(T::lit(100.0), &|v| ok(v, zero));
        if top <= zero {
            return Err(PlanError::Infeasible);
        }
        let accel = |v: T| largest(T::lit(1e3), &|a| ok(v, a));
        let brake = |v: T| largest(T::lit(1e3), &|a| ok(v, -a));
        let ds = distance / T::lit(GRID as f64);
        let mut v = [zero; GRID + 1];
        // forward: the acceleration is the lesser of what the set allows at both ends' speeds
        for i in 0..GRID {
            let a0 = accel(v[i].min(top));
            let guess = (v[i] * v[i] + two * a0 * ds).sqrt().min(top);
            let a = a0.min(accel(guess));
            v[i + 1] = (v[i] * v[i] + two * a * ds).sqrt().min(top);
        }
        // backward from rest at the goal, likewise
        v[GRID] = zero;
        let mut w = zero;
        for i in (0..GRID).rev() {
            let b0 = brake(w.min(top));
            let guess = (w * w + two * b0 * ds).sqrt().min(top);
            let bk = b0.min(brake(guess));
            w = (w * w + two * bk * ds).sqrt().min(top);
            v[i] = v[i].min(w);
        }
        v[0] = zero;
        let mut t = [zero; GRID + 1];
        for i in 0..GRID {
            let sum = v[i] + v[i + 1];
            if sum <= zero {
                return Err(PlanError::Infeasible);
            }
            t[i + 1] = t[i] + two * ds / sum;
        }
        Ok(Self { start: start_pose, dir, distance, v, t })
    }

    /// How long it takes, s.
    pub fn duration_s(&self) -> T {
        self.t[GRID]
    }

    /// The top speed of the move, m/s.
    pub fn peak_speed(&self) -> T {
        self.v.iter().fold(T::zero(), |m, x| m.max(*x))
    }

    /// Distance along the move, speed and acceleration at `t_s` (constant acceleration within
    /// each grid step).
    pub fn along(&self, t_s: T) -> (T, T, T) {
        let zero = T::zero();
        if t_s <= zero {
            return (zero, zero, zero);
        }
        if t_s >= self.t[GRID] {
            return (self.distance, zero, zero);
        }
        // the step holding t_s
        let (mut lo, mut hi) = (0usize, GRID);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.t[mid] <= t_s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let ds = self.distance / T::lit(GRID as f64);
        let (v0, v1) = (self.v[lo], self.v[lo + 1]);
        let a = (v1 * v1 - v0 * v0) / (T::lit(2.0) * ds);
        let tau = t_s - self.t[lo];
        let s = ds * T::lit(lo as f64) + v0 * tau + a * tau * tau / T::lit(2.0);
        (s, v0 + a * tau, a)
    }
}

impl<T: Real> Trajectory<T> for PointToPoint<T> {
    fn sample(&self, t_s: T) -> Reference<T> {
        let (x, v, a) = self.along(t_s);
        let zero = T::zero();
        Reference {
            pose_world: Vector3::new(self.start.x + self.dir.x * x, self.start.y + self.dir.y * x, self.start.z),
            velocity_world: Vector3::new(self.dir.x * v, self.dir.y * v, zero),
            accel_world: Vector3::new(self.dir.x * a, self.dir.y * a, zero),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::Drive;
    use crate::feasible::MotionLimits;
    use crate::geometry::WheelLayout;
    use crate::model::{DynamicModel, ModelVariant};
    use crate::params::RobotParams;

    fn set(mu: f64) -> FeasibleSet<f64, 4> {
        let p = RobotParams::paper();
        let layout = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        let model = DynamicModel::new(&p, &layout, ModelVariant::Consistent).unwrap();
        let limits = MotionLimits {
            voltage_limit_v: 24.0,
            floor_mu: mu,
            cog_height_m: 0.12,
            gravity_m_s2: 9.81,
            roller_grip_ratio: 1.0,
            margin: 0.15,
        };
        FeasibleSet::new(model, Drive::new(&p), layout, limits).unwrap()
    }

    #[test]
    fn the_move_reaches_the_goal_at_rest_and_never_leaves_the_feasible_set() {
        for (mu, goal) in [(1.5, [1.0, 0.5]), (0.3, [2.0, 0.0]), (1.5, [-0.3, 0.0])] {
            let s = set(mu);
            let start = Vector3::new(0.0, 0.0, 0.4);
            let p = PointToPoint::plan(&s, start, goal).unwrap();
            let end = p.sample(p.duration_s());
            assert!((end.pose_world.x - goal[0]).abs() < 1e-9 && (end.pose_world.y - goal[1]).abs() < 1e-9, "{:?}", end.pose_world);
            assert_eq!(end.velocity_world, Vector3::zeros());
            assert_eq!(end.pose_world.z, 0.4, "heading kept");
            // finer than it was planned on: every sample inside, within rounding
            let (sn, cs) = start.z.sin_cos();
            let mut worst: f64 = 0.0;
            let times = (0..=4000).map(|k| p.duration_s() * k as f64 / 4000.0);
            for t in times {
                let r = p.sample(t);
                let vb = Vector3::new(
                    cs * r.velocity_world.x + sn * r.velocity_world.y,
                    -sn * r.velocity_world.x + cs * r.velocity_world.y,
                    0.0,
                );
                let ab = Vector3::new(cs * r.accel_world.x + sn * r.accel_world.y, -sn * r.accel_world.x + cs * r.accel_world.y, 0.0);
                let f = s.check(&vb, &ab);
                worst = worst.max(f.voltage_use.max(f.traction_use));
            }
            assert!(worst <= 1.0 + 1e-3, "mu = {mu}: worst use {worst}");
            // and it uses what it has: one of the limits binds (up to the margin)
            assert!(worst > 0.999, "mu = {mu}: the move is not as fast as it could be ({worst})");
        }
    }

    #[test]
    fn a_slippery_floor_makes_the_move_slower() {
        let start = Vector3::new(0.0, 0.0, 0.0);
        let grippy = PointToPoint::plan(&set(1.5), start, [1.0, 0.0]).unwrap();
        let slippery = PointToPoint::plan(&set(0.1), start, [1.0, 0.0]).unwrap();
        assert!(slippery.duration_s() > grippy.duration_s() * 1.05, "{} vs {}", slippery.duration_s(), grippy.duration_s());
        assert_eq!(PointToPoint::plan(&set(1.5), start, [0.0, 0.0]).unwrap_err(), PlanError::NoDistance);
    }
}

//! Replanning in the loop: each control period the reference comes from the current plan, and
//! the plan is made afresh from the measured state when the robot is off it.
//!
//! A replan from a state on the plan is the plan's remainder (a test checks, to 1 % of the
//! move, and that it does not pass the goal), so replanning while on the plan would change
//! nothing but cost a plan each period. The replanner therefore checks the measured state
//! against the plan (a sample: nanoseconds) and replans only when it is further off than
//! [`Tolerance`]: after a push, a slip, a bump. The new plan starts at the measured pose and
//! twist, so the controller follows it from there instead of fighting back to the old one;
//! it ends at the goal at rest, without the overshoot a replanned bang-bang shows when its
//! plan from a moving start is not its own remainder.

use nalgebra::Vector3;

use super::feasible::FeasibleSet;
use super::point_to_point::{PointToPoint, State};
use super::timing::PlanError;
use crate::real::Real;
use crate::trajectory::{Reference, Trajectory};

/// How far off the plan the measured state may be before the plan is made afresh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance<T: Real> {
    /// Position, m.
    pub position_m: T,
    /// Heading, rad.
    pub heading_rad: T,
    /// Translation speed, m/s.
    pub speed_m_s: T,
}

impl<T: Real> Default for Tolerance<T> {
    /// 1 cm, 0.05 rad, 0.1 m/s: beyond what the controllers here leave when nothing disturbs
    /// them (under 1 mm and 0.01 m/s on the shipped moves).
    fn default() -> Self {
        Self { position_m: T::lit(0.01), heading_rad: T::lit(0.05), speed_m_s: T::lit(0.1) }
    }
}

impl<T: Real> Tolerance<T> {
    /// Whether `measured` (world-frame pose and twist) is off the reference `on` by more than
    /// this, in position, heading or translation speed.
    pub fn exceeded(&self, on: &Reference<T>, measured: &State<T>) -> bool {
        (on.pose_world.xy() - measured.pose.xy()).norm() > self.position_m
            || (on.pose_world.z - measured.pose.z).abs() > self.heading_rad
            || (on.velocity_world.xy() - measured.twist.xy()).norm() > self.speed_m_s
    }
}

/// A point-to-point move replanned from the measured state when the robot is off it.
#[derive(Debug, Clone, PartialEq)]
pub struct Replanner<T: Real, const N: usize> {
    set: FeasibleSet<T, N>,
    goal: State<T>,
    plan: PointToPoint<T>,
    started_s: T,
    tolerance: Tolerance<T>,
    replans: usize,
}

impl<T: Real, const N: usize> Replanner<T, N> {
    /// The move from `start` at time `t_s` to `goal` within `set`.
    pub fn new(set: FeasibleSet<T, N>, start: &State<T>, goal: State<T>, tolerance: Tolerance<T>, t_s: T) -> Result<Self, PlanError> {
        let plan = PointToPoint::plan(&set, start, &goal)?;
        Ok(Self { set, goal, plan, started_s: t_s, tolerance, replans: 0 })
    }

    /// The reference at `t_s` for a robot measured at `measured` (world-frame pose and twist):
    /// the current plan's, or a new plan's start when the robot is off the current one by more
    /// than the tolerance (warm-started from the current one, [`PointToPoint::replan`]; a plan
    /// that cannot be made leaves the current one in place).
    pub fn reference(&mut self, t_s: T, measured: &State<T>) -> Reference<T> {
        let elapsed = t_s - self.started_s;
        let r = self.plan.sample(elapsed);
        if self.tolerance.exceeded(&r, measured)
            && let Ok(p) = PointToPoint::replan(&self.set, measured, &self.goal, &self.plan, elapsed)
        {
            self.plan = p;
            self.started_s = t_s;
            self.replans += 1;
            return self.plan.sample(T::zero());
        }
        r
    }

    /// How many times the plan was made afresh.
    pub fn replans(&self) -> usize {
        self.replans
    }

    /// The current plan and when it started, s.
    pub fn plan(&self) -> (&PointToPoint<T>, T) {
        (&self.plan, self.started_s)
    }
}

/// The world-frame state of an estimate (pose, body twist).
pub fn world_state<T: Real>(pose_world: &Vector3<T>, twist_body: &Vector3<T>) -> State<T> {
    let (sn, cs) = pose_world.z.sin_cos();
    let v = twist_body;
    State { pose: *pose_world, twist: Vector3::new(cs * v.x - sn * v.y, sn * v.x + cs * v.y, v.z) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set() -> FeasibleSet<f64, 4> {
        crate::plan::timing::tests::paper_set(1.0, 0.15, 1.0)
    }

    #[test]
    fn on_the_plan_nothing_is_replanned_and_off_it_the_new_plan_starts_where_the_robot_is() {
        let goal = State::at_rest(Vector3::new(1.0, 0.5, 0.3));
        let mut r = Replanner::new(set(), &State::at_rest(Vector3::zeros()), goal, Tolerance::default(), 0.0).unwrap();
        let d = r.plan().0.duration_s();
        // following the plan exactly: every reference is the plan's, no replan
        for k in 0..=100 {
            let t = d * k as f64 / 100.0;
            let want = r.plan().0.sample(t);
            let got = r.reference(t, &State { pose: want.pose_world, twist: want.velocity_world });
            assert_eq!(got, want);
        }
        assert_eq!(r.replans(), 0);
        // pushed 3 cm sideways at a third of the way: one replan, from there
        let t = d / 3.0;
        let on = r.plan().0.sample(t);
        let pushed = State { pose: on.pose_world + Vector3::new(0.0, -0.03, 0.0), twist: on.velocity_world };
        let got = r.reference(t, &pushed);
        assert_eq!(r.replans(), 1);
        assert!((got.pose_world - pushed.pose).norm() < 1e-12 && (got.velocity_world - pushed.twist).norm() < 1e-9, "{got:?}");
        let (plan, started) = r.plan();
        assert_eq!(started, t);
        assert!((plan.sample(plan.duration_s()).pose_world - goal.pose).norm() < 1e-9, "the new plan ends at the goal");
    }
}

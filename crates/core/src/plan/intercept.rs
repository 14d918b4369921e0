//! Moving goals: a goal that moves (a ball rolling across the field, to be met with a given
//! heading), seen afresh at the goal stream's rate and planned to each time it is seen.
//!
//! The robot is told where the goal is and how fast it moves, now; it predicts it at constant
//! velocity (what a vision or AI stream gives) and plans the fastest feasible move that meets
//! the prediction at the plan's own end, moving with it. The meeting time is a fixed point
//! (the aim depends on the plan's duration, the duration on the aim): the first plan is made
//! again from its own duration while that moves by more than 2 %; at a sighting the last plan's
//! remaining time is the guess and one plan is made (each costs tens of milliseconds; the next
//! sighting corrects what one leaves). When the goal does not do
//! what was predicted (a rolling ball slows), each new sighting moves the aim, and the move is
//! planned afresh from the plan's own state (or from the robot's, when it is off the plan by
//! more than the [`Tolerance`]), so the robot is led to where the goal will really be.
//!
//! Once the plan has ended the robot is with the goal; the reference then follows the last
//! sighting at its velocity until the next one.

use nalgebra::{Vector2, Vector3};

use super::feasible::FeasibleSet;
use super::online::Tolerance;
use super::point_to_point::{PointToPoint, State};
use super::timing::PlanError;
use crate::error::{Domain, ParamError, check};
use crate::real::Real;
use crate::trajectory::{Reference, Trajectory};

/// A goal moving on the floor as a ball rolls: along a straight line, slowing at a constant
/// rate until it stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MovingGoal<T: Real> {
    /// Where it is at `t = 0`, m (world).
    pub position_m: Vector2<T>,
    /// Its velocity at `t = 0`, m/s (world).
    pub velocity_m_s: Vector2<T>,
    /// How fast it slows along its path until it stops (a ball's rolling resistance), m/s²,
    /// ≥ 0.
    pub deceleration_m_s2: T,
    /// The heading the robot is to meet it with, rad.
    pub heading_rad: T,
}

impl<T: Real> MovingGoal<T> {
    /// Every rule about a moving goal: its position within 100 km, its velocity within
    /// 100 m/s a component, its deceleration in [0, 100] m/s², its heading within 10⁴ rad (the
    /// fields named as a file names them).
    pub fn validate(&self) -> Result<(), ParamError> {
        let (p, v) = (&self.position_m, &self.velocity_m_s);
        for (field, value, unit, max) in [
            ("goal_pose[0]", p.x, "m", 1e5),
            ("goal_pose[1]", p.y, "m", 1e5),
            ("goal_pose[2]", self.heading_rad, "rad", 1e4),
            ("velocity_m_s[0]", v.x, "m/s", 100.0),
            ("velocity_m_s[1]", v.y, "m/s", 100.0),
        ] {
            check(field, value.as_f64(), unit, Domain::Closed { min: -max, max })?;
        }
        check("deceleration_m_s2", self.deceleration_m_s2.as_f64(), "m/s^2", Domain::Closed { min: 0.0, max: 100.0 })
    }

    /// Where it is and how fast it moves at `t_s` (≥ 0), world frame.
    pub fn at(&self, t_s: T) -> (Vector2<T>, Vector2<T>) {
        let v0 = self.velocity_m_s.norm();
        let t = t_s.max(T::zero());
        if v0 == T::zero() || self.deceleration_m_s2 == T::zero() {
            return (self.position_m + self.velocity_m_s * t, self.velocity_m_s);
        }
        let unit = self.velocity_m_s / v0;
        let tau = t.min(v0 / self.deceleration_m_s2);
        let s = v0 * tau - T::lit(0.5) * self.deceleration_m_s2 * tau * tau;
        (self.position_m + unit * s, unit * (v0 - self.deceleration_m_s2 * tau))
    }
}

/// What the robot is told of a moving goal at one time: where it is and how fast it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting<T: Real> {
    /// When it was seen, s.
    pub t_s: T,
    /// Where, m (world).
    pub position_m: Vector2<T>,
    /// Its velocity, m/s (world).
    pub velocity_m_s: Vector2<T>,
}

impl<T: Real> Sighting<T> {
    /// The goal of `goal` as seen at `t_s`.
    pub fn of(goal: &MovingGoal<T>, t_s: T) -> Self {
        let (position_m, velocity_m_s) = goal.at(t_s);
        Self { t_s, position_m, velocity_m_s }
    }

    /// Where it will be at `t_s` at constant velocity, with heading `heading_rad`, moving with it.
    fn predicted(&self, t_s: T, heading_rad: T) -> State<T> {
        let p = self.position_m + self.velocity_m_s * (t_s - self.t_s);
        State { pose: Vector3::new(p.x, p.y, heading_rad), twist: Vector3::new(self.velocity_m_s.x, self.velocity_m_s.y, T::zero()) }
    }
}

/// Plans tried at most for the meeting time's fixed point: at the start, and at each sighting
/// (where the last plan's remaining time is already close: a plan from a moving start to a
/// moving goal costs tens of milliseconds, and the next sighting corrects what one leaves).
const FIRST_ITERATIONS: usize = 4;
const SIGHTING_ITERATIONS: usize = 1;

/// A move to meet a moving goal, planned afresh at each sighting.
#[derive(Debug, Clone, PartialEq)]
pub struct Interceptor<T: Real, const N: usize> {
    set: FeasibleSet<T, N>,
    heading_rad: T,
    tolerance: Tolerance<T>,
    plan: PointToPoint<T>,
    started_s: T,
    seen: Sighting<T>,
    replans: usize,
    refused: usize,
}

impl<T: Real, const N: usize> Interceptor<T, N> {
    /// The move from `start` at `seen.t_s` to meet the goal `seen` with heading `heading_rad`,
    /// within `set`; replanned from the robot's state when it is off the plan by more than
    /// `tolerance`.
    pub fn new(
        set: FeasibleSet<T, N>,
        start: &State<T>,
        seen: Sighting<T>,
        heading_rad: T,
        tolerance: Tolerance<T>,
    ) -> Result<Self, PlanError> {
        let plan = meeting(&set, start, &seen, heading_rad, None)?;
        Ok(Self::following(set, plan, seen, heading_rad, tolerance))
    }

    /// [`Interceptor::new`] with its first plan already made (`plan`, the move `new` makes from
    /// the same start to `seen`, started at `seen.t_s`).
    pub fn following(set: FeasibleSet<T, N>, plan: PointToPoint<T>, seen: Sighting<T>, heading_rad: T, tolerance: Tolerance<T>) -> Self {
        Self { set, heading_rad, tolerance, plan, started_s: seen.t_s, seen, replans: 0, refused: 0 }
    }

    /// The reference at `t_s` for a robot measured at `measured` (world-frame pose and twist),
    /// with a new sighting of the goal if one came this period. A plan that cannot be made
    /// (the goal out of reach, or already met) leaves the current one in place.
    pub fn reference(&mut self, t_s: T, measured: &State<T>, sighting: Option<Sighting<T>>) -> Reference<T> {
        if let Some(seen) = sighting {
            self.seen = seen;
            let remaining = self.plan.duration_s() - (t_s - self.started_s);
            // while the plan runs: planned afresh to the new aim, from the plan's own state
            // unless the robot is off it; once it has ended the robot is with the goal
            if remaining > T::zero() {
                let on = self.plan.sample(t_s - self.started_s);
                let from = if self.tolerance.exceeded(&on, measured) {
                    *measured
                } else {
                    State { pose: on.pose_world, twist: on.velocity_world }
                };
                match meeting(&self.set, &from, &seen, self.heading_rad, Some((&self.plan, t_s - self.started_s))) {
                    Ok(p) => {
                        self.plan = p;
                        self.started_s = t_s;
                        self.replans += 1;
                    }
                    Err(_) => self.refused += 1,
                }
            }
        }
        let elapsed = t_s - self.started_s;
        if elapsed <= self.plan.duration_s() {
            return self.plan.sample(elapsed);
        }
        // met: with the goal as last seen, at its velocity
        let at = self.seen.predicted(t_s, self.heading_rad);
        Reference { pose_world: at.pose, velocity_world: at.twist, accel_world: Vector3::zeros() }
    }

    /// How many times the move was planned afresh (not counting the first plan).
    pub fn replans(&self) -> usize {
        self.replans
    }

    /// How many sightings no plan could be made for (the current one was kept).
    pub fn refused(&self) -> usize {
        self.refused
    }

    /// The current plan and when it started, s.
    pub fn plan(&self) -> (&PointToPoint<T>, T) {
        (&self.plan, self.started_s)
    }
}

/// The fastest move from `from` that ends where `seen` predicts the goal at the move's end,
/// moving with it: the meeting time by fixed-point iteration from the last plan's remaining
/// time (`last`: that plan and the time into it, which warm-starts the search,
/// [`PointToPoint::replan`]), or from the move to where the goal is now.
fn meeting<T: Real, const N: usize>(
    set: &FeasibleSet<T, N>,
    from: &State<T>,
    seen: &Sighting<T>,
    heading_rad: T,
    last: Option<(&PointToPoint<T>, T)>,
) -> Result<PointToPoint<T>, PlanError> {
    let t0 = seen.t_s;
    let (mut lead, mut best) = match last {
        Some((plan, elapsed)) => {
            let remaining = plan.duration_s() - elapsed;
            (remaining, PointToPoint::replan(set, from, &seen.predicted(t0 + remaining, heading_rad), plan, elapsed)?)
        }
        None => {
            let lead = PointToPoint::plan(set, from, &seen.predicted(t0, heading_rad))?.duration_s();
            (lead, PointToPoint::plan(set, from, &seen.predicted(t0 + lead, heading_rad))?)
        }
    };
    let iterations = if last.is_some() { SIGHTING_ITERATIONS } else { FIRST_ITERATIONS };
    for _ in 1..iterations {
        let d = best.duration_s();
        if (d - lead).abs() <= T::lit(0.02) * lead.max(T::lit(0.01)) {
            break;
        }
        lead = d;
        best = PointToPoint::plan(set, from, &seen.predicted(t0 + lead, heading_rad))?;
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::body_motion;
    use crate::plan::timing::tests::{paper_set, worst_use};

    fn ball(deceleration: f64) -> MovingGoal<f64> {
        MovingGoal {
            position_m: Vector2::new(1.5, 1.0),
            velocity_m_s: Vector2::new(-0.2, -0.6),
            deceleration_m_s2: deceleration,
            heading_rad: 0.5,
        }
    }

    #[test]
    fn a_goal_outside_its_ranges_is_refused_naming_the_field() {
        assert_eq!(ball(0.3).validate(), Ok(()));
        let field = |g: MovingGoal<f64>| g.validate().unwrap_err().field;
        assert_eq!(field(ball(-0.1)), "deceleration_m_s2");
        assert_eq!(field(MovingGoal { velocity_m_s: Vector2::new(f64::NAN, 0.0), ..ball(0.0) }), "velocity_m_s[0]");
        assert_eq!(field(MovingGoal { velocity_m_s: Vector2::new(0.0, 1e3), ..ball(0.0) }), "velocity_m_s[1]");
        assert_eq!(field(MovingGoal { heading_rad: f64::INFINITY, ..ball(0.0) }), "goal_pose[2]");
    }

    #[test]
    fn a_rolling_goal_slows_to_a_stop_where_the_closed_form_says() {
        let g = ball(0.3);
        let v0 = g.velocity_m_s.norm();
        let stop = v0 / 0.3;
        let (p, v) = g.at(stop + 5.0);
        assert!(v.norm() < 1e-12);
        // s = v₀² / (2a) along the direction it rolls
        let s = (p - g.position_m).norm();
        assert!((s - v0 * v0 / 0.6).abs() < 1e-12, "{s}");
        // and by finite differences its velocity is the position's rate
        let (p1, v1) = g.at(0.7);
        let (p2, _) = g.at(0.7 + 1e-6);
        assert!(((p2 - p1) / 1e-6 - v1).norm() < 1e-5);
        // without deceleration it rolls on
        assert_eq!(ball(0.0).at(2.0).0, g.position_m + g.velocity_m_s * 2.0);
    }

    #[test]
    fn the_first_plan_meets_a_goal_that_rolls_as_predicted() {
        let set = paper_set(1.0, 0.15, 1.0);
        let g = ball(0.0);
        let start = State::at_rest(Vector3::zeros());
        let i = Interceptor::new(set.clone(), &start, Sighting::of(&g, 0.0), g.heading_rad, Tolerance::default()).unwrap();
        let (p, t0) = i.plan();
        let d = p.duration_s();
        let end = p.sample(d);
        let (at, v) = g.at(t0 + d);
        // the fixed point within 2 % of the duration: the goal moves 0.63 m/s, so within ~1.3 cm
        assert!((end.pose_world.xy() - at).norm() < 0.02 * d * v.norm() + 1e-9, "ends at {} but the goal is at {at}", end.pose_world);
        // moving with it (the time-scaling may end up to 2 % slow) and facing as asked
        assert!((end.velocity_world.xy() - v).norm() < 0.02 * v.norm(), "ends at {} but the goal moves {v}", end.velocity_world);
        assert!((end.pose_world.z - g.heading_rad).abs() < 1e-9);
        assert!(worst_use(&set, p, d) <= 1.0);
    }

    #[test]
    fn sightings_of_a_slowing_goal_lead_the_robot_to_it_and_every_plan_is_feasible() {
        // the robot follows its reference exactly; the goal slows, which the prediction does
        // not know; sightings at 20 Hz
        let set = paper_set(1.0, 0.15, 1.0);
        let g = ball(0.25);
        let start = State::at_rest(Vector3::zeros());
        let mut i = Interceptor::new(set.clone(), &start, Sighting::of(&g, 0.0), g.heading_rad, Tolerance::default()).unwrap();
        let once = *i.plan().0;
        let (dt, every) = (1e-3, 50);
        let mut r = once.sample(0.0);
        let mut met = None;
        let mut worst = 0.0_f64;
        for k in 0..=4000 {
            let t = k as f64 * dt;
            let measured = State { pose: r.pose_world, twist: r.velocity_world };
            let seen = (k > 0 && k % every == 0).then(|| Sighting::of(&g, t));
            r = i.reference(t, &measured, seen);
            // every reference the robot is given, replanned or not, within the feasible set
            let (v, a) = body_motion(&r);
            let f = set.check(&v, &a);
            worst = worst.max(f.voltage_use.max(f.traction_use));
            let (at, v) = g.at(t);
            if met.is_none() && (r.pose_world.xy() - at).norm() < 0.01 && (r.velocity_world.xy() - v).norm() < 0.05 {
                met = Some(t);
            }
        }
        let met = met.expect("the robot meets the goal");
        let (_, t0) = i.plan();
        assert!(i.replans() > 5, "{} replans", i.replans());
        assert!(worst <= 1.0 + 0.02, "worst use of the usable voltage or grip {worst}");
        // at the end (the goal stopped at t = 2.5 s) the robot is at it, at rest, with its heading
        let (at, _) = g.at(4.0);
        assert!((r.pose_world.xy() - at).norm() < 0.01 && r.velocity_world.norm() < 0.01 && (r.pose_world.z - 0.5).abs() < 1e-6, "{r:?}");
        // planned once, the move ends where a constant-velocity goal would have been: far off
        let end = once.sample(once.duration_s());
        let (real, _) = g.at(once.duration_s());
        assert!((end.pose_world.xy() - real).norm() > 0.1, "planned once: {} against {real}", end.pose_world);
        std::eprintln!("met at {met:.3} s after {} replans (last from {t0:.3} s)", i.replans());
    }
}

//! The fastest move from any state to a goal pose, x, y and θ together, as the robot can
//! follow it: a cubic Bézier path in (x, y, θ) from the start pose, leaving along the start
//! twist, to the goal pose, arriving with the goal twist, time-scaled by [`super::timing`]
//! within the [`FeasibleSet`].
//!
//! The control points are `P₀` the start, `P₁ = P₀ + V₀ / (3 ṡ₀)`, `P₂ = P₃ − V_g / (3 ṡ_g)`
//! and `P₃` the goal, with `V₀`, `V_g` the world-frame twists and `ṡ₀`, `ṡ_g` the path speeds
//! at the ends (so that `q' ṡ` is the twist there). From rest (`P₁ = P₀`) the path is the
//! straight line, and rotation in proportion, whatever `ṡ₀` is; it starts at the highest launch
//! acceleration the set allows. From a moving start, `ṡ₀` shapes the path (a small one swings
//! wide, a large one turns sharply) and is chosen by a golden-section search for the shortest
//! duration, bracketed around `1 / T` of the move from rest (a Bézier run at constant
//! parameter speed `1/T` would have `P₁` there). The path is continuous in the start twist,
//! so a replan from a state near the previous plan is near its remainder.

use nalgebra::Vector3;

use super::feasible::FeasibleSet;
use super::path::Bezier;
use super::timing::{Ends, PlanError, Timed};
use crate::real::Real;
use crate::trajectory::{Reference, Trajectory};

/// Grid points of a point-to-point plan's time-scaling.
pub const GRID: usize = 96;

/// Golden-section steps of the search for the start's path speed.
const SEARCH_STEPS: usize = 14;

/// A move from a start state to a goal pose (and twist), time-optimal within its path family
/// and grid. No heap: the path's four control points and [`GRID`] speeds and times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointToPoint<T: Real> {
    timed: Timed<Bezier<T>, T, GRID>,
}

/// The start or goal of a move: pose (x m, y m, θ rad) and twist (m/s, m/s, rad/s), world
/// frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<T: Real> {
    /// Pose.
    pub pose: Vector3<T>,
    /// World-frame twist `Ẋ`.
    pub twist: Vector3<T>,
}

impl<T: Real> State<T> {
    /// Standing at `pose`.
    pub fn at_rest(pose: Vector3<T>) -> Self {
        Self { pose, twist: Vector3::zeros() }
    }
}

impl<T: Real> PointToPoint<T> {
    /// Plans the move from `start` to `goal` for the robot of `set`.
    pub fn plan<const N: usize>(set: &FeasibleSet<T, N>, start: &State<T>, goal: &State<T>) -> Result<Self, PlanError> {
        let finite = |v: &Vector3<T>| v.iter().all(|x| x.is_finite());
        if !(finite(&start.pose) && finite(&start.twist) && finite(&goal.pose) && finite(&goal.twist)) {
            return Err(PlanError::NoDistance);
        }
        let zero = Vector3::zeros();
        let (moving_start, moving_goal) = (start.twist != zero, goal.twist != zero);
        if (goal.pose - start.pose).norm() < T::lit(1e-9) && !moving_start && !moving_goal {
            return Err(PlanError::NoDistance);
        }
        // the chord's third, bent sideways by λ of the distance; P₁ = P₀ + w and P₂ = P₃ − w
        // make the path point-symmetric (straight at λ = 0, an S otherwise)
        let d = goal.pose - start.pose;
        let len = d.xy().norm();
        let normal = if len > T::lit(1e-12) { Vector3::new(-d.y / len, d.x / len, T::zero()) } else { Vector3::zeros() };
        let plan = |sd0: Option<T>, sdg: Option<T>, lambda: T| -> Result<Timed<Bezier<T>, T, GRID>, PlanError> {
            let w = d / T::lit(3.0) + normal * (lambda * len);
            // at rest with a lead: start (or end) at ṡ = 0; without one q' vanishes there and ṡ
            // is free
            let rest = if w.norm() > T::lit(1e-12) { Some(T::zero()) } else { None };
            let (p1, s0) = match sd0 {
                Some(s) => (start.pose + start.twist / (T::lit(3.0) * s), Some(s)),
                None => (start.pose + w, rest),
            };
            let (p2, sg) = match sdg {
                Some(s) => (goal.pose - goal.twist / (T::lit(3.0) * s), Some(s)),
                None => (goal.pose - w, rest),
            };
            let path = Bezier { points: [start.pose, p1, p2, goal.pose] };
            Timed::fastest(set, path, Ends { start_speed: s0, end_speed: sg, max_speed_m_s: None })
        };
        let straight = plan(None, None, T::zero());
        // the move from rest sets the scale of the start's and the goal's path speeds
        let nominal = match &straight {
            Ok(r) if r.duration_s() > T::zero() => T::one() / r.duration_s(),
            _ => T::one(),
        };
        let (mut sd0, mut sdg) = (moving_start.then_some(nominal), moving_goal.then_some(nominal));
        let log_golden = |x: T, f: &dyn Fn(T) -> Option<T>| {
            let span = T::lit(core::f64::consts::LN_2 * 3.0);
            golden(x.ln() - span, x.ln() + span, |l| f(l.exp())).exp()
        };
        if moving_start {
            sd0 = Some(log_golden(nominal, &|s| unclamped(plan(Some(s), sdg, T::zero()))));
        }
        if moving_goal {
            sdg = Some(log_golden(nominal, &|s| unclamped(plan(sd0, Some(s), T::zero()))));
        }
        // then the bend, kept only if it is faster than none
        let half = T::lit(0.5);
        let bent = golden(-half, half, |l| unclamped(plan(sd0, sdg, l)));
        let lambda = match (unclamped(plan(sd0, sdg, bent)), unclamped(plan(sd0, sdg, T::zero()))) {
            (Some(b), Some(z)) if b < z => bent,
            (Some(_), None) => bent,
            _ => T::zero(),
        };
        if moving_start {
            sd0 = Some(log_golden(sd0.unwrap_or(nominal), &|s| unclamped(plan(Some(s), sdg, lambda))));
        }
        match plan(sd0, sdg, lambda) {
            Ok(p) => Ok(Self { timed: p }),
            Err(e) => {
                if moving_start || moving_goal {
                    Err(e)
                } else {
                    straight.map(|timed| Self { timed })
                }
            }
        }
    }

    /// How long it takes, s.
    pub fn duration_s(&self) -> T {
        self.timed.duration_s()
    }

    /// The path.
    pub fn path(&self) -> &Bezier<T> {
        &self.timed.path
    }
}

/// The duration of a plan that starts at the start's twist (the search must not buy time with
/// the 2 % a start speed may be lowered by).
fn unclamped<T: Real>(p: Result<Timed<Bezier<T>, T, GRID>, PlanError>) -> Option<T> {
    p.ok().filter(|p| !p.scaling.start_clamped).map(|p| p.duration_s())
}

/// The minimiser of `f` over `[a, b]` by golden section; points where `f` is `None` (no plan)
/// count as worst.
fn golden<T: Real>(mut a: T, mut b: T, f: impl Fn(T) -> Option<T>) -> T {
    let g = T::lit(0.618_033_988_749_894_9);
    let cost = |x: T| f(x).unwrap_or(T::lit(f64::INFINITY));
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (cost(c), cost(d));
    for _ in 0..SEARCH_STEPS {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = cost(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = cost(d);
        }
    }
    if fc <= fd { c } else { d }
}

impl<T: Real> Trajectory<T> for PointToPoint<T> {
    fn sample(&self, t_s: T) -> Reference<T> {
        let mut r = self.timed.sample(t_s.min(self.duration_s()));
        if t_s > self.duration_s() {
            // past the end: on at the goal twist
            let dt = t_s - self.duration_s();
            r.pose_world += r.velocity_world * dt;
            r.accel_world = Vector3::zeros();
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::timing::tests::{paper_set, worst_use};

    fn set(mu: f64) -> FeasibleSet<f64, 4> {
        paper_set(mu, 0.15, 1.0)
    }

    #[test]
    fn every_move_ends_at_its_goal_and_never_leaves_the_feasible_set() {
        let moves = [
            // from rest: a diagonal with a rotation, a long run, a rotation on the spot
            (1.5, State::at_rest(Vector3::new(0.0, 0.0, 0.4)), State::at_rest(Vector3::new(1.0, 0.5, -0.6))),
            (0.3, State::at_rest(Vector3::zeros()), State::at_rest(Vector3::new(2.0, 0.0, 0.0))),
            (1.5, State::at_rest(Vector3::zeros()), State::at_rest(Vector3::new(0.0, 0.0, 3.0))),
            // moving across the goal's direction, moving away from it, arriving at speed
            (1.5, State { pose: Vector3::zeros(), twist: Vector3::new(0.0, 0.8, 0.0) }, State::at_rest(Vector3::new(1.0, 0.0, 0.0))),
            (1.5, State { pose: Vector3::zeros(), twist: Vector3::new(-0.5, 0.0, 1.0) }, State::at_rest(Vector3::new(0.5, 0.2, 0.0))),
            (1.5, State::at_rest(Vector3::zeros()), State { pose: Vector3::new(1.0, 1.0, 0.0), twist: Vector3::new(0.5, 0.0, 0.0) }),
            // spinning and sliding diagonally at the start (its first sample's acceleration is
            // the first step's, not a path speed's alone)
            (1.0, State { pose: Vector3::zeros(), twist: Vector3::new(0.5, 0.5, 2.0) }, State::at_rest(Vector3::new(1.2, 0.9, 1.57))),
        ];
        for (mu, start, goal) in moves {
            let s = set(mu);
            let p = PointToPoint::plan(&s, &start, &goal).unwrap();
            let (first, last) = (p.sample(0.0), p.sample(p.duration_s()));
            assert!((first.pose_world - start.pose).norm() < 1e-12 && (first.velocity_world - start.twist).norm() < 1e-9, "{first:?}");
            assert!((last.pose_world - goal.pose).norm() < 1e-9, "{start:?} to {goal:?}: ends at {}", last.pose_world);
            assert!((last.velocity_world - goal.twist).norm() < 1e-6, "ends at {}", last.velocity_world);
            let worst = worst_use(&s, &p, p.duration_s());
            assert!(worst <= 1.0, "{start:?} to {goal:?}: worst use {worst}");
            assert!(worst > 0.98, "{start:?} to {goal:?}: a limit should bind ({worst})");
        }
    }

    #[test]
    fn a_slippery_floor_makes_the_move_slower() {
        let (start, goal) = (State::at_rest(Vector3::zeros()), State::at_rest(Vector3::new(1.0, 0.0, 0.0)));
        let grippy = PointToPoint::plan(&set(1.5), &start, &goal).unwrap();
        let slippery = PointToPoint::plan(&set(0.1), &start, &goal).unwrap();
        assert!(slippery.duration_s() > grippy.duration_s() * 1.05, "{} vs {}", slippery.duration_s(), grippy.duration_s());
        assert_eq!(PointToPoint::plan(&set(1.5), &start, &start).unwrap_err(), PlanError::NoDistance);
    }

    #[test]
    fn a_goal_twist_past_the_motors_is_refused_not_lowered() {
        // 100 m/s at the goal: the paper's motors give ~1.4 m/s at 24 V; the plan used to end
        // at 1.17 m/s and say nothing
        let start = State::at_rest(Vector3::zeros());
        let fast = State { pose: Vector3::new(2.0, 0.0, 0.0), twist: Vector3::new(100.0, 0.0, 0.0) };
        assert!(matches!(PointToPoint::plan(&set(1.5), &start, &fast), Err(PlanError::GoalTooFast { reached }) if reached < 0.05));
        // one it can reach still plans, and ends at it
        let fine = State { pose: Vector3::new(2.0, 0.0, 0.0), twist: Vector3::new(0.6, 0.0, 0.0) };
        let p = PointToPoint::plan(&set(1.5), &start, &fine).unwrap();
        let end = p.sample(p.duration_s());
        assert!((end.velocity_world - fine.twist).norm() < 0.6 * 0.02, "{end:?}");
    }

    #[test]
    fn the_rest_to_rest_move_along_an_axis_meets_the_closed_form_of_the_voltage_limit() {
        // on a floor with ample grip and no margin, the move along x is the voltage's
        // bang-bang: g v̇ = h s − e v with the consistent model's x row (all four wheels bind
        // at once along an axis of the symmetric robot)
        let mut s = set(10.0);
        s.limits.margin = 0.0;
        s.limits.cog_height_m = 0.0;
        let m = s.model();
        // along x: G₀₀ v̇ + E₀₀ v = (H' U)ₓ with |uᵢ| ≤ U and the allocation's x column
        let (g, e) = (m.g()[(0, 0)], m.e()[(0, 0)]);
        let ux = m.allocation_matrix().column(0).amax();
        // the planner keeps GRID_SLACK of the voltage back
        let h = 24.0 * (1.0 - crate::plan::timing::GRID_SLACK) / ux;
        for d in [0.05, 0.4, 2.0] {
            let exact = crate::plan::BangBang1d::rest_to_rest(d, g, h, e).unwrap().duration_s;
            let p = PointToPoint::plan(&s, &State::at_rest(Vector3::zeros()), &State::at_rest(Vector3::new(d, 0.0, 0.0))).unwrap();
            let gap = p.duration_s() / exact - 1.0;
            std::eprintln!("d = {d} m: planned {:.5} s, closed form {exact:.5} s, gap {:+.2} %", p.duration_s(), 100.0 * gap);
            assert!((0.0..1e-2).contains(&gap), "d = {d}: {} s against the closed form's {exact} s", p.duration_s());
        }
    }
}

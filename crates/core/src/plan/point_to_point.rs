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

/// The most steps of a search (golden section alone needs 14 for the tolerances below).
const SEARCH_STEPS: usize = 14;

/// Steps a warm replan's line search grows by at most, by the golden ratio each (from its
/// first: 0.05 in a path speed's logarithm, 4.4 times the first step's reach after 3).
const EXPANSIONS: usize = 5;

/// How closely the searches find the start's (or goal's) path speed, in its logarithm, and
/// the bend λ.
const SPEED_TOL: f64 = 5e-3;
const BEND_TOL: f64 = 2e-3;

/// A move from a start state to a goal pose (and twist), time-optimal within its path family
/// and grid. No heap: the path's four control points and [`GRID`] speeds and times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointToPoint<T: Real> {
    timed: Timed<Bezier<T>, T, GRID>,
    choice: Choice<T>,
}

/// Where in its family a plan is: the start's and the goal's path speeds ṡ (`None`: at rest,
/// the end's lead set by the bend), and the bend λ.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Choice<T> {
    start: Option<T>,
    goal: Option<T>,
    bend: T,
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
        let family = Family::new(set, start, goal);
        // a member's duration as the searches compare it (on the plan's own grid: a coarser
        // one ranks the members differently, docs/BENCHMARKS.md)
        let searched = |sd0: Option<T>, sdg: Option<T>, lambda: T| unclamped(family.plan::<GRID>(sd0, sdg, lambda));
        let straight = family.plan::<GRID>(None, None, T::zero());
        // the move from rest sets the scale of the start's and the goal's path speeds
        let nominal = match &straight {
            Ok(r) if r.duration_s() > T::zero() => T::one() / r.duration_s(),
            _ => T::one(),
        };
        let (mut sd0, mut sdg) = (moving_start.then_some(nominal), moving_goal.then_some(nominal));
        let log_golden = |x: T, f: &dyn Fn(T) -> Option<T>| {
            let span = T::lit(core::f64::consts::LN_2 * 3.0);
            golden(x.ln() - span, x.ln() + span, T::lit(SPEED_TOL), |l| f(l.exp())).exp()
        };
        if moving_start {
            sd0 = Some(log_golden(nominal, &|s| searched(Some(s), sdg, T::zero())));
        }
        if moving_goal {
            sdg = Some(log_golden(nominal, &|s| searched(sd0, Some(s), T::zero())));
        }
        // then the bend, kept only if it is faster than none
        let half = T::lit(0.5);
        let bent = golden(-half, half, T::lit(BEND_TOL), |l| searched(sd0, sdg, l));
        // unbent from rest is the straight plan already made
        let unbent = if moving_start || moving_goal { searched(sd0, sdg, T::zero()) } else { unclamped(straight) };
        let lambda = match (searched(sd0, sdg, bent), unbent) {
            (Some(b), Some(z)) if b < z => bent,
            (Some(_), None) => bent,
            _ => T::zero(),
        };
        if moving_start {
            sd0 = Some(log_golden(sd0.unwrap_or(nominal), &|s| searched(Some(s), sdg, lambda)));
        }
        let chosen = if moving_start || moving_goal || lambda != T::zero() { family.plan::<GRID>(sd0, sdg, lambda) } else { straight };
        let done = |timed: Timed<Bezier<T>, T, GRID>, sd0: Option<T>, sdg: Option<T>, bend: T| Self {
            timed,
            choice: Choice { start: sd0, goal: sdg, bend },
        };
        match chosen {
            Ok(p) => Ok(done(p, sd0, sdg, lambda)),
            Err(e) => {
                if moving_start || moving_goal {
                    Err(e)
                } else {
                    straight.map(|timed| done(timed, None, None, T::zero()))
                }
            }
        }
    }

    /// Plans the move from `start` to `goal` as [`PointToPoint::plan`] does, warm-started from
    /// `previous`, the plan being followed, `elapsed_s` into it (a replan at a new sighting of a
    /// moving goal, or when the robot is off its plan). The search starts where the remainder
    /// of `previous` stands in the new move's family: a cubic Bézier cut at `s` is a cubic
    /// Bézier whose ends have the path speeds `ṡ / (1 − s)` (de Casteljau), so from the plan's
    /// own state to the same goal the first guess is the remainder itself. From there one step
    /// of the search for each free parameter (two neighbours and the parabola's vertex through
    /// them): 7 to 10 time-scalings where a cold plan from a moving start takes 40 to 60.
    /// Falls back to the cold plan when the goal's kind differs (one at rest, the other not),
    /// the remainder is nearly done, or no step has a plan.
    pub fn replan<const N: usize>(
        set: &FeasibleSet<T, N>,
        start: &State<T>,
        goal: &State<T>,
        previous: &Self,
        elapsed_s: T,
    ) -> Result<Self, PlanError> {
        let zero = Vector3::zeros();
        let (moving_start, moving_goal) = (start.twist != zero, goal.twist != zero);
        let finite = |v: &Vector3<T>| v.iter().all(|x| x.is_finite());
        let usable = finite(&start.pose) && finite(&start.twist) && finite(&goal.pose) && finite(&goal.twist) && elapsed_s.is_finite();
        let c = previous.choice;
        let (s, sd, _) = previous.timed.scaling.at(elapsed_s.max(T::zero()));
        let rest = T::one() - s;
        if !usable || moving_goal != c.goal.is_some() || rest <= T::lit(1e-3) || !moving_start && !moving_goal {
            return Self::plan(set, start, goal);
        }
        let family = Family::new(set, start, goal);
        // the parameters as searched: the path speeds' logarithms, the bend itself
        let start_speed = (sd / rest).max(T::lit(1e-6));
        let goal_speed = c.goal.map_or(T::one(), |g| g / rest);
        let mut x = [start_speed.ln(), goal_speed.ln(), c.bend];
        let free = [moving_start, moving_goal, true];
        let steps = [T::lit(0.05), T::lit(0.05), T::lit(0.02)];
        let at = |x: &[T; 3]| {
            let p = family.plan::<GRID>(free[0].then(|| x[0].exp()), free[1].then(|| x[1].exp()), x[2]);
            p.ok().filter(|p| !p.scaling.start_clamped)
        };
        let mut best = at(&x);
        for k in (0..3).filter(|&k| free[k]) {
            (x, best) = line_search((x, best), k, steps[k], &at);
        }
        match best {
            Some(timed) => Ok(Self {
                timed,
                choice: Choice { start: moving_start.then(|| x[0].exp()), goal: moving_goal.then(|| x[1].exp()), bend: x[2] },
            }),
            None => Self::plan(set, start, goal),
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

/// The family of paths a move is searched in: the Bézier from the start to the goal with
/// the start's and the goal's path speeds and the bend λ free.
struct Family<'a, T: Real, const N: usize> {
    set: &'a FeasibleSet<T, N>,
    start: &'a State<T>,
    goal: &'a State<T>,
    /// The chord, its length in the plane and its unit normal there.
    d: Vector3<T>,
    len: T,
    normal: Vector3<T>,
}

impl<'a, T: Real, const N: usize> Family<'a, T, N> {
    fn new(set: &'a FeasibleSet<T, N>, start: &'a State<T>, goal: &'a State<T>) -> Self {
        let d = goal.pose - start.pose;
        let len = d.xy().norm();
        let normal = if len > T::lit(1e-12) { Vector3::new(-d.y / len, d.x / len, T::zero()) } else { Vector3::zeros() };
        Self { set, start, goal, d, len, normal }
    }

    /// The member with path speeds `sd0`, `sdg` at the ends (`None`: the ends' own leads, the
    /// chord's third bent sideways by λ of the distance; `P₁ = P₀ + w` and `P₂ = P₃ − w` make
    /// the path point-symmetric, straight at λ = 0, an S otherwise), time-scaled on `K` points.
    fn plan<const K: usize>(&self, sd0: Option<T>, sdg: Option<T>, lambda: T) -> Result<Timed<Bezier<T>, T, K>, PlanError> {
        let (start, goal) = (self.start, self.goal);
        let w = self.d / T::lit(3.0) + self.normal * (lambda * self.len);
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
        Timed::fastest(self.set, path, Ends { start_speed: s0, end_speed: sg, max_speed_m_s: None })
    }
}

/// A member of the family a warm replan tried: its parameters (the path speeds' logarithms,
/// the bend) and its plan, if it has one.
type Tried<T> = ([T; 3], Member<T>);

/// A member's plan, `None` where it has none.
type Member<T> = Option<Timed<Bezier<T>, T, GRID>>;

/// A tried member's duration, infinite without a plan.
fn cost<T: Real>(p: &Member<T>) -> T {
    p.as_ref().map_or(T::lit(f64::INFINITY), |p| p.duration_s())
}

/// The best member found along parameter `k` from `from`: both neighbours `h` away; downhill,
/// steps growing by the golden ratio while they go down (the new move's best can be far from
/// the remainder: a start that swings wider); then the vertex of the parabola through the last
/// three. `at` plans a member.
fn line_search<T: Real>(from: Tried<T>, k: usize, h: T, at: &dyn Fn(&[T; 3]) -> Member<T>) -> Tried<T> {
    let (x, best) = from;
    let line = |t: T| {
        let mut y = x;
        y[k] += t;
        (y, at(&y))
    };
    let f0 = cost(&best);
    let (below, above) = (line(-h), line(h));
    let (fm, fp) = (cost(&below.1), cost(&above.1));
    // three points (t, f) with the middle lowest, when found
    let mut bracket = None;
    let downhill = usize::from(fm >= fp);
    let mut found = [below, above];
    if fm >= f0 && fp >= f0 {
        bracket = Some([(-h, fm), (T::zero(), f0), (h, fp)]);
    } else {
        let dir = if downhill == 0 { -T::one() } else { T::one() };
        let (mut prev, mut here) = ((T::zero(), f0), (dir * h, fm.min(fp)));
        for _ in 0..EXPANSIONS {
            let t = here.0 + (here.0 - prev.0) * T::lit(1.618_033_988_749_895);
            let next = line(t);
            let f = cost(&next.1);
            if f < cost(&found[downhill].1) {
                found[downhill] = next;
            }
            if f >= here.1 {
                bracket = Some([prev, here, (t, f)]);
                break;
            }
            (prev, here) = (here, (t, f));
        }
    }
    let mut vertex = None;
    if let Some([(t1, f1), (t2, f2), (t3, f3)]) = bracket
        && f1.is_finite()
        && f2.is_finite()
        && f3.is_finite()
    {
        let (d1, d3) = (t2 - t1, t2 - t3);
        let num = d1 * d1 * (f2 - f3) - d3 * d3 * (f2 - f1);
        let den = d1 * (f2 - f3) - d3 * (f2 - f1);
        if den != T::zero() {
            let v = t2 - num / (T::lit(2.0) * den);
            if v > t1.min(t3) && v < t1.max(t3) {
                vertex = Some(line(v));
            }
        }
    }
    let mut out = (x, best);
    for tried in [Some(found[0]), Some(found[1]), vertex].into_iter().flatten() {
        if cost(&tried.1) < cost(&out.1) {
            out = tried;
        }
    }
    out
}

/// The duration of a plan that starts at the start's twist (the search must not buy time with
/// the 2 % a start speed may be lowered by).
fn unclamped<T: Real, const K: usize>(p: Result<Timed<Bezier<T>, T, K>, PlanError>) -> Option<T> {
    p.ok().filter(|p| !p.scaling.start_clamped).map(|p| p.duration_s())
}

/// The minimiser of `f` over `[a, b]` to within `tol` by Brent's method: parabolic steps
/// through the three best points where they fall inside and shrink the bracket, golden-section
/// steps where they do not (as the unimodal durations of a path family need: a few parabolic
/// steps where golden section alone took [`SEARCH_STEPS`]); at most `SEARCH_STEPS + 2`
/// evaluations. Points where `f` is `None` (no plan) count as worst.
fn golden<T: Real>(a: T, b: T, tol: T, f: impl Fn(T) -> Option<T>) -> T {
    let (x, fx) = brent(a, b, tol, &f);
    if fx.is_finite() { x } else { golden_section(a, b, f) }
}

/// [`golden`]'s first try, Brent's method: the minimiser and its cost (infinite when no point
/// it tried had a plan: a plan only in a corner of the bracket it did not reach).
fn brent<T: Real>(mut a: T, mut b: T, tol: T, f: &impl Fn(T) -> Option<T>) -> (T, T) {
    let cgold = T::lit(0.381_966_011_250_105_1);
    let (zero, half) = (T::zero(), T::lit(0.5));
    let cost = |x: T| f(x).unwrap_or(T::lit(f64::INFINITY));
    let mut x = a + cgold * (b - a);
    let mut fx = cost(x);
    let (mut w, mut v) = (x, x);
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e) = (zero, zero);
    let towards = |step: T, dir: T| if dir >= zero { step.abs() } else { -step.abs() };
    for _ in 0..SEARCH_STEPS + 1 {
        let xm = (a + b) * half;
        let tol2 = tol + tol;
        if (x - xm).abs() <= tol2 - (b - a) * half {
            break;
        }
        let mut golden_step = true;
        if e.abs() > tol {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = (q - r) * T::lit(2.0);
            if q > zero {
                p = -p;
            }
            q = q.abs();
            let last = e;
            if p.is_finite() && q.is_finite() && p.abs() < (half * q * last).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = towards(tol, xm - x);
                }
                golden_step = false;
            }
        }
        if golden_step {
            e = if x >= xm { a - x } else { b - x };
            d = cgold * e;
        }
        let u = if d.abs() >= tol { x + d } else { x + towards(tol, d) };
        let fu = cost(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, fx)
}

/// The minimiser of `f` over `[a, b]` by golden section ([`SEARCH_STEPS`] steps); points
/// where `f` is `None` count as worst.
fn golden_section<T: Real>(mut a: T, mut b: T, f: impl Fn(T) -> Option<T>) -> T {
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
    fn a_warm_replan_is_feasible_ends_at_its_goal_and_is_as_fast_as_a_cold_plan() {
        // replans from states on and beside a moving-start plan, each warm-started from the
        // last (as the interceptor and the replanner chain them): none leaves the feasible set,
        // each ends at the goal, and none is more than 2 % slower than the cold plan of the
        // same move (the first, from the plan's own state, 0.9 %: the cold plan swings wider
        // than the remainder, which the line search reaches in a few growing steps)
        let s = set(1.5);
        let start = State { pose: Vector3::zeros(), twist: Vector3::new(0.3, -0.4, 0.5) };
        let goal = State { pose: Vector3::new(1.2, 0.9, 1.0), twist: Vector3::new(0.2, 0.1, 0.0) };
        let mut last = PointToPoint::plan(&s, &start, &goal).unwrap();
        let mut t_total = 0.0;
        for (k, push) in [0.0, 0.03, -0.02, 0.05].iter().enumerate() {
            let dt = 0.15;
            t_total += dt;
            let on = last.sample(dt);
            let from = State { pose: on.pose_world + Vector3::new(*push, -0.5 * push, 0.0), twist: on.velocity_world };
            let warm = PointToPoint::replan(&s, &from, &goal, &last, dt).unwrap();
            let cold = PointToPoint::plan(&s, &from, &goal).unwrap();
            assert!(
                warm.duration_s() <= 1.02 * cold.duration_s(),
                "replan {k}: {} s warm, {} s cold",
                warm.duration_s(),
                cold.duration_s()
            );
            let end = warm.sample(warm.duration_s());
            assert!((end.pose_world - goal.pose).norm() < 1e-9 && (end.velocity_world - goal.twist).norm() < 0.02 * 0.23, "{end:?}");
            let first = warm.sample(0.0);
            assert!((first.pose_world - from.pose).norm() < 1e-12 && (first.velocity_world - from.twist).norm() < 1e-9);
            let worst = worst_use(&s, &warm, warm.duration_s());
            assert!(worst <= 1.0, "replan {k}: worst use {worst}");
            last = warm;
        }
        assert!(t_total > 0.5);
        // 0.15 s later the cold search finds no member of the family that reaches the goal's
        // speed on what is left (it refuses); the remainder of the plan being followed still
        // does, and the warm replan starts from it
        let on = last.sample(0.15);
        let late = State { pose: on.pose_world, twist: on.velocity_world };
        assert!(matches!(PointToPoint::plan(&s, &late, &goal), Err(PlanError::GoalTooFast { .. })));
        let warm = PointToPoint::replan(&s, &late, &goal, &last, 0.15).unwrap();
        assert!(
            warm.duration_s() <= (last.duration_s() - 0.15) * 1.001,
            "{} s, the remainder {} s",
            warm.duration_s(),
            last.duration_s() - 0.15
        );
        assert!(worst_use(&s, &warm, warm.duration_s()) <= 1.0);
        assert!((warm.sample(warm.duration_s()).pose_world - goal.pose).norm() < 1e-9);
        // a move of another kind (to rest where the last arrived moving) is planned cold
        let rest_goal = State::at_rest(goal.pose);
        let p = PointToPoint::replan(&s, &start, &rest_goal, &last, 0.1).unwrap();
        assert_eq!(p, PointToPoint::plan(&s, &start, &rest_goal).unwrap());
        // and bad input is refused as the cold planner refuses it
        let nan = State { pose: Vector3::new(f64::NAN, 0.0, 0.0), twist: Vector3::zeros() };
        assert_eq!(PointToPoint::replan(&s, &nan, &goal, &last, 0.1).unwrap_err(), PlanError::NoDistance);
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
        s.limits.contact.cog_height_m = 0.0;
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

//! Time-scaling a path as fast as the robot can follow it: TOPP's forward and backward passes
//! with the feasible set's limits (voltage with back-EMF, every wheel's friction ellipse under
//! load transfer, the margin for feedback) written in the path's speed.
//!
//! Along a path `q(s)` the body twist is `V = w₁ ṡ` and its rate `V̇ = w₁ s̈ + w₂ ṡ²`, with
//! `w₁ = Rᵀ q'` and `w₂ = Rᵀ q'' + θ' (w₁ᵧ, −w₁ₓ, 0)` (R the heading's rotation). Every
//! quantity the limits bound is then `a s̈ + b ṡ² + c ṡ` ([`PathLimits`]): a wheel's voltage
//! (the back-EMF gives the `c ṡ` term that shrinks the bound with speed), its hub force and
//! its normal load. At a speed ṡ the voltages bound s̈ to an interval, and each wheel's friction
//! ellipse `‖(f, f_a/κ)‖ ≤ μ N` (a second-order cone in s̈, so also an interval) — all in
//! closed form, no search ([`super::limits`]). The speed limit curve at each grid point is the
//! largest ṡ with a non-empty interval; the profile is the fastest under it from the start
//! speed (accelerating at the top of the interval) and to the end speed (braking at its
//! bottom).
//!
//! The path is sampled on `K` points, closer together at its ends (`grid_point`); between
//! them s̈ is constant. The limits hold at the grid
//! points and halfway between them, each step's s̈ checked at both of its ends and its middle,
//! with [`GRID_SLACK`] of them left for the path's variation within a step (the tests sample
//! 4,000 points of every plan and find none over the limits).

use core::cell::Cell;

use nalgebra::Vector3;

use super::feasible::FeasibleSet;
pub use super::limits::{GRID_SLACK, PathLimits};
use super::path::Path;
use super::search::{Probe, last_good, tolerance};
use crate::real::Real;
use crate::trajectory::{Reference, Trajectory};

/// Why a motion cannot be planned.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The goal is the start (or not finite).
    #[error("the goal must be a finite pose away from the start")]
    NoDistance,
    /// Somewhere on the path no speed but standing still is within the limits.
    #[error("no motion along this path stays within the voltage and grip limits (at {at_percent:.0} % of the path)")]
    Infeasible {
        /// Where, % of the path.
        at_percent: f64,
    },
    /// The start is moving faster than the limits allow there, or too fast to stop in time.
    #[error("the start twist is outside the limits: the path allows {allowed:.3} of the start's speed")]
    StartTooFast {
        /// The largest share of the start speed the path allows.
        allowed: f64,
    },
    /// The goal's speed cannot be reached along the path within the limits (it is above what
    /// the motors and the grip allow there, or the path is too short to get up to it).
    #[error(
        "the goal twist is outside the limits: the path reaches {reached:.3} of the goal's speed (ask for a slower goal twist or a longer move)"
    )]
    GoalTooFast {
        /// The share of the goal speed the path reaches.
        reached: f64,
    },
    /// A speed cap outside (0, 1e3] m/s.
    #[error("speed_m_s = {0}: must be a finite number in (0, 1000]")]
    Speed(f64),
}

/// Grid point `i` of `k` on `[0, end]`: spaced as `(1 − cos(π i/(k−1)))/2`, dense at the ends
/// where a move launches and stops (the profile's first-order error is largest where the speed
/// changes fastest relative to itself), with the ends exact.
fn grid_point<T: Real>(end: T, i: usize, k: usize) -> T {
    if i == 0 {
        return T::zero();
    }
    if i + 1 >= k {
        return end;
    }
    let u = T::pi() * T::lit(i as f64 / (k - 1) as f64);
    end * (T::one() - u.cos()) / T::lit(2.0)
}

/// The largest `x ∈ [0, from]` where `inside(x) ≥ 0` (how far inside the condition `x` is;
/// NaN: no number, and not inside), where it fails at `from` and holds at 0 (assumed): steps
/// down from `from` by 1e-6, 1e-4, 1/64, 1/16 and 1/4 of it (the first finds a fixed point that
/// missed by its rounding, the others a speed the next grid point's limits hold down), then
/// false position on how far inside ([`last_good`]) to 1e-6 of the speed.
fn largest_below<T: Real>(from: (T, T), inside: &dyn Fn(T) -> T) -> T {
    let nan = T::lit(f64::NAN);
    let (mut good, mut bad) = ((T::zero(), nan), from);
    for d in [1e-6, 1e-4, 1.0 / 64.0, 1.0 / 16.0, 0.25] {
        let x = from.0 * (T::one() - T::lit(d));
        let v = inside(x);
        if v >= T::zero() {
            good = (x, v);
            break;
        }
        bad = (x, v);
    }
    last_good(
        good,
        bad,
        |x| T::lit(1e-6) * x,
        |x| {
            let v = inside(x);
            (v >= T::zero(), v)
        },
    )
}

/// Whether a step's [`Grid::room`] leaves room on both sides: its s̈ allowed halfway and at
/// the far end.
fn fits<T: Real>((above, below, _): (T, T, (T, T))) -> bool {
    above >= T::zero() && below >= T::zero()
}

/// A path's grid for its time-scaling: the points, the limits at them and halfway along each
/// step (the step from `i` to `i + 1` has constant s̈).
struct Grid<T: Real, const N: usize, const K: usize> {
    s: [T; K],
    lim: [PathLimits<T, N>; K],
    mid: [PathLimits<T, N>; K],
}

impl<T: Real, const N: usize, const K: usize> Grid<T, N, K> {
    /// `path`'s grid in `set`.
    fn new<P: Path<T>>(set: &FeasibleSet<T, N>, path: &P) -> Self {
        let end = path.end();
        let s: [T; K] = core::array::from_fn(|i| grid_point(end, i, K));
        let lim = core::array::from_fn(|i| set.along(&path.at(s[i])));
        let mid = core::array::from_fn(|i| set.along(&path.at(if i + 1 < K { (s[i] + s[i + 1]) / T::lit(2.0) } else { end })));
        Self { s, lim, mid }
    }

    /// Twice the length of step `i`.
    fn l2(&self, i: usize) -> T {
        T::lit(2.0) * (self.s[i + 1] - self.s[i])
    }

    /// Whether the step from speed `x` at `i` with s̈ = `a` is allowed halfway and at `i + 1`
    /// (the tests' scans; the passes ask [`Self::room`] how far inside).
    #[cfg(test)]
    fn holds(&self, i: usize, x: T, a: T) -> bool {
        self.room(i, x, a).is_some_and(fits)
    }

    /// The fastest controllable speed at `i` (below `top`, the speed limit there) from which
    /// some s̈ the limits allow at `i`, halfway and at `i + 1` lands at or below `next`, the
    /// controllable speed at `i + 1`.
    ///
    /// `at_top` is the limits' interval at `top` when the speed limit's search found it.
    fn controllable(&self, i: usize, top: T, next: T, at_top: Option<(T, T)>) -> T {
        let (zero, two) = (T::zero(), T::lit(2.0));
        let (lim, mid) = (&self.lim, &self.mid);
        let (c2, l2) = (next * next, self.l2(i));
        let nan = T::lit(f64::NAN);
        // from `x`, with `at` its bounds: how far inside the limits the first of five s̈ evenly
        // spaced in them (from the lowest) that fits is, or, when none does, how far outside
        // the nearest is (negative; NaN where there is no number), for the searches below
        let inside_in = |x: T, at: Option<(T, T)>| {
            let Some((lo, hi)) = at else { return nan };
            let (lo, hi) = (lo.max(-x * x / l2), hi.min((c2 - x * x) / l2));
            if lo > hi {
                return hi - lo;
            }
            let mut best = nan;
            for k in [0, 4, 2, 1, 3] {
                if let Some((above, below, _)) = self.room(i, x, lo + (hi - lo) * T::lit(k as f64 / 4.0)) {
                    let m = above.min(below);
                    if m >= zero {
                        return m;
                    }
                    best = if best >= m { best } else { m };
                }
            }
            best
        };
        let inside = |x: T| inside_in(x, lim[i].bounds(x));
        let ok = |x: T| inside(x) >= zero;
        // the hardest braking that lands on `next`, allowed at i, halfway and at i + 1:
        // x² = c² − 2 len s̈ with s̈ the highest of the three lowest s̈ (at i + 1 the speed is
        // `next` itself, halfway (x² + c²)/2), a fixed point found in a few steps (the bounds
        // vary slowly with x); a search below it if it fails, above it if a higher speed is
        // allowed too
        let mut x = top;
        let at_top = inside_in(x, at_top.or_else(|| lim[i].bounds(x)));
        if at_top >= zero {
            return x;
        }
        let far = lim[i + 1].interval(next).map(|(lo, _)| lo);
        let mut settled = false;
        for _ in 0..6 {
            let Some((lo, _)) = lim[i].interval(x) else { break };
            let half = mid[i].interval(((x * x + c2) / two).root()).map(|(lo, _)| lo);
            let a = [far, half].into_iter().flatten().fold(lo, T::max);
            let step = (c2 - a * l2).max(zero).root().min(top);
            settled = (step - x).abs() <= T::lit(1e-12).max(T::default_epsilon() * T::lit(4.0)) * x;
            x = step;
            if settled {
                break;
            }
        }
        let fixed = x * (T::one() - T::lit(1e-9));
        let at_fixed = inside(fixed);
        if at_fixed >= zero {
            // the fixed point lands on `next` itself; braking harder from higher up, to land
            // below it, may be allowed where the lowest s̈ rises with speed (up to 1 % higher
            // on the benchmark set), and the steps may have swung round it and stopped below:
            // the last allowed speed above, by bisection to 1e-6 of it (false position on how
            // far inside found a lower one than the scan where the allowed speeds have a gap)
            let above = fixed * (T::one() + T::lit(1e-6));
            if settled && (above >= top || !ok(above)) {
                fixed
            } else {
                last_good((fixed, nan), (top, nan), |x| T::lit(1e-6) * x, |x| (ok(x), nan))
            }
        } else {
            // (NaN, no number, is not inside either)
            largest_below((fixed, at_fixed), &inside)
        }
    }

    /// How the step from speed `x` at `i` with s̈ = `a` sits in the limits halfway and at
    /// `i + 1`: `(above, below)`, how far `a` is under the lower of their highest s̈ and over
    /// the higher of their lowest (both ≥ 0 exactly when the step is allowed there), and the
    /// bounds at `i + 1`; `None` when one bound there alone leaves nothing.
    fn room(&self, i: usize, x: T, a: T) -> Option<(T, T, (T, T))> {
        let x2 = x * x;
        let y2 = (x2 + a * self.l2(i)).max(T::zero());
        let (far_lo, far_hi) = self.lim[i + 1].bounds(y2.root())?;
        let (mid_lo, mid_hi) = self.mid[i].bounds(((x2 + y2) / T::lit(2.0)).root())?;
        Some((far_hi.min(mid_hi) - a, a - far_lo.max(mid_lo), (far_lo, far_hi)))
    }

    /// The speed at `i + 1` of the fastest step from speed `x` at `i`: the highest s̈ allowed
    /// at `i` that stays at or below `next` (the controllable speed at `i + 1`), lowered until
    /// it is allowed halfway and at `i + 1` too.
    ///
    /// Lowered to where the highest s̈ allowed there (at the speeds it reaches) meets it, by
    /// false position on the room left above it, inside the bracket of the highest s̈ at `i`
    /// (not allowed there) and those limits' own highest s̈ at the speed it reaches. (A fixed
    /// point from above stopped after its first step where the limits fall faster with speed
    /// than the step's speed rises with s̈, and the forward pass then sank: the circle's profile
    /// fell to 0.45 m/s where it can hold 0.76 m/s.)
    ///
    /// `at_x` is the limits' interval at `x` when the step before found it (it is that step's
    /// far end's at the speed it landed on; `None`: not known); returned with the speed, the
    /// interval at `i + 1` at the speed returned when this step found it.
    fn step(&self, i: usize, x: T, next: T, at_x: Option<(T, T)>) -> (T, Option<(T, T)>) {
        let zero = T::zero();
        let l2 = self.l2(i);
        let (c2, x2) = (next * next, x * x);
        let (lo, hi) = at_x.or_else(|| self.lim[i].interval(x)).unwrap_or((zero, zero));
        let (lo, hi) = (lo.max(-x2 / l2), hi.min((c2 - x2) / l2));
        let hi = hi.max(lo);
        let reach = |a: T| (x2 + a * l2).max(zero).root();
        // the speed `a` reaches, with the interval there when it is not past `next`
        let landed = |a: T, far: (T, T)| {
            let y = reach(a);
            if y <= next { (y, Some(far)) } else { (next, None) }
        };
        let at_hi = self.room(i, x, hi);
        if let Some((_, _, far)) = at_hi.filter(|&r| fits(r)) {
            return landed(hi, far);
        }
        // the bracket: `bad` not allowed (too high), `good` allowed, each with its room above
        // (and the interval at i + 1 of the last allowed s̈ tried: the answer's)
        let far = Cell::new(None);
        let mut bracket = None;
        if let Some((above, _, _)) = at_hi {
            let guess = (hi + above).max(lo);
            let at_guess = self.room(i, x, guess);
            if let Some((g, _, f)) = at_guess.filter(|&r| fits(r)) {
                far.set(Some((guess, f)));
                bracket = Some(((guess, g), (hi, above)));
            }
        }
        let Some((good, bad)) = bracket.or_else(|| self.scan(i, x, lo, hi)) else {
            return (reach(hi).min(next), None);
        };
        let probe = |a: T| match self.room(i, x, a) {
            Some(r @ (above, _, f)) if fits(r) => {
                far.set(Some((a, f)));
                (true, above)
            }
            // too low for a lower bound above it (rare): no room to interpolate on
            r => (false, r.map_or(T::lit(f64::NAN), |(above, _, _)| above.min(zero))),
        };
        // to 1e-9 of the speed it reaches: Δy = Δa l2 / 2y ≤ 1e-9 y (four epsilons of s̈ at the
        // least, where y is 0)
        let eps4 = T::default_epsilon() * T::lit(4.0);
        let tol_at = |a: T| (T::lit(2.0) * tolerance::<T>() * (x2 + a * l2).max(zero) / l2).max(eps4 * a.abs());
        let good = last_good(good, bad, tol_at, probe);
        match far.get() {
            Some((a, f)) if a == good => landed(good, f),
            _ => (reach(good).min(next), None),
        }
    }

    /// An allowed s̈ in `[lo, hi]` and a higher one that is not, with their room above
    /// ([`Self::room`]): the highest of 17 evenly spaced that is allowed and the next above
    /// it; `None` when none is.
    fn scan(&self, i: usize, x: T, lo: T, hi: T) -> Option<(Probe<T>, Probe<T>)> {
        let pick = |k: usize| lo + (hi - lo) * T::lit(k as f64 / 16.0);
        let above = |k: usize| self.room(i, x, pick(k)).filter(|&r| fits(r)).map(|(above, _, _)| above);
        let (k, good) = (0..16).rev().find_map(|k| above(k).map(|g| (k, g)))?;
        let bad = self.room(i, x, pick(k + 1)).map_or(T::lit(f64::NAN), |(above, _, _)| above.min(T::zero()));
        Some(((pick(k), good), (pick(k + 1), bad)))
    }
}

/// The speeds at the two ends of a time-scaling, and an optional cap on the speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ends<T: Real> {
    /// Path speed ṡ at the start; `None`: as fast as the limits allow there (a path whose
    /// `q'` vanishes at the start begins at rest whatever ṡ is).
    pub start_speed: Option<T>,
    /// Path speed ṡ at the end; `None`: as fast as the limits allow there.
    pub end_speed: Option<T>,
    /// The largest translation speed, m/s; `None`: only the limits.
    pub max_speed_m_s: Option<T>,
}

impl<T: Real> Ends<T> {
    /// From rest to rest on a path whose `q'` does not vanish at its ends.
    pub fn rest_to_rest() -> Self {
        Self { start_speed: Some(T::zero()), end_speed: Some(T::zero()), max_speed_m_s: None }
    }
}

/// A time-scaling of a path on `K` grid points: the path speed and the time at each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeScaling<T: Real, const K: usize> {
    end: T,
    sd: [T; K],
    t: [T; K],
    /// Whether the start speed had to be lowered to the limits (by at most 2 %).
    pub start_clamped: bool,
}

impl<T: Real, const K: usize> TimeScaling<T, K> {
    /// The fastest time-scaling of `path` within `set` between `ends`.
    pub fn fastest<P: Path<T>, const N: usize>(set: &FeasibleSet<T, N>, path: &P, ends: Ends<T>) -> Result<Self, PlanError> {
        let zero = T::zero();
        let two = T::lit(2.0);
        assert!(K >= 2, "a time-scaling needs at least 2 grid points");
        let end = path.end();
        let grid = Grid::<T, N, K>::new(set, path);
        let cap_speed = T::lit(1e6);
        let mut top = [zero; K];
        // the interval at each speed limit, where its search found it
        let mut at_top = [None; K];
        // how far the last extrapolated guess missed, a share of the limit (0: none yet)
        let mut missed = zero;
        for i in 0..K {
            let cap = match ends.max_speed_m_s {
                Some(v) if grid.lim[i].speed_per_sd > zero => (v / grid.lim[i].speed_per_sd).min(cap_speed),
                _ => cap_speed,
            };
            // the limit extrapolated along the path from the two points before, bracketed by
            // twice the last extrapolation's miss (1e-4 before there is one; 0.4 of the
            // tolerance at the least, a bracket the search closes at once)
            let guess = match i {
                0 => zero,
                1 => top[0],
                _ => top[i - 1] + (top[i - 1] - top[i - 2]) * (grid.s[i] - grid.s[i - 1]) / (grid.s[i - 1] - grid.s[i - 2]),
            };
            let floor = tolerance::<T>() * T::lit(0.4);
            let spread = if missed > zero { (missed * two).max(floor).min(T::lit(1e-2)) } else { T::lit(1e-4) };
            (top[i], at_top[i]) = grid.lim[i].top_speed(cap, guess, spread);
            missed = if i >= 2 && top[i] > zero { ((guess - top[i]) / top[i]).abs() } else { zero };
        }
        // backward: the controllable speeds, [0, ctl[i]]: from there some s̈ the limits allow
        // at i reaches a controllable speed at i + 1 (TOPP-RA's backward pass)
        let mut ctl = [zero; K];
        ctl[K - 1] = ends.end_speed.unwrap_or(top[K - 1]).min(top[K - 1]);
        for i in (0..K - 1).rev() {
            ctl[i] = grid.controllable(i, top[i], ctl[i + 1], at_top[i]);
        }
        let start = ends.start_speed.unwrap_or(ctl[0]);
        let mut start_clamped = false;
        let first = if start > ctl[0] {
            if start > ctl[0] * T::lit(1.02) {
                return Err(PlanError::StartTooFast { allowed: (ctl[0] / start).as_f64() });
            }
            start_clamped = true;
            ctl[0]
        } else {
            start
        };
        // forward: from each speed the fastest step that stays controllable
        let mut sd = [zero; K];
        sd[0] = first;
        let mut at = None;
        for i in 0..K - 1 {
            (sd[i + 1], at) = grid.step(i, sd[i], ctl[i + 1], at);
        }
        let at = |i: usize| grid.s[i];
        // a goal speed the path cannot reach is refused, not quietly lowered (2 % as the start)
        if let Some(want) = ends.end_speed.filter(|&v| v > zero)
            && sd[K - 1] < want / T::lit(1.02)
        {
            return Err(PlanError::GoalTooFast { reached: (sd[K - 1] / want).as_f64() });
        }
        let mut t = [zero; K];
        for i in 0..K - 1 {
            let sum = sd[i] + sd[i + 1];
            if sum <= zero {
                return Err(PlanError::Infeasible { at_percent: 100.0 * i as f64 / (K - 1) as f64 });
            }
            t[i + 1] = t[i] + two * (at(i + 1) - at(i)) / sum;
        }
        Ok(Self { end, sd, t, start_clamped })
    }

    /// How long it takes, s.
    pub fn duration_s(&self) -> T {
        self.t[K - 1]
    }

    /// Path position, speed and acceleration `(s, ṡ, s̈)` at `t_s` (constant s̈ within each
    /// grid step, the first and last steps' at the ends; before the start, at the start; after
    /// the end, running on at the end speed).
    pub fn at(&self, t_s: T) -> (T, T, T) {
        let zero = T::zero();
        // the first and last steps' s̈ hold at the ends themselves (so the reference's
        // acceleration there is the one the plan was checked with)
        let cell = |i: usize| {
            let (v0, v1) = (self.sd[i], self.sd[i + 1]);
            (v1 * v1 - v0 * v0) / (T::lit(2.0) * (grid_point(self.end, i + 1, K) - grid_point(self.end, i, K)))
        };
        if t_s <= zero {
            return (zero, self.sd[0], if t_s == zero { cell(0) } else { zero });
        }
        if t_s >= self.t[K - 1] {
            let a = if t_s == self.t[K - 1] { cell(K - 2) } else { zero };
            return (self.end + self.sd[K - 1] * (t_s - self.t[K - 1]), self.sd[K - 1], a);
        }
        let (mut lo, mut hi) = (0usize, K - 1);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.t[mid] <= t_s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (s0, s1) = (grid_point(self.end, lo, K), grid_point(self.end, lo + 1, K));
        let (v0, v1) = (self.sd[lo], self.sd[lo + 1]);
        let a = (v1 * v1 - v0 * v0) / (T::lit(2.0) * (s1 - s0));
        let tau = t_s - self.t[lo];
        (s0 + v0 * tau + a * tau * tau / T::lit(2.0), v0 + a * tau, a)
    }
}

/// A path with its time-scaling: a [`Trajectory`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timed<P, T: Real, const K: usize> {
    /// The path.
    pub path: P,
    /// When it is where.
    pub scaling: TimeScaling<T, K>,
}

impl<T: Real, P: Path<T>, const K: usize> Timed<P, T, K> {
    /// `path` as fast as `set` allows between `ends`.
    pub fn fastest<const N: usize>(set: &FeasibleSet<T, N>, path: P, ends: Ends<T>) -> Result<Self, PlanError> {
        if let Some(v) = ends.max_speed_m_s
            && !(v.is_finite() && v > T::zero() && v <= T::lit(1e3))
        {
            return Err(PlanError::Speed(v.as_f64()));
        }
        let scaling = TimeScaling::fastest(set, &path, ends)?;
        Ok(Self { path, scaling })
    }

    /// How long it takes, s.
    pub fn duration_s(&self) -> T {
        self.scaling.duration_s()
    }
}

impl<T: Real, P: Path<T>, const K: usize> Trajectory<T> for Timed<P, T, K> {
    fn sample(&self, t_s: T) -> Reference<T> {
        let (s, sd, sdd) = self.scaling.at(t_s);
        let end = self.path.end();
        let p = self.path.at(s.min(end));
        let mut pose = p.q;
        if s > end {
            pose += p.dq * ((s - end) * T::one());
        }
        let (vel, acc) = if s > end { (p.dq * sd, Vector3::zeros()) } else { (p.dq * sd, p.dq * sdd + p.ddq * (sd * sd)) };
        Reference { pose_world: pose, velocity_world: vel, accel_world: acc }
    }
}

/// The body twist and its rate of a world-frame reference (for checking it against a
/// [`FeasibleSet`]).
pub fn body_motion<T: Real>(r: &Reference<T>) -> (Vector3<T>, Vector3<T>) {
    let (sn, cs) = r.pose_world.z.sincos();
    let (v, a) = (&r.velocity_world, &r.accel_world);
    let w = v.z;
    let vb = Vector3::new(cs * v.x + sn * v.y, -sn * v.x + cs * v.y, w);
    // V̇ = Rᵀ q̈ + ω (V_y, −V_x)
    let ab = Vector3::new(cs * a.x + sn * a.y + w * vb.y, -sn * a.x + cs * a.y - w * vb.x, a.z);
    (vb, ab)
}

#[cfg(test)]
#[path = "timing_tests.rs"]
pub(crate) mod tests;

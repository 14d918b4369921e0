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
//! closed form, no search. The speed limit curve at each grid point is the largest ṡ with a
//! non-empty interval (bisection); the profile is the fastest under it from the start speed
//! (accelerating at the top of the interval) and to the end speed (braking at its bottom).
//!
//! The path is sampled on `K` points, closer together at its ends (`grid_point`); between
//! them s̈ is constant. The limits hold at the grid
//! points and halfway between them, each step's s̈ checked at both of its ends and its middle,
//! with [`GRID_SLACK`] of them left for the path's variation within a step (the tests sample
//! 4,000 points of every plan and find none over the limits).

use nalgebra::{SVector, Vector2, Vector3};

use super::feasible::FeasibleSet;
use super::path::{Path, PathPoint};
use crate::real::Real;
use crate::trajectory::{Reference, Trajectory};

/// The share of the limits (after the margin) a time-scaling leaves unused at its grid points,
/// for the path's variation between them: the tests find the worst sample between grid points
/// within it.
pub const GRID_SLACK: f64 = 0.01;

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

/// The limits at one point of a path, as `a s̈ + b ṡ² + c ṡ` forms in the path's speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathLimits<T: Real, const N: usize> {
    ua: SVector<T, N>,
    ub: SVector<T, N>,
    uc: SVector<T, N>,
    fa: SVector<T, N>,
    fb: SVector<T, N>,
    fc: SVector<T, N>,
    /// Roller force per unit ṡ over the ellipse's ratio κ.
    rc: SVector<T, N>,
    /// Normal loads: at rest, per s̈ and per ṡ², times the usable μ.
    n0: SVector<T, N>,
    na: SVector<T, N>,
    nb: SVector<T, N>,
    /// What the interval divides by, once per point instead of once per speed: `1/ua` (0
    /// where `ua` is), `1/na` (likewise) and the cone's `A = fa² − na²` with `1/A` (0 where
    /// the cone is linear in s̈).
    inv_ua: SVector<T, N>,
    inv_na: SVector<T, N>,
    cone_a: SVector<T, N>,
    inv_cone_a: SVector<T, N>,
    /// Every wheel's voltage bound depends on s̈ and every cone is an ellipse in s̈ (`A > 0`):
    /// the interval takes its branch-free path.
    plain: bool,
    /// The usable voltage `(1 − margin) U_max`.
    u_max: T,
    /// Translation speed per unit ṡ, m/s (for a speed cap).
    speed_per_sd: T,
}

impl<T: Real, const N: usize> FeasibleSet<T, N> {
    /// The limits at `point` of a path.
    pub fn along(&self, point: &PathPoint<T>) -> PathLimits<T, N> {
        let (sn, cs) = point.q.z.sincos();
        let body = |v: &Vector3<T>| Vector2::new(cs * v.x + sn * v.y, -sn * v.x + cs * v.y);
        let (d1, d2) = (body(&point.dq), body(&point.ddq));
        let (th1, th2) = (point.dq.z, point.ddq.z);
        let w1 = Vector3::new(d1.x, d1.y, th1);
        let w2 = Vector3::new(d2.x + th1 * d1.y, d2.y - th1 * d1.x, th2);
        let m = &self.model;
        let zero3 = Vector3::zeros();
        // G w₁ for s̈; (G w₂ + C(w₁)) for ṡ²; E w₁ for ṡ (the Coriolis term is even in V)
        let (plus, minus) = (m.generalized_force(&w1, &w2), m.generalized_force(&(-w1), &w2));
        let ua = m.allocate(&m.generalized_force(&zero3, &w1));
        let ub = m.allocate(&((plus + minus) / T::lit(2.0)));
        let uc = m.allocate(&((plus - minus) / T::lit(2.0)));
        let (j, hf) = (self.layout.j(), self.layout.h_f());
        let (j1, j2, r1) = (j * w1, j * w2, hf * w1);
        let dr = &self.drive;
        let fa = SVector::<T, N>::from_fn(|i, _| dr.hub_force(ua[i], T::zero(), j1[i]));
        let fb = SVector::<T, N>::from_fn(|i, _| dr.hub_force(ub[i], T::zero(), j2[i]));
        let fc = SVector::<T, N>::from_fn(|i, _| dr.hub_force(uc[i], j1[i], T::zero()));
        let l = &self.limits;
        let usable = (T::one() - l.margin) * (T::one() - T::lit(GRID_SLACK));
        let rc = SVector::<T, N>::from_fn(|i, _| dr.roller_force(r1[i]) / l.roller_grip_ratio);
        // the centre of gravity's acceleration is Rᵀ q̈: d1 per s̈, d2 per ṡ²
        let grip = usable * l.floor_mu;
        let loads = |a: Vector2<T>| self.loads.loads_standing(m.mass(), l.gravity_m_s2, l.cog_height_m, &a) * grip;
        let n0 = loads(Vector2::zeros());
        let (na, nb) = (loads(d1) - n0, loads(d2) - n0);
        let zero = T::zero();
        let inverse = |x: T| if x == zero { zero } else { T::one() / x };
        let cone_a = SVector::<T, N>::from_fn(|i, _| fa[i] * fa[i] - na[i] * na[i]);
        // |A| below 1e-12 of its scale: the cone is linear in s̈ (the quadratic's A dropped)
        let inv_cone_a = SVector::<T, N>::from_fn(|i, _| {
            let scale = fa[i] * fa[i] + na[i] * na[i];
            if cone_a[i].abs() <= T::lit(1e-12) * scale || scale == zero { zero } else { T::one() / cone_a[i] }
        });
        let plain = (0..N).all(|i| ua[i] != zero && inv_cone_a[i] != zero && cone_a[i] > zero);
        PathLimits {
            plain,
            ua,
            ub,
            uc,
            fa,
            fb,
            fc,
            rc,
            n0,
            na,
            nb,
            inv_ua: ua.map(inverse),
            inv_na: na.map(inverse),
            cone_a,
            inv_cone_a,
            u_max: usable * l.voltage_limit_v,
            speed_per_sd: d1.norm(),
        }
    }
}

/// `lo ≤ x ≤ hi` narrowed by `|a x + r| ≤ b` (`inv_a = 1/a`, 0 when `a` is); `false` when
/// empty.
#[inline]
fn linear<T: Real>(inv_a: T, r: T, b: T, lo: &mut T, hi: &mut T) -> bool {
    if inv_a == T::zero() {
        return r.abs() <= b;
    }
    let (x1, x2) = ((-b - r) * inv_a, (b - r) * inv_a);
    *lo = lo.max(x1.min(x2));
    *hi = hi.min(x1.max(x2));
    true
}

/// One wheel's friction cone at a path point: `‖(p x + q, r)‖ ≤ m x + n` in x = s̈, with what
/// does not depend on the speed worked out once ([`PathLimits`]).
struct Cone<T> {
    p: T,
    m: T,
    inv_m: T,
    /// `p² − m²` and its inverse (0: linear in x).
    a: T,
    inv_a: T,
}

/// `lo ≤ x ≤ hi` narrowed by the cone `‖(p x + q, r)‖ ≤ m x + n` (convex: an interval);
/// `false` when empty.
#[inline]
fn cone<T: Real>(k: &Cone<T>, q: T, r: T, n: T, lo: &mut T, hi: &mut T) -> bool {
    let zero = T::zero();
    let (p, m, a) = (k.p, k.m, k.a);
    // the half-line m x + n ≥ 0
    if m > zero {
        *lo = lo.max(-n * k.inv_m);
    } else if m < zero {
        *hi = hi.min(-n * k.inv_m);
    } else if n < zero {
        return false;
    }
    // (p x + q)² + r² − (m x + n)² ≤ 0: A x² + B x + C ≤ 0
    let b = T::lit(2.0) * (p * q - m * n);
    let c = q * q + r * r - n * n;
    if k.inv_a == zero {
        // linear (or constant) in x
        if b > zero {
            *hi = hi.min(-c / b);
        } else if b < zero {
            *lo = lo.max(-c / b);
        } else if c > zero {
            return false;
        }
        return true;
    }
    let disc = b * b - T::lit(4.0) * a * c;
    if disc < zero {
        // no root: the quadratic keeps the sign of A everywhere
        return a < zero;
    }
    let sq = disc.root();
    let qq = -(b + if b >= zero { sq } else { -sq }) / T::lit(2.0);
    let (mut x1, mut x2) = if qq == zero { (zero, zero) } else { (qq * k.inv_a, c / qq) };
    if x1 > x2 {
        core::mem::swap(&mut x1, &mut x2);
    }
    if a > zero {
        *lo = lo.max(x1);
        *hi = hi.min(x2);
    } else if m > zero {
        // the ray on the loaded side: x → +∞ satisfies the cone
        *lo = lo.max(x2);
    } else {
        *hi = hi.min(x1);
    }
    true
}

impl<T: Real, const N: usize> PathLimits<T, N> {
    /// The path accelerations s̈ the limits allow at path speed `sd`: `(lowest, highest)`, or
    /// `None` when none does.
    pub fn interval(&self, sd: T) -> Option<(T, T)> {
        self.bounds(sd).filter(|(lo, hi)| lo <= hi)
    }

    /// Every bound on s̈ at `sd` intersected, `(lowest, highest)` (crossed, `lowest >
    /// highest`, when they leave nothing), or `None` when one bound alone leaves nothing.
    #[inline]
    fn bounds(&self, sd: T) -> Option<(T, T)> {
        if self.plain {
            return self.plain_bounds(sd);
        }
        let sd2 = sd * sd;
        let inf = T::lit(f64::INFINITY);
        let (mut lo, mut hi) = (-inf, inf);
        for i in 0..N {
            if !linear(self.inv_ua[i], self.ub[i] * sd2 + self.uc[i] * sd, self.u_max, &mut lo, &mut hi) {
                return None;
            }
            let q = self.fb[i] * sd2 + self.fc[i] * sd;
            let n = self.n0[i] + self.nb[i] * sd2;
            let k = Cone { p: self.fa[i], m: self.na[i], inv_m: self.inv_na[i], a: self.cone_a[i], inv_a: self.inv_cone_a[i] };
            if !cone(&k, q, self.rc[i] * sd, n, &mut lo, &mut hi) {
                return None;
            }
        }
        Some((lo, hi))
    }

    /// [`Self::bounds`] where every voltage bound depends on s̈ and every cone is an ellipse
    /// in s̈ (nearly every point of a path): the same operations as [`linear`] and [`cone`]
    /// there (the same numbers), without their branches on the point's constants.
    #[inline]
    fn plain_bounds(&self, sd: T) -> Option<(T, T)> {
        let (zero, half, four) = (T::zero(), T::lit(0.5), T::lit(4.0));
        let sd2 = sd * sd;
        let inf = T::lit(f64::INFINITY);
        let (mut lo, mut hi) = (-inf, inf);
        let mut empty = false;
        // max and min as one comparison each (NaN on the right is passed over, as by
        // `f64::max`); each wheel's bounds folded first, so the wheels do not wait on each other
        let up = |a: T, b: T| if b > a { b } else { a };
        let down = |a: T, b: T| if b < a { b } else { a };
        for i in 0..N {
            let r = self.ub[i] * sd2 + self.uc[i] * sd;
            let (v1, v2) = ((-self.u_max - r) * self.inv_ua[i], (self.u_max - r) * self.inv_ua[i]);
            let (p, m, a) = (self.fa[i], self.na[i], self.cone_a[i]);
            let q = self.fb[i] * sd2 + self.fc[i] * sd;
            let n = self.n0[i] + self.nb[i] * sd2;
            let rr = self.rc[i] * sd;
            let t = -n * self.inv_na[i];
            let (t_lo, t_hi) = if m > zero {
                (t, inf)
            } else if m < zero {
                (-inf, t)
            } else {
                empty |= n < zero;
                (-inf, inf)
            };
            let b = T::lit(2.0) * (p * q - m * n);
            let c = q * q + rr * rr - n * n;
            let disc = b * b - four * a * c;
            empty |= disc < zero;
            let sq = disc.max(zero).root();
            let qq = -(b + if b >= zero { sq } else { -sq }) * half;
            let (x1, x2) = if qq == zero { (zero, zero) } else { (qq * self.inv_cone_a[i], c / qq) };
            let wheel_lo = up(up(down(v1, v2), t_lo), down(x1, x2));
            let wheel_hi = down(down(up(v1, v2), t_hi), up(x1, x2));
            lo = up(lo, wheel_lo);
            hi = down(hi, wheel_hi);
        }
        (!empty).then_some((lo, hi))
    }

    /// The width of the interval at `sd`: negative when the bounds cross, `None` when one
    /// bound alone leaves nothing. `Some(w ≥ 0)` exactly when [`Self::interval`] is `Some`.
    fn width(&self, sd: T) -> Option<T> {
        self.bounds(sd).map(|(lo, hi)| hi - lo)
    }

    /// The largest path speed with a non-empty interval, up to `cap`, to 1e-9 of it: the
    /// interval's width falls through zero there, found by false position (Illinois) inside a
    /// bracket, bisection where a width is not a number to interpolate.
    fn top_speed(&self, cap: T, near: T) -> T {
        let zero = T::zero();
        let fine = |w: Option<T>| w.is_some_and(|w| w >= zero);
        // bracket [lo, hi], lo allowed and hi not: around `near` (the neighbouring grid
        // point's) when it brackets, else by quadrupling from 1
        let mut bracket = None;
        if near > zero {
            let (a, b) = (near * T::lit(0.98), near * T::lit(1.02));
            let wa = self.width(a);
            if fine(wa) {
                let wb = self.width(b);
                if !fine(wb) {
                    bracket = Some((a, wa, b, wb));
                }
            }
        }
        let (mut lo, mut wlo, mut hi, mut whi) = match bracket {
            Some(b) => b,
            None => {
                let w0 = self.width(zero);
                if !fine(w0) {
                    return zero;
                }
                let (mut lo, mut wlo) = (zero, w0);
                let mut hi = T::one();
                let mut whi = self.width(hi);
                while fine(whi) && hi < cap {
                    (lo, wlo) = (hi, whi);
                    hi *= T::lit(4.0);
                    whi = self.width(hi);
                }
                (lo, wlo, hi, whi)
            }
        };
        if hi >= cap {
            let wc = self.width(cap);
            if fine(wc) {
                return cap;
            }
            (hi, whi) = (cap, wc);
        }
        // the side kept last (Illinois: a side kept twice has the other's width halved, so
        // the bracket closes from both ends)
        let mut kept = 0i8;
        for _ in 0..200 {
            if hi - lo <= T::lit(1e-9) * hi {
                break;
            }
            let half = (lo + hi) / T::lit(2.0);
            let mut x = match (wlo, whi) {
                (Some(a), Some(b)) if a.is_finite() && b.is_finite() && a > b => lo + (hi - lo) * (a / (a - b)),
                _ => half,
            };
            if !(x > lo && x < hi) {
                x = half;
            }
            // below the smallest float the midpoint is an end (lo = 0, hi = 5e-324 gave
            // mid = 0 = lo for ever, a plan that never ended)
            if x <= lo || x >= hi {
                break;
            }
            let wx = self.width(x);
            if fine(wx) {
                (lo, wlo) = (x, wx);
                if kept == -1 {
                    whi = whi.map(|w| w / T::lit(2.0));
                }
                kept = -1;
            } else {
                (hi, whi) = (x, wx);
                if kept == 1 {
                    wlo = wlo.map(|w| w / T::lit(2.0));
                }
                kept = 1;
            }
        }
        lo
    }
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

/// The largest `x ∈ [0, from]` with `ok(x)`, where `ok(from)` fails and `ok(0)` is assumed:
/// steps down from `from` by 1e-6, 1e-4, 1/64, 1/16 and 1/4 of it (the first finds a fixed
/// point that missed by its rounding, the others a speed the next grid point's limits hold
/// down), then bisection to 1e-6 of the speed.
fn largest_below<T: Real>(from: T, ok: &dyn Fn(T) -> bool) -> T {
    let (mut lo, mut hi) = (T::zero(), from);
    for d in [1e-6, 1e-4, 1.0 / 64.0, 1.0 / 16.0, 0.25] {
        let x = from * (T::one() - T::lit(d));
        if ok(x) {
            lo = x;
            break;
        }
        hi = x;
    }
    for _ in 0..60 {
        if hi - lo <= T::lit(1e-6) * hi {
            break;
        }
        let m = (lo + hi) / T::lit(2.0);
        if ok(m) {
            lo = m;
        } else {
            hi = m;
        }
    }
    lo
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
        let grid: [T; K] = core::array::from_fn(|i| grid_point(end, i, K));
        let at = |i: usize| grid[i];
        let lim: [PathLimits<T, N>; K] = core::array::from_fn(|i| set.along(&path.at(at(i))));
        let cap_speed = T::lit(1e6);
        let mut top = [zero; K];
        for i in 0..K {
            let cap = match ends.max_speed_m_s {
                Some(v) if lim[i].speed_per_sd > zero => (v / lim[i].speed_per_sd).min(cap_speed),
                _ => cap_speed,
            };
            top[i] = lim[i].top_speed(cap, if i > 0 { top[i - 1] } else { zero });
        }
        let len = |i: usize| at(i + 1) - at(i);
        // the limits halfway along each step
        let mid: [PathLimits<T, N>; K] =
            core::array::from_fn(|i| set.along(&path.at(if i + 1 < K { (at(i) + at(i + 1)) / two } else { end })));
        // whether the step from speed x at i with s̈ = a is allowed halfway and at i + 1
        let holds = |i: usize, x: T, a: T| {
            let y2 = (x * x + a * two * len(i)).max(zero);
            let inside = |l: &PathLimits<T, N>, v2: T| l.interval(v2.root()).is_some_and(|(lo, hi)| a >= lo && a <= hi);
            inside(&lim[i + 1], y2) && inside(&mid[i], (x * x + y2) / two)
        };
        // backward: the controllable speeds, [0, ctl[i]]: from there some s̈ the limits allow
        // at i reaches a controllable speed at i + 1 (TOPP-RA's backward pass)
        let mut ctl = [zero; K];
        ctl[K - 1] = ends.end_speed.unwrap_or(top[K - 1]).min(top[K - 1]);
        for i in (0..K - 1).rev() {
            let (c2, l2) = (ctl[i + 1] * ctl[i + 1], two * len(i));
            let ok = |x: T| {
                let Some((lo, hi)) = lim[i].interval(x) else { return false };
                let (lo, hi) = (lo.max(-x * x / l2), hi.min((c2 - x * x) / l2));
                lo <= hi && [0, 4, 2, 1, 3].iter().any(|&k| holds(i, x, lo + (hi - lo) * T::lit(k as f64 / 4.0)))
            };
            // the hardest braking that lands on ctl[i + 1], allowed at i, halfway and at i + 1:
            // x² = c² − 2 len s̈ with s̈ the highest of the three lowest s̈ (at i + 1 the speed
            // is ctl[i + 1] itself, halfway (x² + c²)/2), a fixed point found in a few steps
            // (the bounds vary slowly with x); a search below it if it fails
            let mut x = top[i];
            if !ok(x) {
                let far = lim[i + 1].interval(ctl[i + 1]).map(|(lo, _)| lo);
                for _ in 0..6 {
                    let Some((lo, _)) = lim[i].interval(x) else { break };
                    let half = mid[i].interval(((x * x + c2) / two).root()).map(|(lo, _)| lo);
                    let a = [far, half].into_iter().flatten().fold(lo, T::max);
                    let next = (c2 - a * l2).max(zero).root().min(top[i]);
                    let settled = (next - x).abs() <= T::lit(1e-12) * x;
                    x = next;
                    if settled {
                        break;
                    }
                }
                let fixed = x * (T::one() - T::lit(1e-9));
                x = if ok(fixed) { fixed } else { largest_below(fixed, &ok) };
            }
            ctl[i] = x;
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
        // forward: the highest s̈ allowed at i that stays controllable at i + 1, lowered (by
        // bisection) until it is allowed halfway and at i + 1 too
        let mut sd = [zero; K];
        sd[0] = first;
        for i in 0..K - 1 {
            let (x, l2) = (sd[i], two * len(i));
            let (c2, x2) = (ctl[i + 1] * ctl[i + 1], x * x);
            let (lo, hi) = lim[i].interval(x).unwrap_or((zero, zero));
            let (lo, hi) = (lo.max(-x2 / l2), hi.min((c2 - x2) / l2));
            let reach = |a: T| (x2 + a * l2).max(zero).root();
            let holds = |a: T| holds(i, x, a);
            // the highest of 17 evenly spaced s̈ in [lo, hi] that holds, then bisection above it
            let hi = hi.max(lo);
            let pick = |k: usize| lo + (hi - lo) * T::lit(k as f64 / 16.0);
            let mut a = hi;
            if !holds(hi) {
                // the far end's (and the middle's) bound at the speed it reaches: a fixed point
                // from above in a few steps; the scan and bisection below if it does not hold
                for _ in 0..4 {
                    let y = reach(a);
                    let far = lim[i + 1].interval(y).map_or(lo, |(_, h)| h);
                    let m = mid[i].interval(((x2 + y * y) / two).root()).map_or(lo, |(_, h)| h);
                    let next = a.min(far).min(m).max(lo);
                    let settled = (next - a).abs() <= T::lit(1e-12) * (a.abs() + T::one());
                    a = next;
                    if settled {
                        break;
                    }
                }
                let fixed = a - T::lit(1e-9) * (a.abs() + T::one());
                if fixed >= lo && holds(fixed) {
                    a = fixed;
                } else if let Some(k) = (0..16).rev().find(|&k| holds(pick(k))) {
                    let (mut good, mut bad) = (pick(k), pick(k + 1));
                    for _ in 0..40 {
                        let m = (good + bad) / two;
                        if holds(m) {
                            good = m;
                        } else {
                            bad = m;
                        }
                    }
                    a = good;
                } else {
                    a = hi;
                }
            }
            sd[i + 1] = reach(a).min(ctl[i + 1]);
        }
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

//! The limits at one point of a path in the path's speed: every bound of the feasible set
//! (a wheel's voltage with its back-EMF, its friction ellipse under load transfer) as
//! `a s̈ + b ṡ² + c ṡ` forms ([`PathLimits`], made by [`FeasibleSet::along`]), the interval of
//! s̈ they allow at a speed ṡ in closed form, and the speed limit: the largest ṡ with a
//! non-empty interval. What [`super::timing`]'s passes evaluate, thousands of times a plan.

use core::cell::Cell;

use nalgebra::{SVector, Vector2, Vector3};

use super::feasible::FeasibleSet;
use super::path::PathPoint;
use super::search::{last_good, tolerance};
use crate::real::Real;

/// The share of the limits (after the margin) a time-scaling leaves unused at its grid points,
/// for the path's variation between them: the tests find the worst sample between grid points
/// within it.
pub const GRID_SLACK: f64 = 0.01;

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
    pub(super) speed_per_sd: T,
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
        let rc = SVector::<T, N>::from_fn(|i, _| dr.roller_force(r1[i]) / l.contact.roller_grip_ratio);
        // the centre of gravity's acceleration is Rᵀ q̈: d1 per s̈, d2 per ṡ²
        let grip = usable * l.contact.floor_mu;
        let loads = |a: Vector2<T>| self.loads.loads_standing(m.mass(), l.contact.gravity_m_s2, l.contact.cog_height_m, &a) * grip;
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
    pub(super) fn bounds(&self, sd: T) -> Option<(T, T)> {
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

    /// A bracket of the speed limit around `guess` (the limit extrapolated from the grid
    /// points before), `(lo, its width, hi, its width)` with `lo` allowed and `hi` not: `spread`
    /// of the guess either way (how far off the guess is likely to be), widened until it
    /// brackets, each time to a quarter past where the last two widths put the limit (at least
    /// twice, at most 64 times as far; eightfold where they cannot say); `None` when that passes
    /// 0 or three times the guess.
    #[allow(clippy::type_complexity)]
    fn around(guess: T, spread: T, width: impl Fn(T) -> Option<T>) -> Option<(T, Option<T>, T, Option<T>)> {
        let fine = |w: Option<T>| w.is_some_and(|w| w >= T::zero());
        // the next spread: past where the widths at `(x, wx)` and `(y, wy)` fall to 0, as a
        // share of the guess (`y` the point further out)
        let wider = |d: T, (x, wx): (T, Option<T>), (y, wy): (T, Option<T>)| {
            let eight = d * T::lit(8.0);
            let (Some(wx), Some(wy)) = (wx, wy) else { return eight };
            let r = y + (y - x) * wy / (wx - wy);
            let to = ((r + (r - y) / T::lit(4.0)) / guess - T::one()).abs();
            if to.is_finite() && wx != wy { to.max(d * T::lit(2.0)).min(d * T::lit(64.0)) } else { eight }
        };
        let mut d = spread;
        let a = guess * (T::one() - d);
        let wa = width(a);
        if fine(wa) {
            let (mut lo, mut wlo) = (a, wa);
            loop {
                let b = guess * (T::one() + d);
                let wb = width(b);
                if !fine(wb) {
                    return Some((lo, wlo, b, wb));
                }
                d = wider(d, (lo, wlo), (b, wb));
                (lo, wlo) = (b, wb);
                if d > T::lit(3.0) {
                    return None;
                }
            }
        }
        let (mut hi, mut whi) = (a, wa);
        let mut before = None;
        loop {
            d = match before {
                Some(p) => wider(d, p, (hi, whi)),
                None => d * T::lit(8.0),
            };
            if d >= T::one() {
                return None;
            }
            let b = guess * (T::one() - d);
            let wb = width(b);
            if fine(wb) {
                return Some((b, wb, hi, whi));
            }
            before = Some((hi, whi));
            (hi, whi) = (b, wb);
        }
    }

    /// The largest path speed with a non-empty interval, up to `cap`, to 1e-9 of it (to four
    /// epsilons in `f32`): the interval's width falls through zero there, found by false
    /// position ([`last_good`]) inside a bracket around `guess` ([`Self::around`]; 0 for
    /// none), else by quadrupling from 1; with the interval there when it was found on the
    /// way.
    pub(super) fn top_speed(&self, cap: T, guess: T, spread: T) -> (T, Option<(T, T)>) {
        let zero = T::zero();
        let fine = |w: Option<T>| w.is_some_and(|w| w >= zero);
        // the interval's width at `sd` (negative when the bounds cross, `None` when one bound
        // alone leaves nothing); the last speed with an interval, and the interval: the
        // answer's, where the search ends on it
        let last = Cell::new(None);
        let width = |sd: T| {
            let b = self.bounds(sd);
            if let Some((lo, hi)) = b.filter(|(lo, hi)| lo <= hi) {
                last.set(Some((sd, (lo, hi))));
            }
            b.map(|(lo, hi)| hi - lo)
        };
        let found = |sd: T| (sd, last.get().filter(|&(at, _)| at == sd).map(|(_, b)| b));
        if guess >= cap && fine(width(cap)) {
            return found(cap);
        }
        let bracket = if guess > zero && guess.is_finite() { Self::around(guess, spread, width) } else { None };
        let (lo, wlo, mut hi, mut whi) = match bracket {
            Some(b) => b,
            None => {
                let w0 = width(zero);
                if !fine(w0) {
                    return (zero, None);
                }
                let (mut lo, mut wlo) = (zero, w0);
                let mut hi = T::one();
                let mut whi = width(hi);
                while fine(whi) && hi < cap {
                    (lo, wlo) = (hi, whi);
                    hi *= T::lit(4.0);
                    whi = width(hi);
                }
                (lo, wlo, hi, whi)
            }
        };
        if hi >= cap {
            let wc = width(cap);
            if fine(wc) {
                return found(cap);
            }
            (hi, whi) = (cap, wc);
        }
        let nan = T::lit(f64::NAN);
        let probe = |x: T| {
            let w = width(x);
            (fine(w), w.unwrap_or(nan))
        };
        found(last_good((lo, wlo.unwrap_or(nan)), (hi, whi.unwrap_or(nan)), |x| tolerance::<T>() * x, probe))
    }
}

//! Geometric paths: where the robot goes, `q(s) = (x m, y m, θ rad)` in the world frame, as a
//! function of a path parameter `s ∈ [0, end]`, with its first two derivatives. When it goes
//! there is the time-scaling's job ([`super::timing`]).
//!
//! A planar [`Curve`] (a segment, the circle of eq. (21), a lemniscate, a smoothed polyline)
//! gets its heading from a [`Heading`] profile ([`Headed`]); a [`Bezier`] is a path in x, y and
//! θ at once (the point-to-point planner's). No heap: a [`Spline`] holds at most
//! [`MAX_WAYPOINTS`].

use nalgebra::{Vector2, Vector3};

use crate::error::{Domain, ParamError, check};
use crate::real::Real;

/// A point of a path: `q(s)`, `dq/ds`, `d²q/ds²` (x, y, θ; world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint<T: Real> {
    /// Pose, m, m, rad.
    pub q: Vector3<T>,
    /// First derivative in the path parameter.
    pub dq: Vector3<T>,
    /// Second derivative in the path parameter.
    pub ddq: Vector3<T>,
}

/// A path in x, y and θ.
pub trait Path<T: Real> {
    /// The parameter's end: `s ∈ [0, end]`.
    fn end(&self) -> T;
    /// The point at `s` (clamped to `[0, end]`).
    fn at(&self, s: T) -> PathPoint<T>;
}

/// A planar curve `p(s)` with three derivatives (the third for a heading along it).
pub trait Curve<T: Real> {
    /// The parameter's end: `s ∈ [0, end]`.
    fn end(&self) -> T;
    /// `p, p', p'', p'''` at `s`.
    fn at(&self, s: T) -> [Vector2<T>; 4];
}

/// A straight segment from `a` to `b`, parameterised by arc length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment<T: Real> {
    a: Vector2<T>,
    dir: Vector2<T>,
    length: T,
}

impl<T: Real> Segment<T> {
    /// From `a` to `b` (m); `None` if they coincide or are not finite.
    pub fn new(a: [T; 2], b: [T; 2]) -> Option<Self> {
        let (a, b) = (Vector2::new(a[0], a[1]), Vector2::new(b[0], b[1]));
        let length = (b - a).norm();
        (length.is_finite() && length > T::lit(1e-12)).then(|| Self { a, dir: (b - a) / length, length })
    }
}

impl<T: Real> Curve<T> for Segment<T> {
    fn end(&self) -> T {
        self.length
    }
    fn at(&self, s: T) -> [Vector2<T>; 4] {
        let s = s.max(T::zero()).min(self.length);
        [self.a + self.dir * s, self.dir, Vector2::zeros(), Vector2::zeros()]
    }
}

/// The circle of eq. (21), `p = c + r (sin u, −cos u)`, `turns` times round (negative:
/// clockwise), parameterised by arc length `s = r |u|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CirclePath<T: Real> {
    center: Vector2<T>,
    radius: T,
    turns: T,
}

impl<T: Real> CirclePath<T> {
    /// Radius in (0, 1e4] m, centre within ±1e5 m, turns in [−1e3, 1e3] and not 0.
    pub fn new(center_m: [T; 2], radius_m: T, turns: T) -> Result<Self, ParamError> {
        check("center_m[0]", center_m[0].as_f64(), "m", Domain::Closed { min: -1e5, max: 1e5 })?;
        check("center_m[1]", center_m[1].as_f64(), "m", Domain::Closed { min: -1e5, max: 1e5 })?;
        check("radius_m", radius_m.as_f64(), "m", Domain::Closed { min: 1e-3, max: 1e4 })?;
        check("turns", turns.abs().as_f64(), "", Domain::Closed { min: 1e-3, max: 1e3 })?;
        Ok(Self { center: Vector2::new(center_m[0], center_m[1]), radius: radius_m, turns })
    }
}

impl<T: Real> Curve<T> for CirclePath<T> {
    fn end(&self) -> T {
        T::two_pi() * self.radius * self.turns.abs()
    }
    fn at(&self, s: T) -> [Vector2<T>; 4] {
        let s = s.max(T::zero()).min(self.end());
        let r = self.radius;
        let k = if self.turns < T::zero() { -T::one() } else { T::one() };
        let (sn, cs) = (k * s / r).sincos();
        let (k1, k2, k3) = (k, k * k / r, k * k * k / (r * r));
        [
            self.center + Vector2::new(r * sn, -r * cs),
            Vector2::new(cs * k1, sn * k1),
            Vector2::new(-sn * k2, cs * k2),
            Vector2::new(-cs * k3, -sn * k3),
        ]
    }
}

/// The figure eight of Gerono, `p = c + a (sin u, sin u cos u)`, `u ∈ [0, 2π laps]`: it starts
/// at the centre heading 45° up and crosses it once per half lap. The parameter is `u`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lemniscate<T: Real> {
    center: Vector2<T>,
    half_width: T,
    laps: T,
}

impl<T: Real> Lemniscate<T> {
    /// Half width `a` in (0, 1e4] m (the height is `a`), centre within ±1e5 m, laps in
    /// (0, 1e3].
    pub fn new(center_m: [T; 2], half_width_m: T, laps: T) -> Result<Self, ParamError> {
        check("center_m[0]", center_m[0].as_f64(), "m", Domain::Closed { min: -1e5, max: 1e5 })?;
        check("center_m[1]", center_m[1].as_f64(), "m", Domain::Closed { min: -1e5, max: 1e5 })?;
        check("half_width_m", half_width_m.as_f64(), "m", Domain::Closed { min: 1e-3, max: 1e4 })?;
        check("laps", laps.as_f64(), "", Domain::Closed { min: 1e-3, max: 1e3 })?;
        Ok(Self { center: Vector2::new(center_m[0], center_m[1]), half_width: half_width_m, laps })
    }
}

impl<T: Real> Curve<T> for Lemniscate<T> {
    fn end(&self) -> T {
        T::two_pi() * self.laps
    }
    fn at(&self, u: T) -> [Vector2<T>; 4] {
        let u = u.max(T::zero()).min(self.end());
        let a = self.half_width;
        let (s1, c1) = u.sincos();
        let (s2, c2) = (u + u).sincos();
        let half = T::lit(0.5);
        [
            self.center + Vector2::new(a * s1, a * half * s2),
            Vector2::new(a * c1, a * c2),
            Vector2::new(-a * s1, -T::lit(2.0) * a * s2),
            Vector2::new(-a * c1, -T::lit(4.0) * a * c2),
        ]
    }
}

/// The most waypoints a [`Spline`] takes.
pub const MAX_WAYPOINTS: usize = 32;

/// A polyline of waypoints smoothed to continuous curvature: the natural cubic spline through
/// them in x, y (and θ, when headings are given at the waypoints), parameterised by the
/// chord length between them (close to arc length).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spline<T: Real> {
    count: usize,
    /// Knot parameters (cumulative chord length), m.
    knots: [T; MAX_WAYPOINTS],
    /// Values at the knots, x, y, θ.
    values: [Vector3<T>; MAX_WAYPOINTS],
    /// Second derivatives at the knots.
    second: [Vector3<T>; MAX_WAYPOINTS],
    headings: bool,
}

/// Why a spline cannot be made.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SplineError {
    /// Fewer than two waypoints, or more than [`MAX_WAYPOINTS`].
    #[error("a path takes 2 to {MAX_WAYPOINTS} waypoints; got {0}")]
    Count(usize),
    /// Two consecutive waypoints coincide.
    #[error("waypoint {0} and the next coincide: consecutive waypoints must be at least 1 mm apart")]
    Repeated(usize),
    /// A coordinate outside ±1e5 m (or a heading outside ±1e4 rad), or not finite.
    #[error("waypoint {0}: coordinates must be finite, within +-1e5 m (headings +-1e4 rad)")]
    Range(usize),
}

impl<T: Real> Spline<T> {
    /// Through `points` (x m, y m); with `headings` (rad, one per point) the heading is splined
    /// through them too, else it is left 0 (give the path a [`Heading`] with [`Headed`]).
    pub fn new(points: &[[T; 2]], headings: Option<&[T]>) -> Result<Self, SplineError> {
        let n = points.len();
        if !(2..=MAX_WAYPOINTS).contains(&n) || headings.is_some_and(|h| h.len() != n) {
            return Err(SplineError::Count(n));
        }
        let mut values = [Vector3::zeros(); MAX_WAYPOINTS];
        for (i, p) in points.iter().enumerate() {
            let h = headings.map_or(T::zero(), |h| h[i]);
            let ok = |v: T, lim: f64| v.is_finite() && v.abs() <= T::lit(lim);
            if !(ok(p[0], 1e5) && ok(p[1], 1e5) && ok(h, 1e4)) {
                return Err(SplineError::Range(i));
            }
            values[i] = Vector3::new(p[0], p[1], h);
        }
        let mut knots = [T::zero(); MAX_WAYPOINTS];
        for i in 1..n {
            let d = (values[i].xy() - values[i - 1].xy()).norm();
            if d < T::lit(1e-3) {
                return Err(SplineError::Repeated(i - 1));
            }
            knots[i] = knots[i - 1] + d;
        }
        // natural spline: M_0 = M_{n−1} = 0, the tridiagonal system for the inner second
        // derivatives solved by the Thomas algorithm, all three channels at once
        let mut second = [Vector3::zeros(); MAX_WAYPOINTS];
        let (mut cp, mut dp) = ([T::zero(); MAX_WAYPOINTS], [Vector3::zeros(); MAX_WAYPOINTS]);
        let two = T::lit(2.0);
        for i in 1..n - 1 {
            let (h0, h1) = (knots[i] - knots[i - 1], knots[i + 1] - knots[i]);
            let rhs = ((values[i + 1] - values[i]) / h1 - (values[i] - values[i - 1]) / h0) * T::lit(6.0);
            let (a, b, c) = (h0, two * (h0 + h1), h1);
            let m = b - a * cp[i - 1];
            cp[i] = c / m;
            dp[i] = (rhs - dp[i - 1] * a) / m;
        }
        for i in (1..n - 1).rev() {
            second[i] = dp[i] - second[i + 1] * cp[i];
        }
        Ok(Self { count: n, knots, values, second, headings: headings.is_some() })
    }

    /// Whether headings were given at the waypoints.
    pub fn has_headings(&self) -> bool {
        self.headings
    }

    /// Value and three derivatives of all three channels at `s`.
    fn eval(&self, s: T) -> [Vector3<T>; 4] {
        let n = self.count;
        let s = s.max(T::zero()).min(self.knots[n - 1]);
        let mut i = 0;
        while i + 2 < n && s > self.knots[i + 1] {
            i += 1;
        }
        let h = self.knots[i + 1] - self.knots[i];
        let (a, b) = ((self.knots[i + 1] - s) / h, (s - self.knots[i]) / h);
        let (y0, y1, m0, m1) = (self.values[i], self.values[i + 1], self.second[i], self.second[i + 1]);
        let six = T::lit(6.0);
        let v = y0 * a + y1 * b + (m0 * (a * a * a - a) + m1 * (b * b * b - b)) * (h * h / six);
        let d1 = (y1 - y0) / h + (m1 * (T::lit(3.0) * b * b - T::one()) - m0 * (T::lit(3.0) * a * a - T::one())) * (h / six);
        let d2 = m0 * a + m1 * b;
        let d3 = (m1 - m0) / h;
        [v, d1, d2, d3]
    }
}

impl<T: Real> Curve<T> for Spline<T> {
    fn end(&self) -> T {
        self.knots[self.count - 1]
    }
    fn at(&self, s: T) -> [Vector2<T>; 4] {
        self.eval(s).map(|v| v.xy())
    }
}

/// How the heading runs along a planar curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Heading<T: Real> {
    /// Constant, rad.
    Fixed(T),
    /// Facing along the curve's tangent plus an offset, rad.
    AlongPath(T),
    /// From one heading to another in proportion to the path parameter, rad. (Headings given
    /// at a spline's waypoints: [`SplinePath`].)
    Linear(T, T),
}

/// How many knots a heading along the path keeps to unwrap the tangent's angle.
const UNWRAP_KNOTS: usize = 64;

/// A planar curve with a heading profile: a [`Path`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Headed<C> {
    curve: C,
    heading: Heading<f64>,
    /// The tangent's unwrapped angle at evenly spaced knots (for [`Heading::AlongPath`]).
    unwrapped: [f64; UNWRAP_KNOTS + 1],
}

impl<C> Headed<C> {
    /// The curve.
    pub fn curve(&self) -> &C {
        &self.curve
    }
}

/// The tangent's angle at `s`, continued from `near` (the nearest of its 2π branches).
fn tangent_angle<T: Real>(d: Vector2<T>, near: f64) -> f64 {
    let a = nalgebra::RealField::atan2(d.y.as_f64(), d.x.as_f64());
    let tau = core::f64::consts::TAU;
    a + tau * nalgebra::ComplexField::round((near - a) / tau)
}

impl<C> Headed<C> {
    /// `curve` with `heading`.
    pub fn new<T: Real>(curve: C, heading: Heading<T>) -> Self
    where
        C: Curve<T>,
    {
        let heading = match heading {
            Heading::Fixed(h) => Heading::Fixed(h.as_f64()),
            Heading::AlongPath(o) => Heading::AlongPath(o.as_f64()),
            Heading::Linear(a, b) => Heading::Linear(a.as_f64(), b.as_f64()),
        };
        let mut unwrapped = [0.0; UNWRAP_KNOTS + 1];
        if let Heading::AlongPath(_) = heading {
            let end = curve.end();
            let mut near = 0.0;
            for (k, u) in unwrapped.iter_mut().enumerate() {
                let s = end * T::lit(k as f64 / UNWRAP_KNOTS as f64);
                *u = tangent_angle(curve.at(s)[1], near);
                near = *u;
            }
        }
        Self { curve, heading, unwrapped }
    }
}

impl<T: Real, C: Curve<T>> Path<T> for Headed<C> {
    fn end(&self) -> T {
        self.curve.end()
    }
    fn at(&self, s: T) -> PathPoint<T> {
        let end = self.curve.end();
        let [p, d1, d2, d3] = self.curve.at(s);
        let zero = T::zero();
        let (th, th1, th2) = match self.heading {
            Heading::Fixed(h) => (T::lit(h), zero, zero),
            Heading::Linear(a, b) => {
                let f = (s.max(zero).min(end) / end).as_f64();
                (T::lit(a + (b - a) * f), T::lit(b - a) / end, zero)
            }
            Heading::AlongPath(offset) => {
                let f = (s.max(zero).min(end) / end).as_f64() * UNWRAP_KNOTS as f64;
                let k = (nalgebra::ComplexField::round(f) as usize).min(UNWRAP_KNOTS);
                let th = tangent_angle(d1, self.unwrapped[k]) + offset;
                // θ' = (p' × p'') / |p'|², θ'' its derivative
                let (n, d) = (d1.perp(&d2), d1.norm_squared());
                if d <= zero {
                    (T::lit(th), zero, zero)
                } else {
                    let (n1, dd) = (d1.perp(&d3), T::lit(2.0) * d1.dot(&d2));
                    (T::lit(th), n / d, (n1 * d - n * dd) / (d * d))
                }
            }
        };
        PathPoint { q: Vector3::new(p.x, p.y, th), dq: Vector3::new(d1.x, d1.y, th1), ddq: Vector3::new(d2.x, d2.y, th2) }
    }
}

/// A spline with headings at its waypoints as a path of its own: x, y and θ splined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplinePath<T: Real>(pub Spline<T>);

impl<T: Real> Path<T> for SplinePath<T> {
    fn end(&self) -> T {
        self.0.end()
    }
    fn at(&self, s: T) -> PathPoint<T> {
        let [q, dq, ddq, _] = self.0.eval(s);
        PathPoint { q, dq, ddq }
    }
}

/// A cubic Bézier curve in x, y and θ together, `s ∈ [0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bezier<T: Real> {
    /// The four control points.
    pub points: [Vector3<T>; 4],
}

impl<T: Real> Path<T> for Bezier<T> {
    fn end(&self) -> T {
        T::one()
    }
    fn at(&self, s: T) -> PathPoint<T> {
        let [p0, p1, p2, p3] = self.points;
        let s = s.max(T::zero()).min(T::one());
        let r = T::one() - s;
        let (three, six) = (T::lit(3.0), T::lit(6.0));
        PathPoint {
            q: p0 * (r * r * r) + p1 * (three * r * r * s) + p2 * (three * r * s * s) + p3 * (s * s * s),
            dq: (p1 - p0) * (three * r * r) + (p2 - p1) * (six * r * s) + (p3 - p2) * (three * s * s),
            ddq: (p2 - p1 * T::lit(2.0) + p0) * (six * r) + (p3 - p2 * T::lit(2.0) + p1) * (six * s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of `at` against its derivatives.
    fn check_derivatives<P: Path<f64>>(p: &P, tol: f64) {
        let h = 1e-5 * p.end();
        for k in 1..40 {
            let s = p.end() * k as f64 / 40.0;
            let (a, b, m) = (p.at(s - h), p.at(s + h), p.at(s));
            let d1 = (b.q - a.q) / (2.0 * h);
            let d2 = (b.dq - a.dq) / (2.0 * h);
            assert!((d1 - m.dq).norm() < tol * (1.0 + m.dq.norm()), "s = {s}: dq {} against {}", m.dq, d1);
            assert!((d2 - m.ddq).norm() < tol * (1.0 + m.ddq.norm()), "s = {s}: ddq {} against {}", m.ddq, d2);
        }
    }

    #[test]
    fn every_path_s_derivatives_are_its_slopes() {
        check_derivatives(&Headed::new(Segment::new([0.0, 0.0], [1.0, 2.0]).unwrap(), Heading::Linear(0.0, 1.0)), 1e-6);
        let c = CirclePath::new([0.5, 0.0], 0.5, -1.5).unwrap();
        check_derivatives(&Headed::new(c, Heading::AlongPath(0.3)), 1e-6);
        check_derivatives(&Headed::new(Lemniscate::new([0.0, 0.0], 1.0, 1.0).unwrap(), Heading::AlongPath(0.0)), 1e-5);
        let pts = [[0.0, 0.0], [1.0, 0.2], [1.5, 1.0], [0.5, 1.5], [0.0, 1.0]];
        let sp = Spline::new(&pts, Some(&[0.0, 0.5, 1.0, 2.0, 3.0])).unwrap();
        check_derivatives(&SplinePath(sp), 1e-5);
        check_derivatives(&Headed::new(Spline::new(&pts, None).unwrap(), Heading::AlongPath(0.0)), 1e-5);
        let b =
            Bezier { points: [Vector3::zeros(), Vector3::new(0.3, 0.1, 0.2), Vector3::new(0.7, 0.9, 0.5), Vector3::new(1.0, 1.0, 1.0)] };
        check_derivatives(&b, 1e-6);
    }

    #[test]
    fn the_circle_is_eq_21_and_the_heading_along_it_turns_once_per_lap() {
        let c = Headed::new(CirclePath::new([0.0, 0.0], 0.5, 1.0).unwrap(), Heading::AlongPath(0.0));
        let end = c.end();
        assert!((end - core::f64::consts::PI).abs() < 1e-12);
        // eq. (21) at ω t = u: x = r sin u, y = −r cos u
        let p = c.at(0.25 * end);
        assert!((p.q.x - 0.5).abs() < 1e-12 && p.q.y.abs() < 1e-12);
        // the heading is continuous over the whole lap: 0 → 2π
        let mut last: f64 = c.at(0.0).q.z;
        for k in 1..=1000 {
            let th: f64 = c.at(end * k as f64 / 1000.0).q.z;
            assert!((th - last).abs() < 0.01, "heading jumps at {k}: {last} to {th}");
            last = th;
        }
        assert!((last - core::f64::consts::TAU).abs() < 1e-9, "{last}");
        // curvature 1/r: θ' = 2 per metre
        assert!((c.at(0.3).dq.z - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_spline_passes_through_its_waypoints_with_continuous_curvature() {
        let pts: [[f64; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [2.0, 1.5]];
        let s = Spline::new(&pts, None).unwrap();
        for (i, p) in pts.iter().enumerate() {
            let v = s.at(s.knots[i])[0];
            assert!((v.x - p[0]).abs() < 1e-12 && (v.y - p[1]).abs() < 1e-12, "waypoint {i}: {v}");
        }
        // second derivative continuous at the inner knots, zero at the ends (natural)
        for i in 1..3 {
            let (a, b) = (s.at(s.knots[i] - 1e-9)[2], s.at(s.knots[i] + 1e-9)[2]);
            assert!((a - b).norm() < 1e-6, "curvature jumps at knot {i}: {a} vs {b}");
        }
        assert!(s.at(0.0)[2].norm() < 1e-12 && s.at(s.end())[2].norm() < 1e-12);
        assert_eq!(Spline::<f64>::new(&pts[..1], None).unwrap_err(), SplineError::Count(1));
        assert_eq!(Spline::new(&[[0.0, 0.0], [0.0, 0.0]], None).unwrap_err(), SplineError::Repeated(0));
        assert_eq!(Spline::new(&[[0.0, 0.0], [f64::NAN, 0.0]], None).unwrap_err(), SplineError::Range(1));
    }
}

//! The fastest move along one axis to rest at a goal under a voltage limit with back-EMF: a
//! closed form (bang-bang, as Pontryagin's principle gives for `g v̇ = h s − e v`). The 1-D
//! reference the point-to-point planner is tested against.

use crate::real::Real;

/// The fastest move along one axis to rest at a goal, from any speed, as a voltage limit
/// allows, on a model whose dynamics along that axis are `g v̇ = h s − e v` with the voltage
/// scale `s ∈ [−1, 1]`: `s = first` until `switch_s`, then `s = −first` until it stops at the
/// goal at `duration_s` (bang-bang, as Pontryagin's principle gives for this system). Its top
/// speed `h / e` and time constant `g / e` make every arc a closed form; only the switch time
/// is solved for, by bisection on a monotone function.
///
/// Replanning is consistent: the move from any state on a move is that move's remainder (a
/// test checks), so planning afresh every control period does not overshoot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BangBang1d<T: Real> {
    /// The first arc's voltage sign: +1 towards the goal, −1 away (braking first, when the
    /// start is too fast to stop at the goal).
    pub first: T,
    /// When to reverse, s.
    pub switch_s: T,
    /// When it stops at the goal, s.
    pub duration_s: T,
    /// The speed at the switch, m/s (or rad/s).
    pub peak_speed: T,
}

impl<T: Real> BangBang1d<T> {
    /// The fastest rest-to-rest move over `distance` (> 0): [`BangBang1d::to_rest`] from rest.
    pub fn rest_to_rest(distance: T, g: T, h: T, e: T) -> Option<Self> {
        if !distance.is_finite() || distance <= T::zero() {
            return None;
        }
        Self::to_rest(distance, T::zero(), g, h, e)
    }

    /// The fastest move from speed `v0` to rest `distance` ahead (either sign), for
    /// `g v̇ = h s − e v`, `|s| ≤ 1`, with `g`, `h`, `e` > 0 and `|v0|` below the top speed
    /// `h / e`. `None` for parameters outside that.
    pub fn to_rest(distance: T, v0: T, g: T, h: T, e: T) -> Option<Self> {
        let zero = T::zero();
        if !(g > zero && h > zero && e > zero && distance.is_finite() && v0.is_finite() && v0.abs() < h / e) {
            return None;
        }
        // pushing towards +: reachable are the goals at or past where full braking from v0 stops;
        // others are reached by the mirror image (push −, then +)
        if let Some(m) = Self::plus_first(distance, v0, g, h, e) {
            return Some(m);
        }
        Self::plus_first(-distance, -v0, g, h, e).map(|m| Self { first: -m.first, peak_speed: -m.peak_speed, ..m })
    }

    /// `s = +1` for `t1`, then `s = −1` to rest, landing at `distance`; `None` when even
    /// `t1` at its least lands past it.
    fn plus_first(distance: T, v0: T, g: T, h: T, e: T) -> Option<Self> {
        let (zero, one, two) = (T::zero(), T::one(), T::lit(2.0));
        let (vmax, tau) = (h / e, g / e);
        // under s = +1: v(t) = vmax + (v0 − vmax) e^{−t/τ}, x(t) = vmax t + τ (v0 − vmax)(1 − e^{−t/τ});
        // braking at s = −1 from v1 ≥ 0 to rest takes tb = τ ln(1 + v1/vmax) and covers τ v1 − vmax tb
        let land = |t1: T| {
            let decay = (-t1 / tau).exp();
            let v1 = vmax + (v0 - vmax) * decay;
            let x1 = vmax * t1 + tau * (v0 - vmax) * (one - decay);
            let tb = tau * (one + v1 / vmax).ln();
            (x1 + tau * v1 - vmax * tb, v1, tb)
        };
        // the first arc lasts at least until the speed is not negative (a robot moving away)
        let t_min = if v0 < zero { tau * ((vmax - v0) / vmax).ln() } else { zero };
        // a goal where full braking stops (to 1e-9 of the move's scale) is reached by braking
        // alone: a state a hair past it would otherwise plan an overshoot and return of
        // √(hair) (a replan from a state on a plan must be that plan's remainder)
        let eps = T::lit(1e-9) * (distance.abs() + vmax * tau);
        let (at_least, v_least, tb_least) = land(t_min);
        if (at_least - distance).abs() <= eps {
            return Some(Self { first: one, switch_s: t_min, duration_s: t_min + tb_least, peak_speed: v_least });
        }
        if at_least > distance {
            return None;
        }
        // the landing point grows with t1: bracket, then bisect to the float
        let mut hi = t_min + tau;
        while land(hi).0 < distance {
            hi = t_min + two * (hi - t_min);
            if hi > T::lit(1e9) {
                return None;
            }
        }
        let mut lo = t_min;
        for _ in 0..200 {
            let mid = (lo + hi) / two;
            if mid <= lo || mid >= hi {
                break;
            }
            if land(mid).0 < distance {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let t1 = (lo + hi) / two;
        let (_, v1, tb) = land(t1);
        Some(Self { first: one, switch_s: t1, duration_s: t1 + tb, peak_speed: v1 })
    }

    /// The voltage scale at time `t_s` into the move: `first`, then `−first`, then 0 at rest.
    pub fn scale_at(&self, t_s: T) -> T {
        if t_s < self.switch_s {
            self.first
        } else if t_s < self.duration_s {
            -self.first
        } else {
            T::zero()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bang_bang_move_ends_at_rest_at_the_distance() {
        // integrate g v̇ = h s − e v numerically (RK4, steps aligned to the switch) with full
        // voltage to the switch and full reverse after: it ends at the distance, at rest
        let (g, h, e): (f64, f64, f64) = (20.433, 24.0 * 5.0, 279.385);
        for d in [0.01_f64, 0.5, 3.0] {
            let m = BangBang1d::rest_to_rest(d, g, h, e).unwrap();
            let f = |s: f64, (_, v): (f64, f64)| (v, (h * s - e * v) / g);
            let mut y = (0.0, 0.0);
            for (s, t) in [(1.0, m.switch_s), (-1.0, m.duration_s - m.switch_s)] {
                let n = 20_000;
                let dt = t / n as f64;
                for _ in 0..n {
                    let k1 = f(s, y);
                    let k2 = f(s, (y.0 + 0.5 * dt * k1.0, y.1 + 0.5 * dt * k1.1));
                    let k3 = f(s, (y.0 + 0.5 * dt * k2.0, y.1 + 0.5 * dt * k2.1));
                    let k4 = f(s, (y.0 + dt * k3.0, y.1 + dt * k3.1));
                    y = (
                        y.0 + dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
                        y.1 + dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
                    );
                }
                if s > 0.0 {
                    assert!((y.1 - m.peak_speed).abs() < 1e-9, "speed at the switch {} against {}", y.1, m.peak_speed);
                }
            }
            assert!((y.0 - d).abs() < 1e-9 && y.1.abs() < 1e-9, "d = {d}: ends at {} m, {} m/s", y.0, y.1);
            // a shorter move takes less time (the switch is found by bisection on a monotone map)
            let shorter = BangBang1d::rest_to_rest(d * (1.0 - 1e-6), g, h, e).unwrap();
            assert!(shorter.duration_s < m.duration_s);
        }
        assert!(BangBang1d::rest_to_rest(-1.0, g, h, e).is_none());
    }

    /// RK4 of `g v̇ = h s(t) − e v` from (0, v0) over `t`, the scale from `m`, steps aligned to
    /// the switch.
    fn fly(m: &BangBang1d<f64>, v0: f64, t_end: f64, (g, h, e): (f64, f64, f64)) -> (f64, f64) {
        let f = |s: f64, v: f64| (h * s - e * v) / g;
        let mut y = (0.0, v0);
        let cuts = [0.0, m.switch_s.min(t_end), t_end];
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b <= a {
                continue;
            }
            let s = m.scale_at(0.5 * (a + b));
            let n = 20_000;
            let dt = (b - a) / n as f64;
            for _ in 0..n {
                let (k1x, k1v) = (y.1, f(s, y.1));
                let (k2x, k2v) = (y.1 + 0.5 * dt * k1v, f(s, y.1 + 0.5 * dt * k1v));
                let (k3x, k3v) = (y.1 + 0.5 * dt * k2v, f(s, y.1 + 0.5 * dt * k2v));
                let (k4x, k4v) = (y.1 + dt * k3v, f(s, y.1 + dt * k3v));
                y = (y.0 + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x), y.1 + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v));
            }
        }
        y
    }

    #[test]
    fn from_any_speed_the_move_ends_at_rest_at_the_goal_and_replanning_gives_its_remainder() {
        let p = (20.433, 24.0 * 5.0, 279.385);
        let (g, h, e) = p;
        let vmax = h / e;
        // ahead at speed, ahead moving away, too fast to stop in time (it brakes first and
        // comes back), behind, from rest
        for (d, v0) in [(1.0, 0.3), (1.0, -0.3), (0.005, 0.4), (-0.5, 0.2), (0.3, 0.0)] {
            let m = BangBang1d::to_rest(d, v0, g, h, e).unwrap();
            let (x, v) = fly(&m, v0, m.duration_s, p);
            assert!((x - d).abs() < 1e-9 && v.abs() < 1e-9, "d = {d}, v0 = {v0}: ends at {x} m, {v} m/s");
            if d == 0.005 {
                // braking from 0.4 m/s takes 8.6 mm: it overshoots, and comes back
                assert_eq!(m.first, -1.0, "too fast for 5 mm: brake first");
            }
            // halfway through the first arc and through the second, plan again from there
            for t in [0.5 * m.switch_s, 0.5 * (m.switch_s + m.duration_s)] {
                let (xt, vt) = fly(&m, v0, t, p);
                let again = BangBang1d::to_rest(d - xt, vt, g, h, e).unwrap();
                assert!(
                    (again.duration_s - (m.duration_s - t)).abs() < 1e-9,
                    "d = {d}, v0 = {v0}, t = {t}: {} left, planned {}",
                    m.duration_s - t,
                    again.duration_s
                );
                // and drives the same voltages from there on
                let left = m.duration_s - t;
                for f in [0.1, 0.37, 0.63, 0.9] {
                    assert_eq!(again.scale_at(f * left), m.scale_at(t + f * left), "d = {d}, v0 = {v0}, t = {t}, {f} of the rest");
                }
            }
        }
        assert!(BangBang1d::to_rest(1.0, 1.1 * vmax, g, h, e).is_none(), "faster than the top speed");
    }
}

//! The one-dimensional search the time-scaling's passes share: the last point where a
//! condition holds, by false position on how far inside it a point is.

use crate::real::Real;

/// The relative tolerance of the searches that go to 1e-9: 1e-9, or four of the float's
/// epsilons where that is coarser (`f32`, whose 1.2e-7 a search to 1e-9 would chase to the
/// last bit).
pub(super) fn tolerance<T: Real>() -> T {
    T::lit(1e-9).max(T::default_epsilon() * T::lit(4.0))
}

/// A point of a search and how far inside the condition it is: `≥ 0` where it holds, `< 0`
/// past it, NaN where there is no number to interpolate on (the search bisects there).
pub(super) type Probe<T> = (T, T);

/// The last point between `good` (where the condition holds) and `bad` (where it does not) at
/// which it holds, to `tol_at(x)` (an absolute tolerance at `x`), by false position (Illinois:
/// a side kept twice has the other's value halved, so the bracket closes from both ends),
/// bisection where a value is not a number; at most 100 steps. `probe(x)` says whether the
/// condition holds at `x` and how far inside it `x` is. The condition is assumed to hold on
/// one side of one point in the bracket.
///
/// An interpolated point is aimed half a tolerance inside the point it predicts, and the search
/// ends on a point that holds when the interpolation from it to the bad end puts the last good
/// point within a tolerance of it: near the end false position lands on either side of the
/// point by a hair, and the hair on the bad side cost a step more.
pub(super) fn last_good<T: Real>(mut good: Probe<T>, mut bad: Probe<T>, tol_at: impl Fn(T) -> T, probe: impl Fn(T) -> (bool, T)) -> T {
    let two = T::lit(2.0);
    // the side kept last: -1 the good one, 1 the bad one
    let mut kept = 0i8;
    // where the interpolation between `(x, g)` and `(y, b)` puts the point, when it can
    let between = |(x, g): Probe<T>, (y, b): Probe<T>| (g.is_finite() && b.is_finite() && g > b).then(|| x + (y - x) * (g / (g - b)));
    for _ in 0..100 {
        let tol = tol_at(bad.0);
        if (bad.0 - good.0).abs() <= tol {
            break;
        }
        let inside = |x: T| x > good.0.min(bad.0) && x < good.0.max(bad.0);
        let (x, aimed) = match between(good, bad) {
            Some(x) if inside(x) => {
                // half a tolerance towards the good end, where that is still inside
                let toward = (if bad.0 > good.0 { -tol } else { tol }) / two;
                (if inside(x + toward) { x + toward } else { x }, true)
            }
            _ => ((good.0 + bad.0) / two, false),
        };
        // below the smallest float the midpoint is an end (good = 0, bad = 5e-324 gave
        // half = 0 = good for ever, a plan that never ended)
        if !inside(x) {
            break;
        }
        let (holds, v) = probe(x);
        if holds {
            good = (x, v);
            if kept == -1 {
                bad.1 /= two;
            }
            kept = -1;
            if aimed && between(good, bad).is_some_and(|r| (r - x).abs() <= tol_at(r)) {
                break;
            }
        } else {
            bad = (x, v);
            if kept == 1 {
                good.1 /= two;
            }
            kept = 1;
        }
    }
    good.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_finds_the_last_point_where_a_condition_holds() {
        // x³ ≤ 2 on [0, 3]: the cube root of 2, to 1e-12, in few probes
        let count = core::cell::Cell::new(0);
        let probe = |x: f64| {
            count.set(count.get() + 1);
            (x * x * x <= 2.0, 2.0 - x * x * x)
        };
        let x = last_good((0.0, 2.0), (3.0, -25.0), |_| 1e-12, probe);
        assert!((x - 2f64.cbrt()).abs() < 1e-12 && x * x * x <= 2.0, "{x}");
        assert!(count.get() < 20, "{} probes", count.get());
        // decreasing: the bracket may run either way (the last good point above the bad one)
        let x = last_good((3.0, 25.0), (0.0, -2.0), |_| 1e-12, |x: f64| (x * x * x >= 2.0, x * x * x - 2.0));
        assert!((x - 2f64.cbrt()).abs() < 1e-12 && x * x * x >= 2.0, "{x}");
        // no number to interpolate on past the point: bisection still finds it
        let x = last_good((0.0, f64::NAN), (3.0, f64::NAN), |_| 1e-12, |x: f64| (x <= 1.25, f64::NAN));
        assert!((x - 1.25).abs() < 1e-12 && x <= 1.25, "{x}");
        // where false position lands on the point itself (a condition linear near it), the
        // search ends a hair inside it in a few probes: landing on it, the bad side, each time
        // took 20 to 37 probes (tanh, and a kink of two lines, at 1e-9 and 1e-12)
        for tol in [1e-9, 1e-12] {
            for (name, f) in [("tanh", (|x: f64| (0.3 - x).tanh()) as fn(f64) -> f64), ("kink", |x: f64| (0.7 - x).min(2.0 * (0.75 - x)))] {
                count.set(0);
                let root = if name == "tanh" { 0.3 } else { 0.7 };
                let probe = |x: f64| {
                    count.set(count.get() + 1);
                    (f(x) >= 0.0, f(x))
                };
                let x = last_good((-2.0, f(-2.0)), (2.0, f(2.0)), |_| tol, probe);
                assert!(f(x) >= 0.0 && root - x <= tol, "{name} to {tol}: {x}");
                assert!(count.get() <= 6, "{name} to {tol}: {} probes", count.get());
            }
        }
        // a bracket between two adjacent floats ends at once
        let x = last_good((0.0, 1.0), (f64::from_bits(1), -1.0), |_| 0.0, |_| (true, 1.0));
        assert_eq!(x, 0.0);
    }
}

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
/// which it holds, by false position (Illinois: a side kept twice has the other's value
/// halved, so the bracket closes from both ends), bisection where a value is not a number;
/// until `done(good, bad)`, at most 100 steps. `probe(x)` says whether the condition holds at
/// `x` and how far inside it `x` is. The condition is assumed to hold on one side of one
/// point in the bracket.
pub(super) fn last_good<T: Real>(mut good: Probe<T>, mut bad: Probe<T>, done: impl Fn(T, T) -> bool, probe: impl Fn(T) -> (bool, T)) -> T {
    let two = T::lit(2.0);
    // the side kept last: -1 the good one, 1 the bad one
    let mut kept = 0i8;
    for _ in 0..100 {
        if done(good.0, bad.0) {
            break;
        }
        let half = (good.0 + bad.0) / two;
        let (g, b) = (good.1, bad.1);
        let mut x = if g.is_finite() && b.is_finite() && g > b { good.0 + (bad.0 - good.0) * (g / (g - b)) } else { half };
        if !(x > good.0.min(bad.0) && x < good.0.max(bad.0)) {
            x = half;
        }
        // below the smallest float the midpoint is an end (good = 0, bad = 5e-324 gave
        // half = 0 = good for ever, a plan that never ended)
        if x == good.0 || x == bad.0 {
            break;
        }
        let (holds, v) = probe(x);
        if holds {
            good = (x, v);
            if kept == -1 {
                bad.1 /= two;
            }
            kept = -1;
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
        let x = last_good((0.0, 2.0), (3.0, -25.0), |g, b| b - g <= 1e-12, probe);
        assert!((x - 2f64.cbrt()).abs() < 1e-12 && x * x * x <= 2.0, "{x}");
        assert!(count.get() < 20, "{} probes", count.get());
        // decreasing: the bracket may run either way (the last good point above the bad one)
        let x = last_good((3.0, 25.0), (0.0, -2.0), |g: f64, b: f64| (g - b).abs() <= 1e-12, |x: f64| (x * x * x >= 2.0, x * x * x - 2.0));
        assert!((x - 2f64.cbrt()).abs() < 1e-12 && x * x * x >= 2.0, "{x}");
        // no number to interpolate on past the point: bisection still finds it
        let x = last_good((0.0, f64::NAN), (3.0, f64::NAN), |g, b| b - g <= 1e-12, |x: f64| (x <= 1.25, f64::NAN));
        assert!((x - 1.25).abs() < 1e-12 && x <= 1.25, "{x}");
        // a bracket between two adjacent floats ends at once
        let x = last_good((0.0, 1.0), (f64::from_bits(1), -1.0), |_, _| false, |_| (true, 1.0));
        assert_eq!(x, 0.0);
    }
}

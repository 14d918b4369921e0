//! The baseline for the planners' benchmark: a port, written from its description, of TIGERs
//! Mannheim's 2-D bang-bang trajectories (Sumatra's `BangBangTrajectory2D`). Each axis is a
//! 1-D time-optimal profile under a box limit `|v| ≤ v_max`, `|a| ≤ a_max` (accelerate, cruise,
//! brake, from any start speed, to rest at the goal); x and y share one budget split by an angle
//! α, `(a_max cos α, a_max sin α)`, found by bisection so both axes arrive together. It knows
//! nothing of back-EMF, the wheels' coupling or the grip: what the omnitrack planner adds.

/// Time of the fastest 1-D move from `x0` at speed `v0` to rest at `x1`, under `|v| ≤ v_max`,
/// `|a| ≤ a_max` (both > 0).
pub fn duration_1d(x0: f64, v0: f64, x1: f64, v_max: f64, a_max: f64) -> f64 {
    let (mut d, mut v, mut t) = (x1 - x0, v0, 0.0);
    // moving away from the goal, or too fast to stop before it: brake to rest first
    if v * d < 0.0 || (v * v / (2.0 * a_max) > d.abs() && v != 0.0) {
        t += v.abs() / a_max;
        d -= v * v.abs() / (2.0 * a_max);
        v = 0.0;
    }
    if d < 0.0 {
        d = -d;
        v = -v;
    }
    // faster than allowed: brake to v_max
    if v > v_max {
        t += (v - v_max) / a_max;
        d -= (v * v - v_max * v_max) / (2.0 * a_max);
        v = v_max;
    }
    let peak = (a_max * d + v * v / 2.0).sqrt();
    if peak <= v_max {
        t + (peak - v) / a_max + peak / a_max
    } else {
        let (d_acc, d_dec) = ((v_max * v_max - v * v) / (2.0 * a_max), v_max * v_max / (2.0 * a_max));
        t + (v_max - v) / a_max + (d - d_acc - d_dec) / v_max + v_max / a_max
    }
}

/// A 2-D bang-bang move: the split angle and the time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BangBang2d {
    /// The budget's split, rad: x gets `cos α`, y `sin α`.
    pub alpha: f64,
    /// When both axes arrive, s.
    pub duration_s: f64,
}

/// The 2-D move from `p0` at `v0` to rest at `p1`: bisection on α until the axes' times agree
/// to `accuracy_s` (TIGERs use 1 ms).
pub fn bang_bang_2d(p0: [f64; 2], v0: [f64; 2], p1: [f64; 2], v_max: f64, a_max: f64, accuracy_s: f64) -> BangBang2d {
    let times = |alpha: f64| {
        let (c, s) = (alpha.cos().max(1e-9), alpha.sin().max(1e-9));
        (duration_1d(p0[0], v0[0], p1[0], v_max * c, a_max * c), duration_1d(p0[1], v0[1], p1[1], v_max * s, a_max * s))
    };
    let (mut lo, mut hi) = (0.0, core::f64::consts::FRAC_PI_2);
    let mut alpha = core::f64::consts::FRAC_PI_4;
    for _ in 0..40 {
        alpha = 0.5 * (lo + hi);
        let (tx, ty) = times(alpha);
        if (tx - ty).abs() < accuracy_s {
            break;
        }
        // a larger α gives y more and x less
        if tx > ty {
            hi = alpha;
        } else {
            lo = alpha;
        }
    }
    let (tx, ty) = times(alpha);
    BangBang2d { alpha, duration_s: tx.max(ty) }
}

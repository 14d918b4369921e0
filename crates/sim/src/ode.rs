//! ODE states and the integrators that know nothing of plants: classical RK4 (fixed step),
//! Dormand–Prince 5(4) with step control, and an adaptive driver for any embedded pair.
//! [`crate::plant`] steps with [`rk4_step`]; [`crate::integrate`] builds its plant-aware
//! methods (semi-implicit Euler, Rosenbrock-W) on these. Hand-written rather than a crate's:
//! they run inside a 1 kHz loop with no allocation, on the states' own types.

use core::ops::{Add, Mul};

use nalgebra::SVector;

/// A state an ODE integrator can combine linearly and measure.
pub trait OdeState: Copy + Add<Output = Self> + Mul<f64, Output = Self> {
    /// The largest `|err_i| / (atol + rtol · max(|a_i|, |b_i|))` over the components: the
    /// error measure of adaptive step control.
    fn scaled_error(err: &Self, a: &Self, b: &Self, atol: f64, rtol: f64) -> f64;

    /// `f(self_i, other_i)` component by component (the stiff integrators' diagonal solves).
    fn zip_map(&self, other: &Self, f: impl Fn(f64, f64) -> f64) -> Self;
}

/// [`OdeState::scaled_error`] over matching slices.
pub fn scaled_error_of(err: &[f64], a: &[f64], b: &[f64], atol: f64, rtol: f64) -> f64 {
    err.iter().zip(a.iter().zip(b)).fold(0.0, |m, (e, (x, y))| m.max(e.abs() / (atol + rtol * x.abs().max(y.abs()))))
}

impl<const D: usize> OdeState for SVector<f64, D> {
    fn scaled_error(err: &Self, a: &Self, b: &Self, atol: f64, rtol: f64) -> f64 {
        scaled_error_of(err.as_slice(), a.as_slice(), b.as_slice(), atol, rtol)
    }

    fn zip_map(&self, other: &Self, f: impl Fn(f64, f64) -> f64) -> Self {
        nalgebra::Matrix::zip_map(self, other, f)
    }
}

/// One classical 4th-order Runge–Kutta step of `ẋ = f(t, x)` from `t` over `h` seconds.
#[inline]
pub fn rk4_step<S: OdeState>(mut f: impl FnMut(f64, &S) -> S, t: f64, x: &S, h: f64) -> S {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &(*x + k1 * (0.5 * h)));
    let k3 = f(t + 0.5 * h, &(*x + k2 * (0.5 * h)));
    let k4 = f(t + h, &(*x + k3 * h));
    *x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// Integrates `ẋ = f(t, x)` from `t0` to `t1` with Dormand–Prince 5(4) and step control.
/// `h` is the first step to try; returns the state at `t1`, the step to try next time and
/// the number of evaluations of `f`.
pub fn dp45<S: OdeState>(mut f: impl FnMut(f64, &S) -> S, t0: f64, x0: &S, t1: f64, rtol: f64, mut h: f64) -> (S, f64, usize) {
    const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
        [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
        [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
    ];
    // 5th-order weights are A[6] (FSAL); the error weights are 5th minus 4th order
    const E: [f64; 7] = [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];
    let atol = rtol * 1e-3;
    let mut t = t0;
    let mut x = *x0;
    let mut evals = 0;
    let mut k0 = f(t, &x);
    evals += 1;
    while t < t1 {
        let last = t + h >= t1 - 1e-15 * t1.abs().max(1.0);
        let hh = if last { t1 - t } else { h };
        let mut k = [k0; 7];
        for s in 1..7 {
            let mut xs = x;
            for (j, kj) in k.iter().enumerate().take(s) {
                if A[s][j] != 0.0 {
                    xs = xs + *kj * (hh * A[s][j]);
                }
            }
            k[s] = f(t + C[s] * hh, &xs);
            evals += 1;
        }
        let mut x_new = x;
        for (j, kj) in k.iter().enumerate().take(6) {
            if A[6][j] != 0.0 {
                x_new = x_new + *kj * (hh * A[6][j]);
            }
        }
        let mut err = k[0] * (hh * E[0]);
        for j in 1..7 {
            if E[j] != 0.0 {
                err = err + k[j] * (hh * E[j]);
            }
        }
        let en = S::scaled_error(&err, &x, &x_new, atol, rtol);
        if en <= 1.0 || hh < 1e-12 {
            t = if last { t1 } else { t + hh };
            x = x_new;
            k0 = k[6];
        }
        let factor = if en > 0.0 { (0.9 * en.powf(-0.2)).clamp(0.2, 5.0) } else { 5.0 };
        if !last || en > 1.0 {
            h = hh * factor;
        }
    }
    (x, h, evals)
}

/// Integrates from `t0` to `t1` with an embedded pair given as `step(t, x, h) -> (x_high,
/// x_low)`, of orders `order` and `order − 1`, keeping the scaled difference within `rtol`.
/// `h` is the first step to try; returns the state at `t1` and the step to try next time.
pub fn adaptive<S: OdeState>(
    mut step: impl FnMut(f64, &S, f64) -> (S, S),
    t0: f64,
    x0: &S,
    t1: f64,
    rtol: f64,
    order: u32,
    mut h: f64,
) -> (S, f64) {
    let atol = rtol * 1e-3;
    let (mut t, mut x) = (t0, *x0);
    let expo = -1.0 / order as f64;
    while t < t1 {
        let last = t + h >= t1 - 1e-15 * t1.abs().max(1.0);
        let hh = if last { t1 - t } else { h };
        let (hi, lo) = step(t, &x, hh);
        let en = S::scaled_error(&(hi + lo * -1.0), &x, &hi, atol, rtol);
        if en <= 1.0 || hh < 1e-12 {
            t = if last { t1 } else { t + hh };
            x = hi;
        }
        let factor = if en > 0.0 { (0.9 * en.powf(expo)).clamp(0.2, 4.0) } else { 4.0 };
        if !last || en > 1.0 {
            h = hh * factor;
        }
    }
    (x, h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn rk4_is_fourth_order_on_a_harmonic_oscillator() {
        // ẍ = −x, x(0) = 1: x(t) = cos t. Halving h divides the error by ~16.
        let err = |h: f64| {
            let n = (2.0 / h).round() as usize;
            let mut x = Vector2::new(1.0, 0.0);
            for k in 0..n {
                x = rk4_step(|_, s: &Vector2<f64>| Vector2::new(s.y, -s.x), k as f64 * h, &x, h);
            }
            (x.x - 2.0_f64.cos()).abs()
        };
        let ratio = err(0.1) / err(0.05);
        assert!((ratio - 16.0).abs() < 1.5, "{ratio}");
    }

    #[test]
    fn dp45_meets_its_tolerance_and_lands_on_the_end_time() {
        for rtol in [1e-4, 1e-7, 1e-10] {
            let (x, _, evals) = dp45(|_, s: &Vector2<f64>| Vector2::new(s.y, -s.x), 0.0, &Vector2::new(1.0, 0.0), 5.0, rtol, 0.1);
            let err = (x.x - 5.0_f64.cos()).abs();
            assert!(err < 50.0 * rtol, "rtol {rtol}: error {err:e} after {evals} evaluations");
        }
    }
}

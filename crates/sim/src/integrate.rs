//! Fixed-step integration.

use core::ops::{Add, Mul};

use nalgebra::SVector;

/// A state an ODE integrator can combine linearly.
pub trait OdeState: Copy + Add<Output = Self> + Mul<f64, Output = Self> {}

impl<const D: usize> OdeState for SVector<f64, D> {}

/// One classical 4th-order Runge–Kutta step of `ẋ = f(t, x)` from `t` over `h` seconds.
#[inline]
pub fn rk4_step<S: OdeState>(mut f: impl FnMut(f64, &S) -> S, t: f64, x: &S, h: f64) -> S {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &(*x + k1 * (0.5 * h)));
    let k3 = f(t + 0.5 * h, &(*x + k2 * (0.5 * h)));
    let k4 = f(t + h, &(*x + k3 * h));
    *x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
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
}

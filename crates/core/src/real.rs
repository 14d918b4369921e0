//! The float type the core is generic over.

use nalgebra::RealField;

/// A real number the core computes in: `f32` (a microcontroller) or `f64` (simulation).
///
/// Sealed: only `f32` and `f64` implement it.
pub trait Real: RealField + Copy + sealed::Sealed {
    /// Converts from `f64` (rounding for `f32`); for literals and config values.
    fn lit(v: f64) -> Self;
    /// Converts to `f64` (exact for both implementations).
    fn as_f64(self) -> f64;

    /// `(sin x, cos x)` as the hot paths compute it: `f64` through the platform's own (the
    /// simulator's numbers); `f32` through a polynomial in the core ([`sin_cos_f32`]), ~40
    /// instructions on a Cortex-M4F where libm's `sincosf` (in software double) takes ~2,100.
    fn sincos(self) -> (Self, Self);

    /// `√x` as the hot paths compute it: `f64` through the platform's own; `f32` through
    /// [`sqrt_f32`] (libm's `sqrtf` is software, not the FPU's `vsqrt`).
    fn root(self) -> Self;
}

/// `(sin x, cos x)` in `f32` without libm: the argument reduced by π/4 in three parts (exact
/// for |x| < 8192), then minimax polynomials on [−π/4, π/4] (Cephes' `sinf`, `cosf`). Error
/// within 1.2e-7 (about one ulp at 1) for |x| ≤ 100 rad and 6e-7 for |x| ≤ 8192 rad (tested
/// against `f64`); NaN for a non-finite x.
#[inline]
pub fn sin_cos_f32(x: f32) -> (f32, f32) {
    const FOPI: f32 = 1.273_239_5; // 4/π
    const DP1: f32 = 0.785_156_25;
    const DP2: f32 = 2.418_756_5e-4;
    const DP3: f32 = 3.774_895e-8;
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    let (sign, a) = if x < 0.0 { (-1.0f32, -x) } else { (1.0, x) };
    let mut j = (a * FOPI) as u32;
    let mut y = j as f32;
    // map zeros to the origin
    if j & 1 == 1 {
        j += 1;
        y += 1.0;
    }
    let j = j & 7;
    let r = ((a - y * DP1) - y * DP2) - y * DP3;
    let z = r * r;
    let s = ((-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1) * z * r + r;
    let c = ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2) * z * z - 0.5 * z + 1.0;
    let (sin, cos) = match j {
        0 => (s, c),
        2 => (c, -s),
        4 => (-s, -c),
        _ => (-c, s),
    };
    (sign * sin, cos)
}

/// `√x` in `f32` without libm: an initial reciprocal root from the bits, three Newton steps,
/// and one on the root itself. Relative error within 1.2e-7 (about one ulp) on normal
/// numbers (tested); 0 at 0, ∞ at ∞, NaN below 0.
#[inline]
pub fn sqrt_f32(x: f32) -> f32 {
    if x.is_nan() || x < 0.0 {
        return f32::NAN;
    }
    if x == 0.0 || x == f32::INFINITY {
        return x;
    }
    // subnormals scaled into the normal range first
    let (x, back) = if x < 1e-30 { (x * 1.267_650_6e30, 8.881_784e-16) } else { (x, 1.0) };
    let mut y = f32::from_bits(0x5f37_5a86 - (x.to_bits() >> 1));
    let h = 0.5 * x;
    y *= 1.5 - h * y * y;
    y *= 1.5 - h * y * y;
    y *= 1.5 - h * y * y;
    let s = x * y;
    (s + 0.5 * (x - s * s) * y) * back
}

impl Real for f32 {
    #[inline]
    fn lit(v: f64) -> Self {
        v as f32
    }
    #[inline]
    fn as_f64(self) -> f64 {
        self as f64
    }
    #[inline]
    fn sincos(self) -> (Self, Self) {
        sin_cos_f32(self)
    }
    #[inline]
    fn root(self) -> Self {
        sqrt_f32(self)
    }
}

impl Real for f64 {
    #[inline]
    fn lit(v: f64) -> Self {
        v
    }
    #[inline]
    fn as_f64(self) -> f64 {
        self
    }
    #[inline]
    fn sincos(self) -> (Self, Self) {
        nalgebra::ComplexField::sin_cos(self)
    }
    #[inline]
    fn root(self) -> Self {
        nalgebra::ComplexField::sqrt(self)
    }
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

/// Shorthand for [`Real::lit`].
#[inline]
pub(crate) fn c<T: Real>(v: f64) -> T {
    T::lit(v)
}

#[cfg(test)]
mod tests {
    use super::{sin_cos_f32, sqrt_f32};

    /// The polynomial against `f64`'s own over |x| ≤ 8192 rad, densest near the origin.
    #[test]
    fn the_f32_sine_and_cosine_are_within_their_bound() {
        let (mut near, mut far) = (0.0f64, 0.0f64);
        for k in -400_000..=400_000 {
            let x = k as f32 * 2.5e-4; // ±100 rad
            let (s, c) = sin_cos_f32(x);
            let xd = x as f64;
            near = near.max((s as f64 - xd.sin()).abs()).max((c as f64 - xd.cos()).abs());
        }
        for k in -200_000..=200_000 {
            let x = k as f32 * 0.04096; // ±8192 rad
            let (s, c) = sin_cos_f32(x);
            let xd = x as f64;
            far = far.max((s as f64 - xd.sin()).abs()).max((c as f64 - xd.cos()).abs());
        }
        assert!(near <= 1.2e-7, "{near}");
        assert!(far <= 6e-7, "{far}");
        assert_eq!(sin_cos_f32(0.0), (0.0, 1.0));
        assert!(sin_cos_f32(f32::NAN).0.is_nan() && sin_cos_f32(f32::INFINITY).1.is_nan());
    }

    /// The root against `f64`'s over 2^-140 … 2^120.
    #[test]
    fn the_f32_square_root_is_within_one_ulp() {
        let mut worst = 0.0f64;
        let mut x = 1.0e-42f32;
        while x < 1e36 {
            for m in [1.0f32, 1.1, 1.37, 1.5, 1.99, 2.0, 3.0, 7.7] {
                let v = x * m;
                let want = (v as f64).sqrt();
                worst = worst.max(((sqrt_f32(v) as f64 - want) / want).abs());
            }
            x *= 1.7;
        }
        assert!(worst <= 1.2e-7, "{worst}");
        assert_eq!(sqrt_f32(0.0), 0.0);
        assert_eq!(sqrt_f32(4.0), 2.0);
        assert_eq!(sqrt_f32(f32::INFINITY), f32::INFINITY);
        assert!(sqrt_f32(-1.0).is_nan() && sqrt_f32(f32::NAN).is_nan());
    }
}

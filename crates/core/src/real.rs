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

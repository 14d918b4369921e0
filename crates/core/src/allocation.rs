//! The motor voltage limit and what happens when a command exceeds it (MODEL.md §5, E10).
//!
//! Allocation itself (`U = H'ᵀ (H' H'ᵀ)⁻¹ τ`, E4) lives with the model:
//! [`crate::DynamicModel::allocate`].

use core::fmt;
use core::str::FromStr;

use nalgebra::SVector;

use crate::error::{Domain, ParamError, check};
use crate::real::Real;

/// What to do when some |u_i| exceeds the limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize), serde(rename_all = "kebab-case"))]
pub enum SaturationPolicy {
    /// Clip each voltage to ±limit on its own. Keeps the unsaturated wheels' voltages, but
    /// changes the direction of the resulting body force.
    #[default]
    Clip,
    /// Scale the whole voltage vector so its largest entry is ±limit. Keeps the direction of
    /// the body force, shortens it.
    Scale,
}

impl SaturationPolicy {
    /// The policy's name in configs.
    pub fn name(self) -> &'static str {
        match self {
            SaturationPolicy::Clip => "clip",
            SaturationPolicy::Scale => "scale",
        }
    }
}

impl fmt::Display for SaturationPolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SaturationPolicy {
    type Err = ();
    fn from_str(s: &str) -> Result<Self, ()> {
        match s {
            "clip" => Ok(Self::Clip),
            "scale" => Ok(Self::Scale),
            _ => Err(()),
        }
    }
}

/// A symmetric voltage limit on every motor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoltageLimit<T: Real> {
    max_abs_v: T,
    policy: SaturationPolicy,
}

impl<T: Real> VoltageLimit<T> {
    /// A limit of ±`max_abs_v` volts, (0, +∞), handled by `policy`.
    pub fn new(max_abs_v: T, policy: SaturationPolicy) -> Result<Self, ParamError> {
        check("voltage_limit", max_abs_v.as_f64(), "V", Domain::Positive)?;
        Ok(Self { max_abs_v, policy })
    }

    /// No limit at all: `max_abs_v` is +∞ (not the largest float), so every check of it
    /// (`is_unlimited`, `is_finite`) says so plainly.
    pub fn unlimited() -> Self {
        Self { max_abs_v: T::lit(f64::INFINITY), policy: SaturationPolicy::Clip }
    }

    /// Whether this is [`VoltageLimit::unlimited`].
    pub fn is_unlimited(&self) -> bool {
        !self.max_abs_v.as_f64().is_finite()
    }

    /// The limit, V.
    pub fn max_abs_v(&self) -> T {
        self.max_abs_v
    }

    /// The policy.
    pub fn policy(&self) -> SaturationPolicy {
        self.policy
    }

    /// Applies the limit in place; returns whether it changed anything.
    #[inline]
    pub fn apply<const N: usize>(&self, u: &mut SVector<T, N>) -> bool {
        let peak = u.amax();
        if peak <= self.max_abs_v {
            return false;
        }
        match self.policy {
            SaturationPolicy::Clip => {
                let lim = self.max_abs_v;
                u.apply(|x| *x = x.clamp(-lim, lim));
            }
            SaturationPolicy::Scale => {
                self.scale(u);
            }
        }
        true
    }

    /// Scales the whole of `u` down onto the limit if it is past it (whatever the policy);
    /// returns whether it was. The product can round a hair past the limit
    /// (24.000000000000004 V), so the result is clamped: the limit holds exactly.
    #[inline]
    pub fn scale<const N: usize>(&self, u: &mut SVector<T, N>) -> bool {
        let peak = u.amax();
        if peak <= self.max_abs_v {
            return false;
        }
        let lim = self.max_abs_v;
        *u *= lim / peak;
        u.apply(|x| *x = x.clamp(-lim, lim));
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_clips_each_and_scale_keeps_direction() {
        let u0 = SVector::<f64, 4>::new(30.0, -12.0, 6.0, -48.0);
        let mut u = u0;
        assert!(VoltageLimit::new(24.0, SaturationPolicy::Clip).unwrap().apply(&mut u));
        assert_eq!(u, SVector::<f64, 4>::new(24.0, -12.0, 6.0, -24.0));
        let mut u = u0;
        assert!(VoltageLimit::new(24.0, SaturationPolicy::Scale).unwrap().apply(&mut u));
        assert_eq!(u, u0 * 0.5);
        let mut u = SVector::<f64, 4>::new(1.0, 2.0, -3.0, 4.0);
        assert!(!VoltageLimit::new(24.0, SaturationPolicy::Scale).unwrap().apply(&mut u));
        assert_eq!(u, SVector::<f64, 4>::new(1.0, 2.0, -3.0, 4.0));
    }

    /// Scaling never leaves a voltage past the limit by rounding (it did, by 4e-15 V).
    #[test]
    fn scaling_holds_the_limit_exactly() {
        let lim = VoltageLimit::new(24.0, SaturationPolicy::Scale).unwrap();
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..100_000 {
            let mut u = SVector::<f64, 4>::from_fn(|_, _| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 200.0
            });
            lim.apply(&mut u);
            assert!(u.amax() <= 24.0, "{u}");
        }
    }

    #[test]
    fn limit_must_be_positive() {
        assert_eq!(VoltageLimit::<f64>::new(0.0, SaturationPolicy::Clip).unwrap_err().field, "voltage_limit");
        assert!(VoltageLimit::<f64>::new(f64::NAN, SaturationPolicy::Clip).is_err());
    }

    #[test]
    fn unlimited_never_saturates() {
        let mut u = SVector::<f32, 3>::new(1e30, -1e30, 0.0);
        assert!(!VoltageLimit::<f32>::unlimited().apply(&mut u));
    }
}

//! The slip-aware controller's gains and what it believes of the floor.

use crate::contact::Contact;
use crate::error::{Domain, ParamError, check};
use crate::real::Real;
use nalgebra::Vector3;

/// The slip-aware controller's gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipAwareGains<T: Real> {
    /// Proportional gain per world axis (x, y, θ), 1/s², each (0, +∞).
    pub kp: Vector3<T>,
    /// Derivative gain per world axis, 1/s, each (0, +∞).
    pub kv: Vector3<T>,
    /// Integral gain per world axis, 1/s³, each [0, +∞) (0: none; the observer already removes
    /// constant disturbances).
    pub ki: Vector3<T>,
    /// Disturbance-observer bandwidth β, rad/s, [0, 0.5 / period] (0: no observer).
    pub observer_bandwidth_rad_s: T,
    /// Memory of the online damping estimate, s, [0, +∞) (0: no adaptation).
    pub damping_memory_s: T,
}

impl<T: Real> SlipAwareGains<T> {
    /// The defaults: the paper's stiffness `K_p` (the same bandwidth as the CTLC it is compared
    /// with) and more damping `K_v = (15, 15, 25)` (ζ ≈ 1.2 in x and y, 2.3 in yaw, where the
    /// paper's 2.7 gives ζ = 0.25: velocity feedback damps a kick — an obstacle's edge — while
    /// the stiffness that amplifies a camera's noise stays the paper's; a gyro measures the yaw
    /// rate well), no integral, a 60 rad/s observer, 2 s of damping memory (docs/FIGURES.md, "Tuning
    /// the slip-aware controller").
    pub fn default_gains() -> Self {
        Self {
            kp: Vector3::new(T::lit(42.5), T::lit(36.3), T::lit(28.7)),
            kv: Vector3::new(T::lit(15.0), T::lit(15.0), T::lit(25.0)),
            ki: Vector3::zeros(),
            observer_bandwidth_rad_s: T::lit(60.0),
            damping_memory_s: T::lit(2.0),
        }
    }

    /// Every gain in its range.
    pub fn validate(&self) -> Result<(), ParamError> {
        const KP: [&str; 3] = ["kp[0]", "kp[1]", "kp[2]"]; // x, y, θ: the file's array index
        const KV: [&str; 3] = ["kv[0]", "kv[1]", "kv[2]"]; // x, y, θ: the file's array index
        const KI: [&str; 3] = ["ki[0]", "ki[1]", "ki[2]"]; // x, y, θ: the file's array index
        for i in 0..3 {
            check(KP[i], self.kp[i].as_f64(), "1/s^2", Domain::Positive)?;
            check(KV[i], self.kv[i].as_f64(), "1/s", Domain::Positive)?;
            check(KI[i], self.ki[i].as_f64(), "1/s^3", Domain::NonNegative)?;
        }
        check("observer_bandwidth_rad_s", self.observer_bandwidth_rad_s.as_f64(), "rad/s", Domain::Closed { min: 0.0, max: 1e5 })?;
        check("damping_memory_s", self.damping_memory_s.as_f64(), "s", Domain::Closed { min: 0.0, max: 1e6 })?;
        Ok(())
    }
}

/// What the controller believes about the floor and the contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TractionModel<T: Real> {
    /// The floor and contact it believes (its μ the start of the online estimate).
    pub contact: Contact<T>,
    /// Rim speed minus hub speed beyond which a wheel counts as slipping, m/s, (0, 10].
    pub slip_threshold_m_s: T,
    /// Whether μ is estimated online.
    pub estimate_mu: bool,
}

impl<T: Real> TractionModel<T> {
    /// Every field in its range.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.contact.validate()?;
        check("slip_threshold_m_s", self.slip_threshold_m_s.as_f64(), "m/s", Domain::Closed { min: 1e-6, max: 10.0 })?;
        Ok(())
    }
}

//! The robot's physical parameters (MODEL.md §1), SI units, with validation.

use crate::error::{Domain, ParamError, check};
use crate::real::{Real, c};

/// Physical parameters of the robot and its (identical) drive motors.
///
/// Every field is SI. The paper's values are [`RobotParams::paper`]; its mixed units
/// (mN·m/A, V/rpm, g·cm²) are converted at the edges, never here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotParams<T: Real> {
    /// Robot mass `m`, kg, (0, +∞).
    pub mass: T,
    /// Moment of inertia about the vertical axis through the centre of gravity `I_z`, kg·m²,
    /// (0, +∞).
    pub inertia_z: T,
    /// Wheel radius `R`, m, (0, +∞).
    pub wheel_radius: T,
    /// Gear ratio `n` (motor turns per wheel turn), dimensionless, (0, +∞).
    pub gear_ratio: T,
    /// Armature resistance `R_a`, Ω, (0, +∞).
    pub armature_resistance: T,
    /// Motor torque constant `k2`, N·m/A, (0, +∞).
    pub torque_constant: T,
    /// Back-EMF constant `k3`, V·s/rad, (0, +∞).
    pub back_emf_constant: T,
    /// Combined inertia of motor, gear train and wheel referred to the motor shaft `J0`,
    /// kg·m², [0, +∞).
    pub rotor_inertia: T,
    /// Hub-direction friction `μ_T`: motor-shaft torque per contact-point speed along the hub,
    /// N·m/(m/s), [0, +∞) (MODEL.md E9).
    pub hub_friction: T,
    /// Roller-direction friction `μ_F`, in the same motor-shaft units as `hub_friction`,
    /// N·m/(m/s), [0, +∞).
    pub roller_friction: T,
}

impl<T: Real> RobotParams<T> {
    /// The paper's robot (Section 5.1), converted to SI.
    pub fn paper() -> Self {
        Self {
            mass: c(20.0),
            inertia_z: c(0.301),
            wheel_radius: c(0.08),
            gear_ratio: c(14.0),
            armature_resistance: c(1.11),
            torque_constant: c(36.4e-3),
            back_emf_constant: c(0.0038 * 60.0 / (2.0 * core::f64::consts::PI)),
            rotor_inertia: c(70.7e-7),
            hub_friction: c(0.38),
            roller_friction: c(0.21),
        }
    }

    /// Every field with its name, SI unit and domain, in declaration order.
    pub fn fields(&self) -> [(&'static str, T, &'static str, Domain); 10] {
        use Domain::{NonNegative, Positive};
        [
            ("mass", self.mass, "kg", Positive),
            ("inertia_z", self.inertia_z, "kg*m^2", Positive),
            ("wheel_radius", self.wheel_radius, "m", Positive),
            ("gear_ratio", self.gear_ratio, "", Positive),
            ("armature_resistance", self.armature_resistance, "ohm", Positive),
            ("torque_constant", self.torque_constant, "N*m/A", Positive),
            ("back_emf_constant", self.back_emf_constant, "V*s/rad", Positive),
            ("rotor_inertia", self.rotor_inertia, "kg*m^2", NonNegative),
            ("hub_friction", self.hub_friction, "N*m/(m/s)", NonNegative),
            ("roller_friction", self.roller_friction, "N*m/(m/s)", NonNegative),
        ]
    }

    /// Checks every field against its domain; the first one outside it is the error.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (field, value, unit, domain) in self.fields() {
            check(field, value.as_f64(), unit, domain)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    #[test]
    fn paper_parameters_are_valid_and_k3_matches_k2() {
        let p = RobotParams::<f64>::paper();
        p.validate().unwrap();
        // 0.0038 V/rpm in V·s/rad; close to k2 as an ideal DC motor's constants must be
        assert!((p.back_emf_constant - 0.036287).abs() < 1e-6);
        assert!((p.back_emf_constant - p.torque_constant).abs() / p.torque_constant < 0.01);
    }

    #[test]
    fn validation_names_the_field_and_range() {
        let mut p = RobotParams::<f64>::paper();
        p.mass = -20.0;
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, "mass");
        assert_eq!(e.domain, Domain::Positive);
        assert!(e.to_string().contains("mass = -20 kg: must be a finite number > 0"), "{e}");

        let mut p = RobotParams::<f64>::paper();
        p.wheel_radius = 0.0;
        assert_eq!(p.validate().unwrap_err().field, "wheel_radius");

        let mut p = RobotParams::<f64>::paper();
        p.hub_friction = f64::NAN;
        assert_eq!(p.validate().unwrap_err().field, "hub_friction");

        let mut p = RobotParams::<f64>::paper();
        p.roller_friction = 0.0; // zero friction is allowed
        p.validate().unwrap();
        p.inertia_z = f64::INFINITY;
        assert_eq!(p.validate().unwrap_err().field, "inertia_z");
    }
}

//! One wheel's drive: DC motor, gear, hub friction and rotor inertia, referred to the contact
//! point (MODEL.md §3, §7). This is the one place the motor law is written; the lumped model
//! ([`crate::DynamicModel`]) sums it over the wheels into G, E and H', the slipping plant calls
//! it per wheel, and the slip-aware controller uses it to know each wheel's floor force.
//!
//! With the armature current quasi-static (eq. 9), a wheel rolling at hub speed `v` (m/s, rim
//! speed `R ω_w`) with acceleration `a` under voltage `u` pushes the body along its hub with
//!
//! `f = (n k2 / (R R_a)) u − (n² k2 k3 / (R² R_a)) v − (n / R) μ_T v − (n² J0 / R²) a`.

use crate::params::RobotParams;
use crate::real::Real;

/// The drive constants of one wheel, referred to its contact point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive<T: Real> {
    /// Floor force per volt at standstill, `n k2 / (R R_a)`, N/V.
    pub force_per_volt: T,
    /// Back-EMF damping, `n² k2 k3 / (R² R_a)`, N/(m/s).
    pub back_emf_damping: T,
    /// Hub friction `μ_T` referred to the contact point, `(n / R) μ_T`, N/(m/s).
    pub hub_damping: T,
    /// Roller friction `μ_F` referred to the contact point, `(n / R) μ_F`, N/(m/s) (acts along
    /// the rollers, on the body, not through the motor).
    pub roller_damping: T,
    /// Rotor and wheel inertia referred to the contact point, `n² J0 / R²`, kg.
    pub reflected_inertia: T,
    /// Back-EMF per unit hub speed, `k3 n / R`, V/(m/s).
    pub emf_per_speed: T,
}

impl<T: Real> Drive<T> {
    /// The drive of every wheel of a robot with `params` (the wheels' motors are identical).
    pub fn new(params: &RobotParams<T>) -> Self {
        let p = params;
        let (r, n) = (p.wheel_radius, p.gear_ratio);
        Self {
            force_per_volt: p.torque_constant * n / (p.armature_resistance * r),
            back_emf_damping: n * n * p.torque_constant * p.back_emf_constant / (r * r * p.armature_resistance),
            hub_damping: p.hub_friction * (n / r),
            roller_damping: p.roller_friction * (n / r),
            reflected_inertia: n * n * p.rotor_inertia / (r * r),
            emf_per_speed: p.back_emf_constant * n / r,
        }
    }

    /// Total damping along the hub, back-EMF and hub friction, N/(m/s).
    #[inline]
    pub fn hub_total_damping(&self) -> T {
        self.back_emf_damping + self.hub_damping
    }

    /// The hub-direction force on the body, N, of a wheel rolling at hub speed `v_m_s` with
    /// acceleration `a_m_s2` under `u_v` volts (quasi-static current).
    #[inline]
    pub fn hub_force(&self, u_v: T, v_m_s: T, a_m_s2: T) -> T {
        self.force_per_volt * u_v - self.hub_total_damping() * v_m_s - self.reflected_inertia * a_m_s2
    }

    /// The roller-direction force on the body, N, at roller-direction contact speed `v_a_m_s`.
    #[inline]
    pub fn roller_force(&self, v_a_m_s: T) -> T {
        -self.roller_damping * v_a_m_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_drive_constants() {
        let d = Drive::<f64>::new(&RobotParams::paper());
        assert!((d.force_per_volt - 5.738739).abs() < 1e-6);
        // 72.885 / 2 per wheel, 133.0 / 2 hub, 73.5 / 2 roller (MODEL.md §3, symmetric layout)
        assert!((d.back_emf_damping * 2.0 - 72.885).abs() < 6e-4);
        assert!((d.hub_damping - 175.0 * 0.38).abs() < 1e-9);
        assert!((d.roller_damping - 175.0 * 0.21).abs() < 1e-9);
        assert!((d.reflected_inertia * 2.0 - 0.4330).abs() < 6e-5);
    }

    #[test]
    fn hub_force_is_the_motor_law() {
        let p = RobotParams::<f64>::paper();
        let d = Drive::new(&p);
        let (u, v, a) = (12.0, 0.7, 1.3);
        // n² J0 ω̇ = n k2 i − n μ_T R ω − R f (MODEL.md §7) solved for f, with ω = v/R
        let (r, n) = (p.wheel_radius, p.gear_ratio);
        let w = v / r;
        let i = (u - p.back_emf_constant * n * w) / p.armature_resistance;
        let f = (n * p.torque_constant * i - n * p.hub_friction * r * w - n * n * p.rotor_inertia * (a / r)) / r;
        assert!((d.hub_force(u, v, a) - f).abs() < 1e-9, "{} vs {f}", d.hub_force(u, v, a));
    }
}

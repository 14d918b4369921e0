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

/// One wheel's motor seen from its terminals: the armature's resistance, its back-EMF per
/// wheel spin, its inductance and the driver's current limit. The slipping plant's motor law;
/// with no inductance and no current limit its torque is [`Drive`]'s quasi-static law (tested).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Armature<T: Real> {
    /// R_a, Ω.
    pub resistance_ohm: T,
    /// Back-EMF per wheel spin, `k3 n`, V/(rad/s).
    pub emf_per_wheel_rad_s: T,
    /// L_a, H; 0: the current is quasi-static (eq. 9).
    pub inductance_h: T,
    /// The driver's current limit, A (infinite for none).
    pub current_limit_a: T,
}

/// What the armature does at one instant ([`Armature::state`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmatureState<T: Real> {
    /// The current, A.
    pub current_a: T,
    /// Its rate, A/s (0 when quasi-static).
    pub current_rate: T,
    /// The voltage across the motor, V (`R_a i + k3 n ω + L_a di/dt`).
    pub terminal_v: T,
}

impl<T: Real> Armature<T> {
    /// The armature of a robot with `params`, of inductance `inductance_h`, behind a driver
    /// limited to `current_limit_a`.
    pub fn new(params: &RobotParams<T>, inductance_h: T, current_limit_a: T) -> Self {
        Self {
            resistance_ohm: params.armature_resistance,
            emf_per_wheel_rad_s: params.back_emf_constant * params.gear_ratio,
            inductance_h,
            current_limit_a,
        }
    }

    /// The current, its rate and the terminal voltage under `u_v` volts at wheel spin
    /// `wheel_rad_s`: with inductance, `L di/dt = u − R_a i − k3 n ω` from the current
    /// `current_a` (a state), held at the limit once there; without, `i = (u − k3 n ω)/R_a`
    /// clamped to the limit.
    #[inline]
    pub fn state(&self, u_v: T, wheel_rad_s: T, current_a: T) -> ArmatureState<T> {
        let emf = self.emf_per_wheel_rad_s * wheel_rad_s;
        if self.inductance_h > T::zero() {
            let mut rate = (u_v - self.resistance_ohm * current_a - emf) / self.inductance_h;
            if current_a.abs() >= self.current_limit_a && rate * current_a > T::zero() {
                rate = T::zero();
            }
            ArmatureState { current_a, current_rate: rate, terminal_v: self.resistance_ohm * current_a + emf + self.inductance_h * rate }
        } else {
            let cur = ((u_v - emf) / self.resistance_ohm).clamp(-self.current_limit_a, self.current_limit_a);
            ArmatureState { current_a: cur, current_rate: T::zero(), terminal_v: self.resistance_ohm * cur + emf }
        }
    }

    /// Whether the current follows the voltage with no lag and below the limit, so that the
    /// back-EMF damps the wheel's spin (quasi-static, not at the limit).
    #[inline]
    pub fn emf_damps(&self, u_v: T, wheel_rad_s: T) -> bool {
        let emf = self.emf_per_wheel_rad_s * wheel_rad_s;
        self.inductance_h == T::zero() && ((u_v - emf) / self.resistance_ohm).abs() <= self.current_limit_a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_armature_without_inductance_or_limit_is_the_quasi_static_drive() {
        // the torque n k2 i of a wheel rolling without slip at hub speed v = R ω, referred to
        // the contact point (÷ R), is the drive's force per volt and back-EMF damping
        let p = RobotParams::<f64>::paper();
        let (a, d) = (Armature::new(&p, 0.0, f64::INFINITY), Drive::new(&p));
        for (u, v) in [(12.0, 0.0), (24.0, 0.7), (-6.0, 1.3), (3.0, -0.4)] {
            let w = v / p.wheel_radius;
            let s = a.state(u, w, 0.0);
            let force = p.gear_ratio * p.torque_constant * s.current_a / p.wheel_radius;
            let want = d.force_per_volt * u - d.back_emf_damping * v;
            assert!((force - want).abs() < 1e-12 * want.abs().max(1.0), "{u} V, {v} m/s: {force} vs {want}");
            assert_eq!(s.current_rate, 0.0);
            assert!((s.terminal_v - u).abs() < 1e-12, "all the supply is across the motor");
            assert!(a.emf_damps(u, w));
        }
        // at the limit the current is held, and the back-EMF no longer damps
        let limited = Armature::new(&p, 0.0, 1.0);
        assert_eq!(limited.state(24.0, 0.0, 0.0).current_a, 1.0);
        assert!(!limited.emf_damps(24.0, 0.0));
        // with inductance the current is a state: its rate from the voltage balance, held at the limit
        let l = Armature::new(&p, 2e-4, 10.0);
        let s = l.state(24.0, 0.0, 2.0);
        assert_eq!(s.current_a, 2.0);
        assert!((s.current_rate - (24.0 - p.armature_resistance * 2.0) / 2e-4).abs() < 1e-6);
        assert!((s.terminal_v - 24.0).abs() < 1e-9);
        assert_eq!(l.state(24.0, 0.0, 10.0).current_rate, 0.0);
        assert!(!l.emf_damps(24.0, 0.0));
    }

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

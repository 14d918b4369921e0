//! The feasible set of motions: whether a body twist V and acceleration A can be driven by
//! the robot's motors within their voltage limit and by its wheels within the floor's grip,
//! and by how much. The ground a trajectory planner stands on (issue 10).
//!
//! For (V, A) in the body frame:
//!
//! - **Voltages.** The model gives the generalised force `τ = G A + E V + m ω (−V_y, V_x, 0)ᵀ`;
//!   its minimum-norm voltages `U = H'⁺ τ` (the allocation the controllers use) must stay within
//!   `(1 − margin)` of the supply. The back-EMF in E is what makes the bound shrink with speed.
//! - **Traction.** Each wheel's hub force `f_i = k_u u_i − c_h v_i − m_r a_i` and roller force
//!   `f_a,i = −c_r v_a,i` ([`Drive`]) must lie in its friction ellipse
//!   `(f_i / μN_i)² + (f_a,i / (κ μN_i))² ≤ (1 − margin)²`, with the normal loads `N_i` shifted by
//!   the centre of gravity's acceleration (load transfer, [`LoadSplit`]).
//!
//! `margin` is what is kept back for the feedback that corrects the tracking error. The model
//! should be the `consistent` variant: its G, E and H' are then exactly the drive's forces
//! summed over the wheels, so the wheel forces here balance the body's inertia (a test checks).
//!
//! No heap, `no_std`, generic over the float and the wheel count.

use nalgebra::{SVector, Vector2, Vector3};

use crate::contact::LoadSplit;
use crate::drive::Drive;
use crate::error::{Domain, ParamError, check};
use crate::geometry::WheelLayout;
use crate::model::DynamicModel;
use crate::real::Real;

/// The limits a motion must keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits<T: Real> {
    /// The supply's voltage limit, V, (0, 1e4].
    pub voltage_limit_v: T,
    /// The floor's friction coefficient μ, (0, 10].
    pub floor_mu: T,
    /// Height of the centre of gravity, m, [0, 10].
    pub cog_height_m: T,
    /// Gravity, m/s², (0, 100].
    pub gravity_m_s2: T,
    /// Friction ellipse: roller axis over hub axis, (0, 10].
    pub roller_grip_ratio: T,
    /// Fraction of both limits kept back for feedback, [0, 0.9].
    pub margin: T,
}

impl<T: Real> MotionLimits<T> {
    /// Every field in its range.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("voltage_limit_v", self.voltage_limit_v.as_f64(), "V", Domain::Closed { min: 1e-6, max: 1e4 })?;
        check("floor_mu", self.floor_mu.as_f64(), "", Domain::Closed { min: 1e-6, max: 10.0 })?;
        check("cog_height_m", self.cog_height_m.as_f64(), "m", Domain::Closed { min: 0.0, max: 10.0 })?;
        check("gravity_m_s2", self.gravity_m_s2.as_f64(), "m/s^2", Domain::Closed { min: 1e-3, max: 100.0 })?;
        check("roller_grip_ratio", self.roller_grip_ratio.as_f64(), "", Domain::Closed { min: 1e-3, max: 10.0 })?;
        check("margin", self.margin.as_f64(), "", Domain::Closed { min: 0.0, max: 0.9 })?;
        Ok(())
    }
}

/// How a motion (V, A) sits against the limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feasibility<T: Real, const N: usize> {
    /// The largest |u_i| over the usable voltage `(1 − margin) U_max`: ≤ 1 is feasible.
    pub voltage_use: T,
    /// The largest friction-ellipse use `√((f/μN)² + (f_a/κμN)²)` over `(1 − margin)`: ≤ 1 is
    /// feasible; infinite when a wheel has lifted off and must still push.
    pub traction_use: T,
    /// The voltages, V.
    pub voltages_v: SVector<T, N>,
    /// The wheels' hub forces on the body, N.
    pub hub_force_n: SVector<T, N>,
    /// The wheels' roller forces on the body, N.
    pub roller_force_n: SVector<T, N>,
    /// The normal loads, N.
    pub loads_n: [T; N],
}

impl<T: Real, const N: usize> Feasibility<T, N> {
    /// Whether both limits hold.
    pub fn is_feasible(&self) -> bool {
        self.voltage_use <= T::one() && self.traction_use <= T::one()
    }

    /// How far inside the limits the motion is: `1 − max(voltage_use, traction_use)`;
    /// negative outside.
    pub fn slack(&self) -> T {
        T::one() - self.voltage_use.max(self.traction_use)
    }
}

/// Checks motions against the limits of one robot: its model, drive, layout and load split.
#[derive(Debug, Clone, PartialEq)]
pub struct FeasibleSet<T: Real, const N: usize> {
    model: DynamicModel<T, N>,
    drive: Drive<T>,
    layout: WheelLayout<T, N>,
    loads: LoadSplit<T, N>,
    limits: MotionLimits<T>,
}

/// Why a feasible set cannot be made.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FeasibleSetError {
    /// A limit outside its range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The contact points lie on a line: the robot cannot stand.
    #[error("the wheels' contact points lie on a line: the robot cannot stand")]
    CannotStand,
}

impl<T: Real, const N: usize> FeasibleSet<T, N> {
    /// The set of a robot with `model` (the `consistent` variant), `drive` and `layout`.
    pub fn new(
        model: DynamicModel<T, N>,
        drive: Drive<T>,
        layout: WheelLayout<T, N>,
        limits: MotionLimits<T>,
    ) -> Result<Self, FeasibleSetError> {
        limits.validate()?;
        let loads = LoadSplit::new(&layout).ok_or(FeasibleSetError::CannotStand)?;
        Ok(Self { model, drive, layout, loads, limits })
    }

    /// The limits.
    pub fn limits(&self) -> &MotionLimits<T> {
        &self.limits
    }

    /// The model.
    pub fn model(&self) -> &DynamicModel<T, N> {
        &self.model
    }

    /// How the body twist `twist_body` with acceleration `accel_body` (both body frame: m/s,
    /// rad/s; m/s², rad/s²) sits against the limits.
    pub fn check(&self, twist_body: &Vector3<T>, accel_body: &Vector3<T>) -> Feasibility<T, N> {
        let l = &self.limits;
        let usable = T::one() - l.margin;
        let tau = self.model.generalized_force(twist_body, accel_body);
        let u = self.model.allocate(&tau);
        let voltage_use = u.amax() / (usable * l.voltage_limit_v);
        let (j, hf) = (self.layout.j(), self.layout.h_f());
        let (v_hub, a_hub, v_roll) = (j * twist_body, j * accel_body, hf * twist_body);
        let hub = SVector::<T, N>::from_fn(|i, _| self.drive.hub_force(u[i], v_hub[i], a_hub[i]));
        let roller = SVector::<T, N>::from_fn(|i, _| self.drive.roller_force(v_roll[i]));
        // the centre of gravity's acceleration in the body frame: V̇ + ω × V
        let w = twist_body.z;
        let a_cog = Vector2::new(accel_body.x - w * twist_body.y, accel_body.y + w * twist_body.x);
        let loads = self.loads.loads(self.model.mass(), l.gravity_m_s2, l.cog_height_m, &a_cog);
        let mut traction_use = T::zero();
        for i in 0..N {
            let grip = l.floor_mu * loads[i];
            let (f, fa) = (hub[i], roller[i]);
            let used = if grip > T::zero() {
                let (x, y) = (f / grip, fa / (l.roller_grip_ratio * grip));
                (x * x + y * y).sqrt()
            } else if f == T::zero() && fa == T::zero() {
                T::zero()
            } else {
                T::lit(f64::INFINITY)
            };
            traction_use = traction_use.max(used / usable);
        }
        Feasibility { voltage_use, traction_use, voltages_v: u, hub_force_n: hub, roller_force_n: roller, loads_n: loads }
    }
}

/// A rest-to-rest move of `distance_m` along one body axis with no other motion, as fast as a
/// voltage limit allows, on a model whose dynamics along that axis are `g v̇ = h s − e v` with
/// the voltage scale `s ∈ [−1, 1]`: full voltage until `switch_s`, then full reverse until it
/// stops at `duration_s`. Its top speed `h / e` and time constant `g / e` make it a closed form
/// (bar solving one equation for the switch time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BangBang1d<T: Real> {
    /// When to reverse, s.
    pub switch_s: T,
    /// When it stops, s.
    pub duration_s: T,
    /// The speed at the switch, m/s (or rad/s).
    pub peak_speed: T,
}

impl<T: Real> BangBang1d<T> {
    /// The fastest rest-to-rest move over `distance` (> 0) for `g v̇ = h s − e v`, `|s| ≤ 1`,
    /// with `g`, `h`, `e` > 0. `None` for parameters outside that.
    pub fn rest_to_rest(distance: T, g: T, h: T, e: T) -> Option<Self> {
        let zero = T::zero();
        if !(distance > zero && g > zero && h > zero && e > zero) {
            return None;
        }
        let (vmax, tau) = (h / e, g / e);
        let one = T::one();
        // accelerating for t1: v1 = vmax (1 − e^{−t1/τ}), x1 = vmax t1 − τ v1; braking at −vmax
        // from v1 to rest takes tb = τ ln(1 + v1/vmax) and covers τ v1 − vmax tb
        let total = |t1: T| {
            let v1 = vmax * (one - (-t1 / tau).exp());
            let tb = tau * (one + v1 / vmax).ln();
            let x = vmax * t1 - tau * v1 + tau * v1 - vmax * tb;
            (x, v1, tb)
        };
        // x(t1) = vmax (t1 − tb) grows monotonically from 0: bracket, then bisect to the float
        let mut hi = tau;
        while total(hi).0 < distance {
            hi = hi + hi;
            if hi > T::lit(1e9) {
                return None;
            }
        }
        let mut lo = zero;
        for _ in 0..200 {
            let mid = (lo + hi) / T::lit(2.0);
            if mid <= lo || mid >= hi {
                break;
            }
            if total(mid).0 < distance {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let t1 = (lo + hi) / T::lit(2.0);
        let (_, v1, tb) = total(t1);
        Some(Self { switch_s: t1, duration_s: t1 + tb, peak_speed: v1 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelVariant;
    use crate::params::RobotParams;

    fn set(margin: f64) -> FeasibleSet<f64, 4> {
        let p = RobotParams::paper();
        let layout = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        let model = DynamicModel::new(&p, &layout, ModelVariant::Consistent).unwrap();
        let limits =
            MotionLimits { voltage_limit_v: 24.0, floor_mu: 1.5, cog_height_m: 0.12, gravity_m_s2: 9.81, roller_grip_ratio: 1.0, margin };
        FeasibleSet::new(model, Drive::new(&p), layout, limits).unwrap()
    }

    #[test]
    fn at_rest_nothing_is_used_and_the_24_v_top_speed_uses_all_the_voltage() {
        let s = set(0.0);
        let f = s.check(&Vector3::zeros(), &Vector3::zeros());
        assert_eq!((f.voltage_use, f.traction_use), (0.0, 0.0));
        // the consistent model's top speed along x at 24 V: 1.394 m/s (README, model.rs)
        let mut lo = 0.0;
        let mut hi = 5.0;
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if s.check(&Vector3::new(mid, 0.0, 0.0), &Vector3::zeros()).voltage_use < 1.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        assert!((lo - 1.394).abs() < 5e-4, "top speed {lo}");
        // with 15 % kept for feedback the same speed is out of reach
        assert!(!set(0.15).check(&Vector3::new(1.3, 0.0, 0.0), &Vector3::zeros()).is_feasible());
    }

    #[test]
    fn the_wheel_forces_balance_the_bodys_inertia() {
        // consistent model: Jᵀ f + H_Fᵀ f_a = M A + m ω (−V_y, V_x, 0)ᵀ, the rigid body alone
        let s = set(0.0);
        let p = RobotParams::<f64>::paper();
        for (v, a) in
            [(Vector3::new(0.5, -0.2, 0.8), Vector3::new(1.0, 0.3, -2.0)), (Vector3::new(-1.0, 0.4, 0.0), Vector3::new(0.0, 0.0, 5.0))]
        {
            let f = s.check(&v, &a);
            let (j, hf) = (s.layout.j(), s.layout.h_f());
            let on_body = j.transpose() * f.hub_force_n + hf.transpose() * f.roller_force_n;
            let want = Vector3::new(p.mass * a.x, p.mass * a.y, p.inertia_z * a.z) + s.model().coriolis(&v);
            assert!((on_body - want).norm() < 1e-9 * want.norm().max(1.0), "{on_body} vs {want}");
        }
    }

    #[test]
    fn grip_bounds_the_acceleration_and_load_transfer_tightens_it() {
        // from rest along x, the traction use is 1 near μ g (a little less: the rotors take
        // their share of the motor force, and load transfer unloads the rear wheels)
        let s = set(0.0);
        let at = |a: f64| s.check(&Vector3::zeros(), &Vector3::new(a, 0.0, 0.0)).traction_use;
        let mut lo = 0.0;
        let mut hi = 50.0;
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if at(mid) < 1.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        // the rear wheels, unloaded by m h a x / Σx², run out of grip first: each must give
        // m a / (4 cos 45°) along its hub, so μ (m g / 4 − m h a x / Σx²) = m a / (4 cos 45°)
        let (m, mu, g, h) = (20.0, 1.5, 9.81, 0.12);
        let x = 0.2125 * core::f64::consts::FRAC_1_SQRT_2;
        let want = mu * m * g / 4.0 / (m / (4.0 * core::f64::consts::FRAC_1_SQRT_2) + mu * m * h * x / (4.0 * x * x));
        assert!((lo - want).abs() < 1e-9, "grip-limited acceleration {lo} against {want} (μ g = {})", mu * g);
        let mut flat = set(0.0);
        flat.limits.cog_height_m = 0.0;
        assert!(flat.check(&Vector3::zeros(), &Vector3::new(lo, 0.0, 0.0)).traction_use < 1.0 - 1e-6, "no load transfer: more grip");
    }

    #[test]
    fn the_bang_bang_move_ends_at_rest_at_the_distance() {
        // integrate g v̇ = h s − e v numerically (RK4, steps aligned to the switch) with full
        // voltage to the switch and full reverse after: it ends at the distance, at rest
        let (g, h, e): (f64, f64, f64) = (20.433, 24.0 * 5.0, 279.385);
        for d in [0.01_f64, 0.5, 3.0] {
            let m = BangBang1d::rest_to_rest(d, g, h, e).unwrap();
            let f = |s: f64, (_, v): (f64, f64)| (v, (h * s - e * v) / g);
            let mut y = (0.0, 0.0);
            for (s, t) in [(1.0, m.switch_s), (-1.0, m.duration_s - m.switch_s)] {
                let n = 20_000;
                let dt = t / n as f64;
                for _ in 0..n {
                    let k1 = f(s, y);
                    let k2 = f(s, (y.0 + 0.5 * dt * k1.0, y.1 + 0.5 * dt * k1.1));
                    let k3 = f(s, (y.0 + 0.5 * dt * k2.0, y.1 + 0.5 * dt * k2.1));
                    let k4 = f(s, (y.0 + dt * k3.0, y.1 + dt * k3.1));
                    y = (
                        y.0 + dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
                        y.1 + dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
                    );
                }
                if s > 0.0 {
                    assert!((y.1 - m.peak_speed).abs() < 1e-9, "speed at the switch {} against {}", y.1, m.peak_speed);
                }
            }
            assert!((y.0 - d).abs() < 1e-9 && y.1.abs() < 1e-9, "d = {d}: ends at {} m, {} m/s", y.0, y.1);
            // a shorter move takes less time (the switch is found by bisection on a monotone map)
            let shorter = BangBang1d::rest_to_rest(d * (1.0 - 1e-6), g, h, e).unwrap();
            assert!(shorter.duration_s < m.duration_s);
        }
        assert!(BangBang1d::rest_to_rest(-1.0, g, h, e).is_none());
    }
}

//! The feasible set of motions: whether a body twist V and acceleration A can be driven by
//! the robot's motors within their voltage limit and by its wheels within the floor's grip,
//! and by how much. The ground the planners stand on ([`super::timing`] writes the same
//! limits along a path).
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

use crate::contact::{Contact, FrictionEllipse, LoadSplit};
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
    /// The floor and contact planned within (μ, the load transfer, the friction ellipse).
    pub contact: Contact<T>,
    /// Fraction of both limits kept back for feedback, [0, 0.9].
    pub margin: T,
}

impl<T: Real> MotionLimits<T> {
    /// Every field in its range.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("voltage_limit_v", self.voltage_limit_v.as_f64(), "V", Domain::Closed { min: 1e-6, max: 1e4 })?;
        self.contact.validate()?;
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
    pub(super) model: DynamicModel<T, N>,
    pub(super) drive: Drive<T>,
    pub(super) layout: WheelLayout<T, N>,
    pub(super) loads: LoadSplit<T, N>,
    pub(super) limits: MotionLimits<T>,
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
        let loads = self.loads.loads(self.model.mass(), l.contact.gravity_m_s2, l.contact.cog_height_m, &a_cog);
        let mut traction_use = T::zero();
        for i in 0..N {
            let grip = l.contact.floor_mu * loads[i];
            let (f, fa) = (hub[i], roller[i]);
            let used = if grip > T::zero() {
                FrictionEllipse::new(grip, l.contact.roller_grip_ratio).use_squared(f, fa).sqrt()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelVariant;
    use crate::params::RobotParams;

    fn set(margin: f64) -> FeasibleSet<f64, 4> {
        let p = RobotParams::paper();
        let layout = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        let model = DynamicModel::new(&p, &layout, ModelVariant::Consistent).unwrap();
        let limits = MotionLimits { voltage_limit_v: 24.0, contact: Contact::paper_floor(), margin };
        FeasibleSet::new(model, Drive::new(&p), layout, limits).unwrap()
    }

    #[test]
    fn at_rest_nothing_is_used_and_the_24_v_top_speed_uses_all_the_voltage() {
        let s = set(0.0);
        let f = s.check(&Vector3::zeros(), &Vector3::zeros());
        assert_eq!((f.voltage_use, f.traction_use), (0.0, 0.0));
        // the consistent model's top speed along x at 24 V: 1.394 m/s (docs/PLANNING.md, model.rs)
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
        flat.limits.contact.cog_height_m = 0.0;
        assert!(flat.check(&Vector3::zeros(), &Vector3::new(lo, 0.0, 0.0)).traction_use < 1.0 - 1e-6, "no load transfer: more grip");
    }
}

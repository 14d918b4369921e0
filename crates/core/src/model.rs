//! The robot's dynamic model with its motors (eq. 4–17, MODEL.md §3):
//!
//! `G V̇_R + E V_R + m ω (−V_y, V_x, 0)ᵀ = H' U`
//!
//! with `G = (n² J0 / R²) H J + A`, `E = (n² k2 k3 / (R² R_a)) H J + E_slip`,
//! `H' = (k2 n / (R_a R)) H`, and `E_slip` chosen by [`ModelVariant`].

use core::fmt;
use core::str::FromStr;

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::drive::Drive;
use crate::error::ParamError;
use crate::geometry::WheelLayout;
use crate::params::RobotParams;
use crate::real::Real;

/// Which wheel–floor friction term `E_slip` the model carries (MODEL.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize), serde(rename_all = "kebab-case"))]
pub enum ModelVariant {
    /// `E_slip = 0`: eq. (11) with `F_μ = 0`; the controller of the paper's Fig. 7(a).
    NoSlip,
    /// `E_slip = (n/R) H (μ_T H_T + μ_F H_F)` with H_T as printed in eq. (14). Its x and y
    /// damping is negative (MODEL.md E1): for comparison only.
    Paper,
    /// `E_slip = (n/R) (μ_T H J + μ_F H_Fᵀ H_F)`: errata E1 and E2 applied. The default.
    #[default]
    Consistent,
}

impl ModelVariant {
    /// All variants, in the order of the docs.
    pub const ALL: [ModelVariant; 3] = [ModelVariant::NoSlip, ModelVariant::Paper, ModelVariant::Consistent];

    /// The variant's name in configs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ModelVariant::NoSlip => "no-slip",
            ModelVariant::Paper => "paper",
            ModelVariant::Consistent => "consistent",
        }
    }
}

impl fmt::Display for ModelVariant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown model variant name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown model variant; expected one of: no-slip, paper, consistent")]
pub struct UnknownVariant;

impl FromStr for ModelVariant {
    type Err = UnknownVariant;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ModelVariant::ALL.into_iter().find(|v| v.name() == s).ok_or(UnknownVariant)
    }
}

/// Why a model could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// A parameter outside its domain.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A matrix that must be invertible is not (cannot happen for valid parameters and a
    /// layout of rank 3; reported rather than assumed).
    #[error("the model matrix {0} is singular")]
    Singular(&'static str),
}

/// The dynamic model of an N-wheeled robot: G, E, H' and what is derived from them.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicModel<T: Real, const N: usize> {
    variant: ModelVariant,
    mass: T,
    g: Matrix3<T>,
    e: Matrix3<T>,
    h_prime: SMatrix<T, 3, N>,
    g_inv: Matrix3<T>,
    g_inv_e: Matrix3<T>,
    g_inv_h_prime: SMatrix<T, 3, N>,
    /// `m G⁻¹` restricted to its first two columns: `G⁻¹ m ω (−V_y, V_x, 0)ᵀ` in 6 products.
    g_inv_mass_xy: SMatrix<T, 3, 2>,
    allocation: SMatrix<T, N, 3>,
    /// J / R: body twist to wheel spins, rad/s (the layout's kinematics, for sensors).
    j_over_r: SMatrix<T, N, 3>,
}

impl<T: Real, const N: usize> DynamicModel<T, N> {
    /// Builds the model for a robot. Validates `params` first.
    pub fn new(params: &RobotParams<T>, layout: &WheelLayout<T, N>, variant: ModelVariant) -> Result<Self, ModelError> {
        params.validate()?;
        let p = params;
        let j = layout.j();
        let h = layout.h();
        let h_f = layout.h_f();
        let hj: Matrix3<T> = h * j;
        let r = p.wheel_radius;
        let n = p.gear_ratio;
        // the per-wheel drive (motor, gear, hub and roller friction) summed over the wheels
        let drive = Drive::new(p);
        let a = Matrix3::from_diagonal(&Vector3::new(p.mass, p.mass, p.inertia_z));
        let g = hj * drive.reflected_inertia + a;
        let back_emf = hj * drive.back_emf_damping;
        let e_slip = match variant {
            ModelVariant::NoSlip => Matrix3::zeros(),
            ModelVariant::Paper => {
                // H_T as printed in eq. (14): translational columns of −J, rotational of +J
                let mut h_t = *j;
                for i in 0..N {
                    h_t[(i, 0)] = -h_t[(i, 0)];
                    h_t[(i, 1)] = -h_t[(i, 1)];
                }
                let inner: SMatrix<T, N, 3> = h_t * p.hub_friction + h_f * p.roller_friction;
                (h * inner) * (n / r)
            }
            ModelVariant::Consistent => hj * drive.hub_damping + h_f.transpose() * h_f * drive.roller_damping,
        };
        let e = back_emf + e_slip;
        let h_prime = h * drive.force_per_volt;
        let g_inv = g.cholesky().ok_or(ModelError::Singular("G"))?.inverse();
        let hht: Matrix3<T> = h_prime * h_prime.transpose();
        let hht_inv = hht.cholesky().ok_or(ModelError::Singular("H' H'^T"))?.inverse();
        let allocation = h_prime.transpose() * hht_inv;
        Ok(Self {
            variant,
            mass: p.mass,
            g,
            e,
            h_prime,
            g_inv,
            g_inv_e: g_inv * e,
            g_inv_h_prime: g_inv * h_prime,
            g_inv_mass_xy: g_inv.fixed_columns::<2>(0) * p.mass,
            allocation,
            j_over_r: j / r,
        })
    }

    /// The variant this model was built with.
    pub fn variant(&self) -> ModelVariant {
        self.variant
    }

    /// Robot mass, kg.
    pub fn mass(&self) -> T {
        self.mass
    }

    /// G (3×3): generalised inertia, kg (rows 1–2) and kg·m² (row 3).
    pub fn g(&self) -> &Matrix3<T> {
        &self.g
    }

    /// E (3×3): generalised damping, N/(m/s) (rows 1–2) and N·m/(rad/s) (row 3).
    pub fn e(&self) -> &Matrix3<T> {
        &self.e
    }

    /// H' (3×N): motor voltages, V, to body force and torque, N and N·m.
    pub fn h_prime(&self) -> &SMatrix<T, 3, N> {
        &self.h_prime
    }

    /// G⁻¹.
    pub fn g_inv(&self) -> &Matrix3<T> {
        &self.g_inv
    }

    /// The minimum-norm allocation `H'ᵀ (H' H'ᵀ)⁻¹` (N×3), MODEL.md E4: body force and torque
    /// to the voltages of least Euclidean norm that produce them.
    pub fn allocation_matrix(&self) -> &SMatrix<T, N, 3> {
        &self.allocation
    }

    /// The velocity-product term `m ω (−V_y, V_x, 0)ᵀ` of eq. (4), N.
    #[inline]
    pub fn coriolis(&self, twist_body: &Vector3<T>) -> Vector3<T> {
        let mw = self.mass * twist_body.z;
        Vector3::new(-mw * twist_body.y, mw * twist_body.x, T::zero())
    }

    /// The body acceleration `V̇_R` (m/s², m/s², rad/s²) the model gives for body twist
    /// `twist_body` under voltages `u` (V): eq. (17) solved for `V̇_R`.
    #[inline]
    pub fn body_acceleration(&self, twist_body: &Vector3<T>, u: &SVector<T, N>) -> Vector3<T> {
        self.forced_acceleration(u) + self.free_acceleration(twist_body)
    }

    /// The part of [`DynamicModel::body_acceleration`] due to the voltages alone, `G⁻¹ H' U`.
    /// With voltages held over a step, an integrator computes it once per step.
    #[inline]
    pub fn forced_acceleration(&self, u: &SVector<T, N>) -> Vector3<T> {
        self.g_inv_h_prime * u
    }

    /// The part of [`DynamicModel::body_acceleration`] due to the motion alone,
    /// `−G⁻¹ (E V_R + m ω (−V_y, V_x, 0)ᵀ)`.
    #[inline]
    pub fn free_acceleration(&self, v: &Vector3<T>) -> Vector3<T> {
        let c = &self.g_inv_mass_xy;
        let (a, b) = (-v.z * v.y, v.z * v.x);
        let cor = Vector3::new(c[(0, 0)] * a + c[(0, 1)] * b, c[(1, 0)] * a + c[(1, 1)] * b, c[(2, 0)] * a + c[(2, 1)] * b);
        -(self.g_inv_e * v + cor)
    }

    /// The generalised force `H' U = G V̇_R + E V_R + m ω (−V_y, V_x, 0)ᵀ` needed for body
    /// acceleration `accel_body` at twist `twist_body`.
    #[inline]
    pub fn generalized_force(&self, twist_body: &Vector3<T>, accel_body: &Vector3<T>) -> Vector3<T> {
        self.g * accel_body + self.e * twist_body + self.coriolis(twist_body)
    }

    /// Wheel spins, rad/s, of a robot rolling without slip at `twist_body`: `J V_R / R`.
    #[inline]
    pub fn wheel_speeds(&self, twist_body: &Vector3<T>) -> SVector<T, N> {
        self.j_over_r * twist_body
    }

    /// Minimum-norm voltages `U = H'ᵀ (H' H'ᵀ)⁻¹ τ`, V, for a generalised force τ.
    #[inline]
    pub fn allocate(&self, force: &Vector3<T>) -> SVector<T, N> {
        self.allocation * force
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(v: ModelVariant) -> DynamicModel<f64, 4> {
        let lay = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        DynamicModel::new(&RobotParams::paper(), &lay, v).unwrap()
    }

    fn assert_close(got: &Matrix3<f64>, want: [[f64; 3]; 3], tol: f64, what: &str) {
        for r in 0..3 {
            for c in 0..3 {
                assert!((got[(r, c)] - want[r][c]).abs() <= tol, "{what} ({r},{c}): got {}, MODEL.md {}", got[(r, c)], want[r][c]);
            }
        }
    }

    #[test]
    fn g_matches_model_md() {
        for v in ModelVariant::ALL {
            assert_close(model(v).g(), [[20.4330, 0.0, 0.0], [0.0, 20.4330, 0.0], [0.0, 0.0, 0.340109]], 6e-5, "G");
        }
    }

    #[test]
    fn e_no_slip_matches_model_md() {
        assert_close(model(ModelVariant::NoSlip).e(), [[72.885, 0.0, 0.0], [0.0, 72.885, 0.0], [0.0, 0.0, 6.582]], 6e-4, "E no-slip");
    }

    #[test]
    fn e_consistent_matches_model_md() {
        assert_close(
            model(ModelVariant::Consistent).e(),
            [[279.385, 0.0, 0.0], [0.0, 279.385, 0.0], [0.0, 0.0, 18.594]],
            6e-4,
            "E consistent",
        );
    }

    #[test]
    fn e_paper_matches_model_md() {
        assert_close(model(ModelVariant::Paper).e(), [[-60.115, -73.5, 0.0], [73.5, -60.115, 0.0], [0.0, 0.0, 18.594]], 6e-4, "E paper");
    }

    #[test]
    fn consistent_e_decomposes_into_back_emf_hub_and_roller() {
        // 72.885 back-EMF + 133.0 hub + 73.5 roller (MODEL.md §3)
        let e = model(ModelVariant::Consistent).e()[(0, 0)];
        let e0 = model(ModelVariant::NoSlip).e()[(0, 0)];
        assert!((e - e0 - (175.0 * 0.38 * 2.0 + 175.0 * 0.21 * 2.0)).abs() < 1e-9);
    }

    #[test]
    fn h_prime_is_scaled_h() {
        let m = model(ModelVariant::Consistent);
        let lay = WheelLayout::<f64, 4>::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        let k = m.h_prime()[(0, 0)] / lay.h()[(0, 0)];
        assert!((k - 5.738739).abs() < 1e-6, "{k}");
        assert!((m.h_prime() - lay.h() * k).norm() < 1e-12);
    }

    #[test]
    fn allocation_is_a_right_inverse_with_no_null_space_component() {
        let m = model(ModelVariant::Consistent);
        let tau = Vector3::new(12.0, -7.0, 3.0);
        let u = m.allocate(&tau);
        assert!((m.h_prime() * u - tau).norm() < 1e-12);
        // no voltage along the null space (1, −1, 1, −1) where the wheels fight each other
        let null = SVector::<f64, 4>::new(1.0, -1.0, 1.0, -1.0);
        assert!((m.h_prime() * null).norm() < 1e-12);
        assert!(u.dot(&null).abs() < 1e-12);
    }

    #[test]
    fn consistent_top_speed_at_24_v_is_1_394_m_s() {
        // steady state: E V = H' U, so the voltage per unit speed is P E e_x
        let m = model(ModelVariant::Consistent);
        let u = m.allocate(&(m.e() * Vector3::new(1.0, 0.0, 0.0)));
        let vmax = 24.0 / u.amax();
        assert!((vmax - 1.394).abs() < 5e-4, "{vmax}");
        // and the supply 1.5 m/s needs under each variant (MODEL.md §3)
        for (v, want) in [(ModelVariant::Consistent, 25.8), (ModelVariant::Paper, 12.3), (ModelVariant::NoSlip, 6.7)] {
            let m = model(v);
            let u = m.allocate(&(m.e() * Vector3::new(1.5, 0.0, 0.0)));
            assert!((u.amax() - want).abs() < 0.05, "{v}: {} V", u.amax());
        }
    }

    #[test]
    fn body_acceleration_inverts_generalized_force() {
        let m = model(ModelVariant::Paper);
        let v = Vector3::new(0.4, -0.2, 0.8);
        let acc = Vector3::new(0.1, 0.3, -0.5);
        let u = m.allocate(&m.generalized_force(&v, &acc));
        assert!((m.body_acceleration(&v, &u) - acc).norm() < 1e-12);
    }

    #[test]
    fn forced_plus_free_is_the_full_acceleration() {
        let m = model(ModelVariant::Consistent);
        let v = Vector3::new(0.4, -0.2, 0.8);
        let u = SVector::<f64, 4>::new(3.0, -1.0, 7.0, 2.0);
        // eq. (17) solved directly, independently of the split
        let direct = m.g_inv() * (m.h_prime() * u - m.e() * v - m.coriolis(&v));
        assert!((m.body_acceleration(&v, &u) - direct).norm() < 1e-12);
    }

    #[test]
    fn unpowered_consistent_robot_loses_energy_paper_robot_gains_it() {
        // dK/dt = Vᵀ G V̇ with U = 0 is −Vᵀ E V (the Coriolis term does no work)
        let v = Vector3::new(0.5, 0.3, 0.0);
        for (var, sign) in [(ModelVariant::Consistent, -1.0), (ModelVariant::Paper, 1.0)] {
            let m = model(var);
            let acc = m.body_acceleration(&v, &SVector::zeros());
            let power = v.dot(&(m.g() * acc));
            assert!(power * sign > 0.0, "{var}: {power}");
        }
    }

    #[test]
    fn variant_names_round_trip() {
        for v in ModelVariant::ALL {
            assert_eq!(v.name().parse::<ModelVariant>().unwrap(), v);
        }
        assert!("slippy".parse::<ModelVariant>().is_err());
    }
}

//! Plants: the simulated robot. A plant only computes derivatives (and, with stiff parts, their
//! stiff diagonal); its state is passed in and the integrators of [`crate::ode`] and [`crate::integrate`] step it.
//! The model plant is here; the slipping plant, the contact it is given and the floor it drives
//! on are submodules.

pub mod contact;
pub mod slipping;
pub mod terrain;

use nalgebra::{SVector, Vector3, Vector6};
use omnitrack_core::{DynamicModel, body_to_world};

use crate::ode::{OdeState, rk4_step};

/// Per-wheel quantities of a plant at one instant, for logs and plots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelReport<const N: usize> {
    /// Wheel spin ω_w, rad/s.
    pub speed_rad_s: [f64; N],
    /// Longitudinal slip `s = v_d − R ω_w`, m/s (contact point ahead of the wheel surface > 0).
    pub slip_m_s: [f64; N],
    /// Normal load, N.
    pub load_n: [f64; N],
    /// |contact force| / its friction limit, [0, 1] (0 for a lifted wheel).
    pub traction_use: [f64; N],
    /// The floor's force on the wheel along its drive direction, N (what drives the robot).
    pub hub_force_n: [f64; N],
    /// Armature current, A.
    pub current_a: [f64; N],
    /// Height of the wheel's lowest point above the floor (riding over an obstacle), m.
    pub ride_height_m: [f64; N],
}

/// A simulated robot driven by N motor voltages.
pub trait Plant<const N: usize> {
    /// The plant's state.
    type State: OdeState;

    /// `ẋ` at time `t_s` (s) in `state` under voltages `u` (V).
    fn derivatives(&self, t_s: f64, state: &Self::State, u: &SVector<f64, N>) -> Self::State;

    /// The true pose (world frame: x m, y m, θ rad) in `state`.
    fn pose_world(&self, state: &Self::State) -> Vector3<f64>;

    /// The true body twist (V_x m/s, V_y m/s, ω rad/s) in `state`.
    fn twist_body(&self, state: &Self::State) -> Vector3<f64>;

    /// The wheels' true spins in `state`, rad/s (what an encoder counts).
    fn wheel_speeds(&self, state: &Self::State) -> SVector<f64, N>;

    /// The state a run starts from: `pose_world` and `twist_body`, everything else consistent
    /// with them (wheels rolling without slip, currents at their steady value).
    fn initial_state(&self, pose_world: Vector3<f64>, twist_body: Vector3<f64>) -> Self::State;

    /// Per-wheel quantities in `state` under `u`, if this plant models its wheels.
    fn wheel_report(&self, _t_s: f64, _state: &Self::State, _u: &SVector<f64, N>) -> Option<WheelReport<N>> {
        None
    }

    /// `ẋ` and, for the components a stiff integrator should treat implicitly, their own
    /// stiffness `∂ẋ_i/∂x_i` (zero elsewhere; `None`: nothing is stiff). The integrators of
    /// [`crate::integrate`] use it; a plant computes it with its derivative, in one evaluation.
    fn derivatives_and_stiffness(&self, t_s: f64, state: &Self::State, u: &SVector<f64, N>) -> (Self::State, Option<Self::State>) {
        (self.derivatives(t_s, state, u), None)
    }

    /// `(I − γh J)⁻¹ v`: the linear solve of a stiff integrator's step from `state`, with `J`
    /// the plant's stiff Jacobian as far as it knows it and `stiffness` its diagonal from
    /// [`Plant::derivatives_and_stiffness`] at `state`. The default takes the diagonal alone;
    /// a plant whose stiff parts are coupled solves the coupling too (the Rosenbrock-W method
    /// keeps its order with any `J`; the closer to the true one, the larger its stable,
    /// accurate steps).
    fn w_solve(
        &self,
        _t_s: f64,
        _state: &Self::State,
        _u: &SVector<f64, N>,
        stiffness: &Self::State,
        gamma_h: f64,
        v: &Self::State,
    ) -> Self::State {
        v.zip_map(stiffness, |vi, ji| vi / (1.0 - gamma_h * ji))
    }

    /// One classical RK4 step of `h_s` seconds from `t_s` under constant voltages `u`.
    ///
    /// The default is [`rk4_step`] on [`Plant::derivatives`]; a plant may override it with
    /// the same arithmetic done faster (and must then test that it is the same).
    #[inline]
    fn step(&self, t_s: f64, state: &Self::State, u: &SVector<f64, N>, h_s: f64) -> Self::State {
        rk4_step(|t, s: &Self::State| self.derivatives(t, s, u), t_s, state, h_s)
    }

    /// [`Plant::step`] from a state whose heading's `(sin θ, cos θ)` the caller has already
    /// computed (exactly `θ.sin_cos()`, so the step is the same to the bit). The default
    /// ignores them.
    #[inline]
    fn step_from_heading(&self, t_s: f64, state: &Self::State, u: &SVector<f64, N>, h_s: f64, _sin_cos: (f64, f64)) -> Self::State {
        self.step(t_s, state, u, h_s)
    }
}

/// `m⁻¹ b` for a 3×3 `m` by its adjugate (the slipping plant's mass and W matrices, well
/// conditioned: a general LU with pivoting had been a seventh of a Fig. 7 run); `None` when `m`
/// is singular or the result is not finite.
#[inline]
pub(crate) fn solve3(m: &nalgebra::Matrix3<f64>, b: &Vector3<f64>) -> Option<Vector3<f64>> {
    let c0 = m.column(1).cross(&m.column(2));
    let c1 = m.column(2).cross(&m.column(0));
    let c2 = m.column(0).cross(&m.column(1));
    let det = m.column(0).dot(&c0);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    // (adj m) b = (c0·b, c1·b, c2·b): the rows of the adjugate are the columns' cross products
    let x = Vector3::new(c0.dot(b), c1.dot(b), c2.dot(b)) / det;
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// `(sin θ, cos θ)` from `(sin θ₀, cos θ₀)`, by the angle-addition formula with Taylor series
/// for the small offset `δ = θ − θ₀` (to δ⁵ for |δ| ≤ 1/512, to δ¹⁰ up to 1/32); a full
/// `sin_cos` when `|δ| > 1/32`. The series' truncation error is below 1e-19, so this agrees
/// with `θ.sin_cos()` to rounding.
#[inline]
pub(crate) fn sin_cos_near(theta: f64, theta0: f64, sin0: f64, cos0: f64) -> (f64, f64) {
    let d = theta - theta0;
    if d.abs() > 1.0 / 32.0 {
        return theta.sin_cos();
    }
    let d2 = d * d;
    if d.abs() <= 1.0 / 512.0 {
        // a step's usual offset (ω h / 2 ≈ 3e-4 on Fig. 5): the next terms, δ⁷/5040 and
        // δ⁶/720, are below 1e-19; a short chain of products is most of the step's latency
        let sd = d * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0)));
        let cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0));
        return (sin0 * cd + cos0 * sd, cos0 * cd - sin0 * sd);
    }
    // the Taylor series in Horner form with its coefficients as products, not divisions:
    // nine divisions a call (three calls a step) had been a third of the step's time
    const S: [f64; 4] = [1.0 / 6.0, 1.0 / 20.0, 1.0 / 42.0, 1.0 / 72.0];
    const C: [f64; 5] = [1.0 / 2.0, 1.0 / 12.0, 1.0 / 30.0, 1.0 / 56.0, 1.0 / 90.0];
    let sd = d * (1.0 - d2 * S[0] * (1.0 - d2 * S[1] * (1.0 - d2 * S[2] * (1.0 - d2 * S[3]))));
    let cd = 1.0 - d2 * C[0] * (1.0 - d2 * C[1] * (1.0 - d2 * C[2] * (1.0 - d2 * C[3] * (1.0 - d2 * C[4]))));
    (sin0 * cd + cos0 * sd, cos0 * cd - sin0 * sd)
}

/// The model plant: eq. (17) integrated exactly,
/// `Ẋ = T(θ) V_R`, `V̇_R = G⁻¹ (H' U − E V_R − m ω (−V_y, V_x, 0)ᵀ)`.
///
/// State: `(x, y, θ, V_x, V_y, ω)`: pose in the world frame, twist in the body frame.
#[derive(Debug, Clone)]
pub struct ModelPlant<const N: usize> {
    model: DynamicModel<f64, N>,
}

impl<const N: usize> ModelPlant<N> {
    /// A plant that is exactly `model`.
    pub fn new(model: DynamicModel<f64, N>) -> Self {
        Self { model }
    }

    /// The model this plant integrates.
    pub fn model(&self) -> &DynamicModel<f64, N> {
        &self.model
    }

    /// A state from a world pose and a body twist.
    pub fn state(pose_world: Vector3<f64>, twist_body: Vector3<f64>) -> Vector6<f64> {
        Vector6::new(pose_world.x, pose_world.y, pose_world.z, twist_body.x, twist_body.y, twist_body.z)
    }

    /// `ẋ` with `sin θ`, `cos θ` of the state's heading and the forced acceleration
    /// `G⁻¹ H' U` given.
    #[inline]
    fn derivatives_with(&self, s: &Vector6<f64>, sin_theta: f64, cos_theta: f64, forced: &Vector3<f64>) -> Vector6<f64> {
        let v = Vector3::new(s[3], s[4], s[5]);
        let vdot = forced + self.model.free_acceleration(&v);
        Vector6::new(cos_theta * v.x - sin_theta * v.y, sin_theta * v.x + cos_theta * v.y, v.z, vdot.x, vdot.y, vdot.z)
    }

    /// Kinetic energy of the body, J: `½ Vᵀ A V` plus the rotors' `½ Vᵀ (G − A) V`, i.e.
    /// `½ Vᵀ G V`.
    pub fn kinetic_energy(&self, state: &Vector6<f64>) -> f64 {
        let v = state.fixed_rows::<3>(3).into_owned();
        0.5 * v.dot(&(self.model.g() * v))
    }
}

impl<const N: usize> Plant<N> for ModelPlant<N> {
    type State = Vector6<f64>;

    #[inline]
    fn derivatives(&self, _t_s: f64, s: &Vector6<f64>, u: &SVector<f64, N>) -> Vector6<f64> {
        let v = Vector3::new(s[3], s[4], s[5]);
        let xdot = body_to_world(s[2], &v);
        let vdot = self.model.body_acceleration(&v, u);
        Vector6::new(xdot.x, xdot.y, xdot.z, vdot.x, vdot.y, vdot.z)
    }

    /// RK4 as [`rk4_step`] does it, but with one `sin_cos` per step instead of four (the
    /// stages' headings differ from the step's by `O(ω h)`, so their sines and cosines
    /// follow from the first by angle addition, `sin_cos_near`) and the voltages' part of
    /// the acceleration computed once, since they are held over the step.
    #[inline]
    fn step(&self, t_s: f64, x: &Vector6<f64>, u: &SVector<f64, N>, h: f64) -> Vector6<f64> {
        self.step_from_heading(t_s, x, u, h, x[2].sin_cos())
    }

    #[inline]
    fn step_from_heading(&self, _t_s: f64, x: &Vector6<f64>, u: &SVector<f64, N>, h: f64, (s0, c0): (f64, f64)) -> Vector6<f64> {
        let th0 = x[2];
        let f = self.model.forced_acceleration(u);
        let u = &f;
        let k1 = self.derivatives_with(x, s0, c0, u);
        let x2 = x + k1 * (0.5 * h);
        let (s, c) = sin_cos_near(x2[2], th0, s0, c0);
        let k2 = self.derivatives_with(&x2, s, c, u);
        let x3 = x + k2 * (0.5 * h);
        let (s, c) = sin_cos_near(x3[2], th0, s0, c0);
        let k3 = self.derivatives_with(&x3, s, c, u);
        let x4 = x + k3 * h;
        let (s, c) = sin_cos_near(x4[2], th0, s0, c0);
        let k4 = self.derivatives_with(&x4, s, c, u);
        x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
    }

    fn wheel_speeds(&self, s: &Vector6<f64>) -> SVector<f64, N> {
        self.model.wheel_speeds(&Vector3::new(s[3], s[4], s[5]))
    }

    fn initial_state(&self, pose_world: Vector3<f64>, twist_body: Vector3<f64>) -> Vector6<f64> {
        ModelPlant::<N>::state(pose_world, twist_body)
    }

    #[inline]
    fn pose_world(&self, s: &Vector6<f64>) -> Vector3<f64> {
        Vector3::new(s[0], s[1], s[2])
    }

    #[inline]
    fn twist_body(&self, s: &Vector6<f64>) -> Vector3<f64> {
        Vector3::new(s[3], s[4], s[5])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use omnitrack_core::{ModelVariant, RobotParams, WheelLayout};

    #[test]
    fn the_3x3_solve_agrees_with_a_pivoted_lu_and_refuses_a_singular_matrix() {
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for k in 0..2000 {
            // well-conditioned (diagonally dominant, as the plant's are) over ten orders of scale
            let scale = 10f64.powi(k % 11 - 5);
            let m = nalgebra::Matrix3::from_fn(|i, j| (next() + if i == j { 4.0 } else { 0.0 }) * scale);
            let b = Vector3::new(next(), next(), next());
            let want = m.lu().solve(&b).unwrap();
            let got = solve3(&m, &b).unwrap();
            assert!((got - want).norm() <= 1e-13 * want.norm(), "{m} {b}: {got} against {want}");
            assert!((m * got - b).norm() <= 1e-14 * (m.norm() * got.norm() + b.norm()));
        }
        let singular = nalgebra::Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0);
        assert_eq!(solve3(&singular, &Vector3::new(1.0, 0.0, 0.0)), None);
        assert_eq!(solve3(&nalgebra::Matrix3::from_element(f64::NAN), &Vector3::zeros()), None);
    }

    #[test]
    fn sin_cos_near_agrees_with_sin_cos_to_rounding() {
        for k in 0..2000 {
            let th0 = -7.0 + 0.0071 * k as f64;
            let (s0, c0) = th0.sin_cos();
            for d in [0.0, 1e-9, -3e-5, 1.9e-3, -1.0 / 512.0, 2e-3, -0.02, 1.0 / 32.0, 0.2] {
                let (s, c) = sin_cos_near(th0 + d, th0, s0, c0);
                let (se, ce) = (th0 + d).sin_cos();
                assert!((s - se).abs() < 4e-16 && (c - ce).abs() < 4e-16, "th0={th0} d={d}: {s} {se} / {c} {ce}");
            }
        }
    }

    #[test]
    fn fast_step_is_the_generic_rk4_step() {
        let lay = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        let plant = ModelPlant::new(DynamicModel::new(&RobotParams::paper(), &lay, ModelVariant::Consistent).unwrap());
        let u = SVector::<f64, 4>::new(10.0, -3.0, 7.0, 20.0);
        for (i, h) in [1e-4, 1e-3, 1e-2, 0.2].into_iter().enumerate() {
            let x = Vector6::new(0.3, -0.2, 1.0 + i as f64, 0.5, -0.4, 3.0);
            let fast = plant.step(0.0, &x, &u, h);
            let slow = rk4_step(|t, s: &Vector6<f64>| plant.derivatives(t, s, &u), 0.0, &x, h);
            assert!((fast - slow).amax() < 1e-14 * slow.amax(), "h={h}: {fast} vs {slow}");
        }
    }
}

//! The computed-torque-like controller (CTLC) of eq. (18)–(20), exact form (MODEL.md §5).
//!
//! With `e = X − X_d` and `ė = Ẋ − Ẋ_d` in the world frame (heading error wrapped),
//!
//! `τ = G T⁻¹ (Ẍ_d − K_v ė − K_p e) + G ω (V_y, −V_x, 0)ᵀ + E V_R + m ω (−V_y, V_x, 0)ᵀ`,
//! `U = H'ᵀ (H' H'ᵀ)⁻¹ τ`, then the voltage limit.
//!
//! If the plant is this model and U is not limited, `ë + K_v ė + K_p e = 0` on each axis.

use nalgebra::{SMatrix, SVector, Vector2, Vector3};

use crate::allocation::VoltageLimit;
use crate::error::{Domain, ParamError, check};
use crate::frames::{rotate, wrap_angle};
use crate::model::DynamicModel;
use crate::real::Real;
use crate::state::Estimate;
use crate::trajectory::Reference;

/// Diagonal PD gains of eq. (19)–(20), per world axis (x, y, θ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CtlcGains<T: Real> {
    /// `K_p`, 1/s², each (0, +∞).
    pub kp: Vector3<T>,
    /// `K_v` (the paper also calls it `K_d`, E8), 1/s, each (0, +∞).
    pub kv: Vector3<T>,
}

impl<T: Real> CtlcGains<T> {
    /// The paper's gains: `K_p = diag(42.5, 36.3, 28.7)`, `K_v = diag(7.5, 6.8, 2.7)`.
    pub fn paper() -> Self {
        Self { kp: Vector3::new(T::lit(42.5), T::lit(36.3), T::lit(28.7)), kv: Vector3::new(T::lit(7.5), T::lit(6.8), T::lit(2.7)) }
    }

    /// Every gain must be finite and > 0 (the error system is then exponentially stable).
    pub fn validate(&self) -> Result<(), ParamError> {
        const KP: [&str; 3] = ["kp[0]", "kp[1]", "kp[2]"]; // x, y, θ: the file's array index
        const KV: [&str; 3] = ["kv[0]", "kv[1]", "kv[2]"]; // x, y, θ: the file's array index
        for i in 0..3 {
            check(KP[i], self.kp[i].as_f64(), "1/s^2", Domain::Positive)?;
            check(KV[i], self.kv[i].as_f64(), "1/s", Domain::Positive)?;
        }
        Ok(())
    }
}

/// Which form of the feedforward the controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize), serde(rename_all = "kebab-case"))]
pub enum FeedforwardForm {
    /// The exact world-frame model, with the term `G ω (V_y, −V_x, 0)ᵀ` (MODEL.md E5).
    #[default]
    Exact,
    /// Eq. (18) as printed, which drops that term: a steady error when the robot turns.
    AsPrinted,
}

/// One control update's output, with its parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<T: Real, const N: usize> {
    /// Voltages to apply, after the limit, V.
    pub u: SVector<T, N>,
    /// The voltages before the limit, V.
    pub u_unlimited: SVector<T, N>,
    /// The feedforward part of `u_unlimited` (zero tracking error), V.
    pub u_feedforward: SVector<T, N>,
    /// The feedback part of `u_unlimited` (from `K_p e`, `K_v ė`), V.
    pub u_feedback: SVector<T, N>,
    /// Whether the limit changed `u`.
    pub saturated: bool,
    /// Tracking error `e = X − X_d` (world frame, heading wrapped), m, m, rad.
    pub error_world: Vector3<T>,
    /// Velocity error `ė = Ẋ − Ẋ_d` (world frame), m/s, m/s, rad/s.
    pub error_rate_world: Vector3<T>,
}

/// The tracking error `e = X − X_d` (heading wrapped to (−π, π]) and its rate
/// `ė = T(θ) V_R − Ẋ_d`, world frame, given `cos θ`, `sin θ` of the estimate's heading.
#[inline]
pub fn tracking_error<T: Real>(cos_theta: T, sin_theta: T, estimate: &Estimate<T>, reference: &Reference<T>) -> (Vector3<T>, Vector3<T>) {
    let mut e = estimate.pose_world - reference.pose_world;
    e.z = wrap_angle(e.z);
    let edot = rotate(cos_theta, sin_theta, &estimate.twist_body) - reference.velocity_world;
    (e, edot)
}

/// The computed-torque-like controller. It owns *its own* model of the robot, which need not
/// be the plant's.
#[derive(Debug, Clone, PartialEq)]
pub struct Ctlc<T: Real, const N: usize> {
    model: DynamicModel<T, N>,
    gains: CtlcGains<T>,
    limit: VoltageLimit<T>,
    form: FeedforwardForm,
    /// `P G`, `P E` and `m P[:, 0..2]` with `P = H'ᵀ (H' H'ᵀ)⁻¹`: the law's matrix products
    /// folded once, so an update is three small matrix-vector products.
    pg: SMatrix<T, N, 3>,
    pe: SMatrix<T, N, 3>,
    pm: SMatrix<T, N, 2>,
}

impl<T: Real, const N: usize> Ctlc<T, N> {
    /// A controller on `model` with `gains` and voltage `limit`, exact feedforward.
    pub fn new(model: DynamicModel<T, N>, gains: CtlcGains<T>, limit: VoltageLimit<T>) -> Result<Self, ParamError> {
        gains.validate()?;
        let p = model.allocation_matrix();
        let (pg, pe) = (p * model.g(), p * model.e());
        let pm = p.fixed_columns::<2>(0) * model.mass();
        Ok(Self { model, gains, limit, form: FeedforwardForm::Exact, pg, pe, pm })
    }

    /// The same controller with another feedforward form.
    pub fn with_form(mut self, form: FeedforwardForm) -> Self {
        self.form = form;
        self
    }

    /// The controller's model.
    pub fn model(&self) -> &DynamicModel<T, N> {
        &self.model
    }

    /// The gains.
    pub fn gains(&self) -> &CtlcGains<T> {
        &self.gains
    }

    /// The voltage limit.
    pub fn limit(&self) -> &VoltageLimit<T> {
        &self.limit
    }

    /// The feedforward form.
    pub fn form(&self) -> FeedforwardForm {
        self.form
    }

    /// One control update: the voltages for `estimate` to follow `reference`.
    ///
    /// Stateless: the CTLC has no integrator, so it needs no time step.
    #[inline]
    pub fn update(&self, estimate: &Estimate<T>, reference: &Reference<T>) -> Command<T, N> {
        let (s, c) = estimate.pose_world.z.sincos();
        self.update_with_heading(c, s, estimate, reference)
    }

    /// [`Ctlc::update`] with `cos θ`, `sin θ` of the estimate's heading given, for callers that
    /// already have them.
    #[inline(always)]
    pub fn update_with_heading(&self, cos_theta: T, sin_theta: T, estimate: &Estimate<T>, reference: &Reference<T>) -> Command<T, N> {
        let v = &estimate.twist_body;
        let (e, edot) = tracking_error(cos_theta, sin_theta, estimate, reference);
        let fb_world = -(self.gains.kv.component_mul(&edot) + self.gains.kp.component_mul(&e));
        // T⁻¹ is the rotation by −θ
        let mut acc_ff = rotate(cos_theta, -sin_theta, &reference.accel_world);
        let acc_fb = rotate(cos_theta, -sin_theta, &fb_world);
        let (wvy, wvx) = (v.z * v.y, v.z * v.x);
        if self.form == FeedforwardForm::Exact {
            // V̇_R = T⁻¹ Ẍ + ω (V_y, −V_x, 0)ᵀ (E5)
            acc_ff.x += wvy;
            acc_ff.y -= wvx;
        }
        // U = P (G a + E V + m ω (−V_y, V_x, 0)ᵀ), split into feedforward and feedback
        let u_feedforward = self.pg * acc_ff + self.pe * v + self.pm * Vector2::new(-wvy, wvx);
        let u_feedback = self.pg * acc_fb;
        let u_unlimited = u_feedforward + u_feedback;
        let mut u = u_unlimited;
        let saturated = self.limit.apply(&mut u);
        Command { u, u_unlimited, u_feedforward, u_feedback, saturated, error_world: e, error_rate_world: edot }
    }

    /// The voltages needed to follow `reference` exactly (zero error): the feedforward at the
    /// reference state, before the limit. What a supply must give for the motion to be
    /// followable at all.
    pub fn required_voltages(&self, reference: &Reference<T>) -> SVector<T, N> {
        let (s, c) = reference.pose_world.z.sincos();
        let estimate = Estimate { pose_world: reference.pose_world, twist_body: rotate(c, -s, &reference.velocity_world) };
        self.update_with_heading(c, s, &estimate, reference).u_unlimited
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allocation::SaturationPolicy;
    use crate::geometry::WheelLayout;
    use crate::model::ModelVariant;
    use crate::params::RobotParams;

    fn ctlc(limit: VoltageLimit<f64>) -> Ctlc<f64, 4> {
        let lay = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        let model = DynamicModel::new(&RobotParams::paper(), &lay, ModelVariant::Consistent).unwrap();
        Ctlc::new(model, CtlcGains::paper(), limit).unwrap()
    }

    #[test]
    fn closed_loop_acceleration_obeys_eq_20_at_any_state() {
        // Plug the command into the model: the world-frame acceleration must be
        // Ẍ = Ẍ_d − K_v ė − K_p e, exactly, at an arbitrary (turning) state.
        let c = ctlc(VoltageLimit::unlimited());
        let est = Estimate { pose_world: Vector3::new(0.1, -0.4, 0.9), twist_body: Vector3::new(0.3, -0.2, 1.1) };
        let r = Reference {
            pose_world: Vector3::new(0.05, -0.5, 0.7),
            velocity_world: Vector3::new(0.2, 0.1, 0.8),
            accel_world: Vector3::new(-0.3, 0.25, 0.0),
        };
        let cmd = c.update(&est, &r);
        let vdot = c.model().body_acceleration(&est.twist_body, &cmd.u);
        // Ẍ = T (V̇ − ω (V_y, −V_x, 0))
        let v = est.twist_body;
        let th = est.pose_world.z;
        let xddot = crate::frames::body_to_world(th, &(vdot - Vector3::new(v.z * v.y, -v.z * v.x, 0.0)));
        let want = r.accel_world - (c.gains().kv.component_mul(&cmd.error_rate_world) + c.gains().kp.component_mul(&cmd.error_world));
        assert!((xddot - want).norm() < 1e-10, "{xddot} vs {want}");
        assert!((cmd.u_feedforward + cmd.u_feedback - cmd.u).norm() < 1e-12);
    }

    #[test]
    fn heading_error_is_wrapped() {
        let c = ctlc(VoltageLimit::unlimited());
        let est = Estimate { pose_world: Vector3::new(0.0, 0.0, 3.1), twist_body: Vector3::zeros() };
        let r = Reference { pose_world: Vector3::new(0.0, 0.0, -3.1), velocity_world: Vector3::zeros(), accel_world: Vector3::zeros() };
        let cmd = c.update(&est, &r);
        let want = 6.2 - 2.0 * core::f64::consts::PI;
        assert!((cmd.error_world.z - want).abs() < 1e-12, "{}", cmd.error_world.z);
    }

    #[test]
    fn limit_is_applied_and_reported() {
        let c = ctlc(VoltageLimit::new(24.0, SaturationPolicy::Scale).unwrap());
        let est = Estimate { pose_world: Vector3::new(5.0, 0.0, 0.0), twist_body: Vector3::zeros() };
        let r = Reference { pose_world: Vector3::zeros(), velocity_world: Vector3::zeros(), accel_world: Vector3::zeros() };
        let cmd = c.update(&est, &r);
        assert!(cmd.saturated);
        assert!((cmd.u.amax() - 24.0).abs() < 1e-12);
        assert!(cmd.u_unlimited.amax() > 24.0);
    }

    #[test]
    fn required_voltage_at_1_5_m_s_is_25_8_v_under_consistent() {
        let c = ctlc(VoltageLimit::unlimited());
        let r = Reference { pose_world: Vector3::zeros(), velocity_world: Vector3::new(1.5, 0.0, 0.0), accel_world: Vector3::zeros() };
        assert!((c.required_voltages(&r).amax() - 25.8).abs() < 0.05);
    }

    #[test]
    fn bad_gains_are_rejected() {
        let lay = WheelLayout::<f64, 4>::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        let model = DynamicModel::new(&RobotParams::paper(), &lay, ModelVariant::NoSlip).unwrap();
        let mut g = CtlcGains::paper();
        g.kv.y = 0.0;
        assert_eq!(Ctlc::new(model, g, VoltageLimit::unlimited()).unwrap_err().field, "kv[1]");
    }
}

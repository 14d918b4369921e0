//! Plants: the simulated robot. A plant only computes derivatives; its state is passed in.

use nalgebra::{SVector, Vector3, Vector6};
use omnitrack_core::{DynamicModel, body_to_world};

use crate::integrate::OdeState;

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
        Vector6::new(
            pose_world.x,
            pose_world.y,
            pose_world.z,
            twist_body.x,
            twist_body.y,
            twist_body.z,
        )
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

    #[inline]
    fn pose_world(&self, s: &Vector6<f64>) -> Vector3<f64> {
        Vector3::new(s[0], s[1], s[2])
    }

    #[inline]
    fn twist_body(&self, s: &Vector6<f64>) -> Vector3<f64> {
        Vector3::new(s[3], s[4], s[5])
    }
}

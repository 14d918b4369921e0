//! The integrators a run chooses from ([`Integrator`]) and the ones that need a [`Plant`]'s
//! stiffness: a semi-implicit Euler and Verwer's Rosenbrock-W ROS2 for the plant's stiff
//! diagonal. Classical RK4, Dormand–Prince 5(4) and the adaptive driver know nothing of
//! plants and live in [`crate::ode`], with the state type they work on. docs/INTEGRATORS.md
//! compares them on the slipping plant.

use nalgebra::SVector;

use crate::ode::OdeState;
use crate::plant::Plant;

/// One step of [`Integrator::SemiImplicitEuler`] on `plant`: explicit Euler, with the stiff
/// components ([`Plant::derivatives_and_stiffness`]) linearly implicit,
/// `Δx_i = h f_i / (1 − h ∂f_i/∂x_i)`. Without stiff components, explicit Euler.
pub fn semi_implicit_euler_step<const N: usize, P: Plant<N> + ?Sized>(
    plant: &P,
    t: f64,
    x: &P::State,
    u: &SVector<f64, N>,
    h: f64,
) -> P::State {
    let (d, stiff) = plant.derivatives_and_stiffness(t, x, u);
    match stiff {
        None => *x + d * h,
        Some(j) => *x + d.zip_map(&j, |di, ji| h * di / (1.0 - h * ji)),
    }
}

/// Verwer's ROS2 ([`Integrator::RosenbrockW2`]) on `plant` with `W = I − γ h J`, the plant's
/// stiff Jacobian ([`Plant::w_solve`], [`Plant::derivatives_and_stiffness`]; none stiff: Heun's method): the second-order step
/// and its embedded first-order solution `x + h k1`, for step control.
pub fn rosenbrock_w2_pair<const N: usize, P: Plant<N> + ?Sized>(
    plant: &P,
    t: f64,
    x: &P::State,
    u: &SVector<f64, N>,
    h: f64,
) -> (P::State, P::State) {
    const GAMMA: f64 = 1.0 + core::f64::consts::FRAC_1_SQRT_2;
    let (f1, stiff) = plant.derivatives_and_stiffness(t, x, u);
    let w_inv = |v: P::State| match &stiff {
        None => v,
        Some(j) => plant.w_solve(t, x, u, j, GAMMA * h, &v),
    };
    let k1 = w_inv(f1);
    let f2 = plant.derivatives(t + h, &(*x + k1 * h), u);
    let k2 = w_inv(f2 + k1 * (-2.0));
    (*x + k1 * (1.5 * h) + k2 * (0.5 * h), *x + k1 * h)
}

/// The second-order step of [`rosenbrock_w2_pair`].
pub fn rosenbrock_w2_step<const N: usize, P: Plant<N> + ?Sized>(plant: &P, t: f64, x: &P::State, u: &SVector<f64, N>, h: f64) -> P::State {
    rosenbrock_w2_pair(plant, t, x, u, h).0
}

/// How the plant is integrated between control samples.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Integrator {
    /// Classical 4th-order Runge–Kutta, fixed step.
    #[default]
    Rk4,
    /// First order: the wheel spins linearly implicit (their stiff slip dynamics), the rest
    /// explicit Euler. Stable at any step; accurate only at small ones.
    SemiImplicitEuler,
    /// Verwer's two-stage Rosenbrock-W method ROS2 (γ = 1 + 1/√2), second order whatever the
    /// Jacobian approximation W uses; here W holds only the plant's stiff diagonal (wheel
    /// spins, currents), so a step costs two evaluations and no matrix solve. L-stable in
    /// the stiff directions.
    RosenbrockW2,
    /// [`Integrator::RosenbrockW2`] with step control: the difference between the second-order
    /// solution and the embedded first-order one (`x + h k1`) is kept within relative
    /// tolerance `rtol` (absolute `rtol` · 1e-3), restarted at every control period.
    RosenbrockW2Adaptive {
        /// Relative tolerance, (0, 1).
        rtol: f64,
    },
    /// Dormand–Prince 5(4) with step control to relative tolerance `rtol` (absolute
    /// tolerance `rtol` · 1e-3 in the state's units), restarted at every control period.
    DormandPrince45 {
        /// Relative tolerance, (0, 1).
        rtol: f64,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_stiff_components_the_stiff_methods_are_euler_and_heun() {
        use crate::plant::ModelPlant;
        use omnitrack_core::{DynamicModel, ModelVariant, RobotParams, WheelLayout};
        let lay = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        let plant = ModelPlant::new(DynamicModel::new(&RobotParams::paper(), &lay, ModelVariant::Consistent).unwrap());
        let x = nalgebra::Vector6::new(0.3, -0.2, 1.0, 0.5, -0.4, 3.0);
        let u = SVector::<f64, 4>::new(10.0, -3.0, 7.0, 20.0);
        let h = 1e-3;
        let f = |s: &nalgebra::Vector6<f64>| plant.derivatives(0.0, s, &u);
        assert_eq!(semi_implicit_euler_step(&plant, 0.0, &x, &u, h), x + f(&x) * h);
        let k1 = f(&x);
        let heun = x + (k1 + f(&(x + k1 * h))) * (0.5 * h);
        assert!((rosenbrock_w2_step(&plant, 0.0, &x, &u, h) - heun).amax() < 1e-15);
    }
}

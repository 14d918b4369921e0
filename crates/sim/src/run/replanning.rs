//! A controller that replans its move in the loop: the scenario's controller fed the
//! reference of an [`omnitrack_core::plan::Replanner`] (the plan made afresh from the estimate
//! whenever the robot is off it) instead of the scenario's fixed trajectory.

use nalgebra::SVector;
use omnitrack_core::plan::Replanner;
use omnitrack_core::plan::online::world_state;
use omnitrack_core::{Command, Estimate, Reference};

use crate::run::controller::Controller;
use crate::run::planned::{self, Planned};
use crate::run::scenario::{RobotSpec, ScenarioError};

/// `inner` driven along a replanned move.
pub struct Replanning<const N: usize> {
    inner: Box<dyn Controller<N> + Send>,
    replanner: Replanner<f64, N>,
}

impl<const N: usize> Replanning<N> {
    /// `inner` on `plan`'s move (a point-to-point one with `online` settings) for `robot`.
    pub fn new(inner: Box<dyn Controller<N> + Send>, robot: &RobotSpec, plan: &Planned) -> Result<Option<Self>, ScenarioError> {
        let Some(online) = &plan.online else { return Ok(None) };
        let set = planned::feasible_set::<N>(robot, plan.limits)?;
        let replanner =
            Replanner::new(set, &online.start, online.goal, online.tolerance, 0.0).map_err(|e| ScenarioError::Plan(e.to_string()))?;
        Ok(Some(Self { inner, replanner }))
    }
}

impl<const N: usize> Controller<N> for Replanning<N> {
    fn command(&mut self, t_s: f64, estimate: &Estimate<f64>, _reference: &Reference<f64>) -> Command<f64, N> {
        let r = self.replanner.reference(t_s, &world_state(&estimate.pose_world, &estimate.twist_body));
        self.inner.command(t_s, estimate, &r)
    }
    fn voltage_limit_v(&self) -> f64 {
        self.inner.voltage_limit_v()
    }
    fn measure_wheels(&mut self, w: &SVector<f64, N>) {
        self.inner.measure_wheels(w)
    }
    fn required_voltages(&self, reference: &Reference<f64>) -> Option<SVector<f64, N>> {
        self.inner.required_voltages(reference)
    }
    fn model_name(&self) -> &'static str {
        self.inner.model_name()
    }
    fn is_stateful(&self) -> bool {
        true
    }
    fn replans(&self) -> Option<usize> {
        Some(self.replanner.replans())
    }
    fn restart(&mut self) {
        // the replanner replans from wherever the estimate now is at its next period
        self.inner.restart()
    }
}

//! A controller that replans its move in the loop: the scenario's controller fed the
//! reference of an [`omnitrack_core::plan::Replanner`] (the plan made afresh from the estimate
//! whenever the robot is off it), or of an [`omnitrack_core::plan::Interceptor`] (a moving goal
//! seen at its stream's rate, planned to at each sighting), instead of the scenario's fixed
//! trajectory.

use nalgebra::SVector;
use omnitrack_core::plan::online::world_state;
use omnitrack_core::plan::{Interceptor, Replanner, Sighting};
use omnitrack_core::{Command, Estimate, Reference};

use crate::motion::planned::{self, Moving, Planned};
use crate::run::controller::Controller;
use crate::spec::error::ScenarioError;
use crate::spec::robot::RobotSpec;

/// `inner` driven along a replanned move.
pub struct Replanning<const N: usize> {
    inner: Box<dyn Controller<N> + Send>,
    plan: Plan<N>,
    followed: Option<Reference<f64>>,
}

enum Plan<const N: usize> {
    /// A fixed goal, replanned when the robot is off the plan.
    Fixed(Box<Replanner<f64, N>>),
    /// A moving goal, seen every `1 / moving.sightings_hz` from the start.
    Moving { interceptor: Box<Interceptor<f64, N>>, moving: Moving, sightings: u64 },
}

impl<const N: usize> Replanning<N> {
    /// `inner` on `plan`'s move (a point-to-point one with `online` settings) for `robot`.
    pub fn new(inner: Box<dyn Controller<N> + Send>, robot: &RobotSpec, plan: &Planned) -> Result<Option<Self>, ScenarioError> {
        let Some(online) = &plan.online else { return Ok(None) };
        let set = planned::feasible_set::<N>(robot, plan.limits)?;
        let err = |e: omnitrack_core::PlanError| ScenarioError::Plan(e.to_string());
        let plan = match online.moving {
            None => Plan::Fixed(Box::new(Replanner::new(set, &online.start, online.goal, online.tolerance, 0.0).map_err(err)?)),
            Some(m) if !m.replan => return Ok(None),
            Some(moving) => {
                // the scenario's trajectory is the first plan: not made twice
                let seen = Sighting::of(&moving.goal, 0.0);
                let heading = moving.goal.heading_rad;
                let interceptor = match &plan.motion {
                    planned::Motion::PointToPoint(first) => Interceptor::following(set, **first, seen, heading, online.tolerance),
                    _ => Interceptor::new(set, &online.start, seen, heading, online.tolerance).map_err(err)?,
                };
                Plan::Moving { interceptor: Box::new(interceptor), moving, sightings: 1 }
            }
        };
        Ok(Some(Self { inner, plan, followed: None }))
    }
}

impl<const N: usize> Controller<N> for Replanning<N> {
    fn command(&mut self, t_s: f64, estimate: &Estimate<f64>, _reference: &Reference<f64>) -> Command<f64, N> {
        let measured = world_state(&estimate.pose_world, &estimate.twist_body);
        let r = match &mut self.plan {
            Plan::Fixed(r) => r.reference(t_s, &measured),
            Plan::Moving { interceptor, moving, sightings } => {
                // the k-th sighting at k / rate (counted, so no period is skipped or doubled)
                let due = *sightings as f64 / moving.sightings_hz;
                let seen = (t_s >= due - 1e-9).then(|| {
                    *sightings = (t_s * moving.sightings_hz + 1e-9).floor() as u64 + 1;
                    Sighting::of(&moving.goal, t_s)
                });
                interceptor.reference(t_s, &measured, seen)
            }
        };
        self.followed = Some(r);
        self.inner.command(t_s, estimate, &r)
    }
    fn followed(&self) -> Option<Reference<f64>> {
        self.followed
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
        Some(match &self.plan {
            Plan::Fixed(r) => r.replans(),
            Plan::Moving { interceptor, .. } => interceptor.replans(),
        })
    }
    fn restart(&mut self) {
        // the replanner replans from wherever the estimate now is at its next period
        self.inner.restart()
    }
}

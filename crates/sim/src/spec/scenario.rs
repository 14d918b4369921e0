//! A scenario: a robot, a controller with its own model, a plant, a trajectory, a start and a
//! duration: what a run is asked to do. Its parts are their modules' (the controller
//! [`crate::spec::controller`]'s, the plant [`crate::spec::plant`]'s, the trajectory
//! [`crate::spec::trajectory`]'s, the feedback [`crate::sensing::spec`]'s, the robot
//! [`crate::spec::robot`]'s); building and running one, and what a run gives back
//! (`RunResult`), are [`crate::run::runner`]'s (where the number of wheels, a runtime value in
//! a config file, becomes the const generic `N` of the core); the errors are
//! [`crate::spec::error`]'s, the shipped scenarios [`crate::spec::presets`]'.

use nalgebra::Vector3;

use crate::run::closed_loop::ControlTiming;
use crate::sensing::feedback::Sensed;
use crate::sensing::spec::FeedbackSpec;
use crate::spec::controller::ControllerSpec;
use crate::spec::error::{ScenarioError, SpecError};
use crate::spec::plant::PlantSpec;
use crate::spec::robot::RobotSpec;
use crate::spec::trajectory::TrajectorySpec;

/// What to do when the commanded motion needs more voltage than the supply gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SupplyCheck {
    /// Refuse to run, saying what cannot be followed.
    #[default]
    Error,
    /// Run, with a warning in the result.
    Warn,
    /// Do not check.
    Off,
}

/// Everything a run needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// One line saying what it shows.
    pub description: String,
    /// The plant's robot.
    pub robot: RobotSpec,
    /// The plant.
    pub plant: PlantSpec,
    /// The controller.
    pub controller: ControllerSpec,
    /// The desired motion.
    pub trajectory: TrajectorySpec,
    /// Start pose, world frame (x m, y m, θ rad).
    pub initial_pose_world: Vector3<f64>,
    /// Start twist, body frame (V_x m/s, V_y m/s, ω rad/s).
    pub initial_twist_body: Vector3<f64>,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Sampled or continuous control, and the integrator step.
    pub timing: ControlTiming,
    /// The supply check before the run.
    pub supply_check: SupplyCheck,
    /// What the controller is shown: truth, odometry or the fused estimate.
    pub feedback: FeedbackSpec,
}

impl Scenario {
    /// The sensed feedback (odometry or fused) of this scenario, for the loop and the bridge.
    pub fn sensed<const N: usize>(&self) -> Result<Sensed<N>, ScenarioError> {
        let (compensate, threshold) = match &self.feedback {
            FeedbackSpec::Truth => return Err(ScenarioError::TruthHasNoSensors),
            FeedbackSpec::Odometry { compensate_slip, slip_threshold_m_s, .. }
            | FeedbackSpec::Fused { compensate_slip, slip_threshold_m_s, .. } => (*compensate_slip, *slip_threshold_m_s),
        };
        let _ = threshold;
        let p = &self.robot.params;
        let layout = self.robot.layout::<N>()?;
        let sensed = Sensed::new(&self.feedback, layout, p.wheel_radius, p.gear_ratio, self.initial_pose_world)?;
        if !compensate {
            return Ok(sensed);
        }
        // the estimator's belief about the floor: the controller's robot, else the plant's
        let r = self.controller.own_robot().unwrap_or(&self.robot);
        let c = r.contact.ok_or(ScenarioError::NoContactForCompensation)?;
        let comp = omnitrack_core::SlipCompensation::new(
            &r.params,
            &r.layout::<N>()?,
            c.contact.floor_mu,
            c.contact.slip_speed_m_s,
            c.contact.slip_law,
            c.contact.gravity_m_s2,
        )
        .ok_or(ScenarioError::Slip(crate::plant::slipping::SlipPlantError::CannotStand))?;
        Ok(sensed.with_slip_compensation(comp))
    }
}

/// A scenario's `[initial]` table: where the robot starts (world pose x, y m, θ rad) and how
/// it moves (body twist V_x, V_y m/s, ω rad/s), at rest at the origin by default.
#[derive(Debug, Clone, Copy, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialTable {
    #[serde(default, deserialize_with = "crate::de::array")]
    pose: [f64; 3],
    #[serde(default, deserialize_with = "crate::de::array")]
    twist_body: [f64; 3],
}

impl InitialTable {
    /// The start (pose, body twist), refused off a floor plan on Earth or faster than robots
    /// move: 100 km, 100 m/s, 1000 rad/s.
    pub fn start(&self) -> Result<(Vector3<f64>, Vector3<f64>), SpecError> {
        use omnitrack_core::error::{Domain, check};
        const POSE: [(&str, &str, f64); 3] = [("pose[0]", "m", 1e5), ("pose[1]", "m", 1e5), ("pose[2]", "rad", 1e4)];
        const TWIST: [(&str, &str, f64); 3] =
            [("twist_body[0]", "m/s", 100.0), ("twist_body[1]", "m/s", 100.0), ("twist_body[2]", "rad/s", 1e3)];
        for (v, (k, unit, max)) in self.pose.iter().zip(POSE).chain(self.twist_body.iter().zip(TWIST)) {
            check(k, *v, unit, Domain::Closed { min: -max, max }).map_err(|e| SpecError::in_table("initial", e, unit))?;
        }
        Ok((Vector3::from(self.pose), Vector3::from(self.twist_body)))
    }
}

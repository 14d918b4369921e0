//! A scenario: a robot, a controller with its own model, a plant, a trajectory, a start and a
//! duration: what a run is asked to do. Building and running one, and what a run gives back
//! (`RunResult`), are [`crate::run::runner`]'s (where the number of wheels, a runtime value in
//! a config file, becomes the const generic `N` of the core); the robot is
//! [`crate::spec::robot`]'s, the errors [`crate::spec::error`]'s, the shipped scenarios
//! [`crate::spec::presets`]'.
//!
//! Scenarios are plain data here; reading them from files is the front end's business.

use nalgebra::Vector3;
use omnitrack_core::slip_aware::SlipAwareError;
use omnitrack_core::{
    Circle, Ctlc, CtlcGains, FeedforwardForm, ModelVariant, Reference, SlipAware, SlipAwareGains, StraightLine, TractionModel, Trajectory,
    VoltageLimit,
};

use crate::plant::slipping::SlipParams;
use crate::plant::terrain::Terrain;
use crate::run::closed_loop::ControlTiming;
use crate::run::controller::{Controller, OpenLoop, SlipAwareLoop, VoltageSegment};
use crate::sensing::feedback::{FeedbackSpec, Sensed};
use crate::spec::error::ScenarioError;
use crate::spec::robot::RobotSpec;

/// A desired motion a scenario can name.
#[derive(Debug, Clone, PartialEq)]
pub enum TrajectorySpec {
    /// The circle of eq. (21).
    Circle(Circle<f64>),
    /// A straight line with a smooth ramp-up.
    Line(StraightLine<f64>),
    /// A move or a path planned within the robot's limits ([`crate::motion::planned`]).
    Planned(crate::motion::planned::Planned),
    /// Commanded twists: a schedule, or commands from outside (`omnitrack ros2`)
    /// ([`crate::motion::commanded`]).
    Commanded(Box<crate::motion::commanded::Commanded>),
}

impl Trajectory<f64> for TrajectorySpec {
    #[inline]
    fn sample(&self, t: f64) -> Reference<f64> {
        match self {
            TrajectorySpec::Circle(c) => c.sample(t),
            TrajectorySpec::Line(l) => l.sample(t),
            TrajectorySpec::Planned(p) => p.sample(t),
            TrajectorySpec::Commanded(c) => c.sample(t),
        }
    }

    #[inline]
    fn advance(&mut self, t: f64, estimate: &omnitrack_core::Estimate<f64>) {
        if let TrajectorySpec::Commanded(c) = self {
            c.advance(t, estimate);
        }
    }
}

impl TrajectorySpec {
    /// For a circle or a line the supply cannot follow: the same path, time-scaled within
    /// `limit_v` with 15 % kept for feedback, as the `[trajectory]` table that plans it and the time
    /// it takes; `None` for other trajectories or when even that cannot be planned.
    pub fn time_scaled_proposal(&self, robot: &RobotSpec, duration_s: f64, limit_v: f64) -> Option<String> {
        use crate::motion::planned::{PathShape, PathTiming, PlanLimits, path};
        use omnitrack_core::HeadingMode;
        use omnitrack_core::plan::Heading;
        if !limit_v.is_finite() {
            return None;
        }
        let limits = PlanLimits { voltage_limit_v: limit_v, margin: 0.15 };
        let (shape, heading, timing, table) = match self {
            TrajectorySpec::Circle(c) => {
                let (center_m, radius_m, rate, mode) = c.parts();
                let turns = rate * duration_s / core::f64::consts::TAU;
                let (heading, h) = match mode {
                    HeadingMode::Fixed(h) => (Heading::Fixed(h), format!("heading = \"fixed\", heading_rad = {h}")),
                    HeadingMode::AlongPath => (Heading::AlongPath(0.0), "heading = \"along-path\"".to_string()),
                };
                let table = format!(
                    "kind = \"path\", shape = \"circle\", center_m = [{}, {}], radius_m = {radius_m}, turns = {turns:.4}, {h}, timing = \"fastest\", margin = 0.15",
                    center_m[0], center_m[1]
                );
                (PathShape::Circle { center_m, radius_m, turns }, heading, PathTiming::Fastest, table)
            }
            TrajectorySpec::Line(l) => {
                let (a, b) = (l.sample(0.0).pose_world, l.sample(duration_s).pose_world);
                let v = l.speed_m_s();
                let table = format!(
                    "kind = \"path\", shape = \"line\", from_m = [{:.4}, {:.4}], to_m = [{:.4}, {:.4}], heading_rad = {}, timing = \"speed\", speed_m_s = {v}, margin = 0.15",
                    a.x, a.y, b.x, b.y, a.z
                );
                (PathShape::Line { from_m: [a.x, a.y], to_m: [b.x, b.y] }, Heading::Fixed(a.z), PathTiming::Speed(v), table)
            }
            TrajectorySpec::Planned(_) | TrajectorySpec::Commanded(_) => return None,
        };
        let plan = path(robot, &shape, heading, timing, limits).ok()?;
        Some(format!("the same path time-scaled within {limit_v} V takes {:.3} s: [trajectory] {table}", plan.duration_s()))
    }
}

/// The control law of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum ControlLaw {
    /// The CTLC on its own model of the robot: the plant's robot, or `robot` if given
    /// (model mismatch).
    Ctlc {
        /// The model variant the controller is built on.
        variant: ModelVariant,
        /// PD gains.
        gains: CtlcGains<f64>,
        /// Exact or as-printed feedforward.
        form: FeedforwardForm,
        /// The controller's own robot, if it differs from the plant's.
        robot: Option<Box<RobotSpec>>,
    },
    /// The slip-aware controller (`omnitrack_core::slip_aware`) on its own model of the robot.
    SlipAware {
        /// The model variant its feedforward is built on.
        variant: ModelVariant,
        /// Gains, observer bandwidth, adaptation memory.
        gains: SlipAwareGains<f64>,
        /// What it believes of the floor; `None`: minimum-norm allocation, no slip handling.
        traction: Option<TractionModel<f64>>,
        /// The controller's own robot, if it differs from the plant's.
        robot: Option<Box<RobotSpec>>,
    },
    /// Another program speaking the bridge's line protocol ([`crate::bridge::external`]).
    External(crate::bridge::external::ExternalSpec),
    /// Voltages as a function of time: steps and ramps, for experiments on the robot itself.
    OpenLoop {
        /// The schedule (one voltage per wheel in each segment).
        segments: Vec<SegmentSpec>,
    },
}

/// One segment of an open-loop schedule, wheel count known at run time (see
/// [`crate::VoltageSegment`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentSpec {
    /// When the change starts, s.
    pub at_s: f64,
    /// The voltages it goes to, one per wheel, V.
    pub u_v: Vec<f64>,
    /// How long the change takes, s.
    pub ramp_s: f64,
}

/// The controller of a scenario: a law and the supply's voltage limit.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSpec {
    /// The law.
    pub law: ControlLaw,
    /// Voltage limit and saturation policy.
    pub limit: VoltageLimit<f64>,
}

impl ControllerSpec {
    /// A short description for reports: `CTLC on the consistent model` or `open loop`.
    pub fn label(&self) -> String {
        match &self.law {
            ControlLaw::Ctlc { variant, form, .. } => match form {
                FeedforwardForm::Exact => format!("CTLC on the {variant} model"),
                FeedforwardForm::AsPrinted => format!("CTLC on the {variant} model, eq. (18) as printed"),
            },
            ControlLaw::SlipAware { variant, .. } => format!("slip-aware controller on the {variant} model"),
            ControlLaw::OpenLoop { .. } => "open-loop voltage schedule".into(),
            ControlLaw::External(e) => format!("external program `{}`", e.command.join(" ")),
        }
    }

    /// The controller's own robot, if it has one apart from the plant's.
    pub fn own_robot(&self) -> Option<&RobotSpec> {
        match &self.law {
            ControlLaw::Ctlc { robot, .. } | ControlLaw::SlipAware { robot, .. } => robot.as_deref(),
            ControlLaw::OpenLoop { .. } | ControlLaw::External(_) => None,
        }
    }

    /// The controller for a robot with `N` wheels: `plant_robot` unless it has its own. Every
    /// consumer (the scenario's loop, the supply check, the bridges) goes through this; a new
    /// control law is one arm here.
    pub fn build<const N: usize>(&self, plant_robot: &RobotSpec) -> Result<Box<dyn Controller<N> + Send>, ScenarioError> {
        let r = self.own_robot().unwrap_or(plant_robot);
        Ok(match &self.law {
            ControlLaw::Ctlc { variant, gains, form, .. } => {
                Box::new(Ctlc::new(r.model::<N>(*variant)?, *gains, self.limit)?.with_form(*form))
            }
            ControlLaw::SlipAware { variant, gains, traction, .. } => Box::new(SlipAwareLoop::new(
                SlipAware::new(&r.params, &r.layout::<N>()?, *variant, *gains, self.limit, *traction).map_err(|e| match e {
                    SlipAwareError::Param(p) => ScenarioError::Param(p),
                    SlipAwareError::Model(m) => ScenarioError::Model(m),
                    SlipAwareError::CannotStand => ScenarioError::Slip(crate::plant::slipping::SlipPlantError::CannotStand),
                })?,
            )),
            ControlLaw::External(e) => {
                Box::new(crate::bridge::external::External::<N>::start(e, self.limit.max_abs_v(), e.gyro).map_err(ScenarioError::External)?)
            }
            ControlLaw::OpenLoop { segments } => {
                let mut segs = Vec::with_capacity(segments.len());
                for (index, g) in segments.iter().enumerate() {
                    let u_v: [f64; N] =
                        g.u_v.as_slice().try_into().map_err(|_| ScenarioError::SegmentLength { index, given: g.u_v.len(), wheels: N })?;
                    segs.push(VoltageSegment { at_s: g.at_s, u_v, ramp_s: g.ramp_s });
                }
                Box::new(OpenLoop::new(segs, self.limit)?)
            }
        })
    }
}

/// The simulated robot of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantSpec {
    /// The model plant: eq. (17) integrated exactly, under a model variant.
    Model {
        /// The variant.
        variant: ModelVariant,
    },
    /// The slipping plant (MODEL.md §7), on a floor with obstacles, patches and pushes.
    Slipping {
        /// Floor and contact parameters.
        slip: SlipParams,
        /// What is on the floor, and the pushes.
        terrain: Terrain,
    },
}

impl PlantSpec {
    /// A short description for reports.
    pub fn label(&self) -> String {
        match self {
            PlantSpec::Model { variant } => format!("model plant ({variant})"),
            PlantSpec::Slipping { slip, .. } => format!("slipping plant (floor mu = {}, v_s = {} m/s)", slip.floor_mu, slip.slip_speed_m_s),
        }
    }
}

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
        let comp =
            omnitrack_core::SlipCompensation::new(&r.params, &r.layout::<N>()?, c.floor_mu, c.slip_speed_m_s, c.slip_law, c.gravity_m_s2)
                .ok_or(ScenarioError::Slip(crate::plant::slipping::SlipPlantError::CannotStand))?;
        Ok(sensed.with_slip_compensation(comp))
    }
}

//! A scenario: a robot, a controller with its own model, a plant, a trajectory, a start and a
//! duration, wired together and run. This is where the number of wheels, a runtime value in a
//! config file, becomes the const generic `N` of the core.
//!
//! Scenarios are plain data here; reading them from files is the front end's business.

use nalgebra::Vector3;
use omnitrack_core::geometry::LayoutError;
use omnitrack_core::model::ModelError;
use omnitrack_core::slip_aware::SlipAwareError;
use omnitrack_core::{
    Circle, Ctlc, CtlcGains, DynamicModel, FeedforwardForm, ModelVariant, ParamError, Reference, RobotParams, SlipAware, SlipAwareGains,
    StraightLine, TractionModel, Trajectory, VoltageLimit, WheelLayout,
};

use crate::plant::slipping::SlipParams;
use crate::plant::terrain::Terrain;
use crate::run::closed_loop::{ControlTiming, SimError};
use crate::run::controller::{Controller, OpenLoop, SlipAwareLoop, VoltageSegment};
use crate::run::log::Log;
use crate::run::preflight::{Infeasible, PreflightReport};
use crate::run::summary::Summary;
use crate::sensing::feedback::{FeedbackSpec, Sensed};

/// The wheel counts a scenario may have.
pub const SUPPORTED_WHEEL_COUNTS: core::ops::RangeInclusive<usize> = 3..=8;

/// A robot: parameters and wheel geometry, with the number of wheels known only at run time.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    /// A name for reports.
    pub name: String,
    /// Physical parameters, SI.
    pub params: RobotParams<f64>,
    /// Wheel contact positions, body frame, m.
    pub wheel_positions_m: Vec<[f64; 2]>,
    /// Hub drive directions, body frame (any nonzero length).
    pub drive_directions: Vec<[f64; 2]>,
    /// Floor and contact parameters for the slipping plant, if the robot file gives them.
    pub contact: Option<SlipParams>,
}

impl From<LayoutError> for ScenarioError {
    // not a `#[from]` source: the message already says it, and a source would be printed twice
    fn from(e: LayoutError) -> Self {
        ScenarioError::Layout(e)
    }
}

impl RobotSpec {
    /// The paper's robot: 4 wheels at 45° + 90°(i−1), L = 0.2125 m.
    pub fn paper() -> Self {
        let lay = WheelLayout::<f64, 4>::symmetric(0.2125, core::f64::consts::FRAC_PI_4).expect("the paper's layout has rank 3");
        Self {
            name: "paper".into(),
            params: RobotParams::paper(),
            wheel_positions_m: lay.positions().iter().map(|p| [p.x, p.y]).collect(),
            drive_directions: lay.drive_directions().iter().map(|d| [d.x, d.y]).collect(),
            contact: Some(SlipParams::default()),
        }
    }

    /// Number of wheels.
    pub fn wheel_count(&self) -> usize {
        self.wheel_positions_m.len()
    }

    /// The wheel layout with `N` wheels (`N` must be [`RobotSpec::wheel_count`]).
    pub fn layout<const N: usize>(&self) -> Result<WheelLayout<f64, N>, ScenarioError> {
        let pos: [[f64; 2]; N] = self.wheel_positions_m.as_slice().try_into().map_err(|_| ScenarioError::WheelCount(self.wheel_count()))?;
        let dir: [[f64; 2]; N] = self.drive_directions.as_slice().try_into().map_err(|_| ScenarioError::WheelCount(self.wheel_count()))?;
        Ok(WheelLayout::new(pos, dir)?)
    }

    /// Whether the wheel layout can move the robot in x, y and rotation (any wheel count).
    pub fn check_layout(&self) -> Result<(), ScenarioError> {
        fn at<const N: usize>(r: &RobotSpec) -> Result<(), ScenarioError> {
            r.layout::<N>().map(|_| ())
        }
        crate::with_wheel_count!(self.wheel_count(), at(self), n => Err(ScenarioError::WheelCount(n)))
    }

    /// The dynamic model of this robot under `variant`.
    pub fn model<const N: usize>(&self, variant: ModelVariant) -> Result<DynamicModel<f64, N>, ScenarioError> {
        Ok(DynamicModel::new(&self.params, &self.layout::<N>()?, variant)?)
    }
}

/// A desired motion a scenario can name.
#[derive(Debug, Clone, PartialEq)]
pub enum TrajectorySpec {
    /// The circle of eq. (21).
    Circle(Circle<f64>),
    /// A straight line with a smooth ramp-up.
    Line(StraightLine<f64>),
    /// A move or a path planned within the robot's limits ([`crate::run::planned`]).
    Planned(crate::run::planned::Planned),
    /// Commanded twists: a schedule, or commands from outside (`omnitrack ros2`)
    /// ([`crate::run::commanded`]).
    Commanded(Box<crate::run::commanded::Commanded>),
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
    /// Another program speaking the bridge's line protocol ([`crate::run::external`]).
    External(crate::run::external::ExternalSpec),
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
                Box::new(crate::run::external::External::<N>::start(e, self.limit.max_abs_v(), e.gyro).map_err(ScenarioError::External)?)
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

/// Why a scenario could not be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// A value handed in at run time (from Python, say) outside what it may be.
    #[error("{0}")]
    BadInput(String),
    /// The external controller could not be started.
    #[error("{0}")]
    External(String),
    /// The wheel layout is unusable.
    #[error("wheels: {0}")]
    Layout(LayoutError),
    /// The model could not be built.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A parameter outside its domain.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The supply cannot give the motion.
    #[error(transparent)]
    Infeasible(#[from] Infeasible),
    /// The run itself failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// An unsupported number of wheels.
    #[error("{0} wheels: omnitrack runs robots with 3 to 8 wheels")]
    WheelCount(usize),
    /// The slipping plant could not be built.
    #[error(transparent)]
    Slip(#[from] crate::plant::slipping::SlipPlantError),
    /// A fixed explicit step too long for the slipping plant's wheels: the run would blow up
    /// or be garbage.
    #[error(
        "plant: {integrator} with a step of {step_s:e} s is unstable on this plant, whose fastest time constant is \
         about {tau_s:.2e} s (the slipping plant's wheel slip n^2 J0 v_s / (R^2 mu N), or its body against the traction \
         v_s / (mu g) for semi-implicit Euler; the model plant's 1/|eig(G^-1 E)|); \
         use at least {substeps} substeps (plant.substeps), or integrator = \"rosenbrock-w2\" (or \"dormand-prince\", \
         the slipping plant's default)"
    )]
    StepTooLong {
        /// The integrator's name.
        integrator: &'static str,
        /// Its step, s.
        step_s: f64,
        /// The wheel-slip time constant, s.
        tau_s: f64,
        /// Substeps per control period that would be stable.
        substeps: usize,
    },
    /// An open-loop segment with the wrong number of voltages.
    #[error("controller.segment[{index}]: {given} voltages given for {wheels} wheels")]
    SegmentLength {
        /// Segment index.
        index: usize,
        /// Voltages given.
        given: usize,
        /// Wheels.
        wheels: usize,
    },
    /// Sensors were asked of truth feedback.
    #[error("feedback: kind = \"truth\" has no sensors; set kind = \"odometry\" or \"fused\"")]
    TruthHasNoSensors,
    /// Slip compensation without a contact model.
    #[error("feedback.compensate_slip needs a [contact] table (floor_mu, slip_speed_m_s) in the robot file")]
    NoContactForCompensation,
    /// The robot went faster than its motors and the edges it can fall from allow: the obstacle
    /// model left the range it holds in (an edge met so fast the wheel would bounce).
    #[error(
        "the run stopped at t = {t_s:.3} s: the robot reached {speed_m_s:.2} m/s, more than the {bound_m_s:.2} m/s its motors \
         (no-load rim speed at the voltage limit), its start and the highest edge allow; the obstacle model (a wheel riding \
         the edge's rim, its height quasi-static) does not hold for an edge met this fast (it would take a bounce: the body's \
         vertical motion as a state). Lower the speed or the edge"
    )]
    ObstacleModel {
        /// When.
        t_s: f64,
        /// The speed reached, m/s.
        speed_m_s: f64,
        /// The most physics allows, m/s.
        bound_m_s: f64,
    },
    /// A point-to-point move could not be planned.
    #[error("trajectory: {0}")]
    Plan(String),
    /// The streamed log could not be written (the run was stopped there).
    #[error("writing the log: {0}")]
    LogWrite(String),
    /// The controller's robot has another number of wheels than the plant's.
    #[error("the controller's robot has {controller} wheels but the plant's has {plant}")]
    WheelCountMismatch {
        /// Plant wheels.
        plant: usize,
        /// Controller wheels.
        controller: usize,
    },
}

/// How to run.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Keep samples in [`RunResult::log`] (off for benchmarks).
    pub record_log: bool,
    /// Keep only every k-th sample (and the last) in that log; 0 or 1: every one. The
    /// summary always sees every sample.
    pub log_stride: usize,
    /// Every sample, as a CSV row with the log's columns, written here while the run goes:
    /// memory stays bounded however long the run.
    pub stream_csv: Option<&'a mut dyn std::io::Write>,
    /// What the sensors produced, as `measurements.csv` rows ([`crate::run::measurements`]),
    /// written here while the run goes; only for a scenario with sensors (`[feedback]`).
    pub measurements_csv: Option<&'a mut dyn std::io::Write>,
    /// Every sample as a [`crate::run::sink::Frame`], given here while the run goes (the ROS 2
    /// bag); an error it returns stops the run.
    pub frames: Option<&'a mut dyn crate::run::sink::FrameSink>,
    /// Called now and then with the fraction of simulated time done, [0, 1].
    pub progress: Option<&'a mut dyn FnMut(f64)>,
    /// Set (e.g. by a Ctrl-C handler) to stop the run at the next sample.
    pub cancel: Option<&'a std::sync::atomic::AtomicBool>,
    /// Supply checks already made (a batch's): a run whose check is there skips it.
    pub supply_cache: Option<&'a crate::run::runner::SupplyCache>,
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Every sample (empty unless asked for).
    pub log: Log,
    /// The tracking figures.
    pub summary: Summary,
    /// The supply check's finding (None when it was off).
    pub preflight: Option<PreflightReport>,
    /// Things the user should know (e.g. an infeasible motion run anyway).
    pub warnings: Vec<String>,
    /// Number of wheels.
    pub wheel_count: usize,
    /// The voltage limit, V (infinite when unlimited).
    pub voltage_limit_v: f64,
    /// How many times a controller that replans made its plan afresh (`None`: it does not).
    pub replans: Option<usize>,
    /// How the robot met a moving goal, for a move to one.
    pub intercept: Option<crate::run::summary::Intercept>,
}

impl Scenario {
    fn check_wheels(&self) -> Result<usize, ScenarioError> {
        let n = self.robot.wheel_count();
        if let Some(r) = self.controller.own_robot()
            && r.wheel_count() != n
        {
            return Err(ScenarioError::WheelCountMismatch { plant: n, controller: r.wheel_count() });
        }
        Ok(n)
    }

    /// Runs the scenario.
    pub fn run(&self, options: RunOptions<'_>) -> Result<RunResult, ScenarioError> {
        let n = self.check_wheels()?;
        crate::with_wheel_count!(n, run_n(self, options), n => Err(ScenarioError::WheelCount(n)))
    }

    /// Everything a run does before its first sample, without the run: the plant (with the
    /// step-stability check), the controller, the feedback. An error where the run would
    /// fail before it starts.
    pub fn set_up(&self) -> Result<(), ScenarioError> {
        let n = self.check_wheels()?;
        crate::with_wheel_count!(n, set_up_n(self), n => Err(ScenarioError::WheelCount(n)))
    }

    /// The largest voltage following the reference exactly needs under the controller's
    /// model, V (`None` for a controller without a model, an open loop).
    pub fn required_peak_voltage(&self) -> Result<Option<f64>, ScenarioError> {
        let n = self.check_wheels()?;
        crate::with_wheel_count!(n, peak_n(self), n => Err(ScenarioError::WheelCount(n)))
    }

    /// Runs the closed loop `repeat` times (built once, no log, no preflight) and returns the
    /// wall time of each run, seconds.
    pub fn time_runs(&self, repeat: usize) -> Result<Vec<f64>, ScenarioError> {
        let n = self.check_wheels()?;
        crate::with_wheel_count!(n, time_n(self, repeat), n => Err(ScenarioError::WheelCount(n)))
    }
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

pub use super::presets::{fig5, fig5_slip_aware, fig7, fig7_slip_aware, fig7_slip_aware_fused, slip_aware_fused_feedback, slip_aware_law};
pub use super::runner::InitialState;
use super::runner::{peak_n, run_n, set_up_n, time_n};

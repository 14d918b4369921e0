//! Why a scenario could not be set up or run: one error type for every part of a run, each
//! variant's message naming the field and what it may be.

use omnitrack_core::ParamError;
use omnitrack_core::geometry::LayoutError;
use omnitrack_core::model::ModelError;

use crate::run::closed_loop::SimError;
use crate::run::preflight::Infeasible;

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

impl From<LayoutError> for ScenarioError {
    // not a `#[from]` source: the message already says it, and a source would be printed twice
    fn from(e: LayoutError) -> Self {
        ScenarioError::Layout(e)
    }
}

/// A spec read from a file that cannot be used: a value out of its range, named by the key
/// a file writes (`controller.segment[2].at_s`), or a combination of keys that does not go.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// A value outside its range.
    #[error("{key} = {}: must be {} ({unit})", omnitrack_core::error::Short(error.value), error.domain)]
    Range {
        /// The key, dotted.
        key: String,
        /// The value and its range.
        error: ParamError,
        /// The unit and any rule, as a message says it (`"rad/s; at most 0.5 / period_s"`).
        unit: &'static str,
    },
    /// Keys that do not go together, or one missing.
    #[error("{0}")]
    Invalid(String),
}

impl SpecError {
    /// `error` for the key `key`.
    pub fn range(key: &str, error: ParamError, unit: &'static str) -> Self {
        SpecError::Range { key: key.to_string(), error, unit }
    }

    /// `error` for the key `table.field` (`field` the error's own).
    pub fn in_table(table: &str, error: ParamError, unit: &'static str) -> Self {
        SpecError::Range { key: format!("{table}.{}", error.field), error, unit }
    }

    /// What is wrong, in words.
    pub fn invalid(message: impl Into<String>) -> Self {
        SpecError::Invalid(message.into())
    }
}

//! # omnitrack-sim
//!
//! The simulated robot and the loop that runs a controller against it, by what things are:
//!
//! - [`plant`]: plants, which only compute derivatives (and their stiff diagonal); the model
//!   plant, [`plant::slipping`] (the slipping plant, MODEL.md §7), [`plant::contact`] (the floor
//!   and contact it is given) and [`plant::terrain`] (obstacles, floor patches, pushes).
//! - [`ode`]: the state an integrator steps and the integrators that need only derivatives
//!   (RK4, Dormand–Prince 5(4), an adaptive driver); [`integrate`]: the run's choice of
//!   integrator and the ones that use a plant's stiffness (semi-implicit Euler, ROS2).
//! - [`sensing`]: [`sensing::sensors`] (encoders, gyro, pose sensor) and [`sensing::feedback`]
//!   (truth, odometry, the fused estimate).
//! - [`spec`]: what a run is: [`spec::robot`], [`spec::scenario`] (plant, controller, feedback,
//!   trajectory, timing), [`spec::error`], [`spec::presets`] (the shipped scenarios),
//!   [`spec::experiment`] (the identification experiment for a robot).
//! - [`motion`]: the trajectories the simulator builds: [`motion::planned`],
//!   [`motion::replanning`], [`motion::commanded`].
//! - [`run`]: the loop: [`run::controller`] (the [`Controller`] trait every consumer takes),
//!   [`run::closed_loop`] (the sampled and the continuous loop), [`run::runner`] (a scenario
//!   built and run), [`run::preflight`] (the supply check), [`run::stepper`] (the plant stepped
//!   from outside).
//! - [`record`]: what a run records: [`record::log`], [`record::summary`],
//!   [`record::measurements`], [`record::sink`].
//! - [`study`]: studies over many runs: [`study::integrators`], [`study::robustness`].
//! - [`bridge`]: programs outside: the stdio protocol around the onboard loop, and
//!   [`bridge::external`] (a program as the controller).
//! - [`identify`]: the robot's parameters fitted from a run's measurements, and the floor's
//!   grip from a traction test.
//! - [`de`]: deserializing helpers the config types share (arrays of exactly N numbers).
//! - [`with_wheel_count!`]: the one place a runtime wheel count becomes the const generic.
//!
//! Everything here is `f64` and SI.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

/// Calls `$f::<N>(args…)` with the const generic `N` equal to the runtime wheel count `$n`, for
/// the supported counts 3 to 8 ([`spec::robot::SUPPORTED_WHEEL_COUNTS`]), and evaluates
/// `$fallback` with the count bound to `$other` for any other: the one place a count read from
/// a file becomes the core's const generic.
///
/// ```
/// fn wheels<const N: usize>(x: usize) -> Result<usize, String> { Ok(N * x) }
/// let r = omnitrack_sim::with_wheel_count!(4, wheels(10), n => Err(format!("{n} wheels")));
/// assert_eq!(r, Ok(40));
/// let r = omnitrack_sim::with_wheel_count!(9, wheels(10), n => Err(format!("{n} wheels")));
/// assert_eq!(r, Err("9 wheels".to_string()));
/// ```
#[macro_export]
macro_rules! with_wheel_count {
    ($n:expr, $f:ident ( $($arg:expr),* ), $other:ident => $fallback:expr) => {
        match $n {
            3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*),
            5 => $f::<5>($($arg),*),
            6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*),
            8 => $f::<8>($($arg),*),
            $other => $fallback,
        }
    };
}

pub mod bridge;
pub mod de;
pub mod identify;
pub mod integrate;
pub mod motion;
pub mod ode;
pub mod plant;
pub mod record;
pub mod run;
pub mod sensing;
pub mod spec;
pub mod study;

pub use integrate::Integrator;
pub use ode::{OdeState, rk4_step};
pub use plant::slipping::{SlipLaw, SlipParams, SlipPlant, SlipState};
pub use plant::terrain::{Obstacle, Patch, Push, Terrain};
pub use plant::{ModelPlant, Plant, WheelReport};
pub use record::log::{Log, LogRecorder};
pub use record::summary::{DisturbanceResponse, Summary, SummaryAccumulator, disturbance_response, first_obstacle_contact};
pub use run::closed_loop::{ControlTiming, Observer, Sample, SimError, SimOutcome, simulate};
pub use run::controller::{Controller, OpenLoop, SlipAwareLoop, VoltageSegment};
pub use run::preflight::{Infeasible, PreflightReport, check_supply};
pub use run::runner::{RunOptions, RunResult, SupplyCache};
pub use sensing::feedback::{Feedback, FeedbackInfo, Sensed, Truth};
pub use sensing::sensors::{EncoderConfig, GyroConfig, Measurements, PoseSensorConfig, Rng, SensorConfig, SensorSuite};
pub use sensing::spec::FeedbackSpec;
pub use spec::controller::{ControlLaw, ControllerSpec, SegmentSpec};
pub use spec::error::ScenarioError;
pub use spec::plant::PlantSpec;
pub use spec::robot::RobotSpec;
pub use spec::scenario::{Scenario, SupplyCheck};
pub use spec::trajectory::TrajectorySpec;

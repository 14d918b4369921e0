//! # omnitrack-sim
//!
//! The simulated robot and the loop that runs a controller against it, by what things are:
//!
//! - [`plant`]: plants, which only compute derivatives (and their stiff diagonal); the model
//!   plant, [`plant::slipping`] (the slipping plant, MODEL.md §7) and [`plant::terrain`]
//!   (obstacles, floor patches, pushes).
//! - [`integrate`]: every integrator, each on any plant.
//! - [`sensing`]: [`sensing::sensors`] (encoders, gyro, pose sensor) and [`sensing::feedback`]
//!   (truth, odometry, the fused estimate).
//! - [`run`]: [`run::controller`] (the [`Controller`] trait every consumer takes: the CTLC, the
//!   slip-aware controller, open-loop schedules), [`run::scenario`] (a run's specification,
//!   built into plant, controller and feedback), [`run::closed_loop`] (the sampled and the
//!   continuous loop), [`run::log`], [`run::summary`], [`run::preflight`] (the supply check),
//!   [`run::study`] and [`run::robustness`] (the studies), [`run::bridge`] (the stdio protocol).
//! - [`de`]: deserializing helpers the config types share (arrays of exactly N numbers).
//! - [`with_wheel_count!`]: the one place a runtime wheel count becomes the const generic.
//!
//! Everything here is `f64` and SI.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

/// Calls `$f::<N>(args…)` with the const generic `N` equal to the runtime wheel count `$n`, for
/// the supported counts 3 to 8 ([`run::scenario::SUPPORTED_WHEEL_COUNTS`]), and evaluates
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

pub mod de;
pub mod identify;
pub mod integrate;
pub mod plant;
pub mod run;
pub mod sensing;

pub use integrate::{Integrator, OdeState, rk4_step};
pub use plant::slipping::{SlipLaw, SlipParams, SlipPlant, SlipState};
pub use plant::terrain::{Obstacle, Patch, Push, Terrain};
pub use plant::{ModelPlant, Plant, WheelReport};
pub use run::SupplyCache;
pub use run::closed_loop::{ControlTiming, Observer, Sample, SimError, SimOutcome, simulate};
pub use run::controller::{Controller, OpenLoop, SlipAwareLoop, VoltageSegment};
pub use run::log::{Log, LogRecorder};
pub use run::preflight::{Infeasible, PreflightReport, check_supply};
pub use run::scenario::{
    ControlLaw, ControllerSpec, PlantSpec, RobotSpec, RunOptions, RunResult, Scenario, ScenarioError, SegmentSpec, SupplyCheck,
    TrajectorySpec,
};
pub use run::summary::{DisturbanceResponse, Summary, SummaryAccumulator, disturbance_response, first_obstacle_contact};
pub use sensing::feedback::{Feedback, FeedbackInfo, FeedbackSpec, Sensed, Truth};
pub use sensing::sensors::{EncoderConfig, GyroConfig, Measurements, PoseSensorConfig, Rng, SensorConfig, SensorSuite};

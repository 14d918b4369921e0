//! # omnitrack-sim
//!
//! The simulated robot and the loop that runs a controller against it:
//!
//! - [`plant`]: plants that only compute derivatives; their state lives outside them.
//! - [`integrate`]: fixed-step integrators.
//! - [`sim`]: the sampled control loop (state sampled, voltages held for one period) and the
//!   continuous loop (controller evaluated at every integrator stage, as in the paper's
//!   Simulink run).
//! - [`log`]: the run's data as named columns, and its CSV form.
//! - [`summary`]: tracking figures of a run.
//! - [`preflight`]: whether a commanded motion is within the supply voltage, before a run.
//! - [`controller`]: the [`Controller`] trait every consumer takes; the CTLC, the slip-aware
//!   controller and open-loop schedules behind it.
//! - [`robustness`]: the robustness study (controllers against plants unlike their model).
//!
//! Everything here is `f64` and SI.
#![warn(missing_docs)]
#![forbid(unsafe_code)]

/// Calls `$f::<N>(args…)` with the const generic `N` equal to the runtime wheel count `$n`, for
/// the supported counts 3 to 8 ([`scenario::SUPPORTED_WHEEL_COUNTS`]), and evaluates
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
pub mod controller;
pub mod feedback;
pub mod integrate;
pub mod log;
pub mod plant;
pub mod preflight;
pub mod robustness;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod slip;
pub mod study;
pub mod summary;
pub mod terrain;

pub use controller::{Controller, OpenLoop, SlipAwareLoop, VoltageSegment};
pub use feedback::{Feedback, FeedbackInfo, FeedbackSpec, Sensed, Truth};
pub use integrate::{Integrator, OdeState, rk4_step};
pub use log::{Log, LogRecorder};
pub use plant::{ModelPlant, Plant, WheelReport};
pub use preflight::{Infeasible, PreflightReport, check_supply};
pub use scenario::{
    ControlLaw, ControllerSpec, PlantSpec, RobotSpec, RunOptions, RunResult, Scenario, ScenarioError, SegmentSpec, SupplyCheck,
    TrajectorySpec,
};
pub use sensors::{EncoderConfig, GyroConfig, Measurements, PoseSensorConfig, Rng, SensorConfig, SensorSuite};
pub use sim::{ControlTiming, Observer, Sample, SimError, SimOutcome, simulate};
pub use slip::{SlipLaw, SlipParams, SlipPlant, SlipState};
pub use summary::{DisturbanceResponse, Summary, SummaryAccumulator, disturbance_response, first_obstacle_contact};
pub use terrain::{Obstacle, Patch, Push, Terrain};

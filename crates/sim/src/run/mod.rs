//! Running a controller against a plant: the controller seam, scenarios, the loop, what a run
//! records and reports, the studies, and the bridge to a plant outside the program.

pub mod bridge;
pub mod closed_loop;
pub mod commanded;
pub mod controller;
pub mod error;
pub mod experiment;
pub mod external;
pub mod log;
pub mod measurements;
pub mod planned;
pub mod preflight;
pub mod presets;
pub mod replanning;
pub mod robot;
pub mod robustness;
pub mod runner;
pub mod scenario;
pub mod sink;
mod stability;
pub mod stepper;
pub mod study;
pub mod summary;

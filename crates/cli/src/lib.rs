//! The library behind the `omnitrack` program: everything but the argument parsing, so the
//! Python bindings and the tests load files and write reports exactly as the program does.
//!
//! - [`config`]: robot and scenario files (TOML) into the simulator's types
//! - [`report`]: a run's `summary.json`, plots and `report.html`
//! - [`output`]: output folders written whole or not at all; Ctrl-C
//! - [`plots`]: PNG and SVG plots
//! - [`progress`]: progress bars on stderr
//! - [`runs`]: `omnitrack run` and `reproduce`: runs streamed into a staged folder
//! - [`study`]: measurements to choose on evidence (integrators, robustness)
//! - [`firmware`]: `omnitrack firmware-config`: scenarios' robot side as the firmware's source
//! - [`identify`]: `omnitrack experiment sysid` and `omnitrack identify`: a robot's model from its measurements
//! - [`plan`]: `omnitrack plan`: a planned trajectory against the robot's limits
//! - [`batch`]: `omnitrack batch`: one scenario run many times, keys drawn or swept, on every core
//! - [`bench`](mod@bench): `omnitrack bench`: a scenario's loop timed alone and as one run of a batch
//! - [`view`]: a run as an MCAP file with Foxglove's schemas (`--mcap`)
//! - [`bridge`]: `omnitrack control --stdio`, the controller for a plant outside the program

pub mod batch;
pub mod bench;
pub mod bridge;
pub mod config;
pub mod firmware;
pub mod identify;
pub mod output;
pub mod plan;
pub mod plots;
pub mod progress;
pub mod report;
pub mod ros2;
pub mod runs;
pub mod study;
pub mod view;

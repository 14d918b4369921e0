//! What a run is: a robot with its wheel count known at run time, a scenario and its parts
//! (controller, plant and timing, trajectory; the feedback is [`crate::sensing::spec`]'s),
//! every error a run can give, the shipped scenarios as code and the identification
//! experiment made for a robot. Each part is the spec and the table a scenario file writes it
//! as (`ControllerTable`, `PlantTable`, `TrajectoryTable`), with every rule about it; a front
//! end reads the file's text and the robot files it names, building and running a run is
//! [`crate::run`]'s.

pub mod controller;
pub mod error;
pub mod experiment;
pub mod plant;
pub mod presets;
pub mod robot;
pub mod scenario;
pub mod trajectory;

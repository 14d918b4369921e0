//! What a run is: a robot with its wheel count known at run time, a scenario (plant,
//! controller, feedback, trajectory, timing), every error a run can give, the shipped scenarios
//! as code and the identification experiment made for a robot. Plain data: reading it from
//! files is the front end's business, building and running it [`crate::run`]'s.

pub mod error;
pub mod experiment;
pub mod presets;
pub mod robot;
pub mod scenario;

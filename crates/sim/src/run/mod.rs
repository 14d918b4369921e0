//! Running a controller against a plant: the controller seam, the sampled and continuous loops,
//! a scenario built and run, the supply check before it, the step-stability check, and the
//! plant stepped from outside.

pub mod closed_loop;
pub mod controller;
pub mod preflight;
pub mod runner;
pub(crate) mod stability;
pub mod stepper;

//! The trajectories the simulator builds for a scenario beyond the core's: planned motions
//! (time-scaled paths, point-to-point moves, moving goals), the controller wrapper that replans
//! them in the loop, and commanded twists.

pub mod commanded;
pub mod planned;
pub mod replanning;

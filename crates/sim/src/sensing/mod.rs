//! What the controller is shown: simulated sensors, the feedback (truth, odometry, fused
//! estimate) made from them, and the spec that chooses it (the `[feedback]` table).

pub mod feedback;
pub mod sensors;
pub mod spec;

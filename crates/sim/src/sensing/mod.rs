//! What the controller is shown: simulated sensors, and the feedback (truth, odometry, fused
//! estimate) made from them.

pub mod feedback;
pub mod sensors;

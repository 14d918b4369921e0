//! Studies over many runs: the integrators against each other on one scenario, and a
//! controller's robustness to the plant's parameters.

pub mod integrators;
pub mod robustness;

//! A home for the benchmarks (`cargo bench -p omnitrack-bench`) and the baselines they are
//! measured against in the same run.

pub mod fixtures;
pub mod tigers;

//! What a run records: its log (streamed as CSV, a bounded copy kept), its summary figures, the
//! sensors' measurements file (written and read back), and its samples as frames for writers
//! outside the simulator.

pub mod log;
pub mod measurements;
pub mod sink;
pub mod summary;

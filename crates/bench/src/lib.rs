//! Nothing but a home for `benches/hot_paths.rs`: `cargo bench -p omnitrack-bench`.

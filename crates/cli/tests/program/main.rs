//! The `omnitrack` program driven as a user drives it, one binary (linking once).

mod bridge;
mod config;
mod output;
mod runs;

//! The `omnitrack` program driven as a user drives it, one binary (linking once).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The program under test.
fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_omnitrack"))
}

/// The repository's root (configs/, README.md).
fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

mod batch;
mod bridge;
mod config;
mod external;
mod firmware;
mod house;
mod identify;
mod output;
mod plan;
mod readme;
mod refusals;
mod ros2;
mod runs;
mod view;

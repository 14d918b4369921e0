//! The core must build for a microcontroller with no `std` (thumbv7em-none-eabihf, a
//! Cortex-M4F like the robot's DSP would be today), and must not grow dependencies unseen.
//!
//! Both run cargo as a subprocess, in a target folder of their own so they never wait on the
//! outer build's lock.

use std::path::PathBuf;
use std::process::Command;

const TARGET: &str = "thumbv7em-none-eabihf";

/// The core as the robot builds it: no std, with the optional serde feature (config types).
const NO_STD: [&str; 3] = ["--no-default-features", "--features", "serde"];

/// Crates the core may depend on (normal dependencies, as `cargo tree` lists them). Each
/// builds without `std`. Add one only after checking that it does, and that it is small.
const ALLOWED: &[&str] = &[
    "omnitrack-core",
    "nalgebra",
    "simba",
    "num-traits",
    "num-complex",
    "num-integer",
    "num-rational",
    "approx",
    "typenum",
    "libm",
    "thiserror",
    "thiserror-impl",
    "proc-macro2",
    "quote",
    "syn",
    "unicode-ident",
    // the optional `serde` feature (config files read straight into the core's types)
    "serde",
    "serde_core",
    "serde_derive",
];

fn cargo() -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn target_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/embedded-check")
}

fn ensure_target() {
    let out = Command::new("rustup").args(["target", "list", "--installed"]).output();
    let installed = out.as_ref().map(|o| String::from_utf8_lossy(&o.stdout).contains(TARGET)).unwrap_or(false);
    if !installed {
        let st = Command::new("rustup").args(["target", "add", TARGET]).status();
        assert!(
            st.map(|s| s.success()).unwrap_or(false),
            "the {TARGET} target is missing and `rustup target add {TARGET}` failed; install it and rerun"
        );
    }
}

#[test]
fn core_builds_without_std_for_a_cortex_m4() {
    ensure_target();
    let out = cargo()
        .args(["build", "--quiet", "-p", "omnitrack-core"])
        .args(NO_STD)
        .args(["--target", TARGET, "--target-dir"])
        .arg(target_dir())
        .output()
        .expect("cargo runs");
    assert!(out.status.success(), "omnitrack-core does not build for {TARGET} (no std):\n{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn core_depends_only_on_allowed_no_std_crates() {
    ensure_target();
    let out = cargo()
        .args(["tree", "--quiet", "-p", "omnitrack-core"])
        .args(NO_STD)
        .args(["-e", "normal", "--prefix", "none", "--target", TARGET])
        .output()
        .expect("cargo runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let tree = String::from_utf8_lossy(&out.stdout);
    let mut names: Vec<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
    names.sort_unstable();
    names.dedup();
    assert!(names.contains(&"nalgebra"), "cargo tree output not understood: {tree}");
    let extra: Vec<&&str> = names.iter().filter(|n| !ALLOWED.contains(n)).collect();
    assert!(
        extra.is_empty(),
        "omnitrack-core now depends on {extra:?}. The core must stay small and no_std: check that the crate builds \
         without std (the other test does) and add it to ALLOWED in {} if it belongs there",
        file!()
    );
}

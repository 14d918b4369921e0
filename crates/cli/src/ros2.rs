//! `omnitrack ros2`, `omnitrack run --ros2-bag` and `omnitrack ros2-params`: the front ends of
//! [`omnitrack_ros2`] (the node, the bags, ros2_controllers' parameters).

use std::path::Path;

use anyhow::{Context, Result, bail};
use omnitrack_ros2::params::{self, Controller};

use crate::config;
use crate::output;

/// `omnitrack ros2-params import | export`.
#[derive(clap::Subcommand)]
pub enum ParamsAction {
    /// A parameter file's wheels into a copy of a robot file (its motors, body, friction and
    /// floor kept), checked to read back.
    Import {
        /// The ros2_controllers parameter file (YAML).
        file: std::path::PathBuf,
        /// The robot file whose wheels are replaced.
        #[arg(long)]
        robot: std::path::PathBuf,
        /// The robot file to write.
        #[arg(long)]
        out: std::path::PathBuf,
        /// Replace --out if it exists.
        #[arg(long)]
        force: bool,
    },
    /// A robot file's wheels as a parameter file, to stdout; what the controller cannot say
    /// is written as notes (a layout it cannot hold is refused).
    Export {
        /// The robot file.
        robot: std::path::PathBuf,
        /// `omni` (omni_wheel_drive_controller) or `mecanum` (mecanum_drive_controller).
        #[arg(long, default_value = "omni")]
        controller: String,
        /// The controller's name in the file.
        #[arg(long, default_value = "omnitrack_base_controller")]
        name: String,
    },
}

/// `omnitrack ros2 SCENARIO`: the node until Ctrl-C or `--duration`; the report to stdout as
/// one JSON line (or to `report` as a file).
pub fn node(scenario: &Path, opts: omnitrack_ros2::node::Options, report: Option<&Path>) -> Result<()> {
    let s = config::load_scenario(scenario)?;
    eprintln!(
        "omnitrack ros2: `{}` on ROS 2 domain {}{}: /cmd_vel ({}) in; /odom, /joint_states, /imu, /tf, /diagnostics, /clock out at {} Hz (Ctrl-C stops)",
        s.name,
        opts.domain_id,
        if opts.localhost_only { ", loopback only" } else { "" },
        if opts.stamped { "geometry_msgs/TwistStamped" } else { "geometry_msgs/Twist" },
        opts.odom_rate_hz
    );
    let r = omnitrack_ros2::node::run(&s, &opts, &output::CANCEL).with_context(|| format!("scenario `{}`", s.name))?;
    eprintln!(
        "omnitrack ros2: {:.3} s simulated in {} periods ({} late, worst {:.2} ms); {} commands ({} refused, {} scaled into the limits); {} odometry messages; ended at ({:.4}, {:.4}) m, {:.4} rad",
        r.t_s,
        r.periods,
        r.late_periods,
        r.worst_lateness_s * 1e3,
        r.commands,
        r.commands_refused,
        r.commands_clipped,
        r.odom_published,
        r.final_pose[0],
        r.final_pose[1],
        r.final_pose[2]
    );
    let text = serde_json::to_string(&r)?;
    match report {
        Some(p) => std::fs::write(p, text + "\n").with_context(|| format!("writing {}", p.display()))?,
        None => println!("{text}"),
    }
    Ok(())
}

/// `omnitrack ros2-params import FILE --robot BASE --out ROBOT`: BASE's file with its
/// `[wheels]` table (and `[[wheels.wheel]]` list) replaced by the parameter file's wheels.
pub fn import(file: &Path, base: &Path, out: &Path, force: bool) -> Result<()> {
    if out.exists() && !force {
        bail!("{} exists; give --force to replace it", out.display());
    }
    let text = std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let wheels = params::import(&text, &file.display().to_string())?;
    // the base must read: its motors, friction, body and floor are what the file lacks
    config::load_robot(base)?;
    let base_text = std::fs::read_to_string(base).with_context(|| format!("reading {}", base.display()))?;
    let mut kept = String::new();
    let mut in_wheels = false;
    for line in base_text.lines() {
        let head = line.trim_start();
        if head.starts_with('[') {
            let name = head.trim_start_matches('[').split(']').next().unwrap_or("").trim();
            in_wheels = name == "wheels" || name == "wheels.wheel";
        }
        if !in_wheels {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    let header = format!(
        "# The wheels of {} ({}) written into {} by `omnitrack ros2-params import`.\n",
        file.display(),
        wheels.name,
        base.display()
    );
    let joined = format!("{header}{}\n{}", kept.trim_end(), "\n\n") + &wheels.to_toml(&file.display().to_string());
    let staging = out.with_extension("toml.partial");
    std::fs::write(&staging, &joined).with_context(|| format!("writing {}", staging.display()))?;
    // every command must accept it
    if let Err(e) = config::load_robot(&staging) {
        let _ = std::fs::remove_file(&staging);
        return Err(anyhow::Error::from(e).context("the imported robot file does not read back"));
    }
    std::fs::rename(&staging, out).with_context(|| format!("writing {}", out.display()))?;
    for n in &wheels.notes {
        eprintln!("note: {n}");
    }
    println!("wrote {} ({} wheels from {}'s {})", out.display(), wheels.joints.len(), file.display(), wheels.name);
    Ok(())
}

/// `omnitrack ros2-params export ROBOT`: its wheels as a parameter file, to stdout.
pub fn export(robot: &Path, controller: &str, name: &str) -> Result<()> {
    let r = config::load_robot(robot)?;
    let (yaml, notes) = params::export(&r, Controller::parse(controller)?, name, 0.5)?;
    for n in &notes {
        eprintln!("note: {n}");
    }
    print!("{yaml}");
    Ok(())
}

//! `omnitrack firmware-config SCENARIO…`: a scenario's robot side (the controller's robot, its
//! law, the estimator, the trajectory, the watchdog) as the Rust source of the firmware's
//! `scenarios.rs`, every number written so that it reads back to the same `f64`. The shipped
//! `crates/firmware/src/scenarios.rs` is this command's output on fig5_slip_aware.toml and
//! fig7_slip_aware_fused.toml (a test keeps it so).

use std::fmt::Write as _;

use anyhow::{Result, bail};
use omnitrack_core::HeadingMode;
use omnitrack_sim::{ControlLaw, FeedbackSpec, Scenario, TrajectorySpec};

use crate::config::BridgeFile;

/// The firmware's wheel count and delay history (its `config.rs`).
const WHEELS: usize = 4;
const HISTORY: usize = 64;

/// A float as a Rust literal that reads back to the same value.
fn lit(x: f64) -> String {
    if x == f64::INFINITY { "f64::INFINITY".into() } else { format!("{x:?}") }
}

fn arr(a: &[f64]) -> String {
    format!("[{}]", a.iter().map(|x| lit(*x)).collect::<Vec<_>>().join(", "))
}

/// The constant's name for a scenario: `fig5-slip-aware` → `FIG5_SLIP_AWARE`.
fn const_name(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' }).collect()
}

/// One scenario's `pub const NAME: Config = …;`.
pub fn config_source(s: &Scenario, bridge: &BridgeFile) -> Result<String> {
    let n = s.robot.wheel_count();
    if n != WHEELS {
        bail!("{}: the firmware is built for {WHEELS} wheels; the robot has {n}", s.name);
    }
    let r = s.controller.own_robot().unwrap_or(&s.robot);
    let p = &r.params;
    let law = law_source(s)?;
    let period_s = s.timing.sample_period_s();
    let (sensors, threshold, ekf, scale) = feedback_source(s, period_s)?;
    let path = path_source(s)?;
    let positions: Vec<String> = r.wheel_positions_m.iter().map(|p| arr(p)).collect();
    let directions: Vec<String> = r.drive_directions.iter().map(|p| arr(p)).collect();
    let mut o = String::new();
    let _ = writeln!(o, "/// `{}`: {}.", s.name, s.description.replace('`', "'"));
    let _ = writeln!(o, "pub const {}: Config = Config {{", const_name(&s.name));
    let _ = writeln!(o, "    name: {:?},", s.name);
    let _ = writeln!(o, "    period_s: {},", lit(period_s));
    let _ = writeln!(o, "    robot: Robot {{");
    for (k, v) in [
        ("mass_kg", p.mass),
        ("inertia_kg_m2", p.inertia_z),
        ("wheel_radius_m", p.wheel_radius),
        ("gear_ratio", p.gear_ratio),
        ("armature_resistance_ohm", p.armature_resistance),
        ("torque_constant_nm_per_a", p.torque_constant),
        ("back_emf_v_s_per_rad", p.back_emf_constant),
        ("rotor_inertia_kg_m2", p.rotor_inertia),
        ("hub_friction", p.hub_friction),
        ("roller_friction", p.roller_friction),
    ] {
        let _ = writeln!(o, "        {k}: {},", lit(v));
    }
    let _ = writeln!(o, "        wheel_positions_m: [{}],", positions.join(", "));
    let _ = writeln!(o, "        drive_directions: [{}],", directions.join(", "));
    let _ = writeln!(o, "    }},");
    let _ = writeln!(o, "    law: {law},");
    let _ = writeln!(o, "    voltage_limit_v: {},", lit(s.controller.limit.max_abs_v()));
    let _ = writeln!(o, "    saturation: SaturationPolicy::{:?},", s.controller.limit.policy());
    let _ = writeln!(o, "    slip_threshold_m_s: {},", lit(threshold));
    let _ = writeln!(o, "    ekf: {ekf},");
    let _ = writeln!(o, "    estimate_odometry_scale: {scale},");
    let _ = writeln!(o, "    start_pose: {},", arr(s.initial_pose_world.as_slice()));
    let _ = writeln!(o, "    path: {path},");
    let _ = writeln!(o, "    max_gap_s: {},", lit(period_s * f64::from(bridge.watchdog_periods)));
    let _ = writeln!(o, "    max_wheel_speed_rad_s: {},", lit(bridge.max_wheel_speed_rad_s));
    let _ = writeln!(o, "    max_gyro_rad_s: {},", lit(bridge.max_gyro_rad_s));
    let _ = writeln!(o, "    rad_per_count: {},", lit(sensors.encoder.wheel_rad_per_count(s.robot.params.gear_ratio)));
    let _ = writeln!(o, "}};");
    Ok(o)
}

/// The controller as the firmware's `Law`.
fn law_source(s: &Scenario) -> Result<String> {
    Ok(match &s.controller.law {
        ControlLaw::Ctlc { variant, gains, form, .. } => {
            if *form != omnitrack_core::FeedforwardForm::Exact {
                bail!("{}: the firmware runs the exact feedforward only", s.name);
            }
            format!(
                "Law::Ctlc {{ variant: ModelVariant::{variant:?}, kp: {}, kv: {} }}",
                arr(gains.kp.as_slice()),
                arr(gains.kv.as_slice())
            )
        }
        ControlLaw::SlipAware { variant, gains, traction, .. } => {
            let traction = match traction {
                None => "None".to_string(),
                Some(t) => {
                    let c = &t.contact;
                    format!(
                        "Some(TractionModel {{ contact: Contact {{ floor_mu: {}, slip_law: SlipLaw::{:?}, slip_speed_m_s: {}, cog_height_m: {}, load_transfer_time_constant_s: {}, roller_grip_ratio: {}, gravity_m_s2: {} }}, slip_threshold_m_s: {}, estimate_mu: {} }})",
                        lit(c.floor_mu),
                        c.slip_law,
                        lit(c.slip_speed_m_s),
                        lit(c.cog_height_m),
                        lit(c.load_transfer_time_constant_s),
                        lit(c.roller_grip_ratio),
                        lit(c.gravity_m_s2),
                        lit(t.slip_threshold_m_s),
                        t.estimate_mu
                    )
                }
            };
            format!(
                "Law::SlipAware {{\n        variant: ModelVariant::{variant:?},\n        kp: {},\n        kv: {},\n        ki: {},\n        observer_bandwidth_rad_s: {},\n        damping_memory_s: {},\n        traction: {traction},\n    }}",
                arr(gains.kp.as_slice()),
                arr(gains.kv.as_slice()),
                arr(gains.ki.as_slice()),
                lit(gains.observer_bandwidth_rad_s),
                lit(gains.damping_memory_s)
            )
        }
        _ => bail!("{}: the firmware runs the CTLC or the slip-aware controller", s.name),
    })
}

/// The feedback as the firmware takes it: the sensors, the slip threshold, the EKF (as source)
/// and whether it estimates the odometry scale; a pose latency past its history refused.
fn feedback_source(s: &Scenario, period_s: f64) -> Result<(&omnitrack_sim::SensorConfig, f64, String, bool)> {
    let (sensors, threshold, ekf, scale) = match &s.feedback {
        FeedbackSpec::Truth => bail!("{}: the firmware estimates from its sensors: give feedback.kind = \"odometry\" or \"fused\"", s.name),
        FeedbackSpec::Odometry { compensate_slip: true, .. } | FeedbackSpec::Fused { compensate_slip: true, .. } => {
            bail!("{}: the firmware does not compensate the traction slip (compensate_slip)", s.name)
        }
        FeedbackSpec::Odometry { sensors, slip_threshold_m_s, .. } => (sensors, *slip_threshold_m_s, None, false),
        FeedbackSpec::Fused { sensors, slip_threshold_m_s, ekf, estimate_odometry_scale, .. } => {
            (sensors, *slip_threshold_m_s, Some(*ekf), *estimate_odometry_scale)
        }
    };
    if let Some(pose) = &sensors.pose {
        let need = (pose.latency_s / period_s).ceil() as usize + 1;
        if need > HISTORY {
            bail!(
                "{}: a pose latency of {} s at {period_s} s needs {need} periods of history; the firmware keeps {HISTORY}",
                s.name,
                pose.latency_s
            );
        }
    }
    let ekf = match ekf {
        None => "None".to_string(),
        Some(e) => format!(
            "Some(Ekf {{\n        twist_sigma: {},\n        twist_sigma_per_speed: {},\n        max_consecutive_rejections: {},\n        slip_inflation: {},\n        pose_sigma: {},\n        gate_chi2: {},\n        compensate_latency: {},\n    }})",
            arr(e.twist_sigma.as_slice()),
            arr(e.twist_sigma_per_speed.as_slice()),
            e.max_consecutive_rejections,
            lit(e.slip_inflation),
            arr(e.pose_sigma.as_slice()),
            lit(e.gate_chi2),
            e.compensate_latency
        ),
    };
    Ok((sensors, threshold, ekf, scale))
}

/// The trajectory as the firmware's `Path`.
fn path_source(s: &Scenario) -> Result<String> {
    Ok(match &s.trajectory {
        TrajectorySpec::Circle(c) => {
            let (center, radius, rate, heading) = c.parts();
            let heading = match heading {
                HeadingMode::Fixed(h) => format!("Some({})", lit(h)),
                HeadingMode::AlongPath => "None".into(),
            };
            format!(
                "Path::Circle {{ center_m: {}, radius_m: {}, angular_rate_rad_s: {}, heading_rad: {heading} }}",
                arr(&center),
                lit(radius),
                lit(rate)
            )
        }
        TrajectorySpec::Line(l) => {
            let (start, dir, speed, ramp) = l.parts();
            format!(
                "Path::Line {{ start: {}, direction_rad: {}, speed_m_s: {}, ramp_s: {} }}",
                arr(start.as_slice()),
                lit(dir),
                lit(speed),
                lit(ramp)
            )
        }
        TrajectorySpec::Commanded(_) => bail!("{}: the firmware follows a circle or a line (commanded twists are not carried yet)", s.name),
        TrajectorySpec::Planned(_) => bail!("{}: the firmware follows a circle or a line (a planned move is not carried yet)", s.name),
    })
}

/// The whole `scenarios.rs` for `scenarios` (with their `[bridge]` tables).
pub fn scenarios_source(scenarios: &[(Scenario, BridgeFile)], command: &str) -> Result<String> {
    let mut o = String::new();
    let _ = writeln!(o, "//! The scenarios the firmware carries. Written by `{command}`: do not edit.");
    let _ = writeln!(o, "// every number as the scenario files give it, to the last bit");
    let _ = writeln!(o, "#![allow(clippy::approx_constant, clippy::excessive_precision)]");
    let _ = writeln!(o);
    let _ = writeln!(o, "use omnitrack_core::{{Contact, ModelVariant, SaturationPolicy, SlipLaw, TractionModel}};");
    let _ = writeln!(o);
    let _ = writeln!(o, "#[allow(unused_imports)]");
    let _ = writeln!(o, "use crate::config::{{Config, Ekf, Law, Path, Robot}};");
    let mut names = Vec::new();
    for (s, b) in scenarios {
        let _ = writeln!(o);
        o.push_str(&config_source(s, b)?);
        names.push(const_name(&s.name));
    }
    let _ = writeln!(o);
    let _ = writeln!(o, "/// Every scenario above; the first is the one a board runs.");
    let _ = writeln!(
        o,
        "pub const ALL: [&Config; {}] = [{}];",
        names.len(),
        names.iter().map(|n| format!("&{n}")).collect::<Vec<_>>().join(", ")
    );
    Ok(o)
}

/// `omnitrack firmware-host NAME [--f64]`: the firmware's [`omnitrack_firmware::Firmware`] in
/// `T` (`f32` as on the chip) on stdin and stdout, a line in, its answer out, until stdin closes.
pub fn host<T: omnitrack_firmware::Float>(name: &str) -> Result<()> {
    use std::io::{BufRead, Write};
    let Some(config) = omnitrack_firmware::find(name) else {
        let names: Vec<&str> = omnitrack_firmware::scenarios::ALL.iter().map(|c| c.name).collect();
        bail!("no scenario `{name}` in the firmware; it carries {}", names.join(", "));
    };
    let mut fw = omnitrack_firmware::Firmware::<T>::new(config).map_err(|e| anyhow::anyhow!("{name}: {}", e.0))?;
    let stdin = std::io::stdin();
    let mut out = std::io::stdout().lock();
    let mut answer = String::new();
    for line in stdin.lock().lines() {
        let line = line?;
        answer.clear();
        fw.line(&line, &mut answer).map_err(|_| anyhow::anyhow!("formatting an answer"))?;
        out.write_all(answer.as_bytes())?;
        out.flush()?;
    }
    Ok(())
}

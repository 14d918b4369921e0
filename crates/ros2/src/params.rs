//! ros2_controllers' parameter files and a robot file's wheels, both ways, so a team moves
//! between `omni_wheel_drive_controller` (or `mecanum_drive_controller`) and omnitrack without
//! measuring its robot again.
//!
//! **omni_wheel_drive_controller**: `n` wheels evenly spaced on a circle of `robot_radius`, the
//! first at `wheel_offset` from +x, named anticlockwise; wheel `i` at
//! `θ_i = wheel_offset + 2π i / n` spins by `r ω_i = sin θ_i V_x − cos θ_i V_y − R ω`, so it
//! drives along `(sin θ_i, −cos θ_i)`: clockwise, where omnitrack's symmetric layout drives
//! anticlockwise. The import keeps ROS's sense (a custom layout, every wheel's direction as
//! ROS has it), so joint speeds read the same on both sides; the export says when a wheel's
//! sense is the other one.
//!
//! **mecanum_drive_controller**: wheels FL, FR, RR, RL with `r ω = V_x ∓ V_y ∓ k ω`
//! (`k = l_x + l_y`). A mecanum wheel of radius `r` is, in omnitrack's model, an omni wheel of
//! radius `r/√2` driving at 45° (exact for the kinematics and for the ideal force,
//! `√2 τ / r` across its rollers). The file holds only `k`: the import splits it equally.
//!
//! What the ROS controllers cannot express (unequal spacing, wheels off one circle, motors,
//! friction, slip, mass) is said in the notes, never dropped silently: an export refuses a
//! layout the controller cannot hold.

use std::collections::BTreeMap;
use std::f64::consts::{FRAC_1_SQRT_2, SQRT_2, TAU};

use anyhow::{Context, Result, bail};
use omnitrack_sim::RobotSpec;
use serde_yaml::Value;

/// Which ros2_controllers controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Controller {
    /// `omni_wheel_drive_controller/OmniWheelDriveController`.
    OmniWheelDrive,
    /// `mecanum_drive_controller/MecanumDriveController`.
    MecanumDrive,
}

impl Controller {
    /// As a command line names it.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "omni" | "omni_wheel_drive_controller" => Ok(Self::OmniWheelDrive),
            "mecanum" | "mecanum_drive_controller" => Ok(Self::MecanumDrive),
            _ => bail!("--controller {s}: \"omni\" (omni_wheel_drive_controller) or \"mecanum\" (mecanum_drive_controller)"),
        }
    }
}

/// A robot's wheels as a parameter file gives them.
#[derive(Debug, Clone, PartialEq)]
pub struct Wheels {
    /// Which controller the file was for.
    pub controller: Controller,
    /// The controller's name in the file.
    pub name: String,
    /// The wheels' joint names, in the file's order.
    pub joints: Vec<String>,
    /// omnitrack's wheel radius, m (a mecanum wheel's `r/√2`).
    pub radius_m: f64,
    /// Contact points, body frame, m.
    pub positions_m: Vec<[f64; 2]>,
    /// Drive directions, body frame (unit).
    pub directions: Vec<[f64; 2]>,
    /// The command timeout, s, if given.
    pub cmd_vel_timeout_s: Option<f64>,
    /// What the file does not say, or omnitrack reads differently.
    pub notes: Vec<String>,
}

impl Wheels {
    /// The `[wheels]` table of a robot file (a custom layout) with the notes as comments.
    pub fn to_toml(&self, source: &str) -> String {
        let mut t = format!("[wheels]   # from {source} ({})\n", self.name);
        for n in &self.notes {
            t.push_str(&format!("# note: {n}\n"));
        }
        t.push_str(&format!("radius_m = {}\nlayout = \"custom\"\n", self.radius_m));
        for ((p, d), j) in self.positions_m.iter().zip(&self.directions).zip(&self.joints) {
            let deg = d[1].atan2(d[0]).to_degrees();
            t.push_str(&format!("\n[[wheels.wheel]]   # {j}\nx_m = {}\ny_m = {}\ndrive_angle_deg = {}\n", p[0], p[1], deg));
        }
        t
    }
}

/// Nested maps flattened to dotted keys (`kinematics.wheels_radius`), as ROS 2 reads them.
fn flatten(prefix: &str, v: &Value, out: &mut BTreeMap<String, Value>) {
    match v {
        Value::Mapping(m) => {
            for (k, v) in m {
                let k = match k {
                    Value::String(s) => s.clone(),
                    other => serde_yaml::to_string(other).unwrap_or_default().trim().to_string(),
                };
                let key = if prefix.is_empty() { k } else { format!("{prefix}.{k}") };
                flatten(&key, v, out);
            }
        }
        _ => {
            out.insert(prefix.to_string(), v.clone());
        }
    }
}

/// Reads the first omni_wheel_drive_controller or mecanum_drive_controller in a parameter
/// file (`NAME: ros__parameters: …`).
pub fn import(text: &str, file: &str) -> Result<Wheels> {
    if text.len() > 1 << 20 {
        bail!("{file}: over 1 MiB; a parameter file is a few kB");
    }
    let doc: Value = serde_yaml::from_str(text).with_context(|| format!("{file}: not YAML"))?;
    let Value::Mapping(top) = doc else { bail!("{file}: expected `CONTROLLER_NAME: ros__parameters: …` at the top") };
    for (name, body) in &top {
        let Some(params) = body.get("ros__parameters") else { continue };
        let name = name.as_str().unwrap_or("?").to_string();
        let mut flat = BTreeMap::new();
        flatten("", params, &mut flat);
        if flat.contains_key("robot_radius") && flat.contains_key("wheel_names") {
            return omni(&name, &flat, file);
        }
        if flat.keys().any(|k| k.starts_with("kinematics.")) || flat.contains_key("front_left_wheel_command_joint_name") {
            return mecanum(&name, &flat, file);
        }
    }
    bail!(
        "{file}: no omni_wheel_drive_controller (wheel_names, robot_radius, wheel_radius, wheel_offset) or mecanum_drive_controller (kinematics.*) parameters under any `NAME: ros__parameters:`"
    )
}

fn number(flat: &BTreeMap<String, Value>, key: &str, file: &str, min: f64, max: f64, unit: &str) -> Result<f64> {
    let v = flat.get(key).with_context(|| format!("{file}: no `{key}`"))?;
    let x = v.as_f64().with_context(|| format!("{file}: `{key}` is not a number"))?;
    if !(x.is_finite() && x >= min && x <= max) {
        bail!("{file}: {key} = {x}: must be a finite number in [{min}, {max}]{unit}");
    }
    Ok(x)
}

fn omni(name: &str, flat: &BTreeMap<String, Value>, file: &str) -> Result<Wheels> {
    let joints: Vec<String> = match flat.get("wheel_names") {
        Some(Value::Sequence(s)) => s.iter().map(|v| v.as_str().map(String::from)).collect::<Option<_>>(),
        _ => None,
    }
    .with_context(|| format!("{file}: wheel_names must be a list of joint names"))?;
    let n = joints.len();
    if !(3..=8).contains(&n) {
        bail!("{file}: wheel_names has {n} wheels; omnitrack takes 3 to 8");
    }
    let robot_radius = number(flat, "robot_radius", file, 1e-4, 100.0, " m")?;
    let r = number(flat, "wheel_radius", file, 1e-4, 10.0, " m")?;
    let offset = if flat.contains_key("wheel_offset") { number(flat, "wheel_offset", file, -TAU, TAU, " rad")? } else { 0.0 };
    let timeout = if flat.contains_key("cmd_vel_timeout") { Some(number(flat, "cmd_vel_timeout", file, 0.0, 1e3, " s")?) } else { None };
    let (mut positions, mut directions) = (Vec::new(), Vec::new());
    for i in 0..n {
        let th = offset + TAU * i as f64 / n as f64;
        let (s, c) = th.sin_cos();
        positions.push([robot_radius * c, robot_radius * s]);
        directions.push([s, -c]);
    }
    let notes = vec![
        "each wheel drives clockwise about the centre, as omni_wheel_drive_controller spins it (omnitrack's symmetric layout drives anticlockwise): joint speeds read the same on both sides".into(),
        "the file has no motors, friction, mass or floor: those come from the robot file this table goes into".into(),
    ];
    Ok(Wheels {
        controller: Controller::OmniWheelDrive,
        name: name.into(),
        joints,
        radius_m: r,
        positions_m: positions,
        directions,
        cmd_vel_timeout_s: timeout,
        notes,
    })
}

/// FL, FR, RR, RL: the signs of (x, y) of each wheel's position and its drive direction's y.
const MECANUM: [(&str, f64, f64, f64); 4] =
    [("front_left", 1.0, 1.0, -1.0), ("front_right", 1.0, -1.0, 1.0), ("rear_right", -1.0, -1.0, -1.0), ("rear_left", -1.0, 1.0, 1.0)];

fn mecanum(name: &str, flat: &BTreeMap<String, Value>, file: &str) -> Result<Wheels> {
    let r = number(flat, "kinematics.wheels_radius", file, 1e-4, 10.0, " m")?;
    let k = number(flat, "kinematics.sum_of_robot_center_projection_on_X_Y_axis", file, 1e-4, 100.0, " m")?;
    let mut notes = vec![
        format!(
            "mecanum wheels of radius {r} m as omni wheels of radius r/sqrt(2) = {} m driving at 45 degrees (exact for the kinematics and the ideal force; the rollers' friction ellipse is not modelled)",
            r * FRAC_1_SQRT_2
        ),
        format!(
            "the file gives only l_x + l_y = {k} m: taken as l_x = l_y = {} m (set the true contact points if they differ; the kinematics do not change)",
            k / 2.0
        ),
        "the file has no motors, friction, mass or floor: those come from the robot file this table goes into".into(),
    ];
    for axis in ["x", "y", "theta"] {
        let key = format!("kinematics.base_frame_offset.{axis}");
        if flat.get(&key).and_then(Value::as_f64).is_some_and(|v| v != 0.0) {
            notes.push(format!("{key} is not 0: omnitrack's body frame is the robot's centre; the offset is not carried"));
        }
    }
    let joints = MECANUM
        .iter()
        .map(|(w, ..)| {
            flat.get(&format!("{w}_wheel_command_joint_name"))
                .and_then(Value::as_str)
                .map(String::from)
                .unwrap_or_else(|| format!("{w}_wheel_joint"))
        })
        .collect();
    let h = k / 2.0;
    Ok(Wheels {
        controller: Controller::MecanumDrive,
        name: name.into(),
        joints,
        radius_m: r * FRAC_1_SQRT_2,
        positions_m: MECANUM.iter().map(|(_, sx, sy, _)| [sx * h, sy * h]).collect(),
        directions: MECANUM.iter().map(|(_, _, _, dy)| [FRAC_1_SQRT_2, dy * FRAC_1_SQRT_2]).collect(),
        cmd_vel_timeout_s: None,
        notes,
    })
}

/// `robot`'s wheels as a `controller` parameter file named `name`, and what it cannot say.
pub fn export(robot: &RobotSpec, controller: Controller, name: &str, timeout_s: f64) -> Result<(String, Vec<String>)> {
    let n = robot.wheel_count();
    let r = robot.params.wheel_radius;
    let pos = &robot.wheel_positions_m;
    let dir = &robot.drive_directions;
    let mut notes = vec![format!(
        "not expressible in {}: the motors (gear {}, R_a {} ohm, k2, k3), friction, the mass and inertia and the floor's grip and slip (ROS's controller is kinematics only)",
        match controller {
            Controller::OmniWheelDrive => "omni_wheel_drive_controller",
            Controller::MecanumDrive => "mecanum_drive_controller",
        },
        robot.params.gear_ratio,
        robot.params.armature_resistance
    )];
    let mut y = format!("{name}:\n  ros__parameters:\n");
    match controller {
        Controller::OmniWheelDrive => {
            let radius = pos[0][0].hypot(pos[0][1]);
            let offset = pos[0][1].atan2(pos[0][0]);
            let tol = 1e-6 * radius.max(1e-3);
            let mut flipped = Vec::new();
            for i in 0..n {
                let th = offset + TAU * i as f64 / n as f64;
                let (s, c) = th.sin_cos();
                let want = [radius * c, radius * s];
                if (pos[i][0] - want[0]).hypot(pos[i][1] - want[1]) > tol {
                    bail!(
                        "robot `{}`: wheel {} is at ({:.4}, {:.4}) m where omni_wheel_drive_controller needs ({:.4}, {:.4}) m: it takes wheels evenly spaced on one circle, anticlockwise from the first; this layout cannot be expressed",
                        robot.name,
                        i + 1,
                        pos[i][0],
                        pos[i][1],
                        want[0],
                        want[1]
                    );
                }
                let along = dir[i][0] * s - dir[i][1] * c;
                if (along.abs() - 1.0).abs() > 1e-6 {
                    bail!(
                        "robot `{}`: wheel {} drives at {:.1} degrees, not tangentially: omni_wheel_drive_controller takes tangential wheels only",
                        robot.name,
                        i + 1,
                        dir[i][1].atan2(dir[i][0]).to_degrees()
                    );
                }
                if along < 0.0 {
                    flipped.push(format!("wheel_{}", i + 1));
                }
            }
            if !flipped.is_empty() {
                notes.push(format!(
                    "{} drive anticlockwise in omnitrack and clockwise in omni_wheel_drive_controller: their joint velocities have opposite signs (flip those joints' axes in the URDF)",
                    flipped.join(", ")
                ));
            }
            let names: Vec<String> = (1..=n).map(|i| format!("\"wheel_{i}\"")).collect();
            y.push_str(&format!(
                "    wheel_names: [{}]\n    robot_radius: {radius}\n    wheel_radius: {r}\n    wheel_offset: {offset}\n",
                names.join(", ")
            ));
        }
        Controller::MecanumDrive => {
            if n != 4 {
                bail!("robot `{}`: {n} wheels; mecanum_drive_controller takes four (FL, FR, RR, RL)", robot.name);
            }
            let h = pos[0][0].abs();
            let g = pos[0][1].abs();
            for (i, (w, sx, sy, dy)) in MECANUM.iter().enumerate() {
                let ok_pos = (pos[i][0] - sx * h).abs() < 1e-9 && (pos[i][1] - sy * g).abs() < 1e-9;
                let ok_dir = (dir[i][0] - FRAC_1_SQRT_2).abs() < 1e-6 && (dir[i][1] - dy * FRAC_1_SQRT_2).abs() < 1e-6;
                if !(ok_pos && ok_dir) {
                    bail!(
                        "robot `{}`: wheel {} ({w}) is not a mecanum wheel of a rectangle (at (±l_x, ±l_y), driving at 45 degrees in FL, FR, RR, RL order): this layout cannot be expressed",
                        robot.name,
                        i + 1
                    );
                }
            }
            y.push_str(&format!(
                "    front_left_wheel_command_joint_name: \"front_left_wheel_joint\"\n    front_right_wheel_command_joint_name: \"front_right_wheel_joint\"\n    rear_right_wheel_command_joint_name: \"rear_right_wheel_joint\"\n    rear_left_wheel_command_joint_name: \"rear_left_wheel_joint\"\n    kinematics:\n      base_frame_offset: {{x: 0.0, y: 0.0, theta: 0.0}}\n      wheels_radius: {}\n      sum_of_robot_center_projection_on_X_Y_axis: {}\n",
                r * SQRT_2,
                h + g
            ));
            if (h - g).abs() > 1e-9 {
                notes.push(format!("l_x = {h} m and l_y = {g} m are carried only as their sum {} m", h + g));
            }
        }
    }
    y.push_str(&format!(
        "    cmd_vel_timeout: {timeout_s}\n    odom_frame_id: odom\n    base_frame_id: base_link\n    enable_odom_tf: true\n"
    ));
    let mut text = format!("# {name}: ros2_controllers parameters written by `omnitrack ros2-params export` from robot `{}`\n", robot.name);
    for n in &notes {
        text.push_str(&format!("# note: {n}\n"));
    }
    Ok((text + &y, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotate(p: [f64; 2], d: [f64; 2], v: [f64; 3]) -> f64 {
        // hub speed of a wheel at p driving along d for body twist v
        (v[0] - v[2] * p[1]) * d[0] + (v[1] + v[2] * p[0]) * d[1]
    }

    #[test]
    fn an_omni_file_gives_the_wheel_speeds_ros_computes() {
        let text = "controller_manager:\n  ros__parameters:\n    update_rate: 100\nomni:\n  ros__parameters:\n    wheel_offset: 0.3\n    wheel_names: [a, b, c]\n    robot_radius: 0.2\n    wheel_radius: 0.05\n    cmd_vel_timeout: 0.25\n";
        let w = import(text, "omni.yaml").unwrap();
        assert_eq!(
            (w.controller, w.name.as_str(), w.joints.len(), w.cmd_vel_timeout_s),
            (Controller::OmniWheelDrive, "omni", 3, Some(0.25))
        );
        let v = [0.3, -0.2, 1.1];
        for i in 0..3 {
            let th = 0.3 + TAU * i as f64 / 3.0;
            // ros2_controllers: r ω = sin θ V_x − cos θ V_y − R ω
            let ros = (th.sin() * v[0] - th.cos() * v[1] - 0.2 * v[2]) / 0.05;
            let ours = rotate(w.positions_m[i], w.directions[i], v) / w.radius_m;
            assert!((ros - ours).abs() < 1e-12, "wheel {i}: {ros} vs {ours}");
        }
    }

    #[test]
    fn a_mecanum_file_gives_the_wheel_speeds_ros_computes() {
        let text = "mecanum_drive_controller:\n  ros__parameters:\n    front_left_wheel_command_joint_name: fl\n    kinematics:\n      base_frame_offset: {x: 0.0, y: 0.0, theta: 0.0}\n      wheels_radius: 0.05\n      sum_of_robot_center_projection_on_X_Y_axis: 0.4\n";
        let w = import(text, "m.yaml").unwrap();
        assert_eq!(w.joints[0], "fl");
        let v = [0.3, -0.2, 1.1];
        let (r, k) = (0.05, 0.4);
        let ros = [(v[0] - v[1] - k * v[2]) / r, (v[0] + v[1] + k * v[2]) / r, (v[0] - v[1] + k * v[2]) / r, (v[0] + v[1] - k * v[2]) / r];
        for (i, want) in ros.iter().enumerate() {
            let ours = rotate(w.positions_m[i], w.directions[i], v) / w.radius_m;
            assert!((want - ours).abs() < 1e-12, "wheel {i}: {want} vs {ours}");
        }
        // and back
        let mut robot = RobotSpec::paper();
        robot.params.wheel_radius = w.radius_m;
        (robot.wheel_positions_m, robot.drive_directions) = (w.positions_m.clone(), w.directions.clone());
        let (y, _) = export(&robot, Controller::MecanumDrive, "m", 0.5).unwrap();
        let again = import(&y, "again.yaml").unwrap();
        assert!((again.radius_m - w.radius_m).abs() < 1e-15 && again.positions_m == w.positions_m, "{y}");
    }

    #[test]
    fn the_paper_robot_goes_out_and_comes_back_with_its_wheels_and_the_sense_said() {
        let paper = RobotSpec::paper();
        let (y, notes) = export(&paper, Controller::OmniWheelDrive, "omnitrack_base", 0.5).unwrap();
        assert!(notes.iter().any(|n| n.contains("wheel_1, wheel_2, wheel_3, wheel_4 drive anticlockwise")), "{notes:?}");
        assert!(notes[0].contains("not expressible") && y.contains("# note: not expressible"), "{y}");
        let w = import(&y, "exported.yaml").unwrap();
        for i in 0..4 {
            for a in 0..2 {
                assert!((w.positions_m[i][a] - paper.wheel_positions_m[i][a]).abs() < 1e-12, "{y}");
                // the same line, the other sense
                assert!((w.directions[i][a] + paper.drive_directions[i][a]).abs() < 1e-12);
            }
        }
        assert_eq!(w.radius_m, paper.params.wheel_radius);
        // a layout the controller cannot hold is refused, saying why
        let mut odd = RobotSpec::paper();
        odd.wheel_positions_m[2] = [-0.1, -0.25];
        let e = export(&odd, Controller::OmniWheelDrive, "x", 0.5).unwrap_err().to_string();
        assert!(e.contains("wheel 3") && e.contains("cannot be expressed"), "{e}");
        let e = export(&paper, Controller::MecanumDrive, "x", 0.5).unwrap_err().to_string();
        assert!(e.contains("not a mecanum wheel"), "{e}");
        for (bad, why) in [
            ("a: 1", "no omni_wheel_drive_controller"),
            ("x:\n  ros__parameters:\n    wheel_names: [a, b]\n    robot_radius: 0.2\n    wheel_radius: 0.05\n", "2 wheels"),
            ("x:\n  ros__parameters:\n    wheel_names: [a, b, c]\n    robot_radius: -1\n    wheel_radius: 0.05\n", "robot_radius = -1"),
            ("x: [", "not YAML"),
        ] {
            let e = format!("{:#}", import(bad, "bad.yaml").unwrap_err());
            assert!(e.contains(why), "{bad}: {e}");
        }
    }
}

//! Robot files: `configs/robots/*.toml`.

use std::path::Path;

use omnitrack_core::RobotParams;
use omnitrack_core::error::{Domain, check};
use omnitrack_sim::spec::robot::SUPPORTED_WHEEL_COUNTS;
use omnitrack_sim::{RobotSpec, SlipParams};
use serde::Deserialize;

use super::{ConfigError, invalid, parse, range_err, range_err_key, read_text};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    #[allow(dead_code)]
    description: Option<String>,
    body: BodyFile,
    wheels: WheelsFile,
    motor: MotorFile,
    friction: FrictionFile,
    #[serde(default)]
    contact: Option<SlipParams>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BodyFile {
    mass_kg: f64,
    inertia_kg_m2: f64,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum LayoutKind {
    Symmetric,
    Custom,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WheelsFile {
    radius_m: f64,
    layout: LayoutKind,
    count: Option<usize>,
    distance_m: Option<f64>,
    first_angle_deg: Option<f64>,
    wheel: Option<Vec<WheelEntry>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WheelEntry {
    x_m: f64,
    y_m: f64,
    drive_angle_deg: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MotorFile {
    gear_ratio: f64,
    armature_resistance_ohm: f64,
    k2_mnm_per_a: Option<f64>,
    k2_nm_per_a: Option<f64>,
    k3_v_per_rpm: Option<f64>,
    k3_v_s_per_rad: Option<f64>,
    j0_g_cm2: Option<f64>,
    j0_kg_m2: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FrictionFile {
    mu_t: f64,
    mu_f: f64,
}

/// One number of a robot file: the key, the runtime field it sets (of `RobotParams`, or of
/// `SlipParams` for `contact.…`), SI units per file unit, the file's unit, and what it means.
#[derive(Debug, Clone, Copy)]
pub struct RobotKey {
    /// The file's key, dotted.
    pub key: &'static str,
    /// The field of `RobotParams` (or, for `contact.…`, `SlipParams`) it sets.
    pub field: &'static str,
    /// SI units per file unit (`k3_v_per_rpm`: 60 / 2π).
    pub si_per_unit: f64,
    /// The file's unit ("" for dimensionless).
    pub unit: &'static str,
    /// What it is, for docs/CONFIG.md's table.
    pub meaning: &'static str,
}

const RPM: f64 = 60.0 / std::f64::consts::TAU;

/// Every number of a robot file: the parser reads `motor` and `friction` through it, range
/// errors name its key and unit, and the README's key table is made from it with the ranges of
/// `RobotParams::fields` and `SlipParams::fields` (a test checks the README matches).
pub const ROBOT_KEYS: &[RobotKey] = &[
    RobotKey { key: "body.mass_kg", field: "mass", si_per_unit: 1.0, unit: "kg", meaning: "m" },
    RobotKey {
        key: "body.inertia_kg_m2",
        field: "inertia_z",
        si_per_unit: 1.0,
        unit: "kg*m^2",
        meaning: "I_z about the vertical axis through the centre of gravity",
    },
    RobotKey { key: "wheels.radius_m", field: "wheel_radius", si_per_unit: 1.0, unit: "m", meaning: "R" },
    RobotKey { key: "motor.gear_ratio", field: "gear_ratio", si_per_unit: 1.0, unit: "", meaning: "n, motor turns per wheel turn" },
    RobotKey { key: "motor.armature_resistance_ohm", field: "armature_resistance", si_per_unit: 1.0, unit: "ohm", meaning: "R_a" },
    RobotKey {
        key: "motor.k2_mnm_per_a",
        field: "torque_constant",
        si_per_unit: 1e-3,
        unit: "mN*m/A",
        meaning: "torque constant k2 (or `motor.k2_nm_per_a`)",
    },
    RobotKey {
        key: "motor.k2_nm_per_a",
        field: "torque_constant",
        si_per_unit: 1.0,
        unit: "N*m/A",
        meaning: "torque constant k2 (or `motor.k2_mnm_per_a`)",
    },
    RobotKey {
        key: "motor.k3_v_per_rpm",
        field: "back_emf_constant",
        si_per_unit: RPM,
        unit: "V/rpm",
        meaning: "back-EMF constant k3 (or `motor.k3_v_s_per_rad`)",
    },
    RobotKey {
        key: "motor.k3_v_s_per_rad",
        field: "back_emf_constant",
        si_per_unit: 1.0,
        unit: "V*s/rad",
        meaning: "back-EMF constant k3 (or `motor.k3_v_per_rpm`)",
    },
    RobotKey {
        key: "motor.j0_g_cm2",
        field: "rotor_inertia",
        si_per_unit: 1e-7,
        unit: "g*cm^2",
        meaning: "motor + gear + wheel inertia at the motor shaft (or `motor.j0_kg_m2`)",
    },
    RobotKey {
        key: "motor.j0_kg_m2",
        field: "rotor_inertia",
        si_per_unit: 1.0,
        unit: "kg*m^2",
        meaning: "motor + gear + wheel inertia at the motor shaft (or `motor.j0_g_cm2`)",
    },
    RobotKey {
        key: "friction.mu_t",
        field: "hub_friction",
        si_per_unit: 1.0,
        unit: "N*m/(m/s)",
        meaning: "hub-direction friction, motor-shaft torque per contact-point speed (MODEL.md E9)",
    },
    RobotKey {
        key: "friction.mu_f",
        field: "roller_friction",
        si_per_unit: 1.0,
        unit: "N*m/(m/s)",
        meaning: "roller-direction friction, likewise",
    },
    RobotKey {
        key: "contact.floor_mu",
        field: "floor_mu",
        si_per_unit: 1.0,
        unit: "",
        meaning: "floor friction coefficient (slipping plant, slip-aware controller and planner; the whole `[contact]` table is optional)",
    },
    RobotKey {
        key: "contact.slip_speed_m_s",
        field: "slip_speed_m_s",
        si_per_unit: 1.0,
        unit: "m/s",
        meaning: "v_s of the traction law −μN σ(s/v_s), `contact.slip_law = \"tanh\"` (default) or `\"algebraic\"`",
    },
    RobotKey {
        key: "contact.cog_height_m",
        field: "cog_height_m",
        si_per_unit: 1.0,
        unit: "m",
        meaning: "centre of gravity above the floor: load transfer",
    },
    RobotKey {
        key: "contact.load_transfer_time_constant_s",
        field: "load_transfer_time_constant_s",
        si_per_unit: 1.0,
        unit: "s",
        meaning: "lag of the load transfer (default 0.02)",
    },
    RobotKey {
        key: "contact.roller_grip_ratio",
        field: "roller_grip_ratio",
        si_per_unit: 1.0,
        unit: "",
        meaning: "friction ellipse: roller axis over hub axis (default 1)",
    },
    RobotKey {
        key: "contact.armature_inductance_h",
        field: "armature_inductance_h",
        si_per_unit: 1.0,
        unit: "H",
        meaning: "L_a; 0 (default): quasi-static current",
    },
    RobotKey {
        key: "contact.current_limit_a",
        field: "current_limit_a",
        si_per_unit: 1.0,
        unit: "A",
        meaning: "driver current limit (default: none)",
    },
    RobotKey { key: "contact.gravity_m_s2", field: "gravity_m_s2", si_per_unit: 1.0, unit: "m/s^2", meaning: "g (default 9.81)" },
    RobotKey {
        key: "contact.edge_smoothing_m",
        field: "edge_smoothing_m",
        si_per_unit: 1.0,
        unit: "m",
        meaning: "rounding of an obstacle's first-contact kink (default 0.001)",
    },
];

/// [`ROBOT_KEYS`] as a Markdown table (`omnitrack keys`, and the README's): key, unit and
/// range, meaning. Ranges come from the runtime types' own field tables.
pub fn key_table() -> String {
    let mut domains: Vec<(&str, Domain)> = RobotParams::<f64>::paper().fields().iter().map(|f| (f.0, f.3)).collect();
    domains.extend(SlipParams::default().fields().iter().map(|f| (f.0, f.3)));
    let mut out = String::from("| key | unit, range | meaning |\n| --- | --- | --- |\n");
    for k in ROBOT_KEYS {
        let (_, d) = domains.iter().find(|(f, _)| *f == k.field).expect("every key sets a field with a domain");
        // a range the file states in its own unit (k3 in V/rpm): bounds converted back
        let d = match *d {
            Domain::Closed { min, max } => Domain::Closed { min: min / k.si_per_unit, max: max / k.si_per_unit },
            other => other,
        };
        let unit = if k.unit.is_empty() { String::new() } else { format!("{}, ", k.unit) };
        out.push_str(&format!("| `{}` | {unit}{} | {} |\n", k.key, d.interval(), k.meaning));
    }
    out
}

/// The table's entry for `key`.
fn entry(key: &str) -> &'static RobotKey {
    ROBOT_KEYS.iter().find(|k| k.key == key).expect("every key the parser reads is in ROBOT_KEYS")
}

/// The value, in SI, of one of two keys that give the same quantity in different units, and
/// the key that gave it.
fn one_of(file: &str, a: (Option<f64>, &'static str), b: (Option<f64>, &'static str)) -> Result<(f64, &'static str), ConfigError> {
    match (a.0, b.0) {
        (Some(v), None) => Ok((v * entry(a.1).si_per_unit, a.1)),
        (None, Some(v)) => Ok((v * entry(b.1).si_per_unit, b.1)),
        (Some(_), Some(_)) => Err(invalid(file, format!("give either `{}` or `{}`, not both", a.1, b.1))),
        (None, None) => Err(invalid(file, format!("missing field `{}` (or `{}`)", a.1, b.1))),
    }
}

/// Parses a robot file's text. `file` names it in errors.
pub fn robot_from_str(text: &str, file: &str) -> Result<RobotSpec, ConfigError> {
    super::expect_kind(text, file, "robot")?;
    let rf: RobotFile = parse(text, file)?;
    super::check_name(file, "name", rf.name.as_deref())?;
    let m = &rf.motor;
    let k2 = one_of(file, (m.k2_mnm_per_a, "motor.k2_mnm_per_a"), (m.k2_nm_per_a, "motor.k2_nm_per_a"))?;
    let k3 = one_of(file, (m.k3_v_per_rpm, "motor.k3_v_per_rpm"), (m.k3_v_s_per_rad, "motor.k3_v_s_per_rad"))?;
    let j0 = one_of(file, (m.j0_g_cm2, "motor.j0_g_cm2"), (m.j0_kg_m2, "motor.j0_kg_m2"))?;
    let params = RobotParams {
        mass: rf.body.mass_kg,
        inertia_z: rf.body.inertia_kg_m2,
        wheel_radius: rf.wheels.radius_m,
        gear_ratio: m.gear_ratio,
        armature_resistance: m.armature_resistance_ohm,
        torque_constant: k2.0,
        back_emf_constant: k3.0,
        rotor_inertia: j0.0,
        hub_friction: rf.friction.mu_t,
        roller_friction: rf.friction.mu_f,
    };
    if let Err(e) = params.validate() {
        // the core names its own fields; say the file's key (the one given), in the file's unit
        let given = [k2.1, k3.1, j0.1];
        let mut keys = ROBOT_KEYS.iter().filter(|k| k.field == e.field);
        let key = keys.clone().find(|k| given.contains(&k.key)).or_else(|| keys.next()).expect("every RobotParams field has a key");
        return Err(range_err_key(file, key.key.to_string(), e, key.si_per_unit, key.unit));
    }
    if let Some(c) = &rf.contact {
        c.validate().map_err(|e| range_err(file, "contact", e, 1.0, e.unit))?;
    }
    let (positions, dirs) = wheel_geometry(&rf.wheels, file)?;
    let contact = rf.contact;
    let spec = RobotSpec {
        contact,
        name: rf.name.unwrap_or_else(|| Path::new(file).file_stem().map_or("robot".into(), |s| s.to_string_lossy().into_owned())),
        params,
        wheel_positions_m: positions,
        drive_directions: dirs,
    };
    // a layout that cannot move the robot in x, y and rotation, said with the file's name
    spec.check_layout().map_err(|e| invalid(file, e.to_string()))?;
    Ok(spec)
}

type Geometry = (Vec<[f64; 2]>, Vec<[f64; 2]>);

fn wheel_geometry(w: &WheelsFile, file: &str) -> Result<Geometry, ConfigError> {
    let counts = format!("{} to {}", SUPPORTED_WHEEL_COUNTS.start(), SUPPORTED_WHEEL_COUNTS.end());
    match w.layout {
        LayoutKind::Symmetric => {
            if w.wheel.is_some() {
                return Err(invalid(
                    file,
                    "wheels: `wheel` entries belong to layout = \"custom\"; a symmetric layout takes count, distance_m, first_angle_deg",
                ));
            }
            let count = w.count.ok_or_else(|| invalid(file, "wheels: missing field `count` (layout = \"symmetric\")"))?;
            if !SUPPORTED_WHEEL_COUNTS.contains(&count) {
                return Err(invalid(file, format!("wheels.count = {count}: must be {counts}")));
            }
            let l = w.distance_m.ok_or_else(|| invalid(file, "wheels: missing field `distance_m` (layout = \"symmetric\")"))?;
            check("distance_m", l, "m", Domain::Positive).map_err(|e| range_err(file, "wheels", e, 1.0, "m"))?;
            let first = w.first_angle_deg.unwrap_or(0.0);
            check("first_angle_deg", first, "deg", Domain::Finite).map_err(|e| range_err(file, "wheels", e, 1.0, "deg"))?;
            Ok((0..count).map(|i| omnitrack_core::geometry::symmetric_wheel(i, count, l, first.to_radians())).unzip())
        }
        LayoutKind::Custom => {
            if w.count.is_some() || w.distance_m.is_some() || w.first_angle_deg.is_some() {
                return Err(invalid(
                    file,
                    "wheels: count, distance_m and first_angle_deg belong to layout = \"symmetric\"; a custom layout lists [[wheels.wheel]] entries",
                ));
            }
            let list = w.wheel.as_deref().unwrap_or(&[]);
            if !SUPPORTED_WHEEL_COUNTS.contains(&list.len()) {
                return Err(invalid(file, format!("wheels.wheel: {} entries given; must be {counts}", list.len())));
            }
            let mut pos = Vec::new();
            let mut dir = Vec::new();
            for (i, e) in list.iter().enumerate() {
                let pre = format!("wheels.wheel[{i}]");
                for (k, v) in [("x_m", e.x_m), ("y_m", e.y_m), ("drive_angle_deg", e.drive_angle_deg)] {
                    check(k, v, "", Domain::Finite).map_err(|er| range_err(file, &pre, er, 1.0, ""))?;
                }
                let a = e.drive_angle_deg.to_radians();
                pos.push([e.x_m, e.y_m]);
                dir.push([a.cos(), a.sin()]);
            }
            Ok((pos, dir))
        }
    }
}

/// Reads a robot file from disk.
pub fn load_robot(path: &Path) -> Result<RobotSpec, ConfigError> {
    let name = path.display().to_string();
    let text = read_text(path, &name)?;
    robot_from_str(&text, &name)
}

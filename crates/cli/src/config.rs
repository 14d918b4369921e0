//! Reading robots and scenarios from TOML files, converting to SI at the edge.
//!
//! Every error names the file and the key (`body.mass_kg`), and, for a bad value, the
//! allowed range. Unknown keys are errors: a misspelt key never silently falls back to a
//! default.

use std::path::{Path, PathBuf};

use omnitrack_core::error::{Domain, ParamError, check};
use omnitrack_core::nalgebra::Vector3;
use omnitrack_core::{
    Circle, CtlcGains, EkfConfig, FeedforwardForm, HeadingMode, ModelVariant, RobotParams, SaturationPolicy, SlipAwareGains, StraightLine,
    VoltageLimit,
};
use omnitrack_sim::run::scenario::SUPPORTED_WHEEL_COUNTS;
use omnitrack_sim::{
    ControlLaw, ControlTiming, ControllerSpec, EncoderConfig, FeedbackSpec, GyroConfig, Integrator, Obstacle, Patch, PlantSpec,
    PoseSensorConfig, Push, RobotSpec, Scenario, SegmentSpec, SensorConfig, SlipLaw, SlipParams, SupplyCheck, Terrain, TrajectorySpec,
};
use serde::Deserialize;
use serde::de::DeserializeOwned;

/// A config that cannot be used, with where and why.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {error}")]
    Read {
        /// The file.
        file: String,
        /// Why (said in the message, so not a `source`).
        error: std::io::Error,
    },
    /// Not TOML, or not the expected shape (unknown or missing key, wrong type).
    #[error("{file}{location}: {key}{message}")]
    Parse {
        /// The file.
        file: String,
        /// `:line:column`, when known.
        location: String,
        /// `key: `, when known.
        key: String,
        /// The parser's words.
        message: String,
    },
    /// A value outside its range.
    #[error("{file}: {key} = {value}: must be {domain}{unit}")]
    Range {
        /// The file.
        file: String,
        /// The key, dotted.
        key: String,
        /// The value as written.
        value: f64,
        /// " (unit)" or "".
        unit: String,
        /// The allowed range.
        domain: Domain,
    },
    /// Anything else wrong with the content.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
}

fn parse<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, ConfigError> {
    let to_err = |e: toml::de::Error, key: String| {
        let location = e
            .span()
            .map(|sp| {
                let before = &text[..sp.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!(":{line}:{col}")
            })
            .unwrap_or_default();
        ConfigError::Parse { file: file.to_string(), location, key, message: e.message().to_string() }
    };
    let de = toml::Deserializer::parse(text).map_err(|e| to_err(e, String::new()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let key = if path == "." || path.is_empty() { String::new() } else { format!("{path}: ") };
        to_err(e.into_inner(), key)
    })
}

/// A core range error `e` said in the file's terms: its `key` and its unit (`factor` SI per
/// file unit).
fn range_err_key(file: &str, key: String, e: ParamError, factor: f64, unit: &str) -> ConfigError {
    ConfigError::Range {
        file: file.to_string(),
        key,
        value: e.value / factor,
        unit: if unit.is_empty() { String::new() } else { format!(" ({unit})") },
        domain: e.domain,
    }
}

/// [`range_err_key`] for a key `prefix.field`.
fn range_err(file: &str, prefix: &str, e: ParamError, factor: f64, unit: &str) -> ConfigError {
    let key = if prefix.is_empty() { e.field.to_string() } else { format!("{prefix}.{}", e.field) };
    range_err_key(file, key, e, factor, unit)
}

fn invalid(file: &str, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid { file: file.to_string(), message: message.into() }
}

// ---------------------------------------------------------------------------------------
// Robot files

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
    contact: Option<ContactFile>,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum SlipLawName {
    #[default]
    Tanh,
    Algebraic,
}

/// The slipping plant's floor and contact parameters (all SI; see `omnitrack_sim::SlipParams`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ContactFile {
    floor_mu: f64,
    #[serde(default)]
    slip_law: SlipLawName,
    slip_speed_m_s: f64,
    cog_height_m: f64,
    #[serde(default)]
    load_transfer_time_constant_s: Option<f64>,
    #[serde(default)]
    roller_grip_ratio: Option<f64>,
    #[serde(default)]
    armature_inductance_h: Option<f64>,
    #[serde(default)]
    current_limit_a: Option<f64>,
    #[serde(default)]
    gravity_m_s2: Option<f64>,
    #[serde(default)]
    edge_smoothing_m: Option<f64>,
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

/// One of two keys that give the same quantity in different units: (value in SI, key used,
/// SI per file unit, file unit).
fn one_of(
    file: &str,
    a: (Option<f64>, &'static str, f64, &'static str),
    b: (Option<f64>, &'static str, f64, &'static str),
) -> Result<(f64, &'static str, f64, &'static str), ConfigError> {
    match (a.0, b.0) {
        (Some(v), None) => Ok((v * a.2, a.1, a.2, a.3)),
        (None, Some(v)) => Ok((v * b.2, b.1, b.2, b.3)),
        (Some(_), Some(_)) => Err(invalid(file, format!("give either `{}` or `{}`, not both", a.1, b.1))),
        (None, None) => Err(invalid(file, format!("missing field `{}` (or `{}`)", a.1, b.1))),
    }
}

/// Which kind of file `text` is, if it is plainly the other kind: a scenario has a
/// `[controller]` or `[trajectory]` table (or a `robot` key), a robot a `[motor]` table.
fn looks_like(text: &str) -> Option<&'static str> {
    let t: toml::Table = text.parse().ok()?;
    if t.contains_key("controller") || t.contains_key("trajectory") || t.get("robot").is_some_and(|v| v.is_str()) {
        Some("scenario")
    } else if t.contains_key("motor") && t.contains_key("wheels") {
        Some("robot")
    } else {
        None
    }
}

/// Parses a robot file's text. `file` names it in errors.
pub fn robot_from_str(text: &str, file: &str) -> Result<RobotSpec, ConfigError> {
    if looks_like(text) == Some("scenario") {
        return Err(invalid(
            file,
            "this is a scenario file (it has a [controller], [trajectory] or `robot` entry); a robot file is expected here (e.g. configs/robots/paper.toml)",
        ));
    }
    let rf: RobotFile = parse(text, file)?;
    let m = &rf.motor;
    let rpm = 60.0 / (2.0 * std::f64::consts::PI);
    let k2 = one_of(file, (m.k2_mnm_per_a, "motor.k2_mnm_per_a", 1e-3, "mN*m/A"), (m.k2_nm_per_a, "motor.k2_nm_per_a", 1.0, "N*m/A"))?;
    let k3 =
        one_of(file, (m.k3_v_per_rpm, "motor.k3_v_per_rpm", rpm, "V/rpm"), (m.k3_v_s_per_rad, "motor.k3_v_s_per_rad", 1.0, "V*s/rad"))?;
    let j0 = one_of(file, (m.j0_g_cm2, "motor.j0_g_cm2", 1e-7, "g*cm^2"), (m.j0_kg_m2, "motor.j0_kg_m2", 1.0, "kg*m^2"))?;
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
        // the core names its own fields; say the file's key, in the file's unit
        let (key, factor, unit) = match e.field {
            "mass" => ("body.mass_kg", 1.0, "kg"),
            "inertia_z" => ("body.inertia_kg_m2", 1.0, "kg*m^2"),
            "wheel_radius" => ("wheels.radius_m", 1.0, "m"),
            "gear_ratio" => ("motor.gear_ratio", 1.0, ""),
            "armature_resistance" => ("motor.armature_resistance_ohm", 1.0, "ohm"),
            "torque_constant" => (k2.1, k2.2, k2.3),
            "back_emf_constant" => (k3.1, k3.2, k3.3),
            "rotor_inertia" => (j0.1, j0.2, j0.3),
            "hub_friction" => ("friction.mu_t", 1.0, "N*m/(m/s)"),
            "roller_friction" => ("friction.mu_f", 1.0, "N*m/(m/s)"),
            other => (other, 1.0, ""),
        };
        return Err(range_err_key(file, key.to_string(), e, factor, unit));
    }
    let (positions, dirs) = wheel_geometry(&rf.wheels, file)?;
    let contact = match &rf.contact {
        None => None,
        Some(c) => {
            let d = SlipParams::default();
            let sp = SlipParams {
                floor_mu: c.floor_mu,
                slip_law: match c.slip_law {
                    SlipLawName::Tanh => SlipLaw::Tanh,
                    SlipLawName::Algebraic => SlipLaw::Algebraic,
                },
                slip_speed_m_s: c.slip_speed_m_s,
                cog_height_m: c.cog_height_m,
                load_transfer_time_constant_s: c.load_transfer_time_constant_s.unwrap_or(d.load_transfer_time_constant_s),
                roller_grip_ratio: c.roller_grip_ratio.unwrap_or(d.roller_grip_ratio),
                armature_inductance_h: c.armature_inductance_h.unwrap_or(d.armature_inductance_h),
                current_limit_a: c.current_limit_a.unwrap_or(d.current_limit_a),
                gravity_m_s2: c.gravity_m_s2.unwrap_or(d.gravity_m_s2),
                edge_smoothing_m: c.edge_smoothing_m.unwrap_or(d.edge_smoothing_m),
            };
            sp.validate().map_err(|e| range_err(file, "contact", e, 1.0, e.unit))?;
            Some(sp)
        }
    };
    Ok(RobotSpec {
        contact,
        name: rf.name.unwrap_or_else(|| Path::new(file).file_stem().map_or("robot".into(), |s| s.to_string_lossy().into_owned())),
        params,
        wheel_positions_m: positions,
        drive_directions: dirs,
    })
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

// ---------------------------------------------------------------------------------------
// Scenario files

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    description: Option<String>,
    robot: String,
    duration_s: f64,
    #[serde(default)]
    initial: InitialFile,
    trajectory: TrajectoryFile,
    controller: ControllerFile,
    plant: PlantFile,
    #[serde(default)]
    preflight: PreflightFile,
    #[serde(default)]
    feedback: Option<FeedbackFile>,
    #[serde(default)]
    bridge: Option<BridgeFile>,
    #[serde(default)]
    obstacle: Vec<ObstacleFile>,
    #[serde(default)]
    patch: Vec<PatchFile>,
    #[serde(default)]
    push: Vec<PushFile>,
}

/// `omnitrack control --stdio`'s settings.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BridgeFile {
    /// Control periods without a measurement line before the bridge answers 0 V, [1, 1e6].
    pub watchdog_periods: u32,
}

impl Default for BridgeFile {
    fn default() -> Self {
        Self { watchdog_periods: 50 }
    }
}

/// A scenario file read for the bridge: the scenario and its `[bridge]` settings.
pub fn load_bridge(path: &Path) -> Result<(Scenario, BridgeFile), ConfigError> {
    let s = load_scenario(path)?;
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Read { file: name.clone(), error })?;
    let sf: ScenarioFile = parse(&text, &name)?;
    let b = sf.bridge.unwrap_or_default();
    if !(1..=1_000_000).contains(&b.watchdog_periods) {
        return Err(invalid(&name, format!("bridge.watchdog_periods = {}: must be an integer in [1, 1000000]", b.watchdog_periods)));
    }
    Ok((s, b))
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum FeedbackKind {
    Truth,
    Odometry,
    Fused,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FeedbackFile {
    kind: FeedbackKind,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    slip_threshold_m_s: Option<f64>,
    #[serde(default)]
    compensate_slip: bool,
    #[serde(default)]
    estimate_odometry_scale: bool,
    #[serde(default)]
    encoder: Option<EncoderFile>,
    #[serde(default)]
    gyro: Option<GyroFile>,
    #[serde(default)]
    pose: Option<PoseFile>,
    #[serde(default)]
    estimator: Option<EstimatorFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EncoderFile {
    counts_per_motor_rev: f64,
    #[serde(default = "yes")]
    quadrature: bool,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GyroFile {
    noise_rad_s: f64,
    #[serde(default)]
    bias_rad_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseFile {
    rate_hz: f64,
    noise_m: f64,
    noise_rad: f64,
    #[serde(default)]
    latency_s: f64,
    #[serde(default)]
    dropout: f64,
    #[serde(default)]
    outlier_probability: f64,
    #[serde(default)]
    outlier_m: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EstimatorFile {
    #[serde(default)]
    twist_sigma: Option<[f64; 3]>,
    #[serde(default)]
    twist_sigma_per_speed: Option<[f64; 3]>,
    #[serde(default)]
    max_consecutive_rejections: Option<u32>,
    #[serde(default)]
    slip_inflation: Option<f64>,
    #[serde(default)]
    gate_chi2: Option<f64>,
    #[serde(default)]
    compensate_latency: Option<bool>,
}

/// The scenario's `[feedback]` table as a spec; errors name `feedback.…`.
fn feedback_from(fb: Option<&FeedbackFile>, f: &str) -> Result<FeedbackSpec, ConfigError> {
    let Some(fb) = fb else { return Ok(FeedbackSpec::Truth) };
    if fb.kind == FeedbackKind::Truth {
        if fb.encoder.is_some()
            || fb.gyro.is_some()
            || fb.pose.is_some()
            || fb.estimator.is_some()
            || fb.compensate_slip
            || fb.estimate_odometry_scale
        {
            return Err(invalid(
                f,
                "feedback: sensors, estimator, compensate_slip and estimate_odometry_scale belong to kind = \"odometry\" or \"fused\"",
            ));
        }
        return Ok(FeedbackSpec::Truth);
    }
    let enc = fb.encoder.as_ref().ok_or_else(|| invalid(f, "feedback: missing table [feedback.encoder] (odometry needs encoders)"))?;
    let sensors = SensorConfig {
        encoder: EncoderConfig { counts_per_motor_rev: enc.counts_per_motor_rev, quadrature: enc.quadrature },
        gyro: fb.gyro.as_ref().map(|g| GyroConfig { noise_rad_s: g.noise_rad_s, bias_rad_s: g.bias_rad_s }),
        pose: fb.pose.as_ref().map(|p| PoseSensorConfig {
            rate_hz: p.rate_hz,
            noise_m: p.noise_m,
            noise_rad: p.noise_rad,
            latency_s: p.latency_s,
            dropout: p.dropout,
            outlier_probability: p.outlier_probability,
            outlier_m: p.outlier_m,
        }),
        seed: fb.seed,
    };
    sensors.validate().map_err(|e| range_err(f, "feedback", e, 1.0, e.unit))?;
    let slip_threshold_m_s = fb.slip_threshold_m_s.unwrap_or(0.05);
    check("slip_threshold_m_s", slip_threshold_m_s, "m/s", Domain::Positive).map_err(|e| range_err(f, "feedback", e, 1.0, "m/s"))?;
    match fb.kind {
        FeedbackKind::Odometry => {
            if fb.pose.is_some() || fb.estimator.is_some() || fb.estimate_odometry_scale {
                return Err(invalid(
                    f,
                    "feedback: [feedback.pose], [feedback.estimator] and estimate_odometry_scale need kind = \"fused\"; odometry uses the encoders (and a gyro, if given) alone",
                ));
            }
            Ok(FeedbackSpec::Odometry { sensors, slip_threshold_m_s, compensate_slip: fb.compensate_slip })
        }
        _ => {
            let est = fb.estimator.as_ref();
            let pose = sensors.pose.ok_or_else(|| invalid(f, "feedback: kind = \"fused\" needs a [feedback.pose] sensor"))?;
            let d = omnitrack_sim::sensing::feedback::example_ekf();
            let ekf = EkfConfig {
                // defaults: the estimator tuning of docs/ESTIMATION.md, one copy (it is the preset)
                twist_sigma: est.and_then(|e| e.twist_sigma).map_or(d.twist_sigma, Vector3::from),
                twist_sigma_per_speed: est.and_then(|e| e.twist_sigma_per_speed).map_or(d.twist_sigma_per_speed, Vector3::from),
                max_consecutive_rejections: est.and_then(|e| e.max_consecutive_rejections).unwrap_or(d.max_consecutive_rejections),
                slip_inflation: est.and_then(|e| e.slip_inflation).unwrap_or(d.slip_inflation),
                pose_sigma: Vector3::new(pose.noise_m.max(1e-6), pose.noise_m.max(1e-6), pose.noise_rad.max(1e-6)),
                gate_chi2: est.and_then(|e| e.gate_chi2).unwrap_or(d.gate_chi2),
                compensate_latency: est.and_then(|e| e.compensate_latency).unwrap_or(true),
            };
            ekf.validate().map_err(|e| range_err(f, "feedback.estimator", e, 1.0, ""))?;
            Ok(FeedbackSpec::Fused {
                sensors,
                slip_threshold_m_s,
                ekf,
                compensate_slip: fb.compensate_slip,
                estimate_odometry_scale: fb.estimate_odometry_scale,
            })
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    center_m: [f64; 2],
    size_m: [f64; 2],
    height_m: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PatchFile {
    center_m: [f64; 2],
    size_m: [f64; 2],
    mu: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PushFile {
    start_s: f64,
    #[serde(default)]
    duration_s: Option<f64>,
    #[serde(default)]
    force_world_n: Option<[f64; 2]>,
    #[serde(default)]
    impulse_world_n_s: Option<[f64; 2]>,
    #[serde(default)]
    point_body_m: [f64; 2],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentFile {
    at_s: f64,
    u_v: Vec<f64>,
    #[serde(default)]
    ramp_s: f64,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct InitialFile {
    #[serde(default)]
    pose: [f64; 3],
    #[serde(default)]
    twist_body: [f64; 3],
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum HeadingKind {
    #[default]
    Fixed,
    AlongPath,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
enum TrajectoryFile {
    Circle {
        radius_m: f64,
        angular_rate_rad_s: f64,
        #[serde(default)]
        center_m: [f64; 2],
        #[serde(default)]
        heading: HeadingKind,
        #[serde(default)]
        heading_rad: Option<f64>,
    },
    Line {
        #[serde(default)]
        start_pose: Option<[f64; 3]>,
        #[serde(default)]
        direction_rad: f64,
        speed_m_s: f64,
        ramp_s: f64,
    },
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum VariantName {
    NoSlip,
    Paper,
    Consistent,
}

impl From<VariantName> for ModelVariant {
    fn from(v: VariantName) -> Self {
        match v {
            VariantName::NoSlip => ModelVariant::NoSlip,
            VariantName::Paper => ModelVariant::Paper,
            VariantName::Consistent => ModelVariant::Consistent,
        }
    }
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum FormName {
    #[default]
    Exact,
    AsPrinted,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum TimingName {
    #[default]
    Sampled,
    Continuous,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum SaturationName {
    #[default]
    Clip,
    Scale,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum ControllerKind {
    #[default]
    Ctlc,
    SlipAware,
    OpenLoop,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerFile {
    #[serde(default)]
    kind: ControllerKind,
    #[serde(default)]
    model: Option<VariantName>,
    #[serde(default)]
    kp: Option<[f64; 3]>,
    #[serde(default)]
    kv: Option<[f64; 3]>,
    #[serde(default)]
    ki: Option<[f64; 3]>,
    #[serde(default)]
    observer_bandwidth_rad_s: Option<f64>,
    #[serde(default)]
    damping_memory_s: Option<f64>,
    #[serde(default)]
    traction: Option<bool>,
    #[serde(default)]
    slip_threshold_m_s: Option<f64>,
    #[serde(default)]
    estimate_mu: Option<bool>,
    #[serde(default)]
    segment: Vec<SegmentFile>,
    #[serde(default)]
    feedforward: FormName,
    #[serde(default)]
    timing: TimingName,
    period_s: f64,
    voltage_limit_v: f64,
    #[serde(default)]
    saturation: SaturationName,
    #[serde(default)]
    robot: Option<String>,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum PlantKind {
    #[default]
    Model,
    Slipping,
}

fn one() -> usize {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantFile {
    #[serde(default)]
    kind: PlantKind,
    #[serde(default)]
    model: Option<VariantName>,
    #[serde(default = "one")]
    substeps: usize,
    #[serde(default)]
    integrator: Option<IntegratorName>,
    #[serde(default)]
    rtol: Option<f64>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum IntegratorName {
    Rk4,
    SemiImplicitEuler,
    RosenbrockW2,
    RosenbrockW2Adaptive,
    DormandPrince,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum SupplyName {
    #[default]
    Error,
    Warn,
    Off,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct PreflightFile {
    #[serde(default)]
    supply: SupplyName,
}

/// Where a scenario's robot files come from: the file system, or (for the shipped
/// scenarios) text compiled into the program.
pub trait Source {
    /// The text of `path` (relative paths are relative to the scenario's folder), and the
    /// name to use for it in messages.
    fn read(&self, path: &str) -> Result<(String, String), ConfigError>;
}

/// Files relative to a folder.
pub struct Folder(pub PathBuf);

impl Source for Folder {
    fn read(&self, path: &str) -> Result<(String, String), ConfigError> {
        let p = self.0.join(path);
        let name = p.display().to_string();
        let text = std::fs::read_to_string(&p).map_err(|error| ConfigError::Read { file: name.clone(), error })?;
        Ok((text, name))
    }
}

/// Reads a robot file from disk.
pub fn load_robot(path: &Path) -> Result<RobotSpec, ConfigError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Read { file: name.clone(), error })?;
    robot_from_str(&text, &name)
}

/// Reads a scenario file from disk; its robot paths are relative to its folder.
pub fn load_scenario(path: &Path) -> Result<Scenario, ConfigError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Read { file: name.clone(), error })?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    scenario_from_str(&text, &name, &Folder(dir))
}

/// Parses a scenario's text. `file` names it in errors; `source` gives its robot files.
pub fn scenario_from_str(text: &str, file: &str, source: &dyn Source) -> Result<Scenario, ConfigError> {
    if looks_like(text) == Some("robot") {
        return Err(invalid(
            file,
            "this is a robot file (it has [motor] and [wheels] tables); a scenario file is expected here (e.g. configs/scenarios/fig5.toml)",
        ));
    }
    let sf: ScenarioFile = parse(text, file)?;
    let f = file;
    let (rtext, rname) = source.read(&sf.robot)?;
    let robot = robot_from_str(&rtext, &rname)?;
    let controller_robot = match &sf.controller.robot {
        Some(p) => {
            let (t, n) = source.read(p)?;
            Some(robot_from_str(&t, &n)?)
        }
        None => None,
    };
    check("duration_s", sf.duration_s, "s", Domain::Positive).map_err(|e| range_err(f, "", e, 1.0, "s"))?;
    for (i, v) in sf.initial.pose.iter().enumerate() {
        check(["pose[0]", "pose[1]", "pose[2]"][i], *v, "", Domain::Finite).map_err(|e| range_err(f, "initial", e, 1.0, ""))?;
    }
    for (i, v) in sf.initial.twist_body.iter().enumerate() {
        check(["twist_body[0]", "twist_body[1]", "twist_body[2]"][i], *v, "", Domain::Finite)
            .map_err(|e| range_err(f, "initial", e, 1.0, ""))?;
    }
    let initial_pose = Vector3::from(sf.initial.pose);
    let trajectory = match sf.trajectory {
        TrajectoryFile::Circle { radius_m, angular_rate_rad_s, center_m, heading, heading_rad } => {
            let mode = match (heading, heading_rad) {
                (HeadingKind::Fixed, h) => HeadingMode::Fixed(h.unwrap_or(0.0)),
                (HeadingKind::AlongPath, None) => HeadingMode::AlongPath,
                (HeadingKind::AlongPath, Some(_)) => {
                    return Err(invalid(
                        f,
                        "trajectory: heading_rad goes with heading = \"fixed\"; along-path sets the heading to omega*t",
                    ));
                }
            };
            TrajectorySpec::Circle(
                Circle::new(center_m, radius_m, angular_rate_rad_s, mode).map_err(|e| range_err(f, "trajectory", e, 1.0, e.unit))?,
            )
        }
        TrajectoryFile::Line { start_pose, direction_rad, speed_m_s, ramp_s } => {
            let start = start_pose.map(Vector3::from).unwrap_or(initial_pose);
            TrajectorySpec::Line(
                StraightLine::new(start, direction_rad, speed_m_s, ramp_s).map_err(|e| range_err(f, "trajectory", e, 1.0, e.unit))?,
            )
        }
    };
    let c = &sf.controller;
    check("period_s", c.period_s, "s", Domain::Closed { min: 1e-7, max: sf.duration_s })
        .map_err(|e| range_err(f, "controller", e, 1.0, "s"))?;
    let policy = match c.saturation {
        SaturationName::Clip => SaturationPolicy::Clip,
        SaturationName::Scale => SaturationPolicy::Scale,
    };
    let limit = if c.voltage_limit_v == f64::INFINITY {
        VoltageLimit::unlimited()
    } else {
        VoltageLimit::new(c.voltage_limit_v, policy)
            .map_err(|e| range_err_key(f, "controller.voltage_limit_v".into(), e, 1.0, "V; or inf for no limit"))?
    };
    if !(1..=10_000).contains(&sf.plant.substeps) {
        return Err(invalid(f, format!("plant.substeps = {}: must be an integer in [1, 10000]", sf.plant.substeps)));
    }
    // defaults chosen on evidence (docs/INTEGRATORS.md): RK4 for the smooth model plant,
    // Dormand-Prince at rtol 1e-3 for the stiff, event-laden slipping plant
    let default_integrator = match sf.plant.kind {
        PlantKind::Model => IntegratorName::Rk4,
        PlantKind::Slipping => IntegratorName::DormandPrince,
    };
    let integrator = match (sf.plant.integrator.unwrap_or(default_integrator), sf.plant.rtol) {
        (IntegratorName::Rk4, None) => Integrator::Rk4,
        (IntegratorName::SemiImplicitEuler, None) => Integrator::SemiImplicitEuler,
        (IntegratorName::RosenbrockW2, None) => Integrator::RosenbrockW2,
        (IntegratorName::DormandPrince, rtol) => {
            let rtol = rtol.unwrap_or(1e-3);
            check("rtol", rtol, "", Domain::Closed { min: 1e-13, max: 0.1 }).map_err(|e| range_err(f, "plant", e, 1.0, ""))?;
            Integrator::DormandPrince45 { rtol }
        }
        (IntegratorName::RosenbrockW2Adaptive, rtol) => {
            let rtol = rtol.unwrap_or(1e-4);
            check("rtol", rtol, "", Domain::Closed { min: 1e-13, max: 0.1 }).map_err(|e| range_err(f, "plant", e, 1.0, ""))?;
            Integrator::RosenbrockW2Adaptive { rtol }
        }
        (_, Some(_)) => return Err(invalid(f, "plant.rtol goes with integrator = \"dormand-prince\"")),
    };
    let timing = match c.timing {
        TimingName::Sampled => ControlTiming::Sampled { period_s: c.period_s, substeps: sf.plant.substeps, integrator },
        TimingName::Continuous => {
            if sf.plant.integrator.is_some_and(|i| i != IntegratorName::Rk4) {
                return Err(invalid(
                    f,
                    "plant.integrator: a continuous controller is integrated with RK4 (its stages are where the controller runs)",
                ));
            }
            if sf.plant.substeps != 1 {
                return Err(invalid(
                    f,
                    "plant.substeps: a continuous controller runs at every integrator step; give controller.period_s as the step and leave substeps at 1",
                ));
            }
            ControlTiming::Continuous { step_s: c.period_s }
        }
    };
    let steps = sf.duration_s / c.period_s;
    if steps > 1e8 {
        return Err(invalid(f, format!("duration_s / controller.period_s = {steps:.3e} samples: at most 1e8")));
    }
    let slip_aware_keys = c.ki.is_some()
        || c.observer_bandwidth_rad_s.is_some()
        || c.damping_memory_s.is_some()
        || c.traction.is_some()
        || c.slip_threshold_m_s.is_some()
        || c.estimate_mu.is_some();
    if slip_aware_keys && c.kind != ControllerKind::SlipAware {
        return Err(invalid(
            f,
            "controller: ki, observer_bandwidth_rad_s, damping_memory_s, traction, slip_threshold_m_s and estimate_mu belong to kind = \"slip-aware\"",
        ));
    }
    let law = match c.kind {
        ControllerKind::SlipAware => slip_aware_from(c, f, &robot, controller_robot, c.period_s)?,
        ControllerKind::Ctlc => {
            if !c.segment.is_empty() {
                return Err(invalid(f, "controller.segment: voltage segments belong to kind = \"open-loop\""));
            }
            let need = |what: &str| invalid(f, format!("controller: missing field `{what}` (kind = \"ctlc\")"));
            let model = c.model.ok_or_else(|| need("model"))?;
            let kp = c.kp.ok_or_else(|| need("kp"))?;
            let kv = c.kv.ok_or_else(|| need("kv"))?;
            for i in 0..3 {
                check(["kp[0]", "kp[1]", "kp[2]"][i], kp[i], "1/s^2", Domain::Positive)
                    .map_err(|e| range_err(f, "controller", e, 1.0, "1/s^2"))?;
                check(["kv[0]", "kv[1]", "kv[2]"][i], kv[i], "1/s", Domain::Positive)
                    .map_err(|e| range_err(f, "controller", e, 1.0, "1/s"))?;
            }
            ControlLaw::Ctlc {
                variant: model.into(),
                gains: CtlcGains { kp: Vector3::from(kp), kv: Vector3::from(kv) },
                form: match c.feedforward {
                    FormName::Exact => FeedforwardForm::Exact,
                    FormName::AsPrinted => FeedforwardForm::AsPrinted,
                },
                robot: controller_robot.map(Box::new),
            }
        }
        ControllerKind::OpenLoop => {
            if c.model.is_some() || c.kp.is_some() || c.kv.is_some() || controller_robot.is_some() {
                return Err(invalid(
                    f,
                    "controller: model, kp, kv and robot belong to kind = \"ctlc\"; an open loop takes [[controller.segment]] entries",
                ));
            }
            let n = robot.wheel_count();
            let mut segments = Vec::new();
            let mut earliest = 0.0;
            for (i, g) in c.segment.iter().enumerate() {
                let pre = format!("controller.segment[{i}]");
                if g.u_v.len() != n {
                    return Err(invalid(f, format!("{pre}.u_v: {} voltages given for a robot with {n} wheels", g.u_v.len())));
                }
                check("at_s", g.at_s, "s", Domain::Closed { min: earliest, max: 1e9 })
                    .map_err(|e| range_err(f, &pre, e, 1.0, "s; segments in time order, each after the previous ramp"))?;
                check("ramp_s", g.ramp_s, "s", Domain::NonNegative).map_err(|e| range_err(f, &pre, e, 1.0, "s"))?;
                for u in &g.u_v {
                    check("u_v", *u, "V", Domain::Finite).map_err(|e| range_err(f, &pre, e, 1.0, "V"))?;
                }
                earliest = g.at_s + g.ramp_s;
                segments.push(SegmentSpec { at_s: g.at_s, u_v: g.u_v.clone(), ramp_s: g.ramp_s });
            }
            ControlLaw::OpenLoop { segments }
        }
    };
    let terrain = terrain_from(&sf, f, robot.params.wheel_radius)?;
    let plant = match sf.plant.kind {
        PlantKind::Model => {
            let variant = sf.plant.model.ok_or_else(|| invalid(f, "plant: missing field `model` (kind = \"model\")"))?;
            if terrain != Terrain::default() {
                return Err(invalid(f, "obstacles, patches and pushes need the slipping plant: set plant.kind = \"slipping\""));
            }
            PlantSpec::Model { variant: variant.into() }
        }
        PlantKind::Slipping => {
            if sf.plant.model.is_some() {
                return Err(invalid(
                    f,
                    "plant.model: the slipping plant is not a model variant; remove `model` (its floor and contact come from the robot's [contact] table)",
                ));
            }
            let slip = robot
                .contact
                .ok_or_else(|| invalid(f, format!("plant.kind = \"slipping\" needs a [contact] table in the robot file {}", sf.robot)))?;
            PlantSpec::Slipping { slip, terrain }
        }
    };
    let feedback = feedback_from(sf.feedback.as_ref(), f)?;
    if feedback != FeedbackSpec::Truth && matches!(timing, ControlTiming::Continuous { .. }) {
        return Err(invalid(f, "feedback: a continuous controller needs kind = \"truth\" (sensors sample at the control period)"));
    }
    let scenario = Scenario {
        feedback,
        name: sf
            .name
            .clone()
            .unwrap_or_else(|| Path::new(file).file_stem().map_or("scenario".into(), |s| s.to_string_lossy().into_owned())),
        description: sf.description.clone().unwrap_or_default(),
        robot,
        plant,
        controller: ControllerSpec { law, limit },
        trajectory,
        initial_pose_world: initial_pose,
        initial_twist_body: Vector3::from(sf.initial.twist_body),
        duration_s: sf.duration_s,
        timing,
        supply_check: match sf.preflight.supply {
            SupplyName::Error => SupplyCheck::Error,
            SupplyName::Warn => SupplyCheck::Warn,
            SupplyName::Off => SupplyCheck::Off,
        },
    };
    Ok(scenario)
}

/// The scenario's obstacles, patches and pushes, each checked, errors naming its index.
/// `[controller] kind = "slip-aware"`: the CTLC's gains and model plus the observer, the
/// adaptation and (from the controller's robot's `[contact]` table) what it believes of the floor.
fn slip_aware_from(
    c: &ControllerFile,
    f: &str,
    robot: &RobotSpec,
    own: Option<RobotSpec>,
    period_s: f64,
) -> Result<ControlLaw, ConfigError> {
    if !c.segment.is_empty() {
        return Err(invalid(f, "controller.segment: voltage segments belong to kind = \"open-loop\""));
    }
    if c.feedforward != FormName::Exact {
        return Err(invalid(f, "controller.feedforward: the slip-aware controller always uses the exact feedforward"));
    }
    let d = SlipAwareGains::<f64>::default_gains();
    let kp = c.kp.unwrap_or(d.kp.into());
    let kv = c.kv.unwrap_or(d.kv.into());
    let ki = c.ki.unwrap_or(d.ki.into());
    for i in 0..3 {
        check(["kp[0]", "kp[1]", "kp[2]"][i], kp[i], "1/s^2", Domain::Positive).map_err(|e| range_err(f, "controller", e, 1.0, "1/s^2"))?;
        check(["kv[0]", "kv[1]", "kv[2]"][i], kv[i], "1/s", Domain::Positive).map_err(|e| range_err(f, "controller", e, 1.0, "1/s"))?;
        check(["ki[0]", "ki[1]", "ki[2]"][i], ki[i], "1/s^3", Domain::NonNegative)
            .map_err(|e| range_err(f, "controller", e, 1.0, "1/s^3"))?;
    }
    let beta = c.observer_bandwidth_rad_s.unwrap_or(d.observer_bandwidth_rad_s);
    // the observer's Euler step is stable for β T < 2; keep it well inside, β T ≤ 0.5
    check("observer_bandwidth_rad_s", beta, "rad/s", Domain::Closed { min: 0.0, max: 0.5 / period_s })
        .map_err(|e| range_err(f, "controller", e, 1.0, "rad/s; at most 0.5 / period_s"))?;
    let memory = c.damping_memory_s.unwrap_or(d.damping_memory_s);
    check("damping_memory_s", memory, "s", Domain::Closed { min: 0.0, max: 1e6 })
        .map_err(|e| range_err(f, "controller", e, 1.0, "s; 0 for no adaptation"))?;
    let gains = SlipAwareGains { kp: kp.into(), kv: kv.into(), ki: ki.into(), observer_bandwidth_rad_s: beta, damping_memory_s: memory };
    let threshold = c.slip_threshold_m_s.unwrap_or(0.05);
    check("slip_threshold_m_s", threshold, "m/s", Domain::Closed { min: 1e-6, max: 10.0 })
        .map_err(|e| range_err(f, "controller", e, 1.0, "m/s"))?;
    let mine = own.as_ref().unwrap_or(robot);
    let traction = if c.traction.unwrap_or(true) {
        let contact = mine.contact.ok_or_else(|| {
            invalid(
                f,
                format!(
                    "controller: traction = true (the default) needs a [contact] table in the controller's robot file ({}); add one or set traction = false",
                    mine.name
                ),
            )
        })?;
        Some(contact.traction_model(threshold, c.estimate_mu.unwrap_or(false)))
    } else {
        if c.estimate_mu == Some(true) {
            return Err(invalid(f, "controller.estimate_mu needs traction = true"));
        }
        None
    };
    Ok(ControlLaw::SlipAware {
        variant: c.model.map(Into::into).unwrap_or(ModelVariant::Consistent),
        gains,
        traction,
        robot: own.map(Box::new),
    })
}

fn terrain_from(sf: &ScenarioFile, f: &str, wheel_radius_m: f64) -> Result<Terrain, ConfigError> {
    let mut t = Terrain::default();
    let indexed = |kind: &str, i: usize, e: ParamError| {
        let field = e.field.split('.').nth(1).unwrap_or(e.field).to_string();
        let unit = e.unit;
        range_err_key(f, format!("{kind}[{i}].{field}"), e, 1.0, unit)
    };
    for (i, o) in sf.obstacle.iter().enumerate() {
        let ob = Obstacle { center_m: o.center_m, size_m: o.size_m, height_m: o.height_m };
        Terrain { obstacles: vec![ob], ..Default::default() }.validate(wheel_radius_m).map_err(|e| indexed("obstacle", i, e))?;
        t.obstacles.push(ob);
    }
    for (i, p) in sf.patch.iter().enumerate() {
        let pa = Patch { center_m: p.center_m, size_m: p.size_m, mu: p.mu };
        Terrain { patches: vec![pa], ..Default::default() }.validate(wheel_radius_m).map_err(|e| indexed("patch", i, e))?;
        t.patches.push(pa);
    }
    for (i, p) in sf.push.iter().enumerate() {
        let duration = p.duration_s.unwrap_or(0.005);
        let force = match (p.force_world_n, p.impulse_world_n_s) {
            (Some(fw), None) => fw,
            (None, Some(j)) => [j[0] / duration, j[1] / duration],
            _ => {
                return Err(invalid(
                    f,
                    format!(
                        "push[{i}]: give either force_world_n (N, over duration_s) or impulse_world_n_s (N*s, spread over duration_s, default 5 ms)"
                    ),
                ));
            }
        };
        let pu = Push { start_s: p.start_s, duration_s: duration, force_world_n: force, point_body_m: p.point_body_m };
        Terrain { pushes: vec![pu], ..Default::default() }.validate(wheel_radius_m).map_err(|e| indexed("push", i, e))?;
        t.pushes.push(pu);
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER: &str = include_str!("../../../configs/robots/paper.toml");

    #[test]
    fn paper_robot_file_gives_the_paper_parameters() {
        let r = robot_from_str(PAPER, "paper.toml").unwrap();
        let want = RobotSpec::paper();
        assert_eq!(r.wheel_count(), 4);
        let fields = r.params.fields();
        for (i, (name, v, _, _)) in want.params.fields().into_iter().enumerate() {
            assert!((fields[i].1 - v).abs() <= 1e-12 * v.abs(), "{name}: {} vs {v}", fields[i].1);
        }
        for i in 0..4 {
            for k in 0..2 {
                assert!((r.wheel_positions_m[i][k] - want.wheel_positions_m[i][k]).abs() < 1e-12);
                assert!((r.drive_directions[i][k] - want.drive_directions[i][k]).abs() < 1e-12);
            }
        }
    }

    fn shipped(name: &str) -> Scenario {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios");
        load_scenario(&dir.join(name)).unwrap()
    }

    #[test]
    fn a_fused_scenario_without_estimator_table_gets_the_documented_tuning() {
        // one copy of the defaults: the config reader once said 0.01 rad/s for the heading's
        // twist noise where the preset (docs/ESTIMATION.md) says 0.003
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios");
        let text = std::fs::read_to_string(dir.join("fig5_fused.toml")).unwrap();
        let cut = &text[..text.find("[feedback.estimator]").unwrap()];
        let s = scenario_from_str(cut, "fig5_fused.toml", &Folder(dir)).unwrap();
        let FeedbackSpec::Fused { ekf, .. } = s.feedback else { panic!("fused") };
        assert_eq!(ekf, omnitrack_sim::sensing::feedback::example_ekf());
    }

    #[test]
    fn shipped_fig5_and_fig7_files_are_the_presets_the_benchmarks_run() {
        use omnitrack_sim::run::scenario as sc;
        for (file, preset) in [
            ("fig5.toml", sc::fig5()),
            ("fig7.toml", sc::fig7(ModelVariant::Consistent)),
            ("fig5_slip_aware.toml", sc::fig5_slip_aware()),
            ("fig7_slip_aware.toml", sc::fig7_slip_aware()),
            ("fig7_slip_aware_fused.toml", sc::fig7_slip_aware_fused()),
        ] {
            let mut s = shipped(file);
            assert_eq!(s.name, preset.name);
            s.description = preset.description.clone();
            s.robot.name = preset.robot.name.clone();
            // the file's robot is read from paper.toml; equal to the preset's to rounding of the unit conversions
            for ((a, va, _, _), (_, vb, _, _)) in s.robot.params.fields().into_iter().zip(preset.robot.params.fields()) {
                assert!((va - vb).abs() <= 1e-12 * vb.abs(), "{file}: {a}");
            }
            s.robot.params = preset.robot.params;
            for (p, q) in s.robot.wheel_positions_m.iter_mut().zip(&preset.robot.wheel_positions_m) {
                assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
                *p = *q;
            }
            for (p, q) in s.robot.drive_directions.iter_mut().zip(&preset.robot.drive_directions) {
                assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
                *p = *q;
            }
            assert_eq!(s, preset, "{file} and its preset in omnitrack-sim have drifted apart");
        }
        // the fused scenario's sensors and tuning are the presets tests and benchmarks use
        assert_eq!(shipped("fig5_fused.toml").feedback, omnitrack_sim::sensing::feedback::example_fused(1));
    }

    fn err(text: &str) -> String {
        robot_from_str(text, "r.toml").unwrap_err().to_string()
    }

    #[test]
    fn robot_errors_name_file_key_and_range() {
        let e = err(&PAPER.replace("mass_kg = 20.0", "mass_kg = -20.0"));
        assert!(e.contains("r.toml: body.mass_kg = -20: must be a finite number > 0"), "{e}");
        let e = err(&PAPER.replace("k3_v_per_rpm = 0.0038", "k3_v_per_rpm = -0.0038"));
        assert!(e.contains("motor.k3_v_per_rpm = -0.0038"), "{e}");
        let e = err(&PAPER.replace("mass_kg = 20.0", "mass_kg = \"heavy\""));
        assert!(e.contains("body.mass_kg") && e.contains("invalid type"), "{e}");
        let e = err(&PAPER.replace("mass_kg = 20.0", "mass_kg = 20.0\ncolour = \"red\""));
        assert!(e.contains("unknown field `colour`"), "{e}");
        let e = err(&PAPER.replace("k2_mnm_per_a = 36.4", ""));
        assert!(e.contains("missing field `motor.k2_mnm_per_a` (or `motor.k2_nm_per_a`)"), "{e}");
        let e = err(&PAPER.replace("mu_t = 0.38", "mu_t = nan"));
        assert!(e.contains("friction.mu_t = NaN"), "{e}");
    }
}

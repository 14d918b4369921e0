//! Scenario files: `configs/scenarios/*.toml`. The `[controller]` and `[feedback]` tables are
//! read by their own modules.

use std::path::Path;

use omnitrack_core::ModelVariant;
use omnitrack_core::ParamError;
use omnitrack_core::error::{Domain, check};
use omnitrack_core::nalgebra::Vector3;
use omnitrack_sim::{
    ControlTiming, ControllerSpec, FeedbackSpec, Integrator, Obstacle, Patch, PlantSpec, Push, RobotSpec, Scenario, SupplyCheck, Terrain,
};
use serde::Deserialize;

use super::controller::{self, TimingName};
use super::feedback;
use super::robot::robot_from_str;
use super::trajectory::{TrajectoryFile, trajectory_from};
use super::{ConfigError, Folder, Source, invalid, parse, range_err, range_err_key, read_text};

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
    controller: controller::ControllerFile,
    plant: PlantFile,
    #[serde(default)]
    preflight: PreflightFile,
    #[serde(default)]
    feedback: Option<feedback::FeedbackFile>,
    #[serde(default)]
    bridge: Option<BridgeFile>,
    #[serde(default)]
    obstacle: Vec<Obstacle>,
    #[serde(default)]
    patch: Vec<Patch>,
    #[serde(default)]
    push: Vec<PushFile>,
}

/// `omnitrack control --stdio`'s settings: the runtime type, read straight from `[bridge]`.
pub use omnitrack_sim::bridge::BridgeSettings as BridgeFile;

/// A scenario file read for the bridge: the scenario and its `[bridge]` settings.
pub fn load_bridge(path: &Path) -> Result<(Scenario, BridgeFile), ConfigError> {
    let s = load_scenario(path)?;
    let name = path.display().to_string();
    let text = read_text(path, &name)?;
    let sf: ScenarioFile = parse(&text, &name)?;
    let b = sf.bridge.unwrap_or_default();
    b.validate().map_err(|e| range_err(&name, "bridge", e, 1.0, e.unit))?;
    Ok((s, b))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PushFile {
    start_s: f64,
    #[serde(default)]
    duration_s: Option<f64>,
    #[serde(default, deserialize_with = "omnitrack_sim::de::option_array")]
    force_world_n: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "omnitrack_sim::de::option_array")]
    impulse_world_n_s: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "omnitrack_sim::de::array")]
    point_body_m: [f64; 2],
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct InitialFile {
    #[serde(default, deserialize_with = "omnitrack_sim::de::array")]
    pose: [f64; 3],
    #[serde(default, deserialize_with = "omnitrack_sim::de::array")]
    twist_body: [f64; 3],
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
    model: Option<ModelVariant>,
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

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct PreflightFile {
    #[serde(default)]
    supply: SupplyCheck,
}

/// Reads a scenario file from disk; its robot paths are relative to its folder.
pub fn load_scenario(path: &Path) -> Result<Scenario, ConfigError> {
    let name = path.display().to_string();
    let text = read_text(path, &name)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    scenario_from_str(&text, &name, &Folder(dir))
}

/// [`load_scenario`], and every file it read, the scenario first: (name, text).
pub fn load_scenario_with_inputs(path: &Path) -> Result<(Scenario, Vec<(String, String)>), ConfigError> {
    let name = path.display().to_string();
    let text = read_text(path, &name)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let source = super::Recording::new(Folder(dir));
    let s = scenario_from_str(&text, &name, &source)?;
    let mut files = vec![(name, text)];
    files.extend(source.into_files());
    Ok((s, files))
}

/// Parses a scenario's text. `file` names it in errors; `source` gives its robot files.
pub fn scenario_from_str(text: &str, file: &str, source: &dyn Source) -> Result<Scenario, ConfigError> {
    super::expect_kind(text, file, "scenario")?;
    let sf: ScenarioFile = parse(text, file)?;
    super::check_name(file, "name", sf.name.as_deref())?;
    super::check_name(file, "description", sf.description.as_deref())?;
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
    // a robot somewhere on Earth's floor plan, moving as robots do: 100 km, 100 m/s, 1000 rad/s
    const POSE: [(&str, &str, f64); 3] = [("pose[0]", "m", 1e5), ("pose[1]", "m", 1e5), ("pose[2]", "rad", 1e4)];
    const TWIST: [(&str, &str, f64); 3] =
        [("twist_body[0]", "m/s", 100.0), ("twist_body[1]", "m/s", 100.0), ("twist_body[2]", "rad/s", 1e3)];
    for (v, (k, unit, max)) in sf.initial.pose.iter().zip(POSE).chain(sf.initial.twist_body.iter().zip(TWIST)) {
        check(k, *v, unit, Domain::Closed { min: -max, max }).map_err(|e| range_err(f, "initial", e, 1.0, unit))?;
    }
    let initial_pose = Vector3::from(sf.initial.pose);
    let c = &sf.controller;
    check("period_s", c.period_s, "s", Domain::Closed { min: 1e-7, max: sf.duration_s })
        .map_err(|e| range_err(f, "controller", e, 1.0, "s"))?;
    let limit = controller::limit_from(c, f)?;
    // a planned move is planned with what the controller knows of the robot
    let planner = controller_robot.as_ref().unwrap_or(&robot);
    let initial_twist = Vector3::from(sf.initial.twist_body);
    let trajectory = trajectory_from(&sf.trajectory, (initial_pose, initial_twist), f, planner, limit.max_abs_v())?;
    let timing = timing_from(&sf, f)?;
    let steps = sf.duration_s / c.period_s;
    if steps > 1e8 {
        return Err(invalid(f, format!("duration_s / controller.period_s = {steps:.3e} samples: at most 1e8")));
    }
    let mut law = controller::law_from(c, f, &robot, controller_robot, &source.dir())?;
    let terrain = terrain_from(&sf, f, robot.params.wheel_radius)?;
    let plant = plant_from(&sf, f, &robot, terrain)?;
    let feedback = feedback::feedback_from(sf.feedback.as_ref(), f)?;
    if let omnitrack_sim::ControlLaw::External(e) = &mut law {
        match &feedback {
            FeedbackSpec::Truth => {
                return Err(invalid(
                    f,
                    "controller: an external controller estimates from the sensors: set feedback.kind = \"odometry\" or \"fused\"",
                ));
            }
            FeedbackSpec::Odometry { sensors, .. } | FeedbackSpec::Fused { sensors, .. } => e.gyro = sensors.gyro.is_some(),
        }
        if matches!(timing, ControlTiming::Continuous { .. }) {
            return Err(invalid(f, "controller: an external controller runs sampled, once per period_s"));
        }
    }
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
        supply_check: sf.preflight.supply,
    };
    Ok(scenario)
}

/// When the controller runs and how the plant is integrated between its samples.
fn timing_from(sf: &ScenarioFile, f: &str) -> Result<ControlTiming, ConfigError> {
    let c = &sf.controller;
    if !(1..=10_000).contains(&sf.plant.substeps) {
        return Err(invalid(f, format!("plant.substeps = {}: must be an integer in [1, 10000]", sf.plant.substeps)));
    }
    // defaults chosen on evidence (docs/INTEGRATORS.md): RK4 for the smooth model plant, the
    // adaptive Rosenbrock-W (its W coupling the wheels' slip to the body) at rtol 3e-3 for the
    // stiff, event-laden slipping plant
    let default_integrator = match sf.plant.kind {
        PlantKind::Model => IntegratorName::Rk4,
        PlantKind::Slipping => IntegratorName::RosenbrockW2Adaptive,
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
            let rtol = rtol.unwrap_or(3e-3);
            check("rtol", rtol, "", Domain::Closed { min: 1e-13, max: 0.1 }).map_err(|e| range_err(f, "plant", e, 1.0, ""))?;
            Integrator::RosenbrockW2Adaptive { rtol }
        }
        (_, Some(_)) => return Err(invalid(f, "plant.rtol goes with integrator = \"dormand-prince\" or \"rosenbrock-w2-adaptive\"")),
    };
    Ok(match c.timing {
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
    })
}

/// The `[plant]` table; the slipping plant takes its floor from the robot's `[contact]`.
fn plant_from(sf: &ScenarioFile, f: &str, robot: &RobotSpec, terrain: Terrain) -> Result<PlantSpec, ConfigError> {
    Ok(match sf.plant.kind {
        PlantKind::Model => {
            let variant = sf.plant.model.ok_or_else(|| invalid(f, "plant: missing field `model` (kind = \"model\")"))?;
            if terrain != Terrain::default() {
                return Err(invalid(f, "obstacles, patches and pushes need the slipping plant: set plant.kind = \"slipping\""));
            }
            PlantSpec::Model { variant }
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
    })
}

/// The scenario's obstacles, patches and pushes, each checked, errors naming its index.
fn terrain_from(sf: &ScenarioFile, f: &str, wheel_radius_m: f64) -> Result<Terrain, ConfigError> {
    let mut t = Terrain::default();
    let indexed = |kind: &str, i: usize, e: ParamError| {
        let field = e.field.split('.').nth(1).unwrap_or(e.field).to_string();
        let unit = e.unit;
        range_err_key(f, format!("{kind}[{i}].{field}"), e, 1.0, unit)
    };
    for (i, &ob) in sf.obstacle.iter().enumerate() {
        Terrain { obstacles: vec![ob], ..Default::default() }.validate(wheel_radius_m).map_err(|e| indexed("obstacle", i, e))?;
        t.obstacles.push(ob);
    }
    for (i, &pa) in sf.patch.iter().enumerate() {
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

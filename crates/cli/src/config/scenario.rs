//! Scenario files: `configs/scenarios/*.toml`. `[controller]` is the simulator's
//! `ControllerTable` and `[feedback]` its `FeedbackSpec`, each with its rules.

use std::path::Path;

use omnitrack_core::error::{Domain, check};
use omnitrack_sim::{ControllerSpec, FeedbackSpec, Obstacle, Patch, Scenario, SupplyCheck};
use serde::Deserialize;

use super::robot::robot_from_str;
use super::{ConfigError, Folder, Source, parse, range_err, read_text, spec_err};
use omnitrack_sim::spec::controller::{ControllerTable, law_with_feedback};
use omnitrack_sim::spec::plant::{PlantTable, PushTable, terrain_from};
use omnitrack_sim::spec::scenario::InitialTable;
use omnitrack_sim::spec::trajectory::TrajectoryTable;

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
    initial: InitialTable,
    trajectory: TrajectoryTable,
    controller: ControllerTable,
    plant: PlantTable,
    #[serde(default)]
    preflight: PreflightFile,
    #[serde(default)]
    feedback: Option<FeedbackSpec>,
    #[serde(default)]
    bridge: Option<BridgeFile>,
    #[serde(default)]
    obstacle: Vec<Obstacle>,
    #[serde(default)]
    patch: Vec<Patch>,
    #[serde(default)]
    push: Vec<PushTable>,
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
    let (initial_pose, initial_twist) = sf.initial.start().map_err(|e| spec_err(f, e))?;
    let c = &sf.controller;
    c.check_period(sf.duration_s).map_err(|e| spec_err(f, e))?;
    let limit = c.limit().map_err(|e| spec_err(f, e))?;
    // a planned move is planned with what the controller knows of the robot
    let planner = controller_robot.as_ref().unwrap_or(&robot);
    let trajectory = sf.trajectory.spec((initial_pose, initial_twist), planner, limit.max_abs_v()).map_err(|e| spec_err(f, e))?;
    let timing = sf.plant.timing(c).map_err(|e| spec_err(f, e))?;
    let law = c.law(&robot, controller_robot, &source.dir()).map_err(|e| spec_err(f, e))?;
    let terrain = terrain_from(&sf.obstacle, &sf.patch, &sf.push, robot.params.wheel_radius).map_err(|e| spec_err(f, e))?;
    let plant = sf.plant.plant(&robot, &sf.robot, terrain).map_err(|e| spec_err(f, e))?;
    let feedback = sf.feedback.unwrap_or(FeedbackSpec::Truth);
    feedback.validate().map_err(|e| range_err(f, "feedback", e, 1.0, e.unit))?;
    let law = law_with_feedback(law, &feedback, &timing).map_err(|e| spec_err(f, e))?;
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
        initial_twist_body: initial_twist,
        duration_s: sf.duration_s,
        timing,
        supply_check: sf.preflight.supply,
    };
    Ok(scenario)
}

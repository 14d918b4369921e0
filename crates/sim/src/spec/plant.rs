//! A scenario's plant: its spec ([`PlantSpec`]), the `[plant]` table a file writes it as
//! (which plant stands in for the robot and how it is integrated between the controller's
//! samples, with the defaults chosen on evidence, docs/INTEGRATORS.md, and every rule about
//! them), and the plant built from it for `N` wheels with its type erased (`AnyPlant`,
//! `with_plant!`): with a plant's own file in `plant/`, the one place a new plant is named.

use omnitrack_core::error::{Domain, check};
use omnitrack_core::{ModelVariant, ParamError};
use serde::Deserialize;

use crate::integrate::Integrator;
use crate::plant::ModelPlant;
use crate::plant::slipping::{SlipParams, SlipPlant};
use crate::plant::terrain::{Obstacle, Patch, Push, Terrain};
use crate::run::closed_loop::ControlTiming;
use crate::run::stability::{check_step, model_time_constant_s};
use crate::spec::controller::{ControllerTable, TimingName};
use crate::spec::error::{ScenarioError, SpecError};
use crate::spec::robot::RobotSpec;

/// The simulated robot of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantSpec {
    /// The model plant: eq. (17) integrated exactly, under a model variant.
    Model {
        /// The variant.
        variant: ModelVariant,
    },
    /// The slipping plant (MODEL.md §7), on a floor with obstacles, patches and pushes.
    Slipping {
        /// Floor and contact parameters.
        slip: SlipParams,
        /// What is on the floor, and the pushes.
        terrain: Terrain,
    },
}

impl PlantSpec {
    /// A short description for reports.
    pub fn label(&self) -> String {
        match self {
            PlantSpec::Model { variant } => format!("model plant ({variant})"),
            PlantSpec::Slipping { slip, .. } => {
                format!("slipping plant (floor mu = {}, v_s = {} m/s)", slip.contact.floor_mu, slip.contact.slip_speed_m_s)
            }
        }
    }
}

impl PlantSpec {
    /// The plant for `robot` with `N` wheels, its type erased to an [`AnyPlant`]; refused
    /// when `timing`'s fixed step is unstable on it.
    pub(crate) fn build<const N: usize>(&self, robot: &RobotSpec, timing: &ControlTiming) -> Result<AnyPlant<N>, ScenarioError> {
        Ok(match self {
            PlantSpec::Model { variant } => {
                let model = robot.model::<N>(*variant)?;
                let tau = model_time_constant_s(&model);
                check_step(timing, tau, tau)?;
                AnyPlant::Model(Box::new(ModelPlant::new(model)))
            }
            PlantSpec::Slipping { slip, terrain } => {
                let plant = SlipPlant::new(robot.params, robot.layout::<N>()?, *slip, terrain.clone())?;
                check_step(timing, plant.wheel_slip_time_constant_s(), plant.body_slip_time_constant_s())?;
                AnyPlant::Slip(Box::new(plant))
            }
        })
    }
}

/// A scenario's plant for `N` wheels, one of the plants: built by [`PlantSpec::build`], run
/// through [`with_plant!`], so the loop is compiled for each plant's own type. With the
/// plant's own file, this module is where a new plant is named.
pub(crate) enum AnyPlant<const N: usize> {
    /// The model plant.
    Model(Box<ModelPlant<N>>),
    /// The slipping plant.
    Slip(Box<SlipPlant<N>>),
}

impl<const N: usize> AnyPlant<N> {
    /// Whether it reports each wheel's slip, loads and current (the log's wheel columns).
    pub(crate) fn reports_wheels(&self) -> bool {
        matches!(self, AnyPlant::Slip(_))
    }
}

/// `$body` with the concrete plant of an [`AnyPlant`] bound to `$p`: `with_plant!(&plant, |p| …)`
/// lends it (`&P`), `with_plant!(plant, |p| …)` gives it (`P`).
macro_rules! with_plant {
    (&$plant:expr, |$p:ident| $body:expr) => {
        match &$plant {
            $crate::spec::plant::AnyPlant::Model($p) => {
                let $p = &**$p;
                $body
            }
            $crate::spec::plant::AnyPlant::Slip($p) => {
                let $p = &**$p;
                $body
            }
        }
    };
    ($plant:expr, |$p:ident| $body:expr) => {
        match $plant {
            $crate::spec::plant::AnyPlant::Model($p) => {
                let $p = *$p;
                $body
            }
            $crate::spec::plant::AnyPlant::Slip($p) => {
                let $p = *$p;
                $body
            }
        }
    };
}
pub(crate) use with_plant;

/// Which plant.
#[derive(Debug, Deserialize, serde::Serialize, Default, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum PlantKind {
    /// The paper's dynamic model, one variant (the default).
    #[default]
    Model,
    /// The slipping plant, its floor the robot's `[contact]`.
    Slipping,
}

/// An integrator by its name in a file.
#[derive(Debug, Deserialize, serde::Serialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum IntegratorName {
    /// Classic Runge–Kutta, fixed step.
    Rk4,
    /// Semi-implicit Euler, fixed step.
    SemiImplicitEuler,
    /// Rosenbrock-W of order 2, fixed step.
    RosenbrockW2,
    /// Rosenbrock-W of order 2, adaptive (`rtol`).
    RosenbrockW2Adaptive,
    /// Dormand–Prince 5(4), adaptive (`rtol`).
    DormandPrince,
}

fn one() -> usize {
    1
}

/// The `[plant]` table, written as read (a key at its default left out).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlantTable {
    /// Which plant.
    #[serde(default)]
    pub kind: PlantKind,
    /// The model plant's variant (required for it; refused for the slipping plant).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelVariant>,
    /// Integrator steps per control period, [1, 10000] (default 1).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub substeps: usize,
    /// The integrator (default: RK4 for the model plant, the adaptive Rosenbrock-W for the
    /// slipping plant).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integrator: Option<IntegratorName>,
    /// An adaptive integrator's relative tolerance, [1e-13, 0.1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
}

impl Default for PlantTable {
    /// The model plant with its defaults (its `model` still to be given).
    fn default() -> Self {
        Self { kind: PlantKind::Model, model: None, substeps: 1, integrator: None, rtol: None }
    }
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

impl PlantTable {
    /// When the controller runs and how the plant is integrated between its samples.
    pub fn timing(&self, controller: &ControllerTable) -> Result<ControlTiming, SpecError> {
        if !(1..=10_000).contains(&self.substeps) {
            return Err(SpecError::invalid(format!("plant.substeps = {}: must be an integer in [1, 10000]", self.substeps)));
        }
        // defaults chosen on evidence (docs/INTEGRATORS.md): RK4 for the smooth model plant, the
        // adaptive Rosenbrock-W (its W coupling the wheels' slip to the body) at rtol 3e-3 for the
        // stiff, event-laden slipping plant
        let default_integrator = match self.kind {
            PlantKind::Model => IntegratorName::Rk4,
            PlantKind::Slipping => IntegratorName::RosenbrockW2Adaptive,
        };
        let rtol = |default: f64| {
            let rtol = self.rtol.unwrap_or(default);
            check("rtol", rtol, "", Domain::Closed { min: 1e-13, max: 0.1 }).map_err(|e| SpecError::in_table("plant", e, ""))?;
            Ok(rtol)
        };
        let integrator = match (self.integrator.unwrap_or(default_integrator), self.rtol) {
            (IntegratorName::Rk4, None) => Integrator::Rk4,
            (IntegratorName::SemiImplicitEuler, None) => Integrator::SemiImplicitEuler,
            (IntegratorName::RosenbrockW2, None) => Integrator::RosenbrockW2,
            (IntegratorName::DormandPrince, _) => Integrator::DormandPrince45 { rtol: rtol(1e-3)? },
            (IntegratorName::RosenbrockW2Adaptive, _) => Integrator::RosenbrockW2Adaptive { rtol: rtol(3e-3)? },
            (_, Some(_)) => {
                return Err(SpecError::invalid("plant.rtol goes with integrator = \"dormand-prince\" or \"rosenbrock-w2-adaptive\""));
            }
        };
        Ok(match controller.timing {
            TimingName::Sampled => ControlTiming::Sampled { period_s: controller.period_s, substeps: self.substeps, integrator },
            TimingName::Continuous => {
                if self.integrator.is_some_and(|i| i != IntegratorName::Rk4) {
                    return Err(SpecError::invalid(
                        "plant.integrator: a continuous controller is integrated with RK4 (its stages are where the controller runs)",
                    ));
                }
                if self.substeps != 1 {
                    return Err(SpecError::invalid(
                        "plant.substeps: a continuous controller runs at every integrator step; give controller.period_s as the step and leave substeps at 1",
                    ));
                }
                ControlTiming::Continuous { step_s: controller.period_s }
            }
        })
    }

    /// The plant for `robot` (read from the file `robot_file`) on `terrain`; the slipping
    /// plant takes its floor from the robot's `[contact]`.
    pub fn plant(&self, robot: &RobotSpec, robot_file: &str, terrain: Terrain) -> Result<PlantSpec, SpecError> {
        Ok(match self.kind {
            PlantKind::Model => {
                let variant = self.model.ok_or_else(|| SpecError::invalid("plant: missing field `model` (kind = \"model\")"))?;
                if terrain != Terrain::default() {
                    return Err(SpecError::invalid("obstacles, patches and pushes need the slipping plant: set plant.kind = \"slipping\""));
                }
                PlantSpec::Model { variant }
            }
            PlantKind::Slipping => {
                if self.model.is_some() {
                    return Err(SpecError::invalid(
                        "plant.model: the slipping plant is not a model variant; remove `model` (its floor and contact come from the robot's [contact] table)",
                    ));
                }
                let slip = robot.contact.ok_or_else(|| {
                    SpecError::invalid(format!("plant.kind = \"slipping\" needs a [contact] table in the robot file {robot_file}"))
                })?;
                PlantSpec::Slipping { slip, terrain }
            }
        })
    }
}

/// A `[[push]]` entry as a file writes it: a force over `duration_s`, or an impulse spread
/// over it (default 5 ms).
#[derive(Debug, Clone, Copy, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushTable {
    start_s: f64,
    #[serde(default)]
    duration_s: Option<f64>,
    #[serde(default, deserialize_with = "crate::de::option_array")]
    force_world_n: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "crate::de::option_array")]
    impulse_world_n_s: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "crate::de::array")]
    point_body_m: [f64; 2],
}

/// A scenario's `[[obstacle]]`, `[[patch]]` and `[[push]]` entries, each checked, an error
/// naming its index (`obstacle[2].height_m`).
pub fn terrain_from(obstacles: &[Obstacle], patches: &[Patch], pushes: &[PushTable], wheel_radius_m: f64) -> Result<Terrain, SpecError> {
    let indexed = |kind: &str, i: usize, e: ParamError| {
        let field = e.field.split('.').nth(1).unwrap_or(e.field);
        SpecError::range(&format!("{kind}[{i}].{field}"), e, e.unit)
    };
    let mut t = Terrain::default();
    for (i, &ob) in obstacles.iter().enumerate() {
        ob.validate(wheel_radius_m).map_err(|e| indexed("obstacle", i, e))?;
        t.obstacles.push(ob);
    }
    for (i, &pa) in patches.iter().enumerate() {
        pa.validate().map_err(|e| indexed("patch", i, e))?;
        t.patches.push(pa);
    }
    for (i, p) in pushes.iter().enumerate() {
        let duration = p.duration_s.unwrap_or(0.005);
        let force = match (p.force_world_n, p.impulse_world_n_s) {
            (Some(fw), None) => fw,
            (None, Some(j)) => [j[0] / duration, j[1] / duration],
            _ => {
                return Err(SpecError::invalid(format!(
                    "push[{i}]: give either force_world_n (N, over duration_s) or impulse_world_n_s (N*s, spread over duration_s, default 5 ms)"
                )));
            }
        };
        let pu = Push { start_s: p.start_s, duration_s: duration, force_world_n: force, point_body_m: p.point_body_m };
        pu.validate().map_err(|e| indexed("push", i, e))?;
        t.pushes.push(pu);
    }
    Ok(t)
}

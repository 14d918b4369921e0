//! The robustness study: how the paper's CTLC (its gains, and retuned) and the slip-aware
//! controller hold up when the robot is not the model they were built on — friction, mass,
//! inertia, the floor's grip, the centre of gravity's height, the sensors' noise. Each
//! controller keeps the scenario's own robot as its model; only the plant's robot changes.

use omnitrack_core::{CtlcGains, FeedforwardForm, ModelVariant, SlipAwareGains};

use crate::run::runner::RunOptions;
use crate::sensing::spec::FeedbackSpec;
use crate::spec::controller::ControlLaw;
use crate::spec::error::ScenarioError;
use crate::spec::plant::PlantSpec;
use crate::spec::robot::RobotSpec;
use crate::spec::scenario::{Scenario, SupplyCheck};

/// One way the plant's robot differs from the controller's model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Variation {
    /// The robot as modelled.
    Nominal,
    /// μ_T and μ_F scaled by this factor.
    Friction(f64),
    /// The mass scaled.
    Mass(f64),
    /// The yaw inertia scaled.
    Inertia(f64),
    /// The floor's μ (slipping plant only).
    FloorMu(f64),
    /// The centre of gravity's height, m (slipping plant only).
    CogHeight(f64),
    /// The sensors' noise scaled (sensed feedback only).
    SensorNoise(f64),
}

impl Variation {
    /// A label for tables: `friction x2`, `floor mu 0.3`, ….
    pub fn label(&self) -> String {
        match *self {
            Variation::Nominal => "nominal".into(),
            Variation::Friction(k) => format!("friction x{k}"),
            Variation::Mass(k) => format!("mass x{k}"),
            Variation::Inertia(k) => format!("inertia x{k}"),
            Variation::FloorMu(m) => format!("floor mu {m}"),
            Variation::CogHeight(h) => format!("cog height {h} m"),
            Variation::SensorNoise(k) => format!("sensor noise x{k}"),
        }
    }

    /// The variations the study sweeps for `s`: those that mean something for its plant and
    /// feedback.
    pub fn for_scenario(s: &Scenario) -> Vec<Variation> {
        let mut v = vec![Variation::Nominal];
        v.extend([0.0, 0.5, 2.0, 3.0].map(Variation::Friction));
        v.extend([0.7, 1.3].map(Variation::Mass));
        v.extend([0.7, 1.3].map(Variation::Inertia));
        if matches!(s.plant, PlantSpec::Slipping { .. }) {
            v.extend([0.3, 0.6, 1.0].map(Variation::FloorMu));
            v.extend([0.06, 0.24].map(Variation::CogHeight));
        }
        if s.feedback != FeedbackSpec::Truth {
            v.extend([0.5, 2.0].map(Variation::SensorNoise));
        }
        v
    }

    /// `s` with its plant's robot (floor, sensors) changed by this variation.
    pub fn apply(&self, s: &Scenario) -> Scenario {
        let mut s = s.clone();
        let p = &mut s.robot.params;
        match *self {
            Variation::Nominal => {}
            Variation::Friction(k) => {
                p.hub_friction *= k;
                p.roller_friction *= k;
            }
            Variation::Mass(k) => p.mass *= k,
            Variation::Inertia(k) => p.inertia_z *= k,
            Variation::FloorMu(m) => {
                if let PlantSpec::Slipping { slip, .. } = &mut s.plant {
                    slip.contact.floor_mu = m;
                }
            }
            Variation::CogHeight(h) => {
                if let PlantSpec::Slipping { slip, .. } = &mut s.plant {
                    slip.contact.cog_height_m = h;
                }
            }
            Variation::SensorNoise(k) => {
                if let FeedbackSpec::Odometry { sensors, .. } | FeedbackSpec::Fused { sensors, .. } = &mut s.feedback {
                    if let Some(g) = &mut sensors.gyro {
                        g.noise_rad_s *= k;
                    }
                    if let Some(q) = &mut sensors.pose {
                        q.noise_m *= k;
                        q.noise_rad *= k;
                    }
                    sensors.encoder.counts_per_motor_rev /= k;
                }
            }
        }
        s
    }
}

/// The controllers the study compares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Candidate {
    /// The CTLC on `consistent` with the paper's gains.
    CtlcPaper,
    /// The CTLC on `consistent` with the paper's gains at 4× the bandwidth (K_p·16, K_v·4): the
    /// best retuning with sensors (issue 9's table).
    CtlcRetuned,
    /// The slip-aware controller: the scenario's if it has one, else the defaults.
    SlipAware,
}

impl Candidate {
    /// All, in table order.
    pub const ALL: [Candidate; 3] = [Candidate::CtlcPaper, Candidate::CtlcRetuned, Candidate::SlipAware];

    /// Its name in tables.
    pub fn name(&self) -> &'static str {
        match self {
            Candidate::CtlcPaper => "ctlc",
            Candidate::CtlcRetuned => "ctlc-retuned-4x",
            Candidate::SlipAware => "slip-aware",
        }
    }

    /// `s` driven by this controller, built on `model` (the unvaried robot) as its model.
    pub fn apply(&self, s: &Scenario, model: &RobotSpec) -> Scenario {
        let mut s = s.clone();
        let own = Some(Box::new(model.clone()));
        s.controller.law = match self {
            Candidate::CtlcPaper | Candidate::CtlcRetuned => {
                let mut g = CtlcGains::paper();
                if *self == Candidate::CtlcRetuned {
                    g.kp *= 16.0;
                    g.kv *= 4.0;
                }
                ControlLaw::Ctlc { variant: ModelVariant::Consistent, gains: g, form: FeedforwardForm::Exact, robot: own }
            }
            Candidate::SlipAware => match &s.controller.law {
                ControlLaw::SlipAware { .. } => s.controller.law.clone(),
                _ => {
                    let mut gains = SlipAwareGains::default_gains();
                    if s.feedback == FeedbackSpec::Truth {
                        gains.observer_bandwidth_rad_s = 200.0_f64.min(0.5 / s.timing.sample_period_s());
                    }
                    let traction = own.as_ref().and_then(|r| r.contact).map(|c| c.traction_model(0.05, false));
                    ControlLaw::SlipAware { variant: ModelVariant::Consistent, gains, traction, robot: own }
                }
            },
        };
        s
    }
}

/// One run of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustnessRow {
    /// The plant's variation.
    pub variation: Variation,
    /// The controller.
    pub candidate: Candidate,
    /// Largest position error after the settling window (the first fifth of the run, at most
    /// 2 s), m; infinite if the run diverged.
    pub max_error_after_settling_m: f64,
    /// Largest heading error over the run, rad.
    pub max_heading_error_rad: f64,
    /// Fraction of periods the voltage limit acted.
    pub saturated_fraction: f64,
    /// The voltage the plant itself needs to follow the reference exactly (its own
    /// `consistent` model), V: above the supply, no controller can track.
    pub plant_needs_v: f64,
    /// The supply, V.
    pub supply_v: f64,
    /// Whether the run stopped because the state stopped being finite.
    pub diverged: bool,
}

/// Runs every variation of `scenario` with every candidate; `progress` is told each run.
pub fn robustness(scenario: &Scenario, progress: &mut dyn FnMut(usize, usize, &str)) -> Result<Vec<RobustnessRow>, ScenarioError> {
    let variations = Variation::for_scenario(scenario);
    let total = variations.len() * Candidate::ALL.len();
    let settle = (0.2 * scenario.duration_s).min(2.0);
    let model = scenario.controller.own_robot().unwrap_or(&scenario.robot).clone();
    let mut rows = Vec::with_capacity(total);
    for v in &variations {
        let plant_case = v.apply(scenario);
        // what the plant itself needs: the CTLC on the plant's own consistent model
        let needs = {
            let mut own = Candidate::CtlcPaper.apply(&plant_case, &plant_case.robot);
            if let ControlLaw::Ctlc { robot, .. } = &mut own.controller.law {
                *robot = None;
            }
            own.required_peak_voltage()?.unwrap_or(f64::NAN)
        };
        for c in Candidate::ALL {
            progress(rows.len() + 1, total, &format!("{} with {}", v.label(), c.name()));
            let mut s = c.apply(&plant_case, &model);
            s.supply_check = SupplyCheck::Off;
            let (err, head, sat, diverged) = match s.run(RunOptions { record_log: true, progress: None, ..Default::default() }) {
                Ok(r) => {
                    let t = r.log.column("t").unwrap_or_default();
                    let ex = r.log.column("ex").unwrap_or_default();
                    let ey = r.log.column("ey").unwrap_or_default();
                    let e = (0..t.len()).filter(|&k| t[k] >= settle).map(|k| ex[k].hypot(ey[k])).fold(0.0, f64::max);
                    (e, r.summary.max_heading_error_rad, r.summary.saturated_fraction, false)
                }
                Err(ScenarioError::Sim(
                    crate::run::closed_loop::SimError::Diverged { .. } | crate::run::closed_loop::SimError::Unphysical { .. },
                )) => (f64::INFINITY, f64::INFINITY, 1.0, true),
                Err(e) => return Err(e),
            };
            rows.push(RobustnessRow {
                variation: *v,
                candidate: c,
                max_error_after_settling_m: err,
                max_heading_error_rad: head,
                saturated_fraction: sat,
                plant_needs_v: needs,
                supply_v: s.controller.limit.max_abs_v(),
                diverged,
            });
        }
    }
    Ok(rows)
}

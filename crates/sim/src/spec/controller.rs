//! A scenario's controller: its spec ([`ControllerSpec`]: a [`ControlLaw`] and the voltage
//! limit) and how it is built, and the `[controller]` table a file writes it as (its law by
//! `kind`, its gains, period and limit), with every rule about it.
//!
//! `kind` chooses the law and may be left out (`"ctlc"`), so the table is one struct whose
//! keys of one kind are refused under another, rather than a serde-tagged enum (whose tag
//! cannot have a default). The controller's own robot is a path here; the front end reads it
//! and hands the robot to [`ControllerTable::law`].

use nalgebra::Vector3;
use omnitrack_core::error::{Domain, check};
use omnitrack_core::slip_aware::SlipAwareError;
use omnitrack_core::{Ctlc, SlipAware, TractionModel};
use omnitrack_core::{CtlcGains, FeedforwardForm, ModelVariant, SaturationPolicy, SlipAwareGains, VoltageLimit};
use serde::{Deserialize, Serialize};

use crate::bridge::external::ExternalSpec;
use crate::run::closed_loop::ControlTiming;
use crate::run::controller::{Controller, OpenLoop, SlipAwareLoop, VoltageSegment};
use crate::sensing::spec::FeedbackSpec;
use crate::spec::error::{ScenarioError, SpecError};
use crate::spec::robot::RobotSpec;

/// The control law of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum ControlLaw {
    /// The CTLC on its own model of the robot: the plant's robot, or `robot` if given
    /// (model mismatch).
    Ctlc {
        /// The model variant the controller is built on.
        variant: ModelVariant,
        /// PD gains.
        gains: CtlcGains<f64>,
        /// Exact or as-printed feedforward.
        form: FeedforwardForm,
        /// The controller's own robot, if it differs from the plant's.
        robot: Option<Box<RobotSpec>>,
    },
    /// The slip-aware controller (`omnitrack_core::slip_aware`) on its own model of the robot.
    SlipAware {
        /// The model variant its feedforward is built on.
        variant: ModelVariant,
        /// Gains, observer bandwidth, adaptation memory.
        gains: SlipAwareGains<f64>,
        /// What it believes of the floor; `None`: minimum-norm allocation, no slip handling.
        traction: Option<TractionModel<f64>>,
        /// The controller's own robot, if it differs from the plant's.
        robot: Option<Box<RobotSpec>>,
    },
    /// Another program speaking the bridge's line protocol ([`crate::bridge::external`]).
    External(crate::bridge::external::ExternalSpec),
    /// Voltages as a function of time: steps and ramps, for experiments on the robot itself.
    OpenLoop {
        /// The schedule (one voltage per wheel in each segment).
        segments: Vec<SegmentSpec>,
    },
}

/// One segment of an open-loop schedule, wheel count known at run time (see
/// [`crate::VoltageSegment`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentSpec {
    /// When the change starts, s.
    pub at_s: f64,
    /// The voltages it goes to, one per wheel, V.
    pub u_v: Vec<f64>,
    /// How long the change takes, s.
    pub ramp_s: f64,
}

/// The controller of a scenario: a law and the supply's voltage limit.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSpec {
    /// The law.
    pub law: ControlLaw,
    /// Voltage limit and saturation policy.
    pub limit: VoltageLimit<f64>,
}

impl ControllerSpec {
    /// A short description for reports: `CTLC on the consistent model` or `open loop`.
    pub fn label(&self) -> String {
        match &self.law {
            ControlLaw::Ctlc { variant, form, .. } => match form {
                FeedforwardForm::Exact => format!("CTLC on the {variant} model"),
                FeedforwardForm::AsPrinted => format!("CTLC on the {variant} model, eq. (18) as printed"),
            },
            ControlLaw::SlipAware { variant, .. } => format!("slip-aware controller on the {variant} model"),
            ControlLaw::OpenLoop { .. } => "open-loop voltage schedule".into(),
            ControlLaw::External(e) => format!("external program `{}`", e.command.join(" ")),
        }
    }

    /// The controller's own robot, if it has one apart from the plant's.
    pub fn own_robot(&self) -> Option<&RobotSpec> {
        match &self.law {
            ControlLaw::Ctlc { robot, .. } | ControlLaw::SlipAware { robot, .. } => robot.as_deref(),
            ControlLaw::OpenLoop { .. } | ControlLaw::External(_) => None,
        }
    }

    /// The controller for a robot with `N` wheels: `plant_robot` unless it has its own. Every
    /// consumer (the scenario's loop, the supply check, the bridges) goes through this; a new
    /// control law is one arm here.
    pub fn build<const N: usize>(&self, plant_robot: &RobotSpec) -> Result<Box<dyn Controller<N> + Send>, ScenarioError> {
        let r = self.own_robot().unwrap_or(plant_robot);
        Ok(match &self.law {
            ControlLaw::Ctlc { variant, gains, form, .. } => {
                Box::new(Ctlc::new(r.model::<N>(*variant)?, *gains, self.limit)?.with_form(*form))
            }
            ControlLaw::SlipAware { variant, gains, traction, .. } => Box::new(SlipAwareLoop::new(
                SlipAware::new(&r.params, &r.layout::<N>()?, *variant, *gains, self.limit, *traction).map_err(|e| match e {
                    SlipAwareError::Param(p) => ScenarioError::Param(p),
                    SlipAwareError::Model(m) => ScenarioError::Model(m),
                    SlipAwareError::CannotStand => ScenarioError::Slip(crate::plant::slipping::SlipPlantError::CannotStand),
                })?,
            )),
            ControlLaw::External(e) => {
                Box::new(crate::bridge::external::External::<N>::start(e, self.limit.max_abs_v(), e.gyro).map_err(ScenarioError::External)?)
            }
            ControlLaw::OpenLoop { segments } => {
                let mut segs = Vec::with_capacity(segments.len());
                for (index, g) in segments.iter().enumerate() {
                    let u_v: [f64; N] =
                        g.u_v.as_slice().try_into().map_err(|_| ScenarioError::SegmentLength { index, given: g.u_v.len(), wheels: N })?;
                    segs.push(VoltageSegment { at_s: g.at_s, u_v, ramp_s: g.ramp_s });
                }
                Box::new(OpenLoop::new(segs, self.limit)?)
            }
        })
    }
}

/// Which law a `[controller]` table asks for.
#[derive(Debug, Deserialize, Serialize, Default, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The paper's computed-torque-like controller (the default).
    #[default]
    Ctlc,
    /// The slip-aware controller.
    SlipAware,
    /// Voltage segments against time.
    OpenLoop,
    /// Another program over the bridge's line protocol.
    External,
}

/// When the controller runs: once a period (a digital controller), or at every integrator
/// stage (the paper's continuous one).
#[derive(Debug, Deserialize, Serialize, Default, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum TimingName {
    /// Once per `period_s`, the voltages held between (the default).
    #[default]
    Sampled,
    /// At every RK4 stage, `period_s` the step.
    Continuous,
}

/// One `[[controller.segment]]` of an open loop.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentTable {
    /// When the change starts, s.
    pub at_s: f64,
    /// The voltages it goes to, one per wheel, V.
    pub u_v: Vec<f64>,
    /// How long the change takes, s (default 0: a step).
    #[serde(default)]
    pub ramp_s: f64,
}

/// The `[controller]` table. Keys of a kind other than `kind` are refused by
/// [`ControllerTable::law`]. Written as read: a key left at its default (`None`, no segments,
/// the default feedforward, timing and saturation) is left out.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerTable {
    /// The law.
    #[serde(default)]
    pub kind: ControllerKind,
    /// The model the CTLC (required) or the slip-aware controller (default consistent) is built on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelVariant>,
    /// Proportional gains per world axis (CTLC: required; slip-aware: defaulted).
    #[serde(default, deserialize_with = "crate::de::option_array", skip_serializing_if = "Option::is_none")]
    pub kp: Option<[f64; 3]>,
    /// Derivative gains per world axis.
    #[serde(default, deserialize_with = "crate::de::option_array", skip_serializing_if = "Option::is_none")]
    pub kv: Option<[f64; 3]>,
    /// Slip-aware: integral gains on the disturbance estimate.
    #[serde(default, deserialize_with = "crate::de::option_array", skip_serializing_if = "Option::is_none")]
    pub ki: Option<[f64; 3]>,
    /// Slip-aware: the disturbance observer's bandwidth, rad/s, at most 0.5 / `period_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observer_bandwidth_rad_s: Option<f64>,
    /// Slip-aware: the damping adaptation's memory, s (0: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_memory_s: Option<f64>,
    /// Slip-aware: allocate within each wheel's traction (default true; needs the robot's `[contact]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub traction: Option<bool>,
    /// Slip-aware: the slip speed that counts as slipping, m/s (default 0.05).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slip_threshold_m_s: Option<f64>,
    /// Slip-aware: estimate the floor's μ online (default false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimate_mu: Option<bool>,
    /// Open loop: the schedule.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segment: Vec<SegmentTable>,
    /// CTLC: the exact feedforward or eq. (18) as printed.
    #[serde(default, skip_serializing_if = "crate::de::is_default")]
    pub feedforward: FeedforwardForm,
    /// Sampled or continuous.
    #[serde(default, skip_serializing_if = "crate::de::is_default")]
    pub timing: TimingName,
    /// The control period (continuous: the integrator step), s.
    pub period_s: f64,
    /// The supply's limit on each motor's voltage, V (`inf`: none).
    pub voltage_limit_v: f64,
    /// What is done with a command beyond the limit.
    #[serde(default, skip_serializing_if = "crate::de::is_default")]
    pub saturation: SaturationPolicy,
    /// The controller's own robot file, when it differs from the plant's (a path; the front
    /// end reads it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<String>,
    /// External: the program and its arguments.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command: Option<Vec<String>>,
    /// External: how long a reply may take, s (default 10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timeout_s: Option<f64>,
}

/// The slip-aware controller's default slip threshold, m/s.
const SLIP_THRESHOLD_M_S: f64 = 0.05;

impl ControllerTable {
    /// Refuses a period outside [1e-7 s, `duration_s`], or one that makes a run of more than
    /// 1e8 samples.
    pub fn check_period(&self, duration_s: f64) -> Result<(), SpecError> {
        check("period_s", self.period_s, "s", Domain::Closed { min: 1e-7, max: duration_s })
            .map_err(|e| SpecError::in_table("controller", e, "s"))?;
        let steps = duration_s / self.period_s;
        if steps > 1e8 {
            return Err(SpecError::invalid(format!("duration_s / controller.period_s = {steps:.3e} samples: at most 1e8")));
        }
        Ok(())
    }

    /// The voltage limit: `voltage_limit_v` (`inf` for none) with its `saturation` policy.
    pub fn limit(&self) -> Result<VoltageLimit<f64>, SpecError> {
        if self.voltage_limit_v == f64::INFINITY {
            return Ok(VoltageLimit::unlimited());
        }
        VoltageLimit::new(self.voltage_limit_v, self.saturation)
            .map_err(|e| SpecError::range("controller.voltage_limit_v", e, "V; or inf for no limit"))
    }

    /// The control law for the plant's `robot`; `own` is the controller's robot (its `robot`
    /// key, read), `dir` where an external controller runs.
    pub fn law(&self, robot: &RobotSpec, own: Option<RobotSpec>, dir: &std::path::Path) -> Result<ControlLaw, SpecError> {
        if (self.command.is_some() || self.timeout_s.is_some()) && self.kind != ControllerKind::External {
            return Err(SpecError::invalid("controller: command and timeout_s belong to kind = \"external\""));
        }
        let slip_aware_keys = self.ki.is_some()
            || self.observer_bandwidth_rad_s.is_some()
            || self.damping_memory_s.is_some()
            || self.traction.is_some()
            || self.slip_threshold_m_s.is_some()
            || self.estimate_mu.is_some();
        if slip_aware_keys && self.kind != ControllerKind::SlipAware {
            return Err(SpecError::invalid(
                "controller: ki, observer_bandwidth_rad_s, damping_memory_s, traction, slip_threshold_m_s and estimate_mu belong to kind = \"slip-aware\"",
            ));
        }
        if !self.segment.is_empty() && self.kind != ControllerKind::OpenLoop {
            return Err(SpecError::invalid("controller.segment: voltage segments belong to kind = \"open-loop\""));
        }
        match self.kind {
            ControllerKind::SlipAware => self.slip_aware(robot, own),
            ControllerKind::External => self.external(own.is_some(), dir),
            ControllerKind::Ctlc => {
                let need = |what: &str| SpecError::invalid(format!("controller: missing field `{what}` (kind = \"ctlc\")"));
                let variant = self.model.ok_or_else(|| need("model"))?;
                let kp = self.kp.ok_or_else(|| need("kp"))?;
                let kv = self.kv.ok_or_else(|| need("kv"))?;
                let gains = CtlcGains { kp: Vector3::from(kp), kv: Vector3::from(kv) };
                gains.validate().map_err(|e| SpecError::in_table("controller", e, e.unit))?;
                Ok(ControlLaw::Ctlc { variant, gains, form: self.feedforward, robot: own.map(Box::new) })
            }
            ControllerKind::OpenLoop => {
                if self.model.is_some() || self.kp.is_some() || self.kv.is_some() || own.is_some() {
                    return Err(SpecError::invalid(
                        "controller: model, kp, kv and robot belong to kind = \"ctlc\"; an open loop takes [[controller.segment]] entries",
                    ));
                }
                self.open_loop(robot.wheel_count())
            }
        }
    }

    fn external(&self, has_robot: bool, dir: &std::path::Path) -> Result<ControlLaw, SpecError> {
        if self.model.is_some() || self.kp.is_some() || self.kv.is_some() || has_robot {
            return Err(SpecError::invalid(
                "controller: an external controller takes only command, timeout_s, period_s and voltage_limit_v",
            ));
        }
        let command = self.command.clone().unwrap_or_default();
        if command.is_empty() || command[0].is_empty() {
            return Err(SpecError::invalid("controller.command: give the program and its arguments, e.g. [\"./firmware\", \"--stdio\"]"));
        }
        let timeout_s = self.timeout_s.unwrap_or(10.0);
        check("timeout_s", timeout_s, "s", Domain::Closed { min: 1e-3, max: 3600.0 })
            .map_err(|e| SpecError::in_table("controller", e, "s"))?;
        Ok(ControlLaw::External(ExternalSpec { command, dir: dir.to_path_buf(), timeout_s, gyro: false }))
    }

    /// The open loop's segments, each checked: one voltage per wheel, in time order.
    fn open_loop(&self, wheels: usize) -> Result<ControlLaw, SpecError> {
        let mut segments = Vec::new();
        let mut earliest = 0.0;
        for (i, g) in self.segment.iter().enumerate() {
            let pre = format!("controller.segment[{i}]");
            if g.u_v.len() != wheels {
                return Err(SpecError::invalid(format!("{pre}.u_v: {} voltages given for a robot with {wheels} wheels", g.u_v.len())));
            }
            check("at_s", g.at_s, "s", Domain::Closed { min: earliest, max: 1e9 })
                .map_err(|e| SpecError::in_table(&pre, e, "s; segments in time order, each after the previous ramp"))?;
            check("ramp_s", g.ramp_s, "s", Domain::NonNegative).map_err(|e| SpecError::in_table(&pre, e, "s"))?;
            for u in &g.u_v {
                check("u_v", *u, "V", Domain::Finite).map_err(|e| SpecError::in_table(&pre, e, "V"))?;
            }
            earliest = g.at_s + g.ramp_s;
            segments.push(SegmentSpec { at_s: g.at_s, u_v: g.u_v.clone(), ramp_s: g.ramp_s });
        }
        Ok(ControlLaw::OpenLoop { segments })
    }

    /// `kind = "slip-aware"`: the CTLC's gains and model plus the observer, the adaptation and
    /// (from the controller's robot's `[contact]` table) what it believes of the floor.
    fn slip_aware(&self, robot: &RobotSpec, own: Option<RobotSpec>) -> Result<ControlLaw, SpecError> {
        if self.feedforward != FeedforwardForm::Exact {
            return Err(SpecError::invalid("controller.feedforward: the slip-aware controller always uses the exact feedforward"));
        }
        let d = SlipAwareGains::<f64>::default_gains();
        let beta = self.observer_bandwidth_rad_s.unwrap_or(d.observer_bandwidth_rad_s);
        // the observer's Euler step is stable for β T < 2; keep it well inside, β T ≤ 0.5
        check("observer_bandwidth_rad_s", beta, "rad/s", Domain::Closed { min: 0.0, max: 0.5 / self.period_s })
            .map_err(|e| SpecError::in_table("controller", e, "rad/s; at most 0.5 / period_s"))?;
        let memory = self.damping_memory_s.unwrap_or(d.damping_memory_s);
        check("damping_memory_s", memory, "s", Domain::Closed { min: 0.0, max: 1e6 })
            .map_err(|e| SpecError::in_table("controller", e, "s; 0 for no adaptation"))?;
        let gains = SlipAwareGains {
            kp: self.kp.map_or(d.kp, Vector3::from),
            kv: self.kv.map_or(d.kv, Vector3::from),
            ki: self.ki.map_or(d.ki, Vector3::from),
            observer_bandwidth_rad_s: beta,
            damping_memory_s: memory,
        };
        gains.validate().map_err(|e| SpecError::in_table("controller", e, e.unit))?;
        let threshold = self.slip_threshold_m_s.unwrap_or(SLIP_THRESHOLD_M_S);
        check("slip_threshold_m_s", threshold, "m/s", Domain::Closed { min: 1e-6, max: 10.0 })
            .map_err(|e| SpecError::in_table("controller", e, "m/s"))?;
        let mine = own.as_ref().unwrap_or(robot);
        let traction = if self.traction.unwrap_or(true) {
            let contact = mine.contact.ok_or_else(|| {
                SpecError::invalid(format!(
                    "controller: traction = true (the default) needs a [contact] table in the controller's robot file ({}); add one or set traction = false",
                    mine.name
                ))
            })?;
            Some(contact.traction_model(threshold, self.estimate_mu.unwrap_or(false)))
        } else {
            if self.estimate_mu == Some(true) {
                return Err(SpecError::invalid("controller.estimate_mu needs traction = true"));
            }
            None
        };
        Ok(ControlLaw::SlipAware { variant: self.model.unwrap_or(ModelVariant::Consistent), gains, traction, robot: own.map(Box::new) })
    }
}

/// `law` joined to the scenario's `feedback` and `timing`, refused where they do not go
/// together: an external controller estimates from the sensors (and is told whether a gyro
/// is fitted) and runs sampled; a continuous controller sees the true state.
pub fn law_with_feedback(mut law: ControlLaw, feedback: &FeedbackSpec, timing: &ControlTiming) -> Result<ControlLaw, SpecError> {
    let continuous = matches!(timing, ControlTiming::Continuous { .. });
    if let ControlLaw::External(e) = &mut law {
        match feedback {
            FeedbackSpec::Truth => {
                return Err(SpecError::invalid(
                    "controller: an external controller estimates from the sensors: set feedback.kind = \"odometry\" or \"fused\"",
                ));
            }
            FeedbackSpec::Odometry { sensors, .. } | FeedbackSpec::Fused { sensors, .. } => e.gyro = sensors.gyro.is_some(),
        }
        if continuous {
            return Err(SpecError::invalid("controller: an external controller runs sampled, once per period_s"));
        }
    }
    if *feedback != FeedbackSpec::Truth && continuous {
        return Err(SpecError::invalid("feedback: a continuous controller needs kind = \"truth\" (sensors sample at the control period)"));
    }
    Ok(law)
}

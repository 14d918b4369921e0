//! A scenario's `[controller]` table: which control law, its gains and its voltage limit.

use omnitrack_core::error::{Domain, check};
use omnitrack_core::nalgebra::Vector3;
use omnitrack_core::{CtlcGains, FeedforwardForm, ModelVariant, SaturationPolicy, SlipAwareGains, VoltageLimit};
use omnitrack_sim::{ControlLaw, RobotSpec, SegmentSpec};
use serde::Deserialize;

use super::{ConfigError, invalid, range_err, range_err_key};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SegmentFile {
    pub(super) at_s: f64,
    pub(super) u_v: Vec<f64>,
    #[serde(default)]
    pub(super) ramp_s: f64,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub(super) enum TimingName {
    #[default]
    Sampled,
    Continuous,
}

#[derive(Debug, Deserialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub(super) enum ControllerKind {
    #[default]
    Ctlc,
    SlipAware,
    OpenLoop,
    External,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ControllerFile {
    #[serde(default)]
    pub(super) kind: ControllerKind,
    #[serde(default)]
    pub(super) model: Option<ModelVariant>,
    #[serde(default, deserialize_with = "omnitrack_sim::de::option_array")]
    pub(super) kp: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "omnitrack_sim::de::option_array")]
    pub(super) kv: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "omnitrack_sim::de::option_array")]
    pub(super) ki: Option<[f64; 3]>,
    #[serde(default)]
    pub(super) observer_bandwidth_rad_s: Option<f64>,
    #[serde(default)]
    pub(super) damping_memory_s: Option<f64>,
    #[serde(default)]
    pub(super) traction: Option<bool>,
    #[serde(default)]
    pub(super) slip_threshold_m_s: Option<f64>,
    #[serde(default)]
    pub(super) estimate_mu: Option<bool>,
    #[serde(default)]
    pub(super) segment: Vec<SegmentFile>,
    #[serde(default)]
    pub(super) feedforward: FeedforwardForm,
    #[serde(default)]
    pub(super) timing: TimingName,
    pub(super) period_s: f64,
    pub(super) voltage_limit_v: f64,
    #[serde(default)]
    pub(super) saturation: SaturationPolicy,
    #[serde(default)]
    pub(super) robot: Option<String>,
    #[serde(default)]
    pub(super) command: Option<Vec<String>>,
    #[serde(default)]
    pub(super) timeout_s: Option<f64>,
}

/// The voltage limit: `voltage_limit_v` (`inf` for none) with its `saturation` policy.
pub(super) fn limit_from(c: &ControllerFile, f: &str) -> Result<VoltageLimit<f64>, ConfigError> {
    let policy = c.saturation;
    if c.voltage_limit_v == f64::INFINITY {
        return Ok(VoltageLimit::unlimited());
    }
    VoltageLimit::new(c.voltage_limit_v, policy)
        .map_err(|e| range_err_key(f, "controller.voltage_limit_v".into(), e, 1.0, "V; or inf for no limit"))
}

/// The control law; `robot` is the plant's robot, `own` the controller's (its `robot` key).
pub(super) fn law_from(
    c: &ControllerFile,
    f: &str,
    robot: &RobotSpec,
    controller_robot: Option<RobotSpec>,
    dir: &std::path::Path,
) -> Result<ControlLaw, ConfigError> {
    if (c.command.is_some() || c.timeout_s.is_some()) && c.kind != ControllerKind::External {
        return Err(invalid(f, "controller: command and timeout_s belong to kind = \"external\""));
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
    Ok(match c.kind {
        ControllerKind::SlipAware => slip_aware_from(c, f, robot, controller_robot)?,
        ControllerKind::External => {
            if c.model.is_some() || c.kp.is_some() || c.kv.is_some() || controller_robot.is_some() || !c.segment.is_empty() {
                return Err(invalid(f, "controller: an external controller takes only command, timeout_s, period_s and voltage_limit_v"));
            }
            let command = c.command.clone().unwrap_or_default();
            if command.is_empty() || command[0].is_empty() {
                return Err(invalid(f, "controller.command: give the program and its arguments, e.g. [\"./firmware\", \"--stdio\"]"));
            }
            let timeout_s = c.timeout_s.unwrap_or(10.0);
            check("timeout_s", timeout_s, "s", Domain::Closed { min: 1e-3, max: 3600.0 })
                .map_err(|e| range_err(f, "controller", e, 1.0, "s"))?;
            ControlLaw::External(omnitrack_sim::bridge::external::ExternalSpec { command, dir: dir.to_path_buf(), timeout_s, gyro: false })
        }
        ControllerKind::Ctlc => {
            if !c.segment.is_empty() {
                return Err(invalid(f, "controller.segment: voltage segments belong to kind = \"open-loop\""));
            }
            let need = |what: &str| invalid(f, format!("controller: missing field `{what}` (kind = \"ctlc\")"));
            let model = c.model.ok_or_else(|| need("model"))?;
            let kp = c.kp.ok_or_else(|| need("kp"))?;
            let kv = c.kv.ok_or_else(|| need("kv"))?;
            let gains = CtlcGains { kp: Vector3::from(kp), kv: Vector3::from(kv) };
            gains.validate().map_err(|e| range_err(f, "controller", e, 1.0, e.unit))?;
            ControlLaw::Ctlc { variant: model, gains, form: c.feedforward, robot: controller_robot.map(Box::new) }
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
    })
}

/// `[controller] kind = "slip-aware"`: the CTLC's gains and model plus the observer, the
/// adaptation and (from the controller's robot's `[contact]` table) what it believes of the floor.
fn slip_aware_from(c: &ControllerFile, f: &str, robot: &RobotSpec, own: Option<RobotSpec>) -> Result<ControlLaw, ConfigError> {
    if !c.segment.is_empty() {
        return Err(invalid(f, "controller.segment: voltage segments belong to kind = \"open-loop\""));
    }
    if c.feedforward != FeedforwardForm::Exact {
        return Err(invalid(f, "controller.feedforward: the slip-aware controller always uses the exact feedforward"));
    }
    let d = SlipAwareGains::<f64>::default_gains();
    let kp = c.kp.unwrap_or(d.kp.into());
    let kv = c.kv.unwrap_or(d.kv.into());
    let ki = c.ki.unwrap_or(d.ki.into());
    let beta = c.observer_bandwidth_rad_s.unwrap_or(d.observer_bandwidth_rad_s);
    // the observer's Euler step is stable for β T < 2; keep it well inside, β T ≤ 0.5
    check("observer_bandwidth_rad_s", beta, "rad/s", Domain::Closed { min: 0.0, max: 0.5 / c.period_s })
        .map_err(|e| range_err(f, "controller", e, 1.0, "rad/s; at most 0.5 / period_s"))?;
    let memory = c.damping_memory_s.unwrap_or(d.damping_memory_s);
    check("damping_memory_s", memory, "s", Domain::Closed { min: 0.0, max: 1e6 })
        .map_err(|e| range_err(f, "controller", e, 1.0, "s; 0 for no adaptation"))?;
    let gains = SlipAwareGains { kp: kp.into(), kv: kv.into(), ki: ki.into(), observer_bandwidth_rad_s: beta, damping_memory_s: memory };
    gains.validate().map_err(|e| range_err(f, "controller", e, 1.0, e.unit))?;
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
    Ok(ControlLaw::SlipAware { variant: c.model.unwrap_or(ModelVariant::Consistent), gains, traction, robot: own.map(Box::new) })
}

//! Before a run: can the supply give the voltages the commanded motion needs?
//!
//! The controller's own model says which voltages follow the reference exactly (zero error,
//! [`Controller::required_voltages`]). If those exceed the limit anywhere, the
//! robot cannot follow the motion, whatever the gains (MODEL.md §6).

use nalgebra::Vector3;
use omnitrack_core::{Reference, Trajectory};

use crate::run::controller::Controller;

/// The largest voltage a motion needs, and where.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreflightReport {
    /// Largest |u_i| the motion needs, V.
    pub peak_required_v: f64,
    /// When, s.
    pub at_t_s: f64,
    /// Which wheel, 1-based.
    pub wheel: usize,
    /// The supply limit, V.
    pub limit_v: f64,
}

/// A motion the supply cannot give.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the commanded motion cannot be followed: at t = {:.3} s it needs {:.2} V on wheel {} \
     (desired speed {speed_m_s:.3} m/s, acceleration {accel_m_s2:.3} m/s^2) but the supply gives \
     {:.2} V; under the controller's `{variant}` model the robot tops out at {top_speed_m_s:.3} m/s \
     in that direction at {:.2} V. Lower the speed or acceleration, or raise the voltage limit to at \
     least {:.2} V{}",
    report.at_t_s, report.peak_required_v, report.wheel, report.limit_v, report.limit_v, report.peak_required_v,
    proposal.as_ref().map(|p| format!("; or plan it: {p}")).unwrap_or_default()
)]
pub struct Infeasible {
    /// Where it fails.
    pub report: PreflightReport,
    /// Desired translational speed there, m/s.
    pub speed_m_s: f64,
    /// Desired translational acceleration there, m/s².
    pub accel_m_s2: f64,
    /// Steady top speed in the same direction at the limit, m/s.
    pub top_speed_m_s: f64,
    /// The controller model's variant name.
    pub variant: &'static str,
    /// The fastest feasible time-scaling of the same path, as a `[trajectory]` table, when
    /// there is one ([`crate::spec::trajectory::TrajectorySpec::time_scaled_proposal`]).
    pub proposal: Option<String>,
}

/// Samples `trajectory` every `period_s` over `[0, duration_s]` and compares the voltages it
/// needs with the controller's limit (a controller without a model passes).
pub fn check_supply<const N: usize, C: Controller<N> + ?Sized, Tr: Trajectory<f64> + ?Sized>(
    controller: &C,
    trajectory: &Tr,
    duration_s: f64,
    period_s: f64,
) -> Result<PreflightReport, Infeasible> {
    let limit = controller.voltage_limit_v();
    let need = |r: &Reference<f64>| controller.required_voltages(r).unwrap_or_else(nalgebra::SVector::zeros);
    let steps = (duration_s / period_s).round().max(1.0) as usize;
    let mut worst = PreflightReport { peak_required_v: 0.0, at_t_s: 0.0, wheel: 1, limit_v: limit };
    let mut worst_ref = trajectory.sample(0.0);
    for k in 0..=steps {
        let t = k as f64 * period_s;
        let r = trajectory.sample(t);
        let u = need(&r);
        let (i, v) = u.iter().enumerate().fold((0, 0.0_f64), |b, (i, v)| if v.abs() > b.1 { (i, v.abs()) } else { b });
        if v > worst.peak_required_v {
            worst = PreflightReport { peak_required_v: v, at_t_s: t, wheel: i + 1, limit_v: limit };
            worst_ref = r;
        }
    }
    if worst.peak_required_v <= limit {
        return Ok(worst);
    }
    let vel = worst_ref.velocity_world;
    let speed = (vel.x * vel.x + vel.y * vel.y).sqrt();
    let acc = worst_ref.accel_world;
    let top_speed = if speed > 0.0 {
        let unit = Reference {
            pose_world: worst_ref.pose_world,
            velocity_world: Vector3::new(vel.x / speed, vel.y / speed, 0.0),
            accel_world: Vector3::zeros(),
        };
        limit / need(&unit).amax()
    } else {
        0.0
    };
    Err(Infeasible {
        report: worst,
        speed_m_s: speed,
        accel_m_s2: (acc.x * acc.x + acc.y * acc.y).sqrt(),
        top_speed_m_s: top_speed,
        variant: controller.model_name(),
        proposal: None,
    })
}

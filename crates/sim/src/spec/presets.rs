//! The shipped scenarios as code, for tests and benchmarks; each is checked against its file
//! in `configs/scenarios/` by the config reader's tests.

use nalgebra::Vector3;
use omnitrack_core::{Circle, CtlcGains, FeedforwardForm, ModelVariant, SlipAwareGains, StraightLine, VoltageLimit};

use super::controller::{ControlLaw, ControllerSpec};
use super::plant::PlantSpec;
use super::robot::RobotSpec;
use super::scenario::{Scenario, SupplyCheck};
use super::trajectory::TrajectorySpec;
use crate::plant::slipping::SlipParams;
use crate::plant::terrain::Terrain;
use crate::run::closed_loop::ControlTiming;
use crate::sensing::spec::FeedbackSpec;

/// The paper's Fig. 5 (MODEL.md §6): circle r = 0.5 m, ω = 0.8 rad/s from (0, −0.5, 0) at
/// rest, 10 s, CTLC at 1 kHz with a 24 V limit (clip), controller and plant `consistent`.
pub fn fig5() -> Scenario {
    Scenario {
        name: "fig5".into(),
        description: "Huang, Cao & Leng (2010) Fig. 5: CTLC tracking the circle of eq. (21)".into(),
        robot: RobotSpec::paper(),
        plant: PlantSpec::Model { variant: ModelVariant::Consistent },
        controller: ControllerSpec {
            law: ControlLaw::Ctlc {
                variant: ModelVariant::Consistent,
                gains: CtlcGains::paper(),
                form: FeedforwardForm::Exact,
                robot: None,
            },
            limit: VoltageLimit::new(24.0, omnitrack_core::SaturationPolicy::Clip).expect("24 V is a valid limit"),
        },
        trajectory: TrajectorySpec::Circle(Circle::paper(omnitrack_core::HeadingMode::Fixed(0.0))),
        initial_pose_world: Vector3::new(0.0, -0.5, 0.0),
        initial_twist_body: Vector3::zeros(),
        duration_s: 10.0,
        timing: ControlTiming::Sampled { period_s: 1e-3, substeps: 1, integrator: crate::Integrator::Rk4 },
        supply_check: SupplyCheck::Error,
        feedback: FeedbackSpec::Truth,
    }
}

/// The paper's Fig. 7 as `configs/scenarios/fig7.toml` states it: 1.5 m/s along x after a
/// 1.5 s smooth ramp, a 10 mm bar under wheel 1 at x = 1.85 m, CTLC on `variant` at 1 kHz
/// with a 36 V supply (clip), the slipping plant integrated by the adaptive Rosenbrock-W method
/// at rtol 3e-3 (docs/INTEGRATORS.md).
pub fn fig7(variant: ModelVariant) -> Scenario {
    let mut s = fig5();
    s.name = "fig7".into();
    s.description = "Huang, Cao & Leng (2010) Fig. 7: 1.5 m/s along x over a 10 mm obstacle, slipping plant".into();
    s.plant = PlantSpec::Slipping {
        slip: SlipParams::default(),
        terrain: Terrain {
            obstacles: vec![crate::plant::terrain::Obstacle { center_m: [2.005, 0.150], size_m: [0.01, 0.04], height_m: 0.01 }],
            ..Terrain::default()
        },
    };
    s.controller = ControllerSpec {
        law: ControlLaw::Ctlc { variant, gains: CtlcGains::paper(), form: FeedforwardForm::Exact, robot: None },
        limit: VoltageLimit::new(36.0, omnitrack_core::SaturationPolicy::Clip).expect("36 V is a valid limit"),
    };
    s.trajectory = TrajectorySpec::Line(StraightLine::new(Vector3::zeros(), 0.0, 1.5, 1.5).expect("a valid line"));
    s.initial_pose_world = Vector3::zeros();
    s.duration_s = 4.0;
    s.timing = ControlTiming::Sampled { period_s: 1e-3, substeps: 1, integrator: crate::Integrator::RosenbrockW2Adaptive { rtol: 3e-3 } };
    s
}

/// The slip-aware controller of the shipped scenarios on the paper's robot: the default gains
/// with observer bandwidth `beta_rad_s`, traction from the robot's `[contact]` table with slip
/// flagged at 0.05 m/s, and μ estimated if `estimate_mu` (it needs a twist that does not come
/// from the wheels themselves: the true state, not odometry).
pub fn slip_aware_law(beta_rad_s: f64, estimate_mu: bool) -> ControlLaw {
    let mut gains = SlipAwareGains::default_gains();
    gains.observer_bandwidth_rad_s = beta_rad_s;
    ControlLaw::SlipAware {
        variant: ModelVariant::Consistent,
        gains,
        traction: Some(SlipParams::default().traction_model(0.05, estimate_mu)),
        robot: None,
    }
}

/// The fused feedback of the slip-aware scenarios: [`crate::sensing::spec::example_fused`] with the
/// odometry's scale estimated and the odometry trusted a little more for it.
pub fn slip_aware_fused_feedback(seed: u64) -> FeedbackSpec {
    let mut f = crate::sensing::spec::example_fused(seed);
    if let FeedbackSpec::Fused { ekf, estimate_odometry_scale, .. } = &mut f {
        *estimate_odometry_scale = true;
        ekf.twist_sigma = Vector3::new(0.007, 0.007, 0.003);
        ekf.twist_sigma_per_speed = Vector3::new(0.12, 0.12, 0.12);
    }
    f
}

/// `configs/scenarios/fig5_slip_aware.toml`: Fig. 5 with the slip-aware controller (observer
/// at 60 rad/s) fed [`slip_aware_fused_feedback`].
pub fn fig5_slip_aware() -> Scenario {
    let mut s = fig5();
    s.name = "fig5-slip-aware".into();
    s.description = "Fig. 5 circle, slip-aware controller fed the fused estimate".into();
    s.controller.law = slip_aware_law(60.0, false);
    s.feedback = slip_aware_fused_feedback(1);
    s
}

/// `configs/scenarios/fig7_slip_aware.toml`: Fig. 7 (the same plant, obstacle, 36 V and
/// reference) with the slip-aware controller (observer at 200 rad/s) fed the true state.
pub fn fig7_slip_aware() -> Scenario {
    let mut s = fig7(ModelVariant::Consistent);
    s.name = "fig7-slip-aware".into();
    s.description = "Fig. 7 on the slipping plant, slip-aware controller on consistent, true state".into();
    s.controller.law = slip_aware_law(200.0, false);
    s.controller.limit = VoltageLimit::new(36.0, omnitrack_core::SaturationPolicy::Scale).expect("36 V is a valid limit");
    s
}

/// `configs/scenarios/fig7_slip_aware_fused.toml`: [`fig7_slip_aware`] with the observer at
/// 60 rad/s, fed [`slip_aware_fused_feedback`].
pub fn fig7_slip_aware_fused() -> Scenario {
    let mut s = fig7_slip_aware();
    s.name = "fig7-slip-aware-fused".into();
    s.description = "Fig. 7 on the slipping plant, slip-aware controller fed the fused estimate".into();
    s.controller.law = slip_aware_law(60.0, false);
    s.feedback = slip_aware_fused_feedback(1);
    s
}

//! The strongest test there is (MODEL.md §5): with the plant equal to the controller's model
//! and no voltage limit, the tracking error obeys `ë + K_v ė + K_p e = 0` on each axis, so
//! the simulated error must match that linear ODE's closed-form solution.

use nalgebra::{Vector3, Vector6};
use omnitrack_core::{
    Circle, Ctlc, CtlcGains, DynamicModel, FeedforwardForm, HeadingMode, ModelVariant, RobotParams, Trajectory, VoltageLimit, WheelLayout,
};
use omnitrack_sim::{ControlTiming, ModelPlant, Sample, simulate};

/// Closed-form solution of `ë + kv ė + kp e = 0`, `e(0) = e0`, `ė(0) = v0`, at `t`
/// (under-, critically or over-damped). Written independently of the simulator.
fn closed_form(kp: f64, kv: f64, e0: f64, v0: f64, t: f64) -> f64 {
    let sigma = kv / 2.0;
    let disc = kp - sigma * sigma;
    if disc > 1e-12 {
        let wd = disc.sqrt();
        (-sigma * t).exp() * (e0 * (wd * t).cos() + (v0 + sigma * e0) / wd * (wd * t).sin())
    } else if disc < -1e-12 {
        let s = (-disc).sqrt();
        let (r1, r2) = (-sigma + s, -sigma - s);
        let c1 = (v0 - r2 * e0) / (r1 - r2);
        let c2 = e0 - c1;
        c1 * (r1 * t).exp() + c2 * (r2 * t).exp()
    } else {
        (-sigma * t).exp() * (e0 + (v0 + sigma * e0) * t)
    }
}

fn paper_layout() -> WheelLayout<f64, 4> {
    WheelLayout::symmetric(0.2125, std::f64::consts::FRAC_PI_4).unwrap()
}

/// Largest deviation, over 10 s, of the simulated error from the closed form, m (or rad).
fn max_deviation(variant: ModelVariant, heading: HeadingMode<f64>, form: FeedforwardForm, initial: Vector6<f64>) -> f64 {
    let model = DynamicModel::new(&RobotParams::paper(), &paper_layout(), variant).unwrap();
    let gains = CtlcGains::paper();
    let ctlc = Ctlc::new(model.clone(), gains, VoltageLimit::unlimited()).unwrap().with_form(form);
    let plant = ModelPlant::new(model);
    let traj = Circle::paper(heading);
    let r0 = traj.sample(0.0);
    let pose0 = Vector3::new(initial[0], initial[1], initial[2]);
    let xdot0 = omnitrack_core::body_to_world(initial[2], &Vector3::new(initial[3], initial[4], initial[5]));
    let e0 = pose0 - r0.pose_world;
    let v0 = xdot0 - r0.velocity_world;
    let mut worst: f64 = 0.0;
    let mut obs = |s: &Sample<'_, 4>| {
        for axis in 0..3 {
            let want = closed_form(gains.kp[axis], gains.kv[axis], e0[axis], v0[axis], s.t_s);
            worst = worst.max((s.command.error_world[axis] - want).abs());
        }
    };
    simulate(&plant, &mut ctlc.clone(), &traj, initial, 10.0, ControlTiming::Continuous { step_s: 5e-4 }, &mut obs).unwrap();
    worst
}

const FIG5_START: [f64; 6] = [0.0, -0.5, 0.0, 0.0, 0.0, 0.0];

#[test]
fn consistent_model_error_follows_eq_20_closed_form() {
    let d = max_deviation(ModelVariant::Consistent, HeadingMode::Fixed(0.0), FeedforwardForm::Exact, Vector6::from(FIG5_START));
    eprintln!("consistent: {d:e}");
    assert!(d < 1e-8, "deviation {d:e}");
}

#[test]
fn paper_model_error_follows_eq_20_closed_form() {
    let d = max_deviation(ModelVariant::Paper, HeadingMode::Fixed(0.0), FeedforwardForm::Exact, Vector6::from(FIG5_START));
    assert!(d < 1e-8, "deviation {d:e}");
}

#[test]
fn turning_with_the_path_error_follows_eq_20_closed_form() {
    // θ_d = ω t: the robot turns, so the E5 term matters
    let d = max_deviation(ModelVariant::Consistent, HeadingMode::AlongPath, FeedforwardForm::Exact, Vector6::from(FIG5_START));
    assert!(d < 1e-8, "deviation {d:e}");
    // and from an initial error in every coordinate, with the robot already moving
    let start = Vector6::new(0.05, -0.42, 0.3, 0.1, -0.2, 0.5);
    let d = max_deviation(ModelVariant::Paper, HeadingMode::AlongPath, FeedforwardForm::Exact, start);
    assert!(d < 1e-8, "deviation {d:e}");
}

#[test]
fn dropping_the_e5_term_breaks_eq_20_when_turning() {
    // Eq. (18) as printed drops G ω (V_y, −V_x, 0)ᵀ: MODEL.md E5 says ~8.7 mm steady error.
    let d = max_deviation(ModelVariant::Consistent, HeadingMode::AlongPath, FeedforwardForm::AsPrinted, Vector6::from(FIG5_START));
    eprintln!("as printed, turning: {d:e}");
    assert!(d > 5e-3, "deviation {d:e}: the test must be able to see the missing term");
    // with θ_d = 0 the term is zero only once ω has decayed; it is small but not zero
    let d0 = max_deviation(ModelVariant::Consistent, HeadingMode::Fixed(0.0), FeedforwardForm::AsPrinted, Vector6::from(FIG5_START));
    assert!(d0 < d);
}

#[test]
fn closed_form_helper_solves_its_ode() {
    // check the helper itself by finite differences, in all three damping regimes
    for (kp, kv) in [(42.5, 7.5), (4.0, 4.0), (1.0, 5.0)] {
        for t in [0.1, 0.7, 2.3] {
            let h = 1e-4;
            let f = |t| closed_form(kp, kv, 0.3, -0.4, t);
            let d1 = (f(t + h) - f(t - h)) / (2.0 * h);
            let d2 = (f(t + h) - 2.0 * f(t) + f(t - h)) / (h * h);
            assert!((d2 + kv * d1 + kp * f(t)).abs() < 1e-4, "kp={kp} kv={kv} t={t}");
        }
        assert!((closed_form(kp, kv, 0.3, -0.4, 0.0) - 0.3).abs() < 1e-15);
    }
}

#[test]
fn printed_eq_18_leaves_a_steady_error_of_about_9_mm_when_turning() {
    // MODEL.md E5: about 6.5 N missing on the circle with θ_d = ω t, ~8.7 mm steady error.
    let model = DynamicModel::new(&RobotParams::paper(), &paper_layout(), ModelVariant::Consistent).unwrap();
    let ctlc = Ctlc::new(model.clone(), CtlcGains::paper(), VoltageLimit::unlimited()).unwrap().with_form(FeedforwardForm::AsPrinted);
    let plant = ModelPlant::new(model);
    let traj = Circle::paper(HeadingMode::AlongPath);
    let (mut lo, mut hi) = (f64::MAX, 0.0_f64);
    let mut obs = |s: &Sample<'_, 4>| {
        if s.t_s >= 6.0 {
            let e = s.command.error_world;
            let p = (e.x * e.x + e.y * e.y).sqrt();
            lo = lo.min(p);
            hi = hi.max(p);
        }
    };
    simulate(&plant, &mut ctlc.clone(), &traj, Vector6::from(FIG5_START), 10.0, ControlTiming::Continuous { step_s: 1e-3 }, &mut obs)
        .unwrap();
    eprintln!("steady position error with eq. (18) as printed: {:.2} to {:.2} mm", lo * 1e3, hi * 1e3);
    assert!(lo > 7.0e-3 && hi < 10.0e-3, "{lo} .. {hi}");
}

/// The last line of defence: a loop driven past every physical range (here RK4 at 4 s steps,
/// which scenarios refuse before the run) stops with `Unphysical` instead of running to the end
/// and reporting a 1e18 m error.
#[test]
fn a_loop_that_leaves_every_physical_range_stops_there() {
    let model = DynamicModel::new(&RobotParams::paper(), &paper_layout(), ModelVariant::Consistent).unwrap();
    let mut ctlc = Ctlc::new(model.clone(), CtlcGains::paper(), VoltageLimit::unlimited()).unwrap();
    let plant = ModelPlant::new(model);
    let traj = Circle::paper(HeadingMode::Fixed(0.0));
    let timing = ControlTiming::Sampled { period_s: 4.0, substeps: 1, integrator: omnitrack_sim::Integrator::Rk4 };
    let err = simulate(&plant, &mut ctlc, &traj, Vector6::from(FIG5_START), 40.0, timing, &mut ()).unwrap_err();
    assert!(matches!(err, omnitrack_sim::SimError::Unphysical { .. }), "{err}");
    assert!(err.to_string().contains("is no longer physical"), "{err}");
}

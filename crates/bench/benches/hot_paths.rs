//! The hot paths: one controller update, one model-plant RK4 step, one reference sample, and
//! the whole Fig. 5 closed loop (10 s at 1 kHz, no log). `cargo bench` runs them; the figures
//! are written down in docs/BENCHMARKS.md.

use divan::{Bencher, black_box};
use nalgebra::{SVector, Vector3, Vector6};
use omnitrack_bench::fixtures::{fig7_plant, slip_aware};
use omnitrack_core::{
    Circle, Ctlc, CtlcGains, DynamicModel, Estimate, HeadingMode, ModelVariant, RobotParams, Trajectory, VoltageLimit, WheelLayout,
};
use omnitrack_sim::ode::rk4_step;
use omnitrack_sim::spec::presets::fig5;
use omnitrack_sim::{ModelPlant, Plant, SummaryAccumulator, simulate};

fn main() {
    divan::main();
}

fn model<T: omnitrack_core::Real>() -> DynamicModel<T, 4> {
    let lay = WheelLayout::symmetric(T::lit(0.2125), T::lit(core::f64::consts::FRAC_PI_4)).unwrap();
    DynamicModel::new(&RobotParams::paper(), &lay, ModelVariant::Consistent).unwrap()
}

fn ctlc<T: omnitrack_core::Real>() -> Ctlc<T, 4> {
    Ctlc::new(model(), CtlcGains::paper(), VoltageLimit::new(T::lit(24.0), omnitrack_core::SaturationPolicy::Clip).unwrap()).unwrap()
}

#[divan::bench(types = [f64, f32], sample_count = 200, sample_size = 5000)]
fn controller_update<T: omnitrack_core::Real>(b: Bencher) {
    let c = ctlc::<T>();
    let traj = Circle::<T>::paper(HeadingMode::Fixed(T::zero()));
    let r = traj.sample(T::lit(1.3));
    let est = Estimate {
        pose_world: Vector3::new(T::lit(0.45), T::lit(-0.2), T::lit(0.01)),
        twist_body: Vector3::new(T::lit(0.2), T::lit(0.33), T::lit(-0.02)),
    };
    b.bench_local(|| black_box(c.update(black_box(&est), black_box(&r))));
}

/// The slip-aware controller's update beside the CTLC's (`controller_update`), in the same
/// run: observer, damping estimate, slip shares, PD, traction-aware allocation, limit.
#[divan::bench(types = [f64, f32], sample_count = 200, sample_size = 5000)]
fn controller_update_slip_aware<T: omnitrack_core::Real>(b: Bencher) {
    let mut c = slip_aware::<T>(false);
    let traj = Circle::<T>::paper(HeadingMode::Fixed(T::zero()));
    let r = traj.sample(T::lit(1.3));
    let est = Estimate {
        pose_world: Vector3::new(T::lit(0.45), T::lit(-0.2), T::lit(0.01)),
        twist_body: Vector3::new(T::lit(0.2), T::lit(0.33), T::lit(-0.02)),
    };
    let w = SVector::<T, 4>::new(T::lit(-3.5), T::lit(-3.6), T::lit(3.5), T::lit(3.6));
    c.update(T::zero(), &est, &r, Some(&w));
    let dt = T::lit(1e-3);
    b.bench_local(|| black_box(c.update(dt, black_box(&est), black_box(&r), black_box(Some(&w)))));
}

#[divan::bench(sample_count = 200, sample_size = 5000)]
fn reference_sample_circle(b: Bencher) {
    let traj = Circle::<f64>::paper(HeadingMode::Fixed(0.0));
    b.bench_local(|| black_box(traj.sample(black_box(1.3))));
}

#[divan::bench(sample_count = 200, sample_size = 5000)]
fn model_plant_rk4_step(b: Bencher) {
    let plant = ModelPlant::new(model::<f64>());
    let x = Vector6::new(0.4, -0.3, 0.2, 0.4, 0.1, 0.05);
    let u = SVector::<f64, 4>::new(5.0, -3.0, 4.0, 9.0);
    b.bench_local(|| black_box(plant.step(0.0, black_box(&x), black_box(&u), 1e-3)));
}

#[divan::bench(sample_count = 200, sample_size = 5000)]
fn model_plant_rk4_step_generic(b: Bencher) {
    // the same step through the generic integrator: four sin_cos instead of one
    let plant = ModelPlant::new(model::<f64>());
    let x = Vector6::new(0.4, -0.3, 0.2, 0.4, 0.1, 0.05);
    let u = SVector::<f64, 4>::new(5.0, -3.0, 4.0, 9.0);
    b.bench_local(|| black_box(rk4_step(|t, s: &Vector6<f64>| plant.derivatives(t, s, &u), 0.0, black_box(&x), 1e-3)));
}

#[divan::bench(sample_count = 200)]
fn fig5_closed_loop_10s_1khz(b: Bencher) {
    let s = fig5();
    let plant = ModelPlant::new(s.robot.model::<4>(ModelVariant::Consistent).unwrap());
    let mut c = Ctlc::new(s.robot.model::<4>(ModelVariant::Consistent).unwrap(), CtlcGains::paper(), s.controller.limit).unwrap();
    let x0 = ModelPlant::<4>::state(s.initial_pose_world, s.initial_twist_body);
    b.bench_local(|| {
        let mut summary = SummaryAccumulator::new();
        let out = simulate(&plant, &mut c, &s.trajectory, x0, s.duration_s, s.timing, &mut summary).unwrap();
        black_box((out, summary.summary()))
    });
}

/// Fig. 5's plant, CTLC, start state and period count, for the loops written out by hand.
fn fig5_parts() -> (omnitrack_sim::Scenario, ModelPlant<4>, Ctlc<f64, 4>, Vector6<f64>, usize) {
    let s = fig5();
    let plant = ModelPlant::new(s.robot.model::<4>(ModelVariant::Consistent).unwrap());
    let c = Ctlc::new(s.robot.model::<4>(ModelVariant::Consistent).unwrap(), CtlcGains::paper(), s.controller.limit).unwrap();
    let x0 = ModelPlant::<4>::state(s.initial_pose_world, s.initial_twist_body);
    let steps = (s.duration_s / 1e-3).round() as usize;
    (s, plant, c, x0, steps)
}

#[divan::bench(sample_count = 200)]
fn fig5_bare_loop_10s_1khz(b: Bencher) {
    // the floor under `fig5_closed_loop_10s_1khz`: the same reference, CTLC, plant steps and
    // summary written as four lines, without the onboard period's checks or the loop's guards
    let (s, plant, c, x0, steps) = fig5_parts();
    b.bench_local(|| {
        let mut x = x0;
        let mut worst = 0.0f64;
        for k in 0..=steps {
            let t = k as f64 * 1e-3;
            let est = Estimate { pose_world: plant.pose_world(&x), twist_body: plant.twist_body(&x) };
            let cmd = c.update(&est, &s.trajectory.sample(t));
            worst = worst.max(cmd.error_world.x * cmd.error_world.x + cmd.error_world.y * cmd.error_world.y);
            x = plant.step(t, &x, &cmd.u, 1e-3);
        }
        black_box((x, worst))
    });
}

#[divan::bench(sample_count = 200)]
fn fig5_onboard_loop_10s_1khz(b: Bencher) {
    // the bare loop with the robot's period between the plant and the controller: the
    // onboard loop's own cost, without the simulator's checks and observers
    use omnitrack_core::onboard::{Input, Limits, Wheels};
    let (s, plant, c, x0, steps) = fig5_parts();
    b.bench_local(|| {
        let mut onboard = omnitrack_core::Onboard::<f64, _, _, 4, 1>::new(None, c.clone(), &s.trajectory, Limits::unchecked());
        let (mut x, mut worst) = (x0, 0.0f64);
        for k in 0..=steps {
            let t = k as f64 * 1e-3;
            let est = Estimate { pose_world: plant.pose_world(&x), twist_body: plant.twist_body(&x) };
            let input = Input { t_s: t, wheels: Wheels::Speeds(plant.wheel_speeds(&x)), gyro_rad_s: None, poses: &[], state: Some(est) };
            let out = onboard.period(&input);
            let Some(cmd) = out.command.as_ref() else { break };
            worst = worst.max(cmd.error_world.x * cmd.error_world.x + cmd.error_world.y * cmd.error_world.y);
            x = plant.step(t, &x, &cmd.u, 1e-3);
        }
        black_box((x, worst))
    });
}

#[divan::bench(sample_count = 200, sample_size = 5000)]
fn sin_cos_f64(b: Bencher) {
    // the libm call every heading needs: the floor under the other figures
    b.bench_local(|| black_box(black_box(0.2_f64).sin_cos()));
}

#[divan::bench(sample_count = 200)]
fn fig5_closed_loop_10s_1khz_c_baseline(b: Bencher) {
    // the same loop in straightforward scalar C (crates/baseline), timed in the same run
    let s = fig5();
    let model = s.robot.model::<4>(omnitrack_core::ModelVariant::Consistent).unwrap();
    let c = omnitrack_baseline::Fig5C::new(&model, &omnitrack_core::CtlcGains::paper(), 24.0, 0.5, 0.8, 1e-3, 10.0);
    b.bench_local(|| black_box(c.run()));
}

/// One run of the shipped scenario `file` as `omnitrack batch` makes it: read from memory
/// through the loader, built, the supply check (shared with the batch's other runs), the loop
/// (its log kept only for an obstacle's figures), the summary as `summary.json` has it.
fn batch_run(b: Bencher, file: &str) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios").join(file);
    let files = omnitrack_cli::config::overrides::ScenarioFiles::read(&path).unwrap();
    let checked = omnitrack_sim::SupplyCache::new();
    b.bench_local(|| {
        let out = omnitrack_cli::batch::run_one_checked(&files, &[], &checked);
        assert!(matches!(out, omnitrack_cli::batch::Outcome::Done(_)));
        black_box(out)
    });
}

#[divan::bench(sample_count = 200)]
fn fig5_batch_run(b: Bencher) {
    batch_run(b, "fig5.toml");
}

#[divan::bench(sample_count = 20)]
fn fig7_batch_run(b: Bencher) {
    // Fig. 7 on the slipping plant, 4 s over the obstacle
    batch_run(b, "fig7.toml");
}

#[divan::bench(sample_count = 200, sample_size = 2000)]
fn slipping_plant_evaluate(b: Bencher) {
    // one evaluation of the slipping plant (4 wheels, an obstacle in the world, flat here)
    let (p, x, u) = fig7_plant();
    b.bench_local(|| black_box(p.evaluate(0.0, black_box(&x), black_box(&u)).derivative));
}

#[divan::bench(sample_count = 200, sample_size = 2000)]
fn slipping_plant_derivatives(b: Bencher) {
    // the integrators' path: the derivative only, no powers, stiffness or report
    let (p, x, u) = fig7_plant();
    b.bench_local(|| black_box(p.derivatives(0.0, black_box(&x), black_box(&u))));
}

/// Fig. 7 for 10 s (the obstacle at 2 s), controller on consistent: the default, the adaptive
/// Rosenbrock-W at rtol 3e-3 with the wheels' slip coupled to the twist in its W, against
/// Dormand–Prince at rtol 1e-3 (the default before) in the same run.
#[divan::bench(args = ["rosenbrock-w2-adaptive", "dormand-prince"], sample_count = 20)]
fn fig7_closed_loop_10s_slipping(b: Bencher, integrator: &str) {
    let mut s = omnitrack_sim::spec::presets::fig7(ModelVariant::Consistent);
    s.duration_s = 10.0;
    let integrator = match integrator {
        "dormand-prince" => omnitrack_sim::Integrator::DormandPrince45 { rtol: 1e-3 },
        _ => omnitrack_sim::Integrator::RosenbrockW2Adaptive { rtol: 3e-3 },
    };
    s.timing = omnitrack_sim::ControlTiming::Sampled { period_s: 1e-3, substeps: 1, integrator };
    b.bench_local(|| black_box(s.time_runs(1).unwrap()));
}

fn fused_feedback() -> (omnitrack_sim::Sensed<4>, omnitrack_core::Ctlc<f64, 4>) {
    let spec = omnitrack_sim::sensing::spec::example_fused(1);
    let layout = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
    let sensed = omnitrack_sim::Sensed::<4>::new(&spec, layout, 0.08, 14.0, Vector3::new(0.0, -0.5, 0.0)).unwrap();
    (sensed, ctlc::<f64>())
}

fn measurement(k: usize, pose: bool) -> omnitrack_sim::Measurements<4> {
    let t = k as f64 * 1e-3;
    omnitrack_sim::Measurements {
        t_s: t,
        counts: [0; 4],
        wheel_speeds_rad_s: SVector::<f64, 4>::new(-3.5, -3.6, 3.5, 3.6),
        gyro_rad_s: Some(0.001),
        poses: if pose { vec![(t - 0.05, Vector3::new(0.4 * t, -0.5, 0.0))] } else { Vec::new() },
    }
}

/// Odometry + EKF + CTLC for one period; every period brings a 50 ms old pose if `pose`.
fn control_step(b: Bencher, pose: bool) {
    let (mut f, c) = fused_feedback();
    let r = Circle::<f64>::paper(HeadingMode::Fixed(0.0)).sample(1.0);
    for k in 0..200 {
        f.step(&measurement(k, false));
    }
    let mut k = 200;
    b.bench_local(|| {
        k += 1;
        let (est, _) = f.step(black_box(&measurement(k, pose)));
        black_box(c.update(&est, &r))
    });
}

#[divan::bench(sample_count = 200, sample_size = 2000)]
fn control_step_fused(b: Bencher) {
    // the whole step on the robot: odometry + EKF prediction + CTLC + allocation + limit
    control_step(b, false);
}

#[divan::bench(sample_count = 200, sample_size = 2000)]
fn control_step_fused_slip_aware(b: Bencher) {
    // the same step with the slip-aware controller (estimation + control + allocation)
    let (mut f, _) = fused_feedback();
    let mut c = slip_aware::<f64>(false);
    let r = Circle::<f64>::paper(HeadingMode::Fixed(0.0)).sample(1.0);
    for k in 0..200 {
        let m = measurement(k, false);
        let (est, _) = f.step(&m);
        c.update(1e-3, &est, &r, Some(&m.wheel_speeds_rad_s));
    }
    let mut k = 200;
    b.bench_local(|| {
        k += 1;
        let m = measurement(k, false);
        let (est, _) = f.step(black_box(&m));
        black_box(c.update(1e-3, &est, &r, Some(&m.wheel_speeds_rad_s)))
    });
}

#[divan::bench(sample_count = 200, sample_size = 200)]
fn control_step_fused_with_delayed_pose(b: Bencher) {
    // the same with a pose measurement 50 ms old: the update and the re-run of 50 predictions
    control_step(b, true);
}

#[divan::bench(sample_count = 200, sample_size = 2000)]
fn bridge_round_trip(b: Bencher) {
    // one line in, one line out, without the pipes: parse, estimate, control, format
    let (f, c) = fused_feedback();
    let traj = Circle::<f64>::paper(HeadingMode::Fixed(0.0));
    let limits = omnitrack_core::onboard::Limits {
        max_gap_s: 0.05,
        max_wheel_speed_rad_s: 1e3,
        max_gyro_rad_s: 100.0,
        rad_per_count: 1e-4,
        period_s: 0.0,
    };
    let mut bridge =
        omnitrack_sim::bridge::Bridge::new(omnitrack_sim::bridge::Columns::speeds(4), f.estimator().clone(), Box::new(c), traj, limits);
    let mut k = 0usize;
    let mut line = String::new();
    b.bench_local(|| {
        k += 1;
        line.clear();
        use std::fmt::Write as _;
        let _ = write!(line, "{} -3.5 -3.6 3.5 3.6", k as f64 * 1e-3);
        let t = omnitrack_sim::bridge::time_field(bridge.columns(), &line).to_string();
        let a = bridge.line(black_box(&line)).unwrap();
        black_box(omnitrack_sim::bridge::format_answer(&t, &a.u_v))
    });
}

#[divan::bench(sample_count = 100, sample_size = 5000)]
fn tanh_f64(b: Bencher) {
    // the traction law's libm call, four per slipping-plant evaluation
    b.bench_local(|| black_box(black_box(0.37_f64).tanh()));
}

/// A 60 s log at 1 kHz of the paper's robot on the model plant under the sysid experiment's
/// schedule (the voltages as the schedule ramps them, the wheel spins as the plant has them).
fn sysid_log_60s() -> omnitrack_sim::record::measurements::MeasurementLog {
    let robot = omnitrack_sim::spec::robot::RobotSpec::paper();
    let segments = omnitrack_sim::spec::experiment::sysid(&robot, 24.0, 2.0, None).unwrap();
    let plant = ModelPlant::new(robot.model::<4>(ModelVariant::Consistent).unwrap());
    let layout = robot.layout::<4>().unwrap();
    let mut x = ModelPlant::<4>::state(Vector3::zeros(), Vector3::zeros());
    let voltage = |t: f64| -> SVector<f64, 4> {
        let (mut before, mut u) = (SVector::zeros(), SVector::zeros());
        for s in &segments {
            if t < s.at_s {
                break;
            }
            let target = SVector::<f64, 4>::from_column_slice(&s.u_v);
            let w = if s.ramp_s > 0.0 { ((t - s.at_s) / s.ramp_s).min(1.0) } else { 1.0 };
            u = before + (target - before) * w;
            before = u;
        }
        u
    };
    let mut log = omnitrack_sim::record::measurements::MeasurementLog {
        wheels: 4,
        t_s: Vec::new(),
        wheel_speeds_rad_s: Vec::new(),
        gyro_rad_s: Vec::new(),
        poses: Vec::new(),
        voltages_v: Vec::new(),
    };
    for k in 0..60_000 {
        let t = k as f64 * 1e-3;
        let u = voltage(t);
        let w = layout.hub_speeds(&plant.twist_body(&x)) / robot.params.wheel_radius;
        log.t_s.push(t);
        log.wheel_speeds_rad_s.push(w.iter().copied().collect());
        log.gyro_rad_s.push(f64::NAN);
        log.poses.push(None);
        log.voltages_v.push(u.iter().copied().collect());
        x = plant.step(t, &x, &u, 1e-3);
    }
    log
}

/// Identification of a 60 s log at 1 kHz (issue 11's target: under 1 s): the creep-aware fit
/// with the floor's μ known (one of the program's passes), against the rigid fit of the same
/// windows in the same run.
#[divan::bench(args = ["creep-aware", "rigid"], sample_count = 10)]
fn identify_60s_log(b: Bencher, fit: &str) {
    let log = sysid_log_60s();
    let robot = omnitrack_sim::spec::robot::RobotSpec::paper();
    let opts = omnitrack_sim::identify::IdentifyOptions {
        floor_mu: Some(1.5),
        mass_kg: Some(20.0),
        creep: fit == "creep-aware",
        ..Default::default()
    };
    b.bench_local(|| black_box(omnitrack_sim::identify::identify(&robot, std::slice::from_ref(&log), opts).unwrap()));
}

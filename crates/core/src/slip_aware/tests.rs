use super::allocation::minimax;
use super::*;
use crate::allocation::SaturationPolicy;
use crate::contact::Contact;
use std::vec::Vec;

fn layout() -> WheelLayout<f64, 4> {
    WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap()
}

fn traction() -> TractionModel<f64> {
    TractionModel { contact: Contact::paper_floor(), slip_threshold_m_s: 0.05, estimate_mu: true }
}

fn controller(traction: Option<TractionModel<f64>>) -> SlipAware<f64, 4> {
    SlipAware::new(
        &RobotParams::paper(),
        &layout(),
        ModelVariant::Consistent,
        SlipAwareGains::default_gains(),
        VoltageLimit::new(24.0, SaturationPolicy::Clip).unwrap(),
        traction,
    )
    .unwrap()
}

#[test]
fn minimax_is_the_exact_minimum() {
    let a = [3.0, -1.0, 2.0, 0.5];
    let b = [1.0, 1.0, -2.0, 0.3];
    let w = [1.0, 2.0, 1.0, 0.5];
    let (best, arg) = minimax(&a, &b, &w, -10.0, 10.0);
    // dense search for the same minimum
    let f = |l: f64| (0..4).map(|i| ((a[i] + b[i] * l) / w[i]).abs()).fold(0.0, f64::max);
    let dense = (0..200_001).map(|k| -10.0 + k as f64 * 1e-4).map(f).fold(f64::INFINITY, f64::min);
    // the grid's 1e-4 steps on slopes up to 4 miss the kink by at most 4e-4
    assert!(best <= dense + 1e-12 && dense - best < 4e-4, "{best} vs {dense}");
    assert!((f(arg) - best).abs() < 1e-12);
    // the end of the interval when the minimum lies beyond it
    let (_, arg) = minimax(&a, &b, &w, 5.0, 10.0);
    assert_eq!(arg, 5.0);
}

#[test]
fn without_traction_and_disturbance_it_is_the_ctlc_at_the_reference() {
    // at the reference state (zero error), first update: the voltages are the
    // feedforward the supply check uses
    let mut c = controller(None);
    let r = Reference::<f64> {
        pose_world: Vector3::new(0.1, 0.2, 0.3),
        velocity_world: Vector3::new(0.4, -0.1, 0.2),
        accel_world: Vector3::new(0.3, 0.1, 0.0),
    };
    let (s, co) = r.pose_world.z.sin_cos();
    let est = Estimate { pose_world: r.pose_world, twist_body: rotate(co, -s, &r.velocity_world) };
    let cmd = c.update(0.0, &est, &r, None);
    assert!((cmd.u - c.required_voltages(&r)).norm() < 1e-12);
    assert!(cmd.u_feedback.norm() < 1e-12);
}

#[test]
fn the_allocation_gives_the_asked_force_and_balances_grip() {
    // a robot accelerating hard forward: load moves to the rear wheels (2, 3 at 135°, 225°);
    // the null space shifts force to them, the body force stays what the law asks
    let mut with = controller(Some(traction()));
    let mut without = controller(None);
    let r =
        Reference { pose_world: Vector3::zeros(), velocity_world: Vector3::new(0.5, 0.0, 0.0), accel_world: Vector3::new(4.0, 0.0, 0.0) };
    let est = Estimate { pose_world: Vector3::zeros(), twist_body: Vector3::new(0.5, 0.0, 0.0) };
    let a = with.update(0.0, &est, &r, None);
    let b = without.update(0.0, &est, &r, None);
    let hp = *with.model().h_prime();
    assert!((hp * a.u - hp * b.u).norm() < 1e-9, "body force changed");
    let loads = with.state().loads;
    assert!(loads[1] > loads[0] && loads[2] > loads[3], "{loads:?}");
    // traction use evened out: the worst wheel uses less grip than min-norm gives it
    let d = Drive::new(&RobotParams::paper());
    let hub = layout().j() * est.twist_body;
    let acc = Vector3::new(4.0, 0.0, 0.0);
    let hub_acc = layout().j() * acc;
    let use_of = |u: &SVector<f64, 4>| (0..4).map(|i| (d.hub_force(u[i], hub[i], hub_acc[i]) / (1.5 * loads[i])).abs()).fold(0.0, f64::max);
    assert!(use_of(&a.u) < use_of(&b.u) - 1e-3, "{} vs {}", use_of(&a.u), use_of(&b.u));
    assert!(a.u.amax() <= 24.0);
}

#[test]
fn beyond_grip_the_acceleration_is_scaled_and_its_direction_kept() {
    let mut t = traction();
    t.contact.floor_mu = 0.2; // 1.96 m/s² of grip at most
    let mut c = controller(Some(t));
    let r = Reference { pose_world: Vector3::zeros(), velocity_world: Vector3::zeros(), accel_world: Vector3::new(3.0, 3.0, 0.0) };
    let est = Estimate { pose_world: Vector3::zeros(), twist_body: Vector3::zeros() };
    let cmd = c.update(0.0, &est, &r, None);
    let k = c.state().accel_scale;
    assert!(k > 0.2 && k < 0.9, "{k}");
    assert!(c.state().traction_use <= 1.0 + 1e-9);
    let f = c.model().h_prime() * cmd.u;
    assert!((f.x / f.y - 1.0).abs() < 1e-6, "direction {f}");
}

#[test]
fn the_observer_finds_a_constant_force() {
    // a model plant pushed by a constant 30 N along x: the observer's ŵ, the force the
    // plant has beyond the model, goes to +30 N and the robot back to its place
    let mut c = controller(None);
    let m = c.model().clone();
    let mut v = Vector3::zeros();
    let mut pose = Vector3::zeros();
    let r = Reference { pose_world: Vector3::zeros(), velocity_world: Vector3::zeros(), accel_world: Vector3::zeros() };
    let push = Vector3::new(30.0, 0.0, 0.0);
    let dt = 1e-3;
    let mut errs = Vec::new();
    for k in 0..3000 {
        let cmd = c.update(if k == 0 { 0.0 } else { dt }, &Estimate { pose_world: pose, twist_body: v }, &r, None);
        for _ in 0..10 {
            let a = m.body_acceleration(&v, &cmd.u) + m.g_inv() * push;
            v += a * (dt / 10.0);
            pose += v * (dt / 10.0);
        }
        errs.push(pose.x.abs());
    }
    assert!((c.state().disturbance.x - 30.0).abs() < 0.5, "{}", c.state().disturbance);
    assert!(errs[2999] < 1e-5, "{}", errs[2999]);
}

//! The point-to-point planner on a benchmark set of 100 random start states and goals
//! (`tests/data/p2p_set.csv`, drawn by `draw_the_set` below), against the durations the
//! planner of 2026-12-24 (e5455d7, before issue 21's speed work) found for them: every plan
//! ends at its goal, never leaves the feasible set, and takes at most 2 % longer than that
//! planner's (shorter is allowed). The planning benchmarks time the same set.

use nalgebra::Vector3;
use omnitrack_core::Contact;
use omnitrack_core::plan::point_to_point::State;
use omnitrack_core::plan::{FeasibleSet, MotionLimits, PointToPoint, body_motion};
use omnitrack_core::{Drive, DynamicModel, ModelVariant, RobotParams, Trajectory, WheelLayout};

/// The set, as the benchmarks read it: start pose, start twist, goal pose, goal twist (world
/// frame: m, m, rad; m/s, m/s, rad/s) and the 2026-12-24 planner's duration, s.
const SET: &str = include_str!("data/p2p_set.csv");

/// The robot of the planning benchmarks: the paper's at 24 V, μ = 1.5, CoG 0.12 m, 15 % kept
/// for feedback.
fn robot() -> FeasibleSet<f64, 4> {
    let p = RobotParams::paper();
    let layout = WheelLayout::<f64, 4>::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
    let model = DynamicModel::new(&p, &layout, ModelVariant::Consistent).unwrap();
    let limits = MotionLimits { voltage_limit_v: 24.0, contact: Contact::paper_floor(), margin: 0.15 };
    FeasibleSet::new(model, Drive::new(&p), layout, limits).unwrap()
}

/// One row of the set: start, goal and the reference duration.
fn rows() -> Vec<(State<f64>, State<f64>, f64)> {
    SET.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("start_x"))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            assert_eq!(v.len(), 13, "{l}");
            let s = State { pose: Vector3::new(v[0], v[1], v[2]), twist: Vector3::new(v[3], v[4], v[5]) };
            let g = State { pose: Vector3::new(v[6], v[7], v[8]), twist: Vector3::new(v[9], v[10], v[11]) };
            (s, g, v[12])
        })
        .collect()
}

/// The largest use of the limits over 2,000 samples of a plan.
fn worst_use(s: &FeasibleSet<f64, 4>, p: &PointToPoint<f64>) -> f64 {
    (0..=2000).fold(0.0, |w: f64, k| {
        let (v, a) = body_motion(&p.sample(p.duration_s() * k as f64 / 2000.0));
        let f = s.check(&v, &a);
        w.max(f.voltage_use.max(f.traction_use))
    })
}

#[test]
fn every_plan_of_the_set_is_feasible_ends_at_its_goal_and_is_within_2_percent_of_the_reference() {
    let s = robot();
    let rows = rows();
    assert_eq!(rows.len(), 100);
    let (mut worst_ratio, mut sum_ratio) = (0.0f64, 0.0);
    let mut slower = Vec::new();
    for (k, (start, goal, reference)) in rows.iter().enumerate() {
        let p = match PointToPoint::plan(&s, start, goal) {
            Ok(p) => p,
            Err(e) => {
                slower.push(format!("move {k}: {e}"));
                continue;
            }
        };
        let end = p.sample(p.duration_s());
        assert!((end.pose_world - goal.pose).norm() < 1e-9, "move {k} ends at {}", end.pose_world);
        assert!((end.velocity_world - goal.twist).norm() < 0.02 * goal.twist.norm().max(1e-6), "move {k}: {}", end.velocity_world);
        let first = p.sample(0.0);
        assert!(
            (first.velocity_world - start.twist).norm() < 0.02 * start.twist.norm().max(1e-6),
            "move {k} starts at {}",
            first.velocity_world
        );
        let w = worst_use(&s, &p);
        assert!(w <= 1.0, "move {k}: worst use {w}");
        let ratio = p.duration_s() / reference;
        if ratio > 1.02 {
            slower.push(format!("move {k}: {} s against the reference's {reference} s", p.duration_s()));
        }
        worst_ratio = worst_ratio.max(ratio);
        sum_ratio += ratio;
    }
    eprintln!("durations over the reference: worst {worst_ratio:.4}, mean {:.4}", sum_ratio / 100.0);
    assert!(slower.is_empty(), "{} of 100 moves not planned within 2 % of the reference:\n{}", slower.len(), slower.join("\n"));
}

/// A small deterministic generator (splitmix64).
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// How the set was drawn (run once, with the planner of e5455d7:
/// `cargo test --release -p omnitrack-core --test planner_set -- --ignored --nocapture`, its
/// output is the file): starts anywhere in ±1 m, heading in ±π; 40 % at rest, the others at
/// 0.1–0.9 m/s in any direction turning at up to ±2 rad/s; goals 0.1–2.5 m away in any
/// direction, turned by up to ±π; a quarter of them arriving at 0.1–0.6 m/s. A draw the
/// planner refused (a start too fast to stop in time, a goal speed out of reach) is drawn
/// again, so the set is what the planner plans.
#[test]
#[ignore]
fn draw_the_set() {
    use core::f64::consts::PI;
    let s = robot();
    let mut seed = 20_261_224_u64;
    let mut u = |lo: f64, hi: f64| lo + (hi - lo) * uniform(&mut seed);
    println!("# 100 random moves for the point-to-point planner (tests/planner_set.rs draws them); duration_s by the planner of e5455d7");
    println!("start_x,start_y,start_th,start_vx,start_vy,start_w,goal_x,goal_y,goal_th,goal_vx,goal_vy,goal_w,duration_s");
    let (mut kept, mut refused) = (0, 0);
    while kept < 100 {
        let pose = Vector3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-PI, PI));
        let twist = if u(0.0, 1.0) < 0.4 {
            Vector3::zeros()
        } else {
            let (v, a) = (u(0.1, 0.9), u(-PI, PI));
            Vector3::new(v * a.cos(), v * a.sin(), u(-2.0, 2.0))
        };
        let (d, a) = (u(0.1, 2.5), u(-PI, PI));
        let gpose = pose + Vector3::new(d * a.cos(), d * a.sin(), u(-PI, PI));
        let gtwist = if u(0.0, 1.0) < 0.75 {
            Vector3::zeros()
        } else {
            let (v, a) = (u(0.1, 0.6), u(-PI, PI));
            Vector3::new(v * a.cos(), v * a.sin(), 0.0)
        };
        let (start, goal) = (State { pose, twist }, State { pose: gpose, twist: gtwist });
        match PointToPoint::plan(&s, &start, &goal) {
            Ok(p) => {
                let f = |v: &Vector3<f64>| format!("{},{},{}", v.x, v.y, v.z);
                println!("{},{},{},{},{}", f(&pose), f(&twist), f(&gpose), f(&gtwist), p.duration_s());
                kept += 1;
            }
            Err(_) => refused += 1,
        }
    }
    eprintln!("{refused} draws refused");
}

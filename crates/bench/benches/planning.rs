//! Planning: the point-to-point planner and the path time-scaling of `omnitrack_core::plan`,
//! beside the TIGERs 2-D bang-bang baseline (`omnitrack_bench::tigers`) in the same run.
//! `cargo bench -p omnitrack-bench --bench planning`.

use divan::{Bencher, black_box};
use nalgebra::Vector3;
use omnitrack_bench::tigers;
use omnitrack_core::plan::path::{CirclePath, Headed, Heading, Spline};
use omnitrack_core::plan::point_to_point::State;
use omnitrack_core::plan::{Ends, FeasibleSet, PointToPoint, Timed};

fn main() {
    divan::main();
    // each move of the benchmark set timed alone (its fastest of 5), the median over the set:
    // divan times the whole set, these say what one plan takes
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let s = set();
    let rows = benchmark_set();
    let mut rest = Vec::new();
    let mut moving = Vec::new();
    for (start, goal) in &rows {
        let fastest = (0..5)
            .map(|_| {
                let t = std::time::Instant::now();
                black_box(PointToPoint::plan(&s, black_box(start), goal).map(|p| p.duration_s()).ok());
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        if start.twist == Vector3::zeros() { rest.push(fastest) } else { moving.push(fastest) }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        1e6 * v[v.len() / 2]
    };
    println!(
        "benchmark set, one move at a time (fastest of 5 each), median: from rest {:.0} µs ({} moves), from a moving start {:.0} µs ({} moves)",
        median(&mut rest),
        rest.len(),
        median(&mut moving),
        moving.len()
    );
}

/// The 100 random moves of `crates/core/tests/planner_set.rs` (start, goal).
fn benchmark_set() -> Vec<(State<f64>, State<f64>)> {
    include_str!("../../core/tests/data/p2p_set.csv")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("start_x"))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            (
                State { pose: Vector3::new(v[0], v[1], v[2]), twist: Vector3::new(v[3], v[4], v[5]) },
                State { pose: Vector3::new(v[6], v[7], v[8]), twist: Vector3::new(v[9], v[10], v[11]) },
            )
        })
        .collect()
}

fn set() -> FeasibleSet<f64, 4> {
    omnitrack_bench::fixtures::planning_set()
}

#[divan::bench(sample_count = 2000, sample_size = 20)]
fn tigers_bang_bang_2d(b: Bencher) {
    // the shipped p2p's distance from a moving start; 1.17 m/s and 5 m/s² as box limits
    b.bench_local(|| black_box(tigers::bang_bang_2d(black_box([0.0, 0.0]), [0.3, -0.4], [1.2, 0.9], 1.17, 5.0, 1e-3)));
}

#[divan::bench(sample_count = 100, sample_size = 1)]
fn point_to_point_from_rest(b: Bencher) {
    // the shipped p2p: (1.2 m, 0.9 m) with a quarter turn, x, y and θ coupled, 96 grid points
    let s = set();
    let (start, goal) = (State::at_rest(Vector3::zeros()), State::at_rest(Vector3::new(1.2, 0.9, core::f64::consts::FRAC_PI_2)));
    b.bench_local(|| black_box(PointToPoint::plan(&s, black_box(&start), &goal).unwrap().duration_s()));
}

#[divan::bench(sample_count = 30, sample_size = 1)]
fn point_to_point_from_a_moving_start(b: Bencher) {
    // the same goal from 0.5 m/s across it: the path's start speed is searched (16 plans)
    let s = set();
    let start = State { pose: Vector3::zeros(), twist: Vector3::new(0.3, -0.4, 0.0) };
    let goal = State::at_rest(Vector3::new(1.2, 0.9, core::f64::consts::FRAC_PI_2));
    b.bench_local(|| black_box(PointToPoint::plan(&s, black_box(&start), &goal).unwrap().duration_s()));
}

#[divan::bench(sample_count = 10, sample_size = 1, counter = divan::counter::ItemsCount::new(100usize))]
fn point_to_point_benchmark_set(b: Bencher) {
    // the 100 random starts and goals of crates/core/tests/planner_set.rs, all planned (47
    // from rest, 53 from a moving start; a quarter arrive moving)
    let s = set();
    let rows = benchmark_set();
    b.bench_local(|| {
        for (start, goal) in &rows {
            black_box(PointToPoint::plan(&s, black_box(start), goal).map(|p| p.duration_s()).ok());
        }
    });
}

#[divan::bench(sample_count = 30, sample_size = 1)]
fn point_to_point_replan(b: Bencher) {
    // the moving-start move replanned 0.3 s in, 5 cm off its plan, warm-started from it
    // (PointToPoint::replan: one search step from the plan's place in its family)
    use omnitrack_core::Trajectory;
    let s = set();
    let start = State { pose: Vector3::zeros(), twist: Vector3::new(0.3, -0.4, 0.0) };
    let goal = State::at_rest(Vector3::new(1.2, 0.9, core::f64::consts::FRAC_PI_2));
    let first = PointToPoint::plan(&s, &start, &goal).unwrap();
    let on = first.sample(0.3);
    let off = State { pose: on.pose_world + Vector3::new(0.05, 0.0, 0.0), twist: on.velocity_world };
    b.bench_local(|| black_box(PointToPoint::replan(&s, black_box(&off), &goal, &first, 0.3).unwrap().duration_s()));
}

#[divan::bench(sample_count = 20, sample_size = 1)]
fn intercept_one_sighting(b: Bencher) {
    // one sighting of intercept.toml's ball, half-way: the robot moving at 0.6 m/s, the ball
    // at 0.5 m/s, 5 cm off its plan; one plan from a moving start to a moving goal, aimed with
    // the last plan's remaining time
    use omnitrack_core::plan::{Interceptor, MovingGoal, Sighting, Tolerance};
    let goal = MovingGoal { position_m: [2.0, 1.0].into(), velocity_m_s: [-0.8, 0.0].into(), deceleration_m_s2: 0.3, heading_rad: 0.0 };
    let start = State { pose: Vector3::new(0.3, 0.4, 0.0), twist: Vector3::new(0.1, 0.6, 0.0) };
    let i = Interceptor::new(set(), &start, Sighting::of(&goal, 1.0), 0.0, Tolerance::default()).unwrap();
    let seen = Sighting::of(&goal, 1.05);
    b.bench_local(|| {
        let mut i = i.clone();
        let off = State { pose: start.pose + Vector3::new(0.05, 0.0, 0.0), twist: start.twist };
        black_box(i.reference(1.05, black_box(&off), Some(seen)))
    });
}

#[divan::bench(sample_count = 100, sample_size = 1)]
fn time_scaling_a_100_point_circle(b: Bencher) {
    let s = set();
    let c = Headed::new(CirclePath::new([0.0, 0.5], 0.5, 1.0).unwrap(), Heading::AlongPath(0.0));
    b.bench_local(|| black_box(Timed::<_, f64, 100>::fastest(&s, black_box(c), Ends::rest_to_rest()).unwrap().duration_s()));
}

#[divan::bench(sample_count = 100, sample_size = 1)]
fn time_scaling_a_100_point_polyline(b: Bencher) {
    let s = set();
    let pts = [[0.0, 0.0], [1.0, 0.3], [1.6, 1.2], [0.8, 1.8], [0.0, 1.2], [-0.5, 0.4]];
    let p = Headed::new(Spline::new(&pts, None).unwrap(), Heading::AlongPath(0.0));
    b.bench_local(|| black_box(Timed::<_, f64, 100>::fastest(&s, black_box(p), Ends::rest_to_rest()).unwrap().duration_s()));
}

#[divan::bench(sample_count = 1000, sample_size = 100)]
fn path_limits_at_a_point(b: Bencher) {
    // the limits' a s̈ + b ṡ² + c ṡ forms at one point of the circle (twice per grid point)
    use omnitrack_core::plan::Path;
    let s = set();
    let c = Headed::new(CirclePath::new([0.0, 0.5], 0.5, 1.0).unwrap(), Heading::AlongPath(0.0));
    let p = c.at(0.7);
    b.bench_local(|| black_box(s.along(black_box(&p))));
}

#[divan::bench(sample_count = 1000, sample_size = 100)]
fn path_limits_interval(b: Bencher) {
    // the s̈ interval at one speed: per wheel a voltage bound and a friction cone
    use omnitrack_core::plan::Path;
    let s = set();
    let c = Headed::new(CirclePath::new([0.0, 0.5], 0.5, 1.0).unwrap(), Heading::AlongPath(0.0));
    let l = s.along(&c.at(0.7));
    b.bench_local(|| black_box(l.interval(black_box(0.8))));
}

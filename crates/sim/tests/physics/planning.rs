//! The point-to-point planner against a slow, dense direct method, and replanning from states
//! on a plan.
//!
//! The direct method: for a translation at a fixed heading the feasible set of (V, A) is
//! convex (voltages linear in V and A; each wheel's friction ellipse a second-order cone in
//! them, its normal load linear in A). So "is there a motion from the start to the goal at rest
//! in T seconds" is a second-order cone feasibility problem on a grid of piecewise-constant
//! accelerations, with the limits imposed at both ends of every step (then, by convexity, all
//! along it): no path is assumed, x and y are free. Bisection on T gives the optimum on that
//! grid; it is feasible everywhere, so it bounds the true optimum from above, and our plan must
//! be within 2 % of it (and can be shorter only by the grid's error).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{Vector2, Vector3};
use omnitrack_core::plan::point_to_point::State;
use omnitrack_core::plan::{FeasibleSet, MotionLimits, PointToPoint};
use omnitrack_core::{Contact, Drive, DynamicModel, ModelVariant, RobotParams, Trajectory, WheelLayout};

fn set(margin: f64) -> FeasibleSet<f64, 4> {
    let p = RobotParams::paper();
    let layout = WheelLayout::<f64, 4>::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
    let model = DynamicModel::new(&p, &layout, ModelVariant::Consistent).unwrap();
    let limits = MotionLimits {
        voltage_limit_v: 24.0,
        contact: Contact { floor_mu: 1.0, cog_height_m: 0.12, gravity_m_s2: 9.81, roller_grip_ratio: 0.8, ..Contact::paper_floor() },
        margin,
    };
    FeasibleSet::new(model, Drive::new(&p), layout, limits).unwrap()
}

/// The limits at heading 0 as affine maps of (vx, vy, ax, ay): per wheel, the voltage, the
/// hub force, the roller force and the load, each `base + Σ coef_j z_j`.
struct Affine {
    base: [[f64; 4]; 4],
    coef: [[[f64; 4]; 4]; 4],
}

fn affine(s: &FeasibleSet<f64, 4>) -> Affine {
    let eval = |z: [f64; 4]| {
        let f = s.check(&Vector3::new(z[0], z[1], 0.0), &Vector3::new(z[2], z[3], 0.0));
        core::array::from_fn::<[f64; 4], 4, _>(|i| [f.voltages_v[i], f.hub_force_n[i], f.roller_force_n[i], f.loads_n[i]])
    };
    let base = eval([0.0; 4]);
    let coef = core::array::from_fn(|j| {
        let mut z = [0.0; 4];
        z[j] = 1e-3;
        let e = eval(z);
        core::array::from_fn(|i| core::array::from_fn(|q| (e[i][q] - base[i][q]) / 1e-3))
    });
    Affine { base, coef }
}

/// Whether a motion from `(p0, v0)` to rest at `p1` in `t_s` seconds exists on `m` steps.
fn feasible_in(s: &FeasibleSet<f64, 4>, aff: &Affine, p0: Vector2<f64>, v0: Vector2<f64>, p1: Vector2<f64>, t_s: f64, m: usize) -> bool {
    let h = t_s / m as f64;
    let l = s.limits();
    let (usable_v, grip) = ((1.0 - l.margin) * l.voltage_limit_v, (1.0 - l.margin) * l.contact.floor_mu);
    // variables: p_k (2), v_k (2) for k = 0..=m, then a_k (2) for k < m
    let n = 4 * (m + 1) + 2 * m;
    let (pi, vi, ai) = (|k: usize, d: usize| 4 * k + d, |k: usize, d: usize| 4 * k + 2 + d, |k: usize, d: usize| 4 * (m + 1) + 2 * k + d);
    let mut trip: Vec<(usize, usize, f64)> = Vec::new();
    let mut b: Vec<f64> = Vec::new();
    let mut row = 0;
    let mut eq = |terms: &[(usize, f64)], rhs: f64, trip: &mut Vec<(usize, usize, f64)>, b: &mut Vec<f64>| {
        for &(c, v) in terms {
            trip.push((row, c, v));
        }
        b.push(rhs);
        row += 1;
    };
    // equalities: the ends and the dynamics
    for d in 0..2 {
        eq(&[(pi(0, d), 1.0)], p0[d], &mut trip, &mut b);
        eq(&[(vi(0, d), 1.0)], v0[d], &mut trip, &mut b);
        eq(&[(pi(m, d), 1.0)], p1[d], &mut trip, &mut b);
        eq(&[(vi(m, d), 1.0)], 0.0, &mut trip, &mut b);
        for k in 0..m {
            eq(&[(pi(k + 1, d), 1.0), (pi(k, d), -1.0), (vi(k, d), -h), (ai(k, d), -0.5 * h * h)], 0.0, &mut trip, &mut b);
            eq(&[(vi(k + 1, d), 1.0), (vi(k, d), -1.0), (ai(k, d), -h)], 0.0, &mut trip, &mut b);
        }
    }
    let zeros = row;
    // the affine quantity q of wheel i at (v_j, a_k), as (column, coefficient) terms
    let terms = |i: usize, q: usize, j: usize, k: usize| -> Vec<(usize, f64)> {
        vec![(vi(j, 0), aff.coef[0][i][q]), (vi(j, 1), aff.coef[1][i][q]), (ai(k, 0), aff.coef[2][i][q]), (ai(k, 1), aff.coef[3][i][q])]
    };
    // voltages: Ū − u ≥ 0 and Ū + u ≥ 0 (s = b − A x)
    let mut neg = 0;
    for k in 0..m {
        for j in [k, k + 1] {
            for i in 0..4 {
                for sign in [1.0, -1.0] {
                    for (c, v) in terms(i, 0, j, k) {
                        trip.push((row, c, sign * v));
                    }
                    b.push(usable_v - sign * aff.base[i][0]);
                    row += 1;
                    neg += 1;
                }
            }
        }
    }
    // the friction ellipses: (μ N, f, f_a / κ) in the cone
    let mut cones: Vec<SupportedConeT<f64>> = vec![SupportedConeT::ZeroConeT(zeros), SupportedConeT::NonnegativeConeT(neg)];
    for k in 0..m {
        for j in [k, k + 1] {
            for i in 0..4 {
                for (q, scale) in [(3, grip), (1, 1.0), (2, 1.0 / l.contact.roller_grip_ratio)] {
                    for (c, v) in terms(i, q, j, k) {
                        trip.push((row, c, -scale * v));
                    }
                    b.push(scale * aff.base[i][q]);
                    row += 1;
                }
                cones.push(SupportedConeT::SecondOrderConeT(3));
            }
        }
    }
    // compressed columns
    trip.sort_by_key(|&(r, c, _)| (c, r));
    let mut colptr = vec![0; n + 1];
    for &(_, c, _) in &trip {
        colptr[c + 1] += 1;
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    let a = CscMatrix::new(row, n, colptr, trip.iter().map(|t| t.0).collect(), trip.iter().map(|t| t.2).collect());
    let p = CscMatrix::zeros((n, n));
    let settings = DefaultSettingsBuilder::default().verbose(false).max_iter(200).build().unwrap();
    let mut solver = DefaultSolver::new(&p, &vec![0.0; n], &a, &b, &cones, settings).unwrap();
    solver.solve();
    matches!(solver.solution.status, SolverStatus::Solved | SolverStatus::AlmostSolved)
}

/// The shortest time on the dense grid, by bisection to 0.05 %.
fn dense_optimum(s: &FeasibleSet<f64, 4>, p0: Vector2<f64>, v0: Vector2<f64>, p1: Vector2<f64>, guess: f64) -> f64 {
    let aff = affine(s);
    let (mut lo, mut hi) = (0.5 * guess, 1.1 * guess);
    while !feasible_in(s, &aff, p0, v0, p1, hi, 300) {
        hi *= 1.2;
    }
    while hi - lo > 5e-4 * hi {
        let mid = 0.5 * (lo + hi);
        if feasible_in(s, &aff, p0, v0, p1, mid, 300) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[test]
fn the_planned_move_is_within_2_percent_of_the_dense_optimum() {
    let s = set(0.15);
    let cases = [
        ("1 m along x from rest", [0.0, 0.0], [0.0, 0.0], [1.0, 0.0]),
        ("the shipped diagonal from rest", [0.0, 0.0], [0.0, 0.0], [1.2, 0.9]),
        ("30 degrees off an axis", [0.0, 0.0], [0.0, 0.0], [1.0, 0.577]),
        ("a short hop", [0.0, 0.0], [0.0, 0.0], [0.2, 0.1]),
        ("from 0.5 m/s across the goal", [0.0, 0.0], [0.3, -0.4], [1.2, 0.9]),
        ("from 0.6 m/s away from it", [0.0, 0.0], [-0.6, 0.0], [0.8, 0.3]),
    ];
    let mut report = Vec::new();
    for (name, p0, v0, p1) in cases {
        let start = State { pose: Vector3::new(p0[0], p0[1], 0.0), twist: Vector3::new(v0[0], v0[1], 0.0) };
        let plan = PointToPoint::plan(&s, &start, &State::at_rest(Vector3::new(p1[0], p1[1], 0.0))).unwrap();
        let ours = plan.duration_s();
        let best = dense_optimum(&s, Vector2::from(p0), Vector2::from(v0), Vector2::from(p1), ours);
        let gap = ours / best - 1.0;
        report.push(format!("{name}: planned {ours:.4} s, dense optimum {best:.4} s, gap {:+.2} %", 100.0 * gap));
        // never faster than the optimum by more than the dense grid's own error
        assert!(gap > -0.01 && gap < 0.02, "{name}: {ours} s against the dense optimum's {best} s\n{}", report.join("\n"));
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn a_replan_from_a_state_on_the_plan_is_its_remainder_and_never_overshoots() {
    let s = set(0.15);
    let goal = State::at_rest(Vector3::new(1.2, 0.9, 0.6));
    let first = PointToPoint::plan(&s, &State::at_rest(Vector3::zeros()), &goal).unwrap();
    let d = first.duration_s();
    let dir = Vector2::new(1.2, 0.9).normalize();
    for f in [0.1, 0.3, 0.5, 0.7, 0.9] {
        let t = f * d;
        let r = first.sample(t);
        let again = PointToPoint::plan(&s, &State { pose: r.pose_world, twist: r.velocity_world }, &goal).unwrap();
        let left = d - t;
        // the remainder's time to within 1 % of the move (the path family differs from the
        // remainder's only in where its second control point sits)
        assert!((again.duration_s() - left).abs() < 0.01 * d, "at {f} of the move: {left} s left, replanned {} s", again.duration_s());
        // no overshoot: along the goal's direction the replanned move never passes the goal
        // (by more than 0.1 mm) and ends there at rest
        let k = 2000;
        let mut beyond: f64 = 0.0;
        for j in 0..=k {
            let p = again.sample(again.duration_s() * j as f64 / k as f64).pose_world;
            beyond = beyond.max((p.xy() - goal.pose.xy()).dot(&dir));
        }
        assert!(beyond < 1e-4, "at {f} of the move: the replan passes the goal by {beyond} m");
    }
}

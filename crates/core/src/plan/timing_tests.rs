use super::*;
use crate::contact::Contact;
use crate::drive::Drive;
use crate::geometry::WheelLayout;
use crate::model::{DynamicModel, ModelVariant};
use crate::params::RobotParams;
use crate::plan::feasible::MotionLimits;
use crate::plan::path::{CirclePath, Headed, Heading, Lemniscate, PathPoint, Segment, Spline, SplinePath};

/// The paper's robot at 24 V on a floor of `mu` (CoG 0.12 m high), `margin` kept back, the
/// friction ellipse's roller axis `roller` of the hub's (the planners' tests share it).
pub(crate) fn paper_set(mu: f64, margin: f64, roller: f64) -> FeasibleSet<f64, 4> {
    let p = RobotParams::paper();
    let layout = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
    let model = DynamicModel::new(&p, &layout, ModelVariant::Consistent).unwrap();
    let contact = Contact { floor_mu: mu, roller_grip_ratio: roller, ..Contact::paper_floor() };
    let limits = MotionLimits { voltage_limit_v: 24.0, contact, margin };
    FeasibleSet::new(model, Drive::new(&p), layout, limits).unwrap()
}

fn set(mu: f64, margin: f64) -> FeasibleSet<f64, 4> {
    paper_set(mu, margin, 0.8)
}

/// A small deterministic generator for the sweep below.
fn lcg(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*state >> 11) as f64) / ((1u64 << 53) as f64)
}

#[test]
fn the_interval_is_exactly_where_the_feasible_set_says_yes() {
    // the closed-form interval of s̈ against FeasibleSet::check at random path points, speeds
    // and accelerations, just inside and just outside each end of the interval
    let s = set(0.9, 0.1);
    // the interval keeps GRID_SLACK of the limits back: check it against a set whose margin
    // includes it
    let checker = set(0.9, 1.0 - 0.9 * (1.0 - GRID_SLACK));
    let mut seed = 7;
    let mut checked = 0;
    for _ in 0..400 {
        let mut r = || 2.0 * lcg(&mut seed) - 1.0;
        let point = PathPoint {
            q: Vector3::new(r(), r(), 3.0 * r()),
            dq: Vector3::new(r(), r(), 2.0 * r()),
            ddq: Vector3::new(3.0 * r(), 3.0 * r(), 5.0 * r()),
        };
        let lim = s.along(&point);
        let sd = 1.5 * lcg(&mut seed);
        let motion = |sdd: f64| {
            let r = Reference { pose_world: point.q, velocity_world: point.dq * sd, accel_world: point.dq * sdd + point.ddq * (sd * sd) };
            let (v, a) = body_motion(&r);
            checker.check(&v, &a)
        };
        match lim.interval(sd) {
            Some((lo, hi)) => {
                let w = (hi - lo).max(1e-3);
                for x in [lo + 1e-6 * w, 0.5 * (lo + hi), hi - 1e-6 * w] {
                    assert!(motion(x).slack() > -1e-9, "inside at {x} of [{lo}, {hi}]: {:?}", motion(x));
                }
                for x in [lo - 1e-3 * w, hi + 1e-3 * w] {
                    assert!(!motion(x).is_feasible(), "outside at {x} of [{lo}, {hi}] but feasible");
                }
                checked += 1;
            }
            None => {
                for k in -20..=20 {
                    assert!(!motion(k as f64).is_feasible(), "no interval, but s̈ = {k} is feasible");
                }
            }
        }
    }
    assert!(checked > 100, "too few feasible draws: {checked}");
}

/// The worst use of the limits over 4,000 samples of `plan` over `duration` (the planners'
/// tests share it).
pub(crate) fn worst_use<Tr: Trajectory<f64>>(s: &FeasibleSet<f64, 4>, plan: &Tr, duration: f64) -> f64 {
    (0..=4000).fold(0.0, |w: f64, k| {
        let (v, a) = body_motion(&plan.sample(duration * k as f64 / 4000.0));
        let f = s.check(&v, &a);
        w.max(f.voltage_use.max(f.traction_use))
    })
}

fn audit<P: Path<f64>, const K: usize>(s: &FeasibleSet<f64, 4>, plan: &Timed<P, f64, K>) -> f64 {
    worst_use(s, plan, plan.duration_s())
}

#[test]
fn every_path_is_scaled_inside_the_limits_and_uses_them() {
    let s = set(0.9, 0.15);
    let pts = [[0.0, 0.0], [1.0, 0.3], [1.6, 1.2], [0.8, 1.8], [0.0, 1.2]];
    let circle = Headed::new(CirclePath::new([0.0, 0.5], 0.5, 1.0).unwrap(), Heading::AlongPath(0.0));
    let eight = Headed::new(Lemniscate::new([0.0, 0.0], 1.0, 1.0).unwrap(), Heading::Fixed(0.3));
    let polyline = Headed::new(Spline::new(&pts, None).unwrap(), Heading::AlongPath(0.0));
    let turning = SplinePath(Spline::new(&pts, Some(&[0.0, 1.0, 2.0, 1.0, 0.0])).unwrap());
    let line = Headed::new(Segment::new([0.0, 0.0], [3.0, 1.0]).unwrap(), Heading::Linear(0.0, 1.5));
    let rest = Ends::rest_to_rest();
    let check = |name: &str, w: f64, end: Reference<f64>, goal: Vector3<f64>| {
        assert!(w <= 1.0 && w > 0.98, "{name}: worst use {w}");
        assert!((end.pose_world - goal).norm() < 1e-9 && end.velocity_world.norm() < 1e-9, "{name}: ends at {end:?}");
    };
    let p = Timed::<_, f64, 128>::fastest(&s, circle, rest).unwrap();
    check("circle", audit(&s, &p), p.sample(p.duration_s()), circle.at(circle.end()).q);
    let p = Timed::<_, f64, 128>::fastest(&s, eight, rest).unwrap();
    check("lemniscate", audit(&s, &p), p.sample(p.duration_s()), eight.at(eight.end()).q);
    let p = Timed::<_, f64, 128>::fastest(&s, polyline, rest).unwrap();
    check("polyline", audit(&s, &p), p.sample(p.duration_s()), polyline.at(polyline.end()).q);
    let p = Timed::<_, f64, 128>::fastest(&s, turning, rest).unwrap();
    check("waypoint headings", audit(&s, &p), p.sample(p.duration_s()), turning.at(turning.end()).q);
    let p = Timed::<_, f64, 64>::fastest(&s, line, rest).unwrap();
    check("line", audit(&s, &p), p.sample(p.duration_s()), line.at(line.end()).q);
}

#[test]
fn a_speed_cap_holds_and_a_finer_grid_converges() {
    let s = set(0.9, 0.15);
    let line = Headed::new(Segment::new([0.0, 0.0], [3.0, 0.0]).unwrap(), Heading::Fixed(0.0));
    let capped = Timed::<_, f64, 64>::fastest(&s, line, Ends { max_speed_m_s: Some(0.5), ..Ends::rest_to_rest() }).unwrap();
    let top = (0..=1000).map(|k| capped.sample(capped.duration_s() * k as f64 / 1000.0).velocity_world.norm()).fold(0.0, f64::max);
    assert!((top - 0.5).abs() < 1e-9, "capped at {top}");
    // the duration converges as the grid refines (first order in the step)
    let d = |k: f64| k;
    let coarse = Timed::<_, f64, 32>::fastest(&s, line, Ends::rest_to_rest()).unwrap().duration_s();
    let mid = Timed::<_, f64, 128>::fastest(&s, line, Ends::rest_to_rest()).unwrap().duration_s();
    let fine = Timed::<_, f64, 512>::fastest(&s, line, Ends::rest_to_rest()).unwrap().duration_s();
    assert!(d(coarse) >= mid && mid >= fine, "{coarse} {mid} {fine}");
    assert!((mid - fine) < 0.3 * (coarse - fine) + 1e-9, "{coarse} {mid} {fine}");
    assert_eq!(
        Timed::<_, f64, 32>::fastest(&s, line, Ends { max_speed_m_s: Some(-1.0), ..Ends::rest_to_rest() }).unwrap_err(),
        PlanError::Speed(-1.0)
    );
    // starting at 3 m/s is past what 24 V allows
    assert!(matches!(
        Timed::<_, f64, 32>::fastest(&s, line, Ends { start_speed: Some(3.0), ..Ends::rest_to_rest() }),
        Err(PlanError::StartTooFast { .. })
    ));
    // and ending at 3 m/s too: refused, not quietly lowered to what the motors give
    match Timed::<_, f64, 32>::fastest(&s, line, Ends { end_speed: Some(3.0), ..Ends::rest_to_rest() }) {
        Err(PlanError::GoalTooFast { reached }) => assert!(reached > 0.1 && reached < 0.98, "{reached}"),
        other => panic!("{other:?}"),
    }
}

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

/// The paths the time-scaling's tests scale: the circle with the heading along it, a figure
/// eight at a fixed heading, a smoothed polyline with the heading along it, and the same
/// polyline with headings at its waypoints.
fn shapes() -> (impl Path<f64> + Copy, impl Path<f64> + Copy, impl Path<f64> + Copy, impl Path<f64> + Copy) {
    let pts = [[0.0, 0.0], [1.0, 0.3], [1.6, 1.2], [0.8, 1.8], [0.0, 1.2]];
    (
        Headed::new(CirclePath::new([0.0, 0.5], 0.5, 1.0).unwrap(), Heading::AlongPath(0.0)),
        Headed::new(Lemniscate::new([0.0, 0.0], 1.0, 1.0).unwrap(), Heading::Fixed(0.3)),
        Headed::new(Spline::new(&pts, None).unwrap(), Heading::AlongPath(0.0)),
        SplinePath(Spline::new(&pts, Some(&[0.0, 1.0, 2.0, 1.0, 0.0])).unwrap()),
    )
}

#[test]
fn every_path_is_scaled_inside_the_limits_and_uses_them() {
    let s = set(0.9, 0.15);
    let (circle, eight, polyline, turning) = shapes();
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

/// The highest speed at which `ok` holds below `top` (where it does not), by a scan of 4,000
/// steps down and bisection: slow and sure, what the passes' searches are checked against.
fn scanned(top: f64, ok: impl Fn(f64) -> bool) -> f64 {
    let at = |k: usize| top * (1.0 - k as f64 / 4000.0);
    let Some(k) = (1..=4000).find(|&k| ok(at(k))) else { return 0.0 };
    let (mut good, mut bad) = (at(k), at(k - 1));
    for _ in 0..60 {
        let m = 0.5 * (good + bad);
        if ok(m) { good = m } else { bad = m }
    }
    good
}

#[test]
fn each_pass_finds_the_fastest_speed_the_limits_allow_at_every_grid_point() {
    // the backward pass's controllable speed and the forward pass's step at every grid point
    // of four paths, against a scan (of the speeds from which one of five s̈ evenly spaced in
    // what the point allows lands within the next point's limits, as the pass asks): the
    // step's search once stopped after one step of a fixed point that swung below the answer
    // (the circle's profile fell to 0.45 m/s where 0.76 m/s holds), and the controllable
    // speed stopped where braking lands on the next point's speed when braking harder, from
    // higher up, was allowed too (1 % low at points of the benchmark set)
    let s = set(0.9, 0.15);
    let (circle, eight, polyline, turning) = shapes();
    fn check<P: Path<f64>>(name: &str, s: &FeasibleSet<f64, 4>, path: &P) -> usize {
        const K: usize = 100;
        let g = Grid::<f64, 4, K>::new(s, path);
        let top: [f64; K] = core::array::from_fn(|i| g.lim[i].top_speed(1e6, 0.0, 1e-4).0);
        let mut ctl = [0.0; K];
        let mut checked = 0;
        for i in (0..K - 1).rev() {
            ctl[i] = g.controllable(i, top[i], ctl[i + 1], None);
            let l2 = g.l2(i);
            let (c2, next) = (ctl[i + 1] * ctl[i + 1], ctl[i + 1]);
            let ok = |x: f64| {
                let Some((lo, hi)) = g.lim[i].interval(x) else { return false };
                let (lo, hi) = (lo.max(-x * x / l2), hi.min((c2 - x * x) / l2));
                lo <= hi && (0..=4).any(|k| g.holds(i, x, lo + (hi - lo) * k as f64 / 4.0))
            };
            let want = if ok(top[i]) { top[i] } else { scanned(top[i], ok) };
            assert!(ctl[i] <= want * (1.0 + 1e-6) + 1e-12, "{name}, point {i}: controllable {} above the scan's {want}", ctl[i]);
            assert!(ctl[i] >= want * (1.0 - 1e-5), "{name}, point {i}: controllable {} below the scan's {want} (next {next})", ctl[i]);
            checked += 1;
        }
        let mut sd = 0.0;
        for i in 0..K - 1 {
            let next = g.step(i, sd, ctl[i + 1], None).0;
            // the highest s̈ allowed at i, halfway and at i + 1 (landing at or below ctl[i + 1])
            let l2 = g.l2(i);
            let (lo, hi) = g.lim[i].interval(sd).unwrap();
            let (lo, hi) = (lo.max(-sd * sd / l2), hi.min((ctl[i + 1] * ctl[i + 1] - sd * sd) / l2));
            let land = |a: f64| (sd * sd + a * l2).max(0.0).sqrt();
            let highest = if g.holds(i, sd, hi) { hi } else { lo + scanned(hi - lo, |d| g.holds(i, sd, lo + d)) };
            let want = land(highest).min(ctl[i + 1]);
            assert!((next - want).abs() <= 1e-7 * want.max(1e-3), "{name}, step {i} from {sd}: {next}, the scan's {want}");
            sd = next;
            checked += 1;
        }
        checked
    }
    let n = check("circle", &s, &circle)
        + check("lemniscate", &s, &eight)
        + check("polyline", &s, &polyline)
        + check("waypoint headings", &s, &turning);
    assert_eq!(n, 4 * 2 * 99);
}

#[test]
fn on_a_circle_the_profile_rises_to_the_fastest_speed_it_can_hold_and_holds_it() {
    // heading along a circle, the limits are the same at every point: from rest the fastest
    // profile rises to the speed at which the highest s̈ allowed is 0 and holds it until it
    // must brake; and 100 grid points time it as 400 do, to the grid's first-order error
    let s = set(0.9, 0.15);
    let (circle, ..) = shapes();
    let lim = s.along(&circle.at(1.0));
    let hold = scanned(lim.top_speed(1e6, 0.0, 1e-4).0, |sd| lim.interval(sd).is_some_and(|(_, hi)| hi >= 0.0));
    let p = Timed::<_, f64, 100>::fastest(&s, circle, Ends::rest_to_rest()).unwrap();
    let sd = p.scaling.sd;
    let peak = sd.iter().cloned().fold(0.0, f64::max);
    let top = sd.iter().position(|&v| v == peak).unwrap();
    assert!(sd[..=top].windows(2).all(|w| w[1] >= w[0] - 1e-9 * hold), "rises, then brakes: {sd:?}");
    assert!(sd[top..].windows(2).all(|w| w[1] <= w[0] + 1e-9 * hold), "{sd:?}");
    assert!((peak - hold).abs() < 1e-6 * hold, "peaks at {peak}, holds {hold}");
    let held = sd.iter().filter(|&&v| v > hold * (1.0 - 1e-6)).count();
    assert!(held > 40, "held for {held} of 100 points: {sd:?}");
    let fine = Timed::<_, f64, 400>::fastest(&s, circle, Ends::rest_to_rest()).unwrap().duration_s();
    assert!(p.duration_s() >= fine && p.duration_s() < fine * 1.003, "{} s on 100 points, {fine} s on 400", p.duration_s());
}
